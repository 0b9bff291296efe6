//! The one recording type: joint centres per frame, the wall wrench, rates, subject, condition and
//! wall pose. C3D imports and `synth` both produce it; MCAP files store it losslessly.

use pushoff_proto::{Condition, Subject};
use serde::{Deserialize, Serialize};

use crate::body::Joint;
use crate::error::RecordingError;

/// A rigid transform `world_from_wall`: `p_world = R p_wall + t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

    /// A pose from a rotation matrix (rows) and translation.
    pub fn from_matrix(r: [[f64; 3]; 3], translation_m: [f64; 3]) -> Pose {
        let m = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
        let rot = nalgebra::Rotation3::from_matrix_unchecked(m);
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
        Pose { translation_m, rotation_wxyz: [q.w, q.i, q.j, q.k] }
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
    /// Checks what the analysis relies on: valid subject and condition, positive finite rates,
    /// at least two frames, every row as wide as the name list, finite numbers, and all joints of
    /// [`Joint::ALL`] present. Errors name the frame, joint or field.
    pub fn validate(&self) -> Result<(), RecordingError> {
        let name = &self.name;
        self.subject
            .validate()
            .map_err(|e| RecordingError::Invalid { recording: name.clone(), what: e.to_string() })?;
        self.condition
            .validate()
            .map_err(|e| RecordingError::Invalid { recording: name.clone(), what: e.to_string() })?;
        for (field, v) in [("mocap_rate_hz", self.mocap_rate_hz), ("wall_rate_hz", self.wall_rate_hz)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(RecordingError::Invalid {
                    recording: name.clone(),
                    what: format!("{field} = {v} must be positive"),
                });
            }
        }
        if self.joints_m.len() < 2 || self.wall.len() < 2 {
            return Err(RecordingError::Invalid {
                recording: name.clone(),
                what: format!(
                    "needs at least 2 mocap frames and 2 wall samples, has {} and {}",
                    self.joints_m.len(),
                    self.wall.len()
                ),
            });
        }
        for j in Joint::ALL {
            if !self.joint_names.iter().any(|n| n == j.name()) {
                return Err(RecordingError::MissingJoint { recording: name.clone(), joint: j.name().to_owned() });
            }
        }
        for (f, row) in self.joints_m.iter().enumerate() {
            if row.len() != self.joint_names.len() {
                return Err(RecordingError::Invalid {
                    recording: name.clone(),
                    what: format!("frame {f} has {} joints, expected {}", row.len(), self.joint_names.len()),
                });
            }
            if let Some(col) = row.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
                return Err(RecordingError::NonFinite {
                    recording: name.clone(),
                    what: format!("joint {} in frame {f} (t = {:.4} s)", self.joint_names[col], self.mocap_time_s(f)),
                });
            }
        }
        if let Some(i) = self.wall.iter().position(|w| w.force_n.iter().chain(&w.torque_nm).any(|v| !v.is_finite())) {
            return Err(RecordingError::NonFinite { recording: name.clone(), what: format!("wall sample {i}") });
        }
        let r = self.world_from_wall.rotation_wxyz;
        if r.iter().chain(&self.world_from_wall.translation_m).any(|v| !v.is_finite())
            || (r.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() > 1e-6
        {
            return Err(RecordingError::Invalid {
                recording: name.clone(),
                what: "world_from_wall is not a finite unit-quaternion pose".into(),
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

    /// Joint centres in the wall frame W, ordered as [`Joint::ALL`], per frame.
    pub fn joints_in_wall(&self) -> Result<Vec<[[f64; 3]; 19]>, RecordingError> {
        let cols: Vec<usize> = Joint::ALL
            .iter()
            .map(|j| {
                self.joint_names.iter().position(|n| n == j.name()).ok_or_else(|| RecordingError::MissingJoint {
                    recording: self.name.clone(),
                    joint: j.name().to_owned(),
                })
            })
            .collect::<Result<_, _>>()?;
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
    pub wall_impulse_n_ns: f64,
    /// True peak normal wall force, N.
    pub peak_force_n: f64,
    /// True normal momentum change between the analysis windows around the true contact, N s.
    pub delta_p_tn_ns: f64,
}
