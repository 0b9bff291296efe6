//! `pushoff-client`: the user-facing side of pushoff.
//!
//! - [`SkillClient`]: skill queries to a pushoff server over Zenoh (`pushoff query` on the
//!   command line).
//! - The `pushoff` command-line tool (this crate's binary) for the offline study: `pushoff
//!   synth` makes recordings, `pushoff analyze` writes Table I and the figures, `pushoff fit`
//!   writes the skill library, `pushoff import-c3d` brings a lab's C3D file in, and `pushoff
//!   study` runs synth, analyze and fit together.
//!
//! ```
//! // The skill library format the CLI writes:
//! assert_eq!(pushoff_client::SKILL_LIBRARY_SCHEMA_VERSION, 1);
//! ```
#![deny(missing_docs)]

mod skills;

pub use skills::{ClientError, SkillClient};

pub use pushoff_proto::{SKILL_LIBRARY_SCHEMA_VERSION, SkillLibrary};
