//! The pushing trajectory a robot executes (`DESIGN.md` section 8): what a query on
//! `{prefix}/trajectory/{robot}/{speed}/{entry}/{exit}` gets back, as JSON ([`PushTrajectory`]),
//! and its selector parameters ([`TrajectoryParams`]).
//!
//! The points follow the shape of ROS `trajectory_msgs` (a header naming the frame, then points
//! with the time from the start event, position, velocity and acceleration): `t_s` counts from
//! the hand's first contact with the wall, the event on which the reflex controller starts the
//! push; the push (with its blend from the freemotion pose onto the path) follows, then the
//! recovery back to the freemotion pose. Positions are in the frame the header names; the two
//! frames (`shoulder`, `body`) share their axes (the robot's body axes: x forward, y left, z up),
//! so velocities, accelerations, force offsets and forces read the same in either.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{bounded, in_range, positive};
use crate::robot::{name_of, parse_named};
use crate::{BlendPart, Condition, ForceModel, ProtoError, Theta};

/// Schema version of [`PushTrajectory`].
pub const TRAJECTORY_SCHEMA_VERSION: u32 = 1;

/// Frame of a trajectory's positions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryFrame {
    /// The pushing arm's shoulder frame: origin at the shoulder (the arm's first joint at q = 0),
    /// axes of the arm's base link (the robot's body). What the reflex controller computes in.
    #[default]
    Shoulder,
    /// The arm's base link (the robot's body link): the shoulder frame moved by
    /// `frame.shoulder_in_base_m`. What the impedance controller is commanded in.
    Body,
}

impl TrajectoryFrame {
    /// Every frame with its name in selectors and answers.
    pub const NAMES: [(&'static str, TrajectoryFrame); 2] =
        [("shoulder", TrajectoryFrame::Shoulder), ("body", TrajectoryFrame::Body)];

    /// The name in selectors and answers (`shoulder`, `body`).
    pub fn as_str(self) -> &'static str {
        name_of(&Self::NAMES, self)
    }
}

impl std::str::FromStr for TrajectoryFrame {
    type Err = ProtoError;

    fn from_str(s: &str) -> Result<Self, ProtoError> {
        parse_named(s, "frame", &Self::NAMES)
    }
}

/// Default of the `rate_hz` selector parameter, Hz.
pub const TRAJECTORY_RATE_DEFAULT_HZ: f64 = 500.0;
/// Least `rate_hz`, Hz.
pub const TRAJECTORY_RATE_MIN_HZ: f64 = 1.0;
/// Largest `rate_hz`, Hz (twice a 1 kHz controller's rate).
pub const TRAJECTORY_RATE_MAX_HZ: f64 = 2000.0;
/// Most points a trajectory holds (a push and recovery of 10 s at the largest rate).
pub const TRAJECTORY_MAX_POINTS: usize = 20_001;

/// The selector parameters of a trajectory query: `rate_hz` (in [1, 2000], default 500) and
/// `frame` (`shoulder`, the default, or `body`), e.g. `?rate_hz=200;frame=body`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryParams {
    /// Sampling rate, Hz.
    pub rate_hz: f64,
    /// Frame of the positions.
    pub frame: TrajectoryFrame,
}

impl Default for TrajectoryParams {
    fn default() -> Self {
        TrajectoryParams { rate_hz: TRAJECTORY_RATE_DEFAULT_HZ, frame: TrajectoryFrame::Shoulder }
    }
}

impl TrajectoryParams {
    /// Parses selector parameters (`rate_hz=200;frame=body`; `&` separates too). Parameters
    /// whose name starts with `_` are Zenoh's own and ignored; any other unknown name, a rate
    /// that is not a number in [1, 2000] or an unknown frame is an error naming it.
    pub fn parse(parameters: &str) -> Result<TrajectoryParams, ProtoError> {
        let mut out = TrajectoryParams::default();
        for pair in parameters.split([';', '&']).filter(|p| !p.is_empty()) {
            let (name, value) = pair.split_once('=').unwrap_or((pair, ""));
            match name {
                "rate_hz" => {
                    let v: f64 = value.parse().map_err(|_| ProtoError::BadKey {
                        key: pair.to_owned(),
                        why: "rate_hz must be a number of samples per second, e.g. rate_hz=500",
                    })?;
                    out.rate_hz = in_range("rate_hz", v, TRAJECTORY_RATE_MIN_HZ, TRAJECTORY_RATE_MAX_HZ)?;
                }
                "frame" => out.frame = value.parse()?,
                n if n.starts_with('_') => {}
                other => {
                    return Err(ProtoError::Unknown {
                        what: "trajectory parameter",
                        name: other.chars().take(crate::MAX_QUOTED_KEY_CHARS).collect(),
                        known: "rate_hz, frame".into(),
                    });
                }
            }
        }
        Ok(out)
    }

    /// The parameters as a selector's text, `rate_hz=500;frame=shoulder`.
    pub fn to_selector(&self) -> String {
        format!("rate_hz={};frame={}", crate::Num(self.rate_hz), self.frame.as_str())
    }
}

/// The frame of a trajectory's positions, named, with where the shoulder sits on the body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FrameInfo {
    /// `shoulder` or `body`.
    pub name: TrajectoryFrame,
    /// The URDF link of the arm's base (the body the shoulder is mounted on), e.g. `body`.
    pub base_link: String,
    /// The shoulder frame's origin in the base link's frame, m (the axes are the base link's).
    pub shoulder_in_base_m: [f64; 3],
}

/// How the robot comes to the wall, as the scenario drives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Approach {
    /// Approach speed, m/s.
    pub speed_mps: f64,
    /// Heading of the body (and of the approach velocity) in the wall frame W, degrees: minus the
    /// entry angle (W's x runs along the wall, +y points into the room, away from it).
    pub heading_in_wall_deg: f64,
    /// Approach velocity in W (x, y), m/s.
    pub velocity_in_wall_mps: [f64; 2],
}

/// What the reflex controller is doing at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryPhase {
    /// The push (its first part blends from the freemotion pose onto the push path).
    Push,
    /// The straight line back to the freemotion pose.
    Recovery,
}

impl TrajectoryPhase {
    /// Every phase with its name in answers.
    pub const NAMES: [(&'static str, TrajectoryPhase); 2] =
        [("push", TrajectoryPhase::Push), ("recovery", TrajectoryPhase::Recovery)];

    /// The name in answers (`push`, `recovery`).
    pub fn as_str(self) -> &'static str {
        name_of(&Self::NAMES, self)
    }
}

/// One sample of the trajectory: the hand target the reflex controller sends, with its rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrajectoryPoint {
    /// Time since the hand's first contact with the wall, s.
    pub t_s: f64,
    /// Push or recovery.
    pub phase: TrajectoryPhase,
    /// Hand target in the trajectory's frame, m.
    pub hand_in_frame_m: [f64; 3],
    /// Its velocity, frame axes, m/s.
    pub hand_velocity_in_frame_mps: [f64; 3],
    /// Its acceleration, frame axes, m/s^2 (the impedance controller's feed-forward).
    pub hand_acceleration_in_frame_mps2: [f64; 3],
    /// The part of the target that is the force displacement `s (1/k) R F`, frame axes, m (zero in
    /// the recovery, and under the `feed-forward` force model, where the force is commanded as a
    /// force instead).
    pub force_offset_in_frame_m: [f64; 3],
    /// The force the push is meant to press on the wall with where the wall stops the hand,
    /// `Kp_x s (1/k) R F`, frame axes, N (the feed-forward force under the `feed-forward` force
    /// model).
    pub expected_force_in_frame_n: [f64; 3],
    /// How much of the offset from the freemotion pose to the push path's start is still in the
    /// target: 1 at contact, 0 once the blend is over (and in the recovery).
    pub freemotion_weight: f64,
}

/// The answer to a trajectory query: the retargeted pushing trajectory of one robot and
/// condition, sampled in time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PushTrajectory {
    /// [`TRAJECTORY_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The robot.
    pub robot: String,
    /// The condition answered (for a speed in m/s, the speed class weighted most).
    pub condition: Condition,
    /// The approach speed asked for, m/s, when the key gave one instead of a speed class.
    pub speed_mps: Option<f64>,
    /// True when the skill blends several grid conditions (`blend`).
    pub interpolated: bool,
    /// True when a speed in m/s lies outside the study's measured approach speeds and the
    /// nearest speed's skill answers.
    pub extrapolated: bool,
    /// The grid conditions used, with weights summing to 1.
    pub blend: Vec<BlendPart>,
    /// The skill parameters theta = (phi, 1/k) and their source.
    pub theta: Theta,
    /// The exponent e of the push's duration (human mean x s^e).
    pub time_exponent: f64,
    /// The server's revision of this robot's answers (the skill answer's `revision`).
    pub revision: u64,
    /// How the force term is executed (`offset`: in the target; `feed-forward`: as a force).
    pub force_model: ForceModel,
    /// Cartesian stiffness of the impedance controller the trajectory is made for, N/m.
    pub kp_x_n_per_m: f64,
    /// The scale s = robot reach / human reach.
    pub scale: f64,
    /// The frame of every position.
    pub frame: FrameInfo,
    /// Sampling rate, Hz (points at t_s = i / rate_hz, and one at the end of the recovery).
    pub rate_hz: f64,
    /// The push's duration, s.
    pub push_duration_s: f64,
    /// The first part of the push over which the target moves from the freemotion pose onto the
    /// push path, s.
    pub blend_duration_s: f64,
    /// The recovery's duration, s (it starts at `push_duration_s`).
    pub recovery_duration_s: f64,
    /// Where the hand waits for the wall (and returns to), in the trajectory's frame, m.
    pub freemotion_hand_in_frame_m: [f64; 3],
    /// The approach as the scenario drives it.
    pub approach: Approach,
    /// The push and the recovery, sampled.
    pub points: Vec<TrajectoryPoint>,
}

impl crate::Message for PushTrajectory {
    const WHAT: &'static str = "push trajectory";
    const SCHEMA_VERSION: u32 = TRAJECTORY_SCHEMA_VERSION;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_robot_name(&self.robot)?;
        self.condition.validate()?;
        self.theta.validate(1.0)?;
        in_range("rate_hz", self.rate_hz, TRAJECTORY_RATE_MIN_HZ, TRAJECTORY_RATE_MAX_HZ)?;
        positive("push_duration_s", self.push_duration_s, 10.0)?;
        in_range("blend_duration_s", self.blend_duration_s, 0.0, self.push_duration_s)?;
        in_range("recovery_duration_s", self.recovery_duration_s, 0.0, 10.0)?;
        bounded("frame.shoulder_in_base_m", &self.frame.shoulder_in_base_m, 100.0)?;
        bounded("freemotion_hand_in_frame_m", &self.freemotion_hand_in_frame_m, 100.0)?;
        if self.points.is_empty() || self.points.len() > TRAJECTORY_MAX_POINTS {
            return Err(ProtoError::Inconsistent {
                what: "push trajectory",
                field: "points",
                why: "must hold 1 to 20001 points",
            });
        }
        let mut last = f64::NEG_INFINITY;
        for p in &self.points {
            in_range("points.t_s", p.t_s, 0.0, 20.0)?;
            if p.t_s <= last {
                return Err(ProtoError::Inconsistent {
                    what: "push trajectory",
                    field: "points.t_s",
                    why: "must increase from point to point",
                });
            }
            last = p.t_s;
            bounded("points.hand_in_frame_m", &p.hand_in_frame_m, 100.0)?;
            bounded("points.hand_velocity_in_frame_mps", &p.hand_velocity_in_frame_mps, 1e4)?;
            bounded("points.hand_acceleration_in_frame_mps2", &p.hand_acceleration_in_frame_mps2, 1e7)?;
            bounded("points.force_offset_in_frame_m", &p.force_offset_in_frame_m, 100.0)?;
            bounded("points.expected_force_in_frame_n", &p.expected_force_in_frame_n, 1e7)?;
            in_range("points.freemotion_weight", p.freemotion_weight, 0.0, 1.0)?;
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn parameters_have_defaults_bounds_and_say_what_is_wrong() {
        assert_eq!(TrajectoryParams::parse("").unwrap(), TrajectoryParams::default());
        let p = TrajectoryParams::parse("rate_hz=200;frame=body").unwrap();
        assert_eq!((p.rate_hz, p.frame), (200.0, TrajectoryFrame::Body));
        assert_eq!(TrajectoryParams::parse("frame=body&rate_hz=1000").unwrap().rate_hz, 1000.0);
        assert_eq!(TrajectoryParams::parse(&p.to_selector()).unwrap(), p);
        assert_eq!(TrajectoryParams::parse("_time=[..];rate_hz=50").unwrap().rate_hz, 50.0);
        let err = |s: &str| TrajectoryParams::parse(s).unwrap_err().to_string();
        assert_eq!(err("rate_hz=0"), "rate_hz = 0 is outside [1, 2000]");
        assert_eq!(err("rate_hz=1e9"), "rate_hz = 1e9 is outside [1, 2000]");
        assert!(err("rate_hz=nan").contains("rate_hz must be a finite number"));
        assert!(err("rate_hz=fast").contains("rate_hz must be a number"));
        assert_eq!(err("frame=moon"), "unknown frame \"moon\" (known: shoulder, body)");
        assert_eq!(err("speed=3"), "unknown trajectory parameter \"speed\" (known: rate_hz, frame)");
        // The name tables are the wire names.
        for (name, f) in TrajectoryFrame::NAMES {
            assert_eq!(serde_json::to_string(&f).unwrap(), format!("\"{name}\""));
        }
        for (name, p) in TrajectoryPhase::NAMES {
            assert_eq!((serde_json::to_string(&p).unwrap(), p.as_str()), (format!("\"{name}\""), name));
        }
    }
}
