//! `pushoff-server`: the skill server (in progress).
//!
//! Built so far: [`Cmaes`], the ask/tell CMA-ES (Hansen's default parameters, a bijective bound
//! transform, candidate ids, early generation close, serialisable state); [`run_campaign`], one
//! campaign per (robot, condition) with seeded restarts behind an [`Evaluator`]
//! ([`LocalEvaluator`]: threads); Table III output ([`table3_csv`], [`table3_markdown`]), plots and
//! one MCAP per robot ([`write_report`]); the `pushoff-server optimize` command. Still to come:
//! the Zenoh query service, leases and persistence.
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

mod campaign;
mod cmaes;
mod report;
mod service;
mod store;
mod table3;

pub use campaign::{
    CampaignResult, Evaluator, LocalEvaluator, Stopping, run_campaign, run_campaign_with, starting_inv_k,
};
pub use cmaes::{Candidate, CandidateId, Cmaes, CmaesConfig, TellError};
pub use pushoff_proto::{Condition, SkillLibrary};
pub use report::{ReportError, write_report};
pub use service::{CampaignStatus, ServiceStats, SkillService, answer_key, refine, serve_skills};
pub use store::{AnswerError, SkillStore, blend_skills, blend_weights};
pub use table3::{PAPER_TABLE3_CSV, PaperRow, TABLE3_COLUMNS, paper_table3, table3_csv, table3_markdown};
