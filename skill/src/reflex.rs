//! The hand targets of the reflex controller (paper IV-C, Fig. 7) once the hand touches the
//! wall: the push (the retargeted push path, blended from the freemotion pose onto it over its
//! first [`PUSH_BLEND_FRACTION`]), then the recovery (a straight line back to the freemotion
//! pose, at rest at both ends). One code path: the simulated reflex controller
//! (`pushoff_sim::Reflex`) calls [`push_target`] and [`recovery_target`] every control tick, and
//! the skill server samples the same two functions into the [`PushTrajectory`] it serves
//! ([`push_trajectory`]), so that what a robot is sent is what the simulation ran.

use nalgebra::Vector3;
use pushoff_proto::{
    Approach, ConditionSkill, FrameInfo, PushTrajectory, RobotSummary, SkillAnswer, TRAJECTORY_MAX_POINTS,
    TRAJECTORY_SCHEMA_VERSION, Theta, TrajectoryFrame, TrajectoryParams, TrajectoryPhase, TrajectoryPoint,
};

use crate::retarget::{self, PathPoint, RetargetedSkill};

/// The part of the push, as a fraction of its duration, over which the target moves from the
/// freemotion pose onto the push path (rotated by phi, the path starts elsewhere): a smooth
/// step instead of a jump of up to a reach at the mode switch.
pub const PUSH_BLEND_FRACTION: f64 = 0.2;

/// The recovery lasts this fraction of the push's duration.
pub const RECOVERY_FRACTION: f64 = 0.5;

/// A smooth step from 1 to 0 over `u` in [0, 1] and its first two derivatives in `u`.
pub fn fade_out(u: f64) -> (f64, f64, f64) {
    if u >= 1.0 {
        return (0.0, 0.0, 0.0);
    }
    let u = u.max(0.0);
    (1.0 - u * u * (3.0 - 2.0 * u), -6.0 * u * (1.0 - u), -(6.0 - 12.0 * u))
}

/// The recovery's duration for `skill`, s.
pub fn recovery_duration_s(skill: &RetargetedSkill) -> f64 {
    RECOVERY_FRACTION * skill.duration_s
}

/// The push target `dt_s` after the push started (the hand's first contact), shoulder frame:
/// the push path, with the offset from the freemotion pose to the path's start fading out over
/// [`PUSH_BLEND_FRACTION`] of it. Also returns how much of that offset is left (1 to 0).
pub fn push_target(skill: &RetargetedSkill, dt_s: f64) -> (PathPoint, f64) {
    let d = skill.duration_s;
    let p = skill.push_point(dt_s / d);
    let offset = skill.blend_offset_m();
    let tau = PUSH_BLEND_FRACTION * d;
    let (g, dg, ddg) = fade_out(dt_s / tau);
    let point = PathPoint {
        position_m: p.position_m + offset * g,
        velocity_mps: p.velocity_mps + offset * (dg / tau),
        acceleration_mps2: p.acceleration_mps2 + offset * (ddg / (tau * tau)),
        force_n: p.force_n,
    };
    (point, g)
}

/// Where the recovery starts: the end of the push path, shoulder frame, m.
pub fn recovery_start_m(skill: &RetargetedSkill) -> Vector3<f64> {
    skill.push_m(1.0)
}

/// The recovery target `dt_s` after it started from `from` (shoulder frame): a straight line
/// to the freemotion pose with a smooth-step profile over `recovery_s`, at rest at both ends.
pub fn recovery_target(skill: &RetargetedSkill, recovery_s: f64, dt_s: f64, from: Vector3<f64>) -> PathPoint {
    let u = (dt_s / recovery_s).clamp(0.0, 1.0);
    let (f, df, ddf) = (u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u), 6.0 - 12.0 * u);
    let d = skill.freemotion_m - from;
    let inside = u > 0.0 && u < 1.0;
    PathPoint {
        position_m: from + d * f,
        velocity_mps: d * (df / recovery_s),
        acceleration_mps2: if inside { d * (ddf / (recovery_s * recovery_s)) } else { Vector3::zeros() },
        force_n: Vector3::zeros(),
    }
}

/// Why a trajectory cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// The answer has no theta (the `human` model is not retargeted).
    #[error("{robot} has no retargeted trajectory (the human model has no theta; ask a robot)")]
    NoTheta {
        /// The robot asked for.
        robot: String,
    },
    /// The robot's summary lacks its arm's frame.
    #[error(
        "robot {robot}: its summary has no base_link or shoulder_in_base_m (written before trajectories were served); reload the robot"
    )]
    NoFrame {
        /// The robot.
        robot: String,
    },
    /// Too many points for the rate asked.
    #[error("{points} points at rate_hz = {rate_hz} exceed the {max} a trajectory holds; ask a lower rate_hz")]
    TooManyPoints {
        /// Points it would hold.
        points: usize,
        /// The rate asked.
        rate_hz: f64,
        /// The most allowed.
        max: usize,
    },
}

/// The pushing trajectory `robot` executes for the skill and theta of `answer`, sampled at
/// `params.rate_hz` from the hand's first contact through the push and the recovery, positions in
/// `params.frame`: the targets [`push_target`] and [`recovery_target`] give the simulated reflex
/// controller, the force displacement and the force it is meant to make.
pub fn push_trajectory(
    robot: &RobotSummary,
    answer: &SkillAnswer,
    params: &TrajectoryParams,
) -> Result<PushTrajectory, TrajectoryError> {
    let theta: &Theta =
        answer.theta.as_ref().ok_or_else(|| TrajectoryError::NoTheta { robot: answer.robot.clone() })?;
    let (Some(base_link), Some(shoulder_in_base_m)) = (&robot.base_link, robot.shoulder_in_base_m) else {
        return Err(TrajectoryError::NoFrame { robot: robot.name.clone() });
    };
    let skill: &ConditionSkill = &answer.skill;
    let target = RetargetedSkill::new(robot, skill, theta.phi_deg, theta.inv_k);
    let recovery_s = recovery_duration_s(&target);
    let total_s = target.duration_s + recovery_s;
    let n_grid = (total_s * params.rate_hz + 1e-9).floor() as usize + 1;
    let on_grid_end = ((n_grid - 1) as f64 / params.rate_hz - total_s).abs() < 1e-12;
    let points_n = n_grid + usize::from(!on_grid_end);
    if points_n > TRAJECTORY_MAX_POINTS {
        return Err(TrajectoryError::TooManyPoints {
            points: points_n,
            rate_hz: params.rate_hz,
            max: TRAJECTORY_MAX_POINTS,
        });
    }
    let origin = match params.frame {
        TrajectoryFrame::Shoulder => Vector3::zeros(),
        TrajectoryFrame::Body => Vector3::from(shoulder_in_base_m),
    };
    let from = recovery_start_m(&target);
    let times = (0..n_grid).map(|i| i as f64 / params.rate_hz).chain((!on_grid_end).then_some(total_s));
    let points = times
        .map(|t_s| {
            let push = t_s < target.duration_s;
            let (p, w) = if push {
                push_target(&target, t_s)
            } else {
                (recovery_target(&target, recovery_s, t_s - target.duration_s, from), 0.0)
            };
            let u = t_s / target.duration_s;
            let (offset, force) = if push { target.force_terms(u) } else { (Vector3::zeros(), Vector3::zeros()) };
            TrajectoryPoint {
                t_s,
                phase: if push { TrajectoryPhase::Push } else { TrajectoryPhase::Recovery },
                hand_in_frame_m: (p.position_m + origin).into(),
                hand_velocity_in_frame_mps: p.velocity_mps.into(),
                hand_acceleration_in_frame_mps2: p.acceleration_mps2.into(),
                force_offset_in_frame_m: offset.into(),
                expected_force_in_frame_n: force.into(),
                freemotion_weight: w,
            }
        })
        .collect();
    Ok(PushTrajectory {
        schema_version: TRAJECTORY_SCHEMA_VERSION,
        robot: answer.robot.clone(),
        condition: answer.condition,
        speed_mps: answer.speed_mps,
        interpolated: answer.interpolated,
        extrapolated: answer.extrapolated,
        blend: answer.blend.clone(),
        theta: theta.clone(),
        time_exponent: robot.time_exponent,
        revision: answer.revision,
        force_model: robot.force_model,
        kp_x_n_per_m: robot.kp_x,
        scale: target.scale,
        frame: FrameInfo { name: params.frame, base_link: base_link.clone(), shoulder_in_base_m },
        rate_hz: params.rate_hz,
        push_duration_s: target.duration_s,
        blend_duration_s: PUSH_BLEND_FRACTION * target.duration_s,
        recovery_duration_s: recovery_s,
        freemotion_hand_in_frame_m: (target.freemotion_m + origin).into(),
        approach: Approach {
            speed_mps: retarget::approach_speed_mps(robot, skill),
            heading_in_wall_deg: -skill.condition.entry_deg,
            velocity_in_wall_mps: retarget::approach_velocity_mps(robot, skill),
        },
        points,
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::needless_range_loop)]
mod tests {
    use super::*;
    use pushoff_proto::{ANSWER_SCHEMA_VERSION, BlendPart, Message as _, ScenarioProfile, ThetaSource};

    fn robot() -> RobotSummary {
        RobotSummary { profile: ScenarioProfile::Paper, approach_mps: [None, None], ..crate::retarget::tests::robot() }
    }

    fn answer() -> SkillAnswer {
        let skill = crate::retarget::tests::skill();
        SkillAnswer {
            schema_version: ANSWER_SCHEMA_VERSION,
            robot: "r".into(),
            condition: skill.condition,
            speed_mps: None,
            interpolated: false,
            extrapolated: false,
            blend: vec![BlendPart { condition: skill.condition, weight: 1.0 }],
            skill,
            theta: Some(Theta {
                phi_deg: 20.0,
                inv_k: 0.002,
                cost_total: None,
                evaluations: 0,
                source: ThetaSource::CopyAndScale,
                time_exponent: None,
            }),
            revision: 3,
        }
    }

    #[test]
    fn the_trajectory_starts_at_the_freemotion_pose_pushes_and_recovers_to_it() {
        let (r, a) = (robot(), answer());
        let t =
            push_trajectory(&r, &a, &TrajectoryParams { rate_hz: 1000.0, frame: TrajectoryFrame::Shoulder }).unwrap();
        PushTrajectory::from_json(&t.to_json()).unwrap();
        let first = &t.points[0];
        let last = t.points.last().unwrap();
        assert_eq!(first.t_s, 0.0);
        assert!((last.t_s - (t.push_duration_s + t.recovery_duration_s)).abs() < 1e-12);
        assert_eq!(first.freemotion_weight, 1.0);
        for (p, q) in [(first, &t.freemotion_hand_in_frame_m), (last, &t.freemotion_hand_in_frame_m)] {
            for i in 0..3 {
                assert!((p.hand_in_frame_m[i] - q[i]).abs() < 1e-12, "{p:?} vs {q:?}");
            }
        }
        assert!(last.hand_velocity_in_frame_mps.iter().all(|v| v.abs() < 1e-12), "at rest at the end: {last:?}");
        // The velocities are the positions' derivatives (central differences at 1 kHz), but where
        // the acceleration jumps (the blend's end, the hand path meeting the workspace sphere) a
        // difference quotient straddles the kink: a few isolated points.
        let mut off = Vec::new();
        for w in t.points.windows(3).filter(|w| w.iter().all(|p| p.phase == TrajectoryPhase::Push)) {
            for i in 0..3 {
                let fd = (w[2].hand_in_frame_m[i] - w[0].hand_in_frame_m[i]) / (w[2].t_s - w[0].t_s);
                let v = w[1].hand_velocity_in_frame_mps[i];
                if (fd - v).abs() > 1e-3 * (1.0 + v.abs()) {
                    off.push((w[1].t_s, i, fd, v));
                }
            }
        }
        assert!(off.len() <= 6, "velocities that are not the positions' rate: {off:?}");
        // The force term: the offset is s (1/k) R F and the expected force Kp_x times it.
        let mid = &t.points[t.points.len() / 4];
        for i in 0..3 {
            let f = r.kp_x * mid.force_offset_in_frame_m[i];
            assert!((mid.expected_force_in_frame_n[i] - f).abs() < 1e-9);
        }
        assert!(mid.expected_force_in_frame_n[1] < 0.0, "pushes towards the wall (-y): {mid:?}");
        // The body frame moves every position by the shoulder's offset and nothing else.
        let b = push_trajectory(&r, &a, &TrajectoryParams { rate_hz: 1000.0, frame: TrajectoryFrame::Body }).unwrap();
        let sh = r.shoulder_in_base_m.unwrap();
        for (p, q) in t.points.iter().zip(&b.points) {
            for i in 0..3 {
                assert!((q.hand_in_frame_m[i] - p.hand_in_frame_m[i] - sh[i]).abs() < 1e-12);
            }
            assert_eq!(p.hand_velocity_in_frame_mps, q.hand_velocity_in_frame_mps);
        }
        // Approach: the condition's human speed, heading minus the entry angle.
        assert!((t.approach.speed_mps - 1.25).abs() < 1e-12);
        assert_eq!(t.approach.heading_in_wall_deg, -a.condition.entry_deg);
    }

    #[test]
    fn rates_set_the_samples_and_the_human_and_old_summaries_are_refused() {
        let (r, a) = (robot(), answer());
        let coarse =
            push_trajectory(&r, &a, &TrajectoryParams { rate_hz: 10.0, frame: TrajectoryFrame::Shoulder }).unwrap();
        let total = coarse.push_duration_s + coarse.recovery_duration_s;
        assert_eq!(coarse.points.len(), (total * 10.0).floor() as usize + 2);
        assert!(coarse.points.windows(2).all(|w| w[1].t_s > w[0].t_s));
        let human = SkillAnswer { theta: None, robot: "human".into(), ..a.clone() };
        let e = push_trajectory(&r, &human, &TrajectoryParams::default()).unwrap_err().to_string();
        assert!(e.contains("human has no retargeted trajectory"), "{e}");
        let old = RobotSummary { shoulder_in_base_m: None, ..r };
        let e = push_trajectory(&old, &a, &TrajectoryParams::default()).unwrap_err().to_string();
        assert!(e.contains("no base_link or shoulder_in_base_m"), "{e}");
    }
}
