//! Cylinder friction: LuGre (2.31)–(2.33) or viscous only ((3.6), K_damp).
//!
//! LuGre: F_fr = σ0 z + σ1 ż + σ2 ẋ, ż = ẋ − σ0 |ẋ| z / s(ẋ) with
//! s(ẋ) = σ0 g(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²) (2.33a).
//! The bristle state z is part of the plant state for every model (its
//! derivative is zero unless LuGre is active), so the state layout does not
//! depend on the friction model.
//!
//! Dissipation (SPEC §7 (d)): with S = ½ σ0 z² and w = sgn(ẋ) z σ0 / s(ẋ),
//! ẋ F_fr − Ṡ = (σ1 + σ2 − σ1 w) ẋ² + s(ẋ) |ẋ| w². The thesis's pointwise claim
//! ẋ F_fr ≥ 0 (5.14) is false in general; see the tests.

use nalgebra::RealField;

use crate::c;

/// LuGre parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuGre {
    /// Bristle stiffness σ0 (N/m).
    pub sigma0: f64,
    /// Bristle damping σ1 (N s/m).
    pub sigma1: f64,
    /// Viscous coefficient σ2 (N s/m).
    pub sigma2: f64,
    /// Stiction force F_st (N).
    pub f_st: f64,
    /// Slip (Coulomb) force F_sl (N).
    pub f_sl: f64,
    /// Stribeck velocity ẋ_s (m/s).
    pub v_s: f64,
}

/// Friction model of a cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Friction {
    /// No friction.
    None,
    /// F_fr = k ẋ.
    Viscous(f64),
    /// LuGre with its bristle state.
    LuGre(LuGre),
}

impl LuGre {
    /// s(ẋ) = σ0 g(ẋ) = F_sl + (F_st − F_sl) e^{−(ẋ/ẋ_s)²} (N).
    #[inline]
    pub fn stribeck<T: RealField + Copy>(&self, v: T) -> T {
        let r = v / c::<T>(self.v_s);
        c::<T>(self.f_sl) + c::<T>(self.f_st - self.f_sl) * (-(r * r)).exp()
    }

    /// Bristle dynamics ż (2.32).
    #[inline]
    pub fn zdot<T: RealField + Copy>(&self, v: T, z: T) -> T {
        v - c::<T>(self.sigma0) * v.abs() * z / self.stribeck(v)
    }

    /// Steady-sliding bristle deflection z_ss = sgn(ẋ) s(ẋ)/σ0.
    pub fn z_steady(&self, v: f64) -> f64 {
        v.signum() * self.stribeck(v) / self.sigma0
    }

    /// The Barabanov–Ortega passivity condition σ2 ≥ σ1 (F_st − F_sl)/F_sl (SPEC §7 (d)).
    pub fn is_passive(&self) -> bool {
        self.sigma2 >= self.sigma1 * (self.f_st - self.f_sl) / self.f_sl
    }
}

impl Friction {
    /// Friction force F_fr and bristle rate ż for piston speed `v` and state `z`.
    #[inline]
    pub fn eval<T: RealField + Copy>(&self, v: T, z: T) -> (T, T) {
        match self {
            Friction::None => (T::zero(), T::zero()),
            Friction::Viscous(k) => (c::<T>(*k) * v, T::zero()),
            Friction::LuGre(p) => {
                let zd = p.zdot(v, z);
                (c::<T>(p.sigma0) * z + c::<T>(p.sigma1) * zd + c::<T>(p.sigma2) * v, zd)
            }
        }
    }
}
