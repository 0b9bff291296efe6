//! The skill server's state snapshot: `snapshot.json` in a run's state folder, written every few
//! seconds and at the end, read when a run starts again on the folder ([`StateSnapshot`]). With
//! the journal (`journal.jsonl`, [`crate::JournalEntry`] lines) after it, it gives back every
//! campaign exactly where it stood: the campaign's step, its CMA-ES state (mean, step size,
//! covariance, evolution paths, the generator's state), every accepted trial and the counters.
//!
//! These types are the file's format, apart from the server's working types (which convert to
//! and from them), so that a change of the server's code changes the file only on purpose: the
//! golden file `proto/tests/golden/state_snapshot.json` shows one, and its version
//! ([`STATE_SNAPSHOT_SCHEMA_VERSION`]) says when it changed. A snapshot of before the version
//! (2026-12-18) has no `schema_version` and is read as version 1.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::Message as _;
use crate::{
    COST_WEIGHTS, CampaignId, Condition, ProtoError, RobotSummary, RolloutOutcome, StopReason, TrialCounters, TrialId,
};

/// Version of [`StateSnapshot`].
/// Version 2 (2026-12-18) added the audit's counters to each campaign's; version 1 is still
/// read (the counters then 0).
pub const STATE_SNAPSHOT_SCHEMA_VERSION: u32 = 2;

/// Design points per normalised parameter, at most: after the copy-and-scale rollout a campaign
/// evaluates the first `min(DESIGN_POINTS_PER_DIM x n, max_evaluations / 5)` Halton points (one
/// step, the same points for every seed: [`Stopping::design_points`]), and its CMA-ES runs start
/// from the best of them in turn. A snapshot of before the design step, whose stopping rules do
/// not say, gets this too.
pub const DESIGN_POINTS_PER_DIM: usize = 24;

/// The server's state: every campaign of the run plan in its order, with its counters and its
/// accepted trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct StateSnapshot {
    /// [`STATE_SNAPSHOT_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Journal entries the snapshot includes (a restart replays the journal after them).
    pub journal_entries: u64,
    /// Every campaign's state, in the run plan's order.
    pub campaigns: Vec<CampaignState>,
    /// Every campaign's trial counters, same order.
    pub counters: Vec<TrialCounters>,
    /// Every campaign's accepted trials, same order, each list sorted.
    pub completed: Vec<Vec<TrialId>>,
    /// Refusals that named no campaign.
    pub unattributed: TrialCounters,
    /// Agents seen during the run.
    pub agents_seen: Vec<String>,
}

/// One campaign's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CampaignState {
    /// The campaign, `robot/condition`.
    pub name: CampaignId,
    /// The robot.
    pub robot: RobotSummary,
    /// The condition.
    pub condition: Condition,
    /// The campaign's seed ([`crate::campaign_seed`] of the run seed and the case).
    pub seed: u64,
    /// Its stopping rules and budget.
    pub stopping: Stopping,
    /// What it searches and minimises (the paper's when absent).
    #[serde(default)]
    pub space: SpaceState,
    /// The copy-and-scale start in normalised parameters u.
    pub u0: Vec<f64>,
    /// Copy-and-scale 1/k, m/N.
    pub k0: f64,
    /// The time exponent of the copy-and-scale trial (none in the paper's space).
    #[serde(default)]
    pub e0: Option<f64>,
    /// The step it is in.
    pub phase: PhaseState,
    /// Where the CMA-ES runs start in turn, best first (empty before the design is in).
    #[serde(default)]
    pub starts: Vec<Vec<f64>>,
    /// The best outcome so far.
    pub best: Option<RolloutOutcome>,
    /// The copy-and-scale outcome, once in.
    pub copy_and_scale: Option<RolloutOutcome>,
    /// The best objective after each closed step.
    pub history: Vec<f64>,
    /// Evaluations told.
    pub used: u64,
    /// Restarts so far (the current CMA-ES run is `run{restarts}`).
    pub restarts: u32,
    /// Steps closed, over all runs.
    pub generations: u64,
    /// Why each finished run stopped.
    pub reasons: Vec<StopReason>,
}

/// A campaign's stopping rules and budget (the default: [`Stopping::default`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Stopping {
    /// Evaluation budget, all runs together.
    pub max_evaluations: u64,
    /// Smallest improvement of a run's best over `stall_generations` that keeps it going.
    pub tol_cost: f64,
    /// Generations over which `tol_cost` is measured.
    pub stall_generations: usize,
    /// Smallest largest standard deviation in normalised parameters that keeps a run going.
    pub tol_u: f64,
    /// Restarts after the first run, at most.
    pub max_restarts: u32,
    /// Design points per normalised parameter, at most ([`DESIGN_POINTS_PER_DIM`]; 0: none, the
    /// first run starts at copy-and-scale, restarts at seeded points).
    #[serde(default = "design_points_per_dim")]
    pub design_per_dim: usize,
}

fn design_points_per_dim() -> usize {
    DESIGN_POINTS_PER_DIM
}

impl Default for Stopping {
    /// 240 evaluations, `tol_cost` 0.5 over 6 generations, `tol_u` 1e-3, 6 restarts,
    /// [`DESIGN_POINTS_PER_DIM`] design points per parameter.
    fn default() -> Self {
        Stopping {
            max_evaluations: 240,
            tol_cost: 0.5,
            stall_generations: 6,
            tol_u: 1e-3,
            max_restarts: 6,
            design_per_dim: DESIGN_POINTS_PER_DIM,
        }
    }
}

impl Stopping {
    /// The default rules with a budget of `max_evaluations` (what `--max-evals` sets, the same
    /// for `optimize`, `run` and its broker, so that they run the same campaigns).
    pub fn with_budget(max_evaluations: u64) -> Stopping {
        Stopping { max_evaluations, ..Stopping::default() }
    }

    /// How many design points a campaign over `n` parameters evaluates:
    /// `min(design_per_dim x n, max_evaluations / 5)`.
    pub fn design_points(&self, n: usize) -> usize {
        (self.design_per_dim * n).min((self.max_evaluations / 5) as usize)
    }
}

/// A campaign's parameter space: the objective's weights and the time exponent's range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SpaceState {
    /// Weights (w_p, w_a, w_h) of c_p, c_a and c_h.
    pub weights: [f64; 3],
    /// The time exponent's range, or none for the robot's own.
    pub time_exponent: Option<[f64; 2]>,
}

impl Default for SpaceState {
    fn default() -> Self {
        SpaceState { weights: COST_WEIGHTS, time_exponent: None }
    }
}

/// The step a campaign is in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub enum PhaseState {
    /// Waiting for the copy-and-scale rollout.
    CopyAndScale {
        /// Its outcome, once in.
        outcome: Option<RolloutOutcome>,
    },
    /// Waiting for the design points' outcomes (`null` for those not in).
    Design {
        /// One per design point.
        outcomes: Vec<Option<RolloutOutcome>>,
    },
    /// A CMA-ES run, waiting for its current generation.
    Run {
        /// The optimiser.
        es: Box<CmaesState>,
        /// One per candidate of the generation (`null` for those not in).
        outcomes: Vec<Option<RolloutOutcome>>,
        /// The run's best objective.
        run_best: f64,
        /// The run's best objective after each of its generations.
        run_history: Vec<f64>,
    },
    /// Stopped.
    Done,
}

/// Settings of one CMA-ES run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CmaesConfig {
    /// The run's name (goes into every candidate id): `{robot}/{condition}/{step}` in a campaign.
    pub campaign: String,
    /// Starting mean, problem coordinates.
    pub x0: Vec<f64>,
    /// Starting step size, problem coordinates (near the middle of the bounds).
    pub sigma0: f64,
    /// Lower and upper bound per coordinate (infinite for none).
    pub bounds: Vec<[f64; 2]>,
    /// Population size (default 4 + floor(3 ln n)).
    pub lambda: Option<usize>,
    /// Seed.
    pub seed: u64,
}

/// A CMA-ES optimiser's whole state (Hansen's tutorial's names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CmaesState {
    /// Its settings.
    pub config: CmaesConfig,
    /// Dimension.
    pub n: usize,
    /// Population size.
    pub lambda: usize,
    /// Recombination weights (mu of them).
    pub weights: Vec<f64>,
    /// Variance-effective selection mass.
    pub mu_eff: f64,
    /// Step-size path's learning rate.
    pub c_sigma: f64,
    /// Step-size damping.
    pub d_sigma: f64,
    /// Covariance path's learning rate.
    pub c_c: f64,
    /// Rank-one update's learning rate.
    pub c_1: f64,
    /// Rank-mu update's learning rate.
    pub c_mu: f64,
    /// E||N(0, I)||.
    pub chi_n: f64,
    /// Mean in internal coordinates.
    pub mean: Vec<f64>,
    /// Step size.
    pub sigma: f64,
    /// Covariance, n x n row by row.
    pub cov: Vec<f64>,
    /// Step-size evolution path.
    pub p_sigma: Vec<f64>,
    /// Covariance evolution path.
    pub p_c: Vec<f64>,
    /// Current generation.
    pub generation: u64,
    /// The generator's state.
    pub rng: RngState,
    /// The current generation's internal points and their values (`null` until told).
    pub pending: Vec<(Vec<f64>, Option<f64>)>,
    /// Evaluations told.
    pub evaluations: u64,
    /// The best point (internal coordinates) and its value.
    pub best: Option<(Vec<f64>, f64)>,
}

/// A xoshiro256** generator's state and its spare normal deviate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RngState {
    /// The four state words.
    pub s: [u64; 4],
    /// The second deviate of the last Box-Muller pair, if unused.
    pub spare_normal: Option<f64>,
}

impl crate::Message for StateSnapshot {
    const WHAT: &'static str = "state snapshot";
    const SCHEMA_VERSION: u32 = STATE_SNAPSHOT_SCHEMA_VERSION;
    const OLDEST_SCHEMA_VERSION: u32 = 1;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    /// One list of counters and accepted trials per campaign, no campaign twice, each campaign's
    /// name its robot and condition, each accepted trial of its campaign, each outcome valid and
    /// each optimiser's vectors of its dimension.
    fn validate(&self) -> Result<(), ProtoError> {
        let bad = |field, why| ProtoError::Inconsistent { what: "state snapshot", field, why };
        let n = self.campaigns.len();
        if self.counters.len() != n {
            return Err(bad("counters", "are not one per campaign"));
        }
        if self.completed.len() != n {
            return Err(bad("completed", "is not one list per campaign"));
        }
        for (i, (c, done)) in self.campaigns.iter().zip(&self.completed).enumerate() {
            let within =
                |cause| ProtoError::In { part: format!("campaigns[{i}] ({})", c.name), cause: Box::new(cause) };
            if self.campaigns[..i].iter().any(|o| o.name == c.name) {
                return Err(ProtoError::Duplicate { what: "campaign", name: c.name.to_string() });
            }
            c.validate().map_err(within)?;
            if done.iter().any(|t| *t.campaign_id() != c.name) {
                return Err(within(bad("completed", "holds a trial of another campaign")));
            }
        }
        Ok(())
    }
}

impl CampaignState {
    /// Its name is its robot and condition; its outcomes are valid; its optimiser is whole.
    pub fn validate(&self) -> Result<(), ProtoError> {
        let bad = |field, why| ProtoError::Inconsistent { what: "campaign state", field, why };
        if !self.name.is_of(&self.robot.name, &self.condition) {
            return Err(bad("name", "is not robot.name/condition"));
        }
        let outcomes: Vec<&RolloutOutcome> = match &self.phase {
            PhaseState::CopyAndScale { outcome } => outcome.iter().collect(),
            PhaseState::Design { outcomes } | PhaseState::Run { outcomes, .. } => outcomes.iter().flatten().collect(),
            PhaseState::Done => Vec::new(),
        };
        for o in outcomes.into_iter().chain(&self.best).chain(&self.copy_and_scale) {
            o.validate()?;
        }
        if let PhaseState::Run { es, outcomes, .. } = &self.phase {
            es.validate()?;
            if outcomes.len() != es.pending.len() {
                return Err(bad("phase", "has not one outcome slot per candidate of the generation"));
            }
            if es.n != self.u0.len() {
                return Err(bad("phase", "has an optimiser of another dimension than u0"));
            }
        }
        Ok(())
    }
}

impl CmaesState {
    /// Every vector of dimension n, the covariance n x n, at most lambda weights (the bounds may
    /// be fewer or more: a missing bound is none, extra ones are ignored).
    pub fn validate(&self) -> Result<(), ProtoError> {
        let bad = |field, why| ProtoError::Inconsistent { what: "CMA-ES state", field, why };
        let n = self.n;
        if n == 0 {
            return Err(bad("n", "is 0"));
        }
        for (field, len) in [
            ("mean", self.mean.len()),
            ("p_sigma", self.p_sigma.len()),
            ("p_c", self.p_c.len()),
            ("config.x0", self.config.x0.len()),
        ] {
            if len != n {
                return Err(bad(field, "is not of dimension n"));
            }
        }
        if self.cov.len() != n * n {
            return Err(bad("cov", "is not n x n"));
        }
        if self.weights.is_empty() || self.weights.len() > self.lambda {
            return Err(bad("weights", "are not 1 to lambda"));
        }
        if self.pending.iter().any(|(x, _)| x.len() != n) || self.best.as_ref().is_some_and(|(x, _)| x.len() != n) {
            return Err(bad("pending", "holds a point not of dimension n"));
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(bad("sigma", "is not a positive number"));
        }
        Ok(())
    }
}
