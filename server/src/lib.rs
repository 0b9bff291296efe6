//! `pushoff-server`: the skill server (in progress).
//!
//! Built so far: [`Cmaes`], the ask/tell CMA-ES that campaigns will run per (robot, condition)
//! (issue 4): Hansen's default parameters, a bijective bound transform, candidate ids, early
//! generation close, serialisable state. Still to come: campaigns, the Zenoh query service,
//! leases and persistence, and the `pushoff-server` binary.
//!
//! ```
//! use pushoff_server::{Cmaes, CmaesConfig};
//! let mut es = Cmaes::new(CmaesConfig {
//!     campaign: "sphere".into(),
//!     x0: vec![1.0, -1.0],
//!     sigma0: 0.5,
//!     bounds: vec![],
//!     lambda: None,
//!     seed: 1,
//! });
//! for _ in 0..200 {
//!     for c in es.ask() {
//!         let f = c.x.iter().map(|v| v * v).sum();
//!         es.tell(&c.id, f).unwrap();
//!     }
//! }
//! assert!(es.best().unwrap().1 < 1e-8);
//! ```
#![deny(missing_docs)]

mod cmaes;

pub use cmaes::{Candidate, CandidateId, Cmaes, CmaesConfig, TellError};
pub use pushoff_proto::{Condition, SkillLibrary};
