//! The robot bodies a rollout drives ([`Platform`]): body control plus the pushing arm, for each
//! [`LocomotionModel`]: the hovercraft (the PushBot: planar base joints on a frictionless floor,
//! passive yaw, no propulsion) and the ballbot (the balancer tracks the approach velocity,
//! heading held, until first contact, then only balances, so the push alone redirects it).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

use crate::actuation::{HandSpring, SecondArmDrive, clear_efforts, drive_arm};
use crate::ballbot::BallbotSim;
use crate::control::{CartesianCommand, CartesianImpedance};
use crate::multibody::{SimRobot, add_colliders, add_robot_locked};
use crate::robot::Robot;
use crate::robot_config::{HoldMode, LocomotionModel};
use crate::world::{DT_S, GRAVITY_MPS2, SimError, clone_world, new_world};

/// Lean beyond which a Ballbot has fallen, rad.
pub const FALL_LEAN_RAD: f64 = 0.7;

/// A robot body in its world, as a rollout drives it: body control plus the pushing arm.
pub trait Platform: Send {
    /// A copy in a copy of its world (`clone_world`) that steps exactly as this
    /// one would (a rollout resumed after its approach, [`crate::Approaches`]).
    fn boxed_clone(&self) -> Box<dyn Platform>;
    /// The physics world.
    fn world(&self) -> &PhysicsWorld;
    /// Mutable physics world.
    fn world_mut(&mut self) -> &mut PhysicsWorld;
    /// The simulated robot.
    fn sim(&self) -> &SimRobot;
    /// Pushing arm joints (indices into `sim().joints`).
    fn arm(&self) -> &[usize];
    /// One tick: body control (approach before contact, `after_contact` after), the arm towards
    /// `command` and a second arm that follows the reflex controller towards `second` (arm base
    /// frame; `None` holds it at rest), physics.
    fn tick(
        &mut self,
        robot: &Robot,
        command: &CartesianCommand,
        second: Option<&CartesianCommand>,
        t_s: f64,
        after_contact: bool,
    ) -> Result<(), SimError>;
    /// Whether the robot has fallen over.
    fn fell(&self) -> bool;
}

/// Where and how a robot starts: the root at (0, `y_m`) with heading `heading_rad`, moving at
/// `speed_mps` along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Distance of the root from the wall plane, m.
    pub y_m: f64,
    /// Heading (yaw), rad.
    pub heading_rad: f64,
    /// Approach speed along the heading, m/s.
    pub speed_mps: f64,
}

/// The platform of `robot`'s locomotion model, placed at `start`.
pub fn build(robot: &Robot, start: &Start) -> Result<Box<dyn Platform>, SimError> {
    Ok(match robot.config.locomotion.model {
        LocomotionModel::Hovercraft => Box::new(Hovercraft::new(robot, start)?),
        LocomotionModel::Ballbot => {
            let dir = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), start.heading_rad) * Vector3::x();
            let v = dir * start.speed_mps;
            let bb = BallbotSim::new(robot, 0.0, start.y_m, start.heading_rad, [v.x, v.y])?;
            let start_ball = bb.state().ball_m;
            let rest_lean = bb.lean_rad();
            Box::new(BallbotRun { bb, start_ball, velocity: v, heading: start.heading_rad, rest_lean })
        }
    })
}

/// The PushBot kind: planar base joints on a frictionless floor, passive yaw, no propulsion.
struct Hovercraft {
    world: PhysicsWorld,
    sim: SimRobot,
    arm: Vec<usize>,
    hold: Vec<(usize, f64)>,
    controller: CartesianImpedance,
    /// The yaw joint and its start position, when the robot holds its heading on approach.
    yaw: Option<(usize, f64)>,
    /// The sprung hands.
    springs: Vec<HandSpring>,
    /// A second arm following the reflex controller, if any.
    second: Option<SecondArmDrive>,
}

impl Hovercraft {
    fn new(robot: &Robot, start: &Start) -> Result<Hovercraft, SimError> {
        let loco = &robot.config.locomotion;
        let heading = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), start.heading_rad);
        let root_pose = Isometry3::from_parts(nalgebra::Translation3::new(0.0, start.y_m, 0.0), heading);
        let mut world = new_world(DT_S);
        let mut sim =
            add_robot_locked(&mut world, &robot.urdf, &loco.root_link, &root_pose, true, &robot.locked_joints())?;
        add_colliders(&mut world, &robot.urdf, &mut sim, robot.config.scenario.wall_friction);
        // Approach velocity along the heading (the root frame is yawed by the heading).
        let px = sim.joint(loco.planar_joints.first().map_or("", String::as_str))?;
        sim.set_joint_velocity(&mut world, px, start.speed_mps)
            .ok_or_else(|| SimError::NoJointState { joint: loco.planar_joints[0].clone() })?;
        let arm: Vec<usize> = robot.arm.joints.iter().map(|j| sim.joint(&j.name)).collect::<Result<_, _>>()?;
        let hold: Vec<(usize, f64)> = match &robot.config.hold {
            Some(h) if h.mode() == HoldMode::Pd => {
                h.joints.iter().zip(&h.q).map(|(j, q)| Ok((sim.joint(j)?, *q))).collect::<Result<_, SimError>>()?
            }
            _ => Vec::new(),
        };
        let controller =
            CartesianImpedance { gains: robot.config.gains.clone(), neutral_q: robot.config.arm.neutral_q_rad.clone() };
        let yaw = match loco.approach_yaw_hold {
            Some(_) => {
                let i = sim.joint(&loco.yaw_joint)?;
                sim.joint_state(&world, i).map(|(q, _)| (i, q))
            }
            None => None,
        };
        let springs = HandSpring::of(robot, &sim)?;
        let second = SecondArmDrive::of(robot, &sim)?;
        if let (Some(d), Some(arm)) = (&second, &robot.second_arm) {
            sim.set_joint_positions(&mut world, &d.rest_pose().collect::<Vec<_>>())
                .ok_or_else(|| SimError::NoJointState { joint: arm.chain.joints[0].name.clone() })?;
        }
        Ok(Hovercraft { world, sim, arm, hold, controller, yaw, springs, second })
    }
}

impl Clone for Hovercraft {
    /// The PushBot in a copy of its world (`clone_world`): it steps exactly as this one.
    fn clone(&self) -> Hovercraft {
        Hovercraft {
            world: clone_world(&self.world),
            sim: self.sim.clone(),
            arm: self.arm.clone(),
            hold: self.hold.clone(),
            controller: self.controller.clone(),
            yaw: self.yaw,
            springs: self.springs.clone(),
            second: self.second.clone(),
        }
    }
}

impl Platform for Hovercraft {
    fn boxed_clone(&self) -> Box<dyn Platform> {
        Box::new(self.clone())
    }
    fn world(&self) -> &PhysicsWorld {
        &self.world
    }
    fn world_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.world
    }
    fn sim(&self) -> &SimRobot {
        &self.sim
    }
    fn arm(&self) -> &[usize] {
        &self.arm
    }
    fn tick(
        &mut self,
        robot: &Robot,
        command: &CartesianCommand,
        second: Option<&CartesianCommand>,
        _t_s: f64,
        after: bool,
    ) -> Result<(), SimError> {
        let base_pose =
            self.sim.link_pose(&self.world, &robot.config.arm.base_link).unwrap_or_else(Isometry3::identity);
        let gravity = base_pose.rotation.inverse() * Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        clear_efforts(&mut self.world, &self.sim);
        drive_arm(&mut self.world, &self.sim, &self.arm, &robot.arm, &self.controller, command, &gravity)
            .ok_or_else(|| SimError::NoJointState { joint: robot.arm.joints[0].name.clone() })?;
        if let Some(d) = &self.second {
            d.drive(&mut self.world, &self.sim, robot, second, &gravity);
        }
        if let Some(h) = &robot.config.hold {
            for &(i, q_ref) in &self.hold {
                if let Some((q, qd)) = self.sim.joint_state(&self.world, i) {
                    self.sim.apply_joint_effort(&mut self.world, i, h.kp * (q_ref - q) - h.kd * qd);
                }
            }
        }
        if let (Some([kp, kd]), false, Some((i, yaw0))) = (robot.config.locomotion.approach_yaw_hold, after, self.yaw)
            && let Some((q, qd)) = self.sim.joint_state(&self.world, i)
        {
            self.sim.apply_joint_effort(&mut self.world, i, kp * (yaw0 - q) - kd * qd);
        }
        for s in &self.springs {
            s.apply(&mut self.world, &self.sim);
        }
        self.world.step();
        Ok(())
    }
    fn fell(&self) -> bool {
        false
    }
}

/// The Ballbot: the balancer tracks the approach velocity (heading held) until first contact,
/// then only balances (no position hold, no velocity goal, passive damped yaw), so the push
/// alone redirects it.
#[derive(Clone)]
struct BallbotRun {
    bb: BallbotSim,
    start_ball: Vector3<f64>,
    velocity: Vector3<f64>,
    heading: f64,
    rest_lean: f64,
}

impl Platform for BallbotRun {
    fn boxed_clone(&self) -> Box<dyn Platform> {
        Box::new(self.clone())
    }
    fn world(&self) -> &PhysicsWorld {
        &self.bb.world
    }
    fn world_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.bb.world
    }
    fn sim(&self) -> &SimRobot {
        &self.bb.sim
    }
    fn arm(&self) -> &[usize] {
        &self.bb.arm
    }
    fn tick(
        &mut self,
        robot: &Robot,
        command: &CartesianCommand,
        second: Option<&CartesianCommand>,
        t_s: f64,
        after_contact: bool,
    ) -> Result<(), SimError> {
        use crate::balance::BalanceGoal;
        let goal = if after_contact {
            let v = self.bb.state().ball_velocity_mps;
            BalanceGoal { position_m: None, velocity_mps: [v.x, v.y], yaw_rad: None }
        } else {
            let p = self.start_ball + self.velocity * t_s;
            BalanceGoal {
                position_m: Some([p.x, p.y]),
                velocity_mps: [self.velocity.x, self.velocity.y],
                yaw_rad: Some(self.heading),
            }
        };
        self.bb.step_arms(&goal, command, second, robot);
        Ok(())
    }
    fn fell(&self) -> bool {
        self.bb.lean_rad() - self.rest_lean > FALL_LEAN_RAD
    }
}

/// Distances from the wall surface (the plane y = 0, room at y > 0) to the nearest collider of
/// the robot that the pushing arm does not move, and to the nearest one it moves, m (negative
/// when inside the wall).
pub fn start_clearance(platform: &dyn Platform) -> (f64, f64) {
    let world = platform.world();
    let moved_by_arm = |body: RigidBodyHandle| {
        platform.arm().iter().any(|&i| {
            let sim = platform.sim();
            // A link the arm moves is the child of an arm joint or below one.
            let mut h = body;
            loop {
                if sim.joints[i].child == h {
                    return true;
                }
                match sim.parent_of(world, h) {
                    Some(p) => h = p,
                    None => return false,
                }
            }
        })
    };
    let (mut body, mut arm) = (f64::INFINITY, f64::INFINITY);
    for &h in &platform.sim().bodies {
        let Some(b) = world.bodies.get(h) else { continue };
        let gap = b
            .colliders()
            .iter()
            .filter_map(|c| world.colliders.get(*c))
            // From the body's pose, not the collider's: a collider follows its body only at
            // the next step, and the arm was just set to its rest pose.
            .map(|c| {
                let at = c.position_wrt_parent().map_or(*c.position(), |rel| *b.position() * *rel);
                c.shape().compute_aabb(&at).mins.y
            })
            .fold(f64::INFINITY, f64::min);
        if moved_by_arm(h) { arm = arm.min(gap) } else { body = body.min(gap) }
    }
    (body, arm)
}
