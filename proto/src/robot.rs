//! What the method needs to know of a robot, without its URDF: [`RobotSummary`]. The skill server
//! answers from it; retargeting (`pushoff_skill::retarget`) computes with it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::ProtoError;
use crate::error::positive;

/// How a robot's scenario is set up (`DESIGN.md` section 5).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum ScenarioProfile {
    /// The paper's reading (its section V: "average target locations, angles and heading values
    /// for each push from our motion capture study"): the humans' approach speeds and targets,
    /// unscaled. The default, so that Table III compares like for like.
    #[default]
    Paper,
    /// Approach speed and target displacement scaled by sqrt(s) (dynamic similarity).
    DynamicSimilarity,
}

impl std::str::FromStr for ScenarioProfile {
    type Err = ProtoError;

    fn from_str(s: &str) -> Result<Self, ProtoError> {
        match s {
            "paper" => Ok(ScenarioProfile::Paper),
            "dynamic-similarity" => Ok(ScenarioProfile::DynamicSimilarity),
            _ => Err(ProtoError::Unknown {
                what: "scenario profile",
                name: s.chars().take(crate::error::MAX_QUOTED_KEY_CHARS).collect(),
                known: "paper, dynamic-similarity".into(),
            }),
        }
    }
}

impl ScenarioProfile {
    /// The name in robot TOMLs and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            ScenarioProfile::Paper => "paper",
            ScenarioProfile::DynamicSimilarity => "dynamic-similarity",
        }
    }
}

/// How the skill's force term reaches the robot (the paper's IV-D and the alternative it
/// compares with).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum ForceModel {
    /// The paper's: the force displaces the impedance target, `xi_push = xi_hand + (1/k) F`, and
    /// the spring makes the force where the wall stops the hand.
    #[default]
    Offset,
    /// The alternative: the target follows the hand path alone and the controller adds the
    /// force as a separate feed-forward term, `Kp_x s (1/k) F` (the force the offset would
    /// make against a rigid wall, so theta keeps its meaning and its bounds).
    FeedForward,
}

impl ForceModel {
    /// The name in robot TOMLs, options and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            ForceModel::Offset => "offset",
            ForceModel::FeedForward => "feed-forward",
        }
    }
}

impl std::str::FromStr for ForceModel {
    type Err = ProtoError;

    fn from_str(s: &str) -> Result<Self, ProtoError> {
        match s {
            "offset" => Ok(ForceModel::Offset),
            "feed-forward" => Ok(ForceModel::FeedForward),
            _ => Err(ProtoError::Unknown {
                what: "force model",
                name: s.chars().take(crate::error::MAX_QUOTED_KEY_CHARS).collect(),
                known: "offset, feed-forward".into(),
            }),
        }
    }
}

/// A robot as the method sees it: name, mass, reach, Cartesian stiffness, skill bounds and
/// scenario settings. Built from a robot TOML and its URDF by `pushoff_sim::Robot`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RobotSummary {
    /// Robot name (a key chunk: 1-64 of a-z 0-9 _ -).
    pub name: String,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Reach of the pushing arm used for retargeting, m.
    pub reach_m: f64,
    /// Cartesian stiffness of the impedance controller, N/m.
    pub kp_x: f64,
    /// Upper bound of 1/k, m/N.
    pub inv_k_max: f64,
    /// Scenario profile.
    pub profile: ScenarioProfile,
    /// Approach speeds (walking, jogging) when the robot's TOML fixes them, m/s.
    pub approach_mps: [Option<f64>; 2],
    /// How the force term is executed.
    #[serde(default)]
    pub force_model: ForceModel,
}

impl RobotSummary {
    /// Checks the name and that mass, reach, stiffness, bound and speeds are positive and
    /// physically possible (mass at most 10 t, reach 10 m, stiffness 1e7 N/m, 1/k 1 m/N, speed
    /// 20 m/s).
    pub fn validate(&self) -> Result<(), ProtoError> {
        crate::keys::validate_robot_name(&self.name)?;
        positive("mass_kg", self.mass_kg, 1e4)?;
        positive("reach_m", self.reach_m, 10.0)?;
        positive("kp_x", self.kp_x, 1e7)?;
        positive("inv_k_max", self.inv_k_max, 1.0)?;
        for v in self.approach_mps.iter().flatten() {
            positive("approach speed", *v, 20.0)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_profile_and_force_model_names_are_quoted_once_with_the_known_ones() {
        let e = "human".parse::<ScenarioProfile>().unwrap_err().to_string();
        assert_eq!(e, "unknown scenario profile \"human\" (known: paper, dynamic-similarity)");
        let e = "push".parse::<ForceModel>().unwrap_err().to_string();
        assert_eq!(e, "unknown force model \"push\" (known: offset, feed-forward)");
        assert_eq!("feed-forward".parse::<ForceModel>().ok(), Some(ForceModel::FeedForward));
    }
}
