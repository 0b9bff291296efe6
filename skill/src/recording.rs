//! The one recording type: joint centres per frame, the wall wrench, rates, subject, condition and
//! wall pose. C3D imports and `synth` both produce it; MCAP files store it losslessly.

use pushoff_proto::{Condition, Num, Subject};
use serde::{Deserialize, Serialize};

use crate::body::Joint;
use crate::error::RecordingError;

/// A rigid transform `world_from_wall` (the wire type of [`pushoff_proto::channels`]).
pub use pushoff_proto::channels::Pose;

/// A pose from a rotation matrix (rows) and translation.
pub fn pose_from_matrix(r: [[f64; 3]; 3], translation_m: [f64; 3]) -> Pose {
    let m = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
    let rot = nalgebra::Rotation3::from_matrix_unchecked(m);
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
    Pose { translation_m, rotation_wxyz: [q.w, q.i, q.j, q.k] }
}

/// Farthest a joint centre or the wall may lie from the lab origin, m (a lab is not 1 km wide).
pub const MAX_POSITION_M: f64 = 1000.0;
/// Largest wall force or torque component accepted, N or N m (a human push peaks near 1 kN).
pub const MAX_WALL_FORCE_N: f64 = 1.0e5;

/// Force and torque the hand applies to the wall, in the wall frame W, at the sensor origin.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Wrench {
    /// Force, newtons (W). During a push its y component is negative (into the wall).
    pub force_n: [f64; 3],
    /// Torque, newton-metres (W).
    pub torque_nm: [f64; 3],
}

/// One recording of one push-off (or any capture that carries these channels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Name, unique in a study, e.g. `S03-walking-0-45-r2`.
    pub name: String,
    /// Who.
    pub subject: Subject,
    /// Which condition.
    pub condition: Condition,
    /// Repetition number (1-based).
    pub repetition: u32,
    /// Where it came from (a C3D path, `synth seed N`).
    pub source: String,
    /// Pose of the wall frame W in the world (lab) frame.
    pub world_from_wall: Pose,
    /// Mocap frame rate, Hz.
    pub mocap_rate_hz: f64,
    /// Time of the first mocap frame, seconds.
    pub mocap_start_s: f64,
    /// Joint-centre names, the columns of `joints_m`.
    pub joint_names: Vec<String>,
    /// Joint centres per frame, metres, world frame: `joints_m[frame][column]`.
    pub joints_m: Vec<Vec<[f64; 3]>>,
    /// Wall sensor rate, Hz.
    pub wall_rate_hz: f64,
    /// Time of the first wall sample, seconds (same clock as the mocap).
    pub wall_start_s: f64,
    /// Wall wrench per sample (applied to the wall, W).
    pub wall: Vec<Wrench>,
}

impl Recording {
    /// Checks what the analysis relies on, with physical ranges: valid subject and condition;
    /// rates in (0, 1 MHz]; start times within a day; at least two frames; every row as wide as
    /// the name list; all joints of [`Joint::ALL`] present; joint positions and the wall pose
    /// finite and within [`MAX_POSITION_M`] of the lab origin; wall forces and torques finite
    /// and within [`MAX_WALL_FORCE_N`]; a unit-quaternion wall rotation. Errors name the frame,
    /// joint, sample or field.
    pub fn validate(&self) -> Result<(), RecordingError> {
        let name = &self.name;
        let invalid = |what: String| RecordingError::Invalid { recording: name.clone(), what };
        self.subject.validate().map_err(|e| invalid(e.to_string()))?;
        self.condition.validate().map_err(|e| invalid(e.to_string()))?;
        for (field, v) in [("mocap_rate_hz", self.mocap_rate_hz), ("wall_rate_hz", self.wall_rate_hz)] {
            if !(v.is_finite() && v > 0.0 && v <= 1e6) {
                return Err(invalid(format!("{field} = {} must be in (0, 1e6] Hz", Num(v))));
            }
        }
        for (field, v) in [("mocap_start_s", self.mocap_start_s), ("wall_start_s", self.wall_start_s)] {
            if !(v.is_finite() && v.abs() <= 86_400.0) {
                return Err(invalid(format!("{field} = {} is not a time within a day", Num(v))));
            }
        }
        if self.joints_m.len() < 2 || self.wall.len() < 2 {
            return Err(invalid(format!(
                "needs at least 2 mocap frames and 2 wall samples, has {} and {}",
                self.joints_m.len(),
                self.wall.len()
            )));
        }
        for j in Joint::ALL {
            if !self.joint_names.iter().any(|n| n == j.name()) {
                return Err(RecordingError::MissingJoint { recording: name.clone(), joint: j.name().to_owned() });
            }
        }
        self.validate_frames()?;
        self.validate_wall()
    }

    fn validate_frames(&self) -> Result<(), RecordingError> {
        let name = &self.name;
        for (f, row) in self.joints_m.iter().enumerate() {
            if row.len() != self.joint_names.len() {
                return Err(RecordingError::Invalid {
                    recording: name.clone(),
                    what: format!("frame {f} has {} joints, expected {}", row.len(), self.joint_names.len()),
                });
            }
            for (col, p) in row.iter().enumerate() {
                let at = || format!("joint {} in frame {f} (t = {:.4} s)", self.joint_names[col], self.mocap_time_s(f));
                if p.iter().any(|v| !v.is_finite()) {
                    return Err(RecordingError::NonFinite { recording: name.clone(), what: at() });
                }
                if let Some(v) = p.iter().find(|v| v.abs() > MAX_POSITION_M) {
                    return Err(RecordingError::OutOfRange {
                        recording: name.clone(),
                        what: at(),
                        value: *v,
                        max_abs: MAX_POSITION_M,
                    });
                }
            }
        }
        Ok(())
    }

    fn validate_wall(&self) -> Result<(), RecordingError> {
        let name = &self.name;
        for (i, w) in self.wall.iter().enumerate() {
            if w.force_n.iter().chain(&w.torque_nm).any(|v| !v.is_finite()) {
                return Err(RecordingError::NonFinite { recording: name.clone(), what: format!("wall sample {i}") });
            }
            if let Some(v) = w.force_n.iter().chain(&w.torque_nm).find(|v| v.abs() > MAX_WALL_FORCE_N) {
                return Err(RecordingError::OutOfRange {
                    recording: name.clone(),
                    what: format!("wall sample {i}"),
                    value: *v,
                    max_abs: MAX_WALL_FORCE_N,
                });
            }
        }
        let pose = &self.world_from_wall;
        let r = pose.rotation_wxyz;
        if r.iter().chain(&pose.translation_m).any(|v| !v.is_finite())
            || (r.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() > 1e-6
        {
            return Err(RecordingError::Invalid {
                recording: name.clone(),
                what: "world_from_wall is not a finite unit-quaternion pose".into(),
            });
        }
        if let Some(v) = pose.translation_m.iter().find(|v| v.abs() > MAX_POSITION_M) {
            return Err(RecordingError::OutOfRange {
                recording: name.clone(),
                what: "world_from_wall.translation_m".into(),
                value: *v,
                max_abs: MAX_POSITION_M,
            });
        }
        Ok(())
    }

    /// Time of mocap frame `i`, seconds.
    pub fn mocap_time_s(&self, i: usize) -> f64 {
        self.mocap_start_s + i as f64 / self.mocap_rate_hz
    }

    /// Time of wall sample `i`, seconds.
    pub fn wall_time_s(&self, i: usize) -> f64 {
        self.wall_start_s + i as f64 / self.wall_rate_hz
    }

    /// The column of `joints_m` that holds each joint of [`Joint::ALL`], in that order.
    pub fn joint_columns(&self) -> Result<Vec<usize>, RecordingError> {
        Joint::ALL
            .iter()
            .map(|j| {
                self.joint_names.iter().position(|n| n == j.name()).ok_or_else(|| RecordingError::MissingJoint {
                    recording: self.name.clone(),
                    joint: j.name().to_owned(),
                })
            })
            .collect()
    }

    /// Joint centres in the wall frame W, ordered as [`Joint::ALL`], per frame.
    pub fn joints_in_wall(&self) -> Result<Vec<[[f64; 3]; 19]>, RecordingError> {
        let cols = self.joint_columns()?;
        Ok(self
            .joints_m
            .iter()
            .map(|row| {
                let mut out = [[0.0; 3]; 19];
                for (k, &c) in cols.iter().enumerate() {
                    out[k] = self.world_from_wall.inverse_apply(row[c]);
                }
                out
            })
            .collect())
    }
}

/// What `synth` knows about a recording that a lab never would: the truth to test against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Recording name.
    pub recording: String,
    /// Rate of `com_m`, `com_velocity_mps`, `heading_rad` (the mocap frames), Hz.
    pub mocap_rate_hz: f64,
    /// True CoM in W per mocap frame, metres.
    pub com_m: Vec<[f64; 3]>,
    /// True CoM velocity in W per mocap frame, m/s.
    pub com_velocity_mps: Vec<[f64; 3]>,
    /// True heading (yaw of B in W) per mocap frame, radians.
    pub heading_rad: Vec<f64>,
    /// Rate of `foot_force_n` (the wall samples), Hz.
    pub wall_rate_hz: f64,
    /// True total foot (ground reaction) force on the body in W per wall sample, newtons.
    pub foot_force_n: Vec<[f64; 3]>,
    /// True contact start and end, seconds.
    pub contact_s: [f64; 2],
    /// True normal wall impulse over the contact, N s.
    #[serde(alias = "wall_impulse_n_ns")]
    pub wall_normal_impulse_n_s: f64,
    /// True peak normal wall force, N.
    pub peak_force_n: f64,
    /// True normal momentum change between the analysis windows around the true contact, N s.
    #[serde(alias = "delta_p_tn_ns")]
    pub delta_p_tn_n_s: f64,
}
