//! Zenoh key expressions of the service (`DESIGN.md` section 8), built and parsed in one place.
//!
//! - `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`: the queryable answering a skill (and the
//!   publications of improved skills).
//! - `{prefix}/campaign/{robot}/{condition}`: a campaign's status.
//!
//! The prefix is configurable (default [`DEFAULT_PREFIX`]). A key that arrives from the network is
//! untrusted: [`parse_skill_key`] says exactly what is wrong with it.

use crate::{Condition, ProtoError, Speed};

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

/// The key of a skill: `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`.
pub fn skill_key(prefix: &str, robot: &str, condition: &Condition) -> String {
    let c = condition.name();
    let mut parts = c.splitn(3, '-');
    let (speed, entry, exit) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    format!("{prefix}/skill/{robot}/{speed}/{entry}/{exit}")
}

/// The key expression of every skill: `{prefix}/skill/**`.
pub fn skill_key_expr(prefix: &str) -> String {
    format!("{prefix}/skill/**")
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

/// A skill request read from a key.
#[derive(Debug, Clone, PartialEq)]
pub struct SkillRequest {
    /// Robot name (or [`HUMAN`]).
    pub robot: String,
    /// The condition asked for (any angles in [0, 90], not only the study grid).
    pub condition: Condition,
}

/// Parses `{prefix}/skill/{robot}/{speed}/{entry}/{exit}`, validating every part.
pub fn parse_skill_key(prefix: &str, key: &str) -> Result<SkillRequest, ProtoError> {
    let bad = |why| ProtoError::BadKey { key: key.to_owned(), why };
    if key.len() > MAX_KEY_BYTES {
        return Err(bad("longer than 1024 bytes"));
    }
    let rest = key
        .strip_prefix(prefix)
        .and_then(|r| r.strip_prefix("/skill/"))
        .ok_or_else(|| bad("expected PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT"))?;
    let parts: Vec<&str> = rest.split('/').collect();
    let [robot, speed, entry, exit] = parts[..] else {
        return Err(bad("expected PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT, e.g. pushoff/skill/ballbot/walking/0/45"));
    };
    validate_robot_name(robot)?;
    let speed: Speed = speed.parse()?;
    let angle = |field: &'static str, s: &str| -> Result<f64, ProtoError> {
        s.parse::<f64>().map_err(|_| ProtoError::BadKey { key: key.to_owned(), why: field })
    };
    let entry_deg = angle("the entry angle is not a number", entry)?;
    let exit_deg = angle("the exit angle is not a number", exit)?;
    Ok(SkillRequest { robot: robot.to_owned(), condition: Condition::new(speed, entry_deg, exit_deg)? })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_bad_keys_say_what_is_wrong() {
        let c: Condition = "jogging-45-90".parse().unwrap();
        let k = skill_key("pushoff", "ballbot", &c);
        assert_eq!(k, "pushoff/skill/ballbot/jogging/45/90");
        assert_eq!(parse_skill_key("pushoff", &k).unwrap(), SkillRequest { robot: "ballbot".into(), condition: c });
        let off = parse_skill_key("lab/a", "lab/a/skill/human/walking/22.5/50").unwrap();
        assert!((off.condition.entry_deg - 22.5).abs() < 1e-12);
        let err = |k: &str| parse_skill_key("pushoff", k).unwrap_err().to_string();
        assert!(err("pushoff/skill/ballbot/walking/nan/45").contains("entry_deg must be a finite number"));
        assert!(err("pushoff/skill/ballbot/walking/0/120").contains("exit_deg = 120 is outside [0, 90]"));
        assert!(err("pushoff/skill/ballbot/sprinting/0/45").contains("unknown speed \"sprinting\""));
        assert!(err("pushoff/skill/ballbot/walking/0").contains("expected PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT"));
        assert!(err("pushoff/skill/Ball Bot/walking/0/45").contains("robot name"));
        assert!(err("pushoff/skill/ballbot/walking/zero/45").contains("entry angle is not a number"));
        assert!(err("other/skill/ballbot/walking/0/45").contains("expected PREFIX"));
    }
}
