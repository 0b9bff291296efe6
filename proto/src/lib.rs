//! `pushoff-proto`: the wire contract of pushoff.
//!
//! Everything that crosses a process boundary (a file another tool reads, a Zenoh payload) is
//! defined here once, with serde for the bytes and schemars for the JSON Schema:
//!
//! - [`Condition`] and [`Speed`]: one cell of the study grid, named like `walking-0-45`
//!   (entry and exit angles in degrees, the conventions of `DESIGN.md` section 3).
//! - [`Subject`] and [`Sex`]: who made a recording.
//! - [`SkillLibrary`] and [`ConditionSkill`]: the fitted pushing skills (`skills.json`), with
//!   [`Cubic`] hand paths and [`Fourier3`] force profiles that evaluate themselves.
//! - [`keys`]: the Zenoh key expressions; [`SkillAnswer`] and [`ErrorAnswer`]: what a skill
//!   query gets back.
//! - [`ProtoError`]: what is wrong with an untrusted value, naming the field.
//! - `net` (feature `net`): Zenoh sessions from the connection options all binaries share;
//!   `cli` (feature `cli`): the `main` wrapper and `outln!` macro of the binaries.
//!
//! Untrusted input is validated here and nowhere else: [`Condition::validate`],
//! [`Subject::validate`], [`SkillLibrary::from_json`].
//!
//! ```
//! use pushoff_proto::{Condition, Speed};
//! let c: Condition = "jogging-45-90".parse().unwrap();
//! assert_eq!(c.speed, Speed::Jogging);
//! assert_eq!(c.name(), "jogging-45-90");
//! assert_eq!(Condition::study_grid().len(), 18);
//! assert!("walking-0-nan".parse::<Condition>().is_err());
//! ```
#![deny(missing_docs)]

mod answer;
#[cfg(feature = "cli")]
pub mod cli;
mod condition;
mod error;
pub mod keys;
#[cfg(feature = "net")]
pub mod net;
mod outcome;
mod skill;

pub use answer::{ANSWER_SCHEMA_VERSION, BlendPart, ErrorAnswer, SkillAnswer, Theta};
pub use condition::{Condition, Sex, Speed, Subject};
pub use error::ProtoError;
pub use outcome::{COST_WEIGHTS, FAILED_ROLLOUT_COST, OUTCOME_SCHEMA_VERSION, RolloutOutcome};
pub use skill::{
    ConditionSkill, Cubic, CubicPath, Fourier3, FourierForce, HumanBody, MeanStd, SKILL_LIBRARY_SCHEMA_VERSION,
    SkillLibrary, SkillTargets,
};
