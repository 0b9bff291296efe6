//! Conditions of the study and the subjects who performed them.

use std::fmt;
use std::str::FromStr;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{ProtoError, in_range, positive};

/// Approach speed class (the paper's two).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Speed {
    /// Walking speed.
    Walking,
    /// Jogging ("running" in the paper's text) speed.
    Jogging,
}

impl Speed {
    /// Both classes, in the paper's order.
    pub const ALL: [Speed; 2] = [Speed::Walking, Speed::Jogging];

    /// The lower-case name used in condition names and keys.
    pub fn as_str(self) -> &'static str {
        match self {
            Speed::Walking => "walking",
            Speed::Jogging => "jogging",
        }
    }
}

impl fmt::Display for Speed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Speed {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "walking" => Ok(Speed::Walking),
            "jogging" | "running" => Ok(Speed::Jogging),
            _ => Err(unknown_speed(s)),
        }
    }
}

/// The error for a speed that is neither a class nor a number, quoting at most
/// [`crate::error::MAX_QUOTED_KEY_CHARS`] characters of it.
fn unknown_speed(s: &str) -> ProtoError {
    ProtoError::UnknownSpeed { text: s.chars().take(crate::error::MAX_QUOTED_KEY_CHARS).collect() }
}

/// The `{speed}` of a skill or trajectory key: a speed class (`walking`, `jogging`), or an
/// approach speed in m/s (`1.6`), answered by blending the condition's walking and jogging skills
/// by their measured human approach speeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedQuery {
    /// One of the study's two classes.
    Class(Speed),
    /// An approach speed, m/s, in [[`SpeedQuery::MIN_MPS`], [`SpeedQuery::MAX_MPS`]].
    Mps(f64),
}

impl SpeedQuery {
    /// Slowest approach speed answered, m/s: below the study's walking speed the walking skill
    /// answers, flagged extrapolated, down to this.
    pub const MIN_MPS: f64 = 0.5;
    /// Fastest approach speed answered, m/s: above the study's jogging speed the jogging skill
    /// answers, flagged extrapolated, up to this.
    pub const MAX_MPS: f64 = 3.0;

    /// A speed in m/s, checked to be finite and in [[`Self::MIN_MPS`], [`Self::MAX_MPS`]].
    pub fn mps(v: f64) -> Result<SpeedQuery, ProtoError> {
        in_range("speed_mps", v, Self::MIN_MPS, Self::MAX_MPS)?;
        Ok(SpeedQuery::Mps(v))
    }
}

impl fmt::Display for SpeedQuery {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpeedQuery::Class(s) => s.fmt(f),
            SpeedQuery::Mps(v) => f.write_str(&fmt_angle(*v)),
        }
    }
}

impl FromStr for SpeedQuery {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if let Ok(class) = s.parse::<Speed>() {
            return Ok(SpeedQuery::Class(class));
        }
        match s.parse::<f64>() {
            Ok(v) => SpeedQuery::mps(v),
            Err(_) => Err(unknown_speed(s)),
        }
    }
}

/// One push-off condition: speed class, entry angle and exit angle (degrees, wall frame W).
///
/// Entry angle a_in: approach velocity = v (cos a_in, -sin a_in, 0) in W. Exit angle a_out: exit
/// velocity direction = (cos a_out, sin a_out, 0). Both lie in [0, 90] degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Condition {
    /// Approach speed class.
    pub speed: Speed,
    /// Entry angle in degrees (0 = parallel to the wall, 45 = approaching it).
    pub entry_deg: f64,
    /// Exit angle in degrees (90 = straight away from the wall).
    pub exit_deg: f64,
}

impl Condition {
    /// Largest entry or exit angle accepted, degrees.
    pub const MAX_ANGLE_DEG: f64 = 90.0;

    /// A condition, validated.
    pub fn new(speed: Speed, entry_deg: f64, exit_deg: f64) -> Result<Self, ProtoError> {
        let c = Condition { speed, entry_deg, exit_deg };
        c.validate()?;
        Ok(c)
    }

    /// Checks that both angles are finite and in [0, 90] degrees.
    pub fn validate(&self) -> Result<(), ProtoError> {
        in_range("entry_deg", self.entry_deg, 0.0, Self::MAX_ANGLE_DEG)?;
        in_range("exit_deg", self.exit_deg, 0.0, Self::MAX_ANGLE_DEG)?;
        Ok(())
    }

    /// The 18 conditions of the study, in the order of the paper's Table I: walking then jogging;
    /// entry 0 with exits 30, 45, 60, 90; entry 45 with exits 0, 30, 45, 60, 90.
    pub fn study_grid() -> Vec<Condition> {
        let mut grid = Vec::with_capacity(18);
        for speed in Speed::ALL {
            for exit_deg in [30.0, 45.0, 60.0, 90.0] {
                grid.push(Condition { speed, entry_deg: 0.0, exit_deg });
            }
            for exit_deg in [0.0, 30.0, 45.0, 60.0, 90.0] {
                grid.push(Condition { speed, entry_deg: 45.0, exit_deg });
            }
        }
        grid
    }

    /// The condition's name, e.g. `walking-0-45` (angles printed without a fraction when whole).
    pub fn name(&self) -> String {
        format!("{}-{}-{}", self.speed, fmt_angle(self.entry_deg), fmt_angle(self.exit_deg))
    }

    /// True when both angles are equal to `other`'s within `tol_deg` and the speed is the same.
    pub fn same_as(&self, other: &Condition, tol_deg: f64) -> bool {
        self.speed == other.speed
            && (self.entry_deg - other.entry_deg).abs() <= tol_deg
            && (self.exit_deg - other.exit_deg).abs() <= tol_deg
    }
}

/// An angle (or a speed) as keys and names print it: without a fraction when whole.
pub(crate) fn fmt_angle(deg: f64) -> String {
    if deg.fract() == 0.0 && deg.abs() < 1e6 { format!("{}", deg as i64) } else { format!("{deg}") }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl FromStr for Condition {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |why| ProtoError::BadConditionName { text: s.to_owned(), why };
        let mut parts = s.splitn(3, '-');
        let (Some(speed), Some(entry), Some(exit)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad("expected SPEED-ENTRY-EXIT, e.g. walking-0-45"));
        };
        let speed: Speed = speed.parse()?;
        let entry_deg: f64 = entry.parse().map_err(|_| bad("entry angle is not a number"))?;
        let exit_deg: f64 = exit.parse().map_err(|_| bad("exit angle is not a number"))?;
        Condition::new(speed, entry_deg, exit_deg)
    }
}

/// Sex of a subject, which selects the de Leva segment table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Sex {
    /// Female.
    Female,
    /// Male.
    Male,
}

impl FromStr for Sex {
    type Err = ProtoError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "female" | "f" => Ok(Sex::Female),
            "male" | "m" => Ok(Sex::Male),
            _ => Err(ProtoError::UnknownSex { text: s.to_owned() }),
        }
    }
}

/// Who made a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Subject {
    /// Identifier, e.g. `S03`.
    pub id: String,
    /// Body mass in kilograms.
    pub mass_kg: f64,
    /// Standing height in metres.
    pub height_m: f64,
    /// Sex (selects the de Leva table).
    pub sex: Sex,
}

impl Subject {
    /// Checks the id is not empty, the mass is in (0, 500] kg and the height in (0, 3] m.
    pub fn validate(&self) -> Result<(), ProtoError> {
        if self.id.trim().is_empty() {
            return Err(ProtoError::Empty { field: "subject.id" });
        }
        positive("subject.mass_kg", self.mass_kg, 500.0)?;
        positive("subject.height_m", self.height_m, 3.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for c in Condition::study_grid() {
            let back: Condition = c.name().parse().unwrap();
            assert_eq!(back, c);
        }
        assert_eq!(Condition::study_grid()[0].name(), "walking-0-30");
        assert_eq!(Condition::study_grid()[17].name(), "jogging-45-90");
        let off: Condition = "walking-10.5-37.25".parse().unwrap();
        assert_eq!(off.name(), "walking-10.5-37.25");
    }

    #[test]
    fn a_speed_is_a_class_or_metres_per_second_within_bounds() {
        assert_eq!("walking".parse::<SpeedQuery>().unwrap(), SpeedQuery::Class(Speed::Walking));
        assert_eq!("running".parse::<SpeedQuery>().unwrap(), SpeedQuery::Class(Speed::Jogging));
        assert_eq!("1.6".parse::<SpeedQuery>().unwrap(), SpeedQuery::Mps(1.6));
        assert_eq!(SpeedQuery::Mps(1.6).to_string(), "1.6");
        assert_eq!(SpeedQuery::Mps(2.0).to_string(), "2");
        let err = |s: &str| s.parse::<SpeedQuery>().unwrap_err().to_string();
        assert_eq!(err("-1"), "speed_mps = -1 is outside [0.5, 3]");
        assert_eq!(err("3.5"), "speed_mps = 3.5 is outside [0.5, 3]");
        assert!(err("nan").contains("speed_mps must be a finite number"), "{}", err("nan"));
        assert_eq!(err("fast"), "unknown speed \"fast\" (expected walking, jogging or a speed in m/s)");
    }

    #[test]
    fn bad_names_say_what_is_wrong() {
        for (text, needle) in [
            ("walking-0", "SPEED-ENTRY-EXIT"),
            ("flying-0-45", "unknown speed"),
            ("walking-x-45", "entry angle"),
            ("walking-0-NaN", "finite"),
            ("walking-0-120", "exit_deg"),
            ("walking--5-45", "entry angle"),
        ] {
            let err = text.parse::<Condition>().unwrap_err().to_string();
            assert!(err.contains(needle), "{text}: {err}");
        }
    }

    #[test]
    fn subject_validation() {
        let mut s = Subject { id: "S1".into(), mass_kg: 70.0, height_m: 1.75, sex: Sex::Male };
        s.validate().unwrap();
        s.mass_kg = 0.0;
        assert!(s.validate().unwrap_err().to_string().contains("mass_kg"));
        s.mass_kg = -3.0;
        assert!(s.validate().unwrap_err().to_string().contains("mass_kg"));
        s.mass_kg = f64::NAN;
        assert!(s.validate().unwrap_err().to_string().contains("finite"));
    }
}
