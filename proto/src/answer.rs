//! Answers of the skill service (`DESIGN.md` section 8): what a query on
//! `{prefix}/skill/{robot}/{speed}/{entry}/{exit}` gets back, as JSON.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{Condition, ConditionSkill, ProtoError};

/// Schema version of [`SkillAnswer`] and [`ErrorAnswer`].
pub const ANSWER_SCHEMA_VERSION: u32 = 1;

/// One study condition in a blend, with its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BlendPart {
    /// A condition of the study grid.
    pub condition: Condition,
    /// Its weight (the weights of a blend sum to 1).
    pub weight: f64,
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
    /// Where it comes from: `copy-and-scale` (phi = 0, 1/k by dynamic similarity) or
    /// `optimised` (CMA-ES).
    pub source: String,
}

/// The answer to a skill query.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SkillAnswer {
    /// [`ANSWER_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The robot asked for (`human` for the unretargeted model).
    pub robot: String,
    /// The condition asked for.
    pub condition: Condition,
    /// False when the condition is one of the study grid's; true when the answer blends the
    /// neighbouring grid conditions listed in `blend`.
    pub interpolated: bool,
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

/// An error reply: what was wrong with the query.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ErrorAnswer {
    /// [`ANSWER_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The key that was asked.
    pub key: String,
    /// What was wrong, in words.
    pub error: String,
}

impl SkillAnswer {
    /// Reads an answer, checking its schema version.
    pub fn from_json(text: &[u8]) -> Result<SkillAnswer, ProtoError> {
        let a: SkillAnswer = serde_json::from_slice(text)
            .map_err(|e| ProtoError::Json { what: "skill answer", message: e.to_string() })?;
        if a.schema_version != ANSWER_SCHEMA_VERSION {
            return Err(ProtoError::SchemaVersion {
                what: "skill answer",
                found: a.schema_version,
                expected: ANSWER_SCHEMA_VERSION,
            });
        }
        Ok(a)
    }
}
