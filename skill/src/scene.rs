//! A recording as a 3D scene for Foxglove (`/scene`, `foxglove.SceneUpdate`): the person's 19
//! joint centres and 14 bones as a skeleton, the body CoM of the cylinder mass model, the wall,
//! and the wall force as an arrow at the pushing hand, in the world (lab) frame.

use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, Timestamp, Vector3 as FgVector3,
};
use nalgebra::{UnitQuaternion, Vector3};

use crate::body::{BONES, ComMode, Joint, MassModel};
use crate::recording::Recording;

/// Topic of a recording's scene.
pub const TOPIC_SCENE: &str = "/scene";
/// Scene frames per second of a recording (every mocap frame up to this rate).
pub const SCENE_RATE_HZ: f64 = 30.0;
/// Arrow length per newton of wall force, m/N (500 N draws a 1 m arrow).
pub const FORCE_ARROW_M_PER_N: f64 = 1.0 / 500.0;
/// Forces below this are not drawn, N.
pub const FORCE_ARROW_MIN_N: f64 = 5.0;

fn point(p: [f64; 3]) -> Point3 {
    Point3 { x: p[0], y: p[1], z: p[2] }
}

fn at(p: [f64; 3], q: UnitQuaternion<f64>) -> Option<Pose> {
    let q = q.quaternion();
    Some(Pose {
        position: Some(FgVector3 { x: p[0], y: p[1], z: p[2] }),
        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn stamp(t_s: f64) -> Option<Timestamp> {
    let t = t_s.max(0.0);
    Timestamp::new_checked(t.floor() as u32, (t.fract() * 1e9) as u32)
}

fn ball(p: [f64; 3], d: f64, c: Option<Color>) -> SpherePrimitive {
    SpherePrimitive { pose: at(p, UnitQuaternion::identity()), size: Some(FgVector3 { x: d, y: d, z: d }), color: c }
}

/// The scene of `rec`, one [`SceneUpdate`] per frame at up to [`SCENE_RATE_HZ`], with the time
/// of each (s, the recording's clock). Empty when a joint of [`Joint::ALL`] is missing.
pub fn recording_scene(rec: &Recording) -> Vec<(f64, SceneUpdate)> {
    let Ok(cols) = rec.joint_columns() else { return Vec::new() };
    let model = MassModel::new(&rec.subject, ComMode::CylinderCentre);
    let world_from_wall = rec.world_from_wall;
    let w = world_from_wall.rotation_wxyz;
    let wall_rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w[0], w[1], w[2], w[3]));
    let hand = Joint::RHand.index();
    // The wall drawn along the stretch the hand touches: centred on the hand's mean x in W.
    let hand_x_in_wall = rec
        .joints_m
        .iter()
        .filter_map(|row| row.get(cols[hand]))
        .map(|p| world_from_wall.inverse_apply(*p)[0])
        .sum::<f64>()
        / rec.joints_m.len().max(1) as f64;
    let wall_centre = world_from_wall.apply([hand_x_in_wall, -0.05, 1.0]);
    let every = (rec.mocap_rate_hz / SCENE_RATE_HZ).round().max(1.0) as usize;
    let mut out = Vec::new();
    for (i, row) in rec.joints_m.iter().enumerate().step_by(every) {
        let t_s = rec.mocap_time_s(i);
        let joints: Vec<[f64; 3]> = cols.iter().map(|&c| row[c]).collect();
        let com = model.com(&joints);
        let mut person =
            SceneEntity { timestamp: stamp(t_s), frame_id: "world".into(), id: "person".into(), ..Default::default() };
        person.spheres = joints.iter().map(|p| ball(*p, 0.04, color(0.2, 0.5, 0.9, 1.0))).collect();
        person.spheres.push(ball(com, 0.1, color(0.95, 0.2, 0.15, 1.0)));
        person.lines.push(LinePrimitive {
            r#type: foxglove::messages::line_primitive::Type::LineList as i32,
            pose: at([0.0; 3], UnitQuaternion::identity()),
            thickness: 3.0,
            scale_invariant: true,
            points: BONES
                .iter()
                .flat_map(|b| [point(joints[b.proximal.index()]), point(joints[b.distal.index()])])
                .collect(),
            color: color(0.2, 0.5, 0.9, 1.0),
            ..Default::default()
        });
        // The wall force at this frame (the nearest wall sample), applied by the hand to the wall.
        let k = ((t_s - rec.wall_start_s) * rec.wall_rate_hz).round();
        let force_in_wall = (k >= 0.0).then(|| rec.wall.get(k as usize)).flatten().map(|w| w.force_n);
        if let Some(f) = force_in_wall {
            let f_world = Vector3::from(world_from_wall.rotate(f));
            let n = f_world.norm();
            if n >= FORCE_ARROW_MIN_N {
                let q = UnitQuaternion::rotation_between(&Vector3::x(), &f_world)
                    .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI));
                let length = n * FORCE_ARROW_M_PER_N;
                person.arrows.push(ArrowPrimitive {
                    pose: at(joints[hand], q),
                    shaft_length: 0.8 * length,
                    shaft_diameter: 0.02,
                    head_length: 0.2 * length,
                    head_diameter: 0.05,
                    color: color(1.0, 0.55, 0.0, 1.0),
                });
            }
        }
        let wall = SceneEntity {
            timestamp: stamp(t_s),
            frame_id: "world".into(),
            id: "wall".into(),
            cubes: vec![CubePrimitive {
                pose: at(wall_centre, wall_rotation),
                size: Some(FgVector3 { x: 6.0, y: 0.1, z: 2.0 }),
                color: color(0.8, 0.75, 0.65, 0.6),
            }],
            ..Default::default()
        };
        out.push((t_s, SceneUpdate { deletions: Vec::new(), entities: vec![person, wall] }));
    }
    out
}
