//! Configuration: plain serde structs with documented units and defaults, the
//! same field names in Rust, Python and TOML — the planar plant ([`plant`]), the rig ([`rig`]) and the
//! simulation options ([`simulation`]); [`json`] reads them with errors naming the field.

pub mod check;
pub mod json;
pub mod plant;
mod plant_check;
pub mod rig;
pub mod simulation;

pub use json::from_json_value;
pub use plant::*;
pub use rig::RigConfig;
pub use simulation::{IntegratorKind, IntegratorName, Mode, OnStepLimit, SimOptions, SimulationTable, StepLimits, XcMethod};
