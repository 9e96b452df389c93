//! Configuration: plain serde structs with documented units and defaults, the
//! same field names in Rust, Python and TOML — the plant ([`plant`]) and the
//! simulation options ([`simulation`]).

pub mod plant;
pub mod simulation;

pub use plant::*;
pub use simulation::{IntegratorKind, IntegratorName, Mode, SimOptions, SimulationTable, XcMethod};
