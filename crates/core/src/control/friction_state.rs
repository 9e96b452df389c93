//! The estimate and observer block that the friction-compensating
//! controllers (6.1, 6.2, DSC) share: its layout [θ̂, φ̂, σ̂0, σ̂1, ẑ0, ẑ1] in
//! the controller state, its initial values, and its adaptation gains.

use crate::control::friction_comp::{theta_nominal_f, BristleModel};
use crate::control::gains::{cyl_gains, phi_gains, positive_gains, robot_gains};
use crate::control::mechanism::Mechanism;
use crate::control::model::{ControllerModel, MAX_THETA};
use crate::error::{Error, Result};
use nalgebra::RealField;
use crate::model::arm::N_THETA_ARM;
use crate::MAX_CYL;

/// Largest extended θ (robots, object, σ12 per cylinder).
pub const MAX_THETA_F: usize = MAX_THETA + MAX_CYL;

/// F̂_fc = σ̂0 ẑ0 − σ̂1 ratio ẑ1 (6.11), with `ratio` = |ẋ|/g(ẋ) ([`BristleModel::ratio`]): the
/// dry-friction estimate every friction controller's law adds to its desired force, and what the
/// loops record as `F_fc_hat`.
#[inline(always)]
pub fn dry_estimate<T: RealField + Copy>(s0: T, z0: T, s1: T, z1: T, ratio: T) -> T {
    s0 * z0 - s1 * ratio * z1
}

/// Offsets of the blocks of a friction controller state [θ̂, φ̂, σ̂0, σ̂1, ẑ0, ẑ1, …].
#[derive(Debug, Clone, Copy)]
pub struct FrictionLayout {
    /// Start of θ̂.
    pub th: usize,
    /// n_θ (extended).
    pub nt: usize,
    /// Number of cylinders.
    pub nc: usize,
}

impl FrictionLayout {
    /// Start of φ̂.
    pub fn phi(&self) -> usize {
        self.th + self.nt
    }
    /// Start of σ̂0.
    pub fn s0(&self) -> usize {
        self.phi() + 2 * self.nc
    }
    /// Start of σ̂1.
    pub fn s1(&self) -> usize {
        self.s0() + self.nc
    }
    /// Start of ẑ0.
    pub fn z0(&self) -> usize {
        self.s1() + self.nc
    }
    /// Start of ẑ1.
    pub fn z1(&self) -> usize {
        self.z0() + self.nc
    }
    /// End of the block.
    pub fn end(&self) -> usize {
        self.z1() + self.nc
    }
    /// [`dry_estimate`] of cylinder `k` from the block's estimates in `xc`.
    #[inline(always)]
    pub fn dry_estimate<T: RealField + Copy>(&self, k: usize, ratio: T, xc: &[T]) -> T {
        dry_estimate(xc[self.s0() + k], xc[self.z0() + k], xc[self.s1() + k], xc[self.z1() + k], ratio)
    }
    /// [`FrictionLayout::dry_estimate`] of every cylinder at piston speeds `xd_piston`, with g of the
    /// controller's `bristle` model, into `out` (what the loops record as `F_fc_hat`).
    pub fn friction_estimate(&self, bristle: &BristleModel, xd_piston: &[f64], xc: &[f64], out: &mut [f64]) {
        for (k, f) in out[..self.nc].iter_mut().enumerate() {
            *f = self.dry_estimate(k, bristle.ratio(xd_piston[k]), xc);
        }
    }
    /// State names of the block.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = (0..self.nt).map(|k| format!("theta_hat[{k}]")).collect();
        for k in 0..self.nc {
            v.push(format!("phi_hat[{k},0]"));
            v.push(format!("phi_hat[{k},1]"));
        }
        for name in ["sigma0_hat", "sigma1_hat", "z0_hat", "z1_hat"] {
            v.extend((0..self.nc).map(|k| format!("{name}[{k}]")));
        }
        v
    }
}

/// Initial estimates [θ̂, φ̂, σ̂0, σ̂1] and the nominal values they scale.
pub fn initial_estimates<M: Mechanism>(model: &M, scale_robot: f64, scale_object: f64, scale_friction: f64, scale_phi: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    for (f, v) in [
        ("controller.theta_hat0_scale_robot", scale_robot),
        ("controller.theta_hat0_scale_object", scale_object),
        ("controller.friction_hat0_scale", scale_friction),
        ("controller.phi_hat0_scale", scale_phi),
    ] {
        positive_gains(f, &[v])?;
    }
    let (n, nc) = (model.n(), model.nc());
    let n_rob = n * model.n_theta_robot();
    let bristle = BristleModel::new(model)?;
    let mut nominal = theta_nominal_f(model);
    let mut init: Vec<f64> = nominal
        .iter()
        .enumerate()
        .map(|(k, v)| {
            v * if k < n_rob {
                scale_robot
            } else if k < Mechanism::n_theta(model) {
                scale_object
            } else {
                scale_friction
            }
        })
        .collect();
    let phi = Mechanism::phi_nominal(model);
    init.extend(phi.iter().map(|p| p * scale_phi));
    nominal.extend(phi);
    for p in [bristle.lugre.sigma0, bristle.lugre.sigma1] {
        nominal.extend(std::iter::repeat_n(p, nc));
        init.extend(std::iter::repeat_n(p * scale_friction, nc));
    }
    Ok((nominal, init))
}

/// Adaptation gains of θ (robots, object, σ12) from the robot list (one
/// robot's values for every robot, or every robot's in turn), the object and
/// the per-cylinder lists, checked against the mechanism's θ layout.
#[allow(clippy::too_many_arguments)]
pub fn per_robot_theta<M: Mechanism>(model: &M, field_robot: &str, robot: &[f64], field_object: &str, object: &[f64], field_s12: &str, s12: &[f64]) -> Result<Vec<f64>> {
    let (n, nc) = (model.n(), model.nc());
    let (nr, no) = (model.n_theta_robot(), model.n_theta_object());
    let mut v = robot_gains(field_robot, robot, nr, n)?;
    if object.len() != no {
        return Err(Error::config(field_object, format!("needs {no} values (one per inertial parameter of the object), got {}", object.len())));
    }
    positive_gains(field_object, object)?;
    let s = cyl_gains(field_s12, s12, nc)?;
    v.extend_from_slice(object);
    v.extend_from_slice(&s[..nc]);
    Ok(v)
}

/// The adaptation and valve gains of the Ch. 6 friction controllers (6.1, 6.2) as fixed-size arrays, validated.
#[derive(Debug, Clone)]
pub(crate) struct FrictionGains {
    pub k_f: [f64; MAX_CYL],
    pub gamma_f: [f64; MAX_CYL],
    pub gamma_theta: Vec<f64>,
    pub gamma_phi: Vec<f64>,
    pub g_s0: [f64; MAX_CYL],
    pub g_s1: [f64; MAX_CYL],
    pub gz0: [f64; MAX_CYL],
    pub gz1: [f64; MAX_CYL],
}

impl FrictionGains {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(model: &ControllerModel, k_f: &[f64], gamma_f: &[f64], g_robot: &[f64], g_object: &[f64], g_s12: &[f64], g_phi: &[f64], g_s0: &[f64], g_s1: &[f64], gz0: &[f64], gz1: &[f64]) -> Result<Self> {
        let (n, nc) = (model.n(), model.nc());
        let mut gamma_theta = robot_gains("controller.gamma_theta_robot", g_robot, N_THETA_ARM, n)?;
        if g_object.len() != 2 {
            return Err(Error::config("controller.gamma_theta_object", "needs 2 values"));
        }
        positive_gains("controller.gamma_theta_object", g_object)?;
        let s12 = cyl_gains("controller.gamma_theta_sigma12", g_s12, nc)?;
        gamma_theta.extend_from_slice(g_object);
        gamma_theta.extend_from_slice(&s12[..nc]);
        Ok(FrictionGains {
            k_f: cyl_gains("controller.k_f", k_f, nc)?,
            gamma_f: cyl_gains("controller.gamma_f", gamma_f, nc)?,
            gamma_theta,
            gamma_phi: phi_gains("controller.gamma_phi", g_phi, nc)?,
            g_s0: cyl_gains("controller.gamma_sigma0", g_s0, nc)?,
            g_s1: cyl_gains("controller.gamma_sigma1", g_s1, nc)?,
            gz0: cyl_gains("controller.gamma_z0", gz0, nc)?,
            gz1: cyl_gains("controller.gamma_z1", gz1, nc)?,
        })
    }
}

/// [`FrictionGains::new`] from a controller configuration with the Section 6.3
/// gain fields (`k_f`, `gamma_f`, `gamma_theta_robot`, `gamma_theta_object`,
/// `gamma_theta_sigma12`, `gamma_phi`, `gamma_sigma0`, `gamma_sigma1`,
/// `gamma_z0`, `gamma_z1`), as the configs of 6.1 and 6.2 have them.
macro_rules! friction_gains {
    ($model:expr, $cfg:expr) => {
        $crate::control::friction_state::FrictionGains::new(
            $model,
            &$cfg.k_f,
            &$cfg.gamma_f,
            &$cfg.gamma_theta_robot,
            &$cfg.gamma_theta_object,
            &$cfg.gamma_theta_sigma12,
            &$cfg.gamma_phi,
            &$cfg.gamma_sigma0,
            &$cfg.gamma_sigma1,
            &$cfg.gamma_z0,
            &$cfg.gamma_z1,
        )
    };
}
pub(crate) use friction_gains;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_estimate_is_6_11_with_the_nominal_stribeck_curve() {
        let mut cfg = crate::config::magnum();
        cfg.friction.model = crate::config::FrictionModel::Lugre;
        let model = ControllerModel::new(&cfg).unwrap();
        let bristle = BristleModel::new(&model).unwrap();
        let l = bristle.lugre;
        let nc = model.nc();
        // a block after 6 other states (as the 6.2 controller's), θ̂ of 3 entries; every entry distinct
        let lay = FrictionLayout { th: 6, nt: 3, nc };
        let xc: Vec<f64> = (0..lay.end()).map(|k| 0.5 + 0.37 * k as f64).collect();
        let v: Vec<f64> = (0..nc).map(|k| 0.02 * (k as f64 - 2.5)).collect(); // both signs, one near zero
        let mut out = vec![f64::NAN; nc];
        lay.friction_estimate(&bristle, &v, &xc, &mut out);
        for k in 0..nc {
            // s(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²) (2.33a), g = s/σ0, written out here
            let s = l.f_sl + (l.f_st - l.f_sl) * (-(v[k] / l.v_s).powi(2)).exp();
            let ratio = v[k].abs() * l.sigma0 / s;
            let (s0, s1, z0, z1) = (xc[6 + 3 + 2 * nc + k], xc[6 + 3 + 3 * nc + k], xc[6 + 3 + 4 * nc + k], xc[6 + 3 + 5 * nc + k]);
            let want = s0 * z0 - s1 * ratio * z1;
            assert!((out[k] - want).abs() <= 1e-12 * want.abs(), "cylinder {k}: {} vs {want}", out[k]);
        }
    }
}
