//! The one strict decode of every versioned message: [`Message`].

use schemars::JsonSchema;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::ProtoError;

/// A versioned message or file of the wire contract. Decoding reads `schema_version` first (so a
/// message of another version says so rather than failing on a missing field), then the whole
/// message, then checks it ([`Message::validate`]): a decoded message is a valid one.
pub trait Message: Serialize + DeserializeOwned + JsonSchema {
    /// What the message is, for errors (`"skill answer"`).
    const WHAT: &'static str;
    /// The schema version this build writes and reads.
    const SCHEMA_VERSION: u32;
    /// The oldest version this build still reads (a renamed field read under its old name too).
    const OLDEST_SCHEMA_VERSION: u32 = Self::SCHEMA_VERSION;

    /// The version the message carries.
    fn schema_version(&self) -> u32;

    /// Checks the values (ranges, names, consistency). The default accepts everything.
    fn validate(&self) -> Result<(), ProtoError> {
        Ok(())
    }

    /// Decodes and validates a message from JSON bytes.
    fn from_json(bytes: &[u8]) -> Result<Self, ProtoError> {
        #[derive(serde::Deserialize)]
        struct Version {
            schema_version: u32,
        }
        let json = |e: serde_json::Error| ProtoError::Json { what: Self::WHAT, message: e.to_string() };
        let v: Version = serde_json::from_slice(bytes).map_err(json)?;
        if !(Self::OLDEST_SCHEMA_VERSION..=Self::SCHEMA_VERSION).contains(&v.schema_version) {
            return Err(ProtoError::SchemaVersion {
                what: Self::WHAT,
                found: v.schema_version,
                expected: Self::SCHEMA_VERSION,
            });
        }
        let m: Self = serde_json::from_slice(bytes).map_err(json)?;
        m.validate()?;
        Ok(m)
    }

    /// Compact JSON, as sent over the network.
    fn to_json(&self) -> Vec<u8> {
        // Structs of numbers, strings and enums always serialise.
        serde_json::to_vec(self).unwrap_or_default()
    }

    /// Indented JSON, as written to files.
    fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The message's JSON Schema.
    fn schema() -> serde_json::Value {
        serde_json::to_value(schemars::schema_for!(Self)).unwrap_or_default()
    }
}
