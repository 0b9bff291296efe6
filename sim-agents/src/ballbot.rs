//! The Ballbot in the rapier world: the ball is a free root on a floor with friction, the body
//! rides on it through a spherical joint, and every tick the balancer's drive torque is applied
//! as a couple between ball and body. The pushing arm runs the Cartesian impedance controller,
//! the other arm is locked, held by joint PD with gravity compensation, or follows the reflex
//! controller as a second pushing arm ([`crate::robot_config::HoldMode`]).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

use crate::actuation::{HandSpring, SecondArmDrive, clear_efforts, drive_arm};
use crate::balance::{BalanceGoal, Balancer, BallbotState, PlanarBallbot};
use crate::control::{CartesianCommand, CartesianImpedance};
use crate::dynamics::Chain;
use crate::multibody::{SimRobot, add_colliders, add_robot_locked};
use crate::robot::Robot;
use crate::robot_config::HoldMode;
use crate::urdf_model::urdf_pose;
use crate::world::{DT_S, GRAVITY_MPS2, SimError, add_floor, clone_world, from_pose, from_vec, new_world, to_vec};

/// LQR weights of `DESIGN.md` section 5.
pub const LQR_Q: [f64; 4] = [1.0, 100.0, 1.0, 100.0];
/// LQR input weight.
pub const LQR_R: f64 = 1.0;

/// A Ballbot ready to step.
#[allow(missing_debug_implementations)] // rapier's PhysicsWorld has no Debug
pub struct BallbotSim {
    /// The physics world.
    pub world: PhysicsWorld,
    /// The robot in it.
    pub sim: SimRobot,
    /// Ball body.
    pub ball: RigidBodyHandle,
    /// Main body.
    pub body: RigidBodyHandle,
    /// Balancer.
    pub balancer: Balancer,
    /// The planar model the LQR was designed on.
    pub model: PlanarBallbot,
    /// Pushing arm joints (indices into `sim.joints`, chain order).
    pub arm: Vec<usize>,
    /// Held arm: its chain and joint indices with targets.
    pub held: Option<(Chain, Vec<(usize, f64)>)>,
    /// Impedance controller of the pushing arm.
    pub controller: CartesianImpedance,
    /// The sprung hands.
    pub springs: Vec<HandSpring>,
    /// A second arm following the reflex controller, if any.
    pub second: Option<SecondArmDrive>,
    total_mass: f64,
}

impl Clone for BallbotSim {
    /// The Ballbot in a copy of its world (`clone_world`): it steps exactly as this one.
    fn clone(&self) -> BallbotSim {
        BallbotSim {
            world: clone_world(&self.world),
            sim: self.sim.clone(),
            ball: self.ball,
            body: self.body,
            balancer: self.balancer.clone(),
            model: self.model,
            arm: self.arm.clone(),
            held: self.held.clone(),
            controller: self.controller.clone(),
            springs: self.springs.clone(),
            second: self.second.clone(),
            total_mass: self.total_mass,
        }
    }
}

impl BallbotSim {
    /// A Ballbot standing at `(x, y)` with yaw `yaw_rad`, moving at `velocity_mps` (x, y),
    /// arms at their neutral poses and the body leaning so that the whole CoM is above the ball
    /// (a balanced start).
    pub fn new(robot: &Robot, x: f64, y: f64, yaw_rad: f64, velocity_mps: [f64; 2]) -> Result<BallbotSim, SimError> {
        let upright = Self::build(robot, x, y, yaw_rad, UnitQuaternion::identity(), [0.0, 0.0])?;
        let s = upright.state();
        let d = s.com_m - s.ball_m;
        let horizontal = Vector3::new(d.x, d.y, 0.0);
        let tilt = if horizontal.norm() > 1e-9 {
            let axis = nalgebra::Unit::new_normalize(Vector3::z().cross(&horizontal));
            UnitQuaternion::from_axis_angle(&axis, -horizontal.norm().atan2(d.z))
        } else {
            UnitQuaternion::identity()
        };
        Self::build(robot, x, y, yaw_rad, tilt, velocity_mps)
    }

    fn build(
        robot: &Robot,
        x: f64,
        y: f64,
        yaw_rad: f64,
        tilt: UnitQuaternion<f64>,
        velocity_mps: [f64; 2],
    ) -> Result<BallbotSim, SimError> {
        let loco = &robot.config.locomotion;
        let urdf = &robot.urdf;
        let ball_link = urdf
            .links
            .iter()
            .find(|l| l.name == loco.root_link)
            .ok_or_else(|| SimError::UnknownLink { role: "root", link: loco.root_link.clone() })?;
        let radius = ball_link
            .collision
            .iter()
            .find_map(|c| match c.geometry {
                urdf_rs::Geometry::Sphere { radius } => Some(radius),
                _ => None,
            })
            .ok_or_else(|| SimError::NoCollisionShape {
                link: loco.root_link.clone(),
                shape: "sphere",
                role: "a ballbot's ball",
            })?;
        let mut world = new_world(DT_S);
        add_floor(&mut world, 1.0);
        let start = Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, radius),
            tilt * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad),
        );
        // A rigid hold locks the held joints at their pose in rapier (no PD below).
        let mut sim = add_robot_locked(&mut world, urdf, &loco.root_link, &start, false, &robot.locked_joints())?;
        add_colliders(&mut world, urdf, &mut sim, robot.config.scenario.wall_friction);
        let link_of = |role, name: &String| {
            sim.links.get(name).copied().ok_or_else(|| SimError::UnknownLink { role, link: name.clone() })
        };
        let ball = link_of("root", &loco.root_link)?;
        let body = link_of("body", &loco.body_link)?;

        // Planar model from the URDF at the start pose: everything above the ball is one body.
        let ball_mass = ball_link.inertial.mass.value;
        let ball_inertia = ball_link.inertial.inertia.iyy;
        let (mut mass, mut com) = (0.0, Vector3::zeros());
        let mut parts = Vec::new();
        for l in urdf.links.iter().filter(|l| l.name != loco.root_link) {
            let Some(pose) = sim.initial_poses.get(&l.name) else { continue };
            let m = l.inertial.mass.value;
            let c = (pose * nalgebra::Point3::from(urdf_pose(&l.inertial.origin).translation.vector)).coords;
            mass += m;
            com += c * m;
            parts.push((m, c, l.inertial.inertia.iyy));
        }
        com /= mass;
        let ball_c = start.translation.vector;
        let pitch: f64 =
            parts.iter().map(|(m, c, iyy)| iyy.max(0.0) + m * ((c.x - com.x).powi(2) + (c.z - com.z).powi(2))).sum();
        let model = PlanarBallbot {
            ball_mass_kg: ball_mass,
            ball_inertia_kgm2: ball_inertia,
            ball_radius_m: radius,
            body_mass_kg: mass,
            com_height_m: com.z - ball_c.z,
            body_inertia_kgm2: pitch,
        };
        let k = model.lqr(DT_S, LQR_Q, LQR_R).ok_or(SimError::NoController { what: "the balance LQR" })?;
        let balancer = Balancer { k, radius_m: radius, yaw_kp: 200.0, yaw_kd: 40.0 };

        let arm: Vec<usize> = robot.arm.joints.iter().map(|j| sim.joint(&j.name)).collect::<Result<_, _>>()?;
        let held = match (&robot.config.hold, &robot.held_chain) {
            (Some(h), Some(chain)) if h.mode() == HoldMode::Pd => {
                let idx: Vec<(usize, f64)> =
                    h.joints.iter().zip(&h.q).map(|(j, q)| Ok((sim.joint(j)?, *q))).collect::<Result<_, SimError>>()?;
                // The chain of the held joints, for gravity compensation.
                Some((chain.clone(), idx))
            }
            _ => None,
        };
        let controller =
            CartesianImpedance { gains: robot.config.gains.clone(), neutral_q: robot.config.arm.neutral_q_rad.clone() };
        let springs = HandSpring::of(robot, &sim)?;
        let second = SecondArmDrive::of(robot, &sim)?;
        // Arms start at their rest poses.
        let mut start_q: Vec<(usize, f64)> =
            arm.iter().copied().zip(robot.config.arm.neutral_q_rad.iter().copied()).collect();
        if let Some((_, idx)) = &held {
            start_q.extend(idx.iter().copied());
        }
        if let Some(d) = &second {
            start_q.extend(d.rest_pose());
        }
        sim.set_joint_positions(&mut world, &start_q)
            .ok_or_else(|| SimError::NoJointState { joint: robot.arm.joints[0].name.clone() })?;
        // One step lets rapier compute the bodies' mass properties (their CoMs read as zero
        // before it); 1 ms of standing still changes nothing else.
        world.step();
        let mut s = BallbotSim {
            world,
            sim,
            ball,
            body,
            balancer,
            model,
            arm,
            held,
            controller,
            springs,
            second,
            total_mass: robot.total_mass_kg,
        };
        s.set_velocity(velocity_mps);
        Ok(s)
    }

    /// Sets every link moving at `v` (x, y) with the ball rolling.
    fn set_velocity(&mut self, v: [f64; 2]) {
        let r = self.model.ball_radius_m;
        let lin = Vector3::new(v[0], v[1], 0.0);
        let roll = Vector3::new(-v[1] / r, v[0] / r, 0.0);
        for h in &self.sim.bodies {
            if let Some(b) = self.world.bodies.get_mut(*h) {
                b.set_linvel(to_vec(&lin), true);
            }
        }
        if let Some(b) = self.world.bodies.get_mut(self.ball) {
            b.set_angvel(to_vec(&roll), true);
        }
        // The multibody integrates generalised velocities: root linear then angular, then the
        // spherical joint (body relative to ball: minus the ball's spin, so the body stays upright).
        if let Some(j) = self.sim.joints.first()
            && let Some((mb, _)) = self.world.multibody_joints.get_mut(j.handle)
        {
            // The spherical joint's velocity is in the ball's frame.
            let ball_rot = self
                .world
                .bodies
                .get(self.ball)
                .map_or_else(UnitQuaternion::identity, |b| from_pose(b.position()).rotation);
            let rel = ball_rot.inverse() * (-roll);
            let mut gv = mb.generalized_velocity_mut();
            gv[0] = lin.x;
            gv[1] = lin.y;
            gv[3] = roll.x;
            gv[4] = roll.y;
            gv[6] = rel.x;
            gv[7] = rel.y;
            gv[8] = rel.z;
        }
    }

    /// What the balancer measures.
    pub fn state(&self) -> BallbotState {
        let ball = self.world.bodies.get(self.ball);
        let body = self.world.bodies.get(self.body);
        let mut com = Vector3::zeros();
        for h in &self.sim.bodies {
            if let Some(b) = self.world.bodies.get(*h).filter(|b| b.mass() > 0.0) {
                com += from_vec(b.center_of_mass()) * b.mass();
            }
        }
        let body_pose = body.map_or_else(Isometry3::identity, |b| from_pose(b.position()));
        let f = body_pose.rotation * Vector3::x();
        BallbotState {
            ball_m: ball.map_or_else(Vector3::zeros, |b| from_vec(b.translation())),
            ball_velocity_mps: ball.map_or_else(Vector3::zeros, |b| from_vec(b.linvel())),
            com_m: com / self.total_mass,
            body_rate_rps: body.map_or_else(Vector3::zeros, |b| from_vec(b.angvel())),
            yaw_rad: f.y.atan2(f.x),
        }
    }

    /// Body lean from vertical, rad.
    pub fn lean_rad(&self) -> f64 {
        let body = self.world.bodies.get(self.body).map_or_else(Isometry3::identity, |b| from_pose(b.position()));
        (body.rotation * Vector3::z()).z.clamp(-1.0, 1.0).acos()
    }

    /// One 1 kHz tick: balancer, pushing arm towards `command` (body frame), held arm (a second
    /// arm that follows the reflex controller at rest), physics.
    pub fn step(&mut self, goal: &BalanceGoal, command: &CartesianCommand, robot: &Robot) {
        self.step_arms(goal, command, None, robot);
    }

    /// [`BallbotSim::step`] with a second arm that follows the reflex controller driven towards
    /// `second` (body frame; `None` holds it at rest).
    pub fn step_arms(
        &mut self,
        goal: &BalanceGoal,
        command: &CartesianCommand,
        second: Option<&CartesianCommand>,
        robot: &Robot,
    ) {
        clear_efforts(&mut self.world, &self.sim);
        let s = self.state();
        let (on_ball, on_body) = self.balancer.torques(&s, goal);
        if let Some(b) = self.world.bodies.get_mut(self.ball) {
            b.add_torque(to_vec(&on_ball), true);
        }
        if let Some(b) = self.world.bodies.get_mut(self.body) {
            b.add_torque(to_vec(&on_body), true);
        }
        let body_pose = self.world.bodies.get(self.body).map_or_else(Isometry3::identity, |b| from_pose(b.position()));
        let g_body = body_pose.rotation.inverse() * Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        drive_arm(&mut self.world, &self.sim, &self.arm, &robot.arm, &self.controller, command, &g_body);
        if let Some(d) = &self.second {
            d.drive(&mut self.world, &self.sim, robot, second, &g_body);
        }
        if let Some((chain, idx)) = &self.held {
            let state: Vec<(f64, f64)> =
                idx.iter().map(|(i, _)| self.sim.joint_state(&self.world, *i).unwrap_or((0.0, 0.0))).collect();
            let q: Vec<f64> = state.iter().map(|s| s.0).collect();
            let grav = chain.gravity(&q, &g_body);
            if let Some(h) = &robot.config.hold {
                for (k, (i, q_ref)) in idx.iter().enumerate() {
                    let tau = grav[k] + h.kp * (q_ref - state[k].0) - h.kd * state[k].1;
                    self.sim.apply_joint_effort(&mut self.world, *i, tau);
                }
            }
        }
        for s in &self.springs {
            s.apply(&mut self.world, &self.sim);
        }
        self.world.step();
    }
}
