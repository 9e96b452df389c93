//! Planar rigid object (payload) dynamics, M_o Ẍ + D_o Ẋ + G_o = W F_c (2.11).
//!
//! For the planar case E = I and, with X = (x_o, y_o, ψ_o) about the centre
//! of mass, M_o = diag(m, m, I_o), D_o = 0 and G_o = (0, m g, 0).

use nalgebra::{Matrix3, RealField, Vector3};

use crate::c;

/// Inertial parameters of the object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectParams {
    /// Mass (kg).
    pub mass: f64,
    /// Moment of inertia about the centre of mass (kg m²).
    pub inertia: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl ObjectParams {
    /// M_o = diag(m, m, I_o).
    #[inline]
    pub fn mass_matrix<T: RealField + Copy>(&self) -> Matrix3<T> {
        Matrix3::from_diagonal(&Vector3::new(c(self.mass), c(self.mass), c(self.inertia)))
    }

    /// Gravity wrench G_o = (0, m g, 0) (the object's weight, object space).
    #[inline]
    pub fn gravity<T: RealField + Copy>(&self) -> Vector3<T> {
        Vector3::new(T::zero(), c(self.mass * self.g), T::zero())
    }

    /// Kinetic energy ½ Ẋᵀ M_o Ẋ (J).
    #[inline]
    pub fn kinetic_energy(&self, xd: &Vector3<f64>) -> f64 {
        0.5 * (self.mass * (xd[0] * xd[0] + xd[1] * xd[1]) + self.inertia * xd[2] * xd[2])
    }

    /// Potential energy m g y_o (J).
    #[inline]
    pub fn potential_energy(&self, x: &Vector3<f64>) -> f64 {
        self.mass * self.g * x[1]
    }
}
