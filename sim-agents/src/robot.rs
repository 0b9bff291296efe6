//! Robots: a URDF plus a small TOML (pushing arm chain, gains, locomotion model, skill bounds).
//! One urdf-rs parse feeds both the control model ([`Chain`]) and the simulator. The loader is
//! the one validation point of both files: the URDF must be a tree with physically possible
//! links and joints, the TOML must name what the URDF has and hold possible numbers.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use pushoff_proto::{Num, ProtoError, RobotSummary, ScenarioProfile};
use serde::Deserialize;

use crate::control::{CartesianCommand, Gains};
use crate::dynamics::{Chain, ChainJoint, JointKind, SpatialInertia, spatial_inertia, transform_inertia};

/// A serial chain that cannot be built from a URDF.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// `end` is not below `base`.
    #[error("link {end:?} is not below link {base:?} in the URDF")]
    NotBelow {
        /// The base link.
        base: String,
        /// The end link.
        end: String,
    },
    /// A joint with a zero axis.
    #[error("joint {joint:?} has a zero axis")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A joint type a chain cannot hold.
    #[error("joint {joint:?} of type {kind} cannot be part of an arm chain")]
    Unsupported {
        /// The joint.
        joint: String,
        /// Its type.
        kind: String,
    },
}

/// A URDF that is not a tree of physically possible links and joints.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// A joint whose parent or child link does not exist.
    #[error("joint {joint:?} names link {link:?}, which is not in the URDF")]
    MissingLink {
        /// The joint.
        joint: String,
        /// The link it names.
        link: String,
    },
    /// A joint whose child is its own parent.
    #[error("joint {joint:?} makes link {link:?} its own parent")]
    SelfParent {
        /// The joint.
        joint: String,
        /// The link.
        link: String,
    },
    /// A link that is the child of two joints.
    #[error("link {link:?} is the child of two joints, {first:?} and {second:?} (a URDF is a tree)")]
    TwoParents {
        /// The link.
        link: String,
        /// One joint.
        first: String,
        /// The other.
        second: String,
    },
    /// A chain of joints that comes back to where it started.
    #[error("joint {joint:?} closes a loop: link {link:?} is its own ancestor (a URDF is a tree)")]
    Loop {
        /// A joint of the loop.
        joint: String,
        /// A link of the loop.
        link: String,
    },
    /// Two links or two joints of the same name.
    #[error("{what} {name:?} appears more than once")]
    Duplicate {
        /// `link` or `joint`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A physically impossible number.
    #[error("{what} {name:?}: {field} = {} {why}", Num(*value))]
    Impossible {
        /// `link` or `joint`.
        what: &'static str,
        /// Its name.
        name: String,
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// A link that moves on a joint but has no mass (nor any link fixed to it).
    #[error("link {link:?} moves on joint {joint:?} but has no mass (nor does any link fixed to it)")]
    Massless {
        /// The link.
        link: String,
        /// The joint.
        joint: String,
    },
}

/// A robot that cannot be loaded. Every variant names the file and the link, joint or key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A file that cannot be read.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A URDF that does not parse.
    #[error("{path}: broken URDF: {why}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// The parser's message.
        why: String,
    },
    /// A URDF that parses but is not a valid robot.
    #[error("{path}: {cause}")]
    BadUrdf {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong.
        cause: UrdfError,
    },
    /// A robot TOML that does not parse.
    #[error("{path}: bad robot description: {why}")]
    Config {
        /// The TOML file.
        path: PathBuf,
        /// The parser's message.
        why: String,
    },
    /// A value of the robot TOML that is not possible.
    #[error("{path}: {cause}")]
    BadValue {
        /// The TOML file.
        path: PathBuf,
        /// What is wrong (the field and value).
        cause: ProtoError,
    },
    /// A link the TOML names that the URDF does not have.
    #[error("{path}: {key} = {link:?} is not a link of the URDF {urdf}")]
    UnknownLink {
        /// The TOML file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// The link named.
        link: String,
        /// The URDF file.
        urdf: PathBuf,
    },
    /// A joint the TOML names that the URDF does not have (or not as a movable joint).
    #[error("{path}: {key} names {joint:?}, which is not a movable joint of the URDF {urdf}")]
    UnknownJoint {
        /// The TOML file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// The joint named.
        joint: String,
        /// The URDF file.
        urdf: PathBuf,
    },
    /// Links that are not connected as a chain.
    #[error("{path}: {cause}")]
    Chain {
        /// The TOML file.
        path: PathBuf,
        /// What is wrong.
        cause: ChainError,
    },
    /// An arm chain without a movable joint.
    #[error("{path}: the arm chain from {base:?} to {end:?} has no movable joint")]
    NoMovableJoint {
        /// The TOML file.
        path: PathBuf,
        /// Base link.
        base: String,
        /// End link.
        end: String,
    },
    /// Two lists that must be as long as each other are not.
    #[error("{path}: {key} has {given} values, expected {expected} ({why})")]
    Length {
        /// The TOML file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// Values given.
        given: usize,
        /// Values expected.
        expected: usize,
        /// What fixes the count.
        why: &'static str,
    },
    /// The pushing hand has no collision shape, so it could never touch the wall.
    #[error("{path}: arm.end_link = {link:?} has no collision shape in the URDF {urdf} (the hand must touch the wall)")]
    HandWithoutCollision {
        /// The TOML file.
        path: PathBuf,
        /// The end link.
        link: String,
        /// The URDF file.
        urdf: PathBuf,
    },
    /// A `[hold]` table whose settings do not fit together or the URDF.
    #[error("{path}: {why}")]
    Hold {
        /// The TOML file.
        path: PathBuf,
        /// What is wrong, naming the keys.
        why: String,
    },
    /// A name that is neither a shipped robot nor a TOML file.
    #[error("unknown robot {name:?} (shipped robots: {known}; or give the path of a robot TOML)")]
    UnknownRobot {
        /// The name given.
        name: String,
        /// The shipped robots.
        known: String,
    },
}

/// The `[arm]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LocomotionModel {
    /// Planar base joints on a frictionless floor, passive yaw, no propulsion (the PushBot).
    Hovercraft,
    /// A body balancing on a ball through a spherical joint (the Ballbot).
    Ballbot,
}

/// The `[locomotion]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkillBounds {
    /// Upper bound of 1/k, m/N.
    pub inv_k_max: f64,
    /// How the force term is executed: `offset` (the paper's, default) or `feed-forward`.
    #[serde(default)]
    pub force_model: pushoff_proto::ForceModel,
    /// The push lasts the human mean times `s^time_exponent` ([`RobotSummary::time_exponent`];
    /// default 0.5, dynamic similarity of time).
    #[serde(default = "default_time_exponent")]
    pub time_exponent: f64,
}

fn default_time_exponent() -> f64 {
    pushoff_proto::DEFAULT_TIME_EXPONENT
}

/// A robot TOML.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name (as used in keys and tables).
    pub name: String,
    /// URDF path, relative to the TOML.
    pub urdf: PathBuf,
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

/// A loaded robot: its description, the URDF and the pushing arm's control model.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The TOML.
    pub config: RobotConfig,
    /// The parsed URDF.
    pub urdf: urdf_rs::Robot,
    /// The URDF file (or `shipped/NAME.urdf` for an embedded robot).
    pub urdf_path: PathBuf,
    /// Pushing arm from `arm.base_link` to `arm.end_link`.
    pub arm: Chain,
    /// The held joints' chain from `arm.base_link` (for gravity compensation of a PD hold).
    pub held_chain: Option<Chain>,
    /// The held joints as a second arm following the reflex controller (`[hold] mode =
    /// "reflex"`).
    pub second_arm: Option<SecondArm>,
    /// Pose of the shoulder frame (the first arm joint at q = 0) in `arm.base_link`.
    pub base_from_shoulder: Isometry3<f64>,
    /// Total mass of all links, kg.
    pub total_mass_kg: f64,
    /// Reach used for retargeting, m.
    pub reach_m: f64,
    /// The robot TOML's text, as loaded (what a server sends to agents that lack the robot).
    pub toml_text: String,
    /// The URDF's text, as loaded.
    pub urdf_text: String,
}

/// Pose of a URDF origin.
pub fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let t = Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]);
    let r = UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
    Isometry3::from_parts(t, r)
}

/// Spatial inertia of a URDF link in its own frame.
pub fn link_inertia(link: &urdf_rs::Link) -> SpatialInertia {
    let i = &link.inertial;
    let pose = urdf_pose(&i.origin);
    let m = i.mass.value;
    let n = &i.inertia;
    let inertia_local = Matrix3::new(n.ixx, n.ixy, n.ixz, n.ixy, n.iyy, n.iyz, n.ixz, n.iyz, n.izz);
    let r = pose.rotation.to_rotation_matrix();
    let inertia_link = r.matrix() * inertia_local * r.matrix().transpose();
    spatial_inertia(m, &pose.translation.vector, &inertia_link)
}

impl Robot {
    /// Joints locked in simulation at their positions: the held joints in `locked` mode.
    pub fn locked_joints(&self) -> std::collections::BTreeMap<String, f64> {
        match &self.config.hold {
            Some(h) if h.mode() == HoldMode::Locked => h
                .joints
                .iter()
                .cloned()
                .zip(h.q.iter().copied())
                .chain(h.compliance.iter().map(|c| (c.joint.clone(), 0.0)))
                .collect(),
            _ => Default::default(),
        }
    }

    /// What the method needs of this robot (mass, reach, stiffness, bounds, scenario).
    pub fn summary(&self) -> RobotSummary {
        let sc = &self.config.scenario;
        RobotSummary {
            name: self.config.name.clone(),
            mass_kg: self.total_mass_kg,
            reach_m: self.reach_m,
            kp_x: self.config.gains.kp_x,
            inv_k_max: self.config.skill.inv_k_max,
            profile: sc.profile,
            approach_mps: [sc.walking_mps, sc.jogging_mps],
            force_model: self.config.skill.force_model,
            time_exponent: self.config.skill.time_exponent,
            base_link: Some(self.config.arm.base_link.clone()),
            shoulder_in_base_m: Some(self.base_from_shoulder.translation.vector.into()),
        }
    }

    /// Loads a robot from its TOML (the URDF path inside is relative to the TOML).
    pub fn load(toml_path: &Path) -> Result<Robot, RobotError> {
        let toml_text =
            std::fs::read_to_string(toml_path).map_err(|cause| RobotError::Io { path: toml_path.to_owned(), cause })?;
        let config = Self::parse_config(toml_path, &toml_text)?;
        let urdf_path = toml_path.parent().unwrap_or(Path::new(".")).join(&config.urdf);
        let urdf_text =
            std::fs::read_to_string(&urdf_path).map_err(|cause| RobotError::Io { path: urdf_path.clone(), cause })?;
        Self::from_parts(toml_path, config, &urdf_path, &urdf_text, toml_text)
    }

    /// A robot from the texts of its TOML and URDF (an embedded robot, or one sent over the
    /// network); `toml_path` and the TOML's `urdf` entry only name the files in errors.
    pub fn from_texts(toml_path: &Path, toml_text: &str, urdf_text: &str) -> Result<Robot, RobotError> {
        let config = Self::parse_config(toml_path, toml_text)?;
        let urdf_path = toml_path.parent().unwrap_or(Path::new(".")).join(&config.urdf);
        Self::from_parts(toml_path, config, &urdf_path, urdf_text, toml_text.to_owned())
    }

    fn parse_config(toml_path: &Path, text: &str) -> Result<RobotConfig, RobotError> {
        toml::from_str(text).map_err(|e| RobotError::Config { path: toml_path.to_owned(), why: e.to_string() })
    }

    /// Builds a robot from a parsed TOML and the URDF text, validating both; the paths only name
    /// files in errors.
    pub fn from_parts(
        toml_path: &Path,
        config: RobotConfig,
        urdf_path: &Path,
        urdf_text: &str,
        toml_text: String,
    ) -> Result<Robot, RobotError> {
        let urdf = urdf_rs::read_from_string(urdf_text)
            .map_err(|e| RobotError::Urdf { path: urdf_path.to_owned(), why: e.to_string() })?;
        validate_urdf(&urdf).map_err(|cause| RobotError::BadUrdf { path: urdf_path.to_owned(), cause })?;
        let checker = ConfigCheck { toml_path, urdf_path, urdf: &urdf };
        checker.links(&config)?;
        let chain_err = |cause| RobotError::Chain { path: toml_path.to_owned(), cause };
        if let Some(c) = &config.arm.compliance {
            checker.movable("arm.compliance.joint", &c.joint)?;
        }
        if let Some(c) = config.hold.as_ref().and_then(|h| h.compliance.as_ref()) {
            checker.movable("hold.compliance.joint", &c.joint)?;
        }
        let passive: Vec<&str> = config.arm.compliance.iter().map(|c| c.joint.as_str()).collect();
        let arm = build_chain(&urdf, &config.arm.base_link, &config.arm.end_link, &passive).map_err(chain_err)?;
        if arm.dof() == 0 {
            return Err(RobotError::NoMovableJoint {
                path: toml_path.to_owned(),
                base: config.arm.base_link.clone(),
                end: config.arm.end_link.clone(),
            });
        }
        checker.joints(&config, arm.dof())?;
        checker.hand(&config)?;
        let second_arm = checker.second_arm(&config)?;
        let held_chain = match &config.hold {
            Some(h) if h.mode() == HoldMode::Pd => {
                let last = h.joints.last().and_then(|n| urdf.joints.iter().find(|j| &j.name == n));
                match last {
                    Some(j) => Some(build_chain(&urdf, &config.arm.base_link, &j.child.link, &[]).map_err(chain_err)?),
                    None => None,
                }
            }
            _ => None,
        };
        let base_from_shoulder =
            Isometry3::from_parts(arm.joints[0].parent_from_joint.translation, UnitQuaternion::identity());
        let total_mass_kg = urdf.links.iter().map(|l| l.inertial.mass.value).sum();
        let reach_m = config.arm.reach_m.unwrap_or_else(|| arm.length_m());
        checker.numbers(&config)?;
        let robot = Robot {
            config,
            urdf,
            urdf_path: urdf_path.to_owned(),
            arm,
            held_chain,
            second_arm,
            base_from_shoulder,
            total_mass_kg,
            reach_m,
            toml_text,
            urdf_text: urdf_text.to_owned(),
        };
        robot.summary().validate().map_err(|cause| RobotError::BadValue { path: toml_path.to_owned(), cause })?;
        Ok(robot)
    }
}

/// Checks of a robot TOML against its URDF.
struct ConfigCheck<'a> {
    toml_path: &'a Path,
    urdf_path: &'a Path,
    urdf: &'a urdf_rs::Robot,
}

impl ConfigCheck<'_> {
    /// The second arm of `[hold] mode = "reflex"`: `hold.end_link` a link with a collision
    /// shape, the chain to it from `arm.base_link` moved by exactly `hold.joints`, in order.
    fn second_arm(&self, config: &RobotConfig) -> Result<Option<SecondArm>, RobotError> {
        let Some(h) = &config.hold else { return Ok(None) };
        let err = |why: String| RobotError::Hold { path: self.toml_path.to_owned(), why };
        if h.rigid && h.mode.is_some_and(|m| m != HoldMode::Locked) {
            return Err(err(format!("hold.rigid = true contradicts hold.mode = {:?}", h.mode())));
        }
        if h.mode() != HoldMode::Reflex {
            return Ok(None);
        }
        let Some(end) = &h.end_link else {
            return Err(err("hold.mode = \"reflex\" needs hold.end_link (the second arm's hand link)".into()));
        };
        let Some(link) = self.urdf.links.iter().find(|l| &l.name == end) else {
            return Err(RobotError::UnknownLink {
                path: self.toml_path.to_owned(),
                key: "hold.end_link",
                link: end.clone(),
                urdf: self.urdf_path.to_owned(),
            });
        };
        if link.collision.is_empty() {
            return Err(err(format!(
                "hold.end_link = {end:?} has no collision shape (the second hand must touch the wall)"
            )));
        }
        if !h.hand_offset_m.iter().all(|v| v.is_finite() && v.abs() <= 10.0) {
            return Err(err(format!("hold.hand_offset_m = {:?} must be finite, within 10 m", h.hand_offset_m)));
        }
        let passive: Vec<&str> = h.compliance.iter().map(|c| c.joint.as_str()).collect();
        let chain = build_chain(self.urdf, &config.arm.base_link, end, &passive)
            .map_err(|cause| RobotError::Chain { path: self.toml_path.to_owned(), cause })?;
        let names: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
        if names != h.joints.iter().map(String::as_str).collect::<Vec<_>>() {
            return Err(err(format!(
                "hold.joints = {:?} must be the joints from arm.base_link {:?} to hold.end_link {end:?}, in order: {names:?}",
                h.joints, config.arm.base_link
            )));
        }
        Ok(Some(SecondArm {
            rest_hand_m: chain.forward_kinematics(&h.q).translation.vector,
            shoulder_m: chain.joints[0].parent_from_joint.translation.vector,
            workspace_m: pushoff_skill::retarget::WORKSPACE_FRACTION * chain.length_m(),
            hand_offset_m: Vector3::from(h.hand_offset_m),
            end_link: end.clone(),
            chain,
        }))
    }

    fn links(&self, config: &RobotConfig) -> Result<(), RobotError> {
        let has = |l: &str| self.urdf.links.iter().any(|k| k.name == l);
        let loco = &config.locomotion;
        for (key, link) in [
            ("arm.base_link", &config.arm.base_link),
            ("arm.end_link", &config.arm.end_link),
            ("locomotion.root_link", &loco.root_link),
            ("locomotion.body_link", &loco.body_link),
        ] {
            if !has(link) {
                return Err(RobotError::UnknownLink {
                    path: self.toml_path.to_owned(),
                    key,
                    link: link.clone(),
                    urdf: self.urdf_path.to_owned(),
                });
            }
        }
        Ok(())
    }

    fn hand(&self, config: &RobotConfig) -> Result<(), RobotError> {
        let end = &config.arm.end_link;
        if self.urdf.links.iter().any(|l| &l.name == end && l.collision.is_empty()) {
            return Err(RobotError::HandWithoutCollision {
                path: self.toml_path.to_owned(),
                link: end.clone(),
                urdf: self.urdf_path.to_owned(),
            });
        }
        Ok(())
    }

    fn movable(&self, key: &'static str, name: &str) -> Result<(), RobotError> {
        let ok = self.urdf.joints.iter().any(|j| j.name == name && !matches!(j.joint_type, urdf_rs::JointType::Fixed));
        if ok {
            Ok(())
        } else {
            Err(RobotError::UnknownJoint {
                path: self.toml_path.to_owned(),
                key,
                joint: name.to_owned(),
                urdf: self.urdf_path.to_owned(),
            })
        }
    }

    fn length(&self, key: &'static str, given: usize, expected: usize, why: &'static str) -> Result<(), RobotError> {
        if given == expected {
            Ok(())
        } else {
            Err(RobotError::Length { path: self.toml_path.to_owned(), key, given, expected, why })
        }
    }

    fn joints(&self, config: &RobotConfig, arm_dof: usize) -> Result<(), RobotError> {
        self.length("arm.neutral_q_rad", config.arm.neutral_q_rad.len(), arm_dof, "one per arm joint")?;
        let loco = &config.locomotion;
        self.movable("locomotion.yaw_joint", &loco.yaw_joint)?;
        if loco.model == LocomotionModel::Hovercraft {
            self.length("locomotion.planar_joints", loco.planar_joints.len(), 2, "a hovercraft has x and y")?;
            for j in &loco.planar_joints {
                self.movable("locomotion.planar_joints", j)?;
            }
        }
        if let Some(h) = &config.hold {
            self.length("hold.q", h.q.len(), h.joints.len(), "one per held joint")?;
            for j in &h.joints {
                self.movable("hold.joints", j)?;
            }
        }
        Ok(())
    }

    fn numbers(&self, config: &RobotConfig) -> Result<(), RobotError> {
        let bad = |cause| RobotError::BadValue { path: self.toml_path.to_owned(), cause };
        let in_range = |field: &'static str, value: f64, min: f64, max: f64| {
            if value.is_finite() && (min..=max).contains(&value) {
                Ok(())
            } else {
                Err(bad(ProtoError::OutOfRange { field, value, min, max }))
            }
        };
        let g = &config.gains;
        in_range("gains.kd_x", g.kd_x, 0.0, 1e6)?;
        in_range("gains.kp_q", g.kp_q, 0.0, 1e6)?;
        in_range("gains.kd_q", g.kd_q, 0.0, 1e6)?;
        for &q in &config.arm.neutral_q_rad {
            in_range("arm.neutral_q_rad", q, -100.0, 100.0)?;
        }
        if let Some(h) = &config.hold {
            in_range("hold.kp", h.kp, 0.0, 1e6)?;
            in_range("hold.kd", h.kd, 0.0, 1e6)?;
            for &q in &h.q {
                in_range("hold.q", q, -100.0, 100.0)?;
            }
        }
        if let Some(c) = &config.arm.compliance {
            in_range("arm.compliance.stiffness_n_per_m", c.stiffness_n_per_m, 1.0, 1e8)?;
            in_range("arm.compliance.damping_n_s_per_m", c.damping_n_s_per_m, 0.0, 1e6)?;
        }
        if let Some(c) = config.hold.as_ref().and_then(|h| h.compliance.as_ref()) {
            in_range("hold.compliance.stiffness_n_per_m", c.stiffness_n_per_m, 1.0, 1e8)?;
            in_range("hold.compliance.damping_n_s_per_m", c.damping_n_s_per_m, 0.0, 1e6)?;
        }
        in_range("scenario.wall_friction", config.scenario.wall_friction, 0.0, 10.0)
    }
}

/// Checks that a URDF is a tree (no joint loop, no link with two parents or itself as parent,
/// unique names) of physically possible links (finite, non-negative masses; finite inertias
/// with non-negative principal moments that satisfy the triangle inequality; every link that
/// moves carries mass) and joints (finite origins and axes, lower limit <= upper, non-negative
/// effort; positive collision sizes).
pub fn validate_urdf(urdf: &urdf_rs::Robot) -> Result<(), UrdfError> {
    let mut names = HashSet::new();
    for l in &urdf.links {
        if !names.insert(l.name.as_str()) {
            return Err(UrdfError::Duplicate { what: "link", name: l.name.clone() });
        }
        validate_link(l)?;
    }
    let mut parent_of: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    let mut joint_names = HashSet::new();
    for j in &urdf.joints {
        if !joint_names.insert(j.name.as_str()) {
            return Err(UrdfError::Duplicate { what: "joint", name: j.name.clone() });
        }
        for link in [&j.parent.link, &j.child.link] {
            if !names.contains(link.as_str()) {
                return Err(UrdfError::MissingLink { joint: j.name.clone(), link: link.clone() });
            }
        }
        if j.parent.link == j.child.link {
            return Err(UrdfError::SelfParent { joint: j.name.clone(), link: j.child.link.clone() });
        }
        if let Some(first) = parent_of.insert(j.child.link.as_str(), j) {
            return Err(UrdfError::TwoParents {
                link: j.child.link.clone(),
                first: first.name.clone(),
                second: j.name.clone(),
            });
        }
        validate_joint(j)?;
    }
    // Every link has at most one parent: walking up ends at a root within as many steps as there
    // are links, or the walk is in a loop.
    for l in &urdf.links {
        let mut at = l.name.as_str();
        for _ in 0..=urdf.links.len() {
            match parent_of.get(at) {
                Some(j) => at = j.parent.link.as_str(),
                None => break,
            }
        }
        if let Some(j) = parent_of.get(at) {
            return Err(UrdfError::Loop { joint: j.name.clone(), link: at.to_owned() });
        }
    }
    validate_masses(urdf)
}

fn impossible(what: &'static str, name: &str, field: &'static str, value: f64, why: &'static str) -> UrdfError {
    UrdfError::Impossible { what, name: name.to_owned(), field, value, why }
}

fn validate_link(l: &urdf_rs::Link) -> Result<(), UrdfError> {
    let bad = |field, value, why| impossible("link", &l.name, field, value, why);
    let m = l.inertial.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(bad("mass", m, "must be finite and not negative"));
    }
    let n = &l.inertial.inertia;
    for (field, v) in [("ixx", n.ixx), ("iyy", n.iyy), ("izz", n.izz), ("ixy", n.ixy), ("ixz", n.ixz), ("iyz", n.iyz)] {
        if !v.is_finite() {
            return Err(bad(field, v, "must be finite"));
        }
    }
    if m > 0.0 {
        let inertia = Matrix3::new(n.ixx, n.ixy, n.ixz, n.ixy, n.iyy, n.iyz, n.ixz, n.iyz, n.izz);
        let e = inertia.symmetric_eigenvalues();
        let scale = e.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let tol = 1e-2 * scale + 1e-12;
        if let Some(v) = e.iter().find(|v| **v < -tol) {
            return Err(bad("inertia", *v, "has a negative principal moment"));
        }
        let (a, b, c) = (e[0], e[1], e[2]);
        if a + b < c - tol || a + c < b - tol || b + c < a - tol {
            return Err(bad("inertia", a.min(b).min(c), "violates the triangle inequality of principal moments"));
        }
    }
    for p in l.inertial.origin.xyz.iter().chain(l.inertial.origin.rpy.iter()) {
        if !p.is_finite() {
            return Err(bad("inertial origin", *p, "must be finite"));
        }
    }
    for c in &l.collision {
        let sizes: Vec<f64> = match &c.geometry {
            urdf_rs::Geometry::Sphere { radius } => vec![*radius],
            urdf_rs::Geometry::Cylinder { radius, length } | urdf_rs::Geometry::Capsule { radius, length } => {
                vec![*radius, *length]
            }
            urdf_rs::Geometry::Box { size } => size.to_vec(),
            _ => Vec::new(),
        };
        if let Some(v) = sizes.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(bad("collision size", *v, "must be positive"));
        }
    }
    Ok(())
}

fn validate_joint(j: &urdf_rs::Joint) -> Result<(), UrdfError> {
    let bad = |field, value, why| impossible("joint", &j.name, field, value, why);
    for v in j.origin.xyz.iter().chain(j.origin.rpy.iter()).chain(j.axis.xyz.iter()) {
        if !v.is_finite() {
            return Err(bad("origin or axis", *v, "must be finite"));
        }
    }
    let l = &j.limit;
    if matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic) && l.lower > l.upper {
        return Err(bad("limit lower", l.lower, "is above the upper limit"));
    }
    if !(l.effort.is_finite() && l.effort >= 0.0) {
        return Err(bad("limit effort", l.effort, "must be finite and not negative"));
    }
    Ok(())
}

/// Every link that moves on a non-fixed joint carries mass, itself or through links fixed to it.
fn validate_masses(urdf: &urdf_rs::Robot) -> Result<(), UrdfError> {
    let mass: HashMap<&str, f64> = urdf.links.iter().map(|l| (l.name.as_str(), l.inertial.mass.value)).collect();
    let total: f64 = mass.values().sum();
    if total <= 0.0 {
        let root = urdf.links.first().map_or("", |l| l.name.as_str());
        return Err(impossible("link", root, "total mass", total, "must be positive"));
    }
    for j in urdf.joints.iter().filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed)) {
        let mut carried = 0.0;
        let mut stack = vec![j.child.link.as_str()];
        while let Some(link) = stack.pop() {
            carried += mass.get(link).copied().unwrap_or(0.0);
            stack.extend(
                urdf.joints
                    .iter()
                    .filter(|k| k.parent.link == link && matches!(k.joint_type, urdf_rs::JointType::Fixed))
                    .map(|k| k.child.link.as_str()),
            );
        }
        if carried <= 0.0 {
            return Err(UrdfError::Massless { link: j.child.link.clone(), joint: j.name.clone() });
        }
    }
    Ok(())
}

/// The serial chain from `base` down to `end`: movable joints with the inertia of every link
/// rigidly attached to the body each one moves.
/// The serial chain from link `base` to link `end`; joints named in `passive` are held at 0 as if
/// fixed (a sprung joint the controller does not drive).
pub fn build_chain(urdf: &urdf_rs::Robot, base: &str, end: &str, passive: &[&str]) -> Result<Chain, ChainError> {
    let fixed = |j: &urdf_rs::Joint| j.joint_type == urdf_rs::JointType::Fixed || passive.contains(&j.name.as_str());
    let parent_joint: HashMap<&str, &urdf_rs::Joint> = urdf.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
    let links: HashMap<&str, &urdf_rs::Link> = urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
    // Path from end up to base.
    let mut path = Vec::new();
    let mut at = end;
    let not_below = || ChainError::NotBelow { base: base.to_owned(), end: end.to_owned() };
    while at != base {
        let j = parent_joint.get(at).ok_or_else(not_below)?;
        path.push(*j);
        at = j.parent.link.as_str();
        // A URDF checked by `validate_urdf` has no loop; this bound keeps any other one finite.
        if path.len() > urdf.joints.len() {
            return Err(not_below());
        }
    }
    path.reverse();
    let mut joints = Vec::new();
    let mut inertias: Vec<SpatialInertia> = Vec::new();
    let mut pending = Isometry3::identity(); // fixed transforms since the last movable joint
    for j in &path {
        if fixed(j) {
            pending *= urdf_pose(&j.origin);
            if let (Some(body), Some(l)) = (inertias.last_mut(), links.get(j.child.link.as_str())) {
                *body += transform_inertia(&pending, &link_inertia(l));
            }
            continue;
        }
        match j.joint_type {
            urdf_rs::JointType::Fixed => pending *= urdf_pose(&j.origin),
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic => {
                let kind = if j.joint_type == urdf_rs::JointType::Prismatic {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                };
                let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                if axis.norm() < 1e-9 {
                    return Err(ChainError::ZeroAxis { joint: j.name.clone() });
                }
                let limits = if j.joint_type == urdf_rs::JointType::Continuous {
                    [f64::NEG_INFINITY, f64::INFINITY]
                } else {
                    [j.limit.lower, j.limit.upper]
                };
                joints.push(ChainJoint {
                    name: j.name.clone(),
                    kind,
                    axis: axis.normalize(),
                    parent_from_joint: pending * urdf_pose(&j.origin),
                    limits,
                    effort: j.limit.effort,
                });
                inertias.push(SpatialInertia::zeros());
                pending = Isometry3::identity();
            }
            ref other => {
                return Err(ChainError::Unsupported { joint: j.name.clone(), kind: format!("{other:?}") });
            }
        }
        // The child link (and, below, its fixed-attached links) belong to the current body.
        if let (Some(body), Some(l)) = (inertias.last_mut(), links.get(j.child.link.as_str())) {
            *body += transform_inertia(&pending, &link_inertia(l));
        }
    }
    // Links hanging off the chain by fixed joints (not on the path) join the body they hang from.
    let on_path: Vec<&str> = path.iter().map(|j| j.child.link.as_str()).collect();
    let mut body_of: HashMap<&str, (usize, Isometry3<f64>)> = HashMap::new();
    {
        let mut body = None::<usize>;
        let mut offset = Isometry3::identity();
        for j in &path {
            if fixed(j) {
                offset *= urdf_pose(&j.origin);
            } else {
                body = Some(body.map_or(0, |b| b + 1));
                offset = Isometry3::identity();
            }
            if let Some(b) = body {
                body_of.insert(j.child.link.as_str(), (b, offset));
            }
        }
    }
    let mut frontier: Vec<&str> = on_path.clone();
    while let Some(link) = frontier.pop() {
        let Some(&(b, off)) = body_of.get(link) else { continue };
        for j in urdf.joints.iter().filter(|j| j.parent.link == link && j.joint_type == urdf_rs::JointType::Fixed) {
            let child = j.child.link.as_str();
            if on_path.contains(&child) || body_of.contains_key(child) {
                continue;
            }
            let pose = off * urdf_pose(&j.origin);
            if let Some(l) = links.get(child) {
                inertias[b] += transform_inertia(&pose, &link_inertia(l));
            }
            body_of.insert(child, (b, pose));
            frontier.push(child);
        }
    }
    Ok(Chain { joints, inertias, tip: pending })
}
