//! The one error type of the wire contract.

use std::fmt;

/// A number as a person reads it in an error: plain for everyday magnitudes, in exponent form
/// for huge or tiny ones (so `1e308` never prints as 309 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
            // Shortest text that reads back as the same number, without a long tail of digits.
            let s = format!("{v}");
            if s.len() <= 16 {
                f.write_str(&s)
            } else {
                let short = format!("{v:.6}");
                f.write_str(short.trim_end_matches('0').trim_end_matches('.'))
            }
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// What is wrong with an untrusted value. Every variant names the field or text at fault.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ProtoError {
    /// A number that must be finite is NaN or infinite.
    #[error("{field} must be a finite number, got {value}")]
    NotFinite {
        /// The field's name.
        field: &'static str,
        /// The value received.
        value: f64,
    },
    /// A number outside its allowed range.
    #[error("{field} = {} is outside [{}, {}]", Num(*value), Num(*min), Num(*max))]
    OutOfRange {
        /// The field's name.
        field: &'static str,
        /// The value received.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A number that must be positive (and at most `max`) is not.
    #[error("{field} = {} must be positive and at most {}", Num(*value), Num(*max))]
    NotPositive {
        /// The field's name.
        field: &'static str,
        /// The value received.
        value: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A condition name that does not parse.
    #[error("bad condition name {text:?}: {why}")]
    BadConditionName {
        /// The text received.
        text: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// An unknown speed class.
    #[error("unknown speed {text:?} (expected walking, jogging or a speed in m/s)")]
    UnknownSpeed {
        /// The text received.
        text: String,
    },
    /// An unknown sex.
    #[error("unknown sex {text:?} (expected female or male)")]
    UnknownSex {
        /// The text received.
        text: String,
    },
    /// An empty identifier.
    #[error("{field} must not be empty")]
    Empty {
        /// The field's name.
        field: &'static str,
    },
    /// A payload whose schema version this build does not read.
    #[error("{what} has schema_version {found}, this build reads {expected}")]
    SchemaVersion {
        /// What was being read.
        what: &'static str,
        /// The version found.
        found: u32,
        /// The version supported.
        expected: u32,
    },
    /// JSON that does not decode into the expected message.
    #[error("{what} is not valid JSON for its schema: {message}")]
    Json {
        /// What was being read.
        what: &'static str,
        /// The decoder's message (line and column included).
        message: String,
    },
    /// A Zenoh key that does not follow the protocol.
    #[error("bad key {}: {why}", quote_key(key))]
    BadKey {
        /// The key (or key part) received.
        key: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A skill library entry that is inconsistent.
    #[error("skill {condition}: {cause}")]
    BadSkill {
        /// The condition name of the entry.
        condition: String,
        /// What is wrong with it.
        cause: Box<ProtoError>,
    },
    /// A name that appears twice where names must be unique.
    #[error("{what} {name:?} appears more than once")]
    Duplicate {
        /// What kind of name (condition, robot, ...).
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A name that is not among the known ones.
    #[error("unknown {what} {name:?} (known: {known})")]
    Unknown {
        /// What kind of name.
        what: &'static str,
        /// The name received.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A list that must not be empty is.
    #[error("{what} holds no {items}")]
    NoItems {
        /// What holds them.
        what: &'static str,
        /// What it should hold.
        items: &'static str,
    },
    /// A message whose parts contradict each other.
    #[error("{what}: {field} {why}")]
    Inconsistent {
        /// The message.
        what: &'static str,
        /// The field at fault.
        field: &'static str,
        /// How it contradicts the rest.
        why: &'static str,
    },
    /// A payload over its size limit (refused before it is decoded).
    #[error("{what} of {bytes} bytes, more than the {limit} accepted")]
    TooLarge {
        /// What it is.
        what: &'static str,
        /// Its size.
        bytes: usize,
        /// The limit.
        limit: usize,
    },
    /// A value inside a named part of a message is wrong.
    #[error("{part}: {cause}")]
    In {
        /// The part (a campaign, an outcome, an entry).
        part: String,
        /// What is wrong with it.
        cause: Box<ProtoError>,
    },
}

impl ProtoError {
    /// This error, said of `part` (a campaign, a trial, an entry of a file).
    pub fn within(self, part: impl Into<String>) -> ProtoError {
        ProtoError::In { part: part.into(), cause: Box::new(self) }
    }
}

/// Longest part of an untrusted key quoted back in an error, characters.
pub const MAX_QUOTED_KEY_CHARS: usize = 200;

/// `key` in quotes, cut at [`MAX_QUOTED_KEY_CHARS`] characters (a 5 kB key is not echoed).
pub fn quote_key(key: &str) -> String {
    let n = key.chars().count();
    if n <= MAX_QUOTED_KEY_CHARS {
        format!("{key:?}")
    } else {
        let head: String = key.chars().take(MAX_QUOTED_KEY_CHARS).collect();
        format!("{head:?}... ({n} characters)")
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, ProtoError> {
    if value.is_finite() { Ok(value) } else { Err(ProtoError::NotFinite { field, value }) }
}

/// Checks that `value` is finite and in `[min, max]`.
pub(crate) fn in_range(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, ProtoError> {
    finite(field, value)?;
    if (min..=max).contains(&value) { Ok(value) } else { Err(ProtoError::OutOfRange { field, value, min, max }) }
}

/// Checks that `value` is finite, above zero and at most `max`.
pub(crate) fn positive(field: &'static str, value: f64, max: f64) -> Result<f64, ProtoError> {
    finite(field, value)?;
    if value > 0.0 && value <= max { Ok(value) } else { Err(ProtoError::NotPositive { field, value, max }) }
}

/// Checks that every value is finite with magnitude at most `max_abs`.
pub(crate) fn bounded(field: &'static str, values: &[f64], max_abs: f64) -> Result<(), ProtoError> {
    for &v in values {
        in_range(field, v, -max_abs, max_abs)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_numbers_and_keys_stay_short() {
        assert_eq!(Num(1e308).to_string(), "1e308");
        assert_eq!(Num(f64::MIN_POSITIVE).to_string(), "2.2250738585072014e-308");
        assert_eq!(Num(0.5).to_string(), "0.5");
        assert_eq!(Num(500.0).to_string(), "500");
        assert_eq!(Num(0.1 + 0.2).to_string(), "0.3");
        let e = ProtoError::NotPositive { field: "mass_kg", value: -1.0, max: 500.0 };
        assert_eq!(e.to_string(), "mass_kg = -1 must be positive and at most 500");
        let e = ProtoError::OutOfRange { field: "x", value: 1e308, min: -1e3, max: 1e3 };
        assert!(e.to_string().len() < 60, "{e}");
        let long = "k".repeat(5000);
        let e = ProtoError::BadKey { key: long, why: "too long" };
        assert!(e.to_string().len() < 260, "{}", e.to_string().len());
        assert!(e.to_string().contains("(5000 characters)"));
    }
}
