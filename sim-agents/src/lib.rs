//! `pushoff-sim`: the robot side of pushoff.
//!
//! - [`Robot`]: a URDF plus a robot TOML (`sim-agents/robots/*.toml`): the pushing arm chain,
//!   Cartesian impedance gains (Table II), locomotion model, held joints, scenario and skill
//!   bounds; [`Robot::load`] is the one validation point of both files (a URDF that is not a
//!   tree of possible links, a xacro file, a TOML naming what the URDF lacks: errors that say
//!   so); [`robot_toml_schema`]: what a robot TOML may hold, as a JSON Schema.
//!   [`shipped`]: the robots and default skill library embedded in every binary.
//! - [`Chain`]: the control model of an arm from the same URDF parse: forward kinematics,
//!   geometric Jacobians, RNEA (inverse dynamics, gravity, Coriolis) and CRBA (mass matrix).
//! - The rapier world ([`add_robot`], [`add_colliders`], [`add_wall`]): the URDF as a rapier3d-f64
//!   multibody stepping [`DT_S`] (fixed links merged, virtual-link runs collapsed, rigid holds
//!   locked).
//! - Controllers: [`CartesianImpedance`] (the desired acceleration scaled by the hand's
//!   [`task_inertia`]), the Ballbot's [`Balancer`] (LQR on [`PlanarBallbot`]) in [`BallbotSim`],
//!   and the [`Reflex`] state machine over a retargeted skill ([`pushoff_skill::retarget`]); the
//!   other arm is locked, held by PD or a [`SecondArm`] following the reflex ([`HoldMode`]).
//! - [`rollout`]: a retargeted skill run on a robot for one condition ([`Platform`]: the body
//!   of each [`LocomotionModel`]), scored by [`costs`] into a [`pushoff_proto::RolloutOutcome`];
//!   [`write_rollout_mcap`] and [`write_rollouts_mcap`] log rollouts for Foxglove,
//!   [`write_trace_csv`] a rollout's trace as CSV.
//! - [`agent`]: a sim agent over Zenoh: leases trials from a server, runs them, puts their
//!   outcomes (fetching skills and robots it lacks).
//! - [`LiveView`] ([`live`]): the same channels served live on a Foxglove WebSocket server
//!   (`--foxglove HOST:PORT`): an agent's rollouts as they run, a server's campaigns.
//! - [`scan`]: rollouts of a grid of theta, the least c_t and the least e_p on it.
//! - [`describe`]: what the simulator makes of a robot ([`RobotDescription`]: rigid bodies,
//!   degrees of freedom, colliders and mesh stand-ins, the arm's joints, the TOML's settings).
//! - [`mount`]: an arm's URDF made a robot: mounted on a hovercraft base with a knob on its hand,
//!   and a first robot TOML ([`MountOptions`]; the iiwabot is its arm mounted so).
//! - The `pushoff-agent` binary: `run` (an agent), `rollout` (one push, optionally `--json`,
//!   `--mcap` and `--csv`), `copy-scale` (the copy-and-scale table), `scan` (a grid of theta), `describe`
//!   and `mount`.
//!
//! ```
//! use pushoff_sim::shipped;
//! let ballbot = shipped::robot("ballbot").unwrap();
//! assert_eq!(ballbot.arm.dof(), 7);
//! assert!((ballbot.total_mass_kg - 94.952).abs() < 1e-9);
//! let q = ballbot.config.arm.neutral_q_rad.clone();
//! let g = ballbot.arm.gravity(&q, &nalgebra::Vector3::new(0.0, 0.0, -9.81));
//! assert_eq!(g.len(), 7);
//! assert!(shipped::robot("robbie").unwrap_err().to_string().contains("shipped robots: pushbot, ballbot"));
//! ```
#![deny(missing_docs)]

mod actuation;
pub mod agent;
mod balance;
mod ballbot;
mod control;
pub mod costs;
mod describe;
mod dynamics;
pub mod live;
mod mcap_log;
mod mount;
mod multibody;
mod platform;
mod reflex;
mod robot;
mod robot_config;
mod rollout;
pub mod scan;
pub mod shipped;
mod trace_csv;
mod urdf_model;
mod world;

pub use actuation::{clear_efforts, drive_arm};
pub use balance::{BalanceGoal, Balancer, BallbotState, PlanarBallbot};
pub use ballbot::{BallbotSim, LQR_Q, LQR_R};
pub use control::{CartesianCommand, CartesianImpedance, Damping, Gains, TASK_INERTIA_RCOND, task_inertia};
pub use costs::{COST_RATE_HZ, HORIZON_S, SCENE_EVERY_STEPS, TraceSample};
pub use describe::{ArmJointInfo, ColliderInfo, RobotDescription, describe};
pub use dynamics::{
    Chain, ChainJoint, JointKind, PosedChain, SpatialInertia, motion_transform, skew, spatial_inertia,
    transform_inertia,
};
pub use live::{LiveError, LiveView};
pub use mcap_log::{CASE_GAP_S, LogError, write_rollout_mcap, write_rollouts_mcap};
pub use mount::{MOUNT_JOINTS, MOUNT_LINKS, MountError, MountOptions, Mounted, mount};
pub use multibody::{
    SimJoint, SimRobot, VIRTUAL_LINK_MAX_KG, add_colliders, add_robot, add_robot_locked, external_normal_impulse,
    linear_momentum, mesh_links, mesh_stand_in,
};
pub use platform::{FALL_LEAN_RAD, Platform};
pub use pushoff_proto::{ConditionSkill, SkillLibrary};
pub use reflex::{PUSH_BLEND_FRACTION, Reflex, ReflexMode};
pub use robot::{Robot, RobotError};
pub use robot_config::{
    ArmConfig, Hold, HoldMode, Locomotion, LocomotionModel, RobotConfig, ScenarioConfig, SecondArm, SkillBounds,
    robot_toml_schema,
};
pub use rollout::{
    Approaches, CONTACT_MARGIN, EvaluateOptions, MAX_APPROACHES, MAX_WAIT_S, RolloutError, RolloutObserver,
    SkillParams, WALL_CLEARANCE_M, evaluate, position_error_bound_m, rollout, rollout_outcome, rollout_with,
};
pub use trace_csv::{TRACE_CSV_COLUMNS, trace_csv_joint_columns, write_trace_csv};
pub use urdf_model::{
    ChainError, UrdfError, balance_inertia, build_chain, link_inertia, parse_urdf, urdf_pose, validate_urdf,
};
pub use world::{
    DT_S, GRAVITY_MPS2, SimError, WallContacts, add_floor, add_wall, from_pose, from_vec, new_world, to_pose, to_vec,
    wall_impulse_by_contact, wall_normal_impulse,
};
