//! Trials between the server and its sim agents (`DESIGN.md` sections 7 and 8): an agent asks
//! `{prefix}/lease/{robot}` with a [`LeaseRequest`] and gets a [`LeaseReply`] (trials, or no work
//! now); it puts each [`TrialOutcome`] on `{prefix}/outcome/{robot}/{condition}/{trial}`. An agent
//! that lacks a robot asks `{prefix}/robot/{name}` for its [`RobotFiles`]. [`ServerStatus`]
//! answers `{prefix}/status`; [`RunSummary`] is the `run-summary.json` of a run. The state folder
//! of a server holds [`RunPlan`] (`run.json`) and a journal of [`JournalEntry`] lines.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{in_range, positive};
use crate::{Condition, ConditionSkill, ProtoError, RolloutOutcome, TrialCounters, TrialId};

/// Version of every message of this module. Version 2 gave each leased trial a `secret` that
/// its outcome must carry back ([`crate::secret`]); the files (`run.json`, `run-summary.json`)
/// and the robot files and status read version 1 too, the lease request, lease reply and outcome
/// only version 2.
pub const TRIAL_SCHEMA_VERSION: u32 = 2;

/// Version of a [`LeaseRequest`]: 3 says the agent's build ([`AgentBuild`]); version 2 (no
/// build: treated as another build than the server's) is still read.
pub const LEASE_REQUEST_SCHEMA_VERSION: u32 = 3;

/// Version of a [`ServerStatus`]: 3 added what floods were shed ([`ShedCounts`]); 1 and 2 are
/// still read.
pub const SERVER_STATUS_SCHEMA_VERSION: u32 = 3;

/// Queries (skills, trajectories, robots, campaigns, the status) a server answers per second
/// unless told otherwise (`--max-queries-per-s`); beyond it a query gets an error reply, counted
/// in [`ShedCounts::queries`].
pub const DEFAULT_MAX_QUERIES_PER_S: u32 = 20_000;

/// Trial outcomes a server reads per second unless told otherwise (`--max-outcomes-per-s`);
/// beyond it a put is dropped unread, counted in [`ShedCounts::outcomes`] (an honest outcome
/// dropped so is not lost: its lease runs out and the trial is issued again).
pub const DEFAULT_MAX_OUTCOMES_PER_S: u32 = 20_000;

/// Lease requests one agent id may make per second (and at once, after a quiet second); beyond
/// it a request gets an error reply, counted in [`ShedCounts::lease_requests`].
pub const MAX_LEASE_REQUESTS_PER_AGENT_PER_S: u32 = 1_000;

/// Most trials one lease request may ask for.
pub const MAX_TRIALS_PER_LEASE: u32 = 64;

/// Largest lease request or trial outcome payload the server decodes, bytes (a real outcome is
/// about 1 kB); a larger one is refused unread.
pub const MAX_TRIAL_PAYLOAD_BYTES: usize = 64 * 1024;

/// Most trials one agent may hold leased at once (a lease request beyond it gets no work until
/// some come back).
pub const MAX_LEASED_PER_AGENT: usize = 256;

/// The build of a program that runs rollouts: the pushoff version and the target triple it was
/// compiled for. Rollouts are deterministic for a build, so the server's audit of an agent of
/// another build (or of one that does not say) may find honest differences: such outcomes are
/// audited at a higher rate, or refused, as the server is told (`run --other-builds`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct AgentBuild {
    /// The pushoff version (`0.1.0`).
    pub version: String,
    /// The target triple (`x86_64-unknown-linux-gnu`).
    pub target: String,
}

/// Longest `version` or `target` of an [`AgentBuild`], characters.
pub const MAX_BUILD_TEXT: usize = 64;

impl AgentBuild {
    /// This program's build.
    #[must_use]
    pub fn this() -> Self {
        AgentBuild { version: env!("CARGO_PKG_VERSION").to_owned(), target: env!("PUSHOFF_TARGET").to_owned() }
    }

    /// Checks both texts: 1 to [`MAX_BUILD_TEXT`] printable ASCII characters, no space.
    ///
    /// # Errors
    ///
    /// [`ProtoError::Inconsistent`] naming the field.
    pub fn validate(&self) -> Result<(), ProtoError> {
        for (field, text) in [("build.version", &self.version), ("build.target", &self.target)] {
            if text.is_empty() || text.len() > MAX_BUILD_TEXT || !text.bytes().all(|b| b.is_ascii_graphic()) {
                return Err(ProtoError::Inconsistent {
                    what: "lease request",
                    field,
                    why: "must be 1 to 64 printable ASCII characters without spaces",
                });
            }
        }
        Ok(())
    }
}

impl std::fmt::Display for AgentBuild {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.version, self.target)
    }
}

/// What an agent asks the lease queryable for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LeaseRequest {
    /// [`LEASE_REQUEST_SCHEMA_VERSION`] (2 still read).
    pub schema_version: u32,
    /// The agent's id (its liveliness token is `{prefix}/agent/{agent}`).
    pub agent: String,
    /// Robots it can run (empty: any; it fetches robots it does not ship).
    pub robots: Vec<String>,
    /// How many trials it wants (1 to [`MAX_TRIALS_PER_LEASE`]).
    pub max_trials: u32,
    /// The agent's build (absent in version 2, or when an agent does not say: another build
    /// than the server's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub build: Option<AgentBuild>,
}

impl LeaseRequest {
    /// A request of this build for up to `max_trials` trials of `robots` (empty: any).
    #[must_use]
    pub fn new(agent: impl Into<String>, robots: Vec<String>, max_trials: u32) -> Self {
        LeaseRequest {
            schema_version: LEASE_REQUEST_SCHEMA_VERSION,
            agent: agent.into(),
            robots,
            max_trials,
            build: Some(AgentBuild::this()),
        }
    }
}

impl crate::Message for LeaseRequest {
    const WHAT: &'static str = "lease request";
    const SCHEMA_VERSION: u32 = LEASE_REQUEST_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = TRIAL_SCHEMA_VERSION;
    fn schema_version(&self) -> u32 {
        self.schema_version
    }
    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_agent_id(&self.agent)?;
        for r in &self.robots {
            crate::keys::validate_robot_name(r)?;
        }
        in_range("max_trials", f64::from(self.max_trials), 1.0, f64::from(MAX_TRIALS_PER_LEASE))?;
        if let Some(build) = &self.build {
            build.validate()?;
        }
        Ok(())
    }
}

/// One trial handed to an agent: run `robot` on `condition` with theta = (`phi_deg`, `inv_k`),
/// and put the outcome before the lease ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Trial {
    /// Which trial.
    pub id: TrialId,
    /// The lease this hand-out is under (a re-issue gets a new one).
    pub lease: u64,
    /// Robot name.
    pub robot: String,
    /// Hash of the robot's files ([`RobotFiles::hash`]): an agent whose copy differs fetches
    /// the server's.
    pub robot_hash: String,
    /// Condition.
    pub condition: Condition,
    /// Revision of the skill library the trial's skill comes from (the `revision` of the
    /// `human` skill answers).
    pub skill_revision: u64,
    /// phi, degrees.
    pub phi_deg: f64,
    /// 1/k, m/N.
    pub inv_k: f64,
    /// How long the lease lasts from when it was handed out, ms (then the trial goes to
    /// another agent).
    pub lease_ms: u64,
    /// The push's time exponent e to run with (duration = human mean x s^e), in [0, 2], when
    /// the run tunes it (`run --time-exponent`); absent: the robot's own. The outcome must
    /// echo it in its `time_exponent` (an outcome without it is refused).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_exponent: Option<f64>,
    /// The lease's secret, 32 lowercase hex digits: the outcome of this trial carries it back
    /// (an outcome without it, or with another lease's, is refused). Keep it to yourself.
    pub secret: String,
}

/// The reply of the lease queryable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LeaseReply {
    /// Trials to run.
    Trials {
        /// [`TRIAL_SCHEMA_VERSION`].
        schema_version: u32,
        /// The trials (at least one).
        trials: Vec<Trial>,
    },
    /// Nothing to do now.
    NoWork {
        /// [`TRIAL_SCHEMA_VERSION`].
        schema_version: u32,
        /// Ask again after this long, ms (or earlier, on a campaign publication).
        retry_after_ms: u64,
        /// True when every campaign has finished (nothing will come).
        finished: bool,
    },
}

impl crate::Message for LeaseReply {
    const WHAT: &'static str = "lease reply";
    const SCHEMA_VERSION: u32 = TRIAL_SCHEMA_VERSION;
    fn schema_version(&self) -> u32 {
        match self {
            LeaseReply::Trials { schema_version, .. } | LeaseReply::NoWork { schema_version, .. } => *schema_version,
        }
    }

    /// Every trial's id names the trial's own robot and condition.
    fn validate(&self) -> Result<(), ProtoError> {
        let LeaseReply::Trials { trials, .. } = self else { return Ok(()) };
        for t in trials {
            if !t.id.campaign_id().is_of(&t.robot, &t.condition) {
                return Err(ProtoError::Inconsistent {
                    what: "lease reply",
                    field: "trials",
                    why: "holds a trial whose id names another robot or condition than the trial's",
                });
            }
        }
        Ok(())
    }
}

/// What an agent puts on `{prefix}/outcome/{robot}/{condition}/{step}~{generation}~{index}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrialOutcome {
    /// [`TRIAL_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The trial.
    pub trial: TrialId,
    /// The lease it ran under.
    pub lease: u64,
    /// The agent that ran it (the lease's).
    pub agent: String,
    /// The lease's `secret`, as the lease reply gave it (required on the wire; a journal
    /// written before version 2 has none).
    #[serde(default)]
    pub secret: String,
    /// What the rollout achieved (a failed rollout carries its documented finite cost and flags).
    pub outcome: RolloutOutcome,
}

impl TrialOutcome {
    /// The outcome of `trial` as `agent` puts it: the trial's id, lease and secret, this
    /// version.
    pub fn of(trial: &Trial, agent: &str, outcome: RolloutOutcome) -> TrialOutcome {
        TrialOutcome {
            schema_version: TRIAL_SCHEMA_VERSION,
            trial: trial.id.clone(),
            lease: trial.lease,
            agent: agent.to_owned(),
            secret: trial.secret.clone(),
            outcome,
        }
    }
}

impl crate::Message for TrialOutcome {
    const WHAT: &'static str = "trial outcome";
    const SCHEMA_VERSION: u32 = TRIAL_SCHEMA_VERSION;
    fn schema_version(&self) -> u32 {
        self.schema_version
    }
    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_agent_id(&self.agent)?;
        if !crate::secret::is_secret_text(&self.secret) {
            return Err(ProtoError::Inconsistent {
                what: "trial outcome",
                field: "secret",
                why: "is not the 32 lowercase hex digits of the trial's lease reply",
            });
        }
        self.outcome.validate()?;
        if !self.trial.campaign_id().is_of(&self.outcome.robot, &self.outcome.condition) {
            return Err(ProtoError::Inconsistent {
                what: "trial outcome",
                field: "trial",
                why: "belongs to another robot or condition than the outcome",
            });
        }
        Ok(())
    }
}

/// A robot's files, served on `{prefix}/robot/{name}` to agents that do not ship it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RobotFiles {
    /// [`TRIAL_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Robot name.
    pub name: String,
    /// The robot TOML's text (its `urdf` entry names the URDF; here it is `urdf` below).
    pub toml: String,
    /// The URDF's text.
    pub urdf: String,
    /// [`RobotFiles::hash_of`] the two texts.
    pub hash: String,
}

impl RobotFiles {
    /// The files of robot `name`, with their hash.
    pub fn new(name: &str, toml: &str, urdf: &str) -> RobotFiles {
        RobotFiles {
            schema_version: TRIAL_SCHEMA_VERSION,
            name: name.to_owned(),
            toml: toml.to_owned(),
            urdf: urdf.to_owned(),
            hash: Self::hash_of(toml, urdf),
        }
    }

    /// SHA-256 (hex) of the TOML's length, the TOML, and the URDF.
    pub fn hash_of(toml: &str, urdf: &str) -> String {
        let mut ctx = ring::digest::Context::new(&ring::digest::SHA256);
        ctx.update(&(toml.len() as u64).to_le_bytes());
        ctx.update(toml.as_bytes());
        ctx.update(urdf.as_bytes());
        ctx.finish().as_ref().iter().map(|b| format!("{b:02x}")).collect()
    }
}

impl crate::Message for RobotFiles {
    const WHAT: &'static str = "robot files";
    const SCHEMA_VERSION: u32 = TRIAL_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = 1;
    fn schema_version(&self) -> u32 {
        self.schema_version
    }
    /// A valid name and a hash that matches the texts.
    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_robot_name(&self.name)?;
        if self.hash != Self::hash_of(&self.toml, &self.urdf) {
            return Err(ProtoError::Inconsistent {
                what: "robot files",
                field: "hash",
                why: "does not match the files",
            });
        }
        Ok(())
    }
}

/// What a server shed under a flood since it started: messages beyond its rates, answered with
/// an error or dropped, never queued.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct ShedCounts {
    /// Queries answered `server busy` (beyond [`DEFAULT_MAX_QUERIES_PER_S`] or the server's
    /// `--max-queries-per-s`).
    pub queries: u64,
    /// Lease requests answered with an error because their agent asked faster than
    /// [`MAX_LEASE_REQUESTS_PER_AGENT_PER_S`] (also in `leases_refused`).
    pub lease_requests: u64,
    /// Outcome puts dropped unread (beyond [`DEFAULT_MAX_OUTCOMES_PER_S`] or the server's
    /// `--max-outcomes-per-s`).
    pub outcomes: u64,
}

/// What `{prefix}/status` answers: the run as a whole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ServerStatus {
    /// [`SERVER_STATUS_SCHEMA_VERSION`] (1 and 2 still read).
    pub schema_version: u32,
    /// Campaigns of the run.
    pub campaigns: u64,
    /// Campaigns finished.
    pub campaigns_done: u64,
    /// Rollouts told so far over all campaigns.
    pub evaluations: u64,
    /// Agents whose liveliness token is up.
    pub agents: Vec<String>,
    /// Trials waiting for an agent.
    pub queued: u64,
    /// Trials leased out now.
    pub leased: u64,
    /// Trials leased out now, by agent.
    pub leased_by_agent: std::collections::BTreeMap<String, u64>,
    /// Counters over all campaigns (and refusals that name no campaign).
    pub trials: TrialCounters,
    /// Lease requests refused since this start (an unknown robot, no liveliness token, a
    /// refused agent).
    #[serde(default)]
    pub leases_refused: u64,
    /// Agents refused since an audit caught them (in the run, earlier starts included).
    #[serde(default)]
    pub refused_agents: Vec<String>,
    /// What floods were shed since this start (absent before version 3: none).
    #[serde(default)]
    pub shed: ShedCounts,
}

impl crate::Message for ServerStatus {
    const WHAT: &'static str = "server status";
    const SCHEMA_VERSION: u32 = SERVER_STATUS_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = 1;
    fn schema_version(&self) -> u32 {
        self.schema_version
    }
}

/// `run-summary.json`: what a run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunSummary {
    /// [`TRIAL_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Campaigns run.
    pub campaigns: u64,
    /// Rollouts told over all campaigns.
    pub evaluations: u64,
    /// Counters over the whole run (a restarted server adds its counters to those it resumed).
    pub trials: TrialCounters,
    /// Times the server started on the state folder (1 for a run without restarts).
    pub starts: u64,
    /// Agents seen during the run.
    pub agents_seen: Vec<String>,
    /// Agents refused since an audit caught them.
    #[serde(default)]
    pub refused_agents: Vec<String>,
    /// Wall time of the last start until every campaign was done, s.
    pub wall_s: f64,
}

impl crate::Message for RunSummary {
    const WHAT: &'static str = "run summary";
    const SCHEMA_VERSION: u32 = TRIAL_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = 1;
    fn schema_version(&self) -> u32 {
        self.schema_version
    }
}

/// `run.json` of a state folder: what the run is, so that a restart resumes the same run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunPlan {
    /// [`TRIAL_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Robots, in order (their files are in the state folder's `robots/`).
    pub robots: Vec<String>,
    /// Conditions, in library order.
    pub conditions: Vec<Condition>,
    /// Seed of the run (a campaign is seeded [`crate::campaign_seed`] of it and its case).
    pub seed: u64,
    /// Evaluation budget per campaign.
    pub max_evaluations: u64,
    /// Lease length, ms.
    pub lease_ms: u64,
    /// Weights (w_p, w_a, w_h) of the objective w_p c_p + w_a c_a + w_h c_h the campaigns
    /// minimise; absent: the paper's (100, 0.01, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<[f64; 3]>,
    /// The range [lo, hi] within [0, 2] of the push's time exponent tuned as a third parameter
    /// (lo = hi holds it there); absent: each robot's own, fixed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_exponent: Option<[f64; 2]>,
}

impl crate::Message for RunPlan {
    const WHAT: &'static str = "run plan";
    const SCHEMA_VERSION: u32 = TRIAL_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = 1;
    fn schema_version(&self) -> u32 {
        self.schema_version
    }
    fn validate(&self) -> Result<(), ProtoError> {
        if self.robots.is_empty() {
            return Err(ProtoError::NoItems { what: "the run plan", items: "robots" });
        }
        for r in &self.robots {
            crate::keys::validate_robot_name(r)?;
        }
        for c in &self.conditions {
            c.validate()?;
        }
        positive("max_evaluations", self.max_evaluations as f64, 1e7)?;
        positive("lease_ms", self.lease_ms as f64, 3.6e6)?;
        if let Some(w) = self.weights {
            for v in w {
                in_range("weights", v, 0.0, f64::MAX)?;
            }
            if w.iter().all(|v| *v == 0.0) {
                return Err(ProtoError::Inconsistent { what: "run plan", field: "weights", why: "all zero" });
            }
        }
        if let Some([lo, hi]) = self.time_exponent {
            in_range("time_exponent", lo, 0.0, crate::TIME_EXPONENT_MAX)?;
            in_range("time_exponent", hi, lo, crate::TIME_EXPONENT_MAX)?;
        }
        Ok(())
    }
}

/// One line of a state folder's journal (`journal.jsonl`), written and synced before it takes
/// effect: an accepted outcome, or a generation closed early.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JournalEntry {
    /// An outcome accepted for a trial.
    Outcome {
        /// The accepted outcome.
        outcome: Box<TrialOutcome>,
    },
    /// A campaign's current generation closed at its deadline with the outcomes in so far.
    Close {
        /// The campaign (`robot/condition`).
        campaign: String,
    },
    /// An agent refused from here on (an audit caught it): every outcome it gave in the run is
    /// taken back, the campaigns run from the journal without them.
    RefuseAgent {
        /// The agent id.
        agent: String,
        /// Why (what the audit found).
        reason: String,
    },
}

/// The skill a trial runs, checked against the trial (for agents that cache skills).
pub fn skill_matches(skill: &ConditionSkill, trial: &Trial) -> bool {
    skill.condition.same_as(&trial.condition, 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Message as _;

    #[test]
    fn trial_ids_make_key_chunks_and_robot_files_check_their_hash() {
        let id: TrialId = "pushbot/walking-0-45/run2/7/3".parse().unwrap();
        assert_eq!(id.key_chunk(), "run2~7~3");
        assert_eq!(id.campaign_id().as_str(), "pushbot/walking-0-45");
        let files = RobotFiles::new("pushbot", "name = \"pushbot\"", "<robot/>");
        assert_eq!(files.hash.len(), 64);
        assert_eq!(RobotFiles::from_json(&files.to_json()).unwrap(), files);
        let mut bad = files.clone();
        bad.urdf.push(' ');
        let e = RobotFiles::from_json(&bad.to_json()).unwrap_err().to_string();
        assert!(e.contains("hash does not match"), "{e}");
        // The same texts split differently hash differently.
        assert_ne!(RobotFiles::hash_of("ab", "c"), RobotFiles::hash_of("a", "bc"));
        // The README's example, from Python's hashlib:
        // sha256((2).to_bytes(8, "little") + b"ab" + b"c").hexdigest().
        assert_eq!(RobotFiles::hash_of("ab", "c"), "6d38234db36d6dcc6ff6702b434e13bcdad84fa7a0aed399b15b83a5fe49d721");
    }
}
