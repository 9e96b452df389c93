//! Reading a settings struct from a JSON value with errors that name the field.

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::error::{Error, Result};

/// Deserialize `v` into `T`; a bad or unknown field becomes [`Error::Config`] naming
/// `prefix.<path>` (e.g. `controller.k_int`, `controller.reference.poses[2]`; `prefix` may be empty).
pub fn from_json_value<T: DeserializeOwned>(prefix: &str, v: Value) -> Result<T> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let msg = readable(&e.inner().to_string());
        let key = msg.strip_prefix("unknown field `").and_then(|r| r.split('`').next()).map(str::to_string);
        let field = match (path.as_str(), key) {
            (".", Some(k)) => format!("{prefix}.{k}"),
            (p, Some(k)) if !p.ends_with(&k) => format!("{prefix}.{p}.{k}"),
            (".", None) => prefix.to_string(),
            (p, _) => format!("{prefix}.{p}"),
        };
        Error::config(field.trim_start_matches('.'), msg)
    })
}

/// A serde message in the words of the configuration: `invalid type: string "inf", expected usize`
/// becomes `must be a non-negative integer, got inf`; `invalid type: sequence, expected f64` becomes
/// `must be a number, got a list`; any other message is returned unchanged (without serde_json's
/// `at line 1 column N`: the document is generated).
pub fn readable(msg: &str) -> String {
    let msg = msg.split(" at line ").next().unwrap_or(msg);
    if msg == "number out of range" {
        return "must be a number within the range of a 64-bit float or integer (the magnitude is far too large)".into();
    }
    let (got, expected) = if let Some(rest) = msg.strip_prefix("invalid type: ") {
        match rest.split_once(", expected ") {
            Some(p) => p,
            None => return msg.to_string(),
        }
    } else if let Some(rest) = msg.strip_prefix("invalid value: ") {
        match rest.split_once(", expected ") {
            Some(p) => p,
            None => return msg.to_string(),
        }
    } else {
        return msg.to_string();
    };
    let wanted = match expected {
        "f64" | "f32" => "a finite number",
        "usize" | "u64" | "u32" | "u16" | "u8" => "a non-negative integer",
        "isize" | "i64" | "i32" | "i16" | "i8" => "an integer",
        "a boolean" => "true or false",
        other => other,
    };
    format!("must be {wanted}, got {}", unexpected(got))
}

/// serde's description of an unexpected value, for a message (`string "inf"` → `inf`,
/// `floating point `2.5`` → `2.5`, `sequence` → `a list`).
fn unexpected(got: &str) -> String {
    let quoted = |s: &str| s.split('`').nth(1).map(str::to_string);
    if let Some(s) = got.strip_prefix("string ") {
        let text = s.trim_matches('"');
        return match text.to_ascii_lowercase().as_str() {
            "inf" | "+inf" | "-inf" | "infinity" | "-infinity" | "nan" => text.to_string(),
            _ => format!("the string {s}"),
        };
    }
    for prefix in ["floating point ", "integer "] {
        if let Some(s) = got.strip_prefix(prefix) {
            return quoted(s).unwrap_or_else(|| s.to_string());
        }
    }
    if let Some(s) = got.strip_prefix("boolean ") {
        return format!("the boolean {}", quoted(s).unwrap_or_else(|| s.to_string()));
    }
    match got {
        "sequence" => "a list".into(),
        "map" => "a table".into(),
        "null" | "unit value" => "nothing (null)".into(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SimulationTable;

    fn field(prefix: &str, json: &str) -> String {
        match from_json_value::<SimulationTable>(prefix, serde_json::from_str(json).unwrap()) {
            Err(Error::Config { field, .. }) => field,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn errors_name_the_field() {
        assert_eq!(field("simulation", r#"{"duration": 1.0, "bogus": 2}"#), "simulation.bogus");
        assert_eq!(field("simulation", r#"{"duration": "long"}"#), "simulation.duration");
        assert_eq!(field("", r#"{"duration": 1.0, "mode": "fast"}"#), "mode");
        assert_eq!(field("simulation", r#"{}"#), "simulation");
    }

    fn message(json: &str) -> String {
        match from_json_value::<SimulationTable>("simulation", serde_json::from_str(json).unwrap()) {
            Err(Error::Config { message, .. }) => message,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn messages_are_readable() {
        assert_eq!(message(r#"{"duration": 1.0, "record_every": "inf"}"#), "must be a non-negative integer, got inf");
        assert_eq!(message(r#"{"duration": 1.0, "record_every": 2.5}"#), "must be a non-negative integer, got 2.5");
        assert_eq!(message(r#"{"duration": 1.0, "record_every": true}"#), "must be a non-negative integer, got the boolean true");
        assert_eq!(message(r#"{"duration": 1.0, "record_every": -1}"#), "must be a non-negative integer, got -1");
        assert_eq!(message(r#"{"duration": "3"}"#), "must be a finite number, got the string \"3\"");
        assert_eq!(message(r#"{"duration": [1.0]}"#), "must be a finite number, got a list");
        assert!(readable("number out of range at line 1 column 9").contains("far too large"));
        assert_eq!(readable("missing field `duration`"), "missing field `duration`");
    }
}
