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

/// Largest admissible value of `h σ0 |ẋ| / min(F_sl, F_st)` for one RK4 sub-step of
/// [`integrate_lugre`]. The bristle equation is linear in z with rate
/// −σ0|ẋ|/s(ẋ) and s(ẋ) ≥ min(F_sl, F_st), so every sub-step has |λh| ≤ 0.25, where
/// the RK4 amplification factor lies in (0, 1) (no overshoot of z_ss) and its
/// relative error against e^{λh} is at most 1.0e-5 per sub-step.
pub const LUGRE_MAX_STEP_RATIO: f64 = 0.25;

/// Number of RK4 sub-steps [`integrate_lugre`] uses on the sample interval
/// `[k dt, (k+1) dt]` with end velocities `va`, `vb` (1 for non-finite input).
pub fn lugre_substeps(p: &LuGre, dt: f64, va: f64, vb: f64) -> usize {
    let rate = p.sigma0 * va.abs().max(vb.abs()) / p.f_sl.min(p.f_st);
    let r = (dt * rate / LUGRE_MAX_STEP_RATIO).ceil();
    if r.is_finite() && r >= 1.0 {
        r as usize
    } else {
        1
    }
}

/// Integrate the bristle state along a sampled piston-velocity profile.
///
/// `v[k] = ẋ(k dt)`; between samples ẋ is the linear interpolant. Each sample
/// interval is split into [`lugre_substeps`] classical RK4 steps (the bristle
/// dynamics are stiff at speed: eigenvalue −σ0|ẋ|/s(ẋ)). Returns `(z[k], F_fr[k])`
/// at every sample, with `z[0] = z0` and `F_fr[k]` from [`Friction::eval`] at
/// `(v[k], z[k])`. An empty profile gives empty vectors.
pub fn integrate_lugre(p: &LuGre, z0: f64, dt: f64, v: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = v.len();
    let mut zs = Vec::with_capacity(n);
    let mut fs = Vec::with_capacity(n);
    if n == 0 {
        return (zs, fs);
    }
    let model = Friction::LuGre(*p);
    let mut z = z0;
    zs.push(z);
    fs.push(model.eval(v[0], z).0);
    for k in 1..n {
        let (va, vb) = (v[k - 1], v[k]);
        let m = lugre_substeps(p, dt, va, vb);
        let h = dt / m as f64;
        let dv = (vb - va) / m as f64;
        for j in 0..m {
            let v0 = va + dv * j as f64;
            let vh = v0 + 0.5 * dv;
            let v1 = if j + 1 == m { vb } else { v0 + dv };
            let k1 = p.zdot(v0, z);
            let k2 = p.zdot(vh, z + 0.5 * h * k1);
            let k3 = p.zdot(vh, z + 0.5 * h * k2);
            let k4 = p.zdot(v1, z + h * k3);
            z += h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4);
        }
        zs.push(z);
        fs.push(model.eval(vb, z).0);
    }
    (zs, fs)
}
