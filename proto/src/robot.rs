//! What the method needs to know of a robot, without its URDF: [`RobotSummary`]. The skill server
//! answers from it; retargeting (`pushoff_skill::retarget`) computes with it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::ProtoError;
use crate::error::{in_range, positive};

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

impl ScenarioProfile {
    /// Every profile with its name in robot TOMLs, options and tables.
    pub const NAMES: [(&'static str, ScenarioProfile); 2] =
        [("paper", ScenarioProfile::Paper), ("dynamic-similarity", ScenarioProfile::DynamicSimilarity)];

    /// The name in robot TOMLs and tables.
    pub fn as_str(self) -> &'static str {
        name_of(&Self::NAMES, self)
    }
}

impl std::str::FromStr for ScenarioProfile {
    type Err = ProtoError;

    fn from_str(s: &str) -> Result<Self, ProtoError> {
        parse_named(s, "scenario profile", &Self::NAMES)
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
    /// Every force model with its name in robot TOMLs, options and tables.
    pub const NAMES: [(&'static str, ForceModel); 2] =
        [("offset", ForceModel::Offset), ("feed-forward", ForceModel::FeedForward)];

    /// The name in robot TOMLs, options and tables.
    pub fn as_str(self) -> &'static str {
        name_of(&Self::NAMES, self)
    }
}

impl std::str::FromStr for ForceModel {
    type Err = ProtoError;

    fn from_str(s: &str) -> Result<Self, ProtoError> {
        parse_named(s, "force model", &Self::NAMES)
    }
}

/// The name of `value` in `names`.
pub(crate) fn name_of<T: Copy + PartialEq>(names: &[(&'static str, T)], value: T) -> &'static str {
    names.iter().find(|(_, v)| *v == value).map_or("", |(n, _)| n)
}

/// The value named `s` in `names`, or an error naming `what` was asked for and the known names
/// (`s` quoted at most [`crate::error::MAX_QUOTED_KEY_CHARS`] characters long).
pub(crate) fn parse_named<T: Copy>(s: &str, what: &'static str, names: &[(&'static str, T)]) -> Result<T, ProtoError> {
    names.iter().find(|(n, _)| *n == s).map(|(_, v)| *v).ok_or_else(|| ProtoError::Unknown {
        what,
        name: s.chars().take(crate::error::MAX_QUOTED_KEY_CHARS).collect(),
        known: names.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
    })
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
    /// The push's duration is the human mean times `s^time_exponent` (s = robot reach / human
    /// reach): 0.5, the default, is dynamic similarity of time (t ~ sqrt(L)); 0 keeps the
    /// human's duration; 1 scales it like a length. In [0, 2].
    #[serde(default = "default_time_exponent")]
    pub time_exponent: f64,
    /// The URDF link the pushing arm is mounted on (its base), whose frame the impedance
    /// controller is commanded in. Absent in summaries written before trajectories were served.
    #[serde(default)]
    pub base_link: Option<String>,
    /// The shoulder frame's origin (the arm's first joint at q = 0) in the base link's frame, m.
    /// Absent in summaries written before trajectories were served.
    #[serde(default)]
    pub shoulder_in_base_m: Option<[f64; 3]>,
}

/// The default [`RobotSummary::time_exponent`]: dynamic similarity of time.
pub const DEFAULT_TIME_EXPONENT: f64 = 0.5;

/// The largest [`RobotSummary::time_exponent`] (the least is 0).
pub const TIME_EXPONENT_MAX: f64 = 2.0;

fn default_time_exponent() -> f64 {
    DEFAULT_TIME_EXPONENT
}

impl RobotSummary {
    /// Checks the name, that the time exponent is in [0, 2], and that mass, reach, stiffness,
    /// bound and speeds are positive and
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
        in_range("time_exponent", self.time_exponent, 0.0, TIME_EXPONENT_MAX)?;
        if let Some(s) = &self.shoulder_in_base_m {
            crate::error::bounded("shoulder_in_base_m", s, 100.0)?;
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

    #[test]
    fn name_tables_agree_with_the_wire_names_and_parse_back() {
        for (name, p) in ScenarioProfile::NAMES {
            assert_eq!(serde_json::to_string(&p).unwrap(), format!("\"{name}\""));
            assert_eq!((p.as_str(), name.parse::<ScenarioProfile>().ok()), (name, Some(p)));
        }
        for (name, m) in ForceModel::NAMES {
            assert_eq!(serde_json::to_string(&m).unwrap(), format!("\"{name}\""));
            assert_eq!((m.as_str(), name.parse::<ForceModel>().ok()), (name, Some(m)));
        }
    }
}
