//! The robot TOML's tables (`DESIGN.md` section 5): the pushing arm, its compliance, the
//! locomotion model, the held arm (locked, PD or a second arm following the reflex), the
//! scenario and the skill's bounds, as read; [`crate::robot::Robot::load`] checks them against
//! the URDF.

use std::path::PathBuf;

use nalgebra::Vector3;
use pushoff_proto::ScenarioProfile;
use serde::Deserialize;

use crate::control::{CartesianCommand, Gains};
use crate::dynamics::Chain;

/// The `[arm]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// Link the arm hangs from; commands are in its shoulder frame.
    pub base_link: String,
    /// End-effector link.
    pub end_link: String,
    /// Reach used for retargeting, m (default: the chain's length).
    pub reach_m: Option<f64>,
    /// Joint-space rest pose, one value per arm joint.
    pub neutral_q_rad: Vec<f64>,
    /// A sprung hand: a prismatic joint on the arm's path whose spring and damper the simulator
    /// applies (the controller's model holds it at 0), so that the hand's impact on the wall is
    /// a spring's, not a rigid strut's.
    #[serde(default)]
    pub compliance: Option<Compliance>,
}

/// The optional `[arm.compliance]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Compliance {
    /// The prismatic joint (between the hand and its contact link, say).
    pub joint: String,
    /// Spring stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// Damping, N s/m (also read as `damping_ns_per_m`, its older spelling).
    #[serde(alias = "damping_ns_per_m")]
    pub damping_n_s_per_m: f64,
}

/// How a robot moves over the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum LocomotionModel {
    /// Planar base joints on a frictionless floor, passive yaw, no propulsion (the PushBot).
    Hovercraft,
    /// A body balancing on a ball through a spherical joint (the Ballbot).
    Ballbot,
}

/// The `[locomotion]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Locomotion {
    /// The locomotion model.
    pub model: LocomotionModel,
    /// The URDF's root link as simulated (fixed for a hovercraft's virtual base).
    pub root_link: String,
    /// Hovercraft: the prismatic joints along the floor, x then y.
    #[serde(default)]
    pub planar_joints: Vec<String>,
    /// The body's yaw joint.
    pub yaw_joint: String,
    /// The link whose pose is the body (heading, CoM frame of the skill).
    pub body_link: String,
    /// Hovercraft: gains `[kp (N m/rad), kd (N m s/rad)]` of a drive that holds the heading
    /// during the approach, until first contact (then the yaw is passive, as the Ballbot's); by
    /// default none (the PushBot's yaw is passive throughout). A heavy arm on a light base needs
    /// it: swinging to its freemotion pose would turn the base away from the wall.
    #[serde(default)]
    pub approach_yaw_hold: Option<[f64; 2]>,
}

/// What the held joints (the other arm, say) do during a rollout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum HoldMode {
    /// Locked at `q` in simulation: a rigid hold removes their DoFs from rapier's multibody,
    /// which makes each step cheaper.
    Locked,
    /// Held at `q` by joint-space PD with gravity compensation (the default).
    #[default]
    Pd,
    /// The held joints are a second arm that follows the reflex controller (paper Fig. 9,
    /// bottom: the Ballbot's second arm meets the wall and shares the impact): a Cartesian
    /// impedance controller with the pushing arm's gains and `q` as its rest pose. It holds its
    /// rest pose in freemotion (the approach is the held arm's), and from the start of the push
    /// moves, blended in as the pushing hand's target is, onto the pushing hand's target moved
    /// by `hand_offset_m` and kept within its own workspace ([`SecondArm::follow`]); in recovery
    /// it returns to rest. Its hand's contact starts the push as the pushing hand's does, and
    /// its wall impulse is part of J and F+.
    Reflex,
}

/// The optional `[hold]` table: joints held at a pose (e.g. the other arm), locked, by PD, or
/// as a second arm that follows the reflex controller ([`HoldMode`]).
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Hold {
    /// Joint names (for `mode = "reflex"`: the second arm's chain, in order).
    pub joints: Vec<String>,
    /// Target positions, rad or m (the rest pose of a reflex-following arm).
    pub q: Vec<f64>,
    /// Stiffness.
    pub kp: f64,
    /// Damping.
    pub kd: f64,
    /// Older spelling of `mode = "locked"` (default false: `mode` decides).
    #[serde(default)]
    pub rigid: bool,
    /// What the held joints do (default `pd`, or `locked` when `rigid = true`).
    #[serde(default)]
    pub mode: Option<HoldMode>,
    /// `mode = "reflex"`: the second arm's hand link (it must have a collision shape).
    #[serde(default)]
    pub end_link: Option<String>,
    /// `mode = "reflex"`: where the second hand's target lies from the pushing hand's, in the
    /// arm base frame, m (default zero: both hands go for the same point).
    #[serde(default)]
    pub hand_offset_m: [f64; 3],
    /// A sprung second hand (`[hold.compliance]`, as `[arm.compliance]`): applied in `pd` and
    /// `reflex` modes; a locked hold locks the slide at 0 too.
    #[serde(default)]
    pub compliance: Option<Compliance>,
}

impl Hold {
    /// The mode the table asks for.
    pub fn mode(&self) -> HoldMode {
        match self.mode {
            Some(m) => m,
            None if self.rigid => HoldMode::Locked,
            None => HoldMode::Pd,
        }
    }
}

/// A second arm that follows the reflex controller (`[hold] mode = "reflex"`).
#[derive(Debug, Clone)]
pub struct SecondArm {
    /// Its chain from `arm.base_link` to `hold.end_link` (the held joints).
    pub chain: Chain,
    /// Its shoulder (first joint at q = 0) in `arm.base_link`.
    pub shoulder_m: Vector3<f64>,
    /// Largest distance of its target from its shoulder, m (the same fraction of its chain
    /// length as the pushing arm's workspace, `retarget::WORKSPACE_FRACTION`).
    pub workspace_m: f64,
    /// Its target's offset from the pushing hand's, arm base frame, m.
    pub hand_offset_m: Vector3<f64>,
    /// Its hand link.
    pub end_link: String,
    /// Its hand at the held pose `hold.q`, arm base frame, m.
    pub rest_hand_m: Vector3<f64>,
}

impl SecondArm {
    /// The second hand's command (arm base frame) for the pushing hand's `command` and the
    /// reflex controller's engagement `(w, dw/dt, d2w/dt2)` ([`crate::Reflex::engagement`]):
    /// from its rest position (w = 0, freemotion: the approach is the held arm's) towards the
    /// pushing hand's target moved by the offset and held within its workspace sphere (w = 1,
    /// the push), with the velocity and acceleration of that blend and the force feed-forward
    /// scaled by w.
    pub fn follow(&self, command: &CartesianCommand, engagement: (f64, f64, f64)) -> CartesianCommand {
        let (w, dw, ddw) = engagement;
        let (p, v, a) = pushoff_skill::retarget::within_sphere(
            command.position_m + self.hand_offset_m - self.shoulder_m,
            command.velocity_mps,
            command.acceleration_mps2,
            self.workspace_m,
        );
        let d = p + self.shoulder_m - self.rest_hand_m;
        CartesianCommand {
            position_m: self.rest_hand_m + d * w,
            velocity_mps: v * w + d * dw,
            acceleration_mps2: a * w + v * (2.0 * dw) + d * ddw,
            force_n: command.force_n * w,
        }
    }
}

/// The optional `[scenario]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// `paper` (default: the human approach speeds and targets of each condition) or
    /// `dynamic-similarity` (both scaled by sqrt(s)).
    #[serde(default)]
    pub profile: ScenarioProfile,
    /// Approach speed at walking speed, m/s (default: the profile's, from the condition's human
    /// approach).
    pub walking_mps: Option<f64>,
    /// Approach speed at jogging speed, m/s (default: the profile's).
    pub jogging_mps: Option<f64>,
    /// Friction coefficient of the robot's colliders against the wall.
    #[serde(default = "default_friction")]
    pub wall_friction: f64,
}

fn default_friction() -> f64 {
    0.5
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            profile: ScenarioProfile::default(),
            walking_mps: None,
            jogging_mps: None,
            wall_friction: default_friction(),
        }
    }
}

/// The `[skill]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SkillBounds {
    /// Upper bound of 1/k, m/N.
    pub inv_k_max: f64,
    /// How the force term is executed: `offset` (the paper's, default) or `feed-forward`.
    #[serde(default)]
    pub force_model: pushoff_proto::ForceModel,
    /// The push lasts the human mean times `s^time_exponent` ([`pushoff_proto::RobotSummary::time_exponent`];
    /// default 0.5, dynamic similarity of time).
    #[serde(default = "default_time_exponent")]
    pub time_exponent: f64,
}

fn default_time_exponent() -> f64 {
    pushoff_proto::DEFAULT_TIME_EXPONENT
}

/// A robot TOML.
#[derive(Debug, Clone, PartialEq, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name (as used in keys and tables).
    pub name: String,
    /// URDF path, relative to the TOML.
    pub urdf: PathBuf,
    /// Replace the inertia of each URDF link whose principal moments no rigid body has (the two
    /// smaller summing to less than the largest, as CAD exports often give) by their mean about
    /// every axis, as MuJoCo's `balanceinertia` does (default false: such a URDF is refused).
    #[serde(default)]
    pub balance_inertia: bool,
    /// Pushing arm.
    pub arm: ArmConfig,
    /// Impedance gains.
    pub gains: Gains,
    /// Body model.
    pub locomotion: Locomotion,
    /// Skill parameter bounds.
    pub skill: SkillBounds,
    /// Joints held by PD control.
    pub hold: Option<Hold>,
    /// Scenario settings.
    #[serde(default)]
    pub scenario: ScenarioConfig,
}

/// The JSON Schema of a robot TOML (a TOML table read as a JSON object): the keys, their types,
/// defaults and meanings, for an editor that checks TOML against a schema (Taplo, VS Code's
/// Even Better TOML) or any JSON Schema validator of the TOML converted to JSON. Draft 7, the
/// newest that TOML tools read (the messages' schemas are draft 2020-12).
pub fn robot_toml_schema() -> serde_json::Value {
    let root = schemars::generate::SchemaSettings::draft07().into_generator().into_root_schema_for::<RobotConfig>();
    let mut schema = serde_json::to_value(root).unwrap_or_default();
    if let Some(o) = schema.as_object_mut() {
        o.insert("title".into(), "pushoff robot TOML".into());
    }
    schema
}
