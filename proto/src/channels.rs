//! The messages of pushoff's MCAP files (JSON channels with JSON Schemas from these types, so
//! Foxglove and any MCAP reader open them):
//!
//! - recordings (`pushoff_skill::write_recording`): [`RecordingHeader`] (the `pushoff.recording`
//!   metadata record), [`JointsMessage`] on [`TOPIC_JOINTS`], [`WrenchMessage`] on
//!   [`TOPIC_WALL`]; synthetic ones also [`TruthHeader`] (`pushoff.truth`), [`TruthComMessage`]
//!   and [`TruthFootMessage`];
//! - rollout logs (`pushoff_sim::write_rollouts_mcap`): [`RolloutStateMessage`] on
//!   [`TOPIC_ROLLOUT_STATE`], [`RolloutCaseMessage`] on [`TOPIC_ROLLOUT_CASE`] and the
//!   [`crate::RolloutOutcome`] on [`TOPIC_ROLLOUT_OUTCOME`].

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{Condition, RolloutOutcome, Subject};

/// Version of the recording layout inside an MCAP file.
pub const RECORDING_SCHEMA_VERSION: u32 = 1;

/// Topic of the joint centres.
pub const TOPIC_JOINTS: &str = "/joints";
/// Topic of the wall wrench.
pub const TOPIC_WALL: &str = "/wall/wrench";
/// Topic of the true CoM (synthetic recordings only).
pub const TOPIC_TRUTH_COM: &str = "/truth/com";
/// Topic of the true foot force (synthetic recordings only).
pub const TOPIC_TRUTH_FOOT: &str = "/truth/foot_force";
/// Topic of a rollout's state at 240 Hz.
pub const TOPIC_ROLLOUT_STATE: &str = "/rollout/state";
/// Topic of a rollout's outcome (once, at its end).
pub const TOPIC_ROLLOUT_OUTCOME: &str = "/rollout/outcome";
/// Topic announcing each case of a file of several rollouts.
pub const TOPIC_ROLLOUT_CASE: &str = "/rollout/case";

/// Schema name of [`JointsMessage`] channels (stable protocol names, not Rust paths).
pub const SCHEMA_JOINTS: &str = "pushoff.Joints";
/// Schema name of [`WrenchMessage`] channels.
pub const SCHEMA_WRENCH: &str = "pushoff.Wrench";
/// Schema name of [`TruthComMessage`] channels.
pub const SCHEMA_TRUTH_COM: &str = "pushoff.TruthCom";
/// Schema name of [`TruthFootMessage`] channels.
pub const SCHEMA_TRUTH_FOOT: &str = "pushoff.TruthFoot";
/// Schema name of [`RolloutStateMessage`] channels.
pub const SCHEMA_ROLLOUT_STATE: &str = "pushoff.RolloutState";
/// Schema name of rollout outcome channels (`pushoff_proto::RolloutOutcome`).
pub const SCHEMA_ROLLOUT_OUTCOME: &str = "pushoff.RolloutOutcome";
/// Schema name of [`RolloutCaseMessage`] channels.
pub const SCHEMA_ROLLOUT_CASE: &str = "pushoff.RolloutCase";

/// A rigid transform `world_from_wall`: `p_world = R p_wall + t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Pose {
    /// Translation, metres.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion (w, x, y, z).
    pub rotation_wxyz: [f64; 4],
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Pose = Pose { translation_m: [0.0; 3], rotation_wxyz: [1.0, 0.0, 0.0, 0.0] };

    /// A rotation about z by `yaw_rad` then a translation.
    pub fn from_yaw(yaw_rad: f64, translation_m: [f64; 3]) -> Pose {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Pose { translation_m, rotation_wxyz: [c, 0.0, 0.0, s] }
    }

    /// The rotation matrix (rows).
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let [w, x, y, z] = self.rotation_wxyz;
        let n = (w * w + x * x + y * y + z * z).sqrt();
        let (w, x, y, z) = (w / n, x / n, y / n, z / n);
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    }

    /// `R p + t`.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.rotation();
        let t = self.translation_m;
        [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])
    }

    /// `R v` (a direction).
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = self.rotation();
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }

    /// `R^T (p - t)`: the inverse transform.
    pub fn inverse_apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.rotation();
        let d = [0, 1, 2].map(|i| p[i] - self.translation_m[i]);
        [0, 1, 2].map(|i| r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2])
    }
}

/// The scalars of a recording, stored as the `pushoff.recording` metadata record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RecordingHeader {
    /// [`RECORDING_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Recording name.
    pub name: String,
    /// Who.
    pub subject: Subject,
    /// Which condition.
    pub condition: Condition,
    /// Repetition number (1-based).
    pub repetition: u32,
    /// Where it came from (a C3D file name, `synth seed N`).
    pub source: String,
    /// Pose of the wall frame W in the world (lab) frame.
    pub world_from_wall: Pose,
    /// Mocap frame rate, Hz.
    pub mocap_rate_hz: f64,
    /// Time of the first mocap frame, s.
    pub mocap_start_s: f64,
    /// Wall sensor rate, Hz.
    pub wall_rate_hz: f64,
    /// Time of the first wall sample, s.
    pub wall_start_s: f64,
    /// Joint-centre names, the columns of every [`JointsMessage`].
    pub joint_names: Vec<String>,
}

/// The scalars of a synthetic recording's ground truth (the `pushoff.truth` metadata record).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TruthHeader {
    /// True contact start and end, s.
    pub contact_s: [f64; 2],
    /// True normal wall impulse, N s.
    #[serde(alias = "wall_impulse_n_ns")]
    pub wall_normal_impulse_n_s: f64,
    /// True peak normal wall force, N.
    pub peak_force_n: f64,
    /// True normal momentum change, N s.
    #[serde(alias = "delta_p_tn_ns")]
    pub delta_p_tn_n_s: f64,
    /// Rate of the truth CoM frames, Hz.
    pub mocap_rate_hz: f64,
    /// Rate of the truth foot-force samples, Hz.
    pub wall_rate_hz: f64,
}

/// One mocap frame on `/joints`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointsMessage {
    /// Time, s.
    pub t_s: f64,
    /// Joint centres in the world frame, m, in the order of the channel's `joint_names`
    /// (`null` for a coordinate that is not a number, e.g. a marker gap).
    #[serde(deserialize_with = "null_as_nan")]
    pub positions_m: Vec<[f64; 3]>,
}

/// JSON has no NaN: serde_json writes it as `null`; read `null` back as NaN so that validation
/// can name the frame and joint.
fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<[f64; 3]>, D::Error> {
    let v: Vec<[Option<f64>; 3]> = Deserialize::deserialize(d)?;
    Ok(v.into_iter().map(|p| p.map(|c| c.unwrap_or(f64::NAN))).collect())
}

/// One wall sample on `/wall/wrench`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WrenchMessage {
    /// Time, s.
    pub t_s: f64,
    /// Force applied to the wall, N, wall frame.
    pub force_n: [f64; 3],
    /// Torque applied to the wall at the sensor origin, N m, wall frame.
    pub torque_nm: [f64; 3],
}

/// One truth frame on `/truth/com`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TruthComMessage {
    /// Time, s.
    pub t_s: f64,
    /// True CoM, m, wall frame.
    pub com_m: [f64; 3],
    /// True CoM velocity, m/s, wall frame.
    pub com_velocity_mps: [f64; 3],
    /// True heading, rad.
    pub heading_rad: f64,
}

/// One truth sample on `/truth/foot_force`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TruthFootMessage {
    /// Time, s.
    pub t_s: f64,
    /// Total foot force on the body, N, wall frame.
    pub force_n: [f64; 3],
}

/// The reflex controller's mode (paper Fig. 7), as logged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ReflexModeName {
    /// Hand held at the freemotion pose, waiting for contact.
    Freemotion,
    /// Executing the push.
    Push,
    /// Moving back to freemotion.
    Recovery,
}

/// One sample on `/rollout/state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RolloutStateMessage {
    /// Time since the start, s.
    pub t_s: f64,
    /// Robot CoM in the wall frame, m.
    pub com_m: [f64; 3],
    /// CoM velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Body heading, degrees.
    pub heading_deg: f64,
    /// Normal wall force on the robot, N.
    pub wall_force_n: f64,
    /// Commanded hand position, m.
    pub hand_command_m: [f64; 3],
    /// Actual hand position, m.
    pub hand_m: [f64; 3],
    /// Reflex mode.
    pub mode: ReflexModeName,
    /// The link, other than a hand, pressing hardest on the wall at this step (a body bump, an
    /// elbow leading the hand); absent when none does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_wall_link: Option<String>,
}

/// Marks the start of a case on `/rollout/case` in a file of several rollouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RolloutCaseMessage {
    /// Index of the case in the file.
    pub index: usize,
    /// The case's label (e.g. the condition).
    pub case: String,
    /// Where its rollout starts on the file's clock, s.
    pub start_s: f64,
    /// Its outcome.
    pub outcome: RolloutOutcome,
}
