//! Retargeting (paper IV-D), the reflex controller (IV-C) and one rollout of a condition with its
//! costs (`DESIGN.md` sections 5 and 6), for hovercraft robots (the PushBot) and ballbots; another
//! locomotion model is refused with an error naming it.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use pushoff_proto::{COST_WEIGHTS, ConditionSkill, FAILED_ROLLOUT_COST, RolloutOutcome, Speed};
use rapier3d_f64::prelude::*;

use crate::control::{CartesianCommand, CartesianImpedance};
use crate::robot::Robot;
use crate::world::{
    GRAVITY_MPS2, add_colliders, add_robot_locked, add_wall, clear_efforts, drive_arm, from_vec, new_world,
    wall_normal_impulse,
};

/// Simulation time step, s (1 kHz).
pub const DT_S: f64 = 0.001;
/// Rate of the c_a samples, Hz (the paper's simulator rate, so magnitudes compare with Table III).
pub const COST_RATE_HZ: f64 = 240.0;
/// Window of the costs after first contact, s.
pub const HORIZON_S: f64 = 2.0;
/// Longest wait for a first contact, s.
pub const MAX_WAIT_S: f64 = 3.0;
/// The freemotion hand is aimed this fraction of the robot's reach beyond the wall surface, so
/// that a 0-degree entry (moving parallel to the wall) touches it.
pub const CONTACT_MARGIN: f64 = 0.1;
/// Smallest distance between the wall and any part of the robot other than the pushing arm at
/// the start of a rollout, m.
pub const WALL_CLEARANCE_M: f64 = 0.02;
/// Human approach speeds used by default (scaled by sqrt(s)), m/s: walking, jogging.
pub const HUMAN_SPEED_MPS: [f64; 2] = [1.3, 2.0];

/// A skill retargeted to one robot: targets in the robot's shoulder frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Retargeted {
    /// Scale s = robot reach / human reach.
    pub scale: f64,
    /// Push duration, s (human mean x sqrt(s)).
    pub duration_s: f64,
    /// Freemotion hand target, shoulder frame, m.
    pub freemotion_m: Vector3<f64>,
    skill: ConditionSkill,
    inv_k: f64,
    rotation: UnitQuaternion<f64>,
}

impl Retargeted {
    /// Copies `skill`'s pushing trajectory into the robot's CoM (body) frame, expresses it in the
    /// shoulder frame, scales it by s and rotates it by `phi_deg` about the vertical through the
    /// shoulder; 1/k = `inv_k` scales the force term.
    pub fn new(skill: &ConditionSkill, robot: &Robot, phi_deg: f64, inv_k: f64) -> Retargeted {
        let scale = robot.reach_m / skill.human.arm_reach_m;
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi_deg.to_radians());
        let sh = Vector3::from(skill.human.shoulder_in_com_m);
        let freemotion_m = rotation * ((Vector3::from(skill.freemotion_hand_in_com_m) - sh) * scale);
        Retargeted {
            scale,
            duration_s: skill.duration_s.mean * scale.sqrt(),
            freemotion_m,
            skill: skill.clone(),
            inv_k,
            rotation,
        }
    }

    /// Push target at normalised time `t` in [0, 1], shoulder frame, m.
    pub fn push_m(&self, t: f64) -> Vector3<f64> {
        let sh = Vector3::from(self.skill.human.shoulder_in_com_m);
        let xi = Vector3::from(self.skill.xi_push(t.clamp(0.0, 1.0), self.inv_k));
        self.rotation * ((xi - sh) * self.scale)
    }
}

/// The reflex controller's modes (paper Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReflexMode {
    /// Hand held at the freemotion pose, waiting for contact.
    Freemotion,
    /// Executing the push since `start_s`.
    Push {
        /// When the push started, s.
        start_s: f64,
    },
    /// Moving in a straight line from `from` back to freemotion since `start_s`.
    Recovery {
        /// When the recovery started, s.
        start_s: f64,
        /// Where it started, shoulder frame.
        from: [f64; 3],
    },
}

/// Reflex controller: freemotion -> push (on hand contact) -> recovery -> freemotion.
#[derive(Debug, Clone, PartialEq)]
pub struct Reflex {
    /// Current mode.
    pub mode: ReflexMode,
    /// The retargeted skill.
    pub skill: Retargeted,
    /// Recovery duration, s.
    pub recovery_s: f64,
}

impl Reflex {
    /// A controller in freemotion.
    pub fn new(skill: Retargeted) -> Reflex {
        let recovery_s = 0.5 * skill.duration_s;
        Reflex { mode: ReflexMode::Freemotion, skill, recovery_s }
    }

    /// Advances the mode at time `t_s` given whether the hand touches an obstacle, and returns the
    /// hand target in the shoulder frame.
    pub fn update(&mut self, t_s: f64, hand_contact: bool) -> Vector3<f64> {
        match self.mode {
            ReflexMode::Freemotion if hand_contact => self.mode = ReflexMode::Push { start_s: t_s },
            ReflexMode::Push { start_s } if t_s - start_s >= self.skill.duration_s => {
                let from = self.skill.push_m(1.0);
                self.mode = ReflexMode::Recovery { start_s: t_s, from: [from.x, from.y, from.z] };
            }
            ReflexMode::Recovery { start_s, .. } if t_s - start_s >= self.recovery_s => {
                self.mode = ReflexMode::Freemotion;
            }
            _ => {}
        }
        self.target(t_s)
    }

    /// The hand target of the current mode at `t_s`, shoulder frame.
    pub fn target(&self, t_s: f64) -> Vector3<f64> {
        match self.mode {
            ReflexMode::Freemotion => self.skill.freemotion_m,
            ReflexMode::Push { start_s } => self.skill.push_m((t_s - start_s) / self.skill.duration_s),
            ReflexMode::Recovery { start_s, from } => {
                let f = ((t_s - start_s) / self.recovery_s).clamp(0.0, 1.0);
                Vector3::from(from) * (1.0 - f) + self.skill.freemotion_m * f
            }
        }
    }
}

/// Why a rollout cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RolloutError {
    /// A locomotion model this build cannot simulate yet.
    #[error("robot {robot}: locomotion model {model:?} is not simulated yet (hovercraft only)")]
    Unsupported {
        /// Robot name.
        robot: String,
        /// Its model.
        model: String,
    },
    /// Bad parameters.
    #[error("{0}")]
    Invalid(String),
    /// The world could not be built.
    #[error("robot {robot}: {why}")]
    World {
        /// Robot name.
        robot: String,
        /// What failed.
        why: String,
    },
}

/// One sample of a rollout trace (every simulation step).
#[derive(Debug, Clone, PartialEq)]
pub struct TraceSample {
    /// Time, s.
    pub t_s: f64,
    /// Robot CoM, W, m.
    pub com_m: Vector3<f64>,
    /// Robot CoM velocity, W, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Body heading, rad.
    pub heading_rad: f64,
    /// Normal wall force on the robot, N.
    pub wall_force_n: f64,
    /// Commanded hand position, W, m.
    pub hand_command_m: Vector3<f64>,
    /// Actual hand position, W, m.
    pub hand_m: Vector3<f64>,
    /// Reflex mode: 0 freemotion, 1 push, 2 recovery.
    pub mode: u8,
    /// World poses of every link in link-name order, every [`SCENE_EVERY_STEPS`] steps (empty
    /// otherwise), for the MCAP scene.
    pub link_poses: Vec<Isometry3<f64>>,
}

/// Link poses are kept every this many steps (about 60 Hz at 1 kHz).
pub const SCENE_EVERY_STEPS: u64 = 16;

/// World poses of every link of `sim`, in link-name order, every [`SCENE_EVERY_STEPS`].
fn link_poses(world: &PhysicsWorld, sim: &crate::world::SimRobot, step: u64) -> Vec<Isometry3<f64>> {
    if !step.is_multiple_of(SCENE_EVERY_STEPS) {
        return Vec::new();
    }
    sim.links.keys().filter_map(|l| sim.link_pose(world, l)).collect()
}

fn angle_diff_deg(a: f64, b: f64) -> f64 {
    let mut d = (a - b) % 360.0;
    if d > 180.0 {
        d -= 360.0;
    }
    if d < -180.0 {
        d += 360.0;
    }
    d.abs()
}

fn yaw_of(r: &UnitQuaternion<f64>) -> f64 {
    let v = r * Vector3::x();
    v.y.atan2(v.x)
}

/// Radius of the end effector's collision sphere (the knob), m; 0 if it has none.
fn hand_radius(robot: &Robot) -> f64 {
    robot
        .urdf
        .links
        .iter()
        .find(|l| l.name == robot.config.arm.end_link)
        .and_then(|l| {
            l.collision.iter().find_map(|c| match c.geometry {
                urdf_rs::Geometry::Sphere { radius } => Some(radius),
                _ => None,
            })
        })
        .unwrap_or(0.0)
}

/// Lean beyond which a Ballbot has fallen, rad.
pub const FALL_LEAN_RAD: f64 = 0.7;

/// A robot body in its world, as a rollout drives it: body control plus the pushing arm.
trait Platform {
    /// The physics world.
    fn world(&self) -> &PhysicsWorld;
    /// Mutable physics world.
    fn world_mut(&mut self) -> &mut PhysicsWorld;
    /// The simulated robot.
    fn sim(&self) -> &crate::world::SimRobot;
    /// Pushing arm joints (indices into `sim().joints`).
    fn arm(&self) -> &[usize];
    /// One tick: body control (approach before contact, `after_contact` after), the arm towards
    /// `command` (arm base frame), physics.
    fn tick(&mut self, robot: &Robot, command: &CartesianCommand, t_s: f64, after_contact: bool) -> Result<(), String>;
    /// Whether the robot has fallen over.
    fn fell(&self) -> bool;
}

/// The PushBot kind: planar base joints on a frictionless floor, passive yaw, no propulsion.
struct Hovercraft {
    world: PhysicsWorld,
    sim: crate::world::SimRobot,
    arm: Vec<usize>,
    hold: Vec<(usize, f64)>,
    controller: CartesianImpedance,
}

impl Platform for Hovercraft {
    fn world(&self) -> &PhysicsWorld {
        &self.world
    }
    fn world_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.world
    }
    fn sim(&self) -> &crate::world::SimRobot {
        &self.sim
    }
    fn arm(&self) -> &[usize] {
        &self.arm
    }
    fn tick(&mut self, robot: &Robot, command: &CartesianCommand, _t_s: f64, _after: bool) -> Result<(), String> {
        let base_pose =
            self.sim.link_pose(&self.world, &robot.config.arm.base_link).unwrap_or_else(Isometry3::identity);
        let gravity = base_pose.rotation.inverse() * Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        clear_efforts(&mut self.world, &self.sim);
        drive_arm(&mut self.world, &self.sim, &self.arm, &robot.arm, &self.controller, command, &gravity)
            .ok_or("arm joint state unavailable")?;
        if let Some(h) = &robot.config.hold {
            for &(i, q_ref) in &self.hold {
                if let Some((q, qd)) = self.sim.joint_state(&self.world, i) {
                    self.sim.apply_joint_effort(&mut self.world, i, h.kp * (q_ref - q) - h.kd * qd);
                }
            }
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
struct BallbotRun {
    bb: crate::ballbot::BallbotSim,
    start_ball: Vector3<f64>,
    velocity: Vector3<f64>,
    heading: f64,
    rest_lean: f64,
}

impl Platform for BallbotRun {
    fn world(&self) -> &PhysicsWorld {
        &self.bb.world
    }
    fn world_mut(&mut self) -> &mut PhysicsWorld {
        &mut self.bb.world
    }
    fn sim(&self) -> &crate::world::SimRobot {
        &self.bb.sim
    }
    fn arm(&self) -> &[usize] {
        &self.bb.arm
    }
    fn tick(&mut self, robot: &Robot, command: &CartesianCommand, t_s: f64, after_contact: bool) -> Result<(), String> {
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
        self.bb.step(&goal, command, robot);
        Ok(())
    }
    fn fell(&self) -> bool {
        self.bb.lean_rad() - self.rest_lean > FALL_LEAN_RAD
    }
}

/// Runs `skill` on `robot` with theta = (`phi_deg`, `inv_k`): the robot approaches the wall at
/// the condition's entry angle, the reflex controller pushes on first contact, and the run ends
/// 2 s after it. Returns the outcome and the trace (every step).
pub fn rollout(
    robot: &Robot,
    skill: &ConditionSkill,
    phi_deg: f64,
    inv_k: f64,
) -> Result<(RolloutOutcome, Vec<TraceSample>), RolloutError> {
    if !(phi_deg.is_finite() && (-90.0..=90.0).contains(&phi_deg)) {
        return Err(RolloutError::Invalid(format!("phi_deg = {phi_deg} must be in [-90, 90]")));
    }
    let inv_k_max = robot.config.skill.inv_k_max;
    if !(inv_k.is_finite() && (0.0..=inv_k_max).contains(&inv_k)) {
        return Err(RolloutError::Invalid(format!(
            "inv_k = {inv_k} must be in [0, {inv_k_max}] for {}",
            robot.config.name
        )));
    }
    let loco = &robot.config.locomotion;
    let world_err = |why: String| RolloutError::World { robot: robot.config.name.clone(), why };
    let condition = skill.condition;
    let target = Retargeted::new(skill, robot, phi_deg, inv_k);
    let s = target.scale;
    let speed_ix = usize::from(condition.speed == Speed::Jogging);
    let sc = &robot.config.scenario;
    let speed = [sc.walking_mps, sc.jogging_mps][speed_ix].unwrap_or(HUMAN_SPEED_MPS[speed_ix] * s.sqrt());
    let a_in = condition.entry_deg.to_radians();
    let psi0 = -a_in;
    let heading = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi0);

    // Place the robot so that its freemotion hand reaches the wall about 0.5 s after the start
    // (at once, for a 0-degree entry, aimed CONTACT_MARGIN x reach into the wall so that it touches).
    let hand_in_body = robot.base_from_shoulder.translation.vector + target.freemotion_m;
    let hand_normal = (heading * hand_in_body).y;
    let y0 = hand_radius(robot) - hand_normal + speed * a_in.sin() * 0.5 - CONTACT_MARGIN * robot.reach_m;
    let build = |y0: f64| -> Result<Box<dyn Platform>, RolloutError> {
        Ok(match loco.model.as_str() {
            "hovercraft" => {
                let root_pose = Isometry3::from_parts(nalgebra::Translation3::new(0.0, y0, 0.0), heading);
                let mut world = new_world(DT_S);
                let mut sim = add_robot_locked(
                    &mut world,
                    &robot.urdf,
                    &loco.root_link,
                    &root_pose,
                    true,
                    &robot.locked_joints(),
                )
                .map_err(world_err)?;
                add_colliders(&mut world, &robot.urdf, &mut sim, sc.wall_friction);
                let joint = |name: &str| {
                    sim.joint_index(name).ok_or_else(|| world_err(format!("joint {name} is not simulated")))
                };
                // Approach velocity along the heading (the root frame is yawed by psi0).
                let px = joint(loco.planar_joints.first().map_or("", String::as_str))?;
                sim.set_joint_velocity(&mut world, px, speed)
                    .ok_or_else(|| world_err("cannot set the approach velocity".into()))?;
                let arm: Vec<usize> = robot.arm.joints.iter().map(|j| joint(&j.name)).collect::<Result<_, _>>()?;
                let hold: Vec<(usize, f64)> = match &robot.config.hold {
                    Some(h) if !h.rigid => h
                        .joints
                        .iter()
                        .zip(&h.q)
                        .map(|(j, q)| Ok((joint(j)?, *q)))
                        .collect::<Result<_, RolloutError>>()?,
                    _ => Vec::new(),
                };
                let controller = CartesianImpedance {
                    gains: robot.config.gains.clone(),
                    neutral_q: robot.config.arm.neutral_q_rad.clone(),
                };
                Box::new(Hovercraft { world, sim, arm, hold, controller })
            }
            "ballbot" => {
                let dir = heading * Vector3::x();
                let bb = crate::ballbot::BallbotSim::new(robot, 0.0, y0, psi0, [dir.x * speed, dir.y * speed])
                    .map_err(world_err)?;
                let start_ball = bb.state().ball_m;
                let rest_lean = bb.lean_rad();
                Box::new(BallbotRun { bb, start_ball, velocity: dir * speed, heading: psi0, rest_lean })
            }
            other => {
                return Err(RolloutError::Unsupported { robot: robot.config.name.clone(), model: other.to_owned() });
            }
        })
    };
    // The freemotion hand aims at the wall, but the robot must start clear of it: the arm starts
    // in its neutral pose, which can be nearer the wall than the freemotion target, and a phi of
    // 90 degrees can swing the target behind the shoulder. If it does not start clear, the robot
    // starts further away, and a hand that then cannot reach the wall gives a rollout without
    // contact.
    let mut platform = build(y0)?;
    let (body_gap, arm_gap) = start_clearance(platform.as_ref());
    let shift = (WALL_CLEARANCE_M - body_gap).max(WALL_CLEARANCE_M - arm_gap).max(0.0);
    if shift > 0.0 {
        platform = build(y0 + shift)?;
    }
    let wall = add_wall(platform.world_mut(), &Isometry3::identity(), sc.wall_friction);
    let hand_collider = platform
        .sim()
        .collider_of(&robot.config.arm.end_link)
        .ok_or_else(|| world_err(format!("end link {} has no collision shape", robot.config.arm.end_link)))?;
    if !platform.sim().links.contains_key(&loco.body_link) {
        return Err(world_err(format!("body link {} is not simulated", loco.body_link)));
    }

    let mut reflex = Reflex::new(target.clone());
    let mut trace = Vec::new();
    let mut first_contact: Option<f64> = None;
    let (mut impulse, mut contact_steps) = (0.0, 0u64);
    let (mut hand_touching, mut blew_up, mut fell) = (false, false, false);
    let mut step = 0u64;
    let mut prev_target = target.freemotion_m;
    loop {
        let t = step as f64 * DT_S;
        let end = first_contact.map_or(MAX_WAIT_S, |tc| tc + HORIZON_S);
        if t > end + 1e-9 {
            break;
        }
        // Reflex target -> impedance command in the arm's base frame.
        let shoulder_target = reflex.update(t, hand_touching);
        let velocity = (shoulder_target - prev_target) / DT_S;
        prev_target = shoulder_target;
        let command = CartesianCommand {
            position_m: robot.base_from_shoulder.translation.vector + shoulder_target,
            velocity_mps: velocity,
            acceleration_mps2: Vector3::zeros(),
        };
        platform.tick(robot, &command, t, first_contact.is_some()).map_err(world_err)?;
        step += 1;

        // Sensors: wall force, hand contact, CoM, heading.
        let world = platform.world();
        let sim = platform.sim();
        let j = wall_normal_impulse(world, wall);
        let f = j.norm() / DT_S;
        hand_touching =
            world.narrow_phase.contact_pair(hand_collider, wall).is_some_and(|p| p.total_impulse_magnitude() > 0.0);
        if f > 0.0 {
            contact_steps += 1;
            impulse += j.norm();
        }
        // The push starts when the hand touches (the body bumping into the wall is not a push).
        if hand_touching && first_contact.is_none() {
            first_contact = Some(t + DT_S);
        }
        let (mut com, mut mom) = (Vector3::zeros(), Vector3::zeros());
        for h in &sim.bodies {
            if let Some(b) = world.bodies.get(*h).filter(|b| b.mass() > 0.0) {
                com += from_vec(b.center_of_mass()) * b.mass();
                mom += from_vec(b.linvel()) * b.mass();
            }
        }
        com /= robot.total_mass_kg;
        let vel = mom / robot.total_mass_kg;
        if !(com.iter().all(|v| f64::is_finite(*v)) && vel.norm() < 100.0) {
            blew_up = true;
            break;
        }
        if platform.fell() {
            fell = true;
            break;
        }
        let body_pose = sim.link_pose(world, &loco.body_link).unwrap_or_else(Isometry3::identity);
        let arm_base = sim.link_pose(world, &robot.config.arm.base_link).unwrap_or(body_pose);
        let q: Vec<f64> = platform.arm().iter().map(|&i| sim.joint_state(world, i).map_or(0.0, |s| s.0)).collect();
        trace.push(TraceSample {
            t_s: t + DT_S,
            com_m: com,
            velocity_mps: vel,
            heading_rad: yaw_of(&body_pose.rotation),
            wall_force_n: f,
            hand_command_m: (arm_base * nalgebra::Point3::from(command.position_m)).coords,
            hand_m: (arm_base * robot.arm.forward_kinematics(&q)).translation.vector,
            link_poses: link_poses(world, sim, step),
            mode: match reflex.mode {
                ReflexMode::Freemotion => 0,
                ReflexMode::Push { .. } => 1,
                ReflexMode::Recovery { .. } => 2,
            },
        });
    }
    let mut o = outcome(robot, skill, phi_deg, inv_k, s, &trace, first_contact, impulse, contact_steps, blew_up, step);
    if fell {
        o.fell = true;
        o.cost_total = FAILED_ROLLOUT_COST;
    }
    Ok((o, trace))
}

/// Distances from the wall surface (the plane y = 0, room at y > 0) to the nearest collider of
/// the robot that the pushing arm does not move, and to the nearest one it moves, m (negative
/// when inside the wall).
fn start_clearance(platform: &dyn Platform) -> (f64, f64) {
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
            .map(|c| c.compute_aabb().mins.y)
            .fold(f64::INFINITY, f64::min);
        if moved_by_arm(h) { arm = arm.min(gap) } else { body = body.min(gap) }
    }
    (body, arm)
}

/// Peak contact force as the paper's 240 Hz simulator sees it: the largest mean wall force over
/// consecutive 1/240 s windows (a 1 kHz rigid contact shows one-step impact spikes that a
/// 240 Hz step, or a force sensor, averages out).
fn peak_at_cost_rate(trace: &[TraceSample]) -> f64 {
    let n = ((1.0 / COST_RATE_HZ) / DT_S).round().max(1.0) as usize;
    trace.chunks(n).map(|c| c.iter().map(|s| s.wall_force_n).sum::<f64>() / c.len() as f64).fold(0.0, f64::max)
}

#[allow(clippy::too_many_arguments)]
fn outcome(
    robot: &Robot,
    skill: &ConditionSkill,
    phi_deg: f64,
    inv_k: f64,
    scale: f64,
    trace: &[TraceSample],
    first_contact: Option<f64>,
    impulse: f64,
    contact_steps: u64,
    blew_up: bool,
    steps: u64,
) -> RolloutOutcome {
    let mut o = RolloutOutcome {
        impulse_ns: impulse,
        max_force_n: peak_at_cost_rate(trace),
        contact_duration_s: contact_steps as f64 * DT_S,
        contact: first_contact.is_some(),
        blew_up,
        first_contact_s: first_contact,
        steps,
        ..RolloutOutcome::failed(&robot.config.name, skill.condition, phi_deg, inv_k)
    };
    let Some(tc) = first_contact else { return o };
    if blew_up {
        return o;
    }
    // The sample nearest to t (the earlier one on a tie); samples are DT_S apart from DT_S on.
    let at = |t: f64| {
        let k = ((t / DT_S).floor() as i64 - 2).clamp(0, trace.len() as i64) as usize;
        trace[k..(k + 4).min(trace.len())].iter().min_by(|a, b| (a.t_s - t).abs().total_cmp(&(b.t_s - t).abs()))
    };
    let (Some(start), Some(end)) = (at(tc), at(tc + HORIZON_S)) else { return o };
    let d = Vector3::new(skill.targets.displacement_2s_m[0], skill.targets.displacement_2s_m[1], 0.0) * scale.sqrt();
    let goal = start.com_m + d;
    let c_p = ((end.com_m.x - goal.x).powi(2) + (end.com_m.y - goal.y).powi(2)).sqrt();
    let n = (HORIZON_S * COST_RATE_HZ).round() as usize;
    let c_a: f64 = (0..n)
        .filter_map(|k| at(tc + k as f64 / COST_RATE_HZ))
        .map(|s| {
            angle_diff_deg(s.velocity_mps.y.atan2(s.velocity_mps.x).to_degrees(), skill.targets.push_off_angle_deg)
        })
        .sum();
    let c_h = angle_diff_deg(end.heading_rad.to_degrees(), skill.targets.heading_deg);
    o.cost_position = c_p;
    o.cost_angle = c_a;
    o.cost_heading = c_h;
    o.pos_error_m = c_p;
    o.cost_total = COST_WEIGHTS[0] * c_p + COST_WEIGHTS[1] * c_a + COST_WEIGHTS[2] * c_h;
    o
}
