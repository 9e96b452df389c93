//! Configuration: plain serde structs with documented units and defaults, the
//! same field names in Rust, Python and TOML — the plant ([`plant`]) and the
//! simulation options ([`simulation`]); [`json`] reads them with errors naming the field.

pub mod json;
pub mod plant;
pub mod simulation;

pub use json::from_json_value;
pub use plant::*;
pub use simulation::{IntegratorKind, IntegratorName, Mode, SimOptions, SimulationTable, XcMethod};
