//! The Cartesian impedance controller of the paper's IV-B (gains in Table II):
//! `tau = C qd + G + J^T (Lambda xdd_d + Kp e + Kd ed + F_ff) + N (Kpq eq + Kdq eqd)`, with
//! `N = I - J# J` for redundant arms and `N = I` otherwise. It reads the control model
//! ([`Chain`]), never the simulator, as on a real robot. Position task, shoulder/base frame.
//! `ed` is `-xd` (the hand's velocity damped, [`Damping::Hand`], the default: the paper's skill
//! controller sends positions) or `xd_d - xd` ([`Damping::Error`]), the robot TOML's
//! `[gains] damping`.
//!
//! The paper (and `DESIGN.md` section 5) write `J^T (xdd_d + Kp e + Kd ed)`: an acceleration
//! added to forces, right only for a hand of 1 kg effective mass. Here the desired acceleration
//! is scaled by the task-space inertia `Lambda = (J M^-1 J^T)^-1` (the force that accelerates
//! the hand so), see [`task_inertia`]. Unscaled, the 0.08 kg PushBot arm got about twelve times
//! the force its push path asks for: its elbow spun at up to 770 rad/s and rapier's multibody
//! then lost a third of the robot's momentum in free flight.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use serde::Deserialize;

use crate::dynamics::Chain;

/// The `[gains]` table (Table II).
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Cartesian stiffness, N/m.
    pub kp_x: f64,
    /// Cartesian damping, N s/m.
    pub kd_x: f64,
    /// Joint stiffness, N m/rad.
    pub kp_q: f64,
    /// Joint damping, N m s/rad.
    pub kd_q: f64,
    /// Project the joint term into the null space (redundant arms).
    pub null_space_projection: bool,
    /// What `Kd_x` damps ([`Damping`]; default [`Damping::Hand`]).
    #[serde(default)]
    pub damping: Damping,
}

/// What the Cartesian damping `Kd_x ed` of the impedance law acts on (`[gains] damping`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Damping {
    /// The hand's velocity, `ed = -xd` (the default): the paper's skill controller sends the
    /// impedance controller a position each step (IV-C), and `e_x` and its derivative come from
    /// the arm's state (IV-B). The push path's acceleration is still fed forward.
    #[default]
    Hand,
    /// The error's rate with the target's velocity, `ed = xd_d - xd` (the push path's analytic
    /// rate, the force displacement's included). On a hand the wall stops, `Kd_x` times a target
    /// moving at metres per second into it is a force of its own: the Ballbot's F+ then reached
    /// 1388 N where the paper's stays under 965 N (README, "Status").
    Error,
}

/// A Cartesian impedance controller for one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianImpedance {
    /// Gains (Table II).
    pub gains: Gains,
    /// Joint-space rest pose.
    pub neutral_q: Vec<f64>,
}

/// What the controller is asked to track, in the arm's base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianCommand {
    /// Desired end-effector position, m.
    pub position_m: Vector3<f64>,
    /// Desired velocity, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Desired (feed-forward) acceleration, m/s^2.
    pub acceleration_mps2: Vector3<f64>,
    /// Feed-forward force at the end effector, N (the alternative force model; zero for the
    /// paper's).
    pub force_n: Vector3<f64>,
}

impl CartesianCommand {
    /// Holding `position_m` at rest, no feed-forward.
    pub fn hold(position_m: Vector3<f64>) -> CartesianCommand {
        CartesianCommand {
            position_m,
            velocity_mps: Vector3::zeros(),
            acceleration_mps2: Vector3::zeros(),
            force_n: Vector3::zeros(),
        }
    }
}

impl CartesianImpedance {
    /// Joint torques for the arm state `q, qd` and `command`; `gravity_in_base` is gravity in
    /// the arm's base frame.
    pub fn torque(
        &self,
        chain: &Chain,
        q: &[f64],
        qd: &[f64],
        command: &CartesianCommand,
        gravity_in_base: &Vector3<f64>,
    ) -> DVector<f64> {
        let n = chain.dof();
        let g = &self.gains;
        let posed = chain.at(q);
        let x = posed.forward_kinematics().translation.vector;
        let jac: DMatrix<f64> = posed.jacobian().rows(0, 3).into_owned();
        let qd_v = DVector::from_column_slice(qd);
        let xd = &jac * &qd_v;
        let e = command.position_m - x;
        let xd = Vector3::new(xd[0], xd[1], xd[2]);
        let ed = match g.damping {
            Damping::Hand => -xd,
            Damping::Error => command.velocity_mps - xd,
        };
        let f = task_inertia_of(posed.mass_matrix(), &jac) * command.acceleration_mps2
            + e * g.kp_x
            + ed * g.kd_x
            + command.force_n;
        let tau_cmd = jac.transpose() * DVector::from_column_slice(f.as_slice());
        let tau_f = posed.coriolis(qd) + posed.gravity(gravity_in_base);
        let tau_q = DVector::from_iterator(n, (0..n).map(|i| g.kp_q * (self.neutral_q[i] - q[i]) - g.kd_q * qd[i]));
        let tau_n = if g.null_space_projection {
            let pinv = jac.clone().pseudo_inverse(1e-9).unwrap_or_else(|_| DMatrix::zeros(n, 3));
            (DMatrix::identity(n, n) - pinv * &jac) * tau_q
        } else {
            tau_q
        };
        tau_f + tau_cmd + tau_n
    }
}

/// Smallest singular value of `J M^-1 J^T` kept, relative to its largest, in [`task_inertia`]:
/// a direction the arm can hardly move in (stretched straight, or out of a planar arm's plane)
/// gets no acceleration feed-forward instead of an unbounded one.
pub const TASK_INERTIA_RCOND: f64 = 1e-2;

/// The hand's task-space inertia `Lambda = (J M^-1 J^T)^-1` at `q` (3x3, kg), `jac` the position
/// rows of the Jacobian: the inverse over the singular directions of `J M^-1 J^T` at least
/// [`TASK_INERTIA_RCOND`] of its largest (zero in the others).
pub fn task_inertia(chain: &Chain, q: &[f64], jac: &DMatrix<f64>) -> Matrix3<f64> {
    task_inertia_of(chain.mass_matrix(q), jac)
}

/// [`task_inertia`] of the mass matrix `m`.
fn task_inertia_of(m: DMatrix<f64>, jac: &DMatrix<f64>) -> Matrix3<f64> {
    let Some(m_inv) = m.cholesky().map(|c| c.inverse()) else { return Matrix3::zeros() };
    let a = jac * m_inv * jac.transpose();
    let a = Matrix3::from_iterator(a.iter().copied());
    let svd = a.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else { return Matrix3::zeros() };
    let largest = svd.singular_values.max();
    let mut inv = Matrix3::zeros();
    for i in 0..3 {
        let s = svd.singular_values[i];
        if s > TASK_INERTIA_RCOND * largest && s > 0.0 {
            inv += v_t.row(i).transpose() * u.column(i).transpose() / s;
        }
    }
    inv
}
