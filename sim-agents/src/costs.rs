//! The costs of the paper's IV-D (`DESIGN.md` section 6), evaluated from first contact t_c on a
//! rollout's trace: c_p (position error 2 s after t_c), c_a (the CoM velocity's angle error summed
//! over 240 Hz samples), c_h (heading error at t_c + 2 s), c_t, with J, F+ and the flags.

use nalgebra::{Isometry3, Vector3};
use pushoff_proto::channels::ReflexModeName;
use pushoff_proto::{COST_WEIGHTS, Condition, FAILED_ROLLOUT_COST, RolloutOutcome};
use pushoff_skill::retarget::PathPoint;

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
    /// Hand-wall force on the robot, N (both hands', with a second arm following the reflex).
    pub wall_force_n: f64,
    /// The second hand's part of it, N (0 without a second arm).
    pub second_hand_force_n: f64,
    /// Commanded hand position, W, m.
    pub hand_command_m: Vector3<f64>,
    /// The reflex controller's hand target of this step in the shoulder frame (position,
    /// velocity, acceleration, feed-forward force), as the impedance controller got it.
    pub target_in_shoulder: PathPoint,
    /// Actual hand position, W, m.
    pub hand_m: Vector3<f64>,
    /// The pushing arm's joint positions at the end of the step, rad (m for a prismatic joint),
    /// in the order of the arm's chain.
    pub arm_q_rad: Vec<f64>,
    /// Reflex mode.
    pub mode: ReflexModeName,
    /// The link, other than a hand, that pressed hardest on the wall in this step, if any (a
    /// body bump, an elbow leading the hand).
    pub other_wall_link: Option<String>,
    /// World poses of every link in link-name order, every [`SCENE_EVERY_STEPS`] steps (empty
    /// otherwise), for the MCAP scene.
    pub link_poses: Vec<Isometry3<f64>>,
}

/// What the costs read of one step: a rollout keeps these for every step, and builds a whole
/// [`TraceSample`] only when someone watches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostSample {
    /// Time, s.
    pub t_s: f64,
    /// Robot CoM, W, m.
    pub com_m: Vector3<f64>,
    /// Robot CoM velocity, W, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Body heading, rad.
    pub heading_rad: f64,
    /// Hand-wall force on the robot, N.
    pub wall_force_n: f64,
}

impl From<&TraceSample> for CostSample {
    fn from(s: &TraceSample) -> CostSample {
        CostSample {
            t_s: s.t_s,
            com_m: s.com_m,
            velocity_mps: s.velocity_mps,
            heading_rad: s.heading_rad,
            wall_force_n: s.wall_force_n,
        }
    }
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
    /// Hand-wall impulse over the run, N s.
    pub impulse_n_s: f64,
    /// Impulse of the robot's other contacts with the wall, N s.
    pub other_impulse_n_s: f64,
    /// Steps with hand-wall contact.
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
pub fn peak_at_cost_rate(trace: &[CostSample]) -> f64 {
    let n = ((1.0 / COST_RATE_HZ) / DT_S).round().max(1.0) as usize;
    trace.chunks(n).map(|c| c.iter().map(|s| s.wall_force_n).sum::<f64>() / c.len() as f64).fold(0.0, f64::max)
}

/// The sample nearest to `t` (the earlier one on a tie); samples are [`DT_S`] apart from
/// [`DT_S`] on.
fn sample_at(trace: &[CostSample], t: f64) -> Option<&CostSample> {
    let k = ((t / DT_S).floor() as i64 - 2).clamp(0, trace.len() as i64) as usize;
    trace[k..(k + 4).min(trace.len())].iter().min_by(|a, b| (a.t_s - t).abs().total_cmp(&(b.t_s - t).abs()))
}

/// The outcome of a rollout: J, F+, contact and flags from `record`, the costs from `trace`
/// against `targets`. No contact, a blow-up or a fall give [`FAILED_ROLLOUT_COST`] and no cost
/// terms.
pub fn outcome(record: &RolloutRecord, trace: &[CostSample], targets: &CostTargets) -> RolloutOutcome {
    let r = record;
    let mut o = RolloutOutcome {
        impulse_n_s: r.impulse_n_s,
        max_force_n: peak_at_cost_rate(trace),
        other_impulse_n_s: r.other_impulse_n_s,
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

/// The least position error c_p any push can reach when the wall is all that moves the robot (a
/// hovercraft on a frictionless floor), m: from first contact, the CoM moves `HORIZON_S *
/// velocity_mps` plus the double integral of the wall forces over the mass, and every wall force
/// (hand, body, both hands) lies in the Coulomb cone of `friction`: normal part `n >= 0` along
/// +y of the wall frame, along-wall part within `friction * n`. A sum of such forces, weighted
/// by the time left, lies in the same cone, so the CoM 2 s after contact lies in `HORIZON_S *
/// velocity + cone` and c_p is at least the distance from the target displacement to that set.
/// `velocity_mps` is the CoM velocity at first contact (the approach: nothing touches before),
/// `displacement_m` the target's, both in the wall frame (x, y).
pub fn wall_only_position_bound_m(velocity_mps: [f64; 2], displacement_m: [f64; 2], friction: f64) -> f64 {
    // The target relative to where the robot would coast to.
    let (a, b) = (displacement_m[0] - HORIZON_S * velocity_mps[0], displacement_m[1] - HORIZON_S * velocity_mps[1]);
    let mu = friction.max(0.0);
    if b >= 0.0 && a.abs() <= mu * b {
        return 0.0;
    }
    // Outside the cone: the nearest point lies on one of its two edges (or is the apex).
    let norm = mu.hypot(1.0);
    [-1.0, 1.0]
        .into_iter()
        .map(|side: f64| {
            let (ux, uy) = (side * mu / norm, 1.0 / norm);
            let along = (a * ux + b * uy).max(0.0);
            (a - along * ux).hypot(b - along * uy)
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed cases of the wall-only bound: a target the cone holds, one beyond its edge,
    /// one behind the wall side, and friction 0.
    #[test]
    fn the_wall_only_bound_is_the_distance_to_the_friction_cone() {
        // Coasting 2 s at (1, 0) ends at (2, 0); the target (1.5, 1) is (-0.5, 1) from there,
        // inside the cone of friction 0.5 (|-0.5| <= 0.5 * 1): reachable.
        assert!(wall_only_position_bound_m([1.0, 0.0], [1.5, 1.0], 0.5).abs() < 1e-12);
        // (-1, 1) from the coast point: outside the cone of 0.5. Its edge (-0.5, 1)/|.|; the
        // distance from (-1, 1) to that line is |(-1) * 1 - 1 * (-0.5)| / sqrt(1.25) = 0.5 / 1.118.
        let e = wall_only_position_bound_m([1.0, 0.0], [1.0, 1.0], 0.5);
        assert!((e - 0.5 / 1.25f64.sqrt()).abs() < 1e-12, "{e}");
        // With friction 1 the same target lies on the edge: reachable.
        assert!(wall_only_position_bound_m([1.0, 0.0], [1.0, 1.0], 1.0).abs() < 1e-12);
        // A target towards the wall from the coast point ((0, -0.3)): the apex is the nearest.
        let e = wall_only_position_bound_m([0.5, 0.5], [1.0, 0.7], 0.5);
        assert!((e - 0.3).abs() < 1e-12, "{e}");
        // No friction: only the normal is free, the along-wall error stays.
        let e = wall_only_position_bound_m([1.3, 0.0], [0.4, 2.0], 0.0);
        assert!((e - 2.2).abs() < 1e-12, "{e}");
    }

    /// A straight-line CoM path at constant velocity from t = 0.5 s, heading constant, with a
    /// wall-force pulse: every cost term is known by hand.
    fn straight_trace(angle_deg: f64, speed_mps: f64, heading_deg: f64, n_steps: usize) -> Vec<CostSample> {
        let dir = Vector3::new(angle_deg.to_radians().cos(), angle_deg.to_radians().sin(), 0.0);
        (0..n_steps)
            .map(|i| {
                let t = (i + 1) as f64 * DT_S;
                TraceSample {
                    t_s: t,
                    com_m: Vector3::new(1.0, 2.0, 0.5) + dir * (speed_mps * t),
                    velocity_mps: dir * speed_mps,
                    heading_rad: heading_deg.to_radians(),
                    // 100 N for 8 steps from 0.6 s: two full 240 Hz windows and a bit.
                    wall_force_n: if (600..608).contains(&(i + 1)) { 100.0 } else { 0.0 },
                    second_hand_force_n: 0.0,
                    hand_command_m: Vector3::zeros(),
                    target_in_shoulder: PathPoint::at_rest(Vector3::zeros()),
                    hand_m: Vector3::zeros(),
                    arm_q_rad: Vec::new(),
                    mode: ReflexModeName::Push,
                    other_wall_link: None,
                    link_poses: Vec::new(),
                }
            })
            .map(|s| CostSample::from(&s))
            .collect()
    }

    fn record(first_contact_s: Option<f64>) -> RolloutRecord {
        RolloutRecord {
            robot: "r".into(),
            condition: "walking-0-45".parse().unwrap_or_else(|e| panic!("{e}")),
            phi_deg: 0.0,
            inv_k: 0.0,
            first_contact_s,
            impulse_n_s: 0.8,
            other_impulse_n_s: 0.25,
            contact_steps: 8,
            blew_up: false,
            fell: false,
            steps: 3000,
        }
    }

    #[test]
    fn costs_of_a_straight_line_path_are_the_hand_computed_ones() {
        // Velocity at 30 degrees, 1.5 m/s; heading 20 degrees. Targets: push-off at 40 degrees,
        // heading 25 degrees, displacement (2.0, 1.0) m in 2 s.
        let trace = straight_trace(30.0, 1.5, 20.0, 3000);
        let targets = CostTargets { displacement_m: [2.0, 1.0], push_off_angle_deg: 40.0, heading_deg: 25.0 };
        let o = outcome(&record(Some(0.5)), &trace, &targets);
        // c_p: the CoM moves 3 m along 30 degrees in 2 s: (2.598, 1.5) against (2.0, 1.0).
        let moved = Vector3::new(30f64.to_radians().cos(), 30f64.to_radians().sin(), 0.0) * 3.0;
        let c_p = ((moved.x - 2.0).powi(2) + (moved.y - 1.0).powi(2)).sqrt();
        assert!((o.cost_position.unwrap_or(f64::NAN) - c_p).abs() < 1e-9, "{o:?}");
        // c_a: 10 degrees at each of the 480 samples of 2 s at 240 Hz.
        assert!((o.cost_angle.unwrap_or(f64::NAN) - 480.0 * 10.0).abs() < 1e-6, "{o:?}");
        // c_h: 5 degrees.
        assert!((o.cost_heading.unwrap_or(f64::NAN) - 5.0).abs() < 1e-9, "{o:?}");
        // c_t with the paper's weights.
        let c_t = COST_WEIGHTS[0] * c_p + COST_WEIGHTS[1] * 4800.0 + COST_WEIGHTS[2] * 5.0;
        assert!((o.cost_total - c_t).abs() < 1e-6, "{} vs {c_t}", o.cost_total);
        assert_eq!(o.pos_error_m, o.cost_position);
        // F+: the largest 240 Hz window mean of the pulse is 100 N (a full window inside it);
        // J and the other contacts come from the record.
        assert!((o.max_force_n - 100.0).abs() < 1e-9, "{}", o.max_force_n);
        assert_eq!((o.impulse_n_s, o.other_impulse_n_s, o.contact_duration_s), (0.8, 0.25, 8.0 * DT_S));
    }

    #[test]
    fn angles_wrap_and_a_rollout_without_contact_or_that_fell_is_failed() {
        assert!((angle_diff_deg(170.0, -170.0) - 20.0).abs() < 1e-12);
        assert!((angle_diff_deg(-90.0, 270.0)).abs() < 1e-12);
        assert!((angle_diff_deg(10.0, 370.0)).abs() < 1e-12);
        // Heading 350 against a target of -5: 5 degrees, not 355.
        let trace = straight_trace(0.0, 1.0, 350.0, 3000);
        let targets = CostTargets { displacement_m: [2.0, 0.0], push_off_angle_deg: 0.0, heading_deg: -5.0 };
        let o = outcome(&record(Some(0.5)), &trace, &targets);
        assert!((o.cost_heading.unwrap_or(f64::NAN) - 5.0).abs() < 1e-9);
        assert!(o.cost_position.unwrap_or(f64::NAN) < 1e-9 && o.cost_angle.unwrap_or(f64::NAN) < 1e-9);
        let none = outcome(&record(None), &trace, &targets);
        assert_eq!((none.cost_total, none.contact, none.cost_position), (FAILED_ROLLOUT_COST, false, None));
        let fell = outcome(&RolloutRecord { fell: true, ..record(Some(0.5)) }, &trace, &targets);
        assert_eq!((fell.cost_total, fell.fell, fell.cost_angle), (FAILED_ROLLOUT_COST, true, None));
    }
}
