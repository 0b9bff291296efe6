//! The one strict decode of every versioned message: [`Message`].

use schemars::JsonSchema;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::ProtoError;

/// A versioned message or file of the wire contract. Decoding checks `schema_version` (a message
/// of another version says so rather than failing on a missing field) and then the values
/// ([`Message::validate`]): a decoded message is a valid one.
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

    /// Decodes and validates a message from JSON bytes: one parse of the whole message and a
    /// check of its version; only a message that does not parse is read a second time, for its
    /// `schema_version` alone, so that one of another version says so (the same errors as
    /// reading the version first, and a trajectory of 137 kB decoded in about 70 % of the time).
    fn from_json(bytes: &[u8]) -> Result<Self, ProtoError> {
        #[derive(serde::Deserialize)]
        struct Version {
            schema_version: u32,
        }
        let json = |e: serde_json::Error| ProtoError::Json { what: Self::WHAT, message: e.to_string() };
        let version = |found: u32| {
            if (Self::OLDEST_SCHEMA_VERSION..=Self::SCHEMA_VERSION).contains(&found) {
                Ok(())
            } else {
                Err(ProtoError::SchemaVersion { what: Self::WHAT, found, expected: Self::SCHEMA_VERSION })
            }
        };
        let m: Self = match serde_json::from_slice(bytes) {
            Ok(m) => m,
            Err(e) => {
                let v: Version = serde_json::from_slice(bytes).map_err(json)?;
                version(v.schema_version)?;
                return Err(json(e));
            }
        };
        version(m.schema_version())?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ANSWER_SCHEMA_VERSION, ErrorAnswer};

    fn error_of(json: &str) -> ProtoError {
        match ErrorAnswer::from_json(json.as_bytes()) {
            Ok(m) => panic!("{json} decoded: {m:?}"),
            Err(e) => e,
        }
    }

    /// One parse decodes a message of this version; a message of another version is refused as
    /// such whether or not it parses as this version's; a malformed one of this version gets the
    /// parse's own error, and JSON that is no message the version pass's.
    #[test]
    fn a_message_is_parsed_once_and_another_version_is_refused_by_its_version() {
        let v = ANSWER_SCHEMA_VERSION;
        let ok = format!(r#"{{"schema_version":{v},"key":"k","error":"e"}}"#);
        let m = ErrorAnswer::from_json(ok.as_bytes()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m, ErrorAnswer { schema_version: v, key: "k".into(), error: "e".into() });
        // A newer version that parses as this one: refused by the check after the parse.
        let newer = format!(r#"{{"schema_version":{},"key":"k","error":"e"}}"#, v + 1);
        let e = error_of(&newer);
        assert!(
            matches!(e, ProtoError::SchemaVersion { what: "error answer", found, expected } if found == v + 1 && expected == v),
            "{e}"
        );
        // A newer version that does not parse as this one (a field gone): refused by the version
        // pass, not named by the missing field.
        let e = error_of(&format!(r#"{{"schema_version":{},"text":"e"}}"#, v + 1));
        assert!(matches!(e, ProtoError::SchemaVersion { found, .. } if found == v + 1), "{e}");
        // This version without a field: the parse's error names it.
        let e = error_of(&format!(r#"{{"schema_version":{v},"key":"k"}}"#));
        assert!(matches!(&e, ProtoError::Json { message, .. } if message.contains("missing field `error`")), "{e}");
        // No version at all, or no JSON: the version pass's error.
        let e = error_of(r#"{"key":"k","error":"e"}"#);
        assert!(matches!(&e, ProtoError::Json { message, .. } if message.contains("schema_version")), "{e}");
        assert!(matches!(error_of("{\"schema_version\":"), ProtoError::Json { .. }));
    }
}
