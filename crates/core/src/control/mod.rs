//! Controllers: the common interface and one file per controller family.

pub mod lift;
pub mod model;
pub mod proportional;
pub mod regulating;
pub mod tracking;
pub mod trajectory;
pub mod traits;

pub use proportional::Proportional;
pub use traits::{Controller, Measurement};
