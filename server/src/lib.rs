//! `pushoff-server`: the skill server (not built yet).
//!
//! This crate will hold the skill library store, the Zenoh query service with interpolation,
//! the ask/tell CMA-ES, campaigns, leases and persistence, and the `pushoff-server` binary
//! (issues 4 and later, `DESIGN.md` sections 7 and 8). Today it only re-exports the library
//! type it will serve, so the workspace layout is in place.
//!
//! ```
//! assert_eq!(pushoff_server::Condition::study_grid().len(), 18);
//! ```
#![deny(missing_docs)]

pub use pushoff_proto::{Condition, SkillLibrary};
