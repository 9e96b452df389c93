//! FMI 2.0 Co-Simulation export of cohydra's plant (no Python inside): the C API an FMU's binary
//! (`binaries/linux64/<modelIdentifier>.so`) exposes to a host (FMPy, Simulink, OpenModelica, …).
//!
//! - [`variables`]: the one table of flat real variables (value reference, unit, description,
//!   causality, start) that the binary and `modelDescription.xml` share;
//! - [`instance`]: one instance in safe Rust: parameters, held inputs, the FMI phases, the step;
//! - [`description`]: `modelDescription.xml` from that table;
//! - [`api`] (feature `ffi`, on by default): the `fmi2…` functions, each mapping a failure to
//!   `fmi2Error` with a logged message. The exporter in the Python package uses this crate without it,
//!   so that its extension module does not export FMI symbols.
#![warn(missing_docs)]

#[cfg(feature = "ffi")]
pub mod api;
pub mod description;
pub mod fmi2;
pub mod instance;
pub mod variables;

pub use instance::{loop_document, FmuError, Instance, Kind, Phase};
pub use description::{model_description, DescriptionInfo, PLANT_IDENTIFIER};
pub use variables::{loop_variables, plant_variables, Causality, Variable};
