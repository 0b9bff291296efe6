//! `pushoff-client`: the user-facing side of pushoff.
//!
//! Today it is the `pushoff` command-line tool (this crate's binary) for the offline study:
//! `pushoff synth` makes recordings, `pushoff analyze` writes Table I and the figures,
//! `pushoff fit` writes the skill library, `pushoff import-c3d` brings a lab's C3D file in, and
//! `pushoff study` runs synth, analyze and fit together. The network client (skill queries over
//! Zenoh) will live here too. The library part re-exports the pieces the CLI is built from.
//!
//! ```
//! // The skill library format the CLI writes:
//! assert_eq!(pushoff_client::SKILL_LIBRARY_SCHEMA_VERSION, 1);
//! ```
#![deny(missing_docs)]

pub use pushoff_proto::{SKILL_LIBRARY_SCHEMA_VERSION, SkillLibrary};
