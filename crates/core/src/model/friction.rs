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
        let r = v * c::<T>(self.v_s.recip()); // the reciprocal is the parameters' alone, off v's chain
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

    /// Dry-friction part of the LuGre force, F_fc = σ0 z − σ1 (|ẋ|/g(ẋ)) z with g(ẋ) = s(ẋ)/σ0,
    /// so that F_fr = σ0 z + σ1 ż + σ2 ẋ = F_fc + (σ1 + σ2) ẋ ((2.31)–(2.33) with (2.32) for ż).
    #[inline]
    pub fn dry_part(&self, v: f64, z: f64) -> f64 {
        self.sigma0 * z - self.sigma1 * (v.abs() * self.sigma0 / self.stribeck(v)) * z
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Chapter 5 values (thesis §5.1.2).
    const CH5: LuGre = LuGre { sigma0: 2.0e5, sigma1: 400.0, sigma2: 200.0, f_st: 1100.0, f_sl: 900.0, v_s: 0.002 };

    /// ẋF_fr − Ṡ with S = ½σ0 z², both from the model's own `eval` (F_fr, ż).
    fn supply_minus_storage_rate(p: &LuGre, v: f64, z: f64) -> (f64, f64) {
        let (f, zd) = Friction::LuGre(*p).eval(v, z);
        let terms = [v * f, p.sigma0 * z * zd];
        // scale of the cancelling terms, for a rounding tolerance
        let scale = terms[0].abs() + terms[1].abs() + (p.sigma0 * z * v).abs() + (p.sigma1 * zd * v).abs();
        (terms[0] - terms[1], scale)
    }

    /// Right-hand side of SPEC §7 (d): (σ1 + σ2 − σ1 w) ẋ² + s(ẋ)|ẋ| w², w = sgn(ẋ) σ0 z / s(ẋ).
    fn dissipation_formula(p: &LuGre, v: f64, z: f64) -> f64 {
        let s = p.stribeck(v);
        let w = v.signum() * p.sigma0 * z / s;
        (p.sigma1 + p.sigma2 - p.sigma1 * w) * v * v + s * v.abs() * w * w
    }

    fn trapz(dt: f64, y: &[f64]) -> f64 {
        y.windows(2).map(|w| 0.5 * dt * (w[0] + w[1])).sum()
    }

    /// Piecewise-linear profile through knots (value, number of samples to reach it).
    fn profile(v0: f64, knots: &[(f64, usize)]) -> Vec<f64> {
        let mut v = vec![v0];
        for &(target, n) in knots {
            let start = *v.last().unwrap();
            v.extend((1..=n).map(|i| start + (target - start) * i as f64 / n as f64));
        }
        v
    }

    fn params() -> impl Strategy<Value = LuGre> {
        (3.0f64..6.0, 0.0f64..4.0, 0.0f64..4.0, 1.0f64..3.3, 0.0f64..1.0, -4.0f64..-1.0).prop_map(
            |(ls0, ls1, ls2, lsl, ratio, lvs)| {
                let f_sl = 10f64.powf(lsl);
                LuGre {
                    sigma0: 10f64.powf(ls0),
                    sigma1: 10f64.powf(ls1) - 1.0,
                    sigma2: 10f64.powf(ls2) - 1.0,
                    f_st: f_sl * (1.0 + ratio),
                    f_sl,
                    v_s: 10f64.powf(lvs),
                }
            },
        )
    }

    #[test]
    fn rk4_matches_exact_solution_at_constant_speed() {
        for v in [1e-3, 0.05, -0.3, 2.0, 20.0] {
            let p = CH5;
            let a = p.sigma0 * f64::abs(v) / p.stribeck(v);
            let zss = p.z_steady(v);
            let z0 = -0.9 * p.f_st / p.sigma0 * v.signum();
            let dt = 0.05 / a; // 20 samples per time constant, 1 sub-step each
            let n = 200;
            let (z, f) = integrate_lugre(&p, z0, dt, &vec![v; n]);
            assert_eq!((z.len(), f.len()), (n, n));
            for (k, zk) in z.iter().enumerate() {
                let exact = zss + (z0 - zss) * (-a * dt * k as f64).exp();
                assert!((zk - exact).abs() <= 1e-6 * (z0 - zss).abs(), "v {v} k {k}: {zk} vs {exact}");
            }
            // coarse samples: sub-stepping keeps it accurate and stable
            let (zc, _) = integrate_lugre(&p, z0, 40.0 / a, &[v; 3]);
            assert!((zc[2] - zss).abs() <= 1e-9 * zss.abs(), "coarse {v}: {} vs {zss}", zc[2]);
            // bound uses s ≥ F_sl, so at least 40 / 0.25 sub-steps
            assert!(lugre_substeps(&p, 40.0 / a, v, v) >= 160);
        }
        assert_eq!(integrate_lugre(&CH5, 0.0, 1e-3, &[]), (vec![], vec![]));
        assert_eq!(lugre_substeps(&CH5, 1e-3, f64::NAN, 0.0), 1);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// (a) |z(0)| ≤ F_st/σ0 ⇒ |z(t)| ≤ F_st/σ0, along arbitrary piecewise-linear profiles with reversals.
        #[test]
        fn bristle_bound_is_invariant(
            p in params(),
            z0_frac in -1.0f64..=1.0,
            vmax in 1e-4f64..1.0,
            v0 in -1.0f64..1.0,
            knots in prop::collection::vec((-1.0f64..1.0, 1usize..400), 1..8),
            coarse in any::<bool>(),
        ) {
            let zmax = p.f_st / p.sigma0;
            let z0 = z0_frac * zmax;
            let knots: Vec<_> = knots.iter().map(|&(x, n)| (x * vmax, n)).collect();
            let v = profile(v0 * vmax, &knots);
            let tau = p.f_sl / (p.sigma0 * vmax);
            // fine sampling, or samples so coarse that the sub-stepping does the work
            let dt = if coarse { 5.0 * tau } else { 0.02 * tau };
            let (z, _) = integrate_lugre(&p, z0, dt, &v);
            let worst = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            prop_assert!(worst <= zmax * (1.0 + 1e-12), "max|z| {worst} > F_st/σ0 {zmax}");
        }

        /// (b) ẋ → σ0 z is passive with storage ½σ0 z²: ∫ẋσ0z dt ≥ −½σ0 z0².
        /// Trapezoid on 100 samples per fastest time constant τ, ramps no faster than τ/2:
        /// the quadrature error (σ0 dt Δẋ Δz / 6 per interval where ẋ, z are linear) is
        /// ≲ 2e-4 of Q = ∫|ẋσ0z| dt + ½σ0 max z²; the tolerance is 1e-3 Q.
        #[test]
        fn bristle_map_is_passive(
            p in params(),
            z0_frac in -1.0f64..=1.0,
            vmax in 1e-4f64..1.0,
            knots in prop::collection::vec((-1.0f64..1.0, 50usize..2000), 1..8),
        ) {
            let z0 = z0_frac * p.f_st / p.sigma0;
            let knots: Vec<_> = knots.iter().map(|&(x, n)| (x * vmax, n)).collect();
            let v = profile(0.0, &knots);
            let dt = 0.01 * p.f_sl / (p.sigma0 * vmax);
            let (z, _) = integrate_lugre(&p, z0, dt, &v);
            let y: Vec<f64> = v.iter().zip(&z).map(|(v, z)| v * p.sigma0 * z).collect();
            let abs: Vec<f64> = y.iter().map(|x| x.abs()).collect();
            let zz = z.iter().fold(0.0f64, |m, z| m.max(z * z));
            let supply = trapz(dt, &y);
            let tol = 1e-3 * (trapz(dt, &abs) + 0.5 * p.sigma0 * zz);
            prop_assert!(supply >= -0.5 * p.sigma0 * z0 * z0 - tol, "{supply}");
        }

        /// (c) steady sliding: z → sgn(ẋ) s(ẋ)/σ0, F_fr → sgn(ẋ) s(ẋ) + σ2 ẋ, so ẋF_fr ≥ 0.
        #[test]
        fn steady_sliding_dissipates(p in params(), v in 1e-4f64..1.0, neg in any::<bool>(), z0_frac in -1.0f64..=1.0) {
            let v = if neg { -v } else { v };
            let a = p.sigma0 * v.abs() / p.stribeck(v);
            let (z, f) = integrate_lugre(&p, z0_frac * p.f_st / p.sigma0, 0.05 / a, &vec![v; 1000]);
            let (zl, fl) = (z[999], f[999]);
            prop_assert!((zl - p.z_steady(v)).abs() <= 1e-9 * p.f_st / p.sigma0);
            let f_ss = v.signum() * p.stribeck(v) + p.sigma2 * v;
            prop_assert!((fl - f_ss).abs() <= 1e-6 * f_ss.abs());
            prop_assert!(v * fl >= 0.0);
        }

        /// (d) ẋF_fr − Ṡ = (σ1 + σ2 − σ1 w) ẋ² + s(ẋ)|ẋ| w² pointwise (to rounding), with the
        /// left side from `eval`/`zdot`; and ≥ 0 on |z| ≤ F_st/σ0 under Barabanov–Ortega.
        #[test]
        fn dissipation_identity(p in params(), v in -30.0f64..30.0, z_frac in -3.0f64..3.0) {
            let z = z_frac * p.f_st / p.sigma0;
            let (lhs, scale) = supply_minus_storage_rate(&p, v, z);
            let rhs = dissipation_formula(&p, v, z);
            prop_assert!((lhs - rhs).abs() <= 1e-12 * (scale + rhs.abs()), "{lhs} vs {rhs}");
            let passive = LuGre { sigma2: p.sigma2.max(p.sigma1 * (p.f_st - p.f_sl) / p.f_sl), ..p };
            prop_assert!(passive.is_passive());
            if z_frac.abs() <= 1.0 {
                let (lhs, scale) = supply_minus_storage_rate(&passive, v, z);
                prop_assert!(lhs >= -1e-12 * scale, "{lhs}");
            }
        }
    }

    /// The thesis's (5.12) ẋz ≥ 0 and (5.14) ẋF_fr ≥ 0 are false: right after a velocity
    /// reversal the bristles still carry the old deflection, so σ0 z (≈ +F_sl) opposes
    /// nothing yet and ẋF_fr < 0. Dissipation (d) still holds: ẋF_fr ≥ Ṡ (Ṡ < 0 there).
    #[test]
    fn counterexample_to_pointwise_claim_5_14() {
        let p = CH5;
        assert!(p.is_passive());
        let dt = 1e-4;
        // steady sliding at +0.05 m/s for 1 s, reverse over 10 ms, then −0.05 m/s
        let v = profile(0.05, &[(0.05, 10_000), (-0.05, 100), (-0.05, 2_000)]);
        let (z, f) = integrate_lugre(&p, p.z_steady(0.05), dt, &v);
        assert!((z[10_000] - p.z_steady(0.05)).abs() < 1e-12);
        assert!(v[10_000] * f[10_000] > 0.0);
        let bad: Vec<usize> = (0..v.len()).filter(|&k| v[k] * f[k] < 0.0).collect();
        assert!(!bad.is_empty());
        assert!(bad.iter().all(|&k| k > 10_050), "only after the reversal");
        let k = bad[0];
        assert!(v[k] < 0.0 && z[k] > 0.0 && v[k] * z[k] < 0.0, "(5.12) fails too");
        let worst = bad.iter().map(|&k| v[k] * f[k]).fold(0.0, f64::min);
        assert!(worst < -10.0, "ẋF_fr reaches {worst} W");
        for &k in &bad {
            assert!(supply_minus_storage_rate(&p, v[k], z[k]).0 >= 0.0);
        }
    }

    /// σ2 = 0 with F_st > F_sl violates σ2 ≥ σ1 (F_st − F_sl)/F_sl; then ẋF_fr < Ṡ at an
    /// admissible state, but only above |ẋ| = F_sl w²/(σ1(w − 1) − σ2) (15.125 m/s for Ch. 5, w = F_st/F_sl).
    #[test]
    fn violating_parameters_fail_dissipation_above_the_bound() {
        let p = LuGre { sigma2: 0.0, ..CH5 };
        assert!(!p.is_passive());
        let w = p.f_st / p.f_sl;
        let bound = p.f_sl * w * w / (p.sigma1 * (w - 1.0) - p.sigma2);
        assert!((bound - 15.125).abs() < 1e-9, "{bound}");
        let z = p.f_st / p.sigma0;
        let above = 1.02 * bound;
        assert!((p.sigma0 * z / p.stribeck(above) - w).abs() < 1e-15);
        assert!(supply_minus_storage_rate(&p, above, z).0 < 0.0);
        assert!(supply_minus_storage_rate(&p, 0.98 * bound, z).0 > 0.0);
        assert!(supply_minus_storage_rate(&CH5, above, z).0 > 0.0);
    }

    proptest! {
        /// F_fr = F_fc + (σ1 + σ2) ẋ: the dry part and the full force agree at any speed and deflection.
        #[test]
        fn dry_part_plus_viscous_is_the_force(p in params(), v in -2.0f64..2.0, zf in -1.5f64..1.5) {
            let z = zf * p.f_st / p.sigma0;
            let (f_fr, _) = Friction::LuGre(p).eval(v, z);
            let f = p.dry_part(v, z) + (p.sigma1 + p.sigma2) * v;
            prop_assert!((f - f_fr).abs() <= 1e-9 * (1.0 + f_fr.abs() + p.sigma1 * v.abs() + p.sigma2 * v.abs()));
        }
    }
}
