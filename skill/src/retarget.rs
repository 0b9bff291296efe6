//! Retargeting a human skill to a robot (paper IV-D, `DESIGN.md` section 5), in one place: the
//! scale `s`, the push duration, the approach speed and target of the scenario, the rotation of
//! the push by phi, the force term scaled by 1/k, and copy-and-scale (phi = 0, 1/k by dynamic
//! similarity), the starting point of every campaign.
//!
//! Frames: the skill is in the human's CoM frame B; a retargeted path is in the robot's shoulder
//! frame (origin at the shoulder, axes of the robot's body frame), so that the robot's arm base
//! adds its own shoulder offset.

use nalgebra::{UnitQuaternion, Vector3};
use pushoff_proto::{
    ConditionSkill, DEFAULT_TIME_EXPONENT, ForceModel, RobotSummary, ScenarioProfile, Speed, Theta, ThetaSource,
};

/// Human approach speeds of the study, m/s: walking, jogging.
pub const HUMAN_SPEED_MPS: [f64; 2] = [1.3, 2.0];

/// The scale `s` = robot reach / human reach.
pub fn scale(robot: &RobotSummary, skill: &ConditionSkill) -> f64 {
    robot.reach_m / skill.human.arm_reach_m
}

/// The robot's push duration, s: the human mean x `s^time_exponent` of the robot (by default
/// sqrt(s), dynamic similarity of time).
pub fn duration_s(robot: &RobotSummary, skill: &ConditionSkill) -> f64 {
    let s = scale(robot, skill);
    // sqrt for the default, so that it stays exactly what it was before the exponent existed.
    let f = if robot.time_exponent == DEFAULT_TIME_EXPONENT { s.sqrt() } else { s.powf(robot.time_exponent) };
    skill.duration_s.mean * f
}

/// 1/k by dynamic similarity, m/N: the robot pushes with the human force scaled by the mass
/// ratio, `1/k = (m_robot / m_human) / (s Kp_x)`, clamped into [0, `inv_k_max`].
pub fn dynamic_similarity_inv_k(robot: &RobotSummary, skill: &ConditionSkill) -> f64 {
    let s = scale(robot, skill);
    let v = (robot.mass_kg / skill.human.mass_kg) / (s * robot.kp_x);
    v.clamp(0.0, robot.inv_k_max)
}

/// Copy-and-scale: phi = 0 and the dynamic-similarity 1/k, not yet simulated.
pub fn copy_and_scale(robot: &RobotSummary, skill: &ConditionSkill) -> Theta {
    Theta {
        phi_deg: 0.0,
        inv_k: dynamic_similarity_inv_k(robot, skill),
        cost_total: None,
        evaluations: 0,
        source: ThetaSource::CopyAndScale,
        time_exponent: None,
    }
}

fn speed_index(speed: Speed) -> usize {
    usize::from(speed == Speed::Jogging)
}

/// The human approach speed of the condition, m/s: the study's mean for this condition (its
/// entry angle's own approach), or, for a library that does not record it, the nominal speed of
/// the speed class ([`HUMAN_SPEED_MPS`]).
pub fn human_approach_mps(skill: &ConditionSkill) -> f64 {
    skill.targets.approach_speed_mps.unwrap_or(HUMAN_SPEED_MPS[speed_index(skill.condition.speed)])
}

/// The scenario's approach speed, m/s: the robot TOML's when it sets one, else the human
/// approach of the condition ([`human_approach_mps`]), scaled by sqrt(s) under the
/// dynamic-similarity profile.
pub fn approach_speed_mps(robot: &RobotSummary, skill: &ConditionSkill) -> f64 {
    let i = speed_index(skill.condition.speed);
    robot.approach_mps[i].unwrap_or_else(|| match robot.profile {
        ScenarioProfile::Paper => human_approach_mps(skill),
        ScenarioProfile::DynamicSimilarity => human_approach_mps(skill) * scale(robot, skill).sqrt(),
    })
}

/// The scenario's approach velocity in the wall frame W (x along the wall, y away from it), m/s:
/// [`approach_speed_mps`] along the entry angle, `v (cos a_in, -sin a_in)`.
pub fn approach_velocity_mps(robot: &RobotSummary, skill: &ConditionSkill) -> [f64; 2] {
    let speed = approach_speed_mps(robot, skill);
    let a_in = skill.condition.entry_deg.to_radians();
    [speed * a_in.cos(), -speed * a_in.sin()]
}

/// The target CoM displacement 2 s after first contact in the wall frame (x, y), m: the human
/// one, scaled by sqrt(s) under the dynamic-similarity profile.
pub fn target_displacement_m(robot: &RobotSummary, skill: &ConditionSkill) -> [f64; 2] {
    let d = Vector3::new(skill.targets.displacement_2s_m[0], skill.targets.displacement_2s_m[1], 0.0);
    let d = match robot.profile {
        ScenarioProfile::Paper => d,
        ScenarioProfile::DynamicSimilarity => d * scale(robot, skill).sqrt(),
    };
    [d.x, d.y]
}

/// The hand path of a push is kept within this fraction of the robot's reach from the shoulder
/// (the paper: "scaled to lie within arm workspace"): a hand path beyond it would stretch the arm
/// straight, and a straight arm meets the wall as a rigid strut instead of a spring. The force
/// displacement `s (1/k) F` is added on top of the kept hand path, unclamped: it is a force
/// command written as a spring offset (the paper's bound 1/k = 0.002 allows "a maximum
/// position-offset of |d| < 0.548 m" on a 0.74 m Ballbot arm), and where the wall stops the hand
/// the spring makes `Kp_x` times it. Clamping it too caps every push at `Kp_x` times the few
/// centimetres between the wall and the workspace sphere: the PushBot's push then gave at most
/// 0.71 N s, the paper's up to 1.51.
pub const WORKSPACE_FRACTION: f64 = 0.95;

/// A hand target with its rates, shoulder frame: position (m), velocity (m/s), acceleration
/// (m/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Position, m.
    pub position_m: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Acceleration, m/s^2.
    pub acceleration_mps2: Vector3<f64>,
    /// Feed-forward force at the hand, N ([`ForceModel::FeedForward`]; zero otherwise).
    pub force_n: Vector3<f64>,
}

impl PathPoint {
    /// A point at rest.
    pub fn at_rest(position_m: Vector3<f64>) -> PathPoint {
        PathPoint {
            position_m,
            velocity_mps: Vector3::zeros(),
            acceleration_mps2: Vector3::zeros(),
            force_n: Vector3::zeros(),
        }
    }
}

/// A skill retargeted to one robot with theta = (phi, 1/k): paths in the robot's shoulder frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RetargetedSkill {
    /// Scale s = robot reach / human reach.
    pub scale: f64,
    /// Push duration, s.
    pub duration_s: f64,
    /// Freemotion hand target, shoulder frame, m.
    pub freemotion_m: Vector3<f64>,
    /// phi, degrees.
    pub phi_deg: f64,
    /// 1/k, m/N.
    pub inv_k: f64,
    /// Largest distance of the push's hand path from the shoulder, m ([`WORKSPACE_FRACTION`]
    /// of the reach).
    pub workspace_m: f64,
    /// How the force term is executed.
    pub force_model: ForceModel,
    /// Cartesian stiffness, N/m (the feed-forward force is the one the offset would make).
    kp_x: f64,
    skill: ConditionSkill,
    rotation: UnitQuaternion<f64>,
    /// `freemotion_m - push_m(0)`: what the push target's blend fades out (computed once).
    blend_offset_m: Vector3<f64>,
}

impl RetargetedSkill {
    /// Copies `skill`'s pushing trajectory into the robot's CoM frame, expresses it in the
    /// shoulder frame, scales it by s and rotates it by `phi_deg` about the vertical through the
    /// shoulder (paper IV-D: "rotating the complete pushing trajectory, including force
    /// displacements"); 1/k = `inv_k` scales the force term. The freemotion pose, where the hand
    /// waits for the wall, is scaled but not rotated: phi shapes the push, not where it starts.
    pub fn new(robot: &RobotSummary, skill: &ConditionSkill, phi_deg: f64, inv_k: f64) -> RetargetedSkill {
        let scale = scale(robot, skill);
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi_deg.to_radians());
        let sh = Vector3::from(skill.human.shoulder_in_com_m);
        let workspace_m = WORKSPACE_FRACTION * robot.reach_m;
        let freemotion_m = clamp_to_sphere((Vector3::from(skill.freemotion_hand_in_com_m) - sh) * scale, workspace_m);
        let mut retargeted = RetargetedSkill {
            scale,
            duration_s: duration_s(robot, skill),
            freemotion_m,
            phi_deg,
            inv_k,
            workspace_m,
            force_model: robot.force_model,
            kp_x: robot.kp_x,
            skill: skill.clone(),
            rotation,
            blend_offset_m: Vector3::zeros(),
        };
        retargeted.blend_offset_m = retargeted.freemotion_m - retargeted.push_m(0.0);
        retargeted
    }

    /// `freemotion_m - push_m(0)`: the offset between where the hand waits and where the push
    /// starts, which the push target's blend fades out ([`crate::reflex::push_target`]).
    pub fn blend_offset_m(&self) -> Vector3<f64> {
        self.blend_offset_m
    }

    /// The 1/k of the position path: the skill's under [`ForceModel::Offset`], 0 under
    /// [`ForceModel::FeedForward`] (the force comes as a force then).
    fn path_inv_k(&self) -> f64 {
        match self.force_model {
            ForceModel::Offset => self.inv_k,
            ForceModel::FeedForward => 0.0,
        }
    }

    /// The feed-forward force at normalised time `t`, shoulder frame, N: `Kp_x s (1/k) R F(t)`
    /// under [`ForceModel::FeedForward`], zero under [`ForceModel::Offset`].
    pub fn push_force_n(&self, t: f64) -> Vector3<f64> {
        self.push_force_of(&self.skill.force_in_com.eval(t.clamp(0.0, 1.0)))
    }

    /// [`push_force_n`](Self::push_force_n) of the skill's force `f` at some time.
    fn push_force_of(&self, f: &[f64; 3]) -> Vector3<f64> {
        match self.force_model {
            ForceModel::Offset => Vector3::zeros(),
            ForceModel::FeedForward => self.rotation * Vector3::from(*f) * (self.kp_x * self.scale * self.inv_k),
        }
    }

    /// The human skill it came from.
    pub fn skill(&self) -> &ConditionSkill {
        &self.skill
    }

    /// Push target at normalised time `t` in [0, 1], shoulder frame, m: the hand path kept
    /// within [`workspace_m`](Self::workspace_m) of the shoulder, plus the force displacement.
    pub fn push_m(&self, t: f64) -> Vector3<f64> {
        let t = t.clamp(0.0, 1.0);
        let zero = Vector3::zeros();
        let force = self.skill.force_in_com.eval(t);
        within_sphere(self.path_of(t, 0.0, &force), zero, zero, self.workspace_m).0 + self.offset_of(&force)
    }

    /// The push path as the skill gives it, before its hand path is kept inside the workspace.
    pub fn unclamped_push_m(&self, t: f64) -> Vector3<f64> {
        let t = t.clamp(0.0, 1.0);
        self.path_of(t, self.path_inv_k(), &self.skill.force_in_com.eval(t))
    }

    /// The skill's path `xi_push(t)` at inverse stiffness `inv_k`, in the shoulder frame, scaled
    /// and rotated, with the skill's force at `t` given (`force`), so that a caller needing the
    /// force too evaluates its series once.
    fn path_of(&self, t: f64, inv_k: f64, force: &[f64; 3]) -> Vector3<f64> {
        let sh = Vector3::from(self.skill.human.shoulder_in_com_m);
        self.rotation * ((Vector3::from(self.skill.xi_push_with(t, inv_k, force)) - sh) * self.scale)
    }

    /// The force displacement `s (1/k) R F` of the position path for the skill's force `force`
    /// at some time, m.
    fn offset_of(&self, force: &[f64; 3]) -> Vector3<f64> {
        self.rotation * Vector3::from(*force) * (self.scale * self.path_inv_k())
    }

    /// At normalised time `t`, shoulder frame, the skill's force evaluated once for both: the
    /// force displacement in the push target, m (`s (1/k) R F(t)` under [`ForceModel::Offset`],
    /// zero under [`ForceModel::FeedForward`]), and the force the push means to press with where
    /// the wall stops the hand, N (`Kp_x s (1/k) R F(t)` under either force model: the spring of
    /// the offset, or the feed-forward force).
    pub fn force_terms(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let force = self.skill.force_in_com.eval(t.clamp(0.0, 1.0));
        let offset = self.offset_of(&force);
        let expected = match self.force_model {
            ForceModel::Offset => offset * self.kp_x,
            ForceModel::FeedForward => self.push_force_of(&force),
        };
        (offset, expected)
    }

    /// The push target at normalised time `t` with its velocity and acceleration in real time:
    /// the hand path kept within the workspace ([`WORKSPACE_FRACTION`]; the analytic derivatives
    /// of the path divided by the duration and its square, their tangential parts where it is
    /// held on the workspace sphere) plus the force displacement `s (1/k) R F(t)` and its rate
    /// (not its acceleration: it moves the target into the wall, not the hand).
    pub fn push_point(&self, t: f64) -> PathPoint {
        let t = t.clamp(0.0, 1.0);
        // Each of the skill's series once: the force and its rate.
        let f = &self.skill.force_in_com;
        let (force, force_rate) = (f.eval(t), f.deriv(t));
        // The hand path (the skill at 1/k = 0) kept within the workspace, with its velocity and
        // acceleration in real time.
        let [d1, d2] = self.skill.xi_push_rates_with(t, 0.0, &force_rate);
        let (k1, k2) = (self.scale / self.duration_s, self.scale / (self.duration_s * self.duration_s));
        let (v, a) = (self.rotation * Vector3::from(d1) * k1, self.rotation * Vector3::from(d2) * k2);
        let (hand_m, hand_mps, acceleration_mps2) = within_sphere(self.path_of(t, 0.0, &force), v, a, self.workspace_m);
        let k = self.scale * self.path_inv_k();
        let offset_mps = self.rotation * Vector3::from(force_rate) * (k / self.duration_s);
        PathPoint {
            position_m: hand_m + self.offset_of(&force),
            velocity_mps: hand_mps + offset_mps,
            acceleration_mps2,
            force_n: self.push_force_of(&force),
        }
    }
}

/// A moving point `p` (velocity `v`, acceleration `a`) kept within the sphere of radius `r`
/// about the origin: unchanged inside; outside, scaled back onto the sphere with the tangential
/// parts of its rates, `d/dt (r p / |p|) = (r / |p|) (I - u u') p'` (the curvature term of the
/// second derivative is left out: it is second order in the small tangential motion).
pub fn within_sphere(
    p: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
    r: f64,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let n = p.norm();
    if n <= r {
        return (p, v, a);
    }
    let u = p / n;
    let f = r / n;
    (u * r, (v - u * u.dot(&v)) * f, (a - u * u.dot(&a)) * f)
}

/// `p` scaled back onto the sphere of radius `r` when it lies outside.
fn clamp_to_sphere(p: Vector3<f64>, r: f64) -> Vector3<f64> {
    let n = p.norm();
    if n > r { p * (r / n) } else { p }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small robot of the unit tests (the reflex's too).
    pub(crate) fn robot() -> RobotSummary {
        RobotSummary {
            name: "r".into(),
            mass_kg: 10.0,
            reach_m: 0.35,
            kp_x: 200.0,
            inv_k_max: 0.01,
            profile: ScenarioProfile::DynamicSimilarity,
            approach_mps: [None, Some(0.9)],
            force_model: ForceModel::Offset,
            time_exponent: DEFAULT_TIME_EXPONENT,
            base_link: Some("body".into()),
            shoulder_in_base_m: Some([0.05, -0.1, 0.2]),
        }
    }

    /// The golden file's skill.
    pub(crate) fn skill() -> ConditionSkill {
        let text = include_str!("../../proto/tests/golden/skill_library.json");
        let lib: pushoff_proto::SkillLibrary = serde_json::from_str(text).unwrap();
        lib.skills[0].clone()
    }

    #[test]
    fn scale_duration_speed_targets_and_copy_and_scale_by_hand() {
        let (r, k) = (robot(), skill());
        // Human reach 0.6875 m, mass 70.5 kg, duration 0.35 s, displacement (1.5, 1.25) m.
        let s = 0.35 / 0.6875;
        assert!((scale(&r, &k) - s).abs() < 1e-15);
        assert!((duration_s(&r, &k) - 0.35 * s.sqrt()).abs() < 1e-15);
        let human_time = RobotSummary { time_exponent: 0.0, ..r.clone() };
        assert!((duration_s(&human_time, &k) - 0.35).abs() < 1e-15, "exponent 0: the human's duration");
        let length_time = RobotSummary { time_exponent: 1.0, ..r.clone() };
        assert!((duration_s(&length_time, &k) - 0.35 * s).abs() < 1e-15, "exponent 1: scaled like a length");
        // The condition's own human approach (1.25 m/s in the sample), not the speed class's.
        assert!((approach_speed_mps(&r, &k) - 1.25 * s.sqrt()).abs() < 1e-15);
        let d = target_displacement_m(&r, &k);
        assert!((d[0] - 1.5 * s.sqrt()).abs() < 1e-15 && (d[1] - 1.25 * s.sqrt()).abs() < 1e-15);
        let theta = copy_and_scale(&r, &k);
        assert_eq!((theta.phi_deg, theta.source), (0.0, ThetaSource::CopyAndScale));
        assert!((theta.inv_k - (10.0 / 70.5) / (s * 200.0)).abs() < 1e-15);
        let paper = RobotSummary { profile: ScenarioProfile::Paper, ..r.clone() };
        assert!((approach_speed_mps(&paper, &k) - 1.25).abs() < 1e-15);
        let old = ConditionSkill {
            targets: pushoff_proto::SkillTargets { approach_speed_mps: None, ..k.targets.clone() },
            ..k.clone()
        };
        assert!((approach_speed_mps(&paper, &old) - 1.3).abs() < 1e-15, "a library without it: the class speed");
        let d = target_displacement_m(&paper, &k);
        assert!((d[0] - 1.5).abs() < 1e-15 && (d[1] - 1.25).abs() < 1e-15, "unscaled: {d:?}");
        let stiff = RobotSummary { inv_k_max: 1e-4, ..r };
        assert!((dynamic_similarity_inv_k(&stiff, &k) - 1e-4).abs() < 1e-18, "clamped to the bound");
    }

    #[test]
    fn phi_rotates_the_push_about_the_shoulder_vertical() {
        let (r, k) = (robot(), skill());
        let a = RetargetedSkill::new(&r, &k, 0.0, 0.001);
        let b = RetargetedSkill::new(&r, &k, 90.0, 0.001);
        for t in [0.0, 0.5, 1.0] {
            let (p, q) = (a.push_m(t), b.push_m(t));
            // A quarter turn about z: (x, y, z) -> (-y, x, z).
            assert!((q.x + p.y).abs() < 1e-12 && (q.y - p.x).abs() < 1e-12 && (q.z - p.z).abs() < 1e-12);
        }
        // The force term moves the target by (1/k) F, scaled by s.
        let stiff = RetargetedSkill::new(&r, &k, 0.0, 0.0);
        let f = k.force_in_com.eval(0.3);
        let d = (a.push_m(0.3) - stiff.push_m(0.3)) / a.scale;
        for i in 0..3 {
            assert!((d[i] - 0.001 * f[i]).abs() < 1e-12);
        }
    }
}
