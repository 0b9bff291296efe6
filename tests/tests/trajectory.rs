//! The served trajectory is what the simulated reflex controller commands: a rollout of the
//! served skill and theta sends, at every control tick of its push, the hand target the
//! trajectory answer holds for the same time after first contact.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use pushoff_proto::channels::ReflexModeName;
use pushoff_proto::keys::SkillRequest;
use pushoff_proto::{Speed, SpeedQuery, TrajectoryFrame, TrajectoryParams, TrajectoryPhase};
use pushoff_server::SkillStore;
use pushoff_sim::{DT_S, rollout};
use pushoff_tests::{shipped_library, shipped_robot};

/// Runs the served skill of `robot` at the request and compares the rollout's push commands with
/// the served trajectory at 1 kHz; returns how many ticks were compared.
fn commands_equal_the_served_trajectory(robot: &str, speed: SpeedQuery, entry_deg: f64, exit_deg: f64) -> usize {
    let sim = shipped_robot(robot);
    let store = SkillStore::new(shipped_library(), &[sim.summary()]);
    let request = SkillRequest { robot: robot.into(), speed, entry_deg, exit_deg };
    let answer = store.answer_request(&request).unwrap();
    let theta = answer.theta.clone().unwrap();
    let params = TrajectoryParams { rate_hz: 1000.0, frame: TrajectoryFrame::Shoulder };
    let served = store.trajectory(&request, &params).unwrap();
    assert_eq!((served.theta.phi_deg, served.theta.inv_k), (theta.phi_deg, theta.inv_k));
    let (outcome, trace) = rollout(&sim, &answer.skill, theta.phi_deg, theta.inv_k).unwrap();
    let contact_s = outcome.first_contact_s.expect("the push touches the wall");
    let mut compared = 0;
    for s in trace.iter().filter(|s| s.mode == ReflexModeName::Push) {
        // The sample after a step holds the command of the step before it.
        let since_contact_s = s.t_s - DT_S - contact_s;
        let i = (since_contact_s * 1000.0).round() as usize;
        assert!((since_contact_s - i as f64 / 1000.0).abs() < 1e-9, "a tick off the 1 kHz grid: {since_contact_s}");
        let p = &served.points[i];
        assert_eq!(p.phase, TrajectoryPhase::Push, "{robot} tick {i}");
        let commanded = &s.target_in_shoulder;
        for axis in 0..3 {
            let pairs = [
                (commanded.position_m[axis], p.hand_in_frame_m[axis], "position"),
                (commanded.velocity_mps[axis], p.hand_velocity_in_frame_mps[axis], "velocity"),
                (commanded.acceleration_mps2[axis], p.hand_acceleration_in_frame_mps2[axis], "acceleration"),
            ];
            for (sim_value, served_value, what) in pairs {
                assert!(
                    (sim_value - served_value).abs() <= 1e-9,
                    "{robot} {}: {what} {axis} at {since_contact_s} s: commanded {sim_value}, served {served_value}",
                    answer.condition
                );
            }
        }
        compared += 1;
    }
    // Every tick of the push was compared (the push lasts push_duration_s).
    let ticks = (served.push_duration_s * 1000.0).ceil() as usize;
    assert!(compared + 1 >= ticks && compared <= ticks + 1, "{robot}: compared {compared} of {ticks} ticks");
    compared
}

#[test]
fn the_pushbots_commands_are_the_served_trajectory_on_and_off_the_grid() {
    assert!(commands_equal_the_served_trajectory("pushbot", SpeedQuery::Class(Speed::Walking), 0.0, 45.0) > 50);
    // Off the grid in both angles and between the two speeds.
    assert!(commands_equal_the_served_trajectory("pushbot", SpeedQuery::Mps(1.6), 10.0, 50.0) > 50);
}

#[test]
fn the_ballbots_commands_are_the_served_trajectory_on_and_off_the_grid() {
    assert!(commands_equal_the_served_trajectory("ballbot", SpeedQuery::Class(Speed::Walking), 0.0, 45.0) > 100);
    assert!(commands_equal_the_served_trajectory("ballbot", SpeedQuery::Mps(1.8), 20.0, 70.0) > 100);
}
