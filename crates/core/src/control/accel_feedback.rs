//! Adaptive tracking with LuGre friction compensation and acceleration
//! feedback (thesis 6.1, (6.5)–(6.18)), in object space.
//!
//! With e = X − X^d, Ẋ_r = Ẋ^d − λe, s = ė + λe and r(v) = |v|/g(v):
//! - τ^d (6.12) = M̂Ẍ_r + D̂(X, ·)Ẋ_r + J_a[σ̂12]J_aᵀẊ_r + Ĝ − K_d s;
//! - F^d (6.10) = J̄⁻¹Jᵀ(W†τ^d + V F_int^cmd) + F̂_fc, F̂_fc (6.11) = [σ̂0]ẑ0 − [σ̂1][r(ẋ)]ẑ1;
//! - U (6.8) = Â_cq⁻¹(Â_ca + Ḟ^d − Γ_F⁻¹J_aᵀs − K_F F̃);
//! - θ̂' (6.13) = −Γ_θ⁻¹Θ_fᵀs, φ̂' (6.14) = Γ_φ⁻¹ΦᵀΓ_F F̃,
//!   σ̂0' (6.15) = −Γ_σ0⁻¹[ẑ0]J_aᵀs, σ̂1' (6.16) = Γ_σ1⁻¹[r(ẋ)][ẑ1]J_aᵀs;
//! - ẑ0' (6.17) = ẋ − [r(ẋ)]ẑ0 − Γ_z0⁻¹J_aᵀs, ẑ1' (6.18) = ẋ − [r(ẋ)]ẑ1 + [r(ẋ)]Γ_z1⁻¹J_aᵀs.
//!
//! F^d depends on Ẋ (through F̂_fc and, in the default form, D̂), so Ḟ^d needs
//! the true acceleration: this is the one controller that measures Ẍ
//! (`needs_acceleration`). Ḟ^d is exact (dual numbers along Ẋ, Ẍ, the
//! estimate and observer rates and the reference derivatives).
//!
//! **Which D̂ in (6.12).** The printed τ^d uses D̂(X, Ẋ_r)Ẋ_r. With it, the
//! error dynamics (6.21) are not what the thesis writes: M ṡ + D(X, Ẋ)s gains
//! the extra term −D(X, s)Ẋ_r (D is linear in its velocity argument), and
//! (6.30) misses −sᵀD(X, s)Ẋ_r, a cubic term of either sign. (6.21) and (6.30)
//! hold exactly for the Slotine–Li form D̂(X, Ẋ)Ẋ_r, which 6.1 can afford since
//! it measures Ẍ anyway. That is the default ([`CoriolisForm::Measured`]); the
//! printed form is available ([`CoriolisForm::Reference`]) and the Lyapunov
//! tests show both facts.
//!
//! Controller state: [θ̂ (8n + 2 + n_c), φ̂ (2n_c), σ̂0, σ̂1, ẑ0, ẑ1 (n_c each)].

use nalgebra::{RealField, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::config::PlantConfig;
use crate::control::defaults::*;
use crate::control::friction_comp::{dynamics_theta_f, regressor_f, BristleModel};
use crate::control::friction_state::{friction_gains, initial_estimates, FrictionGains, FrictionLayout, MAX_THETA_F};
use crate::control::fields::controller_config;
use crate::control::gains::{check_k_int, obj_gains};
use crate::control::internal::{internal_target, InternalBasis, MAX_INT};
use crate::control::lift::TimeLift;
use crate::control::mechanism::Mechanism;
use crate::control::model::{internal_command, ControllerModel};
use crate::control::projection::gated;
use crate::control::reference::{Reference, ReferenceConfig};
use crate::control::traits::{controller_methods, Controller, Measurement};
use crate::error::{Error, Result};
use crate::MAX_CYL;

/// The velocity at which D̂ is evaluated in τ^d (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoriolisForm {
    /// D̂(X, Ẋ)Ẋ_r (Slotine–Li): (6.21) and (6.30) hold exactly.
    #[default]
    Measured,
    /// D̂(X, Ẋ_r)Ẋ_r as printed in (6.12).
    Reference,
}

controller_config! {
    /// Gains of controller 6.1 (defaults: the Section 6.3 values where they apply).
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct AccelFeedbackConfig {
        /// λ (1/s, in (0, 1e9]).
        #[serde(default = "d50")]
        pub lambda: Vec<f64>,
        /// K_d (N s/m, in (0, 1e9]).
        #[serde(default = "d700")]
        pub k_d: Vec<f64>,
        @friction_gains,
        /// D̂'s velocity argument in τ^d.
        #[serde(default)]
        pub coriolis: CoriolisForm,
        @internal_force(serde(default)),
        @friction_scales,
        /// Initial observer states ẑ0(0) = ẑ1(0) (m, within ±1; empty: 0).
        #[serde(default)]
        pub z_hat0: Vec<f64>,
        /// Adaptation on (default `true`). With `adapt = false` every parameter
        /// estimate (θ̂ with σ̂12, φ̂, σ̂0, σ̂1) stays at its initial value exactly
        /// (the update laws return zero); the bristle observers ẑ0, ẑ1 keep running.
        #[serde(default = "d_true")]
        pub adapt: bool,
        /// The reference trajectory.
        pub reference: ReferenceConfig,
    }
}

impl AccelFeedbackConfig {
    /// The Section 6.3 settings for a reference.
    pub fn chapter6(reference: ReferenceConfig) -> Self {
        serde_json::from_value(serde_json::json!({ "reference": reference })).expect("defaults are complete")
    }
}

/// Γ_θ, Γ_φ, Γ_σ0, Γ_σ1, Γ_z0, Γ_z1, Γ_F, K_F (per parameter or cylinder) and K_d of controller 6.1.
pub type LyapunovGains = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vector3<f64>);

/// Controller 6.1.
#[derive(Debug, Clone)]
pub struct AccelFeedback {
    /// Settings.
    pub cfg: AccelFeedbackConfig,
    /// The controller's model.
    pub model: ControllerModel,
    /// What it knows of the bristles.
    pub bristle: BristleModel,
    /// The reference.
    pub reference: Reference,
    lambda: Vector3<f64>,
    kd: Vector3<f64>,
    g: FrictionGains,
    f_int_d: Vec<f64>,
    x0: Vec<f64>,
}

impl AccelFeedback {
    /// Build from the nominal configuration and the settings; errors name the field.
    pub fn new(nominal: &PlantConfig, cfg: AccelFeedbackConfig) -> Result<Self> {
        let model = ControllerModel::new(nominal)?;
        let bristle = BristleModel::new(&model)?;
        let (n, nc) = (model.n(), model.nc());
        let reference = Reference::new(&cfg.reference)?;
        let g = friction_gains!(&model, cfg)?;
        check_k_int(cfg.k_int)?;
        let f_int_d = internal_target(cfg.internal_basis == InternalBasis::Full, &cfg.f_int_d, n)?;
        let (_, mut x0) = initial_estimates(&model, cfg.theta_hat0_scale_robot, cfg.theta_hat0_scale_object, cfg.friction_hat0_scale, cfg.phi_hat0_scale)?;
        let z0 = match cfg.z_hat0.len() {
            0 => vec![0.0; nc],
            1 => vec![cfg.z_hat0[0]; nc],
            l if l == nc => cfg.z_hat0.clone(),
            l => return Err(Error::config("controller.z_hat0", format!("needs 0, 1 or {nc} values, got {l}"))),
        };
        if let Some(k) = z0.iter().position(|v| !v.is_finite()) {
            return Err(Error::config(format!("controller.z_hat0[{k}]"), "must be finite"));
        }
        x0.extend_from_slice(&z0);
        x0.extend_from_slice(&z0);
        Ok(AccelFeedback {
            lambda: obj_gains("controller.lambda", &cfg.lambda)?,
            kd: obj_gains("controller.k_d", &cfg.k_d)?,
            g,
            f_int_d,
            x0,
            cfg,
            bristle,
            model,
            reference,
        })
    }

    /// Layout of the controller state.
    pub fn layout(&self) -> FrictionLayout {
        FrictionLayout { th: 0, nt: self.model.n_theta() + self.model.nc(), nc: self.model.nc() }
    }

    /// Γ_θ, Γ_φ, Γ_σ0, Γ_σ1, Γ_z0, Γ_z1, Γ_F, K_F and K_d as used (for the Lyapunov function).
    pub fn gains(&self) -> LyapunovGains {
        let nc = self.model.nc();
        let g = &self.g;
        (g.gamma_theta.clone(), g.gamma_phi.clone(), g.g_s0[..nc].to_vec(), g.g_s1[..nc].to_vec(), g.gz0[..nc].to_vec(), g.gz1[..nc].to_vec(), g.gamma_f[..nc].to_vec(), g.k_f[..nc].to_vec(), self.kd)
    }

    /// F^d for any scalar: pose X, velocity Ẋ, the state `xc` and the reference (X^d, Ẋ^d, Ẍ^d).
    pub fn desired_force<T: RealField + Copy>(&self, x: &Vector3<T>, xd: &Vector3<T>, xc: &[T], rf: &[Vector3<T>; 3], int_cmd: &[T]) -> Result<[T; MAX_CYL]> {
        let lay = self.layout();
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let lam = cv(&self.lambda);
        let e = x - rf[0];
        let xdr = rf[1] - lam.component_mul(&e);
        let xddr = rf[2] - lam.component_mul(&(xd - rf[1]));
        let s = xd - xdr;
        let pt = Mechanism::terms(&self.model, x, xd)?;
        let w = match self.cfg.coriolis {
            CoriolisForm::Measured => *xd,
            CoriolisForm::Reference => xdr,
        };
        let td = dynamics_theta_f(&self.model, &pt, &xc[..lay.nt], &w, &xdr, &xddr) - cv(&self.kd).component_mul(&s);
        let mut f = self.model.distribute(self.cfg.internal_basis, &pt, &td, int_cmd);
        let xp = Mechanism::ja_t(&self.model, &pt, xd);
        for k in 0..lay.nc {
            let rk = self.bristle.ratio(xp[k]);
            f[k] += lay.dry_estimate(k, rk, xc);
        }
        Ok(f)
    }

    /// The update on any liftable scalar.
    pub fn update_t<T: TimeLift>(&self, m: &Measurement<T>, xc: &[T], u: &mut [T], dxc: &mut [T]) -> Result<()> {
        let n = self.model.n();
        let lay = self.layout();
        let (nt, nc) = (lay.nt, lay.nc);
        let acc = m.acc.ok_or_else(|| Error::config("controller", "controller 6.1 needs the measured acceleration"))?;
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let lam = cv(&self.lambda);
        let [rx, rv, ra, rj] = self.reference.desired(m);
        let (x, xd) = (m.pose, m.vel);
        let e = x - rx;
        let xdr = rv - lam.component_mul(&e);
        let xddr = ra - lam.component_mul(&(xd - rv));
        let s = xd - xdr;
        let pt = Mechanism::terms(&self.model, &x, &xd)?;
        let terms = &pt.robots[..n];
        let w = match self.cfg.coriolis {
            CoriolisForm::Measured => xd,
            CoriolisForm::Reference => xdr,
        };
        // θ̂' (6.13)
        let mut reg = [T::zero(); 3 * MAX_THETA_F];
        regressor_f(&self.model, &pt, &w, &xdr, &xddr, &mut reg[..3 * nt]);
        for k in 0..nt {
            let col = Vector3::new(reg[3 * k], reg[3 * k + 1], reg[3 * k + 2]);
            dxc[lay.th + k] = gated(self.cfg.adapt, None, k, xc[lay.th + k], -col.dot(&s) / c::<T>(self.g.gamma_theta[k]));
        }
        // friction estimates (6.15)–(6.16) and observers (6.17)–(6.18)
        let js = Mechanism::ja_t(&self.model, &pt, &s);
        for k in 0..nc {
            let (z0, z1) = (xc[lay.z0() + k], xc[lay.z1() + k]);
            let v = m.xd_piston[k];
            let rk = self.bristle.ratio(v);
            let (i0, i1) = (lay.s0() + k, lay.s1() + k);
            dxc[i0] = gated(self.cfg.adapt, None, i0, xc[i0], -z0 * js[k] / c::<T>(self.g.g_s0[k]));
            dxc[i1] = gated(self.cfg.adapt, None, i1, xc[i1], rk * z1 * js[k] / c::<T>(self.g.g_s1[k]));
            dxc[lay.z0() + k] = v - rk * z0 - js[k] / c::<T>(self.g.gz0[k]);
            dxc[lay.z1() + k] = v - rk * z1 + rk * js[k] / c::<T>(self.g.gz1[k]);
        }
        // F^d and Ḟ^d along (Ẋ, Ẍ, the estimate rates, the reference)
        let cmd = internal_command(&self.model, self.cfg.internal_basis, self.cfg.k_int, &self.f_int_d, m, Some(terms))?;
        let mut cmd_l = [T::lift(T::zero(), T::zero()); MAX_INT];
        for (l, v) in cmd_l.iter_mut().zip(cmd.iter()) {
            *l = T::lift(*v, T::zero());
        }
        let lift = |a: &Vector3<T>, b: &Vector3<T>| Vector3::from_fn(|k, _| T::lift(a[k], b[k]));
        let ne = lay.end();
        let mut est = [T::lift(T::zero(), T::zero()); MAX_THETA_F + 6 * MAX_CYL];
        // φ̂ does not enter F^d; its rate is filled below and not needed here
        for k in 0..ne {
            est[k] = T::lift(xc[k], if (lay.phi()..lay.s0()).contains(&k) { T::zero() } else { dxc[k] });
        }
        let rf = [lift(&rx, &rv), lift(&rv, &ra), lift(&ra, &rj)];
        let fd = self.desired_force(&lift(&x, &xd), &lift(&xd, &acc), &est[..ne], &rf, &cmd_l)?;
        // U (6.8) and φ̂' (6.14)
        for k in 0..nc {
            let f = self.model.actuator(k).force(m.p_in[k], m.p_out[k]);
            let f_err = f - T::value(fd[k]);
            let (p1, p2) = (lay.phi() + 2 * k, lay.phi() + 2 * k + 1);
            let rate_gain = (1.0 / self.g.gamma_phi[2 * k], 1.0 / self.g.gamma_phi[2 * k + 1]);
            let feedback = js[k] / c::<T>(self.g.gamma_f[k]);
            let (uk, d1, d2) = self.model.valve_law(k, m, f_err, T::rate(fd[k]), feedback, (xc[p1], xc[p2]), self.g.k_f[k], self.g.gamma_f[k], rate_gain);
            u[k] = uk;
            dxc[p1] = gated(self.cfg.adapt, None, p1, xc[p1], d1);
            dxc[p2] = gated(self.cfg.adapt, None, p2, xc[p2], d2);
        }
        Ok(())
    }
}

impl Controller for AccelFeedback {
    fn n_states(&self) -> usize {
        self.layout().end()
    }

    fn state_names(&self) -> Vec<String> {
        self.layout().names()
    }

    fn init_state(&self, _m: &Measurement, xc: &mut [f64]) -> Result<()> {
        xc.copy_from_slice(&self.x0);
        Ok(())
    }

    controller_methods! { update: update_t; follows_reference; }

    fn friction_estimate(&self, xd_piston: &[f64], xc: &[f64], out: &mut [f64]) -> bool {
        self.layout().friction_estimate(&self.bristle, xd_piston, xc, out);
        true
    }

    fn needs_acceleration(&self) -> bool {
        true
    }
}
