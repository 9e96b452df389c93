//! Uncoordinated proportional position control, one loop per cylinder (Ch. 8):
//! u_j = K_P (x_d,j − x_j), with x_d the piston positions of a target object
//! pose (inverse kinematics of each robot).
//!
//! On the closed chain this baseline is poor by nature (SPEC §4): at the
//! rig's 2000 V/m the linearized loop is unstable, and at stable gains the
//! cylinders fight each other and build large internal forces.

use nalgebra::{RealField, Vector3};

use crate::c;

use crate::config::check::num;
use crate::control::traits::{Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::Plant;
use crate::control::mechanism::Mechanism;
use crate::control::reference::{Reference, ReferenceConfig};
use crate::MAX_CYL;

/// Proportional piston-position controller.
#[derive(Debug, Clone)]
pub struct Proportional {
    /// Gain K_P (V/m).
    pub gain: f64,
    /// Target object pose (m, m, rad).
    pub target: Vector3<f64>,
    /// Target piston positions (m).
    pub x_d: [f64; MAX_CYL],
    n_cyl: usize,
    /// The kinematics, for the piston positions of a target shifted by the host
    /// ([`Measurement::x_d_offset`]).
    plant: Plant,
}

impl Proportional {
    /// Build for `plant` (its kinematics only) with gain (V/m) and target pose.
    pub fn new(plant: &Plant, gain: f64, target: Vector3<f64>) -> Result<Self> {
        if !(gain.is_finite() && gain > 0.0) {
            return Err(Error::config("controller.gain", format!("must be positive and finite, got {}", num(gain))));
        }
        let xs = plant.piston_positions(&target).map_err(|e| Error::config("controller.target", e.to_string()))?;
        let mut x_d = [0.0; MAX_CYL];
        x_d[..xs.len()].copy_from_slice(&xs);
        Ok(Proportional { gain, target, x_d, n_cyl: xs.len(), plant: plant.clone() })
    }
}

impl Proportional {
    /// u = K_P (x_d − x) with x_d the piston positions of `target` + δ; `shifted`: δ is not known to
    /// be zero (on dual numbers it may carry a direction even at zero), so x_d is recomputed.
    fn law<T: RealField + Copy>(&self, m: &Measurement<T>, u: &mut [T], shifted: bool) -> Result<()> {
        let x_d = if shifted { self.plant.piston_positions_t(&(self.target.map(c::<T>) + m.x_d_offset))? } else { self.x_d.map(c::<T>) };
        for (k, uk) in u.iter_mut().enumerate().take(self.n_cyl) {
            *uk = (x_d[k] - m.x_piston[k]) * c::<T>(self.gain);
        }
        Ok(())
    }
}

impl Controller for Proportional {
    fn update(&self, m: &Measurement, _xc: &[f64], u: &mut [f64], _dxc: &mut [f64]) -> Result<()> {
        self.law(m, u, m.x_d_offset != Vector3::zeros())
    }

    fn update_dual(&self, m: &Measurement<num_dual::Dual64>, _xc: &[num_dual::Dual64], u: &mut [num_dual::Dual64], _dxc: &mut [num_dual::Dual64]) -> Result<()> {
        self.law(m, u, true)
    }

    fn reference(&self, _t: f64) -> Vector3<f64> {
        self.target
    }
}

/// Proportional tracking, one loop per cylinder (the baseline of thesis
/// Section 8.3, experiment 2): u_j = K_P (x_d,j(t) − x_j), with x_d,j the
/// piston positions of the reference pose X^d(t) on any [`Mechanism`].
#[derive(Debug, Clone)]
pub struct ProportionalTracking<M: Mechanism> {
    /// Gain K_P (V/m).
    pub gain: f64,
    /// The mechanism (its inverse kinematics).
    pub model: M,
    /// The reference.
    pub reference: Reference,
}

impl<M: Mechanism> ProportionalTracking<M> {
    /// Build; errors name the field.
    pub fn new(model: M, gain: f64, reference: &ReferenceConfig) -> Result<Self> {
        if !(gain.is_finite() && gain > 0.0) {
            return Err(Error::config("controller.gain", format!("must be positive and finite, got {}", num(gain))));
        }
        let reference = Reference::new(reference)?;
        model.piston_positions(&reference.start()).map_err(|e| Error::config("controller.reference", e.to_string()))?;
        Ok(ProportionalTracking { gain, model, reference })
    }
}

impl<M: Mechanism + 'static> Controller for ProportionalTracking<M> {
    fn update(&self, m: &Measurement, _xc: &[f64], u: &mut [f64], _dxc: &mut [f64]) -> Result<()> {
        let xd = self.model.piston_positions(&self.reference.desired(m)[0])?;
        for (k, uk) in u.iter_mut().enumerate().take(self.model.nc()) {
            *uk = self.gain * (xd[k] - m.x_piston[k]);
        }
        Ok(())
    }

    fn reference(&self, t: f64) -> Vector3<f64> {
        self.reference.eval(t).x
    }
}
