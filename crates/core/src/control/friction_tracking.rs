//! Adaptive tracking with LuGre friction compensation and an acceleration
//! observer (thesis 6.2, (6.31)–(6.52), force feedback (6.85)), in object space.
//!
//! With e = X − X^d, X̃ = X − X̂, Ẋ_r = Ẋ^d − λ1(X̂ − X^d), Ẋ_o = Ẋ̂ − λ2X̃,
//! s1 = Ẋ − Ẋ_r, s2 = Ẋ − Ẋ_o, ẋ_r = J_aᵀẊ_r (6.37) and r(v) = |v|/g(v):
//! - observer (6.38): M̂Ẍ_o = J_a(F − F̂_fc) − D̂(X, Ẋ)Ẋ_o − J_a[σ̂12]J_aᵀẊ_o
//!   − Ĝ + L_pX̃ + K_d s1 + K'_d s2, F̂_fc (6.39) = [σ̂0]ẑ0 − [σ̂1][r(ẋ)]ẑ1. The printed
//!   (6.38) omits the σ̂12 term, but (6.61) (the s2 dynamics with Θ2θ̃ of (6.42))
//!   only follows with it, so it is included;
//! - θ̂' (6.40) = −Γ_θ⁻¹[Θ1ᵀs1 + Θ2ᵀs2] with Θ1 = Θ_f(X, Ẋ_r, Ẋ_r, Ẍ_r) (6.41),
//!   Θ2 = Θ_f(X, Ẋ, Ẋ_o, Ẍ_o) (6.42); φ̂' (6.43) = Γ_φ⁻¹ΦᵀΓ_F F̃;
//! - σ̂0' (6.44) = −Γ_σ0⁻¹[ẑ0]J_aᵀ(s1 + s2), σ̂1' (6.45) = Γ_σ1⁻¹[ẑ1]([r(ẋ_r)]J_aᵀs1 + [r(ẋ)]J_aᵀs2);
//! - ẑ0' (6.46) = ẋ − [r(ẋ)]ẑ0 − Γ_z0⁻¹J_aᵀ(s1 + s2),
//!   ẑ1' (6.47) = ẋ − [r(ẋ)]ẑ1 + Γ_z1⁻¹([r(ẋ_r)]J_aᵀs1 + [r(ẋ)]J_aᵀs2);
//! - τ^d (6.51) = Θ1θ̂ − K_d(s1 − s2) − K_p e (the printed σ12 is σ̂12: (6.51)
//!   itself equates it to Θ1θ̂); F^d (6.50)/(6.85) = J̄⁻¹Jᵀ(W†τ^d + V(F_int^d +
//!   K_int(F_int^d − F_int))) + F̂^r_fc, F̂^r_fc (6.52) = [σ̂0]ẑ0 − [σ̂1][r(ẋ_r)]ẑ1;
//! - U (6.48) = Â_cq⁻¹(Â_ca + Ḟ^d − Γ_F⁻¹J_aᵀs1 − K_F F̃);
//! - optionally (`projection = true`, Remark 6.2.2(i)) every estimate rate passes
//!   through the discontinuous projection (7.10) with DSC-style bounds;
//!   `adapt = false` holds every parameter estimate (the observers keep running).
//!
//! F^d depends on X, X̂, Ẋ̂, θ̂, σ̂, ẑ and the reference, never on Ẋ directly
//! (s1 − s2 = Ẋ_o − Ẋ_r), so Ḟ^d needs no acceleration; it is exact (dual
//! numbers along Ẋ, the observer and estimate rates and the reference
//! derivatives). |ẋ_r| is taken with derivative 0 at ẋ_r = 0 as the thesis did,
//! or replaced by ẋ_r tanh(ẋ_r/ε) with K_d → K_d + K_ds ((6.87), [`AbsForm`]).
//!
//! Controller state: [X̂ (3), Ẋ̂ (3), θ̂ (8n + 2 + n_c), φ̂ (2n_c), σ̂0, σ̂1, ẑ0, ẑ1 (n_c each)].

use nalgebra::{RealField, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::config::PlantConfig;
use crate::control::defaults::*;
use crate::control::friction_comp::{dynamics_theta_f, regressor_f, AbsForm, BristleModel};
use crate::control::friction_state::{friction_gains, initial_estimates, FrictionGains, FrictionLayout, MAX_THETA_F};
use crate::control::fields::controller_config;
use crate::control::gains::{check_k_int, nonneg_gains, positive_gains};
use crate::control::internal::{internal_target, InternalBasis, MAX_INT};
use crate::control::lift::TimeLift;
use crate::control::mechanism::Mechanism;
use crate::control::model::{internal_command, ControllerModel};
use crate::control::observer::{observer_velocities, ObserverGains, ObserverSignals};
use crate::control::projection::{block_bounds, gated, Bounds};
use crate::control::reference::{Reference, ReferenceConfig};
use crate::control::traits::{controller_methods, Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::spd3::solve_spd3;
use crate::MAX_CYL;

controller_config! {
    /// Gains of the Ch. 6 friction-compensating tracking controllers (defaults:
    /// Section 6.3). Object-space gains take 1 or 3 values, per-cylinder 1 or n_c.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct FrictionTrackingConfig {
        /// λ1 (1/s, in (0, 1e9]).
        #[serde(default = "d50")]
        pub lambda1: Vec<f64>,
        /// λ2 (1/s, in (0, 1e9]).
        #[serde(default = "d50")]
        pub lambda2: Vec<f64>,
        /// K_p (N/m, in (0, 1e9]).
        #[serde(default = "d_kp")]
        pub k_p: Vec<f64>,
        /// L_p (N/m, in (0, 1e9]).
        #[serde(default = "d_lp")]
        pub l_p: Vec<f64>,
        /// K_d (N s/m, in (0, 1e9]).
        #[serde(default = "d700")]
        pub k_d: Vec<f64>,
        /// K'_d (N s/m, in (0, 1e9]).
        #[serde(default = "d700")]
        pub k_d2: Vec<f64>,
        @friction_gains,
        /// |ẋ_r| in F̂^r_fc: the thesis's form or the tanh smoothing (6.87).
        #[serde(default)]
        pub abs_form: AbsForm,
        @internal_force(serde(default)),
        @friction_scales,
        /// Adaptation on (default `true`). With `adapt = false` every parameter
        /// estimate (θ̂ with σ̂12, φ̂, σ̂0, σ̂1) stays at its initial value exactly
        /// (the update laws return zero); the state observers keep running: the
        /// acceleration observer (X̂, Ẋ̂) and the bristle observers ẑ0, ẑ1.
        #[serde(default = "d_true")]
        pub adapt: bool,
        /// The discontinuous projection (7.10) on θ̂, φ̂, σ̂0, σ̂1 (Remark 6.2.2(i);
        /// default `false`, the printed laws (6.40)–(6.45) without bounds). Bounds
        /// as for DSC: `theta_lower`/`theta_upper` (θ with σ12 last),
        /// `phi_lower`/`phi_upper`, `sigma0_lower`/`sigma0_upper`,
        /// `sigma1_lower`/`sigma1_upper`, or `bound_lower_scale`/`bound_upper_scale` × nominal.
        #[serde(default)]
        pub projection: bool,
        @bounds,
        @sigma_bounds,
        /// The reference trajectory.
        pub reference: ReferenceConfig,
    }
}

impl FrictionTrackingConfig {
    /// The Section 6.3 settings for a reference.
    pub fn chapter6(reference: ReferenceConfig) -> Self {
        serde_json::from_value(serde_json::json!({ "reference": reference })).expect("defaults are complete")
    }
}

/// The Ch. 6.2 controller.
#[derive(Debug, Clone)]
pub struct FrictionTracking {
    /// Settings.
    pub cfg: FrictionTrackingConfig,
    /// The controller's model.
    pub model: ControllerModel,
    /// What it knows of the bristles.
    pub bristle: BristleModel,
    /// The reference.
    pub reference: Reference,
    obs: ObserverGains,
    g: FrictionGains,
    f_int_d: Vec<f64>,
    est0: Vec<f64>,
    /// Projection bounds of [θ̂, φ̂, σ̂0, σ̂1] (with `projection = true`), in state order from offset 6.
    pub bounds: Option<Bounds>,
}

impl FrictionTracking {
    /// Build from the nominal configuration and the settings; errors name the field.
    pub fn new(nominal: &PlantConfig, cfg: FrictionTrackingConfig) -> Result<Self> {
        let model = ControllerModel::new(nominal)?;
        let bristle = BristleModel::new(&model)?;
        let n = model.n();
        let reference = Reference::new(&cfg.reference)?;
        let g = friction_gains!(&model, cfg)?;
        check_k_int(cfg.k_int)?;
        if let AbsForm::Tanh { eps, k_ds } = cfg.abs_form {
            positive_gains("controller.abs_form.eps", &[eps])?;
            nonneg_gains("controller.abs_form.k_ds", &[k_ds])?;
        }
        let f_int_d = internal_target(cfg.internal_basis == InternalBasis::Full, &cfg.f_int_d, n)?;
        let (nominal_est, est0) = initial_estimates(&model, cfg.theta_hat0_scale_robot, cfg.theta_hat0_scale_object, cfg.friction_hat0_scale, cfg.phi_hat0_scale)?;
        let bounds = if cfg.projection {
            let (ntf, nc) = (g.gamma_theta.len(), model.nc());
            let (a, b, c2, d) = (ntf, ntf + 2 * nc, ntf + 3 * nc, ntf + 4 * nc);
            Some(block_bounds(
                &[
                    ("controller.theta", &nominal_est[..a], &est0[..a], &cfg.theta_lower, &cfg.theta_upper),
                    ("controller.phi", &nominal_est[a..b], &est0[a..b], &cfg.phi_lower, &cfg.phi_upper),
                    ("controller.sigma0", &nominal_est[b..c2], &est0[b..c2], &cfg.sigma0_lower, &cfg.sigma0_upper),
                    ("controller.sigma1", &nominal_est[c2..d], &est0[c2..d], &cfg.sigma1_lower, &cfg.sigma1_upper),
                ],
                cfg.bound_lower_scale,
                cfg.bound_upper_scale,
            )?)
        } else {
            None
        };
        let k_ds = match cfg.abs_form {
            AbsForm::Tanh { k_ds, .. } => k_ds,
            AbsForm::Thesis => 0.0,
        };
        Ok(FrictionTracking {
            obs: ObserverGains::new(&cfg.lambda1, &cfg.lambda2, &cfg.k_p, &cfg.l_p, &cfg.k_d, &cfg.k_d2, k_ds)?,
            g,
            f_int_d,
            est0,
            bounds,
            cfg,
            bristle,
            model,
            reference,
        })
    }

    /// Layout of the estimate and observer block (after X̂, Ẋ̂).
    pub fn layout(&self) -> FrictionLayout {
        FrictionLayout { th: 6, nt: self.model.n_theta() + self.model.nc(), nc: self.model.nc() }
    }

    /// F^d for any scalar: pose X, observer (X̂, Ẋ̂), the estimate block `est`
    /// (θ̂, φ̂, σ̂0, σ̂1, ẑ0, ẑ1 in layout order, offset by 6) and the reference.
    pub fn desired_force<T: RealField + Copy>(&self, x: &Vector3<T>, xh: &Vector3<T>, xdh: &Vector3<T>, est: &[T], rf: &[Vector3<T>; 3], int_cmd: &[T]) -> Result<[T; MAX_CYL]> {
        let lay = self.layout();
        let o = |k: usize| k - 6;
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let e = x - rf[0];
        let [xdr, xddr, xdo] = observer_velocities(&self.obs, x, xh, xdh, rf);
        let pt = Mechanism::terms(&self.model, x, &xdr)?;
        let th = &est[..lay.nt];
        let td = dynamics_theta_f(&self.model, &pt, th, &xdr, &xdr, &xddr) - cv(&self.obs.kd).component_mul(&(xdo - xdr)) - cv(&self.obs.kp).component_mul(&e);
        let mut f = self.model.distribute(self.cfg.internal_basis, &pt, &td, int_cmd);
        let xr = Mechanism::ja_t(&self.model, &pt, &xdr);
        for k in 0..lay.nc {
            let rr = self.bristle.ratio_form(xr[k], self.cfg.abs_form);
            f[k] += est[o(lay.s0()) + k] * est[o(lay.z0()) + k] - est[o(lay.s1()) + k] * rr * est[o(lay.z1()) + k];
        }
        Ok(f)
    }

    /// The update on any liftable scalar (f64 to run, Dual64 to linearize).
    pub fn update_t<T: TimeLift>(&self, m: &Measurement<T>, xc: &[T], u: &mut [T], dxc: &mut [T]) -> Result<()> {
        let n = self.model.n();
        let lay = self.layout();
        let (nt, nc) = (lay.nt, lay.nc);
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let (l2, lp, kd, kd2) = (cv(&self.obs.l2), cv(&self.obs.lp), cv(&self.obs.kd), cv(&self.obs.kd2));
        let th = &xc[lay.th..lay.th + nt];
        let ObserverSignals { r: [rx, rv, ra, rj], xh, xdh, xt, xdr, xddr, xdo, s1, s2 } = ObserverSignals::at(&self.reference, &self.obs, m, xc);
        let (x, xd) = (m.pose, m.vel);
        let pt = Mechanism::terms(&self.model, &x, &xd)?;
        let terms = &pt.robots[..n];
        let mut f = [T::zero(); MAX_CYL];
        let mut ratio = [T::zero(); MAX_CYL];
        let mut ffc = [T::zero(); MAX_CYL];
        for k in 0..nc {
            f[k] = self.model.actuator(k).force(m.p_in[k], m.p_out[k]);
            ratio[k] = self.bristle.ratio(m.xd_piston[k]);
            ffc[k] = lay.dry_estimate(k, ratio[k], xc);
        }
        // acceleration observer (6.38), with the σ̂12 term
        let mut fnet = [T::zero(); MAX_CYL];
        for k in 0..nc {
            fnet[k] = f[k] - ffc[k];
        }
        let mh = self.model.mass_matrix_theta(terms, &th[..self.model.n_theta()]);
        let dg = dynamics_theta_f(&self.model, &pt, th, &xd, &xdo, &Vector3::zeros());
        let rhs = Mechanism::ja(&self.model, &pt, &fnet[..nc]) - dg + lp.component_mul(&xt) + kd.component_mul(&s1) + kd2.component_mul(&s2);
        let xddo = solve_spd3(&mh, &rhs).ok_or_else(|| Error::Simulation { t: m.t, message: "the estimated M\u{302} is not positive definite".into() })?;
        let xddh = xddo + l2.component_mul(&(xd - xdh));
        dxc[..3].copy_from_slice(xdh.as_slice());
        dxc[3..6].copy_from_slice(xddh.as_slice());
        // θ̂' (6.40)
        let mut reg1 = [T::zero(); 3 * MAX_THETA_F];
        let mut reg2 = [T::zero(); 3 * MAX_THETA_F];
        regressor_f(&self.model, &pt, &xdr, &xdr, &xddr, &mut reg1[..3 * nt]);
        regressor_f(&self.model, &pt, &xd, &xdo, &xddo, &mut reg2[..3 * nt]);
        for k in 0..nt {
            let c1 = Vector3::new(reg1[3 * k], reg1[3 * k + 1], reg1[3 * k + 2]);
            let c2 = Vector3::new(reg2[3 * k], reg2[3 * k + 1], reg2[3 * k + 2]);
            let rate = -(c1.dot(&s1) + c2.dot(&s2)) / c::<T>(self.g.gamma_theta[k]);
            dxc[lay.th + k] = gated(self.cfg.adapt, self.bounds.as_ref(), k, th[k], rate);
        }
        // friction estimates and observers (6.44)–(6.47)
        let js1 = Mechanism::ja_t(&self.model, &pt, &s1);
        let js2 = Mechanism::ja_t(&self.model, &pt, &s2);
        let xr = Mechanism::ja_t(&self.model, &pt, &xdr);
        for k in 0..nc {
            let rr = self.bristle.ratio(xr[k]);
            let (z0, z1) = (xc[lay.z0() + k], xc[lay.z1() + k]);
            let (v, rk) = (m.xd_piston[k], ratio[k]);
            let mix = rr * js1[k] + rk * js2[k];
            let (i0, i1) = (lay.s0() + k, lay.s1() + k);
            dxc[i0] = gated(self.cfg.adapt, self.bounds.as_ref(), i0 - 6, xc[i0], -z0 * (js1[k] + js2[k]) / c::<T>(self.g.g_s0[k]));
            dxc[i1] = gated(self.cfg.adapt, self.bounds.as_ref(), i1 - 6, xc[i1], z1 * mix / c::<T>(self.g.g_s1[k]));
            dxc[lay.z0() + k] = v - rk * z0 - (js1[k] + js2[k]) / c::<T>(self.g.gz0[k]);
            dxc[lay.z1() + k] = v - rk * z1 + mix / c::<T>(self.g.gz1[k]);
        }
        // F^d and Ḟ^d on lifted scalars (the measured F_int's rate is neglected, as in the thesis)
        let cmd = internal_command(&self.model, self.cfg.internal_basis, self.cfg.k_int, &self.f_int_d, m, Some(terms))?;
        let mut cmd_l = [T::lift(T::zero(), T::zero()); MAX_INT];
        for (l, v) in cmd_l.iter_mut().zip(cmd.iter()) {
            *l = T::lift(*v, T::zero());
        }
        let lift = |a: &Vector3<T>, b: &Vector3<T>| Vector3::from_fn(|k, _| T::lift(a[k], b[k]));
        let ne = lay.end() - 6;
        let mut est = [T::lift(T::zero(), T::zero()); MAX_THETA_F + 6 * MAX_CYL];
        for k in 0..ne {
            est[k] = T::lift(xc[6 + k], dxc[6 + k]);
        }
        let rf = [lift(&rx, &rv), lift(&rv, &ra), lift(&ra, &rj)];
        let fd = self.desired_force(&lift(&x, &xd), &lift(&xh, &xdh), &lift(&xdh, &xddh), &est[..ne], &rf, &cmd_l)?;
        // U (6.48) and φ̂' (6.43)
        for k in 0..nc {
            let f_err = f[k] - T::value(fd[k]);
            let (p1, p2) = (lay.phi() + 2 * k, lay.phi() + 2 * k + 1);
            let rate_gain = (1.0 / self.g.gamma_phi[2 * k], 1.0 / self.g.gamma_phi[2 * k + 1]);
            let feedback = js1[k] / c::<T>(self.g.gamma_f[k]);
            let (uk, d1, d2) = self.model.valve_law(k, m, f_err, T::rate(fd[k]), feedback, (xc[p1], xc[p2]), self.g.k_f[k], self.g.gamma_f[k], rate_gain);
            u[k] = uk;
            dxc[p1] = gated(self.cfg.adapt, self.bounds.as_ref(), p1 - 6, xc[p1], d1);
            dxc[p2] = gated(self.cfg.adapt, self.bounds.as_ref(), p2 - 6, xc[p2], d2);
        }
        Ok(())
    }
}

impl Controller for FrictionTracking {
    fn n_states(&self) -> usize {
        self.layout().end()
    }

    fn state_names(&self) -> Vec<String> {
        let mut v: Vec<String> = (0..3).map(|k| format!("X_hat[{k}]")).collect();
        v.extend((0..3).map(|k| format!("Xdot_hat[{k}]")));
        v.extend(self.layout().names());
        v
    }

    fn init_state(&self, m: &Measurement, xc: &mut [f64]) -> Result<()> {
        xc[..3].copy_from_slice(m.pose.as_slice());
        xc[3..6].copy_from_slice(m.vel.as_slice());
        let ne = self.est0.len();
        xc[6..6 + ne].copy_from_slice(&self.est0);
        for v in xc[6 + ne..].iter_mut() {
            *v = 0.0; // ẑ0(0) = ẑ1(0) = 0
        }
        Ok(())
    }

    controller_methods! { update: update_t; follows_reference; clamps_from: 6; }

    fn friction_estimate(&self, xd_piston: &[f64], xc: &[f64], out: &mut [f64]) -> bool {
        self.layout().friction_estimate(&self.bristle, xd_piston, xc, out);
        true
    }
}
