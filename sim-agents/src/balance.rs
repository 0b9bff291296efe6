//! The Ballbot's balancing controller: an LQR on the planar ball-and-pendulum model, applied
//! to each horizontal axis, with the whole-robot CoM (arms included) as the lean measurement
//! (CoM compensation), a velocity reference as the outer loop, and a yaw drive.

use nalgebra::{Matrix4, Vector4};

use crate::world::GRAVITY_MPS2;

/// Parameters of the planar model: a ball of mass `ball_mass_kg`, inertia `ball_inertia_kgm2`
/// and radius `ball_radius_m` under a rigid body of mass `body_mass_kg` whose CoM is
/// `com_height_m` above the ball centre, with pitch inertia `body_inertia_kgm2` about its CoM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarBallbot {
    /// Ball mass, kg.
    pub ball_mass_kg: f64,
    /// Ball inertia about its centre, kg m^2.
    pub ball_inertia_kgm2: f64,
    /// Ball radius, m.
    pub ball_radius_m: f64,
    /// Mass above the ball, kg.
    pub body_mass_kg: f64,
    /// Height of its CoM above the ball centre, m.
    pub com_height_m: f64,
    /// Its pitch inertia about its CoM, kg m^2.
    pub body_inertia_kgm2: f64,
}

impl PlanarBallbot {
    /// Linearised continuous dynamics `sd = A s + B tau` for `s = [theta, phi, theta_d, phi_d]`
    /// (ball rotation angle, lean from vertical) with the drive torque `tau` on the ball (and
    /// `-tau` on the body).
    pub fn linearised(&self) -> (Matrix4<f64>, Vector4<f64>) {
        let (mb, ib, r) = (self.ball_mass_kg, self.ball_inertia_kgm2, self.ball_radius_m);
        let (m, l, i) = (self.body_mass_kg, self.com_height_m, self.body_inertia_kgm2);
        // Mass matrix in (theta, phi): rolling without slipping, x = r theta.
        let m11 = (mb + m) * r * r + ib;
        let m12 = m * r * l;
        let m22 = m * l * l + i;
        let det = m11 * m22 - m12 * m12;
        let inv = [[m22 / det, -m12 / det], [-m12 / det, m11 / det]];
        // Generalised forces: gravity m g l phi on phi; tau on theta, -tau on phi.
        let g = m * GRAVITY_MPS2 * l;
        let mut a = Matrix4::zeros();
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 1)] = inv[0][1] * g;
        a[(3, 1)] = inv[1][1] * g;
        let b = Vector4::new(0.0, 0.0, inv[0][0] - inv[0][1], inv[1][0] - inv[1][1]);
        (a, b)
    }

    /// Discrete-time LQR gains for step `dt_s` (zero-order hold by a truncated series), state
    /// weights `q` and input weight `r`: `tau = -K (s - s_ref)`.
    pub fn lqr(&self, dt_s: f64, q: [f64; 4], r: f64) -> Option<Vector4<f64>> {
        let (a, b) = self.linearised();
        // exp(A dt) and its integral times B by the series (A dt is small).
        let mut ad = Matrix4::identity();
        let mut term = Matrix4::identity();
        let mut integral = Matrix4::identity() * dt_s;
        let mut iterm = Matrix4::identity() * dt_s;
        for k in 1..12 {
            term = term * a * (dt_s / f64::from(k));
            ad += term;
            iterm = iterm * a * (dt_s / f64::from(k + 1));
            integral += iterm;
        }
        let bd = integral * b;
        let qm = Matrix4::from_diagonal(&Vector4::from(q));
        let mut p = qm;
        for _ in 0..200_000 {
            let btpb = r + (bd.transpose() * p * bd)[0];
            let k = (bd.transpose() * p * ad) / btpb;
            let next = qm + ad.transpose() * p * ad - ad.transpose() * p * bd * k;
            let diff = (next - p).abs().max();
            p = next;
            if diff < 1e-10 * p.abs().max() {
                let btpb = r + (bd.transpose() * p * bd)[0];
                return Some(((bd.transpose() * p * ad) / btpb).transpose());
            }
        }
        None
    }
}

/// What the balancer measures (world frame), as a real Ballbot would from its IMU and encoders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallbotState {
    /// Ball centre, m.
    pub ball_m: nalgebra::Vector3<f64>,
    /// Ball centre velocity, m/s.
    pub ball_velocity_mps: nalgebra::Vector3<f64>,
    /// Whole-robot CoM, m.
    pub com_m: nalgebra::Vector3<f64>,
    /// Body angular velocity, rad/s.
    pub body_rate_rps: nalgebra::Vector3<f64>,
    /// Body yaw, rad.
    pub yaw_rad: f64,
}

/// Goals of the balancer for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceGoal {
    /// Ball position to hold (x, y), m, or None for no position hold.
    pub position_m: Option<[f64; 2]>,
    /// Ball velocity reference (x, y), m/s.
    pub velocity_mps: [f64; 2],
    /// Yaw to hold, rad, or None for a passive, damped yaw.
    pub yaw_rad: Option<f64>,
}

/// LQR balancing per horizontal axis plus a yaw drive.
#[derive(Debug, Clone, PartialEq)]
pub struct Balancer {
    /// LQR gains for `[theta, phi, theta_d, phi_d]`.
    pub k: Vector4<f64>,
    /// Ball radius, m.
    pub radius_m: f64,
    /// Yaw stiffness, N m/rad.
    pub yaw_kp: f64,
    /// Yaw damping, N m s/rad.
    pub yaw_kd: f64,
}

impl Balancer {
    /// Drive torques for one tick, world frame: `(on_ball, on_body)`. The lean drive acts between
    /// ball and body (`on_body` includes its negative). The yaw drive turns the body against the
    /// drive mechanism, which rolls on the ball but cannot spin it about the vertical: its
    /// reaction goes to the ground, so it appears on the body only (applying it to the ball
    /// instead makes the rolling ball precess and the balance diverge).
    pub fn torques(&self, s: &BallbotState, goal: &BalanceGoal) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        let on_ball = self.torque_on_ball(s, goal);
        let yaw = self.yaw_torque(s, goal);
        (on_ball, nalgebra::Vector3::new(-on_ball.x, -on_ball.y, yaw))
    }

    /// Yaw drive torque on the body about the vertical, N m.
    pub fn yaw_torque(&self, s: &BallbotState, goal: &BalanceGoal) -> f64 {
        match goal.yaw_rad {
            Some(y) => {
                let e = (y - s.yaw_rad + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                self.yaw_kp * e - self.yaw_kd * s.body_rate_rps.z
            }
            None => -self.yaw_kd * s.body_rate_rps.z,
        }
    }

    /// Lean drive torque on the ball, world frame (zero about the vertical).
    pub fn torque_on_ball(&self, s: &BallbotState, goal: &BalanceGoal) -> nalgebra::Vector3<f64> {
        let r = self.radius_m;
        let rel = s.com_m - s.ball_m;
        let plane = |pos: f64, vel: f64, lean: f64, lean_rate: f64, axis: usize| {
            let (pos_err, pos_gain) = match goal.position_m {
                Some(p) => ((pos - p[axis]) / r, 1.0),
                None => (0.0, 0.0),
            };
            let err = Vector4::new(pos_err * pos_gain, lean, (vel - goal.velocity_mps[axis]) / r, lean_rate);
            -self.k.dot(&err)
        };
        let tau_x = plane(s.ball_m.x, s.ball_velocity_mps.x, rel.x.atan2(rel.z), s.body_rate_rps.y, 0);
        let tau_y = plane(s.ball_m.y, s.ball_velocity_mps.y, rel.y.atan2(rel.z), -s.body_rate_rps.x, 1);
        nalgebra::Vector3::new(-tau_y, tau_x, 0.0)
    }
}
