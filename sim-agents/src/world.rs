//! The rapier world (`DESIGN.md` section 5): the time step, gravity, the floor and the wall, the
//! wall's contacts as the sensors read them, and the errors of building or driving a simulated
//! robot. Rapier's defaults overridden here: gravity along -z, one solver substep with two PGS
//! iterations. The robot in it is `crate::multibody`'s, driven by `crate::actuation`.
//!
//! rapier 0.36 keeps its geometry in glam types (`DVec3`, `DQuat`); this module converts to and
//! from nalgebra, which the control model uses.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;

/// Gravity, m/s^2.
pub const GRAVITY_MPS2: f64 = 9.81;

/// nalgebra vector to rapier's.
pub fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// rapier vector to nalgebra.
pub fn from_vec(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra pose to rapier's.
pub fn to_pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation.quaternion();
    Pose::from_parts(to_vec(&p.translation.vector), Rotation::from_xyzw(q.i, q.j, q.k, q.w))
}

/// rapier pose to nalgebra.
pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z));
    Isometry3::from_parts(nalgebra::Translation3::from(from_vec(p.translation)), q)
}

/// Simulation time step, s (1 kHz).
pub const DT_S: f64 = 0.001;

/// What went wrong building or driving a simulated robot. Every variant names the joint, link or
/// part at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A joint to lock that the URDF does not have.
    #[error("locked joint {joint:?} is not in the URDF")]
    UnknownLockedJoint {
        /// The joint named.
        joint: String,
    },
    /// A joint to lock that is not a single-DoF joint.
    #[error("locked joint {joint:?} is not revolute or prismatic")]
    LockedNotSingleDof {
        /// The joint named.
        joint: String,
    },
    /// A link the URDF does not have.
    #[error("{role} link {link:?} is not in the URDF")]
    UnknownLink {
        /// What the link was to be (root, body, end, ...).
        role: &'static str,
        /// The link named.
        link: String,
    },
    /// A joint whose child link is missing.
    #[error("joint {joint:?} names the missing child link {link:?}")]
    MissingChild {
        /// The joint.
        joint: String,
        /// The link it names.
        link: String,
    },
    /// A joint type the simulator cannot build.
    #[error("joint {joint:?} of type {kind} is not supported in simulation")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A run of joints that does not fit one rapier joint.
    #[error("joint {joint:?}: its run of joints through virtual links does not map onto one rapier joint")]
    BadRun {
        /// The first joint of the run.
        joint: String,
    },
    /// rapier refused a multibody joint.
    #[error("rapier refused joint {joint:?} (a loop in the URDF?)")]
    Refused {
        /// The joint.
        joint: String,
    },
    /// A joint that the simulated robot does not have as a movable joint.
    #[error("joint {joint:?} is not simulated (fixed, locked or missing)")]
    NotSimulated {
        /// The joint.
        joint: String,
    },
    /// A link without the collision shape a role needs.
    #[error("link {link:?} has no {shape} collision shape ({role} needs one)")]
    NoCollisionShape {
        /// The link.
        link: String,
        /// The shape needed.
        shape: &'static str,
        /// What needs it.
        role: &'static str,
    },
    /// The state of a joint could not be read or written in rapier.
    #[error("rapier has no state for joint {joint:?}")]
    NoJointState {
        /// The joint.
        joint: String,
    },
    /// A controller that cannot be designed.
    #[error("{what} did not converge")]
    NoController {
        /// The design.
        what: &'static str,
    },
}

/// A physics world stepping `dt_s` seconds ([`DT_S`] in rollouts) with gravity along -z.
pub fn new_world(dt_s: f64) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -GRAVITY_MPS2);
    world.integration_parameters.dt = dt_s;
    // One solver substep (rapier's default is four) with two PGS iterations inside it: rapier
    // rebuilds every multibody's mass matrix once per substep, the largest cost of a step. Energy
    // drift 0.30 % and impulse-momentum error 0.9 % (the tests bound them at 0.5 % and 2 %).
    world.integration_parameters.num_solver_iterations = 1;
    world.integration_parameters.num_internal_pgs_iterations = 2;
    world
}

/// A copy of `world` that steps exactly as `world` would: every body, collider, joint, contact
/// (with its warm-start impulses), island and the broad phase cloned; rapier's pipelines, which
/// hold only workspace (they are what its serde snapshots leave out), made afresh.
pub fn clone_world(world: &PhysicsWorld) -> PhysicsWorld {
    PhysicsWorld {
        gravity: world.gravity,
        integration_parameters: world.integration_parameters,
        physics_pipeline: PhysicsPipeline::new(),
        collision_pipeline: CollisionPipeline::new(),
        islands: world.islands.clone(),
        broad_phase: world.broad_phase.clone(),
        narrow_phase: world.narrow_phase.clone(),
        bodies: world.bodies.clone(),
        colliders: world.colliders.clone(),
        impulse_joints: world.impulse_joints.clone(),
        multibody_joints: world.multibody_joints.clone(),
        soft_bodies: world.soft_bodies.clone(),
        ccd_solver: world.ccd_solver.clone(),
    }
}

/// Adds the wall: a fixed slab whose surface is the plane y = 0 of the wall frame W (the room is
/// y > 0), placed at `world_from_wall`.
pub fn add_wall(world: &mut PhysicsWorld, world_from_wall: &Isometry3<f64>, friction: f64) -> ColliderHandle {
    let body = world.bodies.insert(RigidBodyBuilder::fixed().pose(to_pose(world_from_wall)).build());
    let slab =
        ColliderBuilder::cuboid(20.0, 0.1, 5.0).translation(Vector::new(0.0, -0.1, 2.5)).friction(friction).build();
    world.colliders.insert_with_parent(slab, body, &mut world.bodies)
}

/// Normal contact impulse the wall applied to everything touching it during the last step,
/// N s, world frame (friction impulses are not included).
pub fn wall_normal_impulse(world: &PhysicsWorld, wall: ColliderHandle) -> Vector3<f64> {
    let mut total = Vector3::zeros();
    for pair in world.narrow_phase.contact_pairs_with(wall) {
        // total_impulse is the impulse on collider2 (the manifold normal points from 1 to 2).
        let imp = from_vec(pair.total_impulse());
        if pair.collider1 == wall { total += imp } else { total -= imp }
    }
    total
}

/// The wall's contacts of the last step, split by [`wall_impulse_by_contact`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContacts {
    /// Impulse on the wall through the `hands` colliders, N s, world frame.
    pub on_hand: Vector3<f64>,
    /// Impulse on the wall through every other collider (body, ball, other links), N s.
    pub others: Vector3<f64>,
    /// The other collider with the largest impulse, if any pressed on the wall.
    pub strongest_other: Option<ColliderHandle>,
}

/// The impulse of the last step on the wall split into the contacts of the `hands` colliders
/// (the pushing hand, and a second arm's that follows the reflex controller) and all the others
/// (body, ball, other links), and which of the others pressed hardest.
pub fn wall_impulse_by_contact(world: &PhysicsWorld, wall: ColliderHandle, hands: &[ColliderHandle]) -> WallContacts {
    let mut c = WallContacts { on_hand: Vector3::zeros(), others: Vector3::zeros(), strongest_other: None };
    let mut strongest = 0.0;
    for pair in world.narrow_phase.contact_pairs_with(wall) {
        let imp = from_vec(pair.total_impulse());
        let (imp, other) = if pair.collider1 == wall { (imp, pair.collider2) } else { (-imp, pair.collider1) };
        if hands.contains(&other) {
            c.on_hand += imp;
        } else {
            c.others += imp;
            let m = pair.total_impulse_magnitude();
            if m > strongest {
                (strongest, c.strongest_other) = (m, Some(other));
            }
        }
    }
    c
}

/// Adds a fixed floor: a slab whose top is the plane z = 0, with `friction`.
pub fn add_floor(world: &mut PhysicsWorld, friction: f64) -> ColliderHandle {
    let body = world.bodies.insert(RigidBodyBuilder::fixed().build());
    let slab =
        ColliderBuilder::cuboid(50.0, 50.0, 0.1).translation(Vector::new(0.0, 0.0, -0.1)).friction(friction).build();
    world.colliders.insert_with_parent(slab, body, &mut world.bodies)
}
