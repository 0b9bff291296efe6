//! Campaigns (one CMA-ES run per robot and condition): the status the server publishes on
//! `{prefix}/campaign/{robot}/{condition}` ([`CampaignStatus`]) and the results file an
//! optimisation writes, `campaigns.json` ([`CampaignsFile`] of [`CampaignResult`]s).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::in_range;
use crate::{Condition, Message as _, ProtoError, RolloutOutcome};

/// Version of [`CampaignStatus`].
/// Version 2 (2026-12-18) added the audit's counters (`audited`, `audit_failed`, `retracted`,
/// `rejected.refused_agent`); version 1 is still read (the counters then 0).
pub const CAMPAIGN_STATUS_SCHEMA_VERSION: u32 = 2;
/// Version of [`CampaignsFile`].
pub const CAMPAIGNS_FILE_SCHEMA_VERSION: u32 = 1;

/// Why one CMA-ES run of a campaign stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The campaign's evaluation budget is spent.
    MaxEvaluations,
    /// The run's best cost stalled.
    TolCost,
    /// The run's search distribution shrank below the tolerance.
    TolU,
}

impl StopReason {
    /// The name on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::MaxEvaluations => "max_evaluations",
            StopReason::TolCost => "tol_cost",
            StopReason::TolU => "tol_u",
        }
    }
}

/// Outcomes refused by the server, by kind (none of them changes a campaign).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct RejectCounts {
    /// For a trial the server does not know (never issued, or its campaign closed).
    pub unknown_trial: u64,
    /// Without the secret of a lease of the trial to the agent that sent it (another agent's
    /// id, another lease number, a made-up secret).
    pub not_lease_holder: u64,
    /// A payload that is not a trial outcome (bad JSON, wrong schema version, wrong key).
    pub malformed: u64,
    /// A decoded outcome with impossible values (a NaN or infinite cost, out-of-range theta).
    pub invalid: u64,
    /// From an agent the server refuses since an audit caught it.
    #[serde(default)]
    pub refused_agent: u64,
}

impl RejectCounts {
    /// All refusals.
    pub fn total(&self) -> u64 {
        self.unknown_trial + self.not_lease_holder + self.malformed + self.invalid + self.refused_agent
    }
}

/// Counters of the trials of a campaign (or of a whole server).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct TrialCounters {
    /// Trials handed to agents (re-issues included).
    pub issued: u64,
    /// Outcomes accepted (the first per trial).
    pub completed: u64,
    /// Trials put back in the queue (lease expired, agent gone) and handed out again.
    pub reissued: u64,
    /// Outcomes for a trial that already had one (ignored).
    pub duplicates: u64,
    /// Outcomes refused, by kind.
    pub rejected: RejectCounts,
    /// Trials whose campaign closed without their outcome (must stay 0).
    pub lost: u64,
    /// Accepted outcomes the server ran again itself (the audit) and found as the agent said.
    #[serde(default)]
    pub audited: u64,
    /// Audits whose rerun differed from what the agent said (its agent is refused from then on).
    #[serde(default)]
    pub audit_failed: u64,
    /// Accepted outcomes taken back: those of a refused agent, and those of steps a campaign
    /// ran again after their outcomes were taken back (their trials are issued again).
    #[serde(default)]
    pub retracted: u64,
}

impl TrialCounters {
    /// Adds `other` into these counters.
    pub fn add(&mut self, other: &TrialCounters) {
        self.issued += other.issued;
        self.completed += other.completed;
        self.reissued += other.reissued;
        self.duplicates += other.duplicates;
        self.rejected.unknown_trial += other.rejected.unknown_trial;
        self.rejected.not_lease_holder += other.rejected.not_lease_holder;
        self.rejected.malformed += other.rejected.malformed;
        self.rejected.invalid += other.rejected.invalid;
        self.rejected.refused_agent += other.rejected.refused_agent;
        self.audited += other.audited;
        self.audit_failed += other.audit_failed;
        self.retracted += other.retracted;
        self.lost += other.lost;
    }
}

/// One line for people: `issued N, accepted N, re-issued N, duplicates N, refused N (unknown N,
/// not leased to it N, malformed N, invalid N), lost N`.
impl std::fmt::Display for TrialCounters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.rejected;
        write!(
            f,
            "issued {}, accepted {}, re-issued {}, duplicates {}, refused {} (unknown {}, not leased to it {}, malformed {}, invalid {}, refused agent {}), lost {}, audited {} ({} failed), taken back {}",
            self.issued,
            self.completed,
            self.reissued,
            self.duplicates,
            r.total(),
            r.unknown_trial,
            r.not_lease_holder,
            r.malformed,
            r.invalid,
            r.refused_agent,
            self.lost,
            self.audited,
            self.audit_failed,
            self.retracted
        )
    }
}

/// The best theta of a campaign so far and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BestTheta {
    /// phi, degrees.
    pub phi_deg: f64,
    /// 1/k, m/N.
    pub inv_k: f64,
    /// Its total cost c_t.
    pub cost_total: f64,
    /// Its position error e_p, m (absent for a failed rollout).
    pub pos_error_m: Option<f64>,
    /// Its time exponent, when the campaign tunes it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_exponent: Option<f64>,
}

/// Status of one campaign, published on `{prefix}/campaign/{robot}/{condition}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CampaignStatus {
    /// [`CAMPAIGN_STATUS_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Robot.
    pub robot: String,
    /// Condition.
    pub condition: Condition,
    /// Generations told so far (over all restarts).
    pub generation: u64,
    /// Rollouts so far.
    pub evaluations: u64,
    /// The campaign's evaluation budget.
    pub max_evaluations: u64,
    /// Best theta so far (absent before the first outcome).
    pub best: Option<BestTheta>,
    /// True once the campaign has stopped.
    pub done: bool,
    /// Trial counters.
    pub trials: TrialCounters,
}

impl crate::Message for CampaignStatus {
    const WHAT: &'static str = "campaign status";
    const SCHEMA_VERSION: u32 = CAMPAIGN_STATUS_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = 1;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_robot_name(&self.robot)?;
        self.condition.validate()?;
        if let Some(b) = &self.best {
            in_range("best.phi_deg", b.phi_deg, -crate::PHI_MAX_DEG, crate::PHI_MAX_DEG)?;
            in_range("best.inv_k", b.inv_k, 0.0, 1.0)?;
            in_range("best.cost_total", b.cost_total, 0.0, crate::FAILED_ROLLOUT_COST)?;
        }
        Ok(())
    }
}

/// What one campaign found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CampaignResult {
    /// Campaign `robot/condition`.
    pub campaign: crate::CampaignId,
    /// Best outcome (its phi and 1/k are theta*).
    pub best: RolloutOutcome,
    /// The copy-and-scale outcome (phi = 0, the dynamic-similarity 1/k).
    pub copy_and_scale: RolloutOutcome,
    /// Best cost after each generation.
    pub best_cost_per_generation: Vec<f64>,
    /// Evaluations used.
    pub evaluations: u64,
    /// Why each run stopped (the first run, then each restart).
    pub stopped_by: Vec<StopReason>,
    /// The weights (w_p, w_a, w_h) of the objective the campaign minimised, when not the
    /// paper's: `best` and `best_cost_per_generation` are then by w_p c_p + w_a c_a + w_h c_h
    /// ([`RolloutOutcome::objective`]); `cost_total` stays the paper's c_t.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<[f64; 3]>,
}

/// The seed of the campaign of `robot` at `condition` in a run seeded `run_seed`: the run seed
/// XOR the 64-bit FNV-1a hash of the campaign name `robot/condition` (the condition's canonical
/// name, e.g. `pushbot/walking-0-45`), through one splitmix64 step. It depends on the case
/// only, never on which other cases share the run or their order, so a case gives the same
/// result in any run that contains it.
pub fn campaign_seed(run_seed: u64, robot: &str, condition: &Condition) -> u64 {
    let name = CampaignResult::name_of(robot, condition);
    let fnv = name.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
    splitmix64(&mut (run_seed ^ fnv))
}

/// One step of SplitMix64 (Steele, Lea and Flood): advances `state` by 0x9E3779B97F4A7C15 and
/// returns it mixed. The one mixer of the workspace's seeds (campaign seeds, restart points, the
/// synthetic study's generator), so that each is fixed by this code, not by a dependency.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl CampaignResult {
    /// The campaign name of `robot` at `condition`: `robot/condition`, the text of their
    /// [`crate::CampaignId`] (unchecked: for comparing what a message says).
    pub fn name_of(robot: &str, condition: &Condition) -> String {
        crate::ids::campaign_text(robot, condition)
    }

    /// Checks both outcomes, that they belong to this campaign, and that `best` is no worse
    /// than copy-and-scale.
    pub fn validate(&self) -> Result<(), ProtoError> {
        let check = || -> Result<(), ProtoError> {
            self.best.validate()?;
            self.copy_and_scale.validate()?;
            let inconsistent = |field, why| ProtoError::Inconsistent { what: "campaign", field, why };
            if !self.campaign.is_of(&self.best.robot, &self.best.condition) {
                return Err(inconsistent("campaign", "is not best.robot/best.condition"));
            }
            if self.copy_and_scale.robot != self.best.robot || self.copy_and_scale.condition != self.best.condition {
                return Err(inconsistent("copy_and_scale", "is of another robot or condition"));
            }
            let weights = self.weights.unwrap_or(crate::COST_WEIGHTS);
            if self.best.objective(&weights) > self.copy_and_scale.objective(&weights) {
                return Err(inconsistent("best", "is worse than copy-and-scale by the campaign's objective"));
            }
            if self.evaluations == 0 {
                return Err(inconsistent("evaluations", "is 0"));
            }
            for &c in &self.best_cost_per_generation {
                in_range("best_cost_per_generation", c, 0.0, crate::FAILED_ROLLOUT_COST)?;
            }
            Ok(())
        };
        check().map_err(|e| e.within(format!("campaign {}", self.campaign)))
    }
}

/// `campaigns.json`: every campaign of an optimisation run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CampaignsFile {
    /// [`CAMPAIGNS_FILE_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The run's seed.
    pub seed: u64,
    /// Evaluation budget per campaign.
    pub max_evaluations: u64,
    /// The campaigns, robot by robot in condition order.
    pub campaigns: Vec<CampaignResult>,
    /// Each robot's files as the campaigns ran them: name -> the hash of its robot files
    /// (`RobotFiles::hash_of` of its TOML and URDF), so that serving the campaigns' thetas for a
    /// robot edited since is refused. Absent in files written before 2026-12-24 (not checked).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub robot_hashes: std::collections::BTreeMap<String, String>,
}

impl crate::Message for CampaignsFile {
    const WHAT: &'static str = "campaigns file";
    const SCHEMA_VERSION: u32 = CAMPAIGNS_FILE_SCHEMA_VERSION;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    /// Every campaign valid ([`CampaignResult::validate`]) and none twice.
    fn validate(&self) -> Result<(), ProtoError> {
        for (i, c) in self.campaigns.iter().enumerate() {
            c.validate()?;
            if self.campaigns[..i].iter().any(|o| o.campaign == c.campaign) {
                return Err(ProtoError::Duplicate { what: "campaign", name: c.campaign.to_string() });
            }
        }
        Ok(())
    }
}
