//! Answers of the skill service (`DESIGN.md` section 8): what a query on
//! `{prefix}/skill/{robot}/{speed}/{entry}/{exit}` gets back, as JSON.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{MAX_QUOTED_KEY_CHARS, in_range};
use crate::{Condition, ConditionSkill, ProtoError};

/// Schema version of [`SkillAnswer`] and [`ErrorAnswer`].
pub const ANSWER_SCHEMA_VERSION: u32 = 3;

/// One study condition in a blend, with its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BlendPart {
    /// A condition of the study grid.
    pub condition: Condition,
    /// Its weight (the weights of a blend sum to 1).
    pub weight: f64,
}

/// Where a robot's theta comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum ThetaSource {
    /// phi = 0 and 1/k by dynamic similarity (not optimised).
    CopyAndScale,
    /// The best theta a CMA-ES campaign found so far.
    Optimised,
    /// Blended from the thetas of neighbouring grid conditions (an off-grid query).
    Interpolated,
}

impl ThetaSource {
    /// The name on the wire (`copy-and-scale`, `optimised`, `interpolated`).
    pub fn as_str(self) -> &'static str {
        match self {
            ThetaSource::CopyAndScale => "copy-and-scale",
            ThetaSource::Optimised => "optimised",
            ThetaSource::Interpolated => "interpolated",
        }
    }
}

impl std::fmt::Display for ThetaSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The robot's skill parameters theta = (phi, 1/k) for a condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Theta {
    /// Rotation of the push about the shoulder's vertical, degrees.
    pub phi_deg: f64,
    /// Inverse stiffness of the force term, m/N.
    pub inv_k: f64,
    /// The total cost c_t of theta's best rollout, when one was simulated.
    pub cost_total: Option<f64>,
    /// Rollouts spent on finding it (0: not optimised).
    pub evaluations: u64,
    /// Where it comes from.
    pub source: ThetaSource,
    /// The push's time exponent e (duration = human mean x s^e) when it was tuned with theta (a
    /// run with `--time-exponent`); absent: the robot's own (`RobotSummary::time_exponent`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_exponent: Option<f64>,
}

impl Theta {
    /// Checks phi in [-90, 90] degrees, 1/k in [0, `inv_k_max`], the time exponent in [0, 2]
    /// and a finite non-negative cost.
    pub fn validate(&self, inv_k_max: f64) -> Result<(), ProtoError> {
        in_range("theta.phi_deg", self.phi_deg, -crate::PHI_MAX_DEG, crate::PHI_MAX_DEG)?;
        in_range("theta.inv_k", self.inv_k, 0.0, inv_k_max)?;
        if let Some(e) = self.time_exponent {
            in_range("theta.time_exponent", e, 0.0, crate::TIME_EXPONENT_MAX)?;
        }
        if let Some(c) = self.cost_total {
            in_range("theta.cost_total", c, 0.0, crate::FAILED_ROLLOUT_COST)?;
        }
        Ok(())
    }
}

/// The answer to a skill query.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SkillAnswer {
    /// [`ANSWER_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The robot asked for (`human` for the unretargeted model).
    pub robot: String,
    /// The condition asked for (for a speed in m/s, the speed class weighted most).
    pub condition: Condition,
    /// The approach speed asked for, m/s, when the key gave one instead of a speed class: the
    /// walking and jogging skills are blended by their measured human approach speeds (the
    /// skill's `targets.approach_speed_mps` is then this speed).
    #[serde(default)]
    pub speed_mps: Option<f64>,
    /// False when the condition is one of the study grid's; true when the answer blends the
    /// neighbouring grid conditions listed in `blend`.
    pub interpolated: bool,
    /// True when a speed in m/s lies outside the study's measured approach speeds of the
    /// condition: the nearest speed's skill answers.
    #[serde(default)]
    pub extrapolated: bool,
    /// The grid conditions used, with weights summing to 1.
    pub blend: Vec<BlendPart>,
    /// The human skill (hand path and force in the CoM frame, targets), blended when
    /// interpolated: hand-path cubics, durations and targets blend exactly (linear in their
    /// coefficients); the force profile is the weighted mean of the parts' curves, refitted.
    pub skill: ConditionSkill,
    /// The robot's theta (absent for `human`), blended like the skill.
    pub theta: Option<Theta>,
    /// Increases every time the server's answer for this robot changes.
    pub revision: u64,
}

impl crate::Message for SkillAnswer {
    const WHAT: &'static str = "skill answer";
    const SCHEMA_VERSION: u32 = ANSWER_SCHEMA_VERSION;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }

    fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_robot_name(&self.robot)?;
        self.condition.validate()?;
        self.skill.validate()?;
        if let Some(v) = self.speed_mps {
            crate::SpeedQuery::mps(v)?;
        }
        if let Some(t) = &self.theta {
            t.validate(1.0)?;
        }
        Ok(())
    }
}

/// An error reply: what was wrong with the query.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ErrorAnswer {
    /// [`ANSWER_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The key that was asked (its first 200 characters).
    pub key: String,
    /// What was wrong, in words.
    pub error: String,
}

impl ErrorAnswer {
    /// The error reply to `key` (cut at 200 characters: a long key is not sent back whole).
    pub fn new(key: &str, error: impl Into<String>) -> ErrorAnswer {
        let key = if key.chars().count() > MAX_QUOTED_KEY_CHARS {
            key.chars().take(MAX_QUOTED_KEY_CHARS).collect()
        } else {
            key.to_owned()
        };
        ErrorAnswer { schema_version: ANSWER_SCHEMA_VERSION, key, error: error.into() }
    }
}

impl crate::Message for ErrorAnswer {
    const WHAT: &'static str = "error answer";
    const SCHEMA_VERSION: u32 = ANSWER_SCHEMA_VERSION;

    fn schema_version(&self) -> u32 {
        self.schema_version
    }
}
