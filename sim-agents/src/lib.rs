//! `pushoff-sim`: robot simulation agents (not built yet).
//!
//! This crate will hold the robot URDFs, the rigid-body dynamics for control, the rapier world,
//! the impedance, balance and reflex controllers, rollouts and costs, and the `pushoff-agent`
//! worker (issue 3, `DESIGN.md` sections 5 and 6). Today it only re-exports the skill library
//! types a rollout consumes, so the workspace layout is in place.
//!
//! ```
//! let skills = pushoff_sim::SkillLibrary::json_schema();
//! assert!(skills.is_object());
//! ```
#![deny(missing_docs)]

pub use pushoff_proto::{ConditionSkill, SkillLibrary};
