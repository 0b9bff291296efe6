//! The outcome of one rollout (a robot executing a skill with parameters theta = (phi, 1/k)).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::ProtoError;
use crate::condition::Condition;
use crate::error::{finite, in_range};

/// Version of [`RolloutOutcome`].
pub const OUTCOME_SCHEMA_VERSION: u32 = 3;

/// Reads an outcome's version, version 2 as [`OUTCOME_SCHEMA_VERSION`] (its fields differ only
/// in spelling, read under both); another stays as found, for the version check to name.
fn read_outcome_version<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = <u32 as serde::Deserialize>::deserialize(d)?;
    Ok(if v == 2 { OUTCOME_SCHEMA_VERSION } else { v })
}

/// Total cost given to a rollout that failed (no contact, fell over, numerical blow-up). It is
/// finite so CMA-ES can rank it, and larger than any cost a real push reaches.
pub const FAILED_ROLLOUT_COST: f64 = 1.0e4;

/// Cost weights of the paper's IV-D: `c_t = w_p c_p + w_a c_a + w_h c_h`.
pub const COST_WEIGHTS: [f64; 3] = [100.0, 0.01, 1.0];

/// Largest |phi| of any robot, degrees (the paper's bound).
pub const PHI_MAX_DEG: f64 = 90.0;

/// What a rollout achieved, with the paper's costs (evaluated from first contact t_c).
///
/// A failed rollout (no contact, fell over, blew up) has `cost_total` =
/// [`FAILED_ROLLOUT_COST`], its flags set, and no cost terms (`null` in JSON): what was not
/// measured is absent, never NaN, so every outcome decodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RolloutOutcome {
    /// [`OUTCOME_SCHEMA_VERSION`]; an outcome of version 2 (the impulses spelled `impulse_ns`
    /// and `other_impulse_ns`) is read as version 3, wherever it is embedded.
    #[serde(deserialize_with = "read_outcome_version")]
    pub schema_version: u32,
    /// Robot name.
    pub robot: String,
    /// Condition.
    pub condition: Condition,
    /// Pushing angle phi, degrees.
    pub phi_deg: f64,
    /// Inverse stiffness 1/k, m/N.
    pub inv_k: f64,
    /// Total cost c_t (or [`FAILED_ROLLOUT_COST`]); always finite.
    pub cost_total: f64,
    /// c_p: horizontal CoM distance from the target at t_c + 2 s, m.
    pub cost_position: Option<f64>,
    /// c_a: sum over 240 Hz samples in [t_c, t_c + 2 s] of |CoM velocity angle - target|, degrees.
    pub cost_angle: Option<f64>,
    /// c_h: |heading - target heading| at t_c + 2 s, degrees.
    pub cost_heading: Option<f64>,
    /// Position error e_p (= c_p), m.
    pub pos_error_m: Option<f64>,
    /// Impulse J of the hand-wall contact, N s (newton-seconds; read also as `impulse_ns`, its
    /// spelling in outcome schema version 2).
    #[serde(alias = "impulse_ns")]
    pub impulse_n_s: f64,
    /// Peak hand-wall contact force F+, N: the largest mean over 1/240 s windows (the paper's
    /// simulator rate), so that one-step impact spikes of the 1 kHz rigid contact do not
    /// dominate it.
    pub max_force_n: f64,
    /// Impulse of every other contact of the robot with the wall (its body, its ball, its other
    /// links bumping into it), N s; not part of J.
    #[serde(default, alias = "other_impulse_ns")]
    pub other_impulse_n_s: f64,
    /// Total time the hand touched the wall, s.
    pub contact_duration_s: f64,
    /// Whether the robot touched the wall at all.
    pub contact: bool,
    /// Whether it fell over.
    pub fell: bool,
    /// Whether the simulation blew up (NaN, absurd speeds).
    pub blew_up: bool,
    /// Time of first contact from the start, s.
    pub first_contact_s: Option<f64>,
    /// Simulation steps run.
    pub steps: u64,
    /// The push's time exponent the rollout ran with, when its trial gave one (absent: the
    /// robot's own); an agent echoes the trial's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_exponent: Option<f64>,
}

impl RolloutOutcome {
    /// The outcome of a rollout that produced nothing usable (no cost terms, total
    /// [`FAILED_ROLLOUT_COST`], no contact); callers set what they did measure and the flags.
    pub fn failed(robot: &str, condition: Condition, phi_deg: f64, inv_k: f64) -> RolloutOutcome {
        RolloutOutcome {
            schema_version: OUTCOME_SCHEMA_VERSION,
            robot: robot.to_owned(),
            condition,
            phi_deg,
            inv_k,
            cost_total: FAILED_ROLLOUT_COST,
            cost_position: None,
            cost_angle: None,
            cost_heading: None,
            pos_error_m: None,
            impulse_n_s: 0.0,
            max_force_n: 0.0,
            other_impulse_n_s: 0.0,
            contact_duration_s: 0.0,
            contact: false,
            fell: false,
            blew_up: false,
            first_contact_s: None,
            steps: 0,
            time_exponent: None,
        }
    }

    /// True when none of the failure flags is set.
    pub fn succeeded(&self) -> bool {
        self.contact && !self.fell && !self.blew_up
    }

    /// Why a rollout failed, in a few words (`None` for one that succeeded).
    pub fn failure(&self) -> Option<&'static str> {
        if self.blew_up {
            Some("the simulation blew up")
        } else if self.fell {
            Some("the robot fell")
        } else if !self.contact && self.other_impulse_n_s > 0.0 {
            Some("another link met the wall before the hand")
        } else if !self.contact {
            Some("nothing touched the wall")
        } else {
            None
        }
    }

    /// The objective `w_p c_p + w_a c_a + w_h c_h` of this outcome with `weights` (the
    /// paper's [`COST_WEIGHTS`] give `cost_total`), at most [`FAILED_ROLLOUT_COST`]; a failed
    /// rollout's is its `cost_total`.
    pub fn objective(&self, weights: &[f64; 3]) -> f64 {
        if *weights == COST_WEIGHTS {
            return self.cost_total;
        }
        let f = match (self.cost_position, self.cost_angle, self.cost_heading) {
            (Some(p), Some(a), Some(h)) => weights[0] * p + weights[1] * a + weights[2] * h,
            _ => self.cost_total,
        };
        if f.is_finite() { f.min(FAILED_ROLLOUT_COST) } else { FAILED_ROLLOUT_COST }
    }

    /// The position error, or [`f64::NAN`] for a rollout that has none (for tables and sums).
    pub fn pos_error_or_nan(&self) -> f64 {
        self.pos_error_m.unwrap_or(f64::NAN)
    }
}

impl crate::Message for RolloutOutcome {
    const WHAT: &'static str = "rollout outcome";
    const SCHEMA_VERSION: u32 = OUTCOME_SCHEMA_VERSION;
    /// Version 2 spelled the impulses `impulse_ns` and `other_impulse_ns` (read as such).
    const OLDEST_SCHEMA_VERSION: u32 = 2;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    /// A valid robot name and condition; phi in [-90, 90] degrees and 1/k in [0, 1] m/N; a
    /// finite, non-negative `cost_total` at most [`FAILED_ROLLOUT_COST`]; cost terms, impulse,
    /// force and times finite and non-negative where present.
    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_robot_name(&self.robot)?;
        self.condition.validate()?;
        in_range("phi_deg", self.phi_deg, -PHI_MAX_DEG, PHI_MAX_DEG)?;
        in_range("inv_k", self.inv_k, 0.0, 1.0)?;
        in_range("cost_total", self.cost_total, 0.0, FAILED_ROLLOUT_COST)?;
        if let Some(e) = self.time_exponent {
            in_range("time_exponent", e, 0.0, crate::TIME_EXPONENT_MAX)?;
        }
        for (field, v) in [
            ("cost_position", self.cost_position),
            ("cost_angle", self.cost_angle),
            ("cost_heading", self.cost_heading),
            ("pos_error_m", self.pos_error_m),
            ("first_contact_s", self.first_contact_s),
        ] {
            if let Some(v) = v {
                in_range(field, v, 0.0, f64::MAX)?;
            }
        }
        for (field, v) in [
            ("impulse_n_s", self.impulse_n_s),
            ("max_force_n", self.max_force_n),
            ("other_impulse_n_s", self.other_impulse_n_s),
            ("contact_duration_s", self.contact_duration_s),
        ] {
            finite(field, v)?;
            in_range(field, v, 0.0, f64::MAX)?;
        }
        if self.contact != self.first_contact_s.is_some() {
            return Err(ProtoError::Inconsistent {
                what: "rollout outcome",
                field: "first_contact_s",
                why: "must be given exactly when contact is true",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Message as _;

    #[test]
    fn a_failed_outcome_round_trips_through_json() {
        let c: Condition = "jogging-45-90".parse().unwrap();
        let failed = RolloutOutcome { steps: 3001, ..RolloutOutcome::failed("ballbot", c, 90.0, 0.001) };
        let json = failed.to_json();
        assert!(String::from_utf8_lossy(&json).contains("\"cost_position\":null"));
        assert_eq!(RolloutOutcome::from_json(&json).unwrap(), failed);
        let mut bad = failed.clone();
        bad.cost_total = f64::NAN;
        let e = RolloutOutcome::from_json(&bad.to_json()).unwrap_err().to_string();
        assert!(e.contains("rollout outcome") || e.contains("cost_total"), "{e}");
        bad.cost_total = -1.0;
        assert!(RolloutOutcome::from_json(&bad.to_json()).unwrap_err().to_string().contains("cost_total = -1"));
    }

    /// Why a rollout failed: the flags in the order they decide (a blow-up before a fall
    /// before no contact), and none for one that pushed.
    #[test]
    fn a_failure_is_said_by_its_first_flag() {
        let c: Condition = "walking-0-45".parse().unwrap();
        let none = RolloutOutcome::failed("pushbot", c, 0.0, 0.001);
        assert_eq!(none.failure(), Some("nothing touched the wall"));
        let bumped = RolloutOutcome { other_impulse_n_s: 0.2, ..none.clone() };
        assert_eq!(bumped.failure(), Some("another link met the wall before the hand"));
        let fell = RolloutOutcome { fell: true, ..bumped.clone() };
        assert_eq!(fell.failure(), Some("the robot fell"));
        assert_eq!(RolloutOutcome { blew_up: true, ..fell.clone() }.failure(), Some("the simulation blew up"));
        let pushed = RolloutOutcome { contact: true, ..bumped };
        assert!(pushed.succeeded());
        assert_eq!(pushed.failure(), None);
        assert_eq!(RolloutOutcome { contact: true, ..fell }.failure(), Some("the robot fell"));
    }
}
