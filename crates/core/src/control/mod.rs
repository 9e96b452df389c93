//! Controllers: the common interface, the building blocks they share, and one
//! leaf file per controller family (no controller uses another).
//!
//! Building blocks: [`traits`] (the interface), [`mechanism`] (what an
//! object-space controller knows of robots and object) with its planar
//! ([`model`]) and single-axis ([`line_model`]) forms, [`internal`]
//! (internal-force coordinates), [`gains`], [`defaults`], [`fields`] and [`domain`] (configuration
//! checks, serde defaults, shared field groups, the domains of the numeric fields), [`projection`], [`friction_comp`] and
//! [`friction_state`] (friction compensation), [`observer`] (the acceleration
//! observer of Ch. 4 and 6.2), [`lift`] and [`reference`](mod@reference).
//! Controllers: [`proportional`], [`regulating`] (Ch. 3), [`tracking`]
//! (Ch. 4), [`accel_feedback`] (6.1), [`friction_tracking`] (6.2), [`dsc`] (Ch. 7).

pub mod accel_feedback;
pub mod defaults;
pub mod domain;
pub mod dsc;
pub mod fields;
pub mod friction_comp;
pub mod friction_state;
pub mod friction_tracking;
pub mod gains;
pub mod internal;
pub mod lift;
pub mod line_model;
pub mod mechanism;
pub mod model;
pub mod observer;
pub mod projection;
pub mod proportional;
pub mod reference;
pub mod regulating;
pub mod spec;
pub mod tracking;
pub mod traits;

/// The references under their former path `control::trajectory`.
pub use reference as trajectory;

pub use crate::signal::{Measurement, Needs};
pub use mechanism::Mechanism;
pub use proportional::{Proportional, ProportionalTracking};
pub use traits::Controller;
