//! What ships inside every pushoff binary: the robots of `sim-agents/robots/` (URDF and TOML)
//! and the default skill library `sim-agents/skills/default.json`, embedded at build time, so a
//! binary copied to another machine (an agent host) needs no checkout beside it.
//!
//! A robot is named either by a shipped name ([`NAMES`]) or by the path of a robot TOML
//! ([`robot`] takes both); one's own library is read with [`library_file`].

use std::path::{Path, PathBuf};

use pushoff_proto::{Message as _, ProtoError, SkillLibrary};

use crate::robot::{Robot, RobotError};

/// The shipped robots: the paper's two, and the KUKA iiwa arm of pybullet's data on a
/// hovercraft base (a public URDF nobody here designed).
pub const NAMES: [&str; 3] = ["pushbot", "ballbot", "iiwabot"];

const FILES: [(&str, &str, &str); 3] = [
    ("pushbot", include_str!("../robots/pushbot.toml"), include_str!("../robots/pushbot.urdf")),
    ("ballbot", include_str!("../robots/ballbot.toml"), include_str!("../robots/ballbot.urdf")),
    ("iiwabot", include_str!("../robots/iiwabot.toml"), include_str!("../robots/iiwabot.urdf")),
];

/// The default skill library's JSON (the synthetic study with seed 1, see README).
pub const DEFAULT_LIBRARY_JSON: &str = include_str!("../skills/default.json");

/// The TOML and URDF texts of a shipped robot.
pub fn robot_files(name: &str) -> Option<(&'static str, &'static str)> {
    FILES.iter().find(|(n, ..)| *n == name).map(|(_, toml, urdf)| (*toml, *urdf))
}

/// A shipped robot by name.
pub fn shipped_robot(name: &str) -> Result<Robot, RobotError> {
    let (toml, urdf) =
        robot_files(name).ok_or_else(|| RobotError::UnknownRobot { name: name.to_owned(), known: NAMES.join(", ") })?;
    Robot::from_texts(&PathBuf::from(format!("shipped/{name}.toml")), toml, urdf)
}

/// A robot by shipped name (`pushbot`) or by the path of its TOML (anything ending in `.toml`
/// or containing a path separator).
pub fn robot(spec: &str) -> Result<Robot, RobotError> {
    if spec.ends_with(".toml") || spec.contains('/') || spec.contains(std::path::MAIN_SEPARATOR) {
        Robot::load(Path::new(spec))
    } else {
        shipped_robot(spec)
    }
}

/// The default skill library.
pub fn library() -> Result<SkillLibrary, ProtoError> {
    SkillLibrary::from_json(DEFAULT_LIBRARY_JSON.as_bytes())
}

/// Why a skill library file cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LibraryError {
    /// The file cannot be read.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// The file is not a valid skill library.
    #[error("{path}: {cause}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        cause: ProtoError,
    },
}

/// A skill library file, or the shipped default library without one.
pub fn library_file(path: Option<&Path>) -> Result<SkillLibrary, LibraryError> {
    let Some(path) = path else {
        return library().map_err(|cause| LibraryError::Invalid { path: "shipped/default.json".into(), cause });
    };
    let text = std::fs::read(path).map_err(|cause| LibraryError::Io { path: path.to_owned(), cause })?;
    SkillLibrary::from_json(&text).map_err(|cause| LibraryError::Invalid { path: path.to_owned(), cause })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every Fourier coefficient of the shipped library's force term is within a few times the
    /// condition's peak force: the coefficients mean something on their own, so a client may
    /// differentiate, blend or truncate them.
    #[test]
    fn shipped_force_coefficients_stay_within_a_few_times_the_peak_force() {
        let library = library().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(library.skills.len(), 18);
        for s in &library.skills {
            let peak = (0..=200)
                .map(|i| s.force_in_com.eval(f64::from(i) / 200.0))
                .map(|f| f.iter().map(|v| v * v).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            assert!(peak > 50.0, "{}: peak {peak} N", s.condition.name());
            let f = &s.force_in_com;
            for (axis, c) in [("x", &f.x), ("y", &f.y), ("z", &f.z)] {
                let largest = c.a.iter().chain(&c.b).fold(c.a0.abs(), |m, v| m.max(v.abs()));
                assert!(
                    largest <= 3.0 * peak,
                    "{} force {axis}: coefficient {largest:.0} against a peak force of {peak:.0} N",
                    s.condition.name()
                );
            }
        }
    }
}
