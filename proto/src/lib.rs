//! `pushoff-proto`: the wire contract of pushoff.
//!
//! Everything that crosses a process boundary (a file another tool reads, a Zenoh payload, an
//! MCAP channel) is defined here once, with serde for the bytes and schemars for the JSON Schema:
//!
//! - [`Condition`] and [`Speed`]: one cell of the study grid, named like `walking-0-45`
//!   (entry and exit angles in degrees, the conventions of `DESIGN.md` section 3).
//! - [`Subject`] and [`Sex`]: who made a recording.
//! - [`SkillLibrary`] and [`ConditionSkill`]: the fitted pushing skills (`skills.json`), with
//!   [`Cubic`] hand paths and [`Fourier3`] force profiles that evaluate themselves.
//! - [`RobotSummary`]: what the method needs of a robot (mass, reach, stiffness, bounds).
//! - [`keys`]: the Zenoh key expressions; [`SkillAnswer`] and [`ErrorAnswer`]: what a skill
//!   query gets back ([`SpeedQuery`]: a speed class or m/s); [`PushTrajectory`]: what a
//!   trajectory query gets back, the retargeted push a robot executes, sampled in time
//!   ([`TrajectoryParams`]: its `rate_hz` and `frame`); [`CampaignStatus`]: a campaign's progress.
//! - [`RolloutOutcome`]: what one rollout achieved; [`CampaignsFile`] (`campaigns.json`): what
//!   an optimisation found.
//! - Trials between the server and its agents: [`LeaseRequest`], [`LeaseReply`], [`Trial`],
//!   [`TrialOutcome`], [`RobotFiles`]; [`ServerStatus`], [`RunSummary`] (`run-summary.json`) and
//!   the state folder's [`RunPlan`], [`JournalEntry`] lines and [`snapshot::StateSnapshot`]
//!   (every campaign's step and CMA-ES state).
//! - Typed identities, one spelling each: [`RobotName`], [`CampaignId`] (`robot/condition`),
//!   [`Step`] and [`StepId`] (`robot/condition/step`), [`TrialId`]; serde reads them as their
//!   text, so a malformed one is refused where it enters.
//! - [`channels`]: the messages of pushoff's MCAP files (recordings and rollout logs).
//! - [`Message`]: the one strict decode of every versioned message (the message, its schema
//!   version, then its validation; a message of another version is refused as such);
//!   [`ProtoError`]: what is wrong, naming the field.
//! - `net` (feature `net`): Zenoh sessions from the connection options all binaries share;
//!   `cli` (feature `cli`): the `main` wrapper and `outln!` macro of the binaries.
//!
//! Untrusted input is validated here and nowhere else: [`Condition::validate`],
//! [`Subject::validate`], [`RobotSummary::validate`] and [`Message::from_json`].
//! `proto/tests/golden/` pins the bytes of every message kind: a failing golden test means a
//! wire-format migration.
//!
//! ```
//! use pushoff_proto::{Condition, Message, RolloutOutcome, Speed};
//! let c: Condition = "jogging-45-90".parse().unwrap();
//! assert_eq!(c.speed, Speed::Jogging);
//! assert_eq!(c.name(), "jogging-45-90");
//! assert_eq!(Condition::study_grid().len(), 18);
//! assert!("walking-0-nan".parse::<Condition>().is_err());
//! // A failed rollout still decodes: what it did not measure is absent, not NaN.
//! let failed = RolloutOutcome::failed("pushbot", c, 0.0, 0.01);
//! assert_eq!(RolloutOutcome::from_json(&failed.to_json()).unwrap(), failed);
//! ```
#![deny(missing_docs)]

mod answer;
mod campaign;
pub mod channels;
#[cfg(feature = "cli")]
pub mod cli;
mod condition;
mod error;
mod ids;
pub mod keys;
#[cfg(feature = "net")]
pub mod net;
mod outcome;
mod robot;
pub mod secret;
mod skill;
pub mod snapshot;
mod text;
mod trajectory;
mod trial;
mod wire;

pub use answer::{ANSWER_SCHEMA_VERSION, BlendPart, ErrorAnswer, SkillAnswer, Theta, ThetaSource};
pub use campaign::{
    BestTheta, CAMPAIGN_STATUS_SCHEMA_VERSION, CAMPAIGNS_FILE_SCHEMA_VERSION, CampaignResult, CampaignStatus,
    CampaignsFile, RejectCounts, StopReason, TrialCounters, campaign_seed, splitmix64,
};
pub use condition::{Condition, Sex, Speed, SpeedQuery, Subject};
pub use error::{MAX_QUOTED_KEY_CHARS, Num, ProtoError, quote_key};
pub use ids::{CampaignId, RobotName, Step, StepId, TrialId};
pub use outcome::{COST_WEIGHTS, FAILED_ROLLOUT_COST, OUTCOME_SCHEMA_VERSION, PHI_MAX_DEG, RolloutOutcome};
pub use robot::{DEFAULT_TIME_EXPONENT, ForceModel, RobotSummary, ScenarioProfile, TIME_EXPONENT_MAX};
pub use skill::{
    ConditionSkill, Cubic, CubicPath, Fourier3, FourierForce, HumanBody, MeanStd, SKILL_LIBRARY_SCHEMA_VERSION,
    SkillLibrary, SkillTargets,
};
pub use text::{count, count_as};
pub use trajectory::{
    Approach, FrameInfo, PushTrajectory, TRAJECTORY_MAX_POINTS, TRAJECTORY_RATE_DEFAULT_HZ, TRAJECTORY_RATE_MAX_HZ,
    TRAJECTORY_RATE_MIN_HZ, TRAJECTORY_SCHEMA_VERSION, TrajectoryFrame, TrajectoryParams, TrajectoryPhase,
    TrajectoryPoint,
};
pub use trial::{
    AgentBuild, DEFAULT_MAX_OUTCOMES_PER_S, DEFAULT_MAX_QUERIES_PER_S, JournalEntry, LEASE_REQUEST_SCHEMA_VERSION,
    LeaseReply, LeaseRequest, MAX_BUILD_TEXT, MAX_LEASE_REQUESTS_PER_AGENT_PER_S, MAX_LEASED_PER_AGENT,
    MAX_TRIAL_PAYLOAD_BYTES, MAX_TRIALS_PER_LEASE, RobotFiles, RunPlan, RunSummary, SERVER_STATUS_SCHEMA_VERSION,
    ServerStatus, ShedCounts, TRIAL_SCHEMA_VERSION, Trial, TrialOutcome, skill_matches,
};
pub use wire::Message;
