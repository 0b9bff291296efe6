//! One CMA-ES campaign per (robot, condition) on theta = (phi, 1/k), behind an [`Evaluator`].
//!
//! The optimiser works on normalised parameters u in [-1, 1]^2 (so one step size fits both
//! phi in degrees and 1/k in m/N), mapped linearly onto the robot's bounds. Start: phi = 0 and
//! 1/k from dynamic similarity (the robot pushes with the human's force scaled by the mass
//! ratio: 1/k0 = (m_robot / m_human) / (s Kp_x)); sigma0 = 0.3 in u. A run stops when the best
//! cost of that run improved by less than `tol_cost` over its last `stall_generations`, or its
//! largest standard deviation in u falls below `tol_u`; the campaign then restarts from a seeded
//! uniform point in u with sigma0 again (the cost over phi has several basins, e.g. near -90 and
//! +90 degrees), until `max_evaluations` are spent or `max_restarts` are done. The campaign's result is the best rollout of all its runs.

use pushoff_proto::{ConditionSkill, RolloutOutcome};
use pushoff_sim::{Robot, rollout};
use serde::{Deserialize, Serialize};

use crate::cmaes::{Cmaes, CmaesConfig};

/// Runs trials; a local thread pool today, Zenoh agents next.
pub trait Evaluator {
    /// Outcomes of the trials `(phi_deg, inv_k)` on `skill`, in order.
    fn evaluate(&self, robot: &Robot, skill: &ConditionSkill, trials: &[(f64, f64)]) -> Vec<RolloutOutcome>;
}

/// Evaluates on this machine's cores (rayon).
#[derive(Debug, Clone, Copy, Default)]
pub struct LocalEvaluator;

impl Evaluator for LocalEvaluator {
    fn evaluate(&self, robot: &Robot, skill: &ConditionSkill, trials: &[(f64, f64)]) -> Vec<RolloutOutcome> {
        use rayon::prelude::*;
        trials
            .par_iter()
            .map(|&(phi, inv_k)| match rollout(robot, skill, phi, inv_k) {
                Ok((o, _)) => o,
                Err(e) => failed_outcome(robot, skill, phi, inv_k, &e.to_string()),
            })
            .collect()
    }
}

fn failed_outcome(robot: &Robot, skill: &ConditionSkill, phi: f64, inv_k: f64, why: &str) -> RolloutOutcome {
    tracing::warn!(robot = %robot.config.name, condition = %skill.condition, phi, inv_k, "rollout failed: {why}");
    RolloutOutcome { blew_up: true, ..RolloutOutcome::failed(&robot.config.name, skill.condition, phi, inv_k) }
}

/// Stopping rules.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stopping {
    /// Evaluation budget.
    pub max_evaluations: u64,
    /// Smallest improvement of the best cost over `stall_generations` that keeps it going.
    pub tol_cost: f64,
    /// Generations over which `tol_cost` is measured.
    pub stall_generations: usize,
    /// Smallest largest standard deviation in normalised parameters.
    pub tol_u: f64,
    /// Restarts after the first run.
    pub max_restarts: u32,
}

impl Default for Stopping {
    fn default() -> Self {
        Stopping { max_evaluations: 240, tol_cost: 0.5, stall_generations: 6, tol_u: 1e-3, max_restarts: 6 }
    }
}

/// A seeded uniform point in [-0.9, 0.9]^2 for restart `k` of the campaign seeded `seed`
/// (splitmix64), so that restarts are reproducible.
fn restart_point(seed: u64, k: u32) -> [f64; 2] {
    let mut z = seed ^ (u64::from(k).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut next = || {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^= x >> 31;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    [1.8 * next() - 0.9, 1.8 * next() - 0.9]
}

/// What a campaign found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignResult {
    /// Campaign name `robot/condition`.
    pub campaign: String,
    /// Best outcome (its phi and 1/k are theta*).
    pub best: RolloutOutcome,
    /// The copy-and-scale outcome (phi = 0, the starting 1/k).
    pub copy_and_scale: RolloutOutcome,
    /// Best cost after each generation.
    pub best_cost_per_generation: Vec<f64>,
    /// Evaluations used.
    pub evaluations: u64,
    /// Why each run stopped (the first run, then each restart), comma-separated.
    pub stopped_by: String,
}

/// Starting 1/k by dynamic similarity, clamped into the bounds.
pub fn starting_inv_k(robot: &Robot, skill: &ConditionSkill) -> f64 {
    let s = robot.reach_m / skill.human.arm_reach_m;
    let v = (robot.total_mass_kg / skill.human.mass_kg) / (s * robot.config.gains.kp_x);
    v.clamp(0.0, robot.config.skill.inv_k_max)
}

/// Runs one campaign.
pub fn run_campaign(
    robot: &Robot,
    skill: &ConditionSkill,
    evaluator: &dyn Evaluator,
    seed: u64,
    stopping: &Stopping,
) -> CampaignResult {
    run_campaign_with(robot, skill, evaluator, seed, stopping, &mut |_, _| {})
}

/// [`run_campaign`], calling `improved(best, evaluations_so_far)` whenever the best outcome
/// improves (first with the copy-and-scale outcome), so that a server can serve and publish it.
pub fn run_campaign_with(
    robot: &Robot,
    skill: &ConditionSkill,
    evaluator: &dyn Evaluator,
    seed: u64,
    stopping: &Stopping,
    improved: &mut dyn FnMut(&RolloutOutcome, u64),
) -> CampaignResult {
    // u in [-1, 1]^2 -> phi in [-90, 90] deg, 1/k in [0, inv_k_max].
    let k_max = robot.config.skill.inv_k_max;
    let to_theta = |u: &[f64]| (90.0 * u[0], 0.5 * (u[1] + 1.0) * k_max);
    let k0 = starting_inv_k(robot, skill);
    let u0 = [0.0, 2.0 * k0 / k_max - 1.0];
    let campaign = format!("{}/{}", robot.config.name, skill.condition);
    let copy_and_scale = evaluator.evaluate(robot, skill, &[(0.0, k0)]).remove(0);
    let mut best = copy_and_scale.clone();
    improved(&best, 1);
    let mut history = Vec::new();
    let (mut used, mut restarts) = (1u64, 0u32);
    let mut reasons = Vec::new();
    loop {
        let x0 = if restarts == 0 { u0.to_vec() } else { restart_point(seed, restarts).to_vec() };
        let mut es = Cmaes::new(CmaesConfig {
            // Each run names its candidates apart: (campaign/run, generation, index).
            campaign: format!("{campaign}/run{restarts}"),
            x0,
            sigma0: 0.3,
            bounds: vec![[-1.0, 1.0], [-1.0, 1.0]],
            lambda: None,
            seed: seed.wrapping_add(u64::from(restarts)),
        });
        let mut run_best = f64::INFINITY;
        let mut run_history = Vec::new();
        let reason = loop {
            let cands = es.ask();
            let trials: Vec<(f64, f64)> = cands.iter().map(|c| to_theta(&c.x)).collect();
            let outcomes = evaluator.evaluate(robot, skill, &trials);
            used += trials.len() as u64;
            let before = best.cost_total;
            for (c, o) in cands.iter().zip(outcomes) {
                run_best = run_best.min(o.cost_total);
                if o.cost_total < best.cost_total {
                    best = o.clone();
                }
                // Told values are always finite: failed rollouts carry FAILED_ROLLOUT_COST.
                let _ = es.tell(&c.id, o.cost_total);
            }
            if best.cost_total < before {
                improved(&best, used);
            }
            history.push(best.cost_total);
            run_history.push(run_best);
            if used >= stopping.max_evaluations {
                break "max_evaluations";
            }
            if run_history.len() > stopping.stall_generations {
                let old = run_history[run_history.len() - 1 - stopping.stall_generations];
                if old - run_best < stopping.tol_cost {
                    break "tol_cost";
                }
            }
            if es.max_std() < stopping.tol_u {
                break "tol_u";
            }
        };
        reasons.push(reason);
        // A restart needs room for a few generations.
        let next_lambda = es.lambda();
        if reason == "max_evaluations"
            || restarts >= stopping.max_restarts
            || used + 3 * next_lambda as u64 > stopping.max_evaluations
        {
            break;
        }
        restarts += 1;
    }
    let stopped_by = reasons.join(", ");
    CampaignResult { campaign, best, copy_and_scale, best_cost_per_generation: history, evaluations: used, stopped_by }
}
