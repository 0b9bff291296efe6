//! The costs of the paper's IV-D (`DESIGN.md` section 6), evaluated from first contact t_c on a
//! rollout's trace: c_p (position error 2 s after t_c), c_a (the CoM velocity's angle error summed
//! over 240 Hz samples), c_h (heading error at t_c + 2 s), c_t, with J, F+ and the flags.

use nalgebra::{Isometry3, Vector3};
use pushoff_proto::channels::ReflexModeName;
use pushoff_proto::{COST_WEIGHTS, Condition, FAILED_ROLLOUT_COST, RolloutOutcome};

use crate::world::DT_S;

/// Rate of the c_a samples, Hz (the paper's simulator rate, so magnitudes compare with Table III).
pub const COST_RATE_HZ: f64 = 240.0;
/// Window of the costs after first contact, s.
pub const HORIZON_S: f64 = 2.0;

/// One sample of a rollout trace (every simulation step).
#[derive(Debug, Clone, PartialEq)]
pub struct TraceSample {
    /// Time, s.
    pub t_s: f64,
    /// Robot CoM, W, m.
    pub com_m: Vector3<f64>,
    /// Robot CoM velocity, W, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Body heading, rad.
    pub heading_rad: f64,
    /// Normal wall force on the robot, N.
    pub wall_force_n: f64,
    /// Commanded hand position, W, m.
    pub hand_command_m: Vector3<f64>,
    /// Actual hand position, W, m.
    pub hand_m: Vector3<f64>,
    /// Reflex mode.
    pub mode: ReflexModeName,
    /// World poses of every link in link-name order, every [`SCENE_EVERY_STEPS`] steps (empty
    /// otherwise), for the MCAP scene.
    pub link_poses: Vec<Isometry3<f64>>,
}

/// Link poses are kept every this many steps (about 60 Hz at 1 kHz).
pub const SCENE_EVERY_STEPS: u64 = 16;

/// What a rollout measured besides its trace.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutRecord {
    /// Robot name.
    pub robot: String,
    /// Condition.
    pub condition: Condition,
    /// phi, degrees.
    pub phi_deg: f64,
    /// 1/k, m/N.
    pub inv_k: f64,
    /// Time of the hand's first contact, s.
    pub first_contact_s: Option<f64>,
    /// Normal wall impulse over the run, N s.
    pub impulse_ns: f64,
    /// Steps with wall contact.
    pub contact_steps: u64,
    /// The simulation blew up.
    pub blew_up: bool,
    /// The robot fell over.
    pub fell: bool,
    /// Steps run.
    pub steps: u64,
}

/// What the costs compare the trace with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostTargets {
    /// CoM displacement from t_c to t_c + 2 s in W (x, y), m.
    pub displacement_m: [f64; 2],
    /// Push-off angle (direction of the CoM velocity), degrees.
    pub push_off_angle_deg: f64,
    /// Heading at t_c + 2 s, degrees.
    pub heading_deg: f64,
}

/// |a - b| in degrees, wrapped into [0, 180].
pub fn angle_diff_deg(a: f64, b: f64) -> f64 {
    let mut d = (a - b) % 360.0;
    if d > 180.0 {
        d -= 360.0;
    }
    if d < -180.0 {
        d += 360.0;
    }
    d.abs()
}

/// Peak contact force as the paper's 240 Hz simulator sees it: the largest mean wall force over
/// consecutive 1/240 s windows (a 1 kHz rigid contact shows one-step impact spikes that a
/// 240 Hz step, or a force sensor, averages out).
pub fn peak_at_cost_rate(trace: &[TraceSample]) -> f64 {
    let n = ((1.0 / COST_RATE_HZ) / DT_S).round().max(1.0) as usize;
    trace.chunks(n).map(|c| c.iter().map(|s| s.wall_force_n).sum::<f64>() / c.len() as f64).fold(0.0, f64::max)
}

/// The sample nearest to `t` (the earlier one on a tie); samples are [`DT_S`] apart from
/// [`DT_S`] on.
fn sample_at(trace: &[TraceSample], t: f64) -> Option<&TraceSample> {
    let k = ((t / DT_S).floor() as i64 - 2).clamp(0, trace.len() as i64) as usize;
    trace[k..(k + 4).min(trace.len())].iter().min_by(|a, b| (a.t_s - t).abs().total_cmp(&(b.t_s - t).abs()))
}

/// The outcome of a rollout: J, F+, contact and flags from `record`, the costs from `trace`
/// against `targets`. No contact, a blow-up or a fall give [`FAILED_ROLLOUT_COST`] and no cost
/// terms.
pub fn outcome(record: &RolloutRecord, trace: &[TraceSample], targets: &CostTargets) -> RolloutOutcome {
    let r = record;
    let mut o = RolloutOutcome {
        impulse_ns: r.impulse_ns,
        max_force_n: peak_at_cost_rate(trace),
        contact_duration_s: r.contact_steps as f64 * DT_S,
        contact: r.first_contact_s.is_some(),
        blew_up: r.blew_up,
        fell: r.fell,
        first_contact_s: r.first_contact_s,
        steps: r.steps,
        ..RolloutOutcome::failed(&r.robot, r.condition, r.phi_deg, r.inv_k)
    };
    let Some(tc) = r.first_contact_s else { return o };
    if r.blew_up || r.fell {
        return o;
    }
    let (Some(start), Some(end)) = (sample_at(trace, tc), sample_at(trace, tc + HORIZON_S)) else { return o };
    let d = targets.displacement_m;
    let goal = start.com_m + Vector3::new(d[0], d[1], 0.0);
    let c_p = ((end.com_m.x - goal.x).powi(2) + (end.com_m.y - goal.y).powi(2)).sqrt();
    let n = (HORIZON_S * COST_RATE_HZ).round() as usize;
    let c_a: f64 = (0..n)
        .filter_map(|k| sample_at(trace, tc + k as f64 / COST_RATE_HZ))
        .map(|s| angle_diff_deg(s.velocity_mps.y.atan2(s.velocity_mps.x).to_degrees(), targets.push_off_angle_deg))
        .sum();
    let c_h = angle_diff_deg(end.heading_rad.to_degrees(), targets.heading_deg);
    o.cost_position = Some(c_p);
    o.cost_angle = Some(c_a);
    o.cost_heading = Some(c_h);
    o.pos_error_m = Some(c_p);
    o.cost_total = COST_WEIGHTS[0] * c_p + COST_WEIGHTS[1] * c_a + COST_WEIGHTS[2] * c_h;
    if !o.cost_total.is_finite() {
        o.cost_total = FAILED_ROLLOUT_COST;
        o.blew_up = true;
    }
    o
}
