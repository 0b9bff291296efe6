//! Typed identities: a robot's name ([`RobotName`]), a campaign ([`CampaignId`]: robot and
//! condition), a campaign's step ([`Step`], [`StepId`]) and a trial ([`TrialId`]). Each has one
//! text form (`Display`) and one parser (`FromStr`) that checks it, and serde reads and writes
//! that text, so a malformed id is refused where it enters (a key, a message) and code past that
//! point holds only valid ones.
//!
//! | identity | text | example |
//! |---|---|---|
//! | robot name | 1-64 of `a-z 0-9 _ -` | `pushbot` |
//! | campaign | `{robot}/{condition}` | `pushbot/walking-0-45` |
//! | step | `copy-and-scale`, `design` or `run{k}` (k = 0, 1, ... without leading zeros) | `run2` |
//! | step id | `{robot}/{condition}/{step}` | `pushbot/walking-0-45/design` |
//! | trial | `{robot}/{condition}/{step}/{generation}/{index}` | `pushbot/walking-0-45/run0/3/2` |
//! | trial key chunk | `{step}~{generation}~{index}` | `run0~3~2` |

use std::borrow::Borrow;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::str::FromStr;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::MAX_QUOTED_KEY_CHARS;
use crate::{Condition, ProtoError};

/// The error for an identity that does not parse, quoting at most
/// [`MAX_QUOTED_KEY_CHARS`] characters of it.
fn bad(text: &str, why: &'static str) -> ProtoError {
    ProtoError::BadKey { key: text.chars().take(MAX_QUOTED_KEY_CHARS).collect(), why }
}

/// A robot's name, checked ([`crate::keys::validate_robot_name`]): 1 to 64 characters of `a-z`,
/// `0-9`, `_` and `-`, one key chunk.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct RobotName(String);

impl RobotName {
    /// The name, checked.
    pub fn new(name: impl Into<String>) -> Result<RobotName, ProtoError> {
        let name = name.into();
        crate::keys::validate_robot_name(&name)?;
        Ok(RobotName(name))
    }

    /// The name as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for RobotName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for RobotName {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RobotName::new(s)
    }
}

impl TryFrom<String> for RobotName {
    type Error = ProtoError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        RobotName::new(s)
    }
}

impl From<RobotName> for String {
    fn from(r: RobotName) -> String {
        r.0
    }
}

impl AsRef<str> for RobotName {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl Borrow<str> for RobotName {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl PartialEq<str> for RobotName {
    fn eq(&self, other: &str) -> bool {
        self.0 == other
    }
}

impl PartialEq<&str> for RobotName {
    fn eq(&self, other: &&str) -> bool {
        self.0 == *other
    }
}

impl PartialEq<String> for RobotName {
    fn eq(&self, other: &String) -> bool {
        &self.0 == other
    }
}

impl JsonSchema for RobotName {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "RobotName".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({ "type": "string", "pattern": "^[a-z0-9_-]{1,64}$" })
    }
}

/// The one text of a campaign: `{robot}/{condition}`, the condition by its name.
pub(crate) fn campaign_text(robot: &str, condition: &Condition) -> String {
    format!("{robot}/{}", condition.name())
}

/// One campaign: a robot at a condition, `{robot}/{condition}` (the condition by its name,
/// [`Condition::name`]). Equal, hashed and ordered by that text.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct CampaignId {
    robot: RobotName,
    condition: Condition,
    text: String,
}

impl CampaignId {
    /// The campaign of `robot` at `condition` (validated).
    pub fn new(robot: RobotName, condition: Condition) -> Result<CampaignId, ProtoError> {
        condition.validate()?;
        let text = campaign_text(robot.as_str(), &condition);
        Ok(CampaignId { robot, condition, text })
    }

    /// The robot.
    pub fn robot(&self) -> &RobotName {
        &self.robot
    }

    /// The condition.
    pub fn condition(&self) -> Condition {
        self.condition
    }

    /// The text, `{robot}/{condition}`.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Whether this is the campaign of `robot` at `condition` (as a message names them,
    /// unchecked).
    pub fn is_of(&self, robot: &str, condition: &Condition) -> bool {
        self.text == campaign_text(robot, condition)
    }

    /// The id of step `step` of this campaign.
    pub fn step(&self, step: Step) -> StepId {
        StepId { campaign: self.clone(), step }
    }
}

impl PartialEq for CampaignId {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

impl Eq for CampaignId {}

impl Hash for CampaignId {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.text.hash(state);
    }
}

impl PartialOrd for CampaignId {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for CampaignId {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.text.cmp(&other.text)
    }
}

impl Borrow<str> for CampaignId {
    fn borrow(&self) -> &str {
        &self.text
    }
}

impl fmt::Display for CampaignId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl FromStr for CampaignId {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (robot, condition) = s.split_once('/').ok_or_else(|| bad(s, "a campaign is ROBOT/CONDITION"))?;
        CampaignId::new(robot.parse()?, condition.parse()?)
    }
}

impl TryFrom<String> for CampaignId {
    type Error = ProtoError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<CampaignId> for String {
    fn from(c: CampaignId) -> String {
        c.text
    }
}

impl JsonSchema for CampaignId {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "CampaignId".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({ "type": "string" })
    }
}

/// A step of a campaign: the copy-and-scale rollout, the space-filling design, or CMA-ES run k.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Step {
    /// `copy-and-scale`.
    CopyAndScale,
    /// `design`.
    Design,
    /// `run{k}`: CMA-ES run k (0 the first, then one per restart).
    Run(u32),
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Step::CopyAndScale => f.write_str("copy-and-scale"),
            Step::Design => f.write_str("design"),
            Step::Run(k) => write!(f, "run{k}"),
        }
    }
}

impl FromStr for Step {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let why = "a step is copy-and-scale, design or run0, run1, ...";
        match s {
            "copy-and-scale" => Ok(Step::CopyAndScale),
            "design" => Ok(Step::Design),
            _ => {
                let k = s.strip_prefix("run").ok_or_else(|| bad(s, why))?;
                // One spelling per step: no sign, no leading zero.
                let canonical = k.bytes().all(|b| b.is_ascii_digit()) && (k == "0" || !k.starts_with('0'));
                let k: u32 = k.parse().ok().filter(|_| canonical).ok_or_else(|| bad(s, why))?;
                Ok(Step::Run(k))
            }
        }
    }
}

/// A campaign's step, `{robot}/{condition}/{step}`: what a trial id's `campaign` field holds.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct StepId {
    /// The campaign.
    pub campaign: CampaignId,
    /// The step.
    pub step: Step,
}

impl fmt::Display for StepId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.campaign, self.step)
    }
}

impl FromStr for StepId {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (campaign, step) = s.rsplit_once('/').ok_or_else(|| bad(s, "a campaign step is ROBOT/CONDITION/STEP"))?;
        Ok(StepId { campaign: campaign.parse()?, step: step.parse()? })
    }
}

impl TryFrom<String> for StepId {
    type Error = ProtoError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<StepId> for String {
    fn from(s: StepId) -> String {
        s.to_string()
    }
}

impl JsonSchema for StepId {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "StepId".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({ "type": "string" })
    }
}

/// Identifies a trial across processes: a candidate (campaign step, generation, index) of one
/// campaign. A re-issued trial keeps its id (and its theta). On the wire an object
/// `{"campaign": "{robot}/{condition}/{step}", "generation": g, "index": i}`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
pub struct TrialId {
    /// The candidate's campaign step, e.g. `pushbot/walking-0-45/run0`,
    /// `pushbot/walking-0-45/design` or `pushbot/walking-0-45/copy-and-scale`.
    pub campaign: StepId,
    /// Generation number (0-based) within the step.
    pub generation: u64,
    /// Index within the generation.
    pub index: usize,
}

impl TrialId {
    /// Trial `index` of generation `generation` of `step`.
    pub fn new(step: StepId, generation: u64, index: usize) -> TrialId {
        TrialId { campaign: step, generation, index }
    }

    /// The key chunk of this trial in outcome keys: `{step}~{generation}~{index}`.
    pub fn key_chunk(&self) -> String {
        format!("{}~{}~{}", self.campaign.step, self.generation, self.index)
    }

    /// The trial of `campaign` that key chunk `chunk` (`{step}~{generation}~{index}`) names.
    pub fn from_key_chunk(campaign: &CampaignId, chunk: &str) -> Result<TrialId, ProtoError> {
        let why = "a trial key chunk is STEP~GENERATION~INDEX";
        let [step, generation, index] = chunk.split('~').collect::<Vec<_>>()[..] else { return Err(bad(chunk, why)) };
        Ok(TrialId {
            campaign: campaign.step(step.parse()?),
            generation: number(generation).ok_or_else(|| bad(chunk, why))?,
            index: number(index).ok_or_else(|| bad(chunk, why))?,
        })
    }

    /// The campaign (`robot/condition`) this trial belongs to.
    pub fn campaign_id(&self) -> &CampaignId {
        &self.campaign.campaign
    }

    /// The robot the trial is for.
    pub fn robot(&self) -> &RobotName {
        self.campaign.campaign.robot()
    }

    /// The step the trial belongs to.
    pub fn step(&self) -> Step {
        self.campaign.step
    }
}

/// A whole number written in one way only (digits, no leading zero).
fn number<T: FromStr>(s: &str) -> Option<T> {
    let canonical = !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) && (s == "0" || !s.starts_with('0'));
    if canonical { s.parse().ok() } else { None }
}

impl fmt::Display for TrialId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}/{}", self.campaign, self.generation, self.index)
    }
}

impl FromStr for TrialId {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let why = "a trial is ROBOT/CONDITION/STEP/GENERATION/INDEX";
        let mut parts = s.rsplitn(3, '/');
        let (Some(index), Some(generation), Some(step)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad(s, why));
        };
        Ok(TrialId {
            campaign: step.parse()?,
            generation: number(generation).ok_or_else(|| bad(s, why))?,
            index: number(index).ok_or_else(|| bad(s, why))?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_identity_round_trips_through_its_one_text() {
        let trial: TrialId = "pushbot/walking-0-45/run12/3/2".parse().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(trial.robot(), "pushbot");
        assert_eq!(trial.campaign_id().as_str(), "pushbot/walking-0-45");
        assert_eq!(trial.step(), Step::Run(12));
        assert_eq!((trial.generation, trial.index), (3, 2));
        assert_eq!(trial.to_string(), "pushbot/walking-0-45/run12/3/2");
        assert_eq!(trial.key_chunk(), "run12~3~2");
        assert_eq!(TrialId::from_key_chunk(trial.campaign_id(), "run12~3~2").ok(), Some(trial.clone()));
        for step in ["copy-and-scale", "design", "run0", "run7"] {
            let s: Step = step.parse().unwrap_or_else(|e| panic!("{step}: {e}"));
            assert_eq!(s.to_string(), step);
        }
        // A condition is kept by its one name.
        let c: CampaignId = "ballbot/jogging-45-90.0".parse().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.to_string(), "ballbot/jogging-45-90");
        assert_eq!(c, "ballbot/jogging-45-90".parse().unwrap_or_else(|e| panic!("{e}")));
        let json = serde_json::to_string(&trial).unwrap_or_default();
        assert_eq!(json, r#"{"campaign":"pushbot/walking-0-45/run12","generation":3,"index":2}"#);
        assert_eq!(serde_json::from_str::<TrialId>(&json).ok(), Some(trial));
    }

    #[test]
    fn malformed_identities_are_refused_by_what_is_wrong() {
        for (text, names) in [("Pushbot", "robot name"), ("", "robot"), ("a/b", "robot name")] {
            let e = text.parse::<RobotName>().err().map(|e| e.to_string()).unwrap_or_default();
            assert!(e.contains(names), "{text:?}: {e}");
        }
        for (text, names) in [
            ("pushbot", "ROBOT/CONDITION"),
            ("pushbot/walking-0-95", "exit_deg"),
            ("pushbot/flying-0-45", "flying"),
            ("Push bot/walking-0-45", "robot name"),
        ] {
            let e = text.parse::<CampaignId>().err().map(|e| e.to_string()).unwrap_or_default();
            assert!(e.contains(names), "{text:?}: {e}");
        }
        for text in ["run", "run01", "run-1", "run+1", "runx", "Design", ""] {
            assert!(text.parse::<Step>().is_err(), "{text:?}");
        }
        for text in [
            "pushbot/walking-0-45/run0/3",
            "pushbot/walking-0-45/run0/03/2",
            "pushbot/walking-0-45/run0/3/-2",
            "pushbot/walking-0-45/jump/3/2",
            "pushbot/walking-0-45/3/2",
        ] {
            assert!(text.parse::<TrialId>().is_err(), "{text:?}");
        }
        let campaign: CampaignId = "pushbot/walking-0-45".parse().unwrap_or_else(|e| panic!("{e}"));
        for chunk in ["run0~3", "run0~3~2~1", "run0~x~2", "walk~3~2", "run0~3~02"] {
            assert!(TrialId::from_key_chunk(&campaign, chunk).is_err(), "{chunk:?}");
        }
        let bad_json = r#"{"campaign":"pushbot/walking-0-45/runaway","generation":3,"index":2}"#;
        let e = serde_json::from_str::<TrialId>(bad_json).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("step"), "{e}");
    }
}
