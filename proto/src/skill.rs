//! The skill library (`skills.json`): one fitted pushing skill per condition.
//!
//! Frames: `_in_com` quantities are in the body/CoM frame B (origin at the CoM, x forward, y left,
//! z up); targets are in the wall frame W. Force is the force the hand applies to the wall, so that
//! `xi_push = xi_hand + (1/k) F` moves the commanded hand further into the wall where the human
//! pushed harder.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::condition::Condition;
use crate::error::{ProtoError, bounded, in_range, positive};

/// Version of the skill library schema. A change that old readers cannot read bumps it.
pub const SKILL_LIBRARY_SCHEMA_VERSION: u32 = 1;

/// A cubic polynomial in normalised time, `c0 + c1 t + c2 t^2 + c3 t^3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Cubic {
    /// Coefficients, constant term first.
    pub coeffs: [f64; 4],
}

impl Cubic {
    /// The value at `t`.
    pub fn eval(&self, t: f64) -> f64 {
        let [c0, c1, c2, c3] = self.coeffs;
        c0 + t * (c1 + t * (c2 + t * c3))
    }

    /// The derivative with respect to `t`.
    pub fn deriv(&self, t: f64) -> f64 {
        let [_, c1, c2, c3] = self.coeffs;
        c1 + t * (2.0 * c2 + 3.0 * t * c3)
    }

    /// The second derivative with respect to `t`.
    pub fn deriv2(&self, t: f64) -> f64 {
        let [_, _, c2, c3] = self.coeffs;
        2.0 * c2 + 6.0 * t * c3
    }
}

/// A three-term Fourier series, `a0 + sum_j a_j cos(j w t) + b_j sin(j w t)`, j = 1..3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Fourier3 {
    /// Constant term.
    pub a0: f64,
    /// Cosine coefficients a1..a3.
    pub a: [f64; 3],
    /// Sine coefficients b1..b3.
    pub b: [f64; 3],
    /// Fundamental angular frequency in radians per unit of normalised time.
    pub w_rad: f64,
}

impl Fourier3 {
    /// The value at `t`.
    pub fn eval(&self, t: f64) -> f64 {
        let mut v = self.a0;
        for j in 0..3 {
            let arg = (j + 1) as f64 * self.w_rad * t;
            v += self.a[j] * arg.cos() + self.b[j] * arg.sin();
        }
        v
    }

    /// The derivative with respect to `t`.
    pub fn deriv(&self, t: f64) -> f64 {
        let mut v = 0.0;
        for j in 0..3 {
            let jw = (j + 1) as f64 * self.w_rad;
            let (s, c) = (jw * t).sin_cos();
            v += jw * (-self.a[j] * s + self.b[j] * c);
        }
        v
    }

    /// The second derivative with respect to `t`.
    pub fn deriv2(&self, t: f64) -> f64 {
        let mut v = 0.0;
        for j in 0..3 {
            let jw = (j + 1) as f64 * self.w_rad;
            let (s, c) = (jw * t).sin_cos();
            v -= jw * jw * (self.a[j] * c + self.b[j] * s);
        }
        v
    }
}

/// Hand path in B during the contact: one cubic per axis over normalised contact time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CubicPath {
    /// x (forward) component, metres.
    pub x: Cubic,
    /// y (left) component, metres.
    pub y: Cubic,
    /// z (up) component, metres.
    pub z: Cubic,
    /// Root-mean-square residual per axis, metres.
    pub rms_m: [f64; 3],
    /// Number of samples fitted (pooled over pushes).
    pub n_samples: usize,
}

impl CubicPath {
    /// The position at normalised time `t`, metres in B.
    pub fn eval(&self, t: f64) -> [f64; 3] {
        [self.x.eval(t), self.y.eval(t), self.z.eval(t)]
    }
}

/// Force the hand applies to the wall, in B, during the contact: a Fourier series per axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FourierForce {
    /// x (forward) component, newtons.
    pub x: Fourier3,
    /// y (left) component, newtons.
    pub y: Fourier3,
    /// z (up) component, newtons.
    pub z: Fourier3,
    /// Root-mean-square residual per axis, newtons.
    pub rms_n: [f64; 3],
    /// Number of samples fitted (pooled over pushes).
    pub n_samples: usize,
}

impl FourierForce {
    /// The force at normalised time `t`, newtons in B.
    pub fn eval(&self, t: f64) -> [f64; 3] {
        [self.x.eval(t), self.y.eval(t), self.z.eval(t)]
    }

    /// The derivative with respect to `t`, newtons per unit of normalised time.
    pub fn deriv(&self, t: f64) -> [f64; 3] {
        [self.x.deriv(t), self.y.deriv(t), self.z.deriv(t)]
    }
}

/// A mean and a standard deviation (sample, n - 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MeanStd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
}

/// What the push should achieve, measured from the first contact (wall frame W).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SkillTargets {
    /// Mean CoM displacement in W from first contact to 2 s later (x, y), metres.
    pub displacement_2s_m: [f64; 2],
    /// Mean push-off angle: direction of the CoM velocity after the push in W, degrees.
    pub push_off_angle_deg: f64,
    /// Mean heading (yaw of B in W) 2 s after first contact, degrees.
    pub heading_deg: f64,
    /// Mean horizontal CoM speed in the window before contact, m/s: the approach the scenario
    /// starts a robot with (absent in libraries written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach_speed_mps: Option<f64>,
}

/// The humans behind a skill, as needed to retarget it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HumanBody {
    /// Mean body mass, kilograms.
    pub mass_kg: f64,
    /// Mean right shoulder position in B at contact, metres.
    pub shoulder_in_com_m: [f64; 3],
    /// Mean right-arm reach (shoulder to hand, summed segment lengths), metres.
    pub arm_reach_m: f64,
}

/// The fitted pushing skill of one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ConditionSkill {
    /// The condition.
    pub condition: Condition,
    /// Number of pushes pooled.
    pub n_pushes: usize,
    /// Number of distinct subjects.
    pub n_subjects: usize,
    /// Right-hand path in B during the contact.
    pub hand_in_com: CubicPath,
    /// Force applied to the wall, in B, during the contact.
    pub force_in_com: FourierForce,
    /// Contact duration, seconds.
    pub duration_s: MeanStd,
    /// Mean right-hand position in B at the contact event (the reflex controller's freemotion pose).
    pub freemotion_hand_in_com_m: [f64; 3],
    /// What the push achieves.
    pub targets: SkillTargets,
    /// Body of the demonstrators.
    pub human: HumanBody,
}

impl ConditionSkill {
    /// The pushing skill `xi_push(t) = xi_hand(t) + (1/k) F(t)` in B, metres, at normalised
    /// contact time `t` in [0, 1], with inverse stiffness `inv_k_m_per_n` (m/N).
    pub fn xi_push(&self, t: f64, inv_k_m_per_n: f64) -> [f64; 3] {
        self.xi_push_with(t, inv_k_m_per_n, &self.force_in_com.eval(t))
    }

    /// [`xi_push`](Self::xi_push) with the force at `t` given (`force = force_in_com.eval(t)`),
    /// for a caller that needs the force too and evaluates its series once.
    pub fn xi_push_with(&self, t: f64, inv_k_m_per_n: f64, force: &[f64; 3]) -> [f64; 3] {
        let hand = self.hand_in_com.eval(t);
        [hand[0] + inv_k_m_per_n * force[0], hand[1] + inv_k_m_per_n * force[1], hand[2] + inv_k_m_per_n * force[2]]
    }

    /// The first derivative of [`xi_push`](Self::xi_push) with respect to normalised time, and
    /// the second derivative of its hand path alone, analytic (the cubics' and the Fourier
    /// series' own). The force displacement moves the target into the wall, not the hand, so a
    /// controller feeds forward its rate (a damping force) but not its acceleration, which for
    /// the third harmonic is (3 w)^2 times the displacement.
    pub fn xi_push_rates(&self, t: f64, inv_k_m_per_n: f64) -> [[f64; 3]; 2] {
        self.xi_push_rates_with(t, inv_k_m_per_n, &self.force_in_com.deriv(t))
    }

    /// [`xi_push_rates`](Self::xi_push_rates) with the force's rate at `t` given
    /// (`force_rate = force_in_com.deriv(t)`).
    pub fn xi_push_rates_with(&self, t: f64, inv_k_m_per_n: f64, force_rate: &[f64; 3]) -> [[f64; 3]; 2] {
        let h = &self.hand_in_com;
        let d1 = [h.x.deriv(t), h.y.deriv(t), h.z.deriv(t)];
        let d1 = [0, 1, 2].map(|i| d1[i] + inv_k_m_per_n * force_rate[i]);
        let d2 = [h.x, h.y, h.z].map(|c| c.deriv2(t));
        [d1, d2]
    }

    /// Checks every number against its physical range (an untrusted file is checked here, once):
    /// counts at least 1; a contact duration in (0, 10] s with a finite, non-negative spread;
    /// the demonstrators' mass in (0, 500] kg and reach in (0, 3] m; hand-path coefficients,
    /// freemotion pose and shoulder within 100 m; force coefficients finite and within 1e7 N, the
    /// frequency in (0, 100] rad; targets finite (displacement within 100 m, angles within one
    /// turn); residuals finite and non-negative. The error names the condition and the field.
    pub fn validate(&self) -> Result<(), ProtoError> {
        self.check().map_err(|e| ProtoError::BadSkill { condition: self.condition.name(), cause: Box::new(e) })
    }

    fn check(&self) -> Result<(), ProtoError> {
        self.condition.validate()?;
        if self.n_pushes == 0 {
            return Err(ProtoError::NotPositive { field: "n_pushes", value: 0.0, max: f64::MAX });
        }
        if self.n_subjects == 0 {
            return Err(ProtoError::NotPositive { field: "n_subjects", value: 0.0, max: f64::MAX });
        }
        positive("duration_s.mean", self.duration_s.mean, 10.0)?;
        in_range("duration_s.std", self.duration_s.std, 0.0, 10.0)?;
        positive("human.mass_kg", self.human.mass_kg, 500.0)?;
        positive("human.arm_reach_m", self.human.arm_reach_m, 3.0)?;
        bounded("human.shoulder_in_com_m", &self.human.shoulder_in_com_m, 100.0)?;
        let h = &self.hand_in_com;
        for (field, c) in [("hand_in_com.x", &h.x), ("hand_in_com.y", &h.y), ("hand_in_com.z", &h.z)] {
            bounded(field, &c.coeffs, 100.0)?;
        }
        for r in h.rms_m {
            in_range("hand_in_com.rms_m", r, 0.0, 100.0)?;
        }
        let f = &self.force_in_com;
        for (field, c) in [("force_in_com.x", &f.x), ("force_in_com.y", &f.y), ("force_in_com.z", &f.z)] {
            bounded(field, &[c.a0, c.a[0], c.a[1], c.a[2], c.b[0], c.b[1], c.b[2]], 1e7)?;
            positive("force_in_com.w_rad", c.w_rad, 100.0)?;
        }
        for r in f.rms_n {
            in_range("force_in_com.rms_n", r, 0.0, 1e7)?;
        }
        bounded("freemotion_hand_in_com_m", &self.freemotion_hand_in_com_m, 100.0)?;
        bounded("targets.displacement_2s_m", &self.targets.displacement_2s_m, 100.0)?;
        in_range("targets.push_off_angle_deg", self.targets.push_off_angle_deg, -360.0, 360.0)?;
        in_range("targets.heading_deg", self.targets.heading_deg, -360.0, 360.0)?;
        if let Some(v) = self.targets.approach_speed_mps {
            positive("targets.approach_speed_mps", v, 20.0)?;
        }
        Ok(())
    }
}

/// The skill library: one [`ConditionSkill`] per condition, as written to `skills.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SkillLibrary {
    /// [`SKILL_LIBRARY_SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// Where the recordings came from (a folder, a description).
    pub source: String,
    /// Number of recordings the library was fitted from.
    pub n_recordings: usize,
    /// The analysis settings used, as `key = value` text (filter cut-off, thresholds, windows).
    pub settings: Vec<String>,
    /// One skill per condition.
    pub skills: Vec<ConditionSkill>,
}

impl SkillLibrary {
    /// The skill of `condition` (exact angle match within 1e-9 degrees), if present.
    pub fn get(&self, condition: &Condition) -> Option<&ConditionSkill> {
        self.skills.iter().find(|s| s.condition.same_as(condition, 1e-9))
    }
}

impl crate::Message for SkillLibrary {
    const WHAT: &'static str = "skill library";
    const SCHEMA_VERSION: u32 = SKILL_LIBRARY_SCHEMA_VERSION;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    /// At least one skill, every skill valid ([`ConditionSkill::validate`]), no condition twice.
    fn validate(&self) -> Result<(), ProtoError> {
        if self.skills.is_empty() {
            return Err(ProtoError::NoItems { what: "the skill library", items: "skills" });
        }
        for (i, s) in self.skills.iter().enumerate() {
            s.validate()?;
            if self.skills[..i].iter().any(|o| o.condition.same_as(&s.condition, 1e-9)) {
                return Err(ProtoError::Duplicate { what: "condition", name: s.condition.name() });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Message as _, Speed};

    pub(crate) fn sample_skill() -> ConditionSkill {
        let f = Fourier3 { a0: 1.0, a: [2.0, 0.5, 0.25], b: [0.1, 0.2, 0.3], w_rad: 3.0 };
        ConditionSkill {
            condition: Condition { speed: Speed::Walking, entry_deg: 0.0, exit_deg: 45.0 },
            n_pushes: 33,
            n_subjects: 11,
            hand_in_com: CubicPath {
                x: Cubic { coeffs: [0.3, -0.5, 0.1, 0.0] },
                y: Cubic { coeffs: [-0.4, 0.0, 0.0, 0.0] },
                z: Cubic { coeffs: [0.3, 0.0, 0.0, 0.0] },
                rms_m: [0.01; 3],
                n_samples: 1000,
            },
            force_in_com: FourierForce { x: f, y: f, z: f, rms_n: [1.0; 3], n_samples: 10000 },
            duration_s: MeanStd { mean: 0.35, std: 0.05 },
            freemotion_hand_in_com_m: [0.3, -0.4, 0.3],
            targets: SkillTargets {
                displacement_2s_m: [1.5, 1.2],
                push_off_angle_deg: 44.0,
                heading_deg: 40.0,
                approach_speed_mps: Some(1.3),
            },
            human: HumanBody { mass_kg: 70.0, shoulder_in_com_m: [0.0, -0.18, 0.35], arm_reach_m: 0.7 },
        }
    }

    #[test]
    fn evaluation_is_hand_plus_scaled_force() {
        let s = sample_skill();
        let t = 0.3;
        let p = s.xi_push(t, 0.002);
        let h = s.hand_in_com.eval(t);
        let f = s.force_in_com.eval(t);
        for i in 0..3 {
            assert!((p[i] - (h[i] + 0.002 * f[i])).abs() < 1e-15);
        }
        // Fourier by hand at t = 0: a0 + sum a_j.
        assert!((s.force_in_com.x.eval(0.0) - 3.75).abs() < 1e-12);
        // Cubic derivative by finite differences.
        let c = s.hand_in_com.x;
        let d = (c.eval(0.5 + 1e-6) - c.eval(0.5 - 1e-6)) / 2e-6;
        assert!((d - c.deriv(0.5)).abs() < 1e-8);
    }

    #[test]
    fn library_json_round_trip_and_rejects_bad_input() {
        let lib = SkillLibrary {
            schema_version: SKILL_LIBRARY_SCHEMA_VERSION,
            source: "test".into(),
            n_recordings: 33,
            settings: vec!["cutoff_hz = 6".into()],
            skills: vec![sample_skill()],
        };
        let text = lib.to_json_pretty();
        let back = SkillLibrary::from_json(text.as_bytes()).unwrap();
        assert_eq!(back, lib);
        assert!(back.get(&sample_skill().condition).is_some());

        let wrong_version = text.replacen("\"schema_version\": 1", "\"schema_version\": 99", 1);
        assert!(matches!(
            SkillLibrary::from_json(wrong_version.as_bytes()),
            Err(ProtoError::SchemaVersion { found: 99, .. })
        ));
        let err = SkillLibrary::from_json(b"{\"schema_version\": 1, \"source\": 3}").unwrap_err();
        assert!(err.to_string().contains("skill library"), "{err}");

        let mut broken = lib.clone();
        broken.skills[0].duration_s.mean = -1.0;
        let err = SkillLibrary::from_json(&broken.to_json()).unwrap_err();
        assert_eq!(err.to_string(), "skill walking-0-45: duration_s.mean = -1 must be positive and at most 10");
        for (field, breaks) in [
            ("human.arm_reach_m", (|s: &mut ConditionSkill| s.human.arm_reach_m = 0.0) as fn(&mut ConditionSkill)),
            ("human.mass_kg", |s| s.human.mass_kg = -70.0),
            ("force_in_com.w_rad", |s| s.force_in_com.y.w_rad = 0.0),
            ("force_in_com.z", |s| s.force_in_com.z.b[2] = f64::INFINITY),
            ("hand_in_com.x", |s| s.hand_in_com.x.coeffs[1] = f64::NAN),
        ] {
            let mut bad = lib.clone();
            breaks(&mut bad.skills[0]);
            // (JSON cannot carry NaN or infinity: such a file fails to decode; a value built in
            // memory is checked by the same validation.)
            let err = bad.validate().unwrap_err().to_string();
            assert!(err.starts_with("skill walking-0-45: ") && err.contains(field), "{field}: {err}");
        }
        let mut twice = lib.clone();
        twice.skills.push(sample_skill());
        let err = SkillLibrary::from_json(&twice.to_json()).unwrap_err().to_string();
        assert!(err.contains("condition \"walking-0-45\" appears more than once"), "{err}");
        let empty = SkillLibrary { skills: vec![], ..lib.clone() };
        assert!(SkillLibrary::from_json(&empty.to_json()).unwrap_err().to_string().contains("holds no skills"));

        let schema = <SkillLibrary as crate::Message>::schema();
        assert!(schema.to_string().contains("freemotion_hand_in_com_m"));
    }
}
