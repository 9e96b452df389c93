//! What crosses between the plant and a controller: the [`Measurement`] an
//! ideal (or noisy) sensor set gives at one instant.
//!
//! A leaf of the crate (nalgebra and the crate's capacity constants only), so
//! that the plant side (`model`, `sim`) builds measurements and the control
//! side reads them without either depending on the other. The constructors
//! that measure a plant live with the plant interface
//! ([`crate::model::plant_model`]); those that ask a controller what it reads
//! live with the controller interface ([`crate::control::traits`]).

use nalgebra::{RealField, Vector3};

use crate::{MAX_CYL, MAX_ROBOTS};

/// What a controller may measure (SPEC §4): positions, velocities, chamber and
/// supply pressures, and contact forces where force sensing is on. Never the
/// plant's true parameters, the bristle states, or accelerations. Generic over
/// the scalar so that the closed loop can be linearized with dual numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<T: RealField + Copy = f64> {
    /// Time (s).
    pub t: f64,
    /// Number of robots.
    pub n: usize,
    /// Object pose X (m, m, rad).
    pub pose: Vector3<T>,
    /// Object velocity Ẋ.
    pub vel: Vector3<T>,
    /// Joint angles per robot (rad).
    pub q: [Vector3<T>; MAX_ROBOTS],
    /// Joint rates per robot (rad/s).
    pub qd: [Vector3<T>; MAX_ROBOTS],
    /// Piston positions (m).
    pub x_piston: [T; MAX_CYL],
    /// Piston speeds (m/s).
    pub xd_piston: [T; MAX_CYL],
    /// Blind-side pressures (Pa).
    pub p_in: [T; MAX_CYL],
    /// Rod-side pressures (Pa).
    pub p_out: [T; MAX_CYL],
    /// Supply pressure (Pa).
    pub p_s: f64,
    /// Contact wrenches from force sensors (only when the controller asks for them).
    pub f_c: Option<[Vector3<T>; MAX_ROBOTS]>,
    /// Object acceleration Ẍ (only for the controller that is allowed to
    /// measure it, 6.1 of the thesis; SPEC §4).
    pub acc: Option<Vector3<T>>,
}
