//! # cohydra-core
//!
//! Numerical model of `n` planar hydraulic 3R manipulators rigidly grasping one
//! object: closed-chain rigid-body dynamics, servovalves and chamber pressures,
//! LuGre friction, ground contact, controllers, integrators and the
//! sampled-data loop.
//!
//! Layout:
//! - [`model`]: kinematics, arm dynamics, object, grasp, hydraulics, friction,
//!   contact, the closed chain and the assembled [`model::Plant`];
//! - [`control`]: the controller interface and the controllers;
//! - [`signal`]: the [`signal::Measurement`] a controller reads of a plant;
//! - [`sim`]: integrators and the sampled-data loop.
//!
//! All per-step code is allocation-free and uses fixed-size nalgebra types;
//! the mechanics is generic over the scalar (`T: RealField + Copy`) so that
//! exact derivatives come from forward-mode dual numbers (`num-dual`).
#![warn(missing_docs)]

pub mod analysis;
pub mod config;
pub mod control;
pub mod error;
pub mod model;
pub mod signal;
pub mod sim;

pub use config::PlantConfig;
pub use error::{Error, Result};
pub use model::Plant;

/// Largest number of robots a plant may have (fixed-capacity scratch arrays).
pub const MAX_ROBOTS: usize = 4;
/// Largest number of cylinders (3 per robot).
pub const MAX_CYL: usize = 3 * MAX_ROBOTS;

/// Convert an `f64` constant into the scalar type `T`.
#[inline(always)]
pub(crate) fn c<T: nalgebra::RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}
