//! Physically consistent synthetic push-off recordings (`DESIGN.md` section 4).
//!
//! Each push is a point-mass simulation of the body's CoM driven by the wall force, the feet and
//! gravity, so impulse-momentum holds by construction. A skeleton is then posed around it (gait,
//! arm swing, the right hand reaching for the wall and staying fixed on it during the contact) and
//! translated so that its cylinder-model CoM *is* the simulated CoM. Sensors add noise: joint
//! centres (1.5 mm), wall force (0.8 N plus a constant offset per axis), quantisation.
//!
//! Calibration: each push draws its wall impulse, peak force and normal momentum change around the
//! paper's Table I means for its condition, scaled by a per-subject factor (mass and strength)
//! whose mean over the subjects is 1, and per-push noise. The analysis then has to find these
//! numbers again from the signals: segmentation, filtering and windows all act on them.

use std::f64::consts::PI;

use nalgebra::Vector3;
use pushoff_proto::{Condition, Sex, Speed, Subject};

use crate::body::{ComMode, Joint, MassModel};
use crate::recording::{GroundTruth, Pose, Recording, Wrench};
use crate::rng::Rng;
use crate::table::{Table1Row, paper_row};

type V3 = Vector3<f64>;

/// Gravity, m/s^2.
pub const GRAVITY_MPS2: f64 = 9.81;

/// Seconds before the contact averaged for the "before" velocity: [t0 - 0.30, t0 - 0.10].
pub const WINDOW_BEFORE_S: [f64; 2] = [0.30, 0.10];
/// Seconds after the contact averaged for the "after" velocity: [tf + 0.10, tf + 0.30].
pub const WINDOW_AFTER_S: [f64; 2] = [0.10, 0.30];

/// Settings of a synthetic study.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    /// Seed of everything random.
    pub seed: u64,
    /// Number of subjects (the paper: 11, 5 male and 6 female; males are every other one).
    pub n_subjects: usize,
    /// Repetitions per condition (the paper: 3).
    pub repetitions: u32,
    /// Conditions (default: the 18 of the study grid; each needs a Table I row to calibrate from).
    pub conditions: Vec<Condition>,
    /// Mocap frame rate, Hz (integer).
    pub mocap_rate_hz: f64,
    /// Wall sensor rate, Hz (integer).
    pub wall_rate_hz: f64,
    /// Joint-centre noise, m (standard deviation per coordinate).
    pub joint_noise_m: f64,
    /// Wall force noise, N (standard deviation per axis).
    pub force_noise_n: f64,
    /// Largest constant force offset per axis, N (drawn per recording).
    pub force_offset_n: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            seed: 1,
            n_subjects: 11,
            repetitions: 3,
            conditions: Condition::study_grid(),
            mocap_rate_hz: 120.0,
            wall_rate_hz: 1000.0,
            joint_noise_m: 0.0015,
            force_noise_n: 0.8,
            force_offset_n: 3.0,
        }
    }
}

/// Why a synthetic study cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    /// A condition without a Table I row to calibrate from.
    #[error("condition {condition} has no Table I row to calibrate the generator from")]
    Uncalibrated {
        /// The condition's name.
        condition: String,
    },
    /// Rates that are not positive integers with a common multiple of at most 30 kHz.
    #[error(
        "rates must be positive whole numbers of Hz with a common multiple <= 30000 (mocap {mocap_hz}, wall {wall_hz})"
    )]
    Rates {
        /// Mocap rate.
        mocap_hz: f64,
        /// Wall rate.
        wall_hz: f64,
    },
    /// Zero subjects or repetitions.
    #[error("need at least one subject and one repetition")]
    Empty,
}

/// A synthetic subject: the public [`Subject`] plus the hidden traits that shape their pushes.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSubject {
    /// Who.
    pub subject: Subject,
    /// Segment lengths, m.
    pub anthro: Anthropometry,
    /// Scale of this subject's wall impulse relative to the study mean (mean over subjects 1).
    pub impulse_scale: f64,
    /// Scale of the peak force.
    pub force_scale: f64,
    /// Scale of the normal momentum change.
    pub momentum_scale: f64,
    /// Walking and jogging approach speed along the wall for 0-degree entries, m/s.
    pub speed0_mps: [f64; 2],
    /// Step frequency, Hz, walking and jogging.
    pub step_hz: [f64; 2],
    /// How far ahead of the shoulder the hand lands, m.
    pub hand_lead_m: f64,
}

/// Segment lengths and widths of a skeleton, metres (from height, after Winter's proportions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anthropometry {
    /// Vertex to cervicale.
    pub head_m: f64,
    /// Cervicale to mid-hip.
    pub trunk_m: f64,
    /// Half the shoulder width.
    pub shoulder_half_m: f64,
    /// Shoulder drop below the cervicale.
    pub shoulder_drop_m: f64,
    /// Half the hip joint spacing.
    pub hip_half_m: f64,
    /// Shoulder to elbow.
    pub upper_arm_m: f64,
    /// Elbow to wrist.
    pub forearm_m: f64,
    /// Wrist to palm centre.
    pub hand_m: f64,
    /// Hip to knee.
    pub thigh_m: f64,
    /// Knee to ankle.
    pub shank_m: f64,
    /// Ankle to toe tip.
    pub foot_m: f64,
}

impl Anthropometry {
    /// Proportions of a standing height.
    pub fn from_height(h: f64) -> Self {
        Anthropometry {
            head_m: 0.155 * h,
            trunk_m: 0.315 * h,
            shoulder_half_m: 0.115 * h,
            shoulder_drop_m: 0.027 * h,
            hip_half_m: 0.05 * h,
            upper_arm_m: 0.186 * h,
            forearm_m: 0.146 * h,
            hand_m: 0.06 * h,
            thigh_m: 0.245 * h,
            shank_m: 0.246 * h,
            foot_m: 0.152 * h,
        }
    }

    /// Shoulder to palm, arm straight.
    pub fn reach_m(&self) -> f64 {
        self.upper_arm_m + self.forearm_m + self.hand_m
    }
}

fn lcm(a: u64, b: u64) -> u64 {
    fn gcd(a: u64, b: u64) -> u64 {
        if b == 0 { a } else { gcd(b, a % b) }
    }
    a / gcd(a, b) * b
}

impl SynthConfig {
    /// Checks the settings and returns the simulation rate (a common multiple of both rates).
    pub fn validate(&self) -> Result<u64, SynthError> {
        if self.n_subjects == 0 || self.repetitions == 0 || self.conditions.is_empty() {
            return Err(SynthError::Empty);
        }
        let bad = SynthError::Rates { mocap_hz: self.mocap_rate_hz, wall_hz: self.wall_rate_hz };
        let whole = |r: f64| r > 0.0 && r.fract() == 0.0 && r <= 30000.0;
        if !whole(self.mocap_rate_hz) || !whole(self.wall_rate_hz) {
            return Err(bad);
        }
        let l = lcm(self.mocap_rate_hz as u64, self.wall_rate_hz as u64);
        if l > 30000 {
            return Err(bad);
        }
        for c in &self.conditions {
            if paper_row(c).is_none() {
                return Err(SynthError::Uncalibrated { condition: c.name() });
            }
        }
        // At least 2 kHz so the contact is resolved finely.
        Ok(l * 2000_u64.div_ceil(l))
    }

    /// The subjects of the study.
    pub fn subjects(&self) -> Vec<SynthSubject> {
        let mut rng = Rng::derive(self.seed, 0x5EB1EC7);
        let mut subs: Vec<SynthSubject> = (0..self.n_subjects)
            .map(|i| {
                // 11 subjects: 5 male (odd positions), 6 female.
                let sex = if i % 2 == 1 { Sex::Male } else { Sex::Female };
                let (m_mean, h_mean) = match sex {
                    Sex::Male => (78.0, 1.79),
                    Sex::Female => (62.0, 1.66),
                };
                let height_m = rng.normal_clamped(h_mean, 0.06);
                let bmi_scale = rng.normal_clamped(1.0, 0.08);
                let mass_kg = m_mean * (height_m / h_mean).powi(2) * bmi_scale;
                let strength = (0.22 * rng.normal().clamp(-2.5, 2.5)).exp();
                SynthSubject {
                    subject: Subject {
                        id: format!("S{:02}", i + 1),
                        mass_kg: (mass_kg * 10.0).round() / 10.0,
                        height_m: (height_m * 1000.0).round() / 1000.0,
                        sex,
                    },
                    anthro: Anthropometry::from_height(height_m),
                    impulse_scale: mass_kg * strength,
                    force_scale: mass_kg * strength.powf(0.4) * (0.06 * rng.normal().clamp(-2.5, 2.5)).exp(),
                    momentum_scale: mass_kg * (0.1 * rng.normal().clamp(-2.5, 2.5)).exp(),
                    speed0_mps: [rng.normal_clamped(1.30, 0.08), rng.normal_clamped(2.0, 0.12)],
                    step_hz: [rng.normal_clamped(1.85, 0.08), rng.normal_clamped(2.7, 0.1)],
                    hand_lead_m: rng.range(0.0, 0.08),
                }
            })
            .collect();
        // Normalise the hidden scales so their mean over the subjects is exactly 1: the study
        // means then sit on the calibration targets, up to per-push noise.
        let n = subs.len() as f64;
        let mean = |f: &dyn Fn(&SynthSubject) -> f64| subs.iter().map(f).sum::<f64>() / n;
        let (mi, mf, mm) = (mean(&|s| s.impulse_scale), mean(&|s| s.force_scale), mean(&|s| s.momentum_scale));
        for s in &mut subs {
            s.impulse_scale /= mi;
            s.force_scale /= mf;
            s.momentum_scale /= mm;
        }
        subs
    }
}

/// Everything about one synthetic push before sensors: forces, velocities, geometry.
struct PushPlan {
    mass: f64,
    t0: f64,
    duration: f64,
    peak_n: f64,
    shape_p: f64,
    shape_q: f64,
    mu_x: f64,
    mu_z: f64,
    v_in: V3,
    redirect_n_s: V3,
    osc: [f64; 5],
    omega: f64,
    psi_in: f64,
    psi_out: f64,
    z_amp: f64,
    z_phase: f64,
}

fn smoothstep(s: f64) -> (f64, f64) {
    // Quintic smooth step and its derivative (C2).
    if s <= 0.0 {
        (0.0, 0.0)
    } else if s >= 1.0 {
        (1.0, 0.0)
    } else {
        (s * s * s * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) * (1.0 - s))
    }
}

impl PushPlan {
    fn tf(&self) -> f64 {
        self.t0 + self.duration
    }

    /// Normal wall force on the body (+y in W), N.
    fn normal_force(&self, t: f64) -> f64 {
        let s = (t - self.t0) / self.duration;
        if s <= 0.0 || s >= 1.0 {
            return 0.0;
        }
        self.peak_n * (PI * s.powf(self.shape_p)).sin().max(0.0).powf(self.shape_q)
    }

    /// Wall force on the body in W, N.
    fn wall_force(&self, t: f64) -> V3 {
        let n = self.normal_force(t);
        V3::new(self.mu_x * n, n, self.mu_z * n)
    }

    /// Weight of the foot redirect impulse (a smooth bump over [t0 - 0.1, tf + 0.1], integral 1).
    fn bump(&self, t: f64) -> f64 {
        let (a, b) = (self.t0 - 0.1, self.tf() + 0.1);
        if t <= a || t >= b {
            return 0.0;
        }
        let s = (t - a) / (b - a);
        2.0 * (PI * s).sin().powi(2) / (b - a)
    }

    /// Integral of [`Self::bump`] from -inf to t.
    fn bump_integral(&self, t: f64) -> f64 {
        let (a, b) = (self.t0 - 0.1, self.tf() + 0.1);
        let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
        s - (2.0 * PI * s).sin() / (2.0 * PI)
    }

    /// Heading (yaw of B in W) and its rate.
    fn heading(&self, t: f64) -> (f64, f64) {
        let (a, b) = (self.t0 - 0.1, self.tf() + 0.6);
        let (s, ds) = smoothstep((t - a) / (b - a));
        (self.psi_in + (self.psi_out - self.psi_in) * s, (self.psi_out - self.psi_in) * ds / (b - a))
    }

    /// Gait velocity oscillation in W and its time derivative.
    fn oscillation(&self, t: f64) -> (V3, V3) {
        let (psi, dpsi) = self.heading(t);
        let fwd = V3::new(psi.cos(), psi.sin(), 0.0);
        let left = V3::new(-psi.sin(), psi.cos(), 0.0);
        let [af, al, p0, p1, _] = self.osc;
        let w = self.omega;
        let (sf, cf) = (w * t + p0).sin_cos();
        let (sl, cl) = (0.5 * w * t + p1).sin_cos();
        let v = af * sf * fwd + al * sl * left;
        // d fwd/dt = dpsi * left, d left/dt = -dpsi * fwd.
        let dv = af * w * cf * fwd + af * sf * dpsi * left + al * 0.5 * w * cl * left - al * sl * dpsi * fwd;
        (v, dv)
    }

    /// Vertical CoM offset, velocity, acceleration.
    fn vertical(&self, t: f64) -> (f64, f64, f64) {
        let (s, c) = (self.omega * t + self.z_phase).sin_cos();
        (self.z_amp * c, -self.z_amp * self.omega * s, -self.z_amp * self.omega * self.omega * c)
    }
}

fn shape_integral(p: f64, q: f64) -> f64 {
    let n = 4000;
    let h = 1.0 / f64::from(n);
    let f = |s: f64| (PI * s.powf(p)).sin().max(0.0).powf(q);
    // Simpson's rule.
    let mut acc = f(0.0) + f(1.0);
    for i in 1..n {
        acc += if i % 2 == 1 { 4.0 } else { 2.0 } * f(f64::from(i) * h);
    }
    acc * h / 3.0
}

fn plan_push(
    sub: &SynthSubject,
    condition: &Condition,
    row: &Table1Row,
    row_45_0: Option<&Table1Row>,
    rng: &mut Rng,
) -> PushPlan {
    let m = sub.subject.mass_kg;
    let speed_ix = match condition.speed {
        Speed::Walking => 0,
        Speed::Jogging => 1,
    };
    let a_in = condition.entry_deg.to_radians();
    let noise = |rng: &mut Rng, sd: f64| (1.0 + sd * rng.normal()).clamp(1.0 - 3.0 * sd, 1.0 + 3.0 * sd);
    let impulse = row.jn_mean_n_s * sub.impulse_scale * noise(rng, 0.15);
    let mut peak = row.fw_max_mean_n * sub.force_scale * noise(rng, 0.08);
    let dp_n = row.dptn_mean_n_s * sub.momentum_scale * noise(rng, 0.10);

    // Approach speed: given for 0-degree entries; for angled entries it is what makes the 45-0
    // condition's momentum change (which only stops the approach) come out as observed.
    let v_in_speed = if condition.entry_deg == 0.0 {
        sub.speed0_mps[speed_ix] * noise(rng, 0.04)
    } else {
        let r = row_45_0.unwrap_or(row);
        let base = r.dptn_mean_n_s * sub.momentum_scale / (m * a_in.sin());
        if condition.exit_deg == 0.0 { dp_n / (m * a_in.sin()) } else { base * noise(rng, 0.04) }
    };
    let v_in = V3::new(v_in_speed * a_in.cos(), -v_in_speed * a_in.sin(), 0.0);

    // Exit: the normal component follows from the momentum change, the direction from the exit
    // angle (with a few degrees of scatter; a 90-degree exit is never quite reached).
    let a_out = (condition.exit_deg + 3.0 * rng.normal().clamp(-2.0, 2.0)).clamp(0.0, 86.0).to_radians();
    let v_out_n = (dp_n / m + v_in.y).max(if condition.exit_deg > 0.0 { 0.15 } else { 0.0 });
    let v_out = if condition.exit_deg == 0.0 {
        V3::new(v_in_speed * noise(rng, 0.05), 0.0, 0.0)
    } else {
        V3::new(v_out_n / a_out.tan(), v_out_n, 0.0)
    };

    let shape_p = rng.range(0.8, 1.25);
    let shape_q = rng.range(1.0, 1.6);
    let shape_integral = shape_integral(shape_p, shape_q);
    let mut duration = impulse / (peak * shape_integral);
    if !(0.15..=0.7).contains(&duration) {
        duration = duration.clamp(0.15, 0.7);
        peak = impulse / (duration * shape_integral);
    }
    let mu_x = -rng.range(0.05, 0.2) * v_in.x.signum();
    let mu_z = rng.range(-0.15, 0.05);
    let wall_impulse = V3::new(mu_x, 1.0, mu_z) * impulse;
    let redirect = m * (v_out - v_in) - V3::new(wall_impulse.x, wall_impulse.y, 0.0);

    let (af, al, za) = match condition.speed {
        Speed::Walking => (0.04, 0.025, 0.015),
        Speed::Jogging => (0.06, 0.03, 0.022),
    };
    let psi_in = -a_in + 2f64.to_radians() * rng.normal().clamp(-2.0, 2.0);
    let psi_out = a_out * rng.range(0.85, 1.0);
    PushPlan {
        mass: m,
        t0: 1.5 + rng.range(0.0, 0.05),
        duration,
        peak_n: peak,
        shape_p,
        shape_q,
        mu_x,
        mu_z,
        v_in,
        redirect_n_s: redirect,
        osc: [af, al, rng.range(0.0, 2.0 * PI), rng.range(0.0, 2.0 * PI), 0.0],
        omega: 2.0 * PI * sub.step_hz[speed_ix],
        psi_in,
        psi_out,
        z_amp: za,
        z_phase: rng.range(0.0, 2.0 * PI),
    }
}

/// Skeleton posture in the heading frame (x forward, y left, z up), origin on the floor under
/// the pelvis, without the right arm (filled in later). Returns joints and the gait phase.
fn posture(a: &Anthropometry, speed: Speed, t: f64, omega: f64, phase: f64) -> [V3; 19] {
    let mut j = [V3::zeros(); 19];
    let stride = 0.5 * omega * t + phase;
    let (thigh_amp, knee_base, knee_amp, arm_amp, elbow) = match speed {
        Speed::Walking => (0.38, 0.15, 0.35, 0.3, 0.35),
        Speed::Jogging => (0.55, 0.35, 0.6, 0.5, 1.4),
    };
    let lean: f64 = match speed {
        Speed::Walking => 0.06,
        Speed::Jogging => 0.12,
    };
    let hip_h = a.thigh_m + a.shank_m + 0.039 * (a.thigh_m / 0.245) - 0.02;
    let pelvis = V3::new(0.0, 0.0, hip_h);
    let up = V3::new(lean.sin(), 0.0, lean.cos());
    j[Joint::Pelvis.index()] = pelvis;
    let neck = pelvis + up * a.trunk_m;
    j[Joint::Neck.index()] = neck;
    j[Joint::HeadTop.index()] = neck + up * a.head_m;
    let sh_base = neck - up * a.shoulder_drop_m;
    j[Joint::RShoulder.index()] = sh_base + V3::new(0.0, -a.shoulder_half_m, 0.0);
    j[Joint::LShoulder.index()] = sh_base + V3::new(0.0, a.shoulder_half_m, 0.0);
    for (side, hip, knee, ankle, toe, sgn) in [
        (1.0, Joint::RHip, Joint::RKnee, Joint::RAnkle, Joint::RToe, -1.0),
        (-1.0, Joint::LHip, Joint::LKnee, Joint::LAnkle, Joint::LToe, 1.0),
    ] {
        let hp = pelvis + V3::new(0.0, sgn * a.hip_half_m, 0.0);
        let alpha = side * thigh_amp * stride.sin();
        let beta = knee_base + knee_amp * (0.5 + 0.5 * (stride * side + 1.0).sin()).powi(2);
        let kn = hp + a.thigh_m * V3::new(alpha.sin(), 0.0, -alpha.cos());
        let an = kn + a.shank_m * V3::new((alpha - beta).sin(), 0.0, -(alpha - beta).cos());
        let to = an + a.foot_m * V3::new((alpha - beta + 1.4).sin(), 0.0, -(alpha - beta + 1.4).cos());
        j[hip.index()] = hp;
        j[knee.index()] = kn;
        j[ankle.index()] = an;
        j[toe.index()] = to;
    }
    // Left arm swings with the right leg.
    let gamma = arm_amp * stride.sin();
    let ls = j[Joint::LShoulder.index()];
    let le = ls + a.upper_arm_m * V3::new(gamma.sin(), 0.02, -gamma.cos());
    let lw = le + a.forearm_m * V3::new((gamma + elbow).sin(), 0.0, -(gamma + elbow).cos());
    let lh = lw + a.hand_m * V3::new((gamma + elbow).sin(), 0.0, -(gamma + elbow).cos());
    j[Joint::LElbow.index()] = le;
    j[Joint::LWrist.index()] = lw;
    j[Joint::LHand.index()] = lh;
    j
}

/// Right hand's natural (swinging) position relative to the shoulder, in the heading frame.
fn natural_right_hand(a: &Anthropometry, speed: Speed, t: f64, omega: f64, phase: f64) -> V3 {
    let stride = 0.5 * omega * t + phase;
    let (arm_amp, reach_frac) = match speed {
        Speed::Walking => (0.3, 0.93),
        Speed::Jogging => (0.5, 0.72),
    };
    let gamma = -arm_amp * stride.sin() + 0.15;
    a.reach_m() * reach_frac * V3::new(gamma.sin(), -0.08, -gamma.cos()).normalize()
}

/// Right arm from shoulder and palm: the wrist on the line towards the shoulder, the elbow by
/// two-link inverse kinematics bending down, out and back.
fn right_arm(a: &Anthropometry, shoulder: V3, palm: V3, yaw: f64) -> (V3, V3, V3) {
    let mut palm = palm;
    let max = 0.97 * a.reach_m();
    let d = palm - shoulder;
    if d.norm() > max {
        palm = shoulder + d * (max / d.norm());
    }
    let to_shoulder = (shoulder - palm).normalize();
    let wrist = palm + to_shoulder * a.hand_m;
    let sw = wrist - shoulder;
    let dist = sw.norm().max(1e-6);
    let axis = sw / dist;
    let (l1, l2) = (a.upper_arm_m, a.forearm_m);
    let along = ((l1 * l1 - l2 * l2 + dist * dist) / (2.0 * dist)).clamp(-l1, l1);
    let perp = (l1 * l1 - along * along).max(0.0).sqrt();
    let (s, c) = yaw.sin_cos();
    let pole_local = V3::new(-0.3, -0.6, -1.0);
    let pole = V3::new(c * pole_local.x - s * pole_local.y, s * pole_local.x + c * pole_local.y, pole_local.z);
    let mut bend = pole - axis * pole.dot(&axis);
    if bend.norm() < 1e-9 {
        bend = V3::new(0.0, 0.0, -1.0) - axis * (-axis.z);
    }
    let elbow = shoulder + axis * along + bend.normalize() * perp;
    (elbow, wrist, palm)
}

fn rot_z(yaw: f64, v: V3) -> V3 {
    let (s, c) = yaw.sin_cos();
    V3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// What every step of one synthetic push shares.
struct PushSim<'a> {
    config: &'a SynthConfig,
    plan: PushPlan,
    a: Anthropometry,
    model: MassModel,
    speed: Speed,
    gait_phase: f64,
    sim_rate: f64,
}

/// The CoM on the simulation grid: times, cumulative wall impulse, velocity, position.
struct Dynamics {
    times: Vec<f64>,
    wall_imp: Vec<V3>,
    vel: Vec<V3>,
    com: Vec<V3>,
}

impl PushSim<'_> {
    /// Step 1: the CoM driven by the approach, the gait, the wall impulse and the feet's
    /// redirect; its height follows the posture with the gait's vertical oscillation.
    fn dynamics(&self) -> Dynamics {
        let plan = &self.plan;
        let total_s = plan.t0 + 2.6;
        let dt = 1.0 / self.sim_rate;
        let n = (total_s * self.sim_rate).round() as usize + 1;
        let times: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        // Cumulative wall impulse by the trapezoid rule on a 4x finer grid (exact to well below 1e-6).
        let mut wall_imp = vec![V3::zeros(); n];
        for i in 1..n {
            let mut acc = V3::zeros();
            let sub_n = 4;
            for k in 0..sub_n {
                let ta = times[i - 1] + dt * f64::from(k) / f64::from(sub_n);
                let tb = ta + dt / f64::from(sub_n);
                acc += (plan.wall_force(ta) + plan.wall_force(tb)) * (0.5 * dt / f64::from(sub_n));
            }
            wall_imp[i] = wall_imp[i - 1] + acc;
        }
        let osc0 = plan.oscillation(0.0).0;
        let mut vel = vec![V3::zeros(); n];
        for i in 0..n {
            let t = times[i];
            let (_, vz, _) = plan.vertical(t);
            let mut v = plan.v_in + plan.oscillation(t).0 - osc0
                + (wall_imp[i] + plan.redirect_n_s * plan.bump_integral(t)) / plan.mass;
            v.z = vz;
            vel[i] = v;
        }
        let rest = posture(&self.a, self.speed, 0.0, plan.omega, self.gait_phase).map(|p| [p.x, p.y, p.z]);
        let z_nominal = self.model.com(&rest)[2];
        let mut com = vec![V3::zeros(); n];
        com[0] = V3::new(0.0, 0.0, z_nominal + plan.vertical(0.0).0);
        for i in 1..n {
            com[i] = com[i - 1] + (vel[i - 1] + vel[i]) * (0.5 * dt);
            com[i].z = z_nominal + plan.vertical(times[i]).0;
        }
        Dynamics { times, wall_imp, vel, com }
    }

    /// Step 2: where the hand meets the wall. The CoM path is shifted so that the farthest
    /// shoulder-hand distance during the contact is 88 % of the reach; returns the palm on the
    /// wall.
    fn place_on_wall(&self, sub: &SynthSubject, d: &mut Dynamics, rng: &mut Rng) -> V3 {
        let plan = &self.plan;
        let n = d.times.len();
        let i0 = (plan.t0 * self.sim_rate).ceil() as usize;
        let i1 = ((plan.tf() * self.sim_rate).floor() as usize).min(n - 1);
        let shoulder_rel = |i: usize| {
            let (psi, _) = plan.heading(d.times[i]);
            let p = posture(&self.a, self.speed, d.times[i], plan.omega, self.gait_phase);
            let c = self.model.com(&p.map(|v| [v.x, v.y, v.z]));
            rot_z(psi, p[Joint::RShoulder.index()] - V3::new(c[0], c[1], c[2]))
        };
        let contact_idx: Vec<usize> = (i0..=i1).step_by(10).collect();
        let shoulders: Vec<V3> = contact_idx.iter().map(|&i| d.com[i] + shoulder_rel(i)).collect();
        let mean_sx = shoulders.iter().map(|s| s.x).sum::<f64>() / shoulders.len() as f64;
        let (psi0, _) = plan.heading(plan.t0);
        let hand_x = mean_sx + sub.hand_lead_m * psi0.cos();
        let hand_z = shoulders[0].z - 0.1 - rng.range(0.0, 0.08);
        let target = 0.88 * self.a.reach_m();
        let max_dist = |dy: f64| {
            shoulders
                .iter()
                .map(|s| ((s.x - hand_x).powi(2) + (s.y + dy).powi(2) + (s.z - hand_z).powi(2)).sqrt())
                .fold(0.0, f64::max)
        };
        // Bisection on the wall-normal offset so the farthest shoulder-hand distance is `target`.
        let min_y = shoulders.iter().map(|s| s.y).fold(f64::INFINITY, f64::min);
        let (mut lo, mut hi) = (-min_y + 0.05, -min_y + 3.0);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if max_dist(mid) > target { hi = mid } else { lo = mid }
        }
        let dy = lo;
        let contact_x = rng.range(-0.1, 0.1);
        let shift = V3::new(contact_x - hand_x, dy, 0.0);
        for c in &mut d.com {
            *c += V3::new(shift.x, shift.y, 0.0);
        }
        V3::new(contact_x, 0.0, hand_z)
    }

    /// The skeleton of frame time `t` with its CoM at `com`: the posture turned to the heading,
    /// the right arm reaching from its swing to the palm on the wall and back, translated until
    /// the cylinder model's CoM is `com` (to 1e-13 m).
    fn skeleton(&self, t: f64, com: V3, palm_on_wall: V3) -> [[f64; 3]; 19] {
        let plan = &self.plan;
        let (psi, _) = plan.heading(t);
        let local = posture(&self.a, self.speed, t, plan.omega, self.gait_phase);
        let natural_rel = rot_z(psi, natural_right_hand(&self.a, self.speed, t, plan.omega, self.gait_phase));
        let (reach_start, release_end, tf) = (plan.t0 - 0.35, plan.tf() + 0.4, plan.tf());
        let blend = if t < plan.t0 {
            smoothstep((t - reach_start) / (plan.t0 - reach_start)).0
        } else if t <= tf {
            1.0
        } else {
            1.0 - smoothstep((t - tf) / (release_end - tf)).0
        };
        let build = |trans: V3| -> [[f64; 3]; 19] {
            let mut w = local.map(|p| rot_z(psi, p) + trans);
            let sh = w[Joint::RShoulder.index()];
            let natural = sh + natural_rel;
            let palm = natural * (1.0 - blend) + palm_on_wall * blend;
            let (e, wr, p) = right_arm(&self.a, sh, palm, psi);
            w[Joint::RElbow.index()] = e;
            w[Joint::RWrist.index()] = wr;
            w[Joint::RHand.index()] = p;
            w.map(|v| [v.x, v.y, v.z])
        };
        let mut trans = com;
        let mut joints = build(trans);
        for _ in 0..60 {
            let c = self.model.com(&joints);
            let err = com - V3::new(c[0], c[1], c[2]);
            if err.norm() < 1e-13 {
                break;
            }
            trans += err;
            joints = build(trans);
        }
        joints
    }

    /// Step 3: the lab pose of the wall, and the noisy skeleton at every mocap frame in the lab
    /// frame, with the truth (CoM, velocity, heading) per frame.
    fn mocap(&self, d: &Dynamics, palm_on_wall: V3, rng: &mut Rng) -> (Pose, Vec<Vec<[f64; 3]>>, Truth) {
        let mocap_step = (self.sim_rate / self.config.mocap_rate_hz).round() as usize;
        let n_frames = (d.times.len() - 1) / mocap_step + 1;
        let pose = Pose::from_yaw(rng.range(-PI, PI), [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), 0.0]);
        let mut frames = Vec::with_capacity(n_frames);
        let mut truth = Truth::default();
        for f in 0..n_frames {
            let i = f * mocap_step;
            let t = d.times[i];
            let joints = self.skeleton(t, d.com[i], palm_on_wall);
            let noisy: Vec<[f64; 3]> = joints
                .iter()
                .map(|p| {
                    let q = [0, 1, 2].map(|k| p[k] + self.config.joint_noise_m * rng.normal());
                    pose.apply(q).map(|v| (v * 1e5).round() / 1e5)
                })
                .collect();
            frames.push(noisy);
            truth.com.push([d.com[i].x, d.com[i].y, d.com[i].z]);
            truth.vel.push([d.vel[i].x, d.vel[i].y, d.vel[i].z]);
            truth.heading.push(self.plan.heading(t).0);
        }
        (pose, frames, truth)
    }

    /// Step 4: the wall sensor (offset, noise, rounding) and the true foot forces at the wall rate.
    fn wall_and_feet(&self, d: &Dynamics, palm_on_wall: V3, rng: &mut Rng) -> (Vec<Wrench>, Vec<[f64; 3]>) {
        let (config, plan) = (self.config, &self.plan);
        let wall_step = (self.sim_rate / config.wall_rate_hz).round() as usize;
        let n_wall = (d.times.len() - 1) / wall_step + 1;
        let offset = [0, 1, 2].map(|_| rng.range(-config.force_offset_n, config.force_offset_n));
        let mut wall = Vec::with_capacity(n_wall);
        let mut feet = Vec::with_capacity(n_wall);
        for k in 0..n_wall {
            let t = d.times[k * wall_step];
            let on_body = plan.wall_force(t);
            let on_wall = -on_body;
            let torque = palm_on_wall.cross(&on_wall);
            let force_n = [0, 1, 2]
                .map(|i| ((on_wall[i] + offset[i] + config.force_noise_n * rng.normal()) * 100.0).round() / 100.0);
            let torque_nm = [0, 1, 2].map(|i| ((torque[i] + 0.05 * rng.normal()) * 1000.0).round() / 1000.0);
            wall.push(Wrench { force_n, torque_nm });
            let (_, dosc) = plan.oscillation(t);
            let (_, _, az) = plan.vertical(t);
            let mut foot = dosc * plan.mass + plan.redirect_n_s * plan.bump(t);
            foot.z = plan.mass * (GRAVITY_MPS2 + az) - on_body.z;
            feet.push([foot.x, foot.y, foot.z]);
        }
        (wall, feet)
    }
}

/// The per-frame truth of a synthetic push.
#[derive(Default)]
struct Truth {
    com: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    heading: Vec<f64>,
}

/// One synthetic push: the recording (what a lab would have) and its ground truth.
pub fn synthesize_push(
    config: &SynthConfig,
    sub: &SynthSubject,
    subject_index: usize,
    condition: &Condition,
    repetition: u32,
) -> Result<(Recording, GroundTruth), SynthError> {
    let sim_rate = config.validate()?;
    let row = paper_row(condition).ok_or_else(|| SynthError::Uncalibrated { condition: condition.name() })?;
    let row_45_0 = if condition.entry_deg > 0.0 {
        paper_row(&Condition { speed: condition.speed, entry_deg: condition.entry_deg, exit_deg: 0.0 })
    } else {
        None
    };
    let cond_index = Condition::study_grid().iter().position(|c| c.same_as(condition, 1e-9)).unwrap_or(99) as u64;
    let stream = (subject_index as u64) << 32 | cond_index << 8 | u64::from(repetition);
    let mut rng = Rng::derive(config.seed, stream);
    let plan = plan_push(sub, condition, &row, row_45_0.as_ref(), &mut rng);
    let gait_phase = rng.range(0.0, 2.0 * PI);
    let sim = PushSim {
        config,
        plan,
        a: sub.anthro,
        model: MassModel::new(&sub.subject, ComMode::CylinderCentre),
        speed: condition.speed,
        gait_phase,
        sim_rate: sim_rate as f64,
    };
    let mut d = sim.dynamics();
    let palm_on_wall = sim.place_on_wall(sub, &mut d, &mut rng);
    let (pose, frames, truth) = sim.mocap(&d, palm_on_wall, &mut rng);
    let (wall, feet) = sim.wall_and_feet(&d, palm_on_wall, &mut rng);
    let (plan, tf, n) = (&sim.plan, sim.plan.tf(), d.times.len());
    let name = format!("{}-{}-r{}", sub.subject.id, condition.name(), repetition);
    let recording = Recording {
        name: name.clone(),
        subject: sub.subject.clone(),
        condition: *condition,
        repetition,
        source: format!("pushoff synth seed {}", config.seed),
        world_from_wall: pose,
        mocap_rate_hz: config.mocap_rate_hz,
        mocap_start_s: 0.0,
        joint_names: Joint::ALL.iter().map(|j| j.name().to_owned()).collect(),
        joints_m: frames,
        wall_rate_hz: config.wall_rate_hz,
        wall_start_s: 0.0,
        wall,
    };
    let truth = GroundTruth {
        recording: name,
        mocap_rate_hz: config.mocap_rate_hz,
        com_m: truth.com,
        com_velocity_mps: truth.vel,
        heading_rad: truth.heading,
        wall_rate_hz: config.wall_rate_hz,
        foot_force_n: feet,
        contact_s: [plan.t0, tf],
        wall_normal_impulse_n_s: d.wall_imp[n - 1].y,
        peak_force_n: plan.peak_n,
        delta_p_tn_n_s: plan.mass
            * (window_mean(&d.times, &d.vel, tf + WINDOW_AFTER_S[0], tf + WINDOW_AFTER_S[1])
                - window_mean(&d.times, &d.vel, plan.t0 - WINDOW_BEFORE_S[0], plan.t0 - WINDOW_BEFORE_S[1])),
    };
    Ok((recording, truth))
}

fn window_mean(times: &[f64], vel: &[V3], a: f64, b: f64) -> f64 {
    let (sum, count) = times
        .iter()
        .zip(vel)
        .filter(|(t, _)| **t >= a && **t <= b)
        .fold((0.0, 0usize), |(s, c), (_, v)| (s + v.y, c + 1));
    sum / count.max(1) as f64
}

/// The whole study: every subject, condition and repetition, in that order (deterministic for a
/// seed; computed in parallel).
pub fn synthesize_study(config: &SynthConfig) -> Result<Vec<(Recording, GroundTruth)>, SynthError> {
    use rayon::prelude::*;
    config.validate()?;
    let subjects = config.subjects();
    let jobs: Vec<(usize, Condition, u32)> = (0..subjects.len())
        .flat_map(|s| config.conditions.iter().flat_map(move |c| (1..=config.repetitions).map(move |r| (s, *c, r))))
        .collect();
    jobs.par_iter().map(|(s, c, r)| synthesize_push(config, &subjects[*s], *s, c, *r)).collect()
}
