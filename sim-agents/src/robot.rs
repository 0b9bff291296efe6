//! Robots: a URDF plus a small TOML (pushing arm chain, gains, locomotion model, skill bounds).
//! One urdf-rs parse feeds both the control model ([`Chain`]) and the simulator. The loader is
//! the one validation point of both files: the URDF must be a tree with physically possible
//! links and joints, the TOML must name what the URDF has and hold possible numbers. The TOML's
//! tables are in `crate::robot_config`, the URDF's model in `crate::urdf_model`.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use pushoff_proto::{Num, ProtoError, RobotSummary};

use crate::dynamics::Chain;
use crate::robot_config::{HoldMode, LocomotionModel, RobotConfig, SecondArm};
use crate::urdf_model::{ChainError, UrdfError, balance_inertia, build_chain, parse_urdf, validate_urdf};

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
    /// A URDF that does not parse, or is not a valid robot.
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
    /// An arm chain of no length whose reach the TOML does not give: its joints all at one point.
    #[error(
        "{urdf}: the arm chain from {base:?} to {end:?} is {} m long (the <origin>s of its joints put them all at one point): give its joints their origins, or set [arm] reach_m in {path}",
        Num(*length_m)
    )]
    NoLength {
        /// The TOML file.
        path: PathBuf,
        /// The URDF file.
        urdf: PathBuf,
        /// Base link.
        base: String,
        /// End link.
        end: String,
        /// The chain's length, m.
        length_m: f64,
    },
    /// A rest or hold position outside its joint's limits (the controller would press the joint
    /// against its stop for ever, and the hand would never reach the pose it is told).
    #[error(
        "{path}: {key}[{index}] = {} is outside joint {joint:?}'s limits [{}, {}] in the URDF",
        Num(*value), Num(*lower), Num(*upper)
    )]
    OutsideLimits {
        /// The TOML file.
        path: PathBuf,
        /// `arm.neutral_q_rad` or `hold.q`.
        key: &'static str,
        /// The position in the list, from 0.
        index: usize,
        /// The joint.
        joint: String,
        /// The value given.
        value: f64,
        /// The joint's lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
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
    /// The links whose inertia `balance_inertia = true` replaced (empty without it).
    pub balanced_links: Vec<String>,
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
        let bad_urdf = |cause| RobotError::BadUrdf { path: urdf_path.to_owned(), cause };
        let mut urdf = parse_urdf(urdf_text).map_err(bad_urdf)?;
        let balanced_links = if config.balance_inertia { balance_inertia(&mut urdf) } else { Vec::new() };
        validate_urdf(&urdf).map_err(bad_urdf)?;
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
        if config.arm.reach_m.is_none() && arm.length_m().is_finite() && arm.length_m() < 1e-3 {
            return Err(RobotError::NoLength {
                path: toml_path.to_owned(),
                urdf: urdf_path.to_owned(),
                base: config.arm.base_link.clone(),
                end: config.arm.end_link.clone(),
                length_m: arm.length_m(),
            });
        }
        checker.joints(&config, arm.dof())?;
        checker.within_limits(&config, &arm)?;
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
            balanced_links,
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

    /// The rest pose and the held positions within their joints' limits (a small tolerance for
    /// a limit written with fewer digits than the pose).
    fn within_limits(&self, config: &RobotConfig, arm: &Chain) -> Result<(), RobotError> {
        let outside = |key, index, joint: &str, value: f64, [lower, upper]: [f64; 2]| {
            if value < lower - 1e-9 || value > upper + 1e-9 {
                Err(RobotError::OutsideLimits {
                    path: self.toml_path.to_owned(),
                    key,
                    index,
                    joint: joint.to_owned(),
                    value,
                    lower,
                    upper,
                })
            } else {
                Ok(())
            }
        };
        for (i, (q, j)) in config.arm.neutral_q_rad.iter().zip(&arm.joints).enumerate() {
            outside("arm.neutral_q_rad", i, &j.name, *q, j.limits)?;
        }
        if let Some(h) = &config.hold {
            for (i, (name, q)) in h.joints.iter().zip(&h.q).enumerate() {
                let limited = self.urdf.joints.iter().find(|j| {
                    &j.name == name
                        && matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic)
                });
                if let Some(j) = limited {
                    outside("hold.q", i, name, *q, [j.limit.lower, j.limit.upper])?;
                }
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
