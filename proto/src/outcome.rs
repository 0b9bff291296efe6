//! The outcome of one rollout (a robot executing a skill with parameters theta = (phi, 1/k)).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::condition::Condition;

/// Version of [`RolloutOutcome`].
pub const OUTCOME_SCHEMA_VERSION: u32 = 1;

/// Total cost given to a rollout that failed (no contact, fell over, numerical blow-up). It is
/// finite so CMA-ES can rank it, and larger than any cost a real push reaches.
pub const FAILED_ROLLOUT_COST: f64 = 1.0e4;

/// Cost weights of the paper's IV-D: `c_t = w_p c_p + w_a c_a + w_h c_h`.
pub const COST_WEIGHTS: [f64; 3] = [100.0, 0.01, 1.0];

/// What a rollout achieved, with the paper's costs (evaluated from first contact t_c).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RolloutOutcome {
    /// [`OUTCOME_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Robot name.
    pub robot: String,
    /// Condition.
    pub condition: Condition,
    /// Pushing angle phi, degrees.
    pub phi_deg: f64,
    /// Inverse stiffness 1/k, m/N.
    pub inv_k: f64,
    /// Total cost c_t (or [`FAILED_ROLLOUT_COST`]).
    pub cost_total: f64,
    /// c_p: horizontal CoM distance from the target at t_c + 2 s, m.
    pub cost_position: f64,
    /// c_a: sum over 240 Hz samples in [t_c, t_c + 2 s] of |CoM velocity angle - target|, degrees.
    pub cost_angle: f64,
    /// c_h: |heading - target heading| at t_c + 2 s, degrees.
    pub cost_heading: f64,
    /// Position error e_p (= c_p), m.
    pub pos_error_m: f64,
    /// Impulse of the hand-wall contact, N s.
    pub impulse_ns: f64,
    /// Peak contact force F+, N: the largest mean over 1/240 s windows (the paper's simulator
    /// rate), so that one-step impact spikes of the 1 kHz rigid contact do not dominate it.
    pub max_force_n: f64,
    /// Total time in contact with the wall, s.
    pub contact_duration_s: f64,
    /// Whether the robot touched the wall at all.
    pub contact: bool,
    /// Whether it fell over.
    pub fell: bool,
    /// Whether the simulation blew up (NaN, absurd speeds).
    pub blew_up: bool,
    /// Time of first contact from the start, s.
    pub first_contact_s: Option<f64>,
    /// Simulation steps run.
    pub steps: u64,
}

impl RolloutOutcome {
    /// The outcome of a rollout that produced nothing usable (costs NaN, total
    /// [`FAILED_ROLLOUT_COST`], no contact); callers set what they did measure and the flags.
    pub fn failed(robot: &str, condition: Condition, phi_deg: f64, inv_k: f64) -> RolloutOutcome {
        RolloutOutcome {
            schema_version: OUTCOME_SCHEMA_VERSION,
            robot: robot.to_owned(),
            condition,
            phi_deg,
            inv_k,
            cost_total: FAILED_ROLLOUT_COST,
            cost_position: f64::NAN,
            cost_angle: f64::NAN,
            cost_heading: f64::NAN,
            pos_error_m: f64::NAN,
            impulse_ns: 0.0,
            max_force_n: 0.0,
            contact_duration_s: 0.0,
            contact: false,
            fell: false,
            blew_up: false,
            first_contact_s: None,
            steps: 0,
        }
    }

    /// True when none of the failure flags is set.
    pub fn succeeded(&self) -> bool {
        self.contact && !self.fell && !self.blew_up
    }
}
