//! One rollout of a condition (`DESIGN.md` sections 5 and 6): the robot approaches the wall at
//! the condition's entry angle, the reflex controller ([`crate::Reflex`]) over the Cartesian
//! impedance controller pushes on first hand contact, and the run ends 2 s after it; the trace
//! is scored by [`crate::costs`].

use std::sync::{Mutex, PoisonError};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use pushoff_proto::{ConditionSkill, PHI_MAX_DEG, RolloutOutcome, TIME_EXPONENT_MAX};
use pushoff_skill::retarget::{self, RetargetedSkill};
use rapier3d_f64::prelude::*;

use crate::control::CartesianCommand;
use crate::costs::{self, CostSample, CostTargets, RolloutRecord, SCENE_EVERY_STEPS, TraceSample, outcome};
use crate::multibody::SimRobot;
use crate::platform::{Platform, Start, build, start_clearance};
use crate::reflex::Reflex;
use crate::robot::Robot;
use crate::robot_config::LocomotionModel;
use crate::world::{DT_S, SimError, add_wall, from_vec, wall_impulse_by_contact};

/// Longest wait for a first contact, s.
pub const MAX_WAIT_S: f64 = 3.0;
/// The freemotion hand is aimed this fraction of the robot's reach beyond the wall surface, so
/// that a 0-degree entry (moving parallel to the wall) touches it.
pub const CONTACT_MARGIN: f64 = 0.1;
/// Smallest distance between the wall and any part of the robot other than the pushing arm at
/// the start of a rollout, m.
pub const WALL_CLEARANCE_M: f64 = 0.02;

/// Why a rollout cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RolloutError {
    /// A parameter outside the robot's bounds.
    #[error("{field} = {value} must be in [{min}, {max}] for {robot}")]
    Theta {
        /// Robot name.
        robot: String,
        /// `phi_deg`, `inv_k` or `time_exponent`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// The simulation could not be built or driven.
    #[error("robot {robot}: {cause}")]
    Sim {
        /// Robot name.
        robot: String,
        /// What failed.
        cause: SimError,
    },
}

/// World poses of every link of `sim`, in link-name order, every [`SCENE_EVERY_STEPS`].
fn link_poses(world: &PhysicsWorld, sim: &SimRobot, step: u64) -> Vec<Isometry3<f64>> {
    if !step.is_multiple_of(SCENE_EVERY_STEPS) {
        return Vec::new();
    }
    sim.links.keys().filter_map(|l| sim.link_pose(world, l)).collect()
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

fn check_params(
    robot: &Robot,
    &SkillParams { phi_deg, inv_k, time_exponent }: &SkillParams,
) -> Result<(), RolloutError> {
    let name = &robot.config.name;
    let bad = |field, value, min, max| RolloutError::Theta { robot: name.clone(), field, value, min, max };
    if !(phi_deg.is_finite() && (-PHI_MAX_DEG..=PHI_MAX_DEG).contains(&phi_deg)) {
        return Err(bad("phi_deg", phi_deg, -PHI_MAX_DEG, PHI_MAX_DEG));
    }
    let inv_k_max = robot.config.skill.inv_k_max;
    if !(inv_k.is_finite() && (0.0..=inv_k_max).contains(&inv_k)) {
        return Err(bad("inv_k", inv_k, 0.0, inv_k_max));
    }
    if let Some(e) = time_exponent
        && !(e.is_finite() && (0.0..=TIME_EXPONENT_MAX).contains(&e))
    {
        return Err(bad("time_exponent", e, 0.0, TIME_EXPONENT_MAX));
    }
    Ok(())
}

/// The platform at the start of the scenario: heading along the entry angle, moving at the
/// approach speed, placed so that its freemotion hand reaches the wall about 0.5 s after the
/// start (at once, for a 0-degree entry, aimed [`CONTACT_MARGIN`] x reach into the wall so that
/// it touches). The robot must start clear of the wall: the arm starts in its URDF zero pose (a
/// hovercraft) or its rest pose (a Ballbot), which can be nearer the wall than the freemotion
/// target; if it does not start clear, it starts further away, and a hand that then cannot reach
/// the wall gives a rollout without contact.
fn place(robot: &Robot, skill: &ConditionSkill, target: &RetargetedSkill) -> Result<Box<dyn Platform>, SimError> {
    let summary = robot.summary();
    let speed = retarget::approach_speed_mps(&summary, skill);
    let a_in = skill.condition.entry_deg.to_radians();
    let heading = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -a_in);
    let hand_in_body = robot.base_from_shoulder.translation.vector + target.freemotion_m;
    let hand_normal = (heading * hand_in_body).y;
    let y0 = hand_radius(robot) - hand_normal + speed * a_in.sin() * 0.5 - CONTACT_MARGIN * robot.reach_m;
    let start = Start { y_m: y0, heading_rad: -a_in, speed_mps: speed };
    let platform = build(robot, &start)?;
    let (body_gap, arm_gap) = start_clearance(platform.as_ref());
    let shift = (WALL_CLEARANCE_M - body_gap).max(WALL_CLEARANCE_M - arm_gap).max(0.0);
    if shift > 0.0 { build(robot, &Start { y_m: y0 + shift, ..start }) } else { Ok(platform) }
}

/// The least e_p any push can reach in `skill`'s scenario, m, for a robot moved only by its wall
/// contacts (a [`LocomotionModel::Hovercraft`]: frictionless floor, no propulsion): the distance
/// from the target to the positions the wall's friction cone allows
/// ([`costs::wall_only_position_bound_m`], with the approach velocity and the robot's
/// `scenario.wall_friction`). `None` for a robot that also pushes on the floor (a Ballbot's ball
/// drive can brake and steer it).
pub fn position_error_bound_m(robot: &Robot, skill: &ConditionSkill) -> Option<f64> {
    if robot.config.locomotion.model != LocomotionModel::Hovercraft {
        return None;
    }
    let summary = robot.summary();
    let velocity = retarget::approach_velocity_mps(&summary, skill);
    let d = retarget::target_displacement_m(&summary, skill);
    Some(costs::wall_only_position_bound_m(velocity, d, robot.config.scenario.wall_friction))
}

/// What the sensors read after a step.
struct Reading {
    /// Hand-wall impulse of the step (both hands, when a second arm follows the reflex).
    wall_impulse_n_s: f64,
    /// The second hand's part of it.
    second_hand_impulse_n_s: f64,
    /// The other contacts' impulse of the step.
    other_impulse_n_s: f64,
    /// The link of the other contact with the largest impulse, if any.
    other_link: Option<String>,
    hand_touching: bool,
    com_m: Vector3<f64>,
    velocity_mps: Vector3<f64>,
}

/// Wall impulse of the last step, hand contact (of any of the `hands`), and the robot's CoM and
/// its velocity; the other contact's link by name only when `name_link`.
fn read(
    platform: &dyn Platform,
    robot: &Robot,
    wall: ColliderHandle,
    hands: &[ColliderHandle],
    name_link: bool,
) -> Reading {
    let world = platform.world();
    let sim = platform.sim();
    let contacts = wall_impulse_by_contact(world, wall, hands);
    let touching =
        |h: ColliderHandle| world.narrow_phase.contact_pair(h, wall).is_some_and(|p| p.total_impulse_magnitude() > 0.0);
    let hand_touching = hands.iter().any(|h| touching(*h));
    let second_hand_impulse_n_s = hands
        .get(1)
        .and_then(|h| world.narrow_phase.contact_pair(*h, wall))
        .map_or(0.0, ContactPair::total_impulse_magnitude);
    let (mut com, mut mom) = (Vector3::zeros(), Vector3::zeros());
    for h in &sim.bodies {
        if let Some(b) = world.bodies.get(*h).filter(|b| b.mass() > 0.0) {
            com += from_vec(b.center_of_mass()) * b.mass();
            mom += from_vec(b.linvel()) * b.mass();
        }
    }
    Reading {
        wall_impulse_n_s: contacts.on_hand.norm(),
        second_hand_impulse_n_s,
        other_impulse_n_s: contacts.others.norm(),
        other_link: contacts.strongest_other.filter(|_| name_link).and_then(|c| sim.link_of(c)).map(str::to_owned),
        hand_touching,
        com_m: com / robot.total_mass_kg,
        velocity_mps: mom / robot.total_mass_kg,
    }
}

/// The skill parameters of one rollout: theta = (phi, 1/k), and the push's time exponent when
/// it is tuned too (`None`: the robot's `[skill] time_exponent`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkillParams {
    /// phi, degrees.
    pub phi_deg: f64,
    /// 1/k, m/N.
    pub inv_k: f64,
    /// The push lasts the human mean times `s^time_exponent`; `None` for the robot's own.
    pub time_exponent: Option<f64>,
}

impl SkillParams {
    /// theta = (`phi_deg`, `inv_k`) with the robot's time exponent.
    pub fn theta(phi_deg: f64, inv_k: f64) -> SkillParams {
        SkillParams { phi_deg, inv_k, time_exponent: None }
    }
}

/// What watches a rollout as it runs: called with every step's sample, in order; it sees the
/// rollout, it cannot change it.
pub type RolloutObserver<'a> = &'a mut dyn FnMut(&TraceSample);

/// What [`evaluate`] is asked besides the case.
#[derive(Default)]
#[allow(missing_debug_implementations)] // an observer is a closure
pub struct EvaluateOptions<'a> {
    /// Sees every step (a live view, a recorder); the trace is built only when one is given.
    pub observer: Option<RolloutObserver<'a>>,
    /// The approaches of cases run before, to resume from (without an observer): the same
    /// outcome, 12-15 % fewer steps.
    pub approaches: Option<&'a Approaches>,
}

/// The one evaluation of a skill on a robot that campaigns, agents and reports use: the outcome
/// of a rollout of `skill` on `robot` with `params` ([`rollout`] without the trace), and a
/// rollout that cannot run (theta out of bounds, a simulation that cannot be built) a failed
/// outcome (blown up, [`pushoff_proto::FAILED_ROLLOUT_COST`]) with a warning naming why. The
/// outcome's `time_exponent` is the one given (none for the robot's own).
pub fn evaluate(
    robot: &Robot,
    skill: &ConditionSkill,
    params: SkillParams,
    options: EvaluateOptions<'_>,
) -> RolloutOutcome {
    match run(robot, skill, params, options.observer, options.approaches) {
        Ok(o) => o,
        Err(e) => {
            let (phi, inv_k) = (params.phi_deg, params.inv_k);
            tracing::warn!(robot = %robot.config.name, condition = %skill.condition, phi, inv_k, "rollout failed: {e}");
            RolloutOutcome {
                blew_up: true,
                time_exponent: params.time_exponent,
                ..RolloutOutcome::failed(&robot.config.name, skill.condition, phi, inv_k)
            }
        }
    }
}

/// Runs `skill` on `robot` with theta = (`phi_deg`, `inv_k`): the robot approaches the wall at
/// the condition's entry angle, the reflex controller pushes on first contact, and the run ends
/// 2 s after it. Returns the outcome and the trace (every step); [`evaluate`] is the same
/// rollout without the trace.
pub fn rollout(
    robot: &Robot,
    skill: &ConditionSkill,
    phi_deg: f64,
    inv_k: f64,
) -> Result<(RolloutOutcome, Vec<TraceSample>), RolloutError> {
    rollout_with(robot, skill, SkillParams::theta(phi_deg, inv_k))
}

/// [`rollout`] with the skill parameters `params` (a time exponent of its own).
pub fn rollout_with(
    robot: &Robot,
    skill: &ConditionSkill,
    params: SkillParams,
) -> Result<(RolloutOutcome, Vec<TraceSample>), RolloutError> {
    let mut trace = Vec::new();
    let mut keep = |s: &TraceSample| trace.push(s.clone());
    let outcome = run(robot, skill, params, Some(&mut keep), None)?;
    Ok((outcome, trace))
}

/// [`rollout`]'s outcome without its trace (or its error, where [`evaluate`] gives a failed
/// outcome).
pub fn rollout_outcome(
    robot: &Robot,
    skill: &ConditionSkill,
    params: SkillParams,
) -> Result<RolloutOutcome, RolloutError> {
    run(robot, skill, params, None, None)
}

/// A rollout under way: the platform beside the wall, and what the costs need of the steps so
/// far.
struct Rollout {
    platform: Box<dyn Platform>,
    wall: ColliderHandle,
    hands: Vec<ColliderHandle>,
    record: RolloutRecord,
    samples: Vec<CostSample>,
    /// Whether a hand touched the wall in the last step.
    hand_touching: bool,
    /// Whether the run has ended (its time is up, it blew up or fell).
    ended: bool,
}

impl Clone for Rollout {
    fn clone(&self) -> Rollout {
        Rollout {
            platform: self.platform.boxed_clone(),
            wall: self.wall,
            hands: self.hands.clone(),
            record: self.record.clone(),
            samples: self.samples.clone(),
            hand_touching: self.hand_touching,
            ended: self.ended,
        }
    }
}

impl Rollout {
    /// The robot placed for `skill` ([`place`]) beside the wall, before its first step.
    fn start(robot: &Robot, skill: &ConditionSkill, target: &RetargetedSkill) -> Result<Rollout, SimError> {
        let mut platform = place(robot, skill, target)?;
        let wall = add_wall(platform.world_mut(), &Isometry3::identity(), robot.config.scenario.wall_friction);
        let end_link = &robot.config.arm.end_link;
        let hand_collider = platform.sim().collider_of(end_link).ok_or_else(|| SimError::NoCollisionShape {
            link: end_link.clone(),
            shape: "any",
            role: "the pushing hand",
        })?;
        let mut hands = vec![hand_collider];
        if let Some(arm) = &robot.second_arm {
            hands.push(platform.sim().collider_of(&arm.end_link).ok_or_else(|| SimError::NoCollisionShape {
                link: arm.end_link.clone(),
                shape: "any",
                role: "the second hand",
            })?);
        }
        let record = RolloutRecord {
            robot: robot.config.name.clone(),
            condition: skill.condition,
            phi_deg: target.phi_deg,
            inv_k: target.inv_k,
            first_contact_s: None,
            impulse_n_s: 0.0,
            other_impulse_n_s: 0.0,
            contact_steps: 0,
            blew_up: false,
            fell: false,
            steps: 0,
        };
        let samples = Vec::with_capacity(SAMPLES_MAX);
        Ok(Rollout { platform, wall, hands, record, samples, hand_touching: false, ended: false })
    }

    /// Steps the rollout until it ends, or with `approach_only` until the end of the step in
    /// which a hand first touches the wall: up to there nothing depends on theta (the reflex
    /// controller holds the hand at the freemotion pose, which phi does not rotate and 1/k does
    /// not move, and the platform tracks its approach), so [`Approaches`] keeps that state and
    /// resumes every theta of the case from it.
    fn advance(
        &mut self,
        robot: &Robot,
        reflex: &mut Reflex,
        approach_only: bool,
        observe: &mut Option<RolloutObserver<'_>>,
    ) -> Result<(), SimError> {
        let body_link = &robot.config.locomotion.body_link;
        let record = &mut self.record;
        while !self.ended {
            if approach_only && record.first_contact_s.is_some() {
                return Ok(());
            }
            let t = record.steps as f64 * DT_S;
            let end = record.first_contact_s.map_or(MAX_WAIT_S, |tc| tc + crate::costs::HORIZON_S);
            if t > end + 1e-9 {
                self.ended = true;
                break;
            }
            // Reflex target -> impedance command in the arm's base frame.
            let shoulder_target = reflex.update(t, self.hand_touching);
            let command = CartesianCommand {
                position_m: robot.base_from_shoulder.translation.vector + shoulder_target.position_m,
                velocity_mps: shoulder_target.velocity_mps,
                acceleration_mps2: shoulder_target.acceleration_mps2,
                force_n: shoulder_target.force_n,
            };
            let second = robot.second_arm.as_ref().map(|a| a.follow(&command, reflex.engagement(t)));
            self.platform.tick(robot, &command, second.as_ref(), t, record.first_contact_s.is_some())?;
            record.steps += 1;
            let r = read(self.platform.as_ref(), robot, self.wall, &self.hands, observe.is_some());
            self.hand_touching = r.hand_touching;
            if r.wall_impulse_n_s > 0.0 {
                record.contact_steps += 1;
                record.impulse_n_s += r.wall_impulse_n_s;
            }
            record.other_impulse_n_s += r.other_impulse_n_s;
            // The push starts when a hand touches (the body bumping into the wall is not a push).
            if self.hand_touching && record.first_contact_s.is_none() {
                record.first_contact_s = Some(t + DT_S);
            }
            if !(r.com_m.iter().all(|v| f64::is_finite(*v)) && r.velocity_mps.norm() < 100.0) {
                record.blew_up = true;
                self.ended = true;
                break;
            }
            if self.platform.fell() {
                record.fell = true;
                self.ended = true;
                break;
            }
            let (world, sim) = (self.platform.world(), self.platform.sim());
            let body_pose = sim.link_pose(world, body_link).unwrap_or_else(Isometry3::identity);
            let sample = CostSample {
                t_s: t + DT_S,
                com_m: r.com_m,
                velocity_mps: r.velocity_mps,
                heading_rad: yaw_of(&body_pose.rotation),
                wall_force_n: r.wall_impulse_n_s / DT_S,
            };
            self.samples.push(sample);
            if let Some(f) = observe.as_mut() {
                let arm_base = sim.link_pose(world, &robot.config.arm.base_link).unwrap_or(body_pose);
                let q: Vec<f64> =
                    self.platform.arm().iter().map(|&i| sim.joint_state(world, i).map_or(0.0, |s| s.0)).collect();
                f(&TraceSample {
                    t_s: sample.t_s,
                    com_m: sample.com_m,
                    velocity_mps: sample.velocity_mps,
                    heading_rad: sample.heading_rad,
                    wall_force_n: sample.wall_force_n,
                    second_hand_force_n: r.second_hand_impulse_n_s / DT_S,
                    hand_command_m: (arm_base * nalgebra::Point3::from(command.position_m)).coords,
                    target_in_shoulder: shoulder_target,
                    hand_m: (arm_base * robot.arm.forward_kinematics(&q)).translation.vector,
                    arm_q_rad: q,
                    link_poses: link_poses(world, sim, record.steps),
                    mode: reflex.mode.name(),
                    other_wall_link: r.other_link,
                });
            }
        }
        Ok(())
    }
}

/// Most cost samples a rollout takes (one a step).
const SAMPLES_MAX: usize = ((MAX_WAIT_S + crate::costs::HORIZON_S) / DT_S) as usize + 2;

/// Most approaches an [`Approaches`] keeps (the oldest goes first): a run's 36 cases, and room
/// for a second library or robot.
pub const MAX_APPROACHES: usize = 96;

/// The approaches of the cases an evaluator has run, each kept where it ends (the end of the
/// step in which a hand first touches the wall, or the end of a rollout that never got there),
/// so that every further theta of the case resumes from a copy of it instead of simulating the
/// approach again: the same outcome to the last bit (a test runs both ways), 12-15 % fewer steps
/// per rollout on the shipped robots. A case is the robot's files and the skill, compared whole;
/// at most [`MAX_APPROACHES`] are kept. Shared by threads.
#[derive(Default)]
pub struct Approaches {
    kept: Mutex<Vec<KeptApproach>>,
}

struct KeptApproach {
    robot_toml: String,
    robot_urdf: String,
    skill: ConditionSkill,
    state: Rollout,
}

impl std::fmt::Debug for Approaches {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Approaches").field("kept", &self.len()).finish()
    }
}

impl Approaches {
    /// No approaches kept yet.
    pub fn new() -> Approaches {
        Approaches::default()
    }

    /// How many approaches are kept.
    pub fn len(&self) -> usize {
        self.kept.lock().unwrap_or_else(PoisonError::into_inner).len()
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A copy of the approach of `skill` on `robot`, run and kept first if it is not kept yet
    /// (`target` is any theta's: the approach does not depend on it).
    fn resume(&self, robot: &Robot, skill: &ConditionSkill, target: &RetargetedSkill) -> Result<Rollout, SimError> {
        let same =
            |k: &KeptApproach| k.skill == *skill && k.robot_toml == robot.toml_text && k.robot_urdf == robot.urdf_text;
        let resumed = |k: &KeptApproach| {
            let mut state = k.state.clone();
            state.samples.reserve(SAMPLES_MAX - state.samples.len());
            state
        };
        if let Some(k) = self.kept.lock().unwrap_or_else(PoisonError::into_inner).iter().find(|k| same(k)) {
            return Ok(resumed(k));
        }
        // Run outside the lock: another thread may run the same approach meanwhile (the same
        // state); the first to finish keeps it.
        let mut state = Rollout::start(robot, skill, target)?;
        state.advance(robot, &mut Reflex::new(target.clone()), true, &mut None)?;
        let mut kept = self.kept.lock().unwrap_or_else(PoisonError::into_inner);
        if !kept.iter().any(same) {
            if kept.len() >= MAX_APPROACHES {
                kept.remove(0);
            }
            let mut keep = state.clone();
            keep.samples.shrink_to_fit();
            kept.push(KeptApproach {
                robot_toml: robot.toml_text.clone(),
                robot_urdf: robot.urdf_text.clone(),
                skill: skill.clone(),
                state: keep,
            });
        }
        Ok(state)
    }
}

/// [`rollout_outcome`] resumed from the case's approach in `approaches`.
pub(crate) fn rollout_outcome_resumed(
    robot: &Robot,
    skill: &ConditionSkill,
    params: SkillParams,
    approaches: &Approaches,
) -> Result<RolloutOutcome, RolloutError> {
    run(robot, skill, params, None, Some(approaches))
}

/// The rollout itself: every step's cost sample is kept, a whole trace sample is built only for
/// an observer; with `approaches` (and no observer, which must see every step) it resumes from
/// the case's approach.
fn run(
    robot: &Robot,
    skill: &ConditionSkill,
    params: SkillParams,
    mut observe: Option<RolloutObserver<'_>>,
    approaches: Option<&Approaches>,
) -> Result<RolloutOutcome, RolloutError> {
    check_params(robot, &params)?;
    let SkillParams { phi_deg, inv_k, time_exponent } = params;
    let sim_err = |cause| RolloutError::Sim { robot: robot.config.name.clone(), cause };
    let mut summary = robot.summary();
    if let Some(e) = time_exponent {
        summary.time_exponent = e;
    }
    let target = RetargetedSkill::new(&summary, skill, phi_deg, inv_k);
    let mut rollout = match approaches {
        Some(a) if observe.is_none() => a.resume(robot, skill, &target).map_err(sim_err)?,
        _ => Rollout::start(robot, skill, &target).map_err(sim_err)?,
    };
    (rollout.record.phi_deg, rollout.record.inv_k) = (phi_deg, inv_k);
    rollout.advance(robot, &mut Reflex::new(target), false, &mut observe).map_err(sim_err)?;
    let targets = CostTargets {
        displacement_m: retarget::target_displacement_m(&summary, skill),
        push_off_angle_deg: skill.targets.push_off_angle_deg,
        heading_deg: skill.targets.heading_deg,
    };
    Ok(RolloutOutcome { time_exponent, ..outcome(&rollout.record, &rollout.samples, &targets) })
}
