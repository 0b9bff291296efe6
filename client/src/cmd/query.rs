//! `pushoff query` and `pushoff trajectory`.

use std::fmt::Write as _;

use pushoff_proto::net::CommonArgs;
use pushoff_proto::{PushTrajectory, SpeedQuery, TrajectoryParams, outln};

/// Asks the server for the skill of `robot` at `speed` and the two angles and prints the answer
/// as JSON.
pub fn run(
    net: &CommonArgs,
    robot: &str,
    speed: SpeedQuery,
    (entry_deg, exit_deg): (f64, f64),
    timeout_ms: u64,
) -> anyhow::Result<()> {
    let client = pushoff_client::SkillClient::connect(net, std::time::Duration::from_millis(timeout_ms))?;
    let answer = client.skill_at(robot, speed, entry_deg, exit_deg)?;
    outln!("{}", serde_json::to_string_pretty(&answer)?);
    Ok(())
}

/// Asks the server for the pushing trajectory of `robot` and prints it as JSON, or as CSV (a
/// header line, then one line per point).
pub fn trajectory(
    net: &CommonArgs,
    robot: &str,
    speed: SpeedQuery,
    (entry_deg, exit_deg): (f64, f64),
    params: &TrajectoryParams,
    csv: bool,
    timeout_ms: u64,
) -> anyhow::Result<()> {
    let client = pushoff_client::SkillClient::connect(net, std::time::Duration::from_millis(timeout_ms))?;
    let t = client.trajectory(robot, speed, entry_deg, exit_deg, params)?;
    if csv {
        outln!("{}", trajectory_csv(&t));
    } else {
        outln!("{}", serde_json::to_string_pretty(&t)?);
    }
    Ok(())
}

/// The points of a trajectory as CSV: `t_s,phase,` then each vector field's x, y and z columns
/// (named `hand_in_shoulder_x_m` and so on, with the answer's frame in the name).
pub fn trajectory_csv(t: &PushTrajectory) -> String {
    let frame = t.frame.name.as_str();
    let fields = [
        ("hand_in_", "m"),
        ("hand_velocity_in_", "mps"),
        ("hand_acceleration_in_", "mps2"),
        ("force_offset_in_", "m"),
        ("expected_force_in_", "n"),
    ];
    let mut out = String::from("t_s,phase");
    for (name, unit) in fields {
        for axis in ["x", "y", "z"] {
            let _ = write!(out, ",{name}{frame}_{axis}_{unit}");
        }
    }
    out.push_str(",freemotion_weight");
    for p in &t.points {
        let _ = write!(out, "\n{},{}", p.t_s, p.phase.as_str());
        for v in [
            p.hand_in_frame_m,
            p.hand_velocity_in_frame_mps,
            p.hand_acceleration_in_frame_mps2,
            p.force_offset_in_frame_m,
            p.expected_force_in_frame_n,
        ] {
            for x in v {
                let _ = write!(out, ",{x}");
            }
        }
        let _ = write!(out, ",{}", p.freemotion_weight);
    }
    out
}
