//! Reading a settings struct from a JSON value with errors that name the field.

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::error::{Error, Result};

/// Deserialize `v` into `T`; a bad or unknown field becomes [`Error::Config`] naming
/// `prefix.<path>` (e.g. `controller.k_int`, `controller.reference.poses[2]`; `prefix` may be empty).
pub fn from_json_value<T: DeserializeOwned>(prefix: &str, v: Value) -> Result<T> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let msg = e.inner().to_string();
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
}
