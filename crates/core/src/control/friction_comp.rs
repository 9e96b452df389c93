//! Friction compensation shared by the controllers of thesis Ch. 6 and 7.
//!
//! With LuGre in every cylinder the object dynamics read (6.1)
//!
//! M Ẍ + D Ẋ + J_a[σ12]J_aᵀ Ẋ + G = J_a (F − [σ0] z + [σ1][|ẋ|/g(ẋ)] z),
//!
//! J_a = Eᵀ W J⁻ᵀ J̄ (here Σ_i A_iᵀ J̄_i: J_aᵀ Ẋ = ẋ, the piston speeds),
//! σ12 = σ1 + σ2, and g(ẋ) = s(ẋ)/σ0 with s the Stribeck curve (2.33a). The
//! viscous part J_a[σ12]J_aᵀẊ is linear in σ12 and joins θ (6.4): θ =
//! (θ_robots, m_o, I_o, σ12 per cylinder). The dry part F_fc = [σ0]z −
//! [σ1][|ẋ|/g]z is estimated as F̂_fc = [σ̂0]ẑ0 − [σ̂1][|ẋ|/g]ẑ1 (6.11) with
//! two observers of z.
//!
//! The controllers take g(ẋ) as known (the thesis does: it appears in every
//! observer), from the nominal configuration's LuGre parameters; σ0, σ1 and
//! σ12 are estimated.
//!
//! Observer error dynamics (z̃ = ẑ − z, plant ż = ẋ − [|ẋ|/g] z): for
//! (6.17)/(7.11), z̃0' = −[|ẋ|/g] z̃0 − Γ_z0⁻¹ J_aᵀ s, and for (6.18)/(7.12),
//! z̃1' = −[|ẋ|/g] z̃1 + [|ẋ|/g] Γ_z1⁻¹ J_aᵀ s. The printed (6.24) and (7.23)
//! drop the minus sign of the first term, (6.25) adds a spurious ẋ and drops
//! the same sign, (7.24) drops it too; (6.63)–(6.64) are right. Only the forms
//! here cancel the cross terms of (6.23) and give (6.26); the unit tests
//! check them against the plant's bristle equation.

use nalgebra::{RealField, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::control::mechanism::Mechanism;
use crate::error::{Error, Result};
use crate::model::friction::LuGre;
use crate::MAX_CYL;

/// The gain checks the friction controllers use (defined in [`crate::control::gains`]; also here under their former path).
pub use crate::control::gains::{cyl_gains, obj_gains, robot_gains};
/// The planar chain's J_a maps (defined in [`crate::control::model`]; also here under their former path).
pub use crate::control::model::{ja, ja_t, lever_arms};

/// How |ẋ_r| enters F̂^r_fc of controller 6.2, where it must be differentiated.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum AbsForm {
    /// |ẋ_r| itself, with the derivative set to zero at ẋ_r = 0 (what the
    /// thesis did, Section 6.3).
    #[default]
    Thesis,
    /// ẋ_r tanh(ẋ_r/ε) (Remark 6.2.1 (v)); K_d is replaced by K_d + K_ds in
    /// (6.38) and (6.51).
    Tanh {
        /// ε (m/s, in (0, 1e3]).
        eps: f64,
        /// K_ds (N s/m, in [0, 1e9], object space, the same for x, y, ψ).
        k_ds: f64,
    },
}

/// |x| with derivative zero at x = 0 (the thesis's one-sided choice).
#[inline]
pub fn abs0<T: RealField + Copy>(x: T) -> T {
    if x > T::zero() {
        x
    } else if x < T::zero() {
        -x
    } else {
        x * T::zero()
    }
}

/// tanh(x) that stays finite for every x: num_dual's tanh is sinh/cosh, which is ∞/∞ = NaN for
/// |x| > ≈ 710 (ẋ_r/ε of (6.87) reaches that for ε = 1e-4 m/s at 0.071 m/s). Beyond |x| = 20,
/// tanh(x) = ±1 in f64 and its derivative sech² x < 2e-17, so the clamp changes neither.
#[inline]
pub fn tanh_safe<T: RealField + Copy>(x: T) -> T {
    let lim = c::<T>(20.0);
    if x > lim {
        lim.tanh()
    } else if x < -lim {
        -lim.tanh()
    } else {
        x.tanh()
    }
}

/// What the controllers know of the bristle model: g(ẋ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BristleModel {
    /// The nominal LuGre parameters (only s(ẋ)/σ0 is used).
    pub lugre: LuGre,
}

impl BristleModel {
    /// From the controller's nominal model, which must use LuGre friction.
    pub fn new<M: Mechanism>(model: &M) -> Result<Self> {
        match model.lugre() {
            Some(lugre) => Ok(BristleModel { lugre }),
            None => Err(Error::config(
                "controller.nominal.friction.model",
                "the friction-compensating controllers need g(ẋ) of a LuGre model; set friction.model = \"lugre\" in the nominal configuration",
            )),
        }
    }

    /// |v|/g(v) = σ0 |v| / s(v) (1/s).
    #[inline]
    pub fn ratio<T: RealField + Copy>(&self, v: T) -> T {
        c::<T>(self.lugre.sigma0) * abs0(v) / self.lugre.stribeck(v)
    }

    /// |v|/g(v) in the form `form` (for F̂^r_fc of 6.2).
    #[inline]
    pub fn ratio_form<T: RealField + Copy>(&self, v: T, form: AbsForm) -> T {
        match form {
            AbsForm::Thesis => self.ratio(v),
            AbsForm::Tanh { eps, .. } => c::<T>(self.lugre.sigma0) * v * tanh_safe(v / c::<T>(eps)) / self.lugre.stribeck(v),
        }
    }
}

/// θ_nominal extended with σ12 = σ1 + σ2 of every cylinder (0 without LuGre).
pub fn theta_nominal_f<M: Mechanism>(model: &M) -> Vec<f64> {
    let mut th = Mechanism::theta_nominal(model);
    th.extend(std::iter::repeat_n(model.sigma12_nominal(), Mechanism::nc(model)));
    th
}

/// Θ_f θ for any [`Mechanism`] (`dynamics_theta` plus the viscous friction term): Θ_f θ = M a + D(X, w) v + G +
/// J_a[σ12]J_aᵀ v with θ = (inertial θ, σ12 per cylinder).
#[inline]
pub fn dynamics_theta_f<M: Mechanism, T: RealField + Copy>(model: &M, terms: &M::Terms<T>, th: &[T], w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>) -> Vector3<T> {
    let (nt, nc) = (Mechanism::n_theta(model), Mechanism::nc(model));
    let xv = model.ja_t(terms, v);
    let mut y = [T::zero(); MAX_CYL];
    for k in 0..nc {
        y[k] = th[nt + k] * xv[k];
    }
    Mechanism::dynamics_theta(model, terms, &th[..nt], w, v, a) + model.ja(terms, &y[..nc])
}

/// The regressor of [`dynamics_theta_f`] (3 × (n_θ + n_c), column-major into `out`).
pub fn regressor_f<M: Mechanism, T: RealField + Copy>(model: &M, terms: &M::Terms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, out: &mut [T]) {
    let (nt, nc) = (Mechanism::n_theta(model), Mechanism::nc(model));
    Mechanism::regressor(model, terms, w, v, a, &mut out[..3 * nt]);
    let xv = model.ja_t(terms, v);
    for k in 0..nc {
        // column k of J_a times (J_aᵀ v)_k
        let col = model.ja_column(terms, k) * xv[k];
        out[3 * (nt + k)..3 * (nt + k) + 3].copy_from_slice(col.as_slice());
    }
}

/// Θ θ and Θᵀ s (into `out`, n_θ + n_c entries) of [`regressor_f`]'s Θ (`jas` = J_aᵀ s), without
/// forming it ([`Mechanism::regressor_products`]; friction column k is J_a e_k (J_aᵀ v)_k).
#[allow(clippy::too_many_arguments)]
pub fn regressor_products_f<M: Mechanism, T: RealField + Copy>(model: &M, terms: &M::Terms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, th: &[T], s: &Vector3<T>, jas: &[T], out: &mut [T]) -> Vector3<T> {
    let (nt, nc) = (Mechanism::n_theta(model), Mechanism::nc(model));
    let theta = model.regressor_products(terms, w, v, a, &th[..nt], s, &mut out[..nt]);
    let xv = model.ja_t(terms, v);
    let mut y = [T::zero(); MAX_CYL];
    for k in 0..nc {
        y[k] = th[nt + k] * xv[k];
        out[nt + k] = jas[k] * xv[k];
    }
    theta + model.ja(terms, &y[..nc])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::model::ControllerModel;

    fn model() -> ControllerModel {
        let mut cfg = crate::config::magnum();
        cfg.friction.model = crate::config::FrictionModel::Lugre;
        cfg.friction.f_st = 2200.0;
        cfg.friction.f_sl = 1500.0;
        ControllerModel::new(&cfg).unwrap()
    }

    /// J_a maps piston forces to the object generalized force: the power
    /// identity (J_a y)·v = y·(J_aᵀ v) and J_aᵀ Ẋ = the plant's piston speeds.
    #[test]
    fn ja_is_the_adjoint_of_the_piston_speed_map() {
        let m = model();
        let x = Vector3::new(1.17, -0.5, 0.03);
        let v = Vector3::new(0.05, -0.11, 0.2);
        let terms = m.terms(&x, &v).unwrap();
        let n = m.n();
        let jb = lever_arms(&m, &terms[..n]);
        let xd = ja_t(&terms[..n], &jb, &v);
        for (i, r) in m.plant.robots.iter().enumerate() {
            for j in 0..3 {
                let (_, jbar): (f64, f64) = r.actuators[j].piston(terms[i].q[j]);
                assert!((xd[3 * i + j] - jbar * terms[i].qd[j]).abs() < 1e-15);
            }
        }
        let y: Vec<f64> = (0..m.nc()).map(|k| 100.0 * (k as f64 + 1.0).sin()).collect();
        let lhs = ja(&terms[..n], &jb, &y).dot(&v);
        let rhs: f64 = (0..m.nc()).map(|k| y[k] * xd[k]).sum();
        assert!((lhs - rhs).abs() < 1e-12 * rhs.abs().max(1.0));
    }

    /// Θ_f θ = dynamics_theta_f(θ) column by column, for the σ12 columns too,
    /// on both mechanisms (the planar chain and the rig's line).
    fn check_regressor<M: Mechanism>(m: &M, x: Vector3<f64>, w: Vector3<f64>, v: Vector3<f64>, a: Vector3<f64>) {
        let pt = m.terms(&x, &w).unwrap();
        let th: Vec<f64> = theta_nominal_f(m).iter().enumerate().map(|(k, t)| t * (1.0 + 0.1 * k as f64)).collect();
        let nt = th.len();
        assert_eq!(nt, Mechanism::n_theta(m) + Mechanism::nc(m));
        let mut reg = vec![0.0; 3 * nt];
        regressor_f(m, &pt, &w, &v, &a, &mut reg);
        let mut y = Vector3::zeros();
        for k in 0..nt {
            y += Vector3::new(reg[3 * k], reg[3 * k + 1], reg[3 * k + 2]) * th[k];
        }
        let direct = dynamics_theta_f(m, &pt, &th, &w, &v, &a);
        assert!((y - direct).norm() < 1e-10 * direct.norm());
        // Θ θ and Θᵀ s without forming Θ are the products of the formed Θ
        let s = Vector3::new(0.3, -0.7, 0.2);
        let jas = m.ja_t(&pt, &s);
        let mut ts = vec![0.0; nt];
        let theta = regressor_products_f(m, &pt, &w, &v, &a, &th, &s, &jas, &mut ts);
        assert!((theta - y).norm() < 1e-12 * y.norm(), "Θθ {theta} vs {y}");
        for k in 0..nt {
            let want = Vector3::new(reg[3 * k], reg[3 * k + 1], reg[3 * k + 2]).dot(&s);
            assert!((ts[k] - want).abs() < 1e-12 * (1.0 + want.abs()), "(Θᵀs)[{k}] = {} vs {want}", ts[k]);
        }
        // the σ12 part alone is J_a[σ12]J_aᵀ v
        let ni = Mechanism::n_theta(m);
        let mut th0 = vec![0.0; nt];
        th0[ni..].copy_from_slice(&th[ni..]);
        let with = dynamics_theta_f(m, &pt, &th0, &w, &v, &a) - Mechanism::dynamics_theta(m, &pt, &th0[..ni], &w, &v, &a);
        let xv = m.ja_t(&pt, &v);
        let yy: Vec<f64> = (0..Mechanism::nc(m)).map(|k| th[ni + k] * xv[k]).collect();
        assert!((with - m.ja(&pt, &yy)).norm() < 1e-10 * with.norm());
        // J_a's columns are J_a applied to unit cylinder forces
        for k in 0..Mechanism::nc(m) {
            let mut e = vec![0.0; Mechanism::nc(m)];
            e[k] = 1.0;
            assert!((m.ja_column(&pt, k) - m.ja(&pt, &e)).norm() < 1e-12);
        }
    }

    #[test]
    fn regressor_f_matches_the_dynamics() {
        let (w, v, a) = (Vector3::new(0.1, 0.2, -0.1), Vector3::new(-0.05, 0.15, 0.3), Vector3::new(0.4, -1.0, 0.7));
        check_regressor(&model(), Vector3::new(1.12, -0.45, -0.02), w, v, a);
        let line = crate::control::line_model::LineModel::new(&crate::model::rig::RigConfig::default(), None).unwrap();
        let z = |p: Vector3<f64>| Vector3::new(p[0], 0.0, 0.0);
        check_regressor(&line, Vector3::new(0.03, 0.0, 0.0), z(w), z(v), z(a));
    }

    /// The observer error dynamics: with the plant's ż = ẋ − [|ẋ|/g] z and the
    /// observers (6.17)/(6.18), z̃0' and z̃1' equal the corrected forms of the
    /// module doc and differ from the printed (6.24), (6.25), (7.23), (7.24).
    #[test]
    fn observer_error_signs() {
        let m = model();
        let b = BristleModel::new(&m).unwrap();
        let (gz0, gz1) = (10.0, 10.0);
        let cases: [(f64, f64, f64, f64, f64); 3] = [(0.03, 2e-3, 5e-3, -1e-3, 4e-3), (-0.2, -6e-3, 1e-3, 2e-3, -1e-2), (1e-4, 1e-3, -2e-3, 3e-3, 2e-3)];
        for &(v, z, zh0, zh1, jas) in &cases {
            let r: f64 = b.ratio(v);
            let zdot: f64 = b.lugre.zdot(v, z); // the plant
            let zh0d = v - r * zh0 - jas / gz0; // (6.17)
            let zh1d = v - r * zh1 + r * jas / gz1; // (6.18)
            let (zt0, zt1) = (zh0 - z, zh1 - z);
            let right0 = -r * zt0 - jas / gz0;
            let right1 = -r * zt1 + r * jas / gz1;
            assert!((zh0d - zdot - right0).abs() < 1e-12 * (1.0 + right0.abs()));
            assert!((zh1d - zdot - right1).abs() < 1e-12 * (1.0 + right1.abs()));
            let printed_624 = r * zt0 - jas / gz0;
            let printed_625 = v - r * zt1 + r * jas / gz1;
            let printed_724 = r * zt1 + r * jas / gz1;
            assert!((zh0d - zdot - printed_624).abs() > 1e-6 * r * zt0.abs());
            assert!((zh1d - zdot - printed_625).abs() > 0.5 * v.abs());
            assert!((zh1d - zdot - printed_724).abs() > 1e-6 * r * zt1.abs());
        }
    }

    #[test]
    fn abs0_has_zero_derivative_at_zero() {
        use num_dual::Dual64;
        assert_eq!(abs0(Dual64::new(0.0, 1.0)).eps, 0.0);
        assert_eq!(abs0(Dual64::new(-2.0, 1.0)).eps, -1.0);
        assert_eq!(abs0(Dual64::new(2.0, 1.0)).eps, 1.0);
    }

    #[test]
    fn tanh_form_stays_finite_far_beyond_eps() {
        use num_dual::Dual64;
        // num_dual's own tanh is NaN here (sinh/cosh overflow); the (6.87) ratio must not be
        assert!(num_dual::DualNum::tanh(&Dual64::new(1000.0, 1.0)).re.is_nan());
        let b = BristleModel::new(&model()).unwrap();
        let form = AbsForm::Tanh { eps: 1e-4, k_ds: 0.0 };
        for v in [-0.3, -0.071, -1e-5, 0.0, 1e-5, 0.071, 0.3] {
            let r = b.ratio_form(Dual64::new(v, 1.0), form);
            assert!(r.re.is_finite() && r.eps.is_finite(), "v = {v}: {r:?}");
            // far beyond ε the tanh form equals |v|/g(v) with its derivative
            if f64::abs(v) > 0.01 {
                let t = b.ratio(Dual64::new(v, 1.0));
                assert!((r.re - t.re).abs() <= 1e-12 * t.re.abs() && (r.eps - t.eps).abs() <= 1e-9 * t.eps.abs());
            }
        }
        for x in [-25.0, -20.0, -3.0, 0.0, 3.0, 20.0, 25.0] {
            assert!((tanh_safe(x) - f64::tanh(x)).abs() < 1e-15);
        }
    }
}
