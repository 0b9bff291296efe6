//! Zenoh key expressions of the service (`DESIGN.md` section 8), built and parsed in one place.
//!
//! - `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`: the queryable answering a skill (and the
//!   publications of improved skills).
//! - `{prefix}/campaign/{robot}/{condition}`: a campaign's status (queryable and publications).
//! - `{prefix}/lease/{robot}`: the lease queryable (`*` for any robot the request lists).
//! - `{prefix}/outcome/{robot}/{condition}/{trial}`: where agents put outcomes.
//! - `{prefix}/agent/{agent}`: an agent's liveliness token.
//! - `{prefix}/robot/{name}`: a robot's files.
//! - `{prefix}/status`: the server's status.
//! - `{prefix}/trajectory/{robot}/{speed}/{entry}/{exit}`: the queryable answering the pushing
//!   trajectory a robot executes (selector parameters `rate_hz`, `frame`: [`crate::TrajectoryParams`]).
//!
//! `{speed}` is `walking`, `jogging` (or `running`) or an approach speed in m/s ([`SpeedQuery`]).
//!
//! The prefix is configurable (default [`DEFAULT_PREFIX`]). A key that arrives from the network is
//! untrusted: [`parse_skill_key`] says exactly what is wrong with it.

use crate::{Condition, ProtoError, Speed, SpeedQuery};

/// The default key prefix.
pub const DEFAULT_PREFIX: &str = "pushoff";

/// Longest key accepted from the network, bytes.
pub const MAX_KEY_BYTES: usize = 1024;

/// The robot name of the unretargeted human model.
pub const HUMAN: &str = "human";

/// Checks a robot name: 1 to 64 characters of `a-z`, `0-9`, `_` and `-` (a single key chunk).
pub fn validate_robot_name(name: &str) -> Result<(), ProtoError> {
    if name.is_empty() {
        return Err(ProtoError::Empty { field: "robot" });
    }
    let ok = name.len() <= 64
        && name.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(ProtoError::BadKey { key: name.to_owned(), why: "a robot name is 1-64 characters of a-z 0-9 _ -" })
    }
}

/// Checks an agent id: 1 to 64 characters of `A-Z`, `a-z`, `0-9`, `_`, `-` and `.` (a single
/// key chunk, e.g. a host name with a number).
pub fn validate_agent_id(id: &str) -> Result<(), ProtoError> {
    if id.is_empty() {
        return Err(ProtoError::Empty { field: "agent" });
    }
    let ok = id.len() <= 64 && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.');
    if ok {
        Ok(())
    } else {
        Err(ProtoError::BadKey { key: id.to_owned(), why: "an agent id is 1-64 of A-Z a-z 0-9 _ - ." })
    }
}

/// True when `key` holds a Zenoh wildcard (`*`, `**` or `$*`).
pub fn is_wildcard(key: &str) -> bool {
    key.contains('*')
}

/// The key of a skill: `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`.
pub fn skill_key(prefix: &str, robot: &str, condition: &Condition) -> String {
    ConditionKey::Skill.key(prefix, robot, SpeedQuery::Class(condition.speed), condition.entry_deg, condition.exit_deg)
}

/// The key expression of every skill: `{prefix}/skill/**`.
pub fn skill_key_expr(prefix: &str) -> String {
    ConditionKey::Skill.key_expr(prefix)
}

/// The key expression of every skill of one robot: `{prefix}/skill/{robot}/**`.
pub fn robot_skills_key_expr(prefix: &str, robot: &str) -> String {
    format!("{prefix}/skill/{robot}/**")
}

/// The key of a campaign's status: `{prefix}/campaign/{robot}/{condition}`.
pub fn campaign_key(prefix: &str, robot: &str, condition: &Condition) -> String {
    format!("{prefix}/campaign/{robot}/{condition}")
}

/// The key expression of every campaign: `{prefix}/campaign/**`.
pub fn campaign_key_expr(prefix: &str) -> String {
    format!("{prefix}/campaign/**")
}

/// The key expression of every campaign of one robot: `{prefix}/campaign/{robot}/**`.
pub fn robot_campaigns_key_expr(prefix: &str, robot: &str) -> String {
    format!("{prefix}/campaign/{robot}/**")
}

/// The lease queryable's key for `robot` (`*`: any).
pub fn lease_key(prefix: &str, robot: &str) -> String {
    format!("{prefix}/lease/{robot}")
}

/// The key expression of the lease queryable: `{prefix}/lease/*`.
pub fn lease_key_expr(prefix: &str) -> String {
    format!("{prefix}/lease/*")
}

/// The robot a lease key asks for (`None` for `*`: any of the request's robots).
pub fn parse_lease_key(prefix: &str, key: &str) -> Result<Option<crate::RobotName>, ProtoError> {
    let robot =
        key.strip_prefix(prefix).and_then(|r| r.strip_prefix("/lease/")).filter(|r| !r.contains('/')).ok_or_else(
            || ProtoError::BadKey { key: key.to_owned(), why: "expected PREFIX/lease/ROBOT or PREFIX/lease/*" },
        )?;
    if robot == "*" {
        return Ok(None);
    }
    Ok(Some(robot.parse()?))
}

/// The key an outcome of `trial` is put on: `{prefix}/outcome/{robot}/{condition}/{trial}`, the
/// trial as its key chunk `{step}~{generation}~{index}` ([`crate::TrialId::key_chunk`]).
pub fn outcome_key(prefix: &str, trial: &crate::TrialId) -> String {
    format!("{prefix}/outcome/{}/{}", trial.campaign_id(), trial.key_chunk())
}

/// The key expression of every outcome: `{prefix}/outcome/**`.
pub fn outcome_key_expr(prefix: &str) -> String {
    format!("{prefix}/outcome/**")
}

/// The trial an outcome key names (its robot, condition and key chunk, each checked).
pub fn parse_outcome_key(prefix: &str, key: &str) -> Result<crate::TrialId, ProtoError> {
    let bad = |why| ProtoError::BadKey { key: key.to_owned(), why };
    let rest = key
        .strip_prefix(prefix)
        .and_then(|r| r.strip_prefix("/outcome/"))
        .ok_or_else(|| bad("expected PREFIX/outcome/ROBOT/CONDITION/TRIAL"))?;
    let parts: Vec<&str> = rest.split('/').collect();
    let [robot, condition, trial] = parts[..] else { return Err(bad("expected PREFIX/outcome/ROBOT/CONDITION/TRIAL")) };
    let campaign = crate::CampaignId::new(robot.parse()?, condition.parse()?)?;
    crate::TrialId::from_key_chunk(&campaign, trial)
}

/// An agent's liveliness token: `{prefix}/agent/{agent}`.
pub fn agent_key(prefix: &str, agent: &str) -> String {
    format!("{prefix}/agent/{agent}")
}

/// The key expression of every agent token: `{prefix}/agent/*`.
pub fn agent_key_expr(prefix: &str) -> String {
    format!("{prefix}/agent/*")
}

/// The agent of an agent token's key.
pub fn parse_agent_key(prefix: &str, key: &str) -> Result<String, ProtoError> {
    let id = key
        .strip_prefix(prefix)
        .and_then(|r| r.strip_prefix("/agent/"))
        .ok_or_else(|| ProtoError::BadKey { key: key.to_owned(), why: "expected PREFIX/agent/AGENT" })?;
    validate_agent_id(id)?;
    Ok(id.to_owned())
}

/// A robot's files: `{prefix}/robot/{name}`.
pub fn robot_key(prefix: &str, name: &str) -> String {
    format!("{prefix}/robot/{name}")
}

/// The key expression of every robot's files: `{prefix}/robot/*`.
pub fn robot_key_expr(prefix: &str) -> String {
    format!("{prefix}/robot/*")
}

/// The server's status: `{prefix}/status`.
pub fn status_key(prefix: &str) -> String {
    format!("{prefix}/status")
}

/// What a skill or trajectory key asks for: a robot, a speed (a class or m/s) and two angles.
#[derive(Debug, Clone, PartialEq)]
pub struct SkillRequest {
    /// Robot name (or [`HUMAN`]).
    pub robot: String,
    /// The speed asked for.
    pub speed: SpeedQuery,
    /// Entry angle, degrees, in [0, 90] (any value, not only the study grid's).
    pub entry_deg: f64,
    /// Exit angle, degrees, in [0, 90].
    pub exit_deg: f64,
}

impl SkillRequest {
    /// The request's angles at the speed class `speed`.
    pub fn condition_at(&self, speed: Speed) -> Condition {
        Condition { speed, entry_deg: self.entry_deg, exit_deg: self.exit_deg }
    }

    /// The condition asked for, when the key names a speed class (`None` for a speed in m/s).
    pub fn condition(&self) -> Option<Condition> {
        match self.speed {
            SpeedQuery::Class(s) => Some(self.condition_at(s)),
            SpeedQuery::Mps(_) => None,
        }
    }
}

/// The two kinds of key that name a robot, a speed and two angles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConditionKey {
    /// `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`.
    Skill,
    /// `{prefix}/trajectory/{robot}/{speed}/{entry}/{exit}`.
    Trajectory,
}

impl ConditionKey {
    /// The key's second chunk (`skill`, `trajectory`).
    pub fn chunk(self) -> &'static str {
        match self {
            ConditionKey::Skill => "skill",
            ConditionKey::Trajectory => "trajectory",
        }
    }

    fn shape(self) -> &'static str {
        match self {
            ConditionKey::Skill => {
                "expected PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT, e.g. pushoff/skill/ballbot/walking/0/45"
            }
            ConditionKey::Trajectory => {
                "expected PREFIX/trajectory/ROBOT/SPEED/ENTRY/EXIT, e.g. pushoff/trajectory/ballbot/1.6/0/45"
            }
        }
    }

    /// The key of `robot` at `speed`, `entry_deg`, `exit_deg`.
    pub fn key(self, prefix: &str, robot: &str, speed: SpeedQuery, entry_deg: f64, exit_deg: f64) -> String {
        let (entry, exit) = (crate::condition::fmt_angle(entry_deg), crate::condition::fmt_angle(exit_deg));
        format!("{prefix}/{}/{robot}/{speed}/{entry}/{exit}", self.chunk())
    }

    /// The key expression of every key of this kind: `{prefix}/{chunk}/**`.
    pub fn key_expr(self, prefix: &str) -> String {
        format!("{prefix}/{}/**", self.chunk())
    }

    /// Parses `{prefix}/{chunk}/{robot}/{speed}/{entry}/{exit}`, validating every part.
    pub fn parse(self, prefix: &str, key: &str) -> Result<SkillRequest, ProtoError> {
        let bad = |why| ProtoError::BadKey { key: key.to_owned(), why };
        if key.len() > MAX_KEY_BYTES {
            return Err(bad("longer than 1024 bytes"));
        }
        let rest = key
            .strip_prefix(prefix)
            .and_then(|r| r.strip_prefix('/'))
            .and_then(|r| r.strip_prefix(self.chunk()))
            .and_then(|r| r.strip_prefix('/'))
            .ok_or_else(|| bad(self.shape()))?;
        let parts: Vec<&str> = rest.split('/').collect();
        let [robot, speed, entry, exit] = parts[..] else {
            return Err(bad(self.shape()));
        };
        validate_robot_name(robot)?;
        let speed: SpeedQuery = speed.parse()?;
        let angle = |field: &'static str, s: &str| -> Result<f64, ProtoError> {
            s.parse::<f64>().map_err(|_| ProtoError::BadKey { key: key.to_owned(), why: field })
        };
        let entry_deg = angle("the entry angle is not a number", entry)?;
        let exit_deg = angle("the exit angle is not a number", exit)?;
        Condition::new(Speed::Walking, entry_deg, exit_deg)?;
        Ok(SkillRequest { robot: robot.to_owned(), speed, entry_deg, exit_deg })
    }
}

/// Parses `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`, validating every part.
pub fn parse_skill_key(prefix: &str, key: &str) -> Result<SkillRequest, ProtoError> {
    ConditionKey::Skill.parse(prefix, key)
}

/// The key of a robot's pushing trajectory: `{prefix}/trajectory/{robot}/{speed}/{entry}/{exit}`.
pub fn trajectory_key(prefix: &str, robot: &str, condition: &Condition) -> String {
    ConditionKey::Trajectory.key(
        prefix,
        robot,
        SpeedQuery::Class(condition.speed),
        condition.entry_deg,
        condition.exit_deg,
    )
}

/// Parses `{prefix}/trajectory/{robot}/{speed}/{entry}/{exit}`, validating every part.
pub fn parse_trajectory_key(prefix: &str, key: &str) -> Result<SkillRequest, ProtoError> {
    ConditionKey::Trajectory.parse(prefix, key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_bad_keys_say_what_is_wrong() {
        let c: Condition = "jogging-45-90".parse().unwrap();
        let k = skill_key("pushoff", "ballbot", &c);
        assert_eq!(k, "pushoff/skill/ballbot/jogging/45/90");
        let r = parse_skill_key("pushoff", &k).unwrap();
        assert_eq!((r.robot.as_str(), r.condition()), ("ballbot", Some(c)));
        let off = parse_skill_key("lab/a", "lab/a/skill/human/walking/22.5/50").unwrap();
        assert!((off.entry_deg - 22.5).abs() < 1e-12);
        let t = trajectory_key("pushoff", "pushbot", &"walking-10.5-50".parse().unwrap());
        assert_eq!(t, "pushoff/trajectory/pushbot/walking/10.5/50");
        let fast = parse_trajectory_key("pushoff", "pushoff/trajectory/pushbot/1.6/10/50").unwrap();
        assert_eq!((fast.speed, fast.condition()), (SpeedQuery::Mps(1.6), None));
        assert_eq!(
            ConditionKey::Trajectory.key("pushoff", "pushbot", fast.speed, 10.0, 50.0),
            "pushoff/trajectory/pushbot/1.6/10/50"
        );
        let terr = parse_trajectory_key("pushoff", "pushoff/trajectory/ballbot/walking").unwrap_err().to_string();
        assert!(terr.contains("expected PREFIX/trajectory/ROBOT/SPEED/ENTRY/EXIT"), "{terr}");
        assert!(parse_trajectory_key("pushoff", "pushoff/skill/ballbot/walking/0/45").is_err());
        let err = |k: &str| parse_skill_key("pushoff", k).unwrap_err().to_string();
        assert!(err("pushoff/skill/ballbot/walking/nan/45").contains("entry_deg must be a finite number"));
        assert!(err("pushoff/skill/ballbot/walking/0/120").contains("exit_deg = 120 is outside [0, 90]"));
        assert!(err("pushoff/skill/ballbot/sprinting/0/45").contains("unknown speed \"sprinting\""));
        assert!(err("pushoff/skill/ballbot/walking/0").contains("expected PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT"));
        assert!(err("pushoff/skill/Ball Bot/walking/0/45").contains("robot name"));
        assert!(err("pushoff/skill/ballbot/walking/zero/45").contains("entry angle is not a number"));
        assert!(err("other/skill/ballbot/walking/0/45").contains("expected PREFIX"));
        assert!(err("pushoff/skill/ballbot/-1/0/45").contains("speed_mps = -1 is outside [0.5, 3]"));
    }
}
