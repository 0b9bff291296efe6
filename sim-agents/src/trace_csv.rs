//! A rollout's trace as CSV (`pushoff-agent rollout --csv FILE`): one row per 1 ms step, what a
//! lab compares its own robot's run with in a notebook or a spreadsheet: the CoM, its velocity
//! and the heading, the wall forces, the hand where it is, where the impedance controller was
//! told to hold it and the reflex controller's target in the shoulder frame (the served
//! trajectory's `hand_in_frame_m` at the same time since contact), the reflex mode, the link
//! other than a hand pressing on the wall, and the pushing arm's joint positions.

use std::io::Write;

use crate::{Robot, TraceSample};

/// The columns before the arm's joints, in order (units in the names; positions and velocities
/// in the wall frame W: x along the wall in the direction of travel, y from the wall into the
/// room, z up; the target in the shoulder frame).
pub const TRACE_CSV_COLUMNS: [&str; 22] = [
    "t_s",
    "t_since_contact_s",
    "mode",
    "com_x_m",
    "com_y_m",
    "com_z_m",
    "com_vx_mps",
    "com_vy_mps",
    "com_vz_mps",
    "heading_deg",
    "wall_force_n",
    "second_hand_force_n",
    "hand_x_m",
    "hand_y_m",
    "hand_z_m",
    "hand_command_x_m",
    "hand_command_y_m",
    "hand_command_z_m",
    "target_in_shoulder_x_m",
    "target_in_shoulder_y_m",
    "target_in_shoulder_z_m",
    "other_wall_link",
];

/// The header's names of the arm's joints: `{joint}_rad`, or `{joint}_m` for a prismatic one.
pub fn trace_csv_joint_columns(robot: &Robot) -> Vec<String> {
    robot
        .arm
        .joints
        .iter()
        .map(|j| match j.kind {
            crate::dynamics::JointKind::Revolute => format!("{}_rad", j.name),
            crate::dynamics::JointKind::Prismatic => format!("{}_m", j.name),
        })
        .collect()
}

/// Writes `trace` of a rollout of `robot` whose hand first touched the wall at
/// `first_contact_s` (if it did) as CSV: a header, then a row per sample. Numbers are written
/// in the shortest form that reads back to the same `f64` (`1e-29` style for the very small);
/// `t_since_contact_s` is negative before the contact and empty in a rollout without one,
/// `other_wall_link` empty in a step where no such link presses.
pub fn write_trace_csv(
    w: &mut impl Write,
    robot: &Robot,
    first_contact_s: Option<f64>,
    trace: &[TraceSample],
) -> std::io::Result<()> {
    let mut header: Vec<String> = TRACE_CSV_COLUMNS.iter().map(|c| (*c).to_owned()).collect();
    header.extend(trace_csv_joint_columns(robot).iter().map(|c| quoted(c)));
    writeln!(w, "{}", header.join(","))?;
    for s in trace {
        let since = first_contact_s.map_or(String::new(), |tc| format!("{:?}", s.t_s - tc));
        let mode = serde_json::to_value(s.mode).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default();
        let mut row = vec![format!("{:?}", s.t_s), since, mode];
        let vectors = [s.com_m, s.velocity_mps];
        row.extend(vectors.iter().flat_map(|v| v.iter().map(|x| format!("{x:?}"))));
        row.push(format!("{:?}", s.heading_rad.to_degrees()));
        row.push(format!("{:?}", s.wall_force_n));
        row.push(format!("{:?}", s.second_hand_force_n));
        let hands = [s.hand_m, s.hand_command_m, s.target_in_shoulder.position_m];
        row.extend(hands.iter().flat_map(|v| v.iter().map(|x| format!("{x:?}"))));
        row.push(quoted(s.other_wall_link.as_deref().unwrap_or_default()));
        row.extend(s.arm_q_rad.iter().map(|q| format!("{q:?}")));
        writeln!(w, "{}", row.join(","))?;
    }
    Ok(())
}

/// A CSV field: as it is, or quoted (quotes doubled) where it holds a comma, a quote or a line
/// break (a URDF name may).
fn quoted(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_owned()
    }
}
