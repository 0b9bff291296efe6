//! `pushoff-sim`: the robot side of pushoff.
//!
//! - [`Robot`]: a URDF plus a robot TOML (`sim-agents/robots/*.toml`): the pushing arm chain,
//!   Cartesian impedance gains (Table II), locomotion model, held joints and skill bounds. Broken
//!   URDFs and TOMLs naming links that do not exist are errors that say so.
//! - [`Chain`]: the control model of an arm from the same URDF parse: forward kinematics,
//!   geometric Jacobians, RNEA (inverse dynamics, gravity, Coriolis) and CRBA (mass matrix).
//! - The rapier world ([`add_robot`], [`add_colliders`], [`add_wall`]): the URDF as a rapier3d-f64
//!   multibody at 1 kHz (fixed links merged, virtual-link runs collapsed, rigid holds locked).
//! - Controllers: [`CartesianImpedance`], the Ballbot's [`Balancer`] (LQR on [`PlanarBallbot`]) in
//!   [`BallbotSim`], and the [`Reflex`] state machine.
//! - [`rollout`]: a retargeted skill ([`Retargeted`]) run on a robot for one condition, with the
//!   paper's costs in a [`pushoff_proto::RolloutOutcome`]; [`write_rollout_mcap`] and
//!   [`write_rollouts_mcap`] log rollouts for Foxglove.
//! - The `pushoff-agent` binary: `rollout` (one push, optionally `--json` and `--mcap`) and
//!   `copy-scale` (the copy-and-scale table).
//!
//! ```
//! use pushoff_sim::Robot;
//! let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
//! let ballbot = Robot::load(&dir.join("ballbot.toml")).unwrap();
//! assert_eq!(ballbot.arm.dof(), 7);
//! assert!((ballbot.total_mass_kg - 94.952).abs() < 1e-9);
//! let q = ballbot.config.arm.neutral_q_rad.clone();
//! let g = ballbot.arm.gravity(&q, &nalgebra::Vector3::new(0.0, 0.0, -9.81));
//! assert_eq!(g.len(), 7);
//! ```
#![deny(missing_docs)]

mod balance;
mod ballbot;
mod control;
mod dynamics;
mod mcap_log;
mod robot;
mod rollout;
mod world;

pub use balance::{BalanceGoal, Balancer, BallbotState, PlanarBallbot};
pub use ballbot::{BallbotSim, LQR_Q, LQR_R};
pub use control::{CartesianCommand, CartesianImpedance};
pub use dynamics::{
    Chain, ChainJoint, JointKind, SpatialInertia, motion_transform, skew, spatial_inertia, transform_inertia,
};
pub use mcap_log::{
    CASE_GAP_S, LogError, RolloutCaseMessage, RolloutStateMessage, write_rollout_mcap, write_rollouts_mcap,
};
pub use pushoff_proto::{ConditionSkill, SkillLibrary};
pub use robot::{
    ArmConfig, Gains, Locomotion, Robot, RobotConfig, RobotError, SkillBounds, build_chain, link_inertia, urdf_pose,
};
pub use world::{
    GRAVITY_MPS2, SimJoint, SimRobot, add_colliders, add_floor, add_robot, add_robot_locked, add_wall, clear_efforts,
    drive_arm, from_pose, from_vec, linear_momentum, new_world, to_pose, to_vec, wall_normal_impulse,
};

/// The folder of the robots that ship with the crate.
pub fn robots_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}
pub use rollout::{
    COST_RATE_HZ, DT_S, HORIZON_S, HUMAN_SPEED_MPS, MAX_WAIT_S, Reflex, ReflexMode, Retargeted, RolloutError,
    SCENE_EVERY_STEPS, TraceSample, rollout,
};
