//! `pushoff-server`: the skill server.
//!
//! - [`Cmaes`]: the ask/tell CMA-ES (Hansen's default parameters, a bijective bound transform,
//!   candidate ids, early generation close, serialisable state).
//! - [`Campaign`]: one campaign per (robot, condition) over a [`ParameterSpace`] as a state
//!   machine: copy-and-scale, a space-filling design, CMA-ES runs from its best points with IPOP
//!   restarts, driven by any [`Evaluator`] (`LocalEvaluator`: this
//!   machine's threads through the simulator's one evaluation boundary; the broker: Zenoh agents)
//!   through [`run_campaign`]; outcomes may arrive in any order.
//!
//! The optimisation core (CMA-ES, campaigns, the broker, journal and snapshots, the skill store
//! and service, Table III) does not depend on the simulator: without the default feature `sim`
//! (`cargo check -p pushoff-server --lib --no-default-features`) it builds alone; `sim` adds the
//! local evaluator, `explore`, `seeds`, the report's replays, `run` with its local agents and the
//! binary.
//! - [`SkillStore`]: the skill library and every robot's theta, answering any condition (blends
//!   off the grid, any approach speed in m/s) from robot summaries, and the pushing trajectory a
//!   robot executes ([`SkillStore::trajectory`]); [`serve_skills`]: the Zenoh queryables on
//!   `PREFIX/skill/**` and `PREFIX/trajectory/**`; `run::run`: campaigns while serving, each
//!   improvement served and published at once.
//! - Table III ([`table3_csv`], [`table3_markdown`]), plots and one MCAP per robot
//!   (`write_report`).
//! - Beyond the paper (`explore_case`): a campaign with cost weights of your choice and the
//!   push's duration as an optional third skill parameter.
//! - How a case's result hangs on the run seed (`optimize_cases` per seed, `seeds_markdown`),
//!   and Table III over several draws of the synthetic study (`studies_markdown`).
//! - The `pushoff-server` binary: `run`, `serve`, `optimize`, `seeds`, `studies`, `explore` and
//!   `schemas`.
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

mod broker;
mod campaign;
mod cmaes;
#[cfg(feature = "sim")]
mod explore;
#[cfg(feature = "sim")]
pub mod fuzz;
pub mod limits;
#[cfg(feature = "sim")]
mod local;
pub mod memory;
#[cfg(feature = "sim")]
mod report;
#[cfg(feature = "sim")]
pub mod run;
#[cfg(feature = "sim")]
mod seeds;
mod service;
mod state;
mod store;
#[cfg(feature = "sim")]
mod studies;
mod table3;

pub use broker::{
    AUDIT_TOLERANCE, Accepted, AuditJob, AuditVerdict, Broker, BrokerSettings, DEFAULT_AUDIT,
    DEFAULT_OTHER_BUILD_AUDIT, Journal, LeaseRefusal, NoJournal, OtherBuilds, Refusal, audit_difference,
};
pub use campaign::{
    Campaign, CampaignError, Evaluator, ParameterSpace, SpaceError, Stopping, Told, TrialSpec, run_campaign,
    run_campaign_in,
};
pub use cmaes::{Candidate, CandidateId, Cmaes, CmaesConfig, TellError};
#[cfg(feature = "sim")]
pub use explore::{ExploreResult, ExploreSettings, ExploredCase, explore_case, explore_markdown};
#[cfg(feature = "sim")]
pub use local::{LocalEvaluator, trial_params};
pub use pushoff_proto::{CampaignResult, Condition, SkillLibrary};
#[cfg(feature = "sim")]
pub use report::{ReportError, write_report};
#[cfg(feature = "sim")]
pub use seeds::{STEADY_FRACTION, SeedRun, optimize_cases, seeds_markdown};
pub use service::{
    MAX_WILDCARD_REPLIES, REPLY_CACHE_MAX_BYTES, REPLY_CACHE_MAX_REPLIES, ReplyCache, ServiceStats, SkillService,
    answer_key, answer_query, campaign_status, publish_json, serve_improvement, serve_skills, trajectory_of_key,
    trajectory_query,
};
pub use state::{FileJournal, StateDir, StateError, write_atomic, write_private};
pub use store::{AnswerError, SkillStore, ThetaError, optimised_theta};
#[cfg(feature = "sim")]
pub use studies::{RobotStats, StudyRun, paper_stats, studies_markdown};
pub use table3::{
    NEAR_TARGET_M, PAPER_TABLE3_CSV, PaperRow, TABLE3_COLUMNS, WallBound, paper_table3, table3_csv, table3_markdown,
};
