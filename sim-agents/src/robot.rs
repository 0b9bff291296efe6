//! Robots: a URDF plus a small TOML (pushing arm chain, gains, locomotion model, skill bounds).
//! One urdf-rs parse feeds both the control model ([`Chain`]) and, later, the simulator.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::dynamics::{Chain, ChainJoint, JointKind, SpatialInertia, spatial_inertia, transform_inertia};

/// A robot that cannot be loaded. Every variant names the file and the link, joint or key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A file that cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A URDF that does not parse.
    #[error("{path}: broken URDF: {why}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// The parser's message.
        why: String,
    },
    /// A robot TOML that does not parse.
    #[error("{path}: bad robot description: {why}")]
    Config {
        /// The TOML file.
        path: PathBuf,
        /// The parser's message.
        why: String,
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
    /// Links that are not connected as a chain.
    #[error("{path}: {why}")]
    Chain {
        /// The TOML or URDF file.
        path: PathBuf,
        /// What is wrong.
        why: String,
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
}

/// The `[gains]` table (Table II).
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
}

/// The `[locomotion]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Locomotion {
    /// `hovercraft` (planar base joints, no propulsion) or `ballbot`.
    pub model: String,
    /// The URDF's root link as simulated (fixed for a hovercraft's virtual base).
    pub root_link: String,
    /// Hovercraft: the prismatic joints along the floor, x then y.
    #[serde(default)]
    pub planar_joints: Vec<String>,
    /// The body's yaw joint.
    pub yaw_joint: String,
    /// The link whose pose is the body (heading, CoM frame of the skill).
    pub body_link: String,
}

/// The optional `[hold]` table: joints held at a pose by joint-space PD (e.g. the other arm).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hold {
    /// Joint names.
    pub joints: Vec<String>,
    /// Target positions, rad or m.
    pub q: Vec<f64>,
    /// Stiffness.
    pub kp: f64,
    /// Damping.
    pub kd: f64,
    /// Lock the joints at `q` in simulation instead of holding them by PD (default false): a
    /// rigid hold removes their DoFs from rapier's multibody, which makes each step cheaper.
    #[serde(default)]
    pub rigid: bool,
}

/// The optional `[scenario]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Approach speed at walking speed, m/s (default: 1.3 m/s x sqrt(s)).
    pub walking_mps: Option<f64>,
    /// Approach speed at jogging speed, m/s (default: 2.0 m/s x sqrt(s)).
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
        ScenarioConfig { walking_mps: None, jogging_mps: None, wall_friction: default_friction() }
    }
}

/// The `[skill]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkillBounds {
    /// Upper bound of 1/k, m/N.
    pub inv_k_max: f64,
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
    /// The URDF file.
    pub urdf_path: PathBuf,
    /// Pushing arm from `arm.base_link` to `arm.end_link`.
    pub arm: Chain,
    /// Pose of the shoulder frame (the first arm joint at q = 0) in `arm.base_link`.
    pub base_from_shoulder: Isometry3<f64>,
    /// Total mass of all links, kg.
    pub total_mass_kg: f64,
    /// Reach used for retargeting, m.
    pub reach_m: f64,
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
    /// Joints locked in simulation at their positions: the held joints when `hold.rigid`.
    pub fn locked_joints(&self) -> std::collections::BTreeMap<String, f64> {
        match &self.config.hold {
            Some(h) if h.rigid => h.joints.iter().cloned().zip(h.q.iter().copied()).collect(),
            _ => Default::default(),
        }
    }

    /// Loads a robot from its TOML (the URDF path inside is relative to the TOML).
    pub fn load(toml_path: &Path) -> Result<Robot, RobotError> {
        let text = std::fs::read_to_string(toml_path)
            .map_err(|source| RobotError::Io { path: toml_path.to_owned(), source })?;
        let config: RobotConfig =
            toml::from_str(&text).map_err(|e| RobotError::Config { path: toml_path.to_owned(), why: e.to_string() })?;
        let urdf_path = toml_path.parent().unwrap_or(Path::new(".")).join(&config.urdf);
        let urdf_text =
            std::fs::read_to_string(&urdf_path).map_err(|source| RobotError::Io { path: urdf_path.clone(), source })?;
        Self::from_parts(toml_path, config, &urdf_path, &urdf_text)
    }

    /// Builds a robot from a parsed TOML and URDF text; the paths only name files in errors.
    pub fn from_parts(
        toml_path: &Path,
        config: RobotConfig,
        urdf_path: &Path,
        urdf_text: &str,
    ) -> Result<Robot, RobotError> {
        let urdf = urdf_rs::read_from_string(urdf_text)
            .map_err(|e| RobotError::Urdf { path: urdf_path.to_owned(), why: e.to_string() })?;
        let has = |l: &str| urdf.links.iter().any(|k| k.name == l);
        for (key, link) in [("arm.base_link", &config.arm.base_link), ("arm.end_link", &config.arm.end_link)] {
            if !has(link) {
                return Err(RobotError::UnknownLink {
                    path: toml_path.to_owned(),
                    key,
                    link: link.clone(),
                    urdf: urdf_path.to_owned(),
                });
            }
        }
        let arm = build_chain(&urdf, &config.arm.base_link, &config.arm.end_link)
            .map_err(|why| RobotError::Chain { path: toml_path.to_owned(), why })?;
        if arm.dof() == 0 {
            return Err(RobotError::Chain {
                path: toml_path.to_owned(),
                why: "the arm chain has no movable joint".into(),
            });
        }
        if config.arm.neutral_q_rad.len() != arm.dof() {
            return Err(RobotError::Chain {
                path: toml_path.to_owned(),
                why: format!(
                    "arm.neutral_q_rad has {} values, the arm has {} joints",
                    config.arm.neutral_q_rad.len(),
                    arm.dof()
                ),
            });
        }
        let base_from_shoulder =
            Isometry3::from_parts(arm.joints[0].parent_from_joint.translation, UnitQuaternion::identity());
        let total_mass_kg = urdf.links.iter().map(|l| l.inertial.mass.value).sum();
        let chain_length: f64 =
            arm.joints.iter().skip(1).map(|j| j.parent_from_joint.translation.vector.norm()).sum::<f64>()
                + arm.tip.translation.vector.norm();
        let reach_m = config.arm.reach_m.unwrap_or(chain_length);
        Ok(Robot { config, urdf, urdf_path: urdf_path.to_owned(), arm, base_from_shoulder, total_mass_kg, reach_m })
    }
}

/// The serial chain from `base` down to `end`: movable joints with the inertia of every link
/// rigidly attached to the body each one moves.
pub fn build_chain(urdf: &urdf_rs::Robot, base: &str, end: &str) -> Result<Chain, String> {
    let parent_joint: HashMap<&str, &urdf_rs::Joint> = urdf.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
    let links: HashMap<&str, &urdf_rs::Link> = urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
    // Path from end up to base.
    let mut path = Vec::new();
    let mut at = end;
    while at != base {
        let j = parent_joint.get(at).ok_or_else(|| format!("link {end:?} is not below link {base:?} in the URDF"))?;
        path.push(*j);
        at = j.parent.link.as_str();
    }
    path.reverse();
    let mut joints = Vec::new();
    let mut inertias: Vec<SpatialInertia> = Vec::new();
    let mut pending = Isometry3::identity(); // fixed transforms since the last movable joint
    for j in &path {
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
                    return Err(format!("joint {:?} has a zero axis", j.name));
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
            ref other => return Err(format!("joint {:?} of type {other:?} cannot be part of an arm chain", j.name)),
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
            if j.joint_type == urdf_rs::JointType::Fixed {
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
