//! What the simulator makes of a robot ([`describe`]): its URDF beside the rapier model built
//! from it (bodies after merging, degrees of freedom, collision shapes and the mesh stand-ins),
//! the pushing arm's chain and the settings of its TOML. For whoever brings a robot of their own
//! (`pushoff-agent describe --robot robot.toml`).

use std::fmt;

use rapier3d_f64::prelude::ShapeType;

use crate::platform::{self, Start};
use crate::robot::Robot;
use crate::robot_config::{HoldMode, LocomotionModel};
use crate::world::SimError;

/// One collider of the simulated robot.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ColliderInfo {
    /// The URDF link it belongs to.
    pub link: String,
    /// Its shape in words, with its size (`ball r 0.040 m`, `capsule r 0.061 m, 0.242 m long`).
    pub shape: String,
    /// Whether it stands in for a mesh the URDF names (mesh files are not read).
    pub mesh_stand_in: bool,
}

/// A joint of the pushing arm's chain, as the controller models it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ArmJointInfo {
    /// URDF joint name.
    pub name: String,
    /// `revolute` or `prismatic`.
    pub kind: &'static str,
    /// Position limits (rad or m; infinite for a continuous joint).
    pub limits: [f64; 2],
    /// Largest torque or force (N m or N), as the URDF gives it.
    pub effort: f64,
}

/// What the simulator makes of a robot ([`describe`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotDescription {
    /// The robot's name.
    pub name: String,
    /// Total mass, kg.
    pub total_mass_kg: f64,
    /// Links and joints of the URDF.
    pub urdf_links: usize,
    /// Joints of the URDF (fixed ones included).
    pub urdf_joints: usize,
    /// Rigid bodies in simulation (links on fixed or locked joints merged into their parent).
    pub bodies: usize,
    /// Degrees of freedom of the simulated multibody (a free or planar root's included).
    pub dofs: usize,
    /// The locomotion model in words.
    pub locomotion: String,
    /// The link the pushing arm is mounted on.
    pub arm_base_link: String,
    /// The pushing arm's hand.
    pub arm_end_link: String,
    /// The pushing arm's joints, base to tip.
    pub arm_joints: Vec<ArmJointInfo>,
    /// The arm's reach from the shoulder, m.
    pub reach_m: f64,
    /// The hand at the rest pose (`[arm] neutral_q_rad`) from the shoulder, in the axes of the
    /// link the arm is mounted on (x forward, y left, z up for the shipped robots), m.
    pub rest_hand_from_shoulder_m: [f64; 3],
    /// The other arm in words (`none`, `locked at q`, ...).
    pub other_arm: String,
    /// Every collider, by link in the simulator's order.
    pub colliders: Vec<ColliderInfo>,
    /// Gains, skill bounds and scenario settings in words, one line each.
    pub settings: Vec<String>,
}

/// A collider's shape in words.
fn shape_words(shape: &dyn rapier3d_f64::geometry::Shape) -> String {
    match shape.shape_type() {
        ShapeType::Ball => shape.as_ball().map_or_else(|| "ball".into(), |b| format!("ball r {:.3} m", b.radius)),
        ShapeType::Capsule => shape.as_capsule().map_or_else(
            || "capsule".into(),
            |c| format!("capsule r {:.3} m, {:.3} m long", c.radius, c.segment.length() + 2.0 * c.radius),
        ),
        ShapeType::Cuboid => shape.as_cuboid().map_or_else(
            || "box".into(),
            |c| {
                let h = c.half_extents;
                format!("box {:.3} x {:.3} x {:.3} m", 2.0 * h.x, 2.0 * h.y, 2.0 * h.z)
            },
        ),
        ShapeType::Cylinder => shape.as_cylinder().map_or_else(
            || "cylinder".into(),
            |c| format!("cylinder r {:.3} m, {:.3} m long", c.radius, 2.0 * c.half_height),
        ),
        other => format!("{other:?}").to_lowercase(),
    }
}

/// Builds `robot` in a world as a rollout does (standing still, away from any wall) and says
/// what the simulator made of it.
pub fn describe(robot: &Robot) -> Result<RobotDescription, SimError> {
    let platform = platform::build(robot, &Start { y_m: 10.0, heading_rad: 0.0, speed_mps: 0.0 })?;
    let world = platform.world();
    let sim = platform.sim();
    // rapier makes a multibody's root joint free when the multibody is built and fixes it for a
    // fixed root body at the first step: the count is that of a stepped copy.
    let mut stepped = crate::world::clone_world(world);
    stepped.step();
    let dofs = stepped.multibody_joints.multibodies().map(rapier3d_f64::prelude::Multibody::ndofs).sum();
    let mesh_links = crate::multibody::mesh_links(&robot.urdf);
    // A mesh's stand-in is a capsule, or a ball for a link without a segment; a link's own
    // <sphere> is no stand-in.
    let own_sphere = |link: &str| {
        robot.urdf.links.iter().any(|l| {
            l.name == link && l.collision.iter().any(|c| matches!(c.geometry, urdf_rs::Geometry::Sphere { .. }))
        })
    };
    let colliders = sim
        .colliders
        .iter()
        .filter_map(|(link, h)| {
            let c = world.colliders.get(*h)?;
            Some(ColliderInfo {
                link: link.clone(),
                shape: shape_words(c.shape()),
                mesh_stand_in: mesh_links.contains(link.as_str())
                    && match c.shape().shape_type() {
                        ShapeType::Capsule => true,
                        ShapeType::Ball => !own_sphere(link),
                        _ => false,
                    },
            })
        })
        .collect();
    let c = &robot.config;
    let locomotion = match c.locomotion.model {
        LocomotionModel::Hovercraft => {
            format!(
                "hovercraft: planar x, y and a passive yaw on a frictionless floor, root link {:?}",
                c.locomotion.root_link
            )
        }
        LocomotionModel::Ballbot => format!(
            "ballbot: a ball on the floor driven through the spherical joint {:?}, root link {:?}, body {:?}",
            c.locomotion.yaw_joint, c.locomotion.root_link, c.locomotion.body_link
        ),
    };
    let arm = robot
        .arm
        .joints
        .iter()
        .map(|j| ArmJointInfo {
            name: j.name.clone(),
            kind: match j.kind {
                crate::dynamics::JointKind::Revolute => "revolute",
                crate::dynamics::JointKind::Prismatic => "prismatic",
            },
            limits: j.limits,
            effort: j.effort,
        })
        .collect();
    let other_arm = match &c.hold {
        None => "none".to_owned(),
        Some(h) => {
            let q: Vec<String> = h.q.iter().map(|v| format!("{v}")).collect();
            let joints = h.joints.join(", ");
            match h.mode() {
                HoldMode::Locked => format!("locked at q = [{}] in simulation: {joints}", q.join(", ")),
                HoldMode::Pd => format!("joint PD (kp {}, kd {}) at q = [{}]: {joints}", h.kp, h.kd, q.join(", ")),
                HoldMode::Reflex => format!(
                    "a second pushing arm following the reflex controller, hand {:?}: {joints}",
                    h.end_link.as_deref().unwrap_or("?")
                ),
            }
        }
    };
    // The TOML's spellings of its enumerations.
    let spelled = |v: serde_json::Value| v.as_str().map_or_else(|| v.to_string(), str::to_owned);
    let damping = match c.gains.damping {
        crate::control::Damping::Hand => "hand",
        crate::control::Damping::Error => "error",
    };
    let g = &c.gains;
    let mut settings = vec![
        format!(
            "gains: kp_x {} N/m, kd_x {} N s/m, kp_q {} N m/rad, kd_q {} N m s/rad, null_space_projection {}, damping {damping:?}",
            g.kp_x, g.kd_x, g.kp_q, g.kd_q, g.null_space_projection
        ),
        format!(
            "skill: 1/k in [0, {}] m/N, time_exponent {}, force_model {:?}",
            c.skill.inv_k_max,
            c.skill.time_exponent,
            spelled(serde_json::json!(c.skill.force_model))
        ),
        format!(
            "scenario: profile {:?}, wall_friction {}",
            spelled(serde_json::json!(c.scenario.profile)),
            c.scenario.wall_friction
        ),
    ];
    if c.balance_inertia {
        settings.push(format!(
            "balance_inertia: {} (the URDF's principal moments no rigid body's: replaced by their mean about every axis)",
            if robot.balanced_links.is_empty() { "no link needed it".to_owned() } else { robot.balanced_links.join(", ") }
        ));
    }
    if let Some(k) = &c.arm.compliance {
        settings.push(format!(
            "sprung hand: joint {:?}, {} N/m, {} N s/m (the controller's model holds it at 0)",
            k.joint, k.stiffness_n_per_m, k.damping_n_s_per_m
        ));
    }
    Ok(RobotDescription {
        name: c.name.clone(),
        total_mass_kg: robot.total_mass_kg,
        urdf_links: robot.urdf.links.len(),
        urdf_joints: robot.urdf.joints.len(),
        bodies: sim.bodies.len(),
        dofs,
        locomotion,
        arm_base_link: c.arm.base_link.clone(),
        arm_end_link: c.arm.end_link.clone(),
        arm_joints: arm,
        reach_m: robot.reach_m,
        rest_hand_from_shoulder_m: (robot.arm.forward_kinematics(&c.arm.neutral_q_rad).translation.vector
            - robot.base_from_shoulder.translation.vector)
            .into(),
        other_arm,
        colliders,
        settings,
    })
}

impl fmt::Display for RobotDescription {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use pushoff_proto::{count, count_as};
        writeln!(f, "robot {}: {:.3} kg", self.name, self.total_mass_kg)?;
        writeln!(
            f,
            "URDF: {} and {}; in simulation {} ({} merged into a parent over fixed or locked joints, or virtual between joints) with {}",
            count(self.urdf_links, "link"),
            count(self.urdf_joints, "joint"),
            count_as(self.bodies, "rigid body", "rigid bodies"),
            count(self.urdf_links.saturating_sub(self.bodies), "link"),
            count_as(self.dofs, "degree of freedom", "degrees of freedom")
        )?;
        writeln!(f, "locomotion: {}", self.locomotion)?;
        writeln!(
            f,
            "pushing arm: {:?} to {:?}, {}, reach {:.3} m",
            self.arm_base_link,
            self.arm_end_link,
            count(self.arm_joints.len(), "joint"),
            self.reach_m
        )?;
        for j in &self.arm_joints {
            let limits = if j.limits.iter().all(|v| v.is_finite()) {
                format!("[{}, {}]", j.limits[0], j.limits[1])
            } else {
                "none (continuous)".into()
            };
            let unit = if j.kind == "revolute" { "N m" } else { "N" };
            writeln!(f, "  {} ({}): limits {limits}, effort {} {unit}", j.name, j.kind, j.effort)?;
        }
        let [x, y, z] = self.rest_hand_from_shoulder_m;
        let side = |v: f64, plus: &str, minus: &str| format!("{:.3} m {}", v.abs(), if v < 0.0 { minus } else { plus });
        writeln!(
            f,
            "  at rest (neutral_q_rad): the hand {}, {} and {} the shoulder, {:.3} m from it",
            side(x, "ahead of", "behind"),
            side(y, "left of", "right of"),
            side(z, "above", "below"),
            (x * x + y * y + z * z).sqrt()
        )?;
        writeln!(f, "other arm: {}", self.other_arm)?;
        let stand_ins = self.colliders.iter().filter(|c| c.mesh_stand_in).count();
        writeln!(
            f,
            "collision: {}{}",
            count(self.colliders.len(), "collider"),
            if stand_ins > 0 {
                format!(
                    ", {} of them standing in for meshes (mesh files are not read: a capsule of the link's inertia along its segment, a ball for a link without one; a primitive <collision> of the link's own replaces it)",
                    stand_ins
                )
            } else {
                String::new()
            }
        )?;
        for c in &self.colliders {
            writeln!(f, "  {}: {}{}", c.link, c.shape, if c.mesh_stand_in { " (for its mesh)" } else { "" })?;
        }
        for s in &self.settings {
            writeln!(f, "{s}")?;
        }
        Ok(())
    }
}
