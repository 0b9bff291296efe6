//! A grid scan of the skill parameters theta = (phi, 1/k) for one robot and condition: every
//! rollout of a regular grid over the robot's bounds, and the two points a reader of Table III
//! asks about, the least total cost (what CMA-ES looks for) and the least position error (what
//! no weighting of the costs can beat on that grid). `pushoff-agent scan` prints it.

use pushoff_proto::{ConditionSkill, RolloutOutcome};
use rayon::prelude::*;

use crate::robot::Robot;
use crate::rollout::{Approaches, RolloutError, SkillParams, position_error_bound_m, rollout_outcome_resumed};

/// The grid's resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanGrid {
    /// Step of phi from -90 to 90 degrees (both included), degrees, in (0, 180].
    pub phi_step_deg: f64,
    /// Number of 1/k values, evenly from 0 to the robot's bound (both included), at least 2.
    pub inv_k_steps: usize,
}

/// Why a grid cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanGridError {
    /// The phi step is not in (0, 180] or does not divide 180.
    #[error("phi step {0} deg: expected a divisor of 180 in (0, 180] (10, 15, 30, ...)")]
    PhiStep(f64),
    /// Fewer than 2 values of 1/k, or absurdly many.
    #[error("{0} values of 1/k: expected 2 to 1000 (0 and the robot's bound included)")]
    InvKSteps(usize),
}

impl ScanGrid {
    /// The grid's points (phi in degrees, 1/k in m/N) for a robot whose 1/k bound is `inv_k_max`,
    /// phi-major.
    pub fn points(&self, inv_k_max: f64) -> Result<Vec<(f64, f64)>, ScanGridError> {
        let n_phi = 180.0 / self.phi_step_deg;
        if !(self.phi_step_deg > 0.0 && self.phi_step_deg <= 180.0 && (n_phi - n_phi.round()).abs() < 1e-9) {
            return Err(ScanGridError::PhiStep(self.phi_step_deg));
        }
        if !(2..=1000).contains(&self.inv_k_steps) {
            return Err(ScanGridError::InvKSteps(self.inv_k_steps));
        }
        let n_phi = n_phi.round() as usize;
        let last = (self.inv_k_steps - 1) as f64;
        Ok((0..=n_phi)
            .flat_map(|i| {
                let phi = -90.0 + 180.0 * i as f64 / n_phi as f64;
                (0..self.inv_k_steps).map(move |j| (phi, inv_k_max * j as f64 / last))
            })
            .collect())
    }
}

/// One condition's scan.
#[derive(Debug, Clone)]
pub struct CaseScan {
    /// Every rollout of the grid, in grid order.
    pub rollouts: Vec<RolloutOutcome>,
    /// Index in `rollouts` of the least total cost c_t.
    pub least_cost: usize,
    /// Index in `rollouts` of the least position error among the rollouts that made contact and
    /// did not fall (`None` if none did).
    pub least_error: Option<usize>,
    /// The least e_p the wall's friction allows a hovercraft ([`position_error_bound_m`]).
    pub bound_m: Option<f64>,
}

impl CaseScan {
    /// The rollout of least c_t.
    pub fn best_cost(&self) -> &RolloutOutcome {
        &self.rollouts[self.least_cost]
    }

    /// The rollout of least e_p, if any succeeded.
    pub fn best_error(&self) -> Option<&RolloutOutcome> {
        self.least_error.map(|i| &self.rollouts[i])
    }
}

/// Runs every point of `grid` for `skill` on `robot` (in parallel, on rayon's pool).
pub fn scan(robot: &Robot, skill: &ConditionSkill, grid: &ScanGrid) -> Result<CaseScan, ScanError> {
    let points = grid.points(robot.config.skill.inv_k_max)?;
    let approaches = Approaches::new();
    let rollouts = points
        .par_iter()
        .map(|&(phi, inv_k)| rollout_outcome_resumed(robot, skill, SkillParams::theta(phi, inv_k), &approaches))
        .collect::<Result<Vec<_>, _>>()?;
    // A grid has at least 2 points, so the 0 is never used.
    let least_cost =
        (0..rollouts.len()).min_by(|&a, &b| rollouts[a].cost_total.total_cmp(&rollouts[b].cost_total)).unwrap_or(0);
    let least_error = (0..rollouts.len())
        .filter(|&i| rollouts[i].succeeded() && rollouts[i].pos_error_m.is_some())
        .min_by(|&a, &b| rollouts[a].pos_error_or_nan().total_cmp(&rollouts[b].pos_error_or_nan()));
    Ok(CaseScan { rollouts, least_cost, least_error, bound_m: position_error_bound_m(robot, skill) })
}

/// Why a scan failed.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    /// A bad grid.
    #[error(transparent)]
    Grid(#[from] ScanGridError),
    /// A rollout failed to run (not a failed push: those are outcomes).
    #[error(transparent)]
    Rollout(#[from] RolloutError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_span_the_bounds_and_refuse_steps_that_miss_them() {
        let g = ScanGrid { phi_step_deg: 45.0, inv_k_steps: 3 }.points(0.02).unwrap();
        assert_eq!(g.len(), 5 * 3);
        assert_eq!(g[0], (-90.0, 0.0));
        assert_eq!(g[1], (-90.0, 0.01));
        assert_eq!(g[14], (90.0, 0.02));
        assert!(g.iter().any(|&(phi, k)| phi.abs() < 1e-12 && (k - 0.02).abs() < 1e-12));
        assert_eq!(ScanGrid { phi_step_deg: 10.0, inv_k_steps: 11 }.points(0.002).unwrap().len(), 19 * 11);
        assert_eq!(ScanGrid { phi_step_deg: 7.0, inv_k_steps: 3 }.points(0.02), Err(ScanGridError::PhiStep(7.0)));
        assert_eq!(ScanGrid { phi_step_deg: 0.0, inv_k_steps: 3 }.points(0.02), Err(ScanGridError::PhiStep(0.0)));
        assert_eq!(
            ScanGrid { phi_step_deg: f64::NAN, inv_k_steps: 3 }.points(0.02).unwrap_err().to_string(),
            "phi step NaN deg: expected a divisor of 180 in (0, 180] (10, 15, 30, ...)"
        );
        assert_eq!(ScanGrid { phi_step_deg: 90.0, inv_k_steps: 1 }.points(0.02), Err(ScanGridError::InvKSteps(1)));
    }

    #[test]
    fn a_scan_finds_its_least_cost_and_least_error_and_never_beats_the_wall() {
        let robot = crate::shipped::robot("pushbot").unwrap();
        let lib = crate::shipped::library().unwrap();
        let skill = lib.get(&"walking-45-30".parse().unwrap()).unwrap();
        let s = scan(&robot, skill, &ScanGrid { phi_step_deg: 90.0, inv_k_steps: 2 }).unwrap();
        assert_eq!(s.rollouts.len(), 6);
        let costs: Vec<f64> = s.rollouts.iter().map(|o| o.cost_total).collect();
        assert!(costs.iter().all(|&c| c >= s.best_cost().cost_total));
        // The six pushes differ: a grid that ran one theta six times would not.
        assert!(costs.iter().any(|&c| c > s.best_cost().cost_total + 1.0), "{costs:?}");
        let best = s.best_error().expect("some push of the grid succeeds");
        let bound = s.bound_m.expect("the PushBot is a hovercraft");
        for o in s.rollouts.iter().filter(|o| o.succeeded()) {
            assert!(o.pos_error_or_nan() >= best.pos_error_or_nan());
            assert!(o.pos_error_or_nan() >= bound - 1e-9);
        }
        assert_eq!((s.rollouts[5].phi_deg, s.rollouts[5].inv_k), (90.0, 0.02));
    }
}
