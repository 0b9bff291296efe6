//! A URDF robot as a rapier3d-f64 multibody, built from the same urdf-rs parse as the control
//! model: links joined by fixed or locked joints merged into one body, massless virtual links
//! folded into multi-DoF joints, no default joint damping, no self-collision between the links
//! of a robot, links placed by forward kinematics before the first step; its colliders, joint
//! states and efforts, and what it weighs and carries.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Matrix, Vector};
use rapier3d_f64::prelude::*;

use crate::dynamics::JointKind;
use crate::urdf_model::urdf_pose;
use crate::world::{SimError, from_pose, from_vec, to_pose, to_vec};

/// A rotation taking +x to `axis` (unit), so that a joint frame's x axis is the URDF axis.
fn align_x(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = -x: a half turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// One movable joint of a simulated robot.
#[derive(Debug, Clone)]
pub struct SimJoint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// rapier's handle.
    pub handle: MultibodyJointHandle,
    /// The moved link's body.
    pub child: RigidBodyHandle,
    /// Which of rapier's joint coordinates is this joint's (0-2 translations, 3-5 rotations about
    /// the joint frame's axes).
    pub coord: usize,
    /// Index of this joint's DoF among its rapier joint's DoFs.
    pub dof: usize,
    /// +1 or -1: the URDF joint coordinate is `sign` x rapier's.
    pub sign: f64,
}

/// A URDF robot inside a rapier world.
///
/// Links on fixed joints are merged into their parent's rigid body (inertia added, colliders
/// attached with their offset): a fixed link costs rapier a multibody link and its share of the
/// mass matrix every step, and moves exactly like its parent anyway. A run of single-DoF joints
/// through *virtual* links (no visual, no collision, at most [`VIRTUAL_LINK_MAX_KG`]) with
/// orthogonal axes, such as a planar base written as prismatic x, prismatic y and yaw, becomes
/// one rapier joint with several DoFs (each URDF joint keeps its name and coordinate); the
/// virtual links' inertia goes to the link at the end of the run.
#[derive(Debug, Clone)]
pub struct SimRobot {
    /// Rigid body of every link, by link name; a merged link names its parent's body.
    pub links: BTreeMap<String, RigidBodyHandle>,
    /// Pose of each link in its rigid body's frame (identity unless the link is merged).
    pub body_from_link: BTreeMap<String, Isometry3<f64>>,
    /// The distinct rigid bodies, in creation order (sums over the robot go over these).
    pub bodies: Vec<RigidBodyHandle>,
    /// Movable joints, in URDF tree order (parents before children).
    pub joints: Vec<SimJoint>,
    /// The root link's body.
    pub root: RigidBodyHandle,
    /// Pose of every link at the start (forward kinematics at q = 0), world frame.
    pub initial_poses: BTreeMap<String, Isometry3<f64>>,
    /// Colliders of every link, from [`add_colliders`].
    pub colliders: Vec<(String, ColliderHandle)>,
}

/// Heaviest link treated as virtual (a placeholder between joints of a multi-DoF base), kg.
pub const VIRTUAL_LINK_MAX_KG: f64 = 1e-3;

/// Whether a link is a placeholder between joints (see [`SimRobot`]).
fn is_virtual(link: &urdf_rs::Link) -> bool {
    link.visual.is_empty() && link.collision.is_empty() && link.inertial.mass.value <= VIRTUAL_LINK_MAX_KG
}

fn single_dof(j: &urdf_rs::Joint) -> Option<JointKind> {
    match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
        urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
        _ => None,
    }
}

fn urdf_axis(j: &urdf_rs::Joint) -> Vector3<f64> {
    Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).normalize()
}

/// Where a URDF joint sits in a rapier joint: (coordinate, DoF index, sign), see [`SimJoint`].
type DofMap = (usize, usize, f64);

/// How a run of single-DoF joints (axes in the first joint's frame; a revolute joint only last,
/// axes orthogonal) maps onto one rapier joint: the joint frame's rotation, the locked axes and
/// (coord, dof, sign) of each joint. `None` if the run does not fit.
fn multi_dof_frame(run: &[(JointKind, Vector3<f64>)]) -> Option<(UnitQuaternion<f64>, JointAxesMask, Vec<DofMap>)> {
    let lin: Vec<Vector3<f64>> = run.iter().filter(|(k, _)| *k == JointKind::Prismatic).map(|(_, a)| *a).collect();
    let ang: Vec<Vector3<f64>> = run.iter().filter(|(k, _)| *k == JointKind::Revolute).map(|(_, a)| *a).collect();
    if ang.len() > 1 || lin.is_empty() || lin.len() > 3 || (ang.len() == 1 && run.last()?.0 != JointKind::Revolute) {
        return None;
    }
    let (f0, f2) = match ang.first() {
        Some(a) => (lin[0], *a),
        None => (lin[0], lin.get(1).map(|b| lin[0].cross(b))?),
    };
    let f1 = f2.cross(&f0);
    if (f1.norm() - 1.0).abs() > 1e-9 {
        return None; // not orthogonal
    }
    let frame = [f0, f1, f2];
    let mut used = [false; 6];
    let mut coords = Vec::with_capacity(run.len());
    for (kind, a) in run {
        let i = frame.iter().position(|f| (f.dot(a).abs() - 1.0).abs() < 1e-9)?;
        let c = if *kind == JointKind::Prismatic { i } else { 3 + i };
        if std::mem::replace(&mut used[c], true) {
            return None;
        }
        coords.push((c, frame[i].dot(a).signum()));
    }
    let bits = [
        JointAxesMask::LIN_X,
        JointAxesMask::LIN_Y,
        JointAxesMask::LIN_Z,
        JointAxesMask::ANG_X,
        JointAxesMask::ANG_Y,
        JointAxesMask::ANG_Z,
    ];
    let mut mask = JointAxesMask::LOCKED_FIXED_AXES;
    for (c, b) in bits.iter().enumerate() {
        if used[c] {
            mask.remove(*b);
        }
    }
    // rapier orders a joint's DoFs: free translations by axis, then free rotations by axis.
    let out = coords.iter().map(|&(c, sign)| (c, (0..c).filter(|k| used[*k]).count(), sign)).collect();
    let r = nalgebra::Rotation3::from_basis_unchecked(&frame);
    Some((UnitQuaternion::from_rotation_matrix(&r), mask, out))
}

/// Adds `urdf` below `root_link` to `world`, the root placed at `world_from_root` (fixed in
/// place when `root_fixed`). Links get the URDF's inertial properties; joints are rapier
/// multibody joints with the URDF origins and axes, no damping, and links start where forward
/// kinematics at q = 0 puts them. Links on fixed joints are merged into their parent's body.
pub fn add_robot(
    world: &mut PhysicsWorld,
    urdf: &urdf_rs::Robot,
    root_link: &str,
    world_from_root: &Isometry3<f64>,
    root_fixed: bool,
) -> Result<SimRobot, SimError> {
    add_robot_locked(world, urdf, root_link, world_from_root, root_fixed, &BTreeMap::new())
}

/// One rigid body of the simulated robot, before it is inserted into rapier.
struct Body<'a> {
    /// The joints from the parent body (more than one when a run through virtual links).
    joint: Vec<&'a urdf_rs::Joint>,
    parent: Option<usize>,
    pose: Isometry3<f64>,
    /// Sum of the origins of the run's joints after the first (first joint's frame).
    shift: Vector3<f64>,
    mass: MassProperties,
}

/// A link's inertial properties placed at `body_from_link` in its body.
fn link_mass(link: &urdf_rs::Link, body_from_link: &Isometry3<f64>) -> MassProperties {
    let i = &link.inertial;
    if i.mass.value <= 0.0 {
        return MassProperties::new(Vector::ZERO, 0.0, Vector::ZERO);
    }
    let com_pose = body_from_link * urdf_pose(&i.origin);
    let n = &i.inertia;
    let local = Matrix3::new(n.ixx, n.ixy, n.ixz, n.ixy, n.iyy, n.iyz, n.ixz, n.iyz, n.izz);
    let r = com_pose.rotation.to_rotation_matrix();
    let inertia = r.matrix() * local * r.matrix().transpose();
    let m = Matrix::from_cols(
        to_vec(&inertia.column(0).into_owned()),
        to_vec(&inertia.column(1).into_owned()),
        to_vec(&inertia.column(2).into_owned()),
    );
    MassProperties::with_inertia_matrix(to_vec(&com_pose.translation.vector), i.mass.value, m)
}

/// Where every link goes: the bodies, each link's (body, pose in the body), each link's pose at
/// q = 0 in the world.
struct Layout<'a> {
    bodies: Vec<Body<'a>>,
    owner: BTreeMap<String, (usize, Isometry3<f64>)>,
    initial_poses: BTreeMap<String, Isometry3<f64>>,
}

/// The URDF as a tree: links by name, child joints by parent link.
struct Tree<'a> {
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
}

impl<'a> Tree<'a> {
    fn new(urdf: &'a urdf_rs::Robot) -> Tree<'a> {
        let links = urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &urdf.joints {
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        Tree { links, children }
    }

    /// The joints of a run starting with `j` through virtual links while they still make one
    /// rapier joint: (joints, the link at its end, the virtual links with their offsets, the
    /// summed shift of the later joints).
    #[allow(clippy::type_complexity)]
    fn virtual_run(
        &self,
        j: &'a urdf_rs::Joint,
        child: &'a urdf_rs::Link,
        locked: &BTreeMap<String, f64>,
    ) -> (Vec<&'a urdf_rs::Joint>, &'a urdf_rs::Link, Vec<(&'a urdf_rs::Link, Vector3<f64>)>, Vector3<f64>) {
        let mut run = vec![j];
        let mut shift = Vector3::zeros();
        let mut end = child;
        let mut virtuals = Vec::new();
        while single_dof(j).is_some() && is_virtual(end) {
            let Some([next]) = self.children.get(end.name.as_str()).map(Vec::as_slice) else { break };
            if locked.contains_key(&next.name) {
                break;
            }
            let next_link = self.links.get(next.child.link.as_str());
            let pure_shift = next.origin.rpy.iter().all(|v| *v == 0.0);
            let mut trial: Vec<(JointKind, Vector3<f64>)> =
                run.iter().filter_map(|r| Some((single_dof(r)?, urdf_axis(r)))).collect();
            let Some(kind) = single_dof(next) else { break };
            trial.push((kind, urdf_axis(next)));
            let (Some(next_link), true, Some(_)) = (next_link, pure_shift, multi_dof_frame(&trial)) else {
                break;
            };
            virtuals.push((end, shift));
            let o = &next.origin.xyz;
            shift += Vector3::new(o[0], o[1], o[2]);
            run.push(*next);
            end = next_link;
        }
        (run, end, virtuals, shift)
    }
}

/// Pass 1: which body each link belongs to (its own, or the nearest ancestor reached over fixed
/// or locked joints), where it sits in that body, and each body's summed inertia.
fn layout<'a>(
    tree: &Tree<'a>,
    root_link: &'a str,
    world_from_root: &Isometry3<f64>,
    locked: &BTreeMap<String, f64>,
) -> Result<Layout<'a>, SimError> {
    let root =
        tree.links.get(root_link).ok_or_else(|| SimError::UnknownLink { role: "root", link: root_link.to_owned() })?;
    let mut out = Layout {
        bodies: vec![Body {
            joint: Vec::new(),
            parent: None,
            pose: *world_from_root,
            shift: Vector3::zeros(),
            mass: link_mass(root, &Isometry3::identity()),
        }],
        owner: BTreeMap::new(),
        initial_poses: BTreeMap::new(),
    };
    out.owner.insert(root_link.to_owned(), (0, Isometry3::identity()));
    out.initial_poses.insert(root_link.to_owned(), *world_from_root);
    let mut stack = vec![root_link];
    while let Some(link) = stack.pop() {
        let (parent_body, body_from_parent) = out.owner[link];
        let parent_pose = out.initial_poses[link];
        for j in tree.children.get(link).map(Vec::as_slice).unwrap_or_default() {
            let child = tree
                .links
                .get(j.child.link.as_str())
                .ok_or_else(|| SimError::MissingChild { joint: j.name.clone(), link: j.child.link.clone() })?;
            let mut origin = urdf_pose(&j.origin);
            if let Some(q) = locked.get(&j.name) {
                origin *= match single_dof(j) {
                    Some(JointKind::Prismatic) => Isometry3::from(nalgebra::Translation3::from(urdf_axis(j) * *q)),
                    _ => Isometry3::rotation(urdf_axis(j) * *q),
                };
            }
            let child_pose = parent_pose * origin;
            if matches!(j.joint_type, urdf_rs::JointType::Fixed) || locked.contains_key(&j.name) {
                let body_from_child = body_from_parent * origin;
                out.bodies[parent_body].mass += link_mass(child, &body_from_child);
                out.owner.insert(j.child.link.clone(), (parent_body, body_from_child));
                out.initial_poses.insert(j.child.link.clone(), child_pose);
                stack.push(j.child.link.as_str());
                continue;
            }
            let (run, end, virtuals, shift) = tree.virtual_run(j, child, locked);
            let end_pose = child_pose * nalgebra::Translation3::from(shift);
            let mut mass = link_mass(end, &Isometry3::identity());
            let k = out.bodies.len();
            for (v, at) in virtuals {
                // At q = 0 a virtual link sits `shift - at` behind the end link.
                let body_from_v = Isometry3::translation(at.x - shift.x, at.y - shift.y, at.z - shift.z);
                mass += link_mass(v, &body_from_v);
                out.owner.insert(v.name.clone(), (k, body_from_v));
                out.initial_poses.insert(v.name.clone(), child_pose * nalgebra::Translation3::from(at));
            }
            out.bodies.push(Body { joint: run, parent: Some(parent_body), pose: end_pose, shift, mass });
            out.owner.insert(end.name.clone(), (k, Isometry3::identity()));
            if end.name != child.name {
                out.initial_poses.insert(end.name.clone(), end_pose);
                stack.push(end.name.as_str());
            } else {
                out.initial_poses.insert(j.child.link.clone(), child_pose);
                stack.push(j.child.link.as_str());
            }
        }
    }
    Ok(out)
}

/// The rapier joint of a body: locked axes, the rotation aligning its frame, and where each URDF
/// joint of the run sits in it.
fn joint_frame(b: &Body<'_>) -> Result<(JointAxesMask, UnitQuaternion<f64>, Vec<DofMap>), SimError> {
    let Some(j) = b.joint.first() else { return Err(SimError::BadRun { joint: String::new() }) };
    if b.joint.len() > 1 {
        let run: Vec<(JointKind, Vector3<f64>)> =
            b.joint.iter().filter_map(|r| Some((single_dof(r)?, urdf_axis(r)))).collect();
        let (rot, mask, dofs) = multi_dof_frame(&run).ok_or_else(|| SimError::BadRun { joint: j.name.clone() })?;
        return Ok((mask, rot, dofs));
    }
    Ok(match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
            (JointAxesMask::LOCKED_REVOLUTE_AXES, align_x(&urdf_axis(j)), vec![(3, 0, 1.0)])
        }
        urdf_rs::JointType::Prismatic => {
            (JointAxesMask::LOCKED_PRISMATIC_AXES, align_x(&urdf_axis(j)), vec![(0, 0, 1.0)])
        }
        // Three rotational DoFs (quaternion coordinates in rapier, no gimbal lock); driven by
        // torques applied directly to the two bodies.
        urdf_rs::JointType::Spherical => (JointAxesMask::LOCKED_SPHERICAL_AXES, UnitQuaternion::identity(), vec![]),
        ref other => return Err(SimError::UnsupportedJoint { joint: j.name.clone(), kind: format!("{other:?}") }),
    })
}

/// Pass 2: rigid bodies and multibody joints into rapier.
fn insert(world: &mut PhysicsWorld, layout: Layout<'_>, root_fixed: bool) -> Result<SimRobot, SimError> {
    let mut handles = Vec::with_capacity(layout.bodies.len());
    let mut out = SimRobot {
        links: BTreeMap::new(),
        body_from_link: BTreeMap::new(),
        bodies: Vec::new(),
        joints: Vec::new(),
        root: RigidBodyHandle::invalid(),
        initial_poses: layout.initial_poses,
        colliders: Vec::new(),
    };
    for (k, b) in layout.bodies.iter().enumerate() {
        let fixed = k == 0 && root_fixed;
        let builder = if fixed { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic() };
        let mut rb = builder.pose(to_pose(&b.pose)).linear_damping(0.0).angular_damping(0.0);
        if b.mass.mass() > 0.0 {
            rb = rb.additional_mass_properties(b.mass);
        }
        let handle = world.bodies.insert(rb.build());
        handles.push(handle);
        out.bodies.push(handle);
        let (Some(j), Some(parent)) = (b.joint.first(), b.parent) else { continue };
        // (A locked joint never starts a body, so the URDF origin is the joint's placement.)
        let parent_from_joint =
            layout.owner[j.parent.link.as_str()].1 * urdf_pose(&j.origin) * nalgebra::Translation3::from(b.shift);
        let (mask, align, dofs) = joint_frame(b)?;
        let frame1 = parent_from_joint * Isometry3::from_parts(nalgebra::Translation3::identity(), align);
        let frame2 = Isometry3::from_parts(nalgebra::Translation3::identity(), align);
        let joint = GenericJointBuilder::new(mask)
            .local_frame1(to_pose(&frame1))
            .local_frame2(to_pose(&frame2))
            .contacts_enabled(false)
            .build();
        let jh = world
            .multibody_joints
            .insert(handles[parent], handle, joint, true)
            .ok_or_else(|| SimError::Refused { joint: j.name.clone() })?;
        for (r, (coord, dof, sign)) in b.joint.iter().zip(dofs) {
            let Some(kind) = single_dof(r) else { continue };
            out.joints.push(SimJoint { name: r.name.clone(), kind, handle: jh, child: handle, coord, dof, sign });
        }
    }
    out.root = handles[0];
    for (name, (k, body_from_link)) in layout.owner {
        out.links.insert(name.clone(), handles[k]);
        out.body_from_link.insert(name, body_from_link);
    }
    Ok(out)
}

/// [`add_robot`] with some single-DoF joints locked at given positions (rad or m): they become
/// fixed joints, their child links merged into the parent body. The URDF must be a tree (the
/// robot loader checks it).
pub fn add_robot_locked(
    world: &mut PhysicsWorld,
    urdf: &urdf_rs::Robot,
    root_link: &str,
    world_from_root: &Isometry3<f64>,
    root_fixed: bool,
    locked: &BTreeMap<String, f64>,
) -> Result<SimRobot, SimError> {
    for name in locked.keys() {
        let j = urdf
            .joints
            .iter()
            .find(|j| &j.name == name)
            .ok_or_else(|| SimError::UnknownLockedJoint { joint: name.clone() })?;
        if single_dof(j).is_none() {
            return Err(SimError::LockedNotSingleDof { joint: name.clone() });
        }
    }
    let tree = Tree::new(urdf);
    let layout = layout(&tree, root_link, world_from_root, locked)?;
    let out = insert(world, layout, root_fixed)?;
    // rapier gives every multibody DoF a damping of 0.1 by default; a real joint here has none.
    // rapier also lets the links of one multibody collide with each other by default; a robot's
    // links overlap at their joints and hulls, so self-collision is off.
    if let Some((mb, _)) = out.joints.first().and_then(|j| world.multibody_joints.get_mut(j.handle)) {
        mb.damping_mut().fill(0.0);
        mb.set_self_contacts_enabled(false);
    }
    Ok(out)
}

impl SimRobot {
    /// Position and velocity of a movable joint.
    pub fn joint_state(&self, world: &PhysicsWorld, index: usize) -> Option<(f64, f64)> {
        let j = &self.joints[index];
        let (mb, link_id) = world.multibody_joints.get(j.handle)?;
        let link = mb.link(link_id)?;
        let q = j.sign * link.joint.coords()[j.coord];
        let qd = j.sign * mb.joint_velocity(link).get(j.dof).copied().unwrap_or(0.0);
        Some((q, qd))
    }

    /// Moves joints (by index) to positions before a run, links following by forward kinematics.
    pub fn set_joint_positions(&self, world: &mut PhysicsWorld, targets: &[(usize, f64)]) -> Option<()> {
        let first = self.joints.first()?;
        let mut moves = Vec::with_capacity(targets.len());
        for &(i, q) in targets {
            let (mb, link_id) = world.multibody_joints.get(self.joints[i].handle)?;
            let link = mb.link(link_id)?;
            let j = &self.joints[i];
            moves.push((link.assembly_id() + j.dof, j.sign * q - link.joint.coords()[j.coord]));
        }
        let (mb, _) = world.multibody_joints.get_mut(first.handle)?;
        let mut disp = vec![0.0; mb.ndofs()];
        for (a, d) in moves {
            disp[a] = d;
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        Some(())
    }

    /// The body of a link's parent link in the multibody, if it has one.
    pub fn parent_of(&self, world: &PhysicsWorld, body: RigidBodyHandle) -> Option<RigidBodyHandle> {
        let (mb, id) = world.multibody_joints.rigid_body_link(body).map(|l| (l.multibody, l.id))?;
        let mb = world.multibody_joints.get_multibody(mb)?;
        let parent = mb.link(id)?.parent_id()?;
        Some(mb.link(parent)?.rigid_body_handle())
    }

    /// World pose of a link (merged links included).
    pub fn link_pose(&self, world: &PhysicsWorld, link: &str) -> Option<Isometry3<f64>> {
        let body = world.bodies.get(*self.links.get(link)?)?;
        Some(from_pose(body.position()) * self.body_from_link.get(link).copied().unwrap_or_else(Isometry3::identity))
    }

    /// The first collider of a link (after [`add_colliders`]).
    pub fn collider_of(&self, link: &str) -> Option<ColliderHandle> {
        self.colliders.iter().find(|(l, _)| l == link).map(|(_, c)| *c)
    }

    /// The link a collider belongs to (the inverse of [`collider_of`](Self::collider_of)).
    pub fn link_of(&self, collider: ColliderHandle) -> Option<&str> {
        self.colliders.iter().find(|(_, c)| *c == collider).map(|(l, _)| l.as_str())
    }

    /// Index of a movable joint by URDF name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of a movable joint by URDF name, or an error naming it.
    pub fn joint(&self, name: &str) -> Result<usize, SimError> {
        self.joint_index(name).ok_or_else(|| SimError::NotSimulated { joint: name.to_owned() })
    }

    /// Sets joint velocities (by index) in the generalised velocity vector.
    pub fn set_joint_velocity(&self, world: &mut PhysicsWorld, index: usize, qd: f64) -> Option<()> {
        let j = &self.joints[index];
        let (mb, link_id) = world.multibody_joints.get_mut(j.handle)?;
        let assembly = mb.link(link_id)?.assembly_id();
        mb.generalized_velocity_mut()[assembly + j.dof] = j.sign * qd;
        Some(())
    }

    /// Applies a joint torque (revolute) or force (prismatic) as an equal and opposite couple on
    /// the two links of the joint, about the joint axis at the joint origin (rapier has no
    /// generalised-force setter).
    pub fn apply_joint_effort(&self, world: &mut PhysicsWorld, index: usize, effort: f64) -> Option<()> {
        let j = &self.joints[index];
        let (mb, link_id) = world.multibody_joints.get(j.handle)?;
        let link = mb.link(link_id)?;
        let parent_id = link.parent_id()?;
        let parent = mb.link(parent_id)?.rigid_body_handle();
        let frame1 = link.joint.data.local_frame1;
        let frame2 = link.joint.data.local_frame2;
        let parent_pose = *world.bodies.get(parent)?.position();
        let child_pose = *world.bodies.get(j.child)?.position();
        // The joint's axis in the parent's joint frame (a multi-DoF joint translates along its
        // parent-side axes, then rotates).
        let mut unit = Vector::ZERO;
        unit[j.coord % 3] = j.sign;
        let axis_world = (parent_pose * frame1).rotation * unit;
        let anchor_world = (child_pose * frame2).translation;
        match j.kind {
            JointKind::Revolute => {
                world.bodies.get_mut(j.child)?.add_torque(axis_world * effort, true);
                world.bodies.get_mut(parent)?.add_torque(-axis_world * effort, true);
            }
            JointKind::Prismatic => {
                let f = axis_world * effort;
                let child = world.bodies.get_mut(j.child)?;
                child.add_force_at_point(f, anchor_world, true);
                world.bodies.get_mut(parent)?.add_force_at_point(-f, anchor_world, true);
            }
        }
        Some(())
    }
}

/// Adds the URDF collision shapes (spheres, cylinders, boxes; a mesh as a capsule of its link's
/// inertia, [`mesh_stand_in`]) of every link
/// as colliders of zero density (masses come from the URDF inertials), with `friction`, and
/// records each with its link's name in `sim.colliders`.
pub fn add_colliders(world: &mut PhysicsWorld, urdf: &urdf_rs::Robot, sim: &mut SimRobot, friction: f64) {
    let mut out = Vec::new();
    for link in &urdf.links {
        let Some(&body) = sim.links.get(&link.name) else { continue };
        let body_from_link = sim.body_from_link.get(&link.name).copied().unwrap_or_else(Isometry3::identity);
        for c in &link.collision {
            let pose = body_from_link * urdf_pose(&c.origin);
            let (builder, extra) = match &c.geometry {
                urdf_rs::Geometry::Sphere { radius } => (ColliderBuilder::ball(*radius), Isometry3::identity()),
                urdf_rs::Geometry::Cylinder { radius, length } => (
                    ColliderBuilder::cylinder(length / 2.0, *radius),
                    // rapier's cylinders run along y, URDF's along z.
                    Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2),
                ),
                urdf_rs::Geometry::Box { size } => {
                    (ColliderBuilder::cuboid(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0), Isometry3::identity())
                }
                // A mesh file is not read (a robot travels to agents as URDF and TOML text): the
                // link collides as the capsule of its inertia along its kinematic segment.
                urdf_rs::Geometry::Mesh { .. } => {
                    let Some((shape, at)) = mesh_stand_in(urdf, link) else { continue };
                    let collider = ColliderBuilder::new(shape)
                        .position(to_pose(&(body_from_link * at)))
                        .density(0.0)
                        .friction(friction)
                        .build();
                    out.push((
                        link.name.clone(),
                        world.colliders.insert_with_parent(collider, body, &mut world.bodies),
                    ));
                    continue;
                }
                _ => continue,
            };
            let collider = builder.position(to_pose(&(pose * extra))).density(0.0).friction(friction).build();
            out.push((link.name.clone(), world.colliders.insert_with_parent(collider, body, &mut world.bodies)));
        }
    }
    sim.colliders.extend(out);
}

/// The least density a mesh stand-in assumes, kg/m^3 (a light foam; robot links are denser):
/// it bounds the stand-in of a link whose URDF inertia is a placeholder. pybullet's Franka Panda
/// gives each 0.1 kg finger 0.1 kg m^2, the inertia of a 1.4 m body: by the inertia alone its
/// stand-in would be a 1.4 m ball that meets the wall long before the hand.
pub const STAND_IN_MIN_DENSITY_KG_M3: f64 = 100.0;

/// The links of `urdf` with a mesh among their collision shapes: each collides as its
/// [`mesh_stand_in`] (mesh files are not read).
pub fn mesh_links(urdf: &urdf_rs::Robot) -> std::collections::BTreeSet<&str> {
    urdf.links
        .iter()
        .filter(|l| l.collision.iter().any(|c| matches!(c.geometry, urdf_rs::Geometry::Mesh { .. })))
        .map(|l| l.name.as_str())
        .collect()
}

/// The collision stand-in of a link whose collision is a mesh, in the link frame: a capsule from
/// the link's origin to its first child joint (rounded ends within them), of the radius a
/// uniform cylinder of the link's mass and smallest principal moment would have (`I = m r^2 /
/// 2`), at least 1 cm, at most a quarter of the segment and at most the radius of a ball of the
/// link's mass at `STAND_IN_MIN_DENSITY_KG_M3`; a sphere of that radius at the inertial origin
/// for a link without a child. `None` for a massless link (nothing to stand in for).
pub fn mesh_stand_in(urdf: &urdf_rs::Robot, link: &urdf_rs::Link) -> Option<(SharedShape, Isometry3<f64>)> {
    let m = link.inertial.mass.value;
    if m <= 0.0 {
        return None;
    }
    let i = &link.inertial.inertia;
    let by_inertia = (2.0 * i.ixx.min(i.iyy).min(i.izz) / m).max(0.0).sqrt();
    let by_density = (3.0 * m / (4.0 * std::f64::consts::PI * STAND_IN_MIN_DENSITY_KG_M3)).cbrt();
    let r = by_inertia.min(by_density).max(0.01);
    let child = urdf.joints.iter().find(|j| j.parent.link == link.name).map(|j| Vector3::from(j.origin.xyz.0));
    match child.filter(|p| p.norm() > 0.02) {
        Some(p) => {
            // Within the segment, rounded ends included: the next link (a hand, say) stays the
            // one that touches first at the joint.
            let r = r.min(0.25 * p.norm());
            let (a, b) = (p * (r / p.norm()), p * (1.0 - r / p.norm()));
            let shape = SharedShape::capsule(Vector::new(a.x, a.y, a.z), Vector::new(b.x, b.y, b.z), r);
            Some((shape, Isometry3::identity()))
        }
        None => Some((SharedShape::ball(r), urdf_pose(&link.inertial.origin))),
    }
}

/// The normal impulse of the last step of every contact between a collider of `sim` and one
/// that is not the robot's (floor, wall), on the robot, N s, world frame. Friction is left
/// out: rapier 0.36 keeps a contact's friction impulse only as its warm-start vector, which in
/// rolling (sticking) contact reads near zero while the friction acts (a balancing Ballbot's
/// momentum changed by about 40 N s/s more than it showed).
pub fn external_normal_impulse(world: &PhysicsWorld, sim: &SimRobot) -> Vector3<f64> {
    let ours: std::collections::HashSet<ColliderHandle> = sim.colliders.iter().map(|(_, c)| *c).collect();
    let mut total = Vector3::zeros();
    for &c in &ours {
        for pair in world.narrow_phase.contact_pairs_with(c) {
            let (a, b) = (pair.collider1, pair.collider2);
            if ours.contains(&a) && ours.contains(&b) {
                continue;
            }
            // The normal points from collider1 to collider2: it pushes collider2 along it.
            let on2 = from_vec(pair.total_impulse());
            total += if b == c { on2 } else { -on2 };
        }
    }
    total
}

/// Total linear momentum of a robot's links, N s, world frame.
pub fn linear_momentum(world: &PhysicsWorld, sim: &SimRobot) -> Vector3<f64> {
    sim.bodies.iter().filter_map(|h| world.bodies.get(*h)).map(|b| from_vec(b.linvel()) * b.mass()).sum()
}
