//! One sample of a reference: the pose and its first three time derivatives.

use nalgebra::Vector3;

/// One sample of a reference: pose X^d and its first three time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Pose X^d (m, m, rad).
    pub x: Vector3<f64>,
    /// Velocity Ẋ^d (m/s, m/s, rad/s).
    pub v: Vector3<f64>,
    /// Acceleration Ẍ^d (m/s², m/s², rad/s²).
    pub a: Vector3<f64>,
    /// Jerk X^d‴ (m/s³, m/s³, rad/s³).
    pub j: Vector3<f64>,
}

impl RefSample {
    /// A pose held still: all derivatives zero.
    pub(crate) fn hold(x: Vector3<f64>) -> Self {
        RefSample { x, v: Vector3::zeros(), a: Vector3::zeros(), j: Vector3::zeros() }
    }
}
