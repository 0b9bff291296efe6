//! Rollout logs as MCAP files that open in Foxglove: the robot (its URDF visuals) and the wall as
//! a `SceneUpdate` on `/scene`, the body frame on `/tf`, the commanded and actual hand path, the
//! CoM path and the contact force as an arrow on `/rollout/hand_paths`, and the project's own
//! JSON channels (schemas from schemars): `/rollout/state` at 240 Hz
//! (CoM, velocity, heading, contact force, hand command and position, reflex mode) and
//! `/rollout/outcome` once at the end. A file may hold several rollouts of one robot one after
//! another, each announced on `/rollout/case`.

use std::path::Path;

use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, Point3,
    Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Vector3 as FgVector3,
};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use pushoff_proto::RolloutOutcome;
use pushoff_proto::channels::{
    RolloutCaseMessage, RolloutStateMessage, SCHEMA_ROLLOUT_CASE, SCHEMA_ROLLOUT_OUTCOME, SCHEMA_ROLLOUT_STATE,
    TOPIC_ROLLOUT_CASE, TOPIC_ROLLOUT_OUTCOME, TOPIC_ROLLOUT_STATE,
};

use crate::costs::{COST_RATE_HZ, TraceSample};
use crate::robot::Robot;
use crate::urdf_model::urdf_pose;
use crate::world::DT_S;

/// A log that cannot be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot write the rollout MCAP: {why}")]
pub struct LogError {
    /// The file.
    pub path: std::path::PathBuf,
    /// The MCAP writer's message.
    pub why: String,
}

fn vec3(v: &Vector3<f64>) -> FgVector3 {
    FgVector3 { x: v.x, y: v.y, z: v.z }
}

fn pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation.quaternion();
    Pose {
        position: Some(vec3(&p.translation.vector)),
        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn nanos(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// The robot's visual shapes at the given link poses (link-name order), plus the wall.
fn scene(robot: &Robot, poses: &[Isometry3<f64>], t_s: f64) -> SceneUpdate {
    let mut names: Vec<&urdf_rs::Link> = robot.urdf.links.iter().collect();
    names.sort_by(|a, b| a.name.cmp(&b.name));
    let mut robot_entity = SceneEntity {
        frame_id: "world".into(),
        id: robot.config.name.clone(),
        timestamp: foxglove::messages::Timestamp::new_checked(t_s.floor() as u32, ((t_s.fract()) * 1e9) as u32),
        ..Default::default()
    };
    for (link, link_pose) in names.iter().zip(poses) {
        for v in &link.visual {
            let p = pose(&(link_pose * urdf_pose(&v.origin)));
            let c = color(0.55, 0.6, 0.7, 1.0);
            match &v.geometry {
                urdf_rs::Geometry::Sphere { radius } => robot_entity.spheres.push(SpherePrimitive {
                    pose: Some(p),
                    size: Some(FgVector3 { x: 2.0 * radius, y: 2.0 * radius, z: 2.0 * radius }),
                    color: c,
                }),
                urdf_rs::Geometry::Cylinder { radius, length } => robot_entity.cylinders.push(CylinderPrimitive {
                    pose: Some(p),
                    size: Some(FgVector3 { x: 2.0 * radius, y: 2.0 * radius, z: *length }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: c,
                }),
                urdf_rs::Geometry::Box { size } => robot_entity.cubes.push(CubePrimitive {
                    pose: Some(p),
                    size: Some(FgVector3 { x: size[0], y: size[1], z: size[2] }),
                    color: c,
                }),
                _ => {}
            }
        }
    }
    let wall = SceneEntity {
        frame_id: "world".into(),
        id: "wall".into(),
        cubes: vec![CubePrimitive {
            pose: Some(pose(&Isometry3::translation(0.0, -0.05, 1.0))),
            size: Some(FgVector3 { x: 20.0, y: 0.1, z: 2.0 }),
            color: color(0.8, 0.75, 0.65, 0.8),
        }],
        ..Default::default()
    };
    SceneUpdate { deletions: Vec::new(), entities: vec![robot_entity, wall] }
}

fn path_line(points: impl Iterator<Item = Vector3<f64>>, c: Option<Color>) -> LinePrimitive {
    LinePrimitive {
        r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
        pose: Some(pose(&Isometry3::identity())),
        thickness: 2.0,
        scale_invariant: true,
        points: points.map(|p| Point3 { x: p.x, y: p.y, z: p.z }).collect(),
        color: c,
        ..Default::default()
    }
}

/// A JSON channel of `T` on `topic` whose schema is named `schema_name` (a stable protocol name
/// such as `pushoff.RolloutState`, not the Rust path foxglove would give it).
pub(crate) fn named<T: foxglove::Encode>(
    ctx: &std::sync::Arc<foxglove::Context>,
    topic: &str,
    schema_name: &str,
) -> foxglove::Channel<T> {
    let schema = T::get_schema().map(|mut s| {
        s.name = schema_name.to_owned();
        s
    });
    ctx.channel_builder(topic).schema(schema).build::<T>()
}

/// Pause between two rollouts in a file of several, s.
pub const CASE_GAP_S: f64 = 1.0;

/// Writes a rollout (its trace and outcome) to an MCAP file at `path`.
pub fn write_rollout_mcap(
    path: &Path,
    robot: &Robot,
    outcome: &RolloutOutcome,
    trace: &[TraceSample],
) -> Result<(), LogError> {
    write_rollouts_mcap(path, robot, &[(outcome.condition.to_string(), outcome, trace)])
}

/// Logs `msg` on `ch` at `t` (ns), or now when `t` is `None` (the live view).
fn log_at<T: foxglove::Encode>(ch: &foxglove::Channel<T>, msg: &T, t: Option<u64>) {
    match t {
        Some(t) => ch.log_with_time(msg, t),
        None => ch.log(msg),
    }
}

/// The channels of a rollout log on one foxglove context (an MCAP file's, or the live view's
/// WebSocket server's): `/scene` (the robot and the wall), `/tf` (the body frame),
/// `/rollout/hand_paths` (commanded and actual hand path, CoM path, contact force as an arrow),
/// `/rollout/state` (240 Hz), `/rollout/case` and `/rollout/outcome`.
pub(crate) struct RolloutChannels {
    scene: foxglove::Channel<SceneUpdate>,
    tf: foxglove::Channel<FrameTransforms>,
    state: foxglove::Channel<RolloutStateMessage>,
    outcome: foxglove::Channel<RolloutOutcome>,
    case: foxglove::Channel<RolloutCaseMessage>,
    paths: foxglove::Channel<SceneUpdate>,
    every: usize,
}

impl std::fmt::Debug for RolloutChannels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RolloutChannels").finish_non_exhaustive()
    }
}

impl RolloutChannels {
    pub(crate) fn new(ctx: &std::sync::Arc<foxglove::Context>) -> RolloutChannels {
        RolloutChannels {
            scene: ctx.channel_builder("/scene").build::<SceneUpdate>(),
            tf: ctx.channel_builder("/tf").build::<FrameTransforms>(),
            state: named::<RolloutStateMessage>(ctx, TOPIC_ROLLOUT_STATE, SCHEMA_ROLLOUT_STATE),
            outcome: named::<RolloutOutcome>(ctx, TOPIC_ROLLOUT_OUTCOME, SCHEMA_ROLLOUT_OUTCOME),
            case: named::<RolloutCaseMessage>(ctx, TOPIC_ROLLOUT_CASE, SCHEMA_ROLLOUT_CASE),
            paths: ctx.channel_builder("/rollout/hand_paths").build::<SceneUpdate>(),
            every: ((1.0 / COST_RATE_HZ) / DT_S).round().max(1.0) as usize,
        }
    }

    /// Announces a rollout.
    pub(crate) fn case(&self, case: &RolloutCaseMessage, t: Option<u64>) {
        log_at(&self.case, case, t);
    }

    /// A rollout's outcome.
    pub(crate) fn outcome(&self, outcome: &RolloutOutcome, t: Option<u64>) {
        log_at(&self.outcome, outcome, t);
    }

    /// What sample `i` of `trace` shows: the state at 240 Hz, and where the sample holds link poses
    /// the scene, the body frame and the paths so far.
    pub(crate) fn sample(&self, robot: &Robot, trace: &[TraceSample], i: usize, t: Option<u64>) {
        let Some(s) = trace.get(i) else { return };
        if i.is_multiple_of(self.every) {
            let msg = RolloutStateMessage {
                t_s: s.t_s,
                com_m: [s.com_m.x, s.com_m.y, s.com_m.z],
                velocity_mps: [s.velocity_mps.x, s.velocity_mps.y, s.velocity_mps.z],
                heading_deg: s.heading_rad.to_degrees(),
                wall_force_n: s.wall_force_n,
                hand_command_m: [s.hand_command_m.x, s.hand_command_m.y, s.hand_command_m.z],
                hand_m: [s.hand_m.x, s.hand_m.y, s.hand_m.z],
                mode: s.mode,
                other_wall_link: s.other_wall_link.clone(),
            };
            log_at(&self.state, &msg, t);
        }
        if s.link_poses.is_empty() {
            return;
        }
        let stamp_s = t.map_or(s.t_s, |ns| ns as f64 * 1e-9);
        log_at(&self.scene, &scene(robot, &s.link_poses, stamp_s), t);
        // The poses are in link-name order: the body's index is how many names sort before it.
        let body = &robot.config.locomotion.body_link;
        let body_index = robot
            .urdf
            .links
            .iter()
            .any(|l| &l.name == body)
            .then(|| robot.urdf.links.iter().filter(|l| &l.name < body).count());
        if let Some(p) = body_index.and_then(|k| s.link_poses.get(k)) {
            let q = p.rotation.quaternion();
            let tf = FrameTransform {
                parent_frame_id: "world".into(),
                child_frame_id: "body".into(),
                translation: Some(vec3(&p.translation.vector)),
                rotation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
                ..Default::default()
            };
            log_at(&self.tf, &FrameTransforms { transforms: vec![tf] }, t);
        }
        let lines = vec![
            path_line(trace[..=i].iter().step_by(10).map(|x| x.hand_command_m), color(0.1, 0.4, 1.0, 1.0)),
            path_line(trace[..=i].iter().step_by(10).map(|x| x.hand_m), color(1.0, 0.2, 0.1, 1.0)),
            path_line(trace[..=i].iter().step_by(10).map(|x| x.com_m), color(0.1, 0.7, 0.2, 1.0)),
        ];
        // The wall's push on the hand, along the wall normal (+y, into the room); the arrow's
        // length grows with the square root of the force in body weights, half a reach at one.
        let mut arrows = Vec::new();
        if s.wall_force_n > 0.0 {
            let weight_n = robot.total_mass_kg * crate::world::GRAVITY_MPS2;
            let length = 0.5 * robot.reach_m * (s.wall_force_n / weight_n).sqrt();
            let up = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
            arrows.push(ArrowPrimitive {
                pose: Some(pose(&Isometry3::from_parts(s.hand_m.into(), up))),
                shaft_length: 0.8 * length,
                shaft_diameter: 0.05 * robot.reach_m,
                head_length: 0.2 * length,
                head_diameter: 0.12 * robot.reach_m,
                color: color(1.0, 0.55, 0.0, 1.0),
            });
        }
        let paths =
            SceneEntity { frame_id: "world".into(), id: "hand_paths".into(), lines, arrows, ..Default::default() };
        log_at(&self.paths, &SceneUpdate { deletions: Vec::new(), entities: vec![paths] }, t);
    }
}

/// Writes several rollouts of one robot to one MCAP file at `path`, one after another on the same
/// channels (each case starts [`CASE_GAP_S`] after the previous one ended), each announced on
/// `/rollout/case` with its label and outcome.
pub fn write_rollouts_mcap(
    path: &Path,
    robot: &Robot,
    cases: &[(String, &RolloutOutcome, &[TraceSample])],
) -> Result<(), LogError> {
    let err = |why: String| LogError { path: path.to_owned(), why };
    // A context of its own, so that rollouts in parallel never share channels.
    let ctx = foxglove::Context::new();
    // An existing log of the same name is replaced, like every other output file.
    if path.is_file() {
        std::fs::remove_file(path).map_err(|e| err(e.to_string()))?;
    }
    let writer = ctx.mcap_writer().create_new_buffered_file(path).map_err(|e| err(e.to_string()))?;
    let channels = RolloutChannels::new(&ctx);
    let mut offset = 0.0;
    for (index, (label, outcome, trace)) in cases.iter().enumerate() {
        let case = RolloutCaseMessage { index, case: label.clone(), start_s: offset, outcome: (*outcome).clone() };
        channels.case(&case, Some(nanos(offset)));
        for (i, s) in trace.iter().enumerate() {
            channels.sample(robot, trace, i, Some(nanos(offset + s.t_s)));
        }
        let end = offset + trace.last().map_or(0.0, |l| l.t_s);
        channels.outcome(outcome, Some(nanos(end)));
        offset = end + CASE_GAP_S;
    }
    writer.close().map_err(|e| err(e.to_string()))?;
    Ok(())
}
