//! The one error type of the wire contract.

/// What is wrong with an untrusted value. Every variant names the field or text at fault.
#[derive(Debug, thiserror::Error, PartialEq)]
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
    #[error("{field} = {value} is outside [{min}, {max}]")]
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
    /// A condition name that does not parse.
    #[error("bad condition name {text:?}: {why}")]
    BadConditionName {
        /// The text received.
        text: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// An unknown speed class.
    #[error("unknown speed {text:?} (expected walking or jogging)")]
    UnknownSpeed {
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
    #[error("bad key {key:?}: {why}")]
    BadKey {
        /// The key (or key part) received.
        key: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A skill library entry that is inconsistent.
    #[error("skill {condition}: {why}")]
    BadSkill {
        /// The condition name of the entry.
        condition: String,
        /// What is wrong with it.
        why: String,
    },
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
