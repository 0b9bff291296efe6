//! The robot's URDF as a model: poses and inertias of its links, the checks that it is a tree of
//! physically possible links and joints ([`validate_urdf`]), and the serial chains the
//! controllers read ([`build_chain`]). The simulator's multibody is built from the same parse
//! (`crate::world`).

use std::collections::{HashMap, HashSet};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use pushoff_proto::Num;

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
    /// A revolute, continuous or prismatic joint whose axis is zero.
    #[error("joint {joint:?} has a zero axis (a revolute, continuous or prismatic joint moves along or about it)")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A link that moves on a joint but has no mass (nor any link fixed to it).
    #[error("link {link:?} moves on joint {joint:?} but has no mass (nor does any link fixed to it)")]
    Massless {
        /// The link.
        link: String,
        /// The joint.
        joint: String,
    },
    /// Principal moments of inertia no rigid body has: the two smaller sum to less than the
    /// largest (CAD exports often get this wrong).
    #[error(
        "link {link:?}: its inertia's principal moments {} kg m^2 are no rigid body's: the two smaller sum to {}, less than the largest (a + b >= c for every solid); correct its <inertia>, or set `balance_inertia = true` in the robot TOML to replace such a link's moments by their mean (MuJoCo's `balanceinertia`)",
        moments.map(|v| format!("{}", Num(v))).join(", "), Num(moments[0] + moments[1])
    )]
    Triangle {
        /// The link.
        link: String,
        /// Its principal moments, smallest first, kg m^2.
        moments: [f64; 3],
    },
    /// A xacro file given where a URDF is read.
    #[error(
        "line {line} has {construct:?}: this is a xacro file, not a URDF: expand it first and give the .urdf (`xacro FILE.xacro > FILE.urdf` with ROS's xacro; without ROS, `pip install xacro` expands it once each `$(find PKG)` in it and its includes is replaced by that package's folder)"
    )]
    Xacro {
        /// The line, from 1.
        line: usize,
        /// The xacro construct found there.
        construct: String,
    },
    /// No link has mass: a kinematic-only description (for planning or display).
    #[error(
        "none of its {links} links has mass (no <inertial> with a <mass> above 0: a description for planning or display, not for dynamics); the simulator needs each moving link's mass and inertia: add an <inertial> to each (the vendor's dynamic parameters, or a CAD tool's estimate)"
    )]
    NoMass {
        /// How many links the URDF has.
        links: usize,
    },
    /// Text that is no URDF.
    #[error("broken URDF: {why}")]
    Parse {
        /// The parser's message.
        why: String,
    },
}

/// What marks a xacro file: its elements and its substitutions (`${...}`, `$(find ...)`),
/// which a URDF reader skips or takes for text. Not its namespace: expanded URDFs often keep
/// `xmlns:xacro` on their `<robot>` tag.
const XACRO_MARKS: [&str; 3] = ["<xacro:", "${", "$("];

/// Parses URDF text, refusing a xacro file by name (urdf-rs reads one without a word, skipping
/// its macros, and what is left is a robot with parts missing); what is in XML comments is not
/// looked at.
pub fn parse_urdf(text: &str) -> Result<urdf_rs::Robot, UrdfError> {
    // Comments do not count: xacro leaves them as they are, `${...}` and all.
    let mut uncommented = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find("<!--") {
        uncommented.push_str(&rest[..open]);
        let close = rest[open..].find("-->").map_or(rest.len(), |c| open + c + 3);
        uncommented.extend(rest[open..close].chars().map(|c| if c == '\n' { '\n' } else { ' ' }));
        rest = &rest[close..];
    }
    uncommented.push_str(rest);
    for (i, line) in uncommented.lines().enumerate() {
        if let Some(mark) = XACRO_MARKS.iter().find(|m| line.contains(**m)) {
            let at = line.find(mark).unwrap_or(0);
            let construct: String =
                line[at..].chars().take_while(|c| !c.is_whitespace() && !matches!(c, '>' | '"' | '\'')).collect();
            return Err(UrdfError::Xacro { line: i + 1, construct });
        }
    }
    urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse { why: e.to_string() })
}

/// A link's principal moments of inertia, smallest first, and the tolerance the checks allow.
fn principal_moments(n: &urdf_rs::Inertia) -> ([f64; 3], f64) {
    let inertia = Matrix3::new(n.ixx, n.ixy, n.ixz, n.ixy, n.iyy, n.iyz, n.ixz, n.iyz, n.izz);
    let mut e: [f64; 3] = inertia.symmetric_eigenvalues().into();
    e.sort_by(f64::total_cmp);
    let scale = e.iter().map(|v| v.abs()).fold(0.0, f64::max);
    (e, 1e-2 * scale + 1e-12)
}

/// Replaces the inertia of every link whose principal moments break the triangle inequality
/// (beyond the checks' tolerance) by the mean of its moments about every axis, as MuJoCo's
/// `balanceinertia` does; its mass and centre of mass stay. Returns the links changed.
pub fn balance_inertia(urdf: &mut urdf_rs::Robot) -> Vec<String> {
    let mut changed = Vec::new();
    for l in &mut urdf.links {
        let n = &l.inertial.inertia;
        let finite = [n.ixx, n.iyy, n.izz, n.ixy, n.ixz, n.iyz].iter().all(|v| v.is_finite());
        if !finite || l.inertial.mass.value <= 0.0 {
            continue;
        }
        let (e, tol) = principal_moments(n);
        if e[0] >= -tol && e[0] + e[1] < e[2] - tol {
            let mean = (e[0] + e[1] + e[2]) / 3.0;
            l.inertial.inertia = urdf_rs::Inertia { ixx: mean, iyy: mean, izz: mean, ixy: 0.0, ixz: 0.0, iyz: 0.0 };
            changed.push(l.name.clone());
        }
    }
    changed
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
/// Checks that a URDF is a tree (no joint loop, no link with two parents or itself as parent,
/// unique names) of physically possible links (finite, non-negative masses; finite inertias
/// with non-negative principal moments that satisfy the triangle inequality; every link that
/// moves carries mass; positive collision sizes; finite collision and visual origins) and joints
/// (finite origins and axes, a non-zero axis for one that moves, limits that are numbers with
/// lower <= upper, non-negative effort).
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
        let (e, tol) = principal_moments(n);
        if e[0] < -tol {
            return Err(bad("inertia", e[0], "has a negative principal moment"));
        }
        if e[0] + e[1] < e[2] - tol {
            return Err(UrdfError::Triangle { link: l.name.clone(), moments: e });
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
    // A collision shape's pose places it in the world; a visual's is drawn in the MCAP scene.
    let origins = l
        .collision
        .iter()
        .map(|c| ("collision origin", &c.origin))
        .chain(l.visual.iter().map(|v| ("visual origin", &v.origin)));
    for (field, o) in origins {
        if let Some(v) = o.xyz.iter().chain(o.rpy.iter()).find(|v| !v.is_finite()) {
            return Err(bad(field, *v, "must be finite"));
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
    let single_dof = matches!(
        j.joint_type,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic
    );
    if single_dof && Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).norm() < 1e-9 {
        return Err(UrdfError::ZeroAxis { joint: j.name.clone() });
    }
    let l = &j.limit;
    if matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic) {
        for (field, v) in [("limit lower", l.lower), ("limit upper", l.upper)] {
            if v.is_nan() {
                return Err(bad(field, v, "must be a number"));
            }
        }
        if l.lower > l.upper {
            return Err(bad("limit lower", l.lower, "is above the upper limit"));
        }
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
        return Err(UrdfError::NoMass { links: urdf.links.len() });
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
