//! Controllers: the common interface and one file per controller family.

pub mod accel_feedback;
pub mod dsc;
pub mod friction_comp;
pub mod friction_tracking;
pub mod lift;
pub mod line_model;
pub mod mechanism;
pub mod model;
pub mod projection;
pub mod proportional;
pub mod regulating;
pub mod tracking;
pub mod trajectory;
pub mod traits;

pub use mechanism::Mechanism;
pub use proportional::{Proportional, ProportionalTracking};
pub use traits::{Controller, Measurement};
