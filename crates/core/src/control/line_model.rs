//! The controller's model of the single-axis rig (thesis Ch. 8): robots of
//! one prismatic joint each, on one line, holding an object with one DOF
//! (the first component of the object-space 3-vectors; the others stay zero).
//!
//! With directions d_i = ±1 the piston speeds are J_aᵀẊ = (d₁Ẋ, d₂Ẋ) and
//! J_a y = d₁y₁ + d₂y₂. The object is rigid in the controller's model and the
//! line is horizontal, so M = m_r1 + m_r2 + m_o, D = 0, G = 0, linear in
//! θ = (m_r1, m_r2, m_o) (then σ12 per cylinder). On the line the three mass
//! columns of the regressor are equal, and so are the two σ12 columns: only
//! the sums M̂ and Σσ̂12 are identifiable, adapted with the *sum* of their
//! weights (w = 1/3 per mass and ½·10⁵ per σ12 give Table 8.1's diag(1, 10⁵)
//! for (M, σ12)). An object force τ and an
//! internal-force command f are shared as F_c,i = α_i τ + v_i f with
//! v = (−1, +1) (f > 0 stretches the object), and the cylinder forces are
//! d_i F_c,i. The internal force is measured by the load cell on actuator 1
//! only: F_int ≈ F_c² = −F_c¹ (8.3)–(8.4), neglecting m Ẍ (≤ 0.45 N on the
//! thesis's reference).

use nalgebra::{RealField, Vector3};

use crate::c;
use crate::control::internal::InternalBasis;
use crate::control::mechanism::Mechanism;
use crate::error::{Error, Result};
use crate::model::friction::LuGre;
use crate::model::hydraulics::{Actuator, Hydraulics};
use crate::model::rig::{RigConfig, RigPlant};
use crate::signal::Measurement;
use crate::MAX_CYL;

/// The single-axis mechanism.
#[derive(Debug, Clone)]
pub struct LineModel {
    /// The nominal rig (kinematics, valves, areas; its masses and friction
    /// give the nominal θ and g(ẋ)).
    pub rig: RigPlant,
    /// Load shares α_i (sum 1).
    pub alpha: [f64; 2],
}

/// Terms of the line: nothing depends on the pose.
#[derive(Debug, Clone, Copy)]
pub struct LineTerms;

impl LineModel {
    /// From a nominal rig configuration; the load shares default to the
    /// nominal body masses (m₁, m₂)/(m₁ + m₂) (rod + plates on each side),
    /// which makes the commanded internal force the spring tension when the
    /// masses are right (body 1: m₁Ẍ = α₁MẌ − f + T, so T = f exactly).
    pub fn new(nominal: &RigConfig, alpha: Option<[f64; 2]>) -> Result<Self> {
        let rig = RigPlant::new(nominal)?;
        let m = rig.body_mass[0] + rig.body_mass[1];
        let alpha = alpha.unwrap_or([rig.body_mass[0] / m, rig.body_mass[1] / m]);
        if !(alpha.iter().all(|a| a.is_finite() && *a >= 0.0) && (alpha[0] + alpha[1] - 1.0).abs() < 1e-9) {
            return Err(Error::config("controller.alpha", format!("load shares must be non-negative and sum to 1, got {alpha:?}")));
        }
        Ok(LineModel { rig, alpha })
    }
}

impl Mechanism for LineModel {
    type Terms<T: RealField + Copy> = LineTerms;

    fn n(&self) -> usize {
        2
    }
    fn nc(&self) -> usize {
        2
    }
    fn dof(&self) -> usize {
        1
    }
    fn n_theta_robot(&self) -> usize {
        1
    }
    fn n_theta_object(&self) -> usize {
        1
    }
    fn theta_nominal(&self) -> Vec<f64> {
        let a = &self.rig.config.actuators;
        vec![a[0].moving_mass, a[1].moving_mass, self.rig.object_mass()]
    }
    fn phi_nominal(&self) -> Vec<f64> {
        self.rig.actuators.iter().flat_map(|a| [a.beta * a.k_valve * a.k_sp, a.beta]).collect()
    }
    fn lugre(&self) -> Option<LuGre> {
        Some(self.rig.lugre)
    }
    fn hydraulics(&self) -> &Hydraulics {
        &self.rig.hydraulics
    }
    #[inline]
    fn actuator(&self, k: usize) -> &Actuator {
        &self.rig.actuators[k]
    }
    fn piston_positions(&self, pose: &Vector3<f64>) -> Result<[f64; MAX_CYL]> {
        let mut out = [0.0; MAX_CYL];
        for (k, o) in out.iter_mut().enumerate().take(2) {
            *o = self.rig.x0[k] + self.rig.dir[k] * pose[0];
        }
        Ok(out)
    }
    #[inline]
    fn terms_into<T: RealField + Copy>(&self, _x: &Vector3<T>, _w: &Vector3<T>, _out: &mut LineTerms) -> Result<()> {
        Ok(())
    }
    #[inline]
    fn blank_terms<T: RealField + Copy>(&self) -> LineTerms {
        LineTerms
    }
    #[inline]
    fn ja_t<T: RealField + Copy>(&self, _t: &LineTerms, v: &Vector3<T>) -> [T; MAX_CYL] {
        let mut out = [T::zero(); MAX_CYL];
        out[0] = v[0] * c::<T>(self.rig.dir[0]);
        out[1] = v[0] * c::<T>(self.rig.dir[1]);
        out
    }
    #[inline]
    fn ja<T: RealField + Copy>(&self, _t: &LineTerms, y: &[T]) -> Vector3<T> {
        Vector3::new(y[0] * c::<T>(self.rig.dir[0]) + y[1] * c::<T>(self.rig.dir[1]), T::zero(), T::zero())
    }
    #[inline]
    fn ja_column<T: RealField + Copy>(&self, _t: &LineTerms, k: usize) -> Vector3<T> {
        Vector3::new(c::<T>(self.rig.dir[k]), T::zero(), T::zero())
    }
    #[inline]
    fn dynamics_theta<T: RealField + Copy>(&self, _t: &LineTerms, th: &[T], _w: &Vector3<T>, _v: &Vector3<T>, a: &Vector3<T>) -> Vector3<T> {
        Vector3::new((th[0] + th[1] + th[2]) * a[0], T::zero(), T::zero())
    }
    #[inline]
    fn regressor<T: RealField + Copy>(&self, _t: &LineTerms, _w: &Vector3<T>, _v: &Vector3<T>, a: &Vector3<T>, out: &mut [T]) {
        for k in 0..3 {
            out[3 * k] = a[0];
            out[3 * k + 1] = T::zero();
            out[3 * k + 2] = T::zero();
        }
    }
    #[inline]
    fn distribute<T: RealField + Copy>(&self, _basis: InternalBasis, _t: &LineTerms, tau: &Vector3<T>, cmd: &[T]) -> [T; MAX_CYL] {
        let mut f = [T::zero(); MAX_CYL];
        let v = [-1.0, 1.0];
        for (k, fk) in f.iter_mut().enumerate().take(2) {
            *fk = (c::<T>(self.alpha[k]) * tau[0] + c::<T>(v[k]) * cmd[0]) * c::<T>(self.rig.dir[k]);
        }
        f
    }
    fn n_internal(&self, _basis: InternalBasis) -> usize {
        1
    }
    fn internal_measured<T: RealField + Copy>(&self, _basis: InternalBasis, m: &Measurement<T>, _t: &LineTerms, out: &mut [T]) -> Result<()> {
        let f_c = m.f_c.ok_or_else(|| Error::config("controller.k_int", "internal-force feedback needs the load cell"))?;
        out[0] = -f_c[0][0]; // (8.4)
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::plant_model::PlantModel;

    /// J_aᵀ maps the object velocity to the rig's piston speeds; J_a is its
    /// adjoint; distribute reproduces τ through J_a and the command through
    /// the measured internal force at rest.
    #[test]
    fn line_maps_match_the_rig() {
        let m = LineModel::new(&RigConfig::default(), None).unwrap();
        let mut cfg = RigConfig::default();
        cfg.object.rigid = true;
        let plant = RigPlant::new(&cfg).unwrap();
        let mut x = plant.initial_state();
        x[1] = 0.07;
        let meas = plant.measure(0.0, &x, crate::signal::Needs::new(false, false)).unwrap();
        let v = Vector3::new(0.07, 0.0, 0.0);
        let xd: [f64; MAX_CYL] = m.ja_t(&LineTerms, &v);
        assert_eq!(&xd[..2], &meas.xd_piston[..2]);
        let y = [30.0, -70.0];
        let jy: Vector3<f64> = m.ja(&LineTerms, &y);
        assert!((jy.dot(&v) - (y[0] * xd[0] + y[1] * xd[1])).abs() < 1e-12);
        let tau = Vector3::new(120.0, 0.0, 0.0);
        let f: [f64; MAX_CYL] = m.distribute(InternalBasis::Thesis, &LineTerms, &tau, &[55.0]);
        let back: Vector3<f64> = m.ja(&LineTerms, &f[..2]);
        assert!((back[0] - 120.0).abs() < 1e-12);
        // cylinder forces of a pure command f stretch the object by f: F_c¹ = −f
        let f: [f64; MAX_CYL] = m.distribute(InternalBasis::Thesis, &LineTerms, &Vector3::zeros(), &[55.0]);
        assert!((f[0] * m.rig.dir[0] + 55.0).abs() < 1e-12 && (f[1] * m.rig.dir[1] - 55.0).abs() < 1e-12);
    }
}
