//! One CMA-ES campaign per (robot, condition) on theta = (phi, 1/k), as an ask/tell state
//! machine ([`Campaign`]) that any evaluator drives: local threads (`LocalEvaluator` through
//! [`run_campaign`]) or agents over the network.
//!
//! The optimiser works on normalised parameters u in [-1, 1]^2 (so one step size fits both
//! phi in degrees and 1/k in m/N), mapped linearly onto the robot's bounds. Start: copy-and-scale
//! (phi = 0 and 1/k by dynamic similarity, [`pushoff_skill::retarget::copy_and_scale`]); sigma0 =
//! 0.3 in u, CMA-ES's default population (6 for two parameters). A run stops when the best cost
//! of that run improved by less than `tol_cost` over its last `stall_generations`, or its largest
//! standard deviation in u falls below `tol_u`; the campaign then restarts (IPOP: the cost over
//! phi has several basins, e.g. near -90 and +90 degrees) from a seeded uniform point in u with
//! sigma0 [`RESTART_SIGMA0`] and twice the previous population, capped so that three
//! generations fit in what is left of the budget ([`run_config`]), until `max_evaluations` are
//! spent or `max_restarts` are done. The campaign's result is the best rollout of all its runs.
//! A campaign's seed comes from the run seed and its case ([`pushoff_proto::campaign_seed`]).
//!
//! Outcomes may arrive in any order; a step (the copy-and-scale rollout, then each generation) is
//! processed when all its outcomes are in (or it is closed early), in candidate order, so the
//! result depends on the outcomes only, never on their arrival order. The whole state is
//! serialisable: a checkpoint after every tell resumes exactly.

use pushoff_proto::snapshot::{CampaignState, PhaseState, SpaceState};
use pushoff_proto::{
    COST_WEIGHTS, CampaignId, CampaignResult, Condition, ConditionSkill, ProtoError, RobotSummary, RolloutOutcome,
    Step, StepId, StopReason, TIME_EXPONENT_MAX, TrialId,
};
use serde::{Deserialize, Serialize};

use crate::cmaes::{Cmaes, CmaesConfig, TellError};

/// One trial a campaign asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSpec {
    /// The trial (campaign step, generation, index); a re-issued trial keeps it.
    pub id: TrialId,
    /// phi, degrees.
    pub phi_deg: f64,
    /// 1/k, m/N.
    pub inv_k: f64,
    /// The push's time exponent, when the campaign's space holds it ([`ParameterSpace`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_exponent: Option<f64>,
}

/// What a campaign searches and what it minimises: theta = (phi, 1/k) always; the push's time
/// exponent e as a third parameter when `time_exponent` is a range lo < hi (held at lo when lo
/// = hi; each robot's own when absent); the objective `w_p c_p + w_a c_a + w_h c_h` with
/// `weights`. The paper's space (the default) is (phi, 1/k) and c_t.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParameterSpace {
    /// Weights (w_p, w_a, w_h) of c_p, c_a and c_h.
    pub weights: [f64; 3],
    /// The range of the time exponent, or `None` for the robot's own.
    pub time_exponent: Option<[f64; 2]>,
}

impl Default for ParameterSpace {
    fn default() -> Self {
        ParameterSpace { weights: COST_WEIGHTS, time_exponent: None }
    }
}

/// Why a parameter space was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpaceError {
    /// A weight that is negative or not finite, or all of them zero.
    #[error("weights {0:?}: each must be a finite number >= 0, and one above 0")]
    Weights([f64; 3]),
    /// A time exponent range out of [0, 2] or upside down.
    #[error("time exponent range {0:?}: expected lo <= hi within [0, {TIME_EXPONENT_MAX}]")]
    TimeExponent([f64; 2]),
}

impl ParameterSpace {
    /// The space of a run plan's `weights` and `time_exponent` (absent: the paper's).
    pub fn of_plan(weights: Option<[f64; 3]>, time_exponent: Option<[f64; 2]>) -> ParameterSpace {
        ParameterSpace { weights: weights.unwrap_or(COST_WEIGHTS), time_exponent }
    }

    /// Checks the weights and the range.
    pub fn check(&self) -> Result<(), SpaceError> {
        let w = self.weights;
        if w.iter().any(|v| !v.is_finite() || *v < 0.0) || w.iter().all(|v| *v == 0.0) {
            return Err(SpaceError::Weights(w));
        }
        if let Some(r) = self.time_exponent
            && !(r[0].is_finite() && r[1].is_finite() && 0.0 <= r[0] && r[0] <= r[1] && r[1] <= TIME_EXPONENT_MAX)
        {
            return Err(SpaceError::TimeExponent(r));
        }
        Ok(())
    }

    /// True for the paper's space.
    pub fn is_papers(&self) -> bool {
        *self == ParameterSpace::default()
    }

    /// The weights when not the paper's (for [`CampaignResult::weights`]).
    pub fn custom_weights(&self) -> Option<[f64; 3]> {
        (self.weights != COST_WEIGHTS).then_some(self.weights)
    }

    /// The free range of the time exponent (lo < hi), if it is a parameter.
    fn free_exponent(&self) -> Option<[f64; 2]> {
        self.time_exponent.filter(|[lo, hi]| lo < hi)
    }

    /// Normalised parameters: 2, or 3 with a free time exponent.
    pub fn dim(&self) -> usize {
        if self.free_exponent().is_some() { 3 } else { 2 }
    }

    /// The objective of an outcome ([`RolloutOutcome::objective`] with the weights).
    pub fn objective(&self, o: &RolloutOutcome) -> f64 {
        o.objective(&self.weights)
    }

    /// The time exponent of the copy-and-scale trial, for a robot whose own is `own`: the own
    /// clamped into the range, or none without a range.
    fn start_exponent(&self, own: f64) -> Option<f64> {
        self.time_exponent.map(|[lo, hi]| own.clamp(lo, hi))
    }

    /// The parameters of normalised `u`: theta linear on the robot's bounds
    /// (phi in [-90, 90], 1/k in [0, `inv_k_max`]), e linear on its range.
    fn trial_of_u(&self, u: &[f64], inv_k_max: f64, id: TrialId) -> TrialSpec {
        let (phi_deg, inv_k) = theta_of_u(u, inv_k_max);
        let time_exponent = match (self.free_exponent(), self.time_exponent) {
            (Some([lo, hi]), _) => Some(lo + 0.5 * (u[2] + 1.0) * (hi - lo)),
            (None, Some([lo, _])) => Some(lo),
            (None, None) => None,
        };
        TrialSpec { id, phi_deg, inv_k, time_exponent }
    }

    /// The normalised start: copy-and-scale's theta, and the start exponent.
    fn u_start(&self, inv_k: f64, inv_k_max: f64, own: f64) -> Vec<f64> {
        let mut u = u_of_copy_and_scale(inv_k, inv_k_max).to_vec();
        if let Some([lo, hi]) = self.free_exponent() {
            u.push(2.0 * (own.clamp(lo, hi) - lo) / (hi - lo) - 1.0);
        }
        u
    }
}

/// Why a campaign or its evaluator failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// An outcome the campaign did not ask for (or for a step already closed).
    #[error("campaign {campaign}: {cause}")]
    Tell {
        /// The campaign.
        campaign: String,
        /// Why the optimiser refused it.
        cause: TellError,
    },
    /// An outcome of another robot, condition or theta than the trial's.
    #[error("campaign {campaign}: outcome for trial {trial} does not match it ({field})")]
    Mismatch {
        /// The campaign.
        campaign: String,
        /// The trial.
        trial: String,
        /// The field that differs.
        field: &'static str,
    },
    /// A campaign of a robot whose name is not a valid robot name.
    #[error("a campaign of robot {robot:?}: {cause}")]
    BadRobotName {
        /// The name.
        robot: String,
        /// What is wrong with it.
        cause: ProtoError,
    },
    /// The evaluator has no such robot.
    #[error("the evaluator has no robot {robot:?}")]
    UnknownRobot {
        /// The robot asked for.
        robot: String,
    },
    /// The evaluator returned another number of outcomes than trials.
    #[error("the evaluator returned {got} outcomes for {asked} trials")]
    Count {
        /// Trials asked.
        asked: usize,
        /// Outcomes returned.
        got: usize,
    },
    /// The evaluator stopped before the trials were done (shutdown).
    #[error("the evaluator stopped: {why}")]
    Stopped {
        /// Why.
        why: &'static str,
    },
}

/// Runs trials of a robot.
pub trait Evaluator {
    /// Outcomes of `trials` of `skill` on the robot named `robot`, in order.
    fn evaluate(
        &self,
        robot: &str,
        skill: &ConditionSkill,
        trials: &[TrialSpec],
    ) -> Result<Vec<RolloutOutcome>, CampaignError>;
}

/// Stopping rules: the snapshot's type, one for the campaign and the file
/// ([`pushoff_proto::snapshot::Stopping`]).
pub use pushoff_proto::snapshot::Stopping;

/// After a generation of a run that has used `used` evaluations of the campaign (restarts
/// included), whose best per generation is `run_history` and best `run_best`, with largest
/// standard deviation `max_std` in u, the smallest population a restart runs with `lambda`,
/// after `restarts` restarts, under `rules`: `None` to go on, else why the run stopped and
/// whether the campaign restarts.
pub(crate) fn verdict(
    rules: &Stopping,
    used: u64,
    run_history: &[f64],
    run_best: f64,
    max_std: f64,
    lambda: usize,
    restarts: u32,
) -> Option<(StopReason, bool)> {
    let reason = if used >= rules.max_evaluations {
        StopReason::MaxEvaluations
    } else if run_history.len() > rules.stall_generations
        && run_history[run_history.len() - 1 - rules.stall_generations] - run_best < rules.tol_cost
    {
        StopReason::TolCost
    } else if max_std < rules.tol_u {
        StopReason::TolU
    } else {
        return None;
    };
    // A restart needs room for a few generations.
    let restart = reason != StopReason::MaxEvaluations
        && restarts < rules.max_restarts
        && used + 3 * lambda as u64 <= rules.max_evaluations;
    Some((reason, restart))
}

/// theta = (phi in [-90, 90] deg, 1/k in [0, `inv_k_max`]) of the first two normalised
/// coordinates u in [-1, 1] (linear on the bounds).
pub(crate) fn theta_of_u(u: &[f64], inv_k_max: f64) -> (f64, f64) {
    (90.0 * u[0], 0.5 * (u[1] + 1.0) * inv_k_max)
}

/// The normalised coordinates of (phi = 0, `inv_k`): the copy-and-scale start.
pub(crate) fn u_of_copy_and_scale(inv_k: f64, inv_k_max: f64) -> [f64; 2] {
    [0.0, 2.0 * inv_k / inv_k_max - 1.0]
}

/// Step size of a restart in u (the first run starts at copy-and-scale with 0.3): a restart
/// looks for another basin, so it searches wider.
pub const RESTART_SIGMA0: f64 = 0.5;
/// Step size of the first run in u.
pub const SIGMA0: f64 = 0.3;

/// CMA-ES's default population for `n` parameters, `4 + floor(3 ln n)`.
pub(crate) fn default_lambda(n: usize) -> usize {
    4 + (3.0 * (n as f64).ln()).floor() as usize
}

/// The CMA-ES run number `restarts` of a campaign seeded `seed` over `n` normalised parameters,
/// its candidates named `name`, `used` evaluations spent of `max_evaluations`: the first from
/// `u0` with sigma0 [`SIGMA0`] and the default population; restart k from a seeded uniform point
/// ([`restart_point`]) with sigma0 [`RESTART_SIGMA0`] and the default population times 2^k
/// (IPOP), capped at a third of the evaluations left and never below the default.
pub(crate) fn run_config(
    name: String,
    seed: u64,
    restarts: u32,
    (u0, starts): (&[f64], &[Vec<f64>]),
    used: u64,
    max_evaluations: u64,
) -> CmaesConfig {
    let n = u0.len();
    let base = default_lambda(n);
    let grown = base.saturating_mul(1usize << restarts.min(16));
    let room = (max_evaluations.saturating_sub(used) / 3) as usize;
    let lambda = grown.min(room).max(base);
    let (x0, sigma0, lambda) = match starts.get(restarts as usize) {
        Some(start) => (start.clone(), DESIGN_SIGMA0, lambda),
        None if restarts == 0 => (u0.to_vec(), SIGMA0, base),
        None => (restart_point(seed, restarts, n), RESTART_SIGMA0, lambda),
    };
    CmaesConfig {
        campaign: name,
        x0,
        sigma0,
        bounds: vec![[-1.0, 1.0]; n],
        lambda: Some(lambda),
        seed: seed.wrapping_add(u64::from(restarts)),
    }
}

/// A seeded uniform point in [-0.9, 0.9]^n for restart `k` of the campaign seeded `seed`
/// (splitmix64), so that restarts are reproducible; its first two coordinates do not depend on
/// `n`.
pub(crate) fn restart_point(seed: u64, k: u32, n: usize) -> Vec<f64> {
    let mut z = seed ^ (u64::from(k).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut next = || (pushoff_proto::splitmix64(&mut z) >> 11) as f64 / (1u64 << 53) as f64;
    (0..n).map(|_| 1.8 * next() - 0.9).collect()
}

/// Step size in u of a run that starts at a design point (48 points of a plane lie about 0.26
/// apart: a run looks around its point, the next run starts at another).
pub const DESIGN_SIGMA0: f64 = 0.2;

/// The radical inverse of `i` in base `b` (the Halton sequence's coordinate), in [0, 1).
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let (mut x, mut f) = (0.0, 1.0 / b as f64);
    while i > 0 {
        x += (i % b) as f64 * f;
        i /= b;
        f /= b as f64;
    }
    x
}

/// The space-filling design of a campaign over `n` normalised parameters (at most 3): the Halton
/// points 1 to `count` in bases 2, 3, 5, scaled into [-0.9, 0.9]^n. No seed: every run of a case
/// evaluates the same points.
pub fn design_points(n: usize, count: usize) -> Vec<Vec<f64>> {
    const BASES: [u64; 3] = [2, 3, 5];
    (1..=count as u64).map(|i| BASES.iter().take(n).map(|&b| 1.8 * radical_inverse(i, b) - 0.9).collect()).collect()
}

/// Where a campaign stands.
#[derive(Debug, Clone, PartialEq)]
enum Phase {
    /// Waiting for the copy-and-scale rollout.
    CopyAndScale { outcome: Option<RolloutOutcome> },
    /// Waiting for the outcomes of the design points ([`design_points`]).
    Design { outcomes: Vec<Option<RolloutOutcome>> },
    /// A CMA-ES run (`restarts` numbers it), waiting for the outcomes of its current generation.
    Run { es: Box<Cmaes>, outcomes: Vec<Option<RolloutOutcome>>, run_best: f64, run_history: Vec<f64> },
    /// Stopped.
    Done,
}

/// What a tell did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Told {
    /// Stored; its step waits for more outcomes.
    Stored,
    /// Its step closed (the best cost may have improved: see [`Campaign::best`]).
    StepClosed {
        /// Whether the best outcome improved.
        improved: bool,
    },
}

/// One campaign as a state machine: [`Campaign::pending`] the trials of the current step,
/// [`Campaign::tell`] their outcomes (any order), [`Campaign::close_step`] at a deadline. Its
/// whole state is written and read as a snapshot's [`CampaignState`] ([`Campaign::to_state`],
/// [`Campaign::from_state`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    /// Campaign id `robot/condition`.
    name: CampaignId,
    /// The robot.
    pub robot: RobotSummary,
    /// The condition.
    pub condition: Condition,
    seed: u64,
    stopping: Stopping,
    /// What it searches and minimises.
    space: ParameterSpace,
    /// Starting point in u.
    u0: Vec<f64>,
    /// Copy-and-scale 1/k.
    k0: f64,
    /// The time exponent of the copy-and-scale trial (none in the paper's space).
    e0: Option<f64>,
    phase: Phase,
    /// Where the CMA-ES runs start, in turn: the copy-and-scale point and the design points,
    /// best first (empty before the design is in, and in a campaign of an older snapshot).
    starts: Vec<Vec<f64>>,
    best: Option<RolloutOutcome>,
    copy_and_scale: Option<RolloutOutcome>,
    history: Vec<f64>,
    used: u64,
    restarts: u32,
    generations: u64,
    reasons: Vec<StopReason>,
}

impl Campaign {
    /// A campaign of `robot` on `skill`, seeded `seed` (a run seeds it
    /// [`pushoff_proto::campaign_seed`] of its seed and the case).
    pub fn new(
        robot: &RobotSummary,
        skill: &ConditionSkill,
        seed: u64,
        stopping: &Stopping,
    ) -> Result<Campaign, ProtoError> {
        Campaign::in_space(robot, skill, seed, stopping, ParameterSpace::default())
    }

    /// A campaign over `space` (checked by the caller: [`ParameterSpace::check`]); refused when
    /// the robot's name or the skill's condition cannot name a campaign.
    pub fn in_space(
        robot: &RobotSummary,
        skill: &ConditionSkill,
        seed: u64,
        stopping: &Stopping,
        space: ParameterSpace,
    ) -> Result<Campaign, ProtoError> {
        let name = CampaignId::new(robot.name.parse()?, skill.condition)?;
        let theta = pushoff_skill::retarget::copy_and_scale(robot, skill);
        let k0 = theta.inv_k;
        Ok(Campaign {
            name,
            robot: robot.clone(),
            condition: skill.condition,
            seed,
            stopping: *stopping,
            space,
            u0: space.u_start(k0, robot.inv_k_max, robot.time_exponent),
            k0,
            e0: space.start_exponent(robot.time_exponent),
            phase: Phase::CopyAndScale { outcome: None },
            starts: Vec::new(),
            best: None,
            copy_and_scale: None,
            history: Vec::new(),
            used: 0,
            restarts: 0,
            generations: 0,
            reasons: Vec::new(),
        })
    }

    /// The campaign's id, `robot/condition`.
    pub fn id(&self) -> &CampaignId {
        &self.name
    }

    /// The whole state, as a snapshot holds it.
    pub fn to_state(&self) -> CampaignState {
        let phase = match &self.phase {
            Phase::CopyAndScale { outcome } => PhaseState::CopyAndScale { outcome: outcome.clone() },
            Phase::Design { outcomes } => PhaseState::Design { outcomes: outcomes.clone() },
            Phase::Run { es, outcomes, run_best, run_history } => PhaseState::Run {
                es: Box::new(es.to_state()),
                outcomes: outcomes.clone(),
                run_best: *run_best,
                run_history: run_history.clone(),
            },
            Phase::Done => PhaseState::Done,
        };
        CampaignState {
            name: self.name.clone(),
            robot: self.robot.clone(),
            condition: self.condition,
            seed: self.seed,
            stopping: self.stopping,
            space: SpaceState { weights: self.space.weights, time_exponent: self.space.time_exponent },
            u0: self.u0.clone(),
            k0: self.k0,
            e0: self.e0,
            phase,
            starts: self.starts.clone(),
            best: self.best.clone(),
            copy_and_scale: self.copy_and_scale.clone(),
            history: self.history.clone(),
            used: self.used,
            restarts: self.restarts,
            generations: self.generations,
            reasons: self.reasons.clone(),
        }
    }

    /// The campaign of a snapshot's state (checked: [`CampaignState::validate`]); it goes on
    /// exactly where the one that wrote it stood.
    pub fn from_state(c: CampaignState) -> Result<Campaign, ProtoError> {
        c.validate()?;
        let phase = match c.phase {
            PhaseState::CopyAndScale { outcome } => Phase::CopyAndScale { outcome },
            PhaseState::Design { outcomes } => Phase::Design { outcomes },
            PhaseState::Run { es, outcomes, run_best, run_history } => {
                Phase::Run { es: Box::new(Cmaes::from_state(*es)?), outcomes, run_best, run_history }
            }
            PhaseState::Done => Phase::Done,
        };
        Ok(Campaign {
            name: c.name,
            robot: c.robot,
            condition: c.condition,
            seed: c.seed,
            stopping: c.stopping,
            space: ParameterSpace { weights: c.space.weights, time_exponent: c.space.time_exponent },
            u0: c.u0,
            k0: c.k0,
            e0: c.e0,
            phase,
            starts: c.starts,
            best: c.best,
            copy_and_scale: c.copy_and_scale,
            history: c.history,
            used: c.used,
            restarts: c.restarts,
            generations: c.generations,
            reasons: c.reasons,
        })
    }

    fn copy_id(&self) -> TrialId {
        TrialId::new(self.name.step(Step::CopyAndScale), 0, 0)
    }

    /// The design points of this campaign.
    fn design(&self) -> Vec<Vec<f64>> {
        design_points(self.u0.len(), self.stopping.design_points(self.u0.len()))
    }

    fn design_name(&self) -> StepId {
        self.name.step(Step::Design)
    }

    fn run_name(&self) -> StepId {
        self.name.step(Step::Run(self.restarts))
    }

    /// The trials of the current step not told yet (none once done). Asking again gives the same
    /// trials with the same ids until their step closes.
    pub fn pending(&mut self) -> Vec<TrialSpec> {
        let (copy_id, k0, e0, space, k_max) = (self.copy_id(), self.k0, self.e0, self.space, self.robot.inv_k_max);
        if let Phase::Design { outcomes } = &self.phase {
            let campaign = self.design_name();
            return self
                .design()
                .iter()
                .enumerate()
                .filter(|(i, _)| outcomes.get(*i).is_some_and(Option::is_none))
                .map(|(index, u)| space.trial_of_u(u, k_max, TrialId::new(campaign.clone(), 0, index)))
                .collect();
        }
        let run = self.run_name();
        match &mut self.phase {
            Phase::CopyAndScale { outcome: None } => {
                vec![TrialSpec { id: copy_id, phi_deg: 0.0, inv_k: k0, time_exponent: e0 }]
            }
            Phase::CopyAndScale { .. } | Phase::Design { .. } | Phase::Done => Vec::new(),
            Phase::Run { es, outcomes, .. } => {
                let cands = es.ask();
                cands
                    .into_iter()
                    .filter(|c| outcomes.get(c.id.index).is_some_and(Option::is_none))
                    .map(|c| space.trial_of_u(&c.x, k_max, TrialId::new(run.clone(), c.id.generation, c.id.index)))
                    .collect()
            }
        }
    }

    /// Whether `id` is a trial of the current step that has no outcome yet.
    pub fn is_pending(&self, id: &TrialId) -> bool {
        match &self.phase {
            Phase::CopyAndScale { outcome: None } => *id == self.copy_id(),
            Phase::Design { outcomes } => {
                id.campaign == self.design_name()
                    && id.generation == 0
                    && outcomes.get(id.index).is_some_and(Option::is_none)
            }
            Phase::Run { es, outcomes, .. } => {
                id.campaign == self.run_name()
                    && id.generation == es.generation()
                    && outcomes.get(id.index).is_some_and(Option::is_none)
            }
            _ => false,
        }
    }

    /// Records the outcome of trial `id`; when that completes its step, the step is processed.
    pub fn tell(&mut self, id: &TrialId, outcome: RolloutOutcome) -> Result<Told, CampaignError> {
        let mismatch =
            |field| CampaignError::Mismatch { campaign: self.name.to_string(), trial: id.to_string(), field };
        if outcome.robot != self.robot.name {
            return Err(mismatch("robot"));
        }
        if !outcome.condition.same_as(&self.condition, 1e-9) {
            return Err(mismatch("condition"));
        }
        if !self.is_pending(id) {
            let generation = match &self.phase {
                Phase::Run { es, .. } => es.generation(),
                _ => 0,
            };
            let cause = TellError::NotPending { generation: id.generation, index: id.index, current: generation };
            return Err(CampaignError::Tell { campaign: self.name.to_string(), cause });
        }
        match &mut self.phase {
            Phase::CopyAndScale { outcome: slot } => *slot = Some(outcome),
            Phase::Design { outcomes } | Phase::Run { outcomes, .. } => outcomes[id.index] = Some(outcome),
            Phase::Done => {}
        }
        if self.step_complete() { Ok(Told::StepClosed { improved: self.close()? }) } else { Ok(Told::Stored) }
    }

    fn step_complete(&self) -> bool {
        match &self.phase {
            Phase::CopyAndScale { outcome } => outcome.is_some(),
            Phase::Design { outcomes } | Phase::Run { outcomes, .. } => outcomes.iter().all(Option::is_some),
            Phase::Done => false,
        }
    }

    /// Closes the current generation at a deadline when at least `min_fraction` of it is in (the
    /// missing trials are dropped); true when it closed, false when too few are in or the step
    /// is the copy-and-scale rollout, which cannot close without its outcome.
    pub fn close_step(&mut self, min_fraction: f64) -> Result<bool, CampaignError> {
        let (Phase::Design { outcomes } | Phase::Run { outcomes, .. }) = &self.phase else { return Ok(false) };
        let told = outcomes.iter().filter(|o| o.is_some()).count();
        let need = ((min_fraction * outcomes.len() as f64).ceil() as usize).max(2);
        if told < need {
            return Ok(false);
        }
        self.close()?;
        Ok(true)
    }

    /// Processes the current step with the outcomes in; true when the best improved.
    fn close(&mut self) -> Result<bool, CampaignError> {
        let space = self.space;
        let score = |o: &Option<RolloutOutcome>| o.as_ref().map_or(f64::INFINITY, |b| space.objective(b));
        let before = score(&self.best);
        match std::mem::replace(&mut self.phase, Phase::Done) {
            Phase::CopyAndScale { outcome: Some(o) } => {
                self.used = 1;
                self.best = Some(o.clone());
                self.copy_and_scale = Some(o);
                let n = self.design().len();
                self.phase = if n == 0 { self.new_run() } else { Phase::Design { outcomes: vec![None; n] } };
            }
            Phase::Design { outcomes } => {
                // The starts, best first: copy-and-scale's point and every design point told
                // (a tie keeps the earlier; a point dropped at a deadline is no start).
                let copy = self.copy_and_scale.as_ref().map_or(f64::INFINITY, |o| space.objective(o));
                let mut ranked = vec![(copy, self.u0.clone())];
                for (u, o) in self.design().into_iter().zip(outcomes) {
                    let Some(o) = o else { continue };
                    self.used += 1;
                    let f = space.objective(&o);
                    if self.best.as_ref().is_none_or(|b| f < space.objective(b)) {
                        self.best = Some(o);
                    }
                    ranked.push((f, u));
                }
                ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
                self.starts = ranked.into_iter().map(|(_, u)| u).collect();
                self.generations += 1;
                self.history.push(score(&self.best));
                self.phase = self.new_run();
            }
            Phase::Run { mut es, outcomes, mut run_best, mut run_history } => {
                let cands = es.ask();
                let n_in = outcomes.iter().filter(|o| o.is_some()).count();
                let complete = n_in == outcomes.len();
                for (c, o) in cands.iter().zip(outcomes) {
                    let Some(o) = o else { continue };
                    self.used += 1;
                    // Finite: failed rollouts carry FAILED_ROLLOUT_COST, and outcomes are
                    // validated where they enter.
                    let f = space.objective(&o);
                    run_best = run_best.min(f);
                    if self.best.as_ref().is_none_or(|b| f < space.objective(b)) {
                        self.best = Some(o.clone());
                    }
                    es.tell(&c.id, f)
                        .map_err(|cause| CampaignError::Tell { campaign: self.name.to_string(), cause })?;
                }
                if !complete {
                    es.close_generation(0.0)
                        .map_err(|cause| CampaignError::Tell { campaign: self.name.to_string(), cause })?;
                }
                self.generations += 1;
                self.history.push(score(&self.best));
                run_history.push(run_best);
                self.phase = self.after_generation(es, run_best, run_history);
            }
            other => self.phase = other,
        }
        Ok(score(&self.best) < before)
    }

    /// A fresh CMA-ES run: run k from the k-th best start ([`Campaign::starts`]), from a seeded
    /// point once the starts are used up.
    fn new_run(&self) -> Phase {
        // Each run names its candidates apart: (campaign/run, generation, index).
        let config = run_config(
            self.run_name().to_string(),
            self.seed,
            self.restarts,
            (&self.u0, &self.starts),
            self.used,
            self.stopping.max_evaluations,
        );
        let mut es = Cmaes::new(config);
        let n = es.ask().len();
        // No cost exceeds FAILED_ROLLOUT_COST (outcomes are validated), so it starts the minimum
        // as infinity would, and stays finite: a snapshot taken now must encode it (JSON has no
        // infinity; serde_json would write null and the restart could not read it back).
        let run_best = pushoff_proto::FAILED_ROLLOUT_COST;
        Phase::Run { es: Box::new(es), outcomes: vec![None; n], run_best, run_history: Vec::new() }
    }

    /// The stopping rules after a generation: go on, restart or stop.
    fn after_generation(&mut self, mut es: Box<Cmaes>, run_best: f64, run_history: Vec<f64>) -> Phase {
        let verdict = verdict(
            &self.stopping,
            self.used,
            &run_history,
            run_best,
            es.max_std(),
            default_lambda(self.u0.len()),
            self.restarts,
        );
        let Some((reason, restart)) = verdict else {
            let n = es.ask().len();
            return Phase::Run { es, outcomes: vec![None; n], run_best, run_history };
        };
        self.reasons.push(reason);
        if !restart {
            return Phase::Done;
        }
        self.restarts += 1;
        self.new_run()
    }

    /// What the campaign searches and minimises.
    pub fn space(&self) -> &ParameterSpace {
        &self.space
    }

    /// True once the campaign has stopped.
    pub fn is_done(&self) -> bool {
        matches!(self.phase, Phase::Done)
    }

    /// The best outcome so far.
    pub fn best(&self) -> Option<&RolloutOutcome> {
        self.best.as_ref()
    }

    /// Rollouts told so far.
    pub fn evaluations(&self) -> u64 {
        self.used
    }

    /// Generations closed so far (over all runs).
    pub fn generations(&self) -> u64 {
        self.generations
    }

    /// The evaluation budget.
    pub fn max_evaluations(&self) -> u64 {
        self.stopping.max_evaluations
    }

    /// What the campaign found, once it has its copy-and-scale outcome.
    pub fn result(&self) -> Option<CampaignResult> {
        Some(CampaignResult {
            campaign: self.name.clone(),
            best: self.best.clone()?,
            copy_and_scale: self.copy_and_scale.clone()?,
            best_cost_per_generation: self.history.clone(),
            evaluations: self.used,
            stopped_by: self.reasons.clone(),
            weights: self.space.custom_weights(),
        })
    }
}

/// Runs one campaign to its end on `evaluator`, calling `improved(best, evaluations_so_far)`
/// whenever the best outcome improves (first with the copy-and-scale outcome), so that a server
/// can serve and publish it.
pub fn run_campaign(
    robot: &RobotSummary,
    skill: &ConditionSkill,
    evaluator: &dyn Evaluator,
    seed: u64,
    stopping: &Stopping,
    improved: &mut dyn FnMut(&RolloutOutcome, u64),
) -> Result<CampaignResult, CampaignError> {
    run_campaign_in(robot, skill, evaluator, (seed, stopping, ParameterSpace::default()), improved)
}

/// [`run_campaign`] over a parameter space of its own.
pub fn run_campaign_in(
    robot: &RobotSummary,
    skill: &ConditionSkill,
    evaluator: &dyn Evaluator,
    (seed, stopping, space): (u64, &Stopping, ParameterSpace),
    improved: &mut dyn FnMut(&RolloutOutcome, u64),
) -> Result<CampaignResult, CampaignError> {
    let mut c = Campaign::in_space(robot, skill, seed, stopping, space)
        .map_err(|cause| CampaignError::BadRobotName { robot: robot.name.clone(), cause })?;
    while !c.is_done() {
        let trials = c.pending();
        let outcomes = evaluator.evaluate(&robot.name, skill, &trials)?;
        if outcomes.len() != trials.len() {
            return Err(CampaignError::Count { asked: trials.len(), got: outcomes.len() });
        }
        for (t, o) in trials.iter().zip(outcomes) {
            if let Told::StepClosed { improved: true } = c.tell(&t.id, o)?
                && let Some(best) = c.best()
            {
                improved(best, c.evaluations());
            }
        }
    }
    c.result().ok_or(CampaignError::Stopped { why: "the campaign ended without its copy-and-scale outcome" })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_space_refuses_weights_and_ranges_that_mean_nothing() {
        let ok = ParameterSpace::default();
        assert_eq!(ok.check(), Ok(()));
        for w in [[-1.0, 0.01, 1.0], [f64::NAN, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, f64::INFINITY, 0.0]] {
            let s = ParameterSpace { weights: w, ..ok };
            assert!(s.check().unwrap_err().to_string().contains("weights"), "{w:?}");
        }
        for r in [[0.5, 0.25], [-0.1, 1.0], [0.0, 2.5], [f64::NAN, 1.0]] {
            let s = ParameterSpace { time_exponent: Some(r), ..ok };
            assert!(s.check().unwrap_err().to_string().contains("time exponent range"), "{r:?}");
        }
        assert_eq!(ParameterSpace { time_exponent: Some([1.0, 1.0]), ..ok }.check(), Ok(()));
    }

    /// IPOP by hand: the first run at u0 with the default population and sigma0 0.3; restart k
    /// from a seeded point with sigma0 0.5 and 6 x 2^k, capped at a third of what is left of
    /// the budget and never below 6.
    #[test]
    fn restarts_double_the_population_within_the_budget() {
        let u0 = [0.0, -0.5];
        let first = run_config("c/run0".into(), 9, 0, (&u0, &[]), 1, 240);
        assert_eq!(
            (first.x0, first.sigma0.to_bits(), first.lambda, first.seed),
            (u0.to_vec(), SIGMA0.to_bits(), Some(6), 9)
        );
        let second = run_config("c/run1".into(), 9, 1, (&u0, &[]), 61, 240);
        assert_eq!(
            (second.x0, second.sigma0.to_bits(), second.lambda, second.seed),
            (restart_point(9, 1, 2), RESTART_SIGMA0.to_bits(), Some(12), 10)
        );
        assert_eq!(run_config("c/run2".into(), 9, 2, (&u0, &[]), 61, 240).lambda, Some(24));
        // 240 - 200 = 40 left: at most 13 per generation.
        assert_eq!(run_config("c/run3".into(), 9, 3, (&u0, &[]), 200, 240).lambda, Some(13));
        // Nearly spent: the default, however little is left.
        assert_eq!(run_config("c/run3".into(), 9, 3, (&u0, &[]), 236, 240).lambda, Some(6));
        // Three parameters: 4 + floor(3 ln 3) = 7, doubled on the first restart.
        assert_eq!(run_config("e/run1".into(), 9, 1, (&[0.0; 3], &[]), 50, 240).lambda, Some(14));
        assert_eq!(run_config("e/run1".into(), 9, 1, (&[0.0; 3], &[]), 50, 240).x0.len(), 3);
    }

    /// The design is Halton's sequence from its second point, the same for every seed: bases 2
    /// and 3 on a plane (a third in base 5), scaled into [-0.9, 0.9]; a fifth of the budget at
    /// most.
    #[test]
    fn the_design_is_the_halton_points_within_a_fifth_of_the_budget() {
        let d = design_points(2, 48);
        assert_eq!(d.len(), 48);
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(&d[0], &[0.0, 1.8 / 3.0 - 0.9]), "{:?}", d[0]);
        assert!(close(&d[1], &[1.8 * 0.25 - 0.9, 1.8 * 2.0 / 3.0 - 0.9]), "{:?}", d[1]);
        assert!(close(&d[2], &[1.8 * 0.75 - 0.9, 1.8 / 9.0 - 0.9]), "{:?}", d[2]);
        assert!(d.iter().flatten().all(|u| (-0.9..=0.9).contains(u)));
        assert!((design_points(3, 72)[3][2] - (1.8 * 4.0 / 5.0 - 0.9)).abs() < 1e-12);
        let stop = Stopping::default();
        assert_eq!((stop.design_points(2), stop.design_points(3)), (48, 48));
        assert_eq!(Stopping { max_evaluations: 24, ..stop }.design_points(2), 4);
        assert_eq!(Stopping { design_per_dim: 0, ..stop }.design_points(2), 0);
    }

    /// A run starts at its start in the ranked list, with sigma0 0.2; past the list, at a seeded
    /// point.
    #[test]
    fn runs_start_from_the_ranked_design_points() {
        let u0 = [0.0, -0.5];
        let starts = vec![vec![0.3, 0.1], vec![-0.6, 0.4]];
        let first = run_config("c/run0".into(), 9, 0, (&u0, &starts), 49, 240);
        assert_eq!(
            (first.x0, first.sigma0.to_bits(), first.lambda),
            (starts[0].clone(), DESIGN_SIGMA0.to_bits(), Some(6))
        );
        let second = run_config("c/run1".into(), 9, 1, (&u0, &starts), 100, 240);
        assert_eq!((second.x0, second.lambda), (starts[1].clone(), Some(12)));
        let third = run_config("c/run2".into(), 9, 2, (&u0, &starts), 150, 240);
        assert_eq!((third.x0, third.sigma0.to_bits()), (restart_point(9, 2, 2), RESTART_SIGMA0.to_bits()));
    }
}
