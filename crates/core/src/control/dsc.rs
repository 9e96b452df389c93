//! Dynamic surface control with friction compensation (thesis Ch. 7,
//! (7.1)–(7.12), force feedback (7.54)), in object space.
//!
//! With e = X − X^d, Ẋ_r = Ẋ^d − λe, s = ė + λe:
//! - τ^d (7.9) = M̂Ẍ_r + D̂(X, Ẋ_r)Ẋ_r + J_a[σ̂12]J_aᵀẊ_r + Ĝ − K_d s;
//! - F̄ (7.7)/(7.54) = J̄⁻¹Jᵀ(W†τ^d + V(F_int^d + K_int(F_int^d − F_int))) + F̂_fc,
//!   F̂_fc (7.8) = [σ̂0]ẑ0 − [σ̂1][|ẋ|/g(ẋ)]ẑ1;
//! - the first-order filter (7.6): Ḟ^d = −(F^d − F̄)/τ0, F^d(0) = F̄(0), which
//!   replaces the analytic Ḟ^d of backstepping (no model differentiation);
//! - U (7.4) = Â_cq⁻¹(Â_ca + Ḟ^d − Γ_F⁻¹J_aᵀs − K_F(F − F^d));
//! - adaptation with discontinuous projection (7.10): θ̂' = Proj(w_θ Y_θ),
//!   Y_θ = −Θᵀ(X, Ẋ_r, Ẍ_r)s; σ̂0' = Proj(w_σ0 Y_σ0), Y_σ0 = −[ẑ0]J_aᵀs;
//!   σ̂1' = Proj(w_σ1 Y_σ1), Y_σ1 = [|ẋ|/g][ẑ1]J_aᵀs; φ̂' = Proj(w_φ Y_φ),
//!   Y_φ = ΦᵀΓ_F F̃ ((7.18)–(7.28)); `adapt = false` holds every estimate;
//! - observers (7.11)–(7.12): ẑ0' = ẋ − [|ẋ|/g]ẑ0 − Γ_z0⁻¹J_aᵀs,
//!   ẑ1' = ẋ − [|ẋ|/g]ẑ1 + [|ẋ|/g]Γ_z1⁻¹J_aᵀs.
//!
//! Controller state: [θ̂ (8n + 2 + n_c), φ̂ (2 n_c), σ̂0 (n_c), σ̂1 (n_c),
//! ẑ0 (n_c), ẑ1 (n_c), F^d (n_c)]. θ order: SPEC §4 with σ12 last.

use nalgebra::{RealField, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::config::PlantConfig;
use crate::control::defaults::{d_1_5, d_gz, d_half, d_lower_scale, d_true, d_upper_scale};
use crate::control::friction_comp::{regressor_products_f, BristleModel};
use crate::control::friction_state::{dry_estimate, initial_estimates, per_robot_theta, FrictionLayout, MAX_THETA_F};
use crate::control::fields::controller_config;
use crate::control::gains::{check_k_int, cyl_gains, obj_gains, phi_gains};
use crate::control::internal::{internal_target_n, InternalBasis};
use crate::control::mechanism::{internal_command_m, Mechanism};
use crate::control::model::ControllerModel;
use crate::control::projection::{block_bounds, gated, Bounds};
use crate::control::reference::{Reference, ReferenceConfig};
use crate::control::traits::{controller_methods, Controller, Measurement};
use crate::error::{Error, Result};
use crate::MAX_CYL;

fn d_lambda() -> Vec<f64> {
    vec![200.0]
}
fn d_tau0() -> Vec<f64> {
    vec![0.01]
}
fn d_kd() -> Vec<f64> {
    vec![2000.0]
}
fn d_kf() -> Vec<f64> {
    vec![2.0]
}
fn d_gamma_f() -> Vec<f64> {
    vec![0.05]
}
fn d_w_robot() -> Vec<f64> {
    vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.2, 1.0]
}
fn d_w_object() -> Vec<f64> {
    vec![50.0, 1.0]
}
fn d_w_s12() -> Vec<f64> {
    vec![1e7]
}
fn d_w_phi() -> Vec<f64> {
    vec![2.4e-9, 2e6]
}
fn d_w_s0() -> Vec<f64> {
    vec![2e9]
}
fn d_w_s1() -> Vec<f64> {
    vec![5e6]
}
fn d_k_int() -> f64 {
    3.0
}

controller_config! {
    /// Gains, initial estimates and projection bounds of the DSC controller
    /// (defaults: the Ch. 7 values of Section 7.2). Object-space gains take 1 or
    /// 3 values, per-cylinder gains 1 or n_c.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct DscConfig {
        /// λ (1/s, in (0, 1e9]).
        #[serde(default = "d_lambda")]
        pub lambda: Vec<f64>,
        /// Filter time constant τ0 per cylinder (s, in [1e-6, 100]).
        #[serde(default = "d_tau0")]
        pub tau0: Vec<f64>,
        /// K_d (N s/m, N m s/rad; in (0, 1e9]).
        #[serde(default = "d_kd")]
        pub k_d: Vec<f64>,
        /// K_F per cylinder (1/s, in (0, 1e9]).
        #[serde(default = "d_kf")]
        pub k_f: Vec<f64>,
        /// Γ_F per cylinder (m/(N s), in [1e-40, 1e40]).
        #[serde(default = "d_gamma_f")]
        pub gamma_f: Vec<f64>,
        /// w_θ of the robots' inertial parameters: 8 values (the same for every
        /// robot) or 8 n (robot 1's 8, then robot 2's, …). The printed list has
        /// 15 robot entries for 16 parameters; the scenarios give robot 2 its
        /// own printed entries where the list has them (see their notes).
        #[serde(default = "d_w_robot")]
        pub w_theta_robot: Vec<f64>,
        /// w_θ of the object's (m, I_o), in [1e-40, 1e40].
        #[serde(default = "d_w_object")]
        pub w_theta_object: Vec<f64>,
        /// w_θ of σ12 (1 or n_c values, in [1e-40, 1e40]).
        #[serde(default = "d_w_s12")]
        pub w_theta_sigma12: Vec<f64>,
        /// w_φ of (βKK_sp, β), in [1e-40, 1e40].
        #[serde(default = "d_w_phi")]
        pub w_phi: Vec<f64>,
        /// w_σ0 per cylinder (in [1e-40, 1e40]).
        #[serde(default = "d_w_s0")]
        pub w_sigma0: Vec<f64>,
        /// w_σ1 per cylinder (in [1e-40, 1e40]).
        #[serde(default = "d_w_s1")]
        pub w_sigma1: Vec<f64>,
        @observer_gains,
        @internal_force(serde(default = "d_k_int")),
        @friction_scales,
        @bounds,
        @sigma_bounds,
        /// Adaptation on (default `true`). With `adapt = false` every parameter
        /// estimate (θ̂ with σ̂12, φ̂, σ̂0, σ̂1) stays at its initial value exactly
        /// (the update laws return zero); the bristle observers ẑ0, ẑ1 and the
        /// filter F^d keep running. With the `*_hat0_scale` fields at 1 the
        /// estimates are then exactly the nominal values.
        #[serde(default = "d_true")]
        pub adapt: bool,
        /// Explicit initial estimates [θ̂ (robots, object, σ̂12), φ̂, σ̂0, σ̂1] in
        /// state order (8n + 2 + 5 n_c values, e.g. the estimates an adaptive run
        /// reached; each inside its projection bounds). Empty (default): the
        /// `*_hat0_scale` fields × nominal.
        #[serde(default)]
        pub estimates_hat0: Vec<f64>,
        /// The reference trajectory.
        pub reference: ReferenceConfig,
    }
}

impl DscConfig {
    /// The Ch. 7 settings (Section 7.2) for a reference.
    pub fn chapter7(reference: ReferenceConfig) -> Self {
        serde_json::from_value(serde_json::json!({ "reference": reference })).expect("defaults are complete")
    }
}

/// The Ch. 7 DSC controller, on any [`Mechanism`] (the planar chain by default).
#[derive(Debug, Clone)]
pub struct Dsc<M: Mechanism = ControllerModel> {
    /// Settings.
    pub cfg: DscConfig,
    /// The controller's model.
    pub model: M,
    /// What it knows of the bristles.
    pub bristle: BristleModel,
    /// The reference.
    pub reference: Reference,
    lambda: Vector3<f64>,
    kd: Vector3<f64>,
    tau0: [f64; MAX_CYL],
    k_f: [f64; MAX_CYL],
    gamma_f: [f64; MAX_CYL],
    w_theta: Vec<f64>,
    w_phi: Vec<f64>,
    w_s0: [f64; MAX_CYL],
    w_s1: [f64; MAX_CYL],
    gz0: [f64; MAX_CYL],
    gz1: [f64; MAX_CYL],
    f_int_d: Vec<f64>,
    x0: Vec<f64>,
    /// Projection bounds of [θ̂, φ̂, σ̂0, σ̂1] (in state order).
    pub bounds: Bounds,
}

impl Dsc<ControllerModel> {
    /// Build from the nominal configuration of the planar chain and the settings; errors name the field.
    pub fn new(nominal: &PlantConfig, cfg: DscConfig) -> Result<Self> {
        Self::with_model(ControllerModel::new(nominal)?, cfg)
    }
}

impl<M: Mechanism> Dsc<M> {
    /// Build on a mechanism model (its nominal parameters) with the settings; errors name the field.
    pub fn with_model(model: M, cfg: DscConfig) -> Result<Self> {
        let bristle = BristleModel::new(&model)?;
        let nc = model.nc();
        let reference = Reference::new(&cfg.reference)?;
        let w_theta = per_robot_theta(
            &model,
            "controller.w_theta_robot",
            &cfg.w_theta_robot,
            "controller.w_theta_object",
            &cfg.w_theta_object,
            "controller.w_theta_sigma12",
            &cfg.w_theta_sigma12,
        )?;
        let w_phi = phi_gains("controller.w_phi", &cfg.w_phi, nc)?;
        check_k_int(cfg.k_int)?;
        let f_int_d = internal_target_n(model.n_internal(cfg.internal_basis), &cfg.f_int_d)?;
        let (nominal_est, mut init) = initial_estimates(&model, cfg.theta_hat0_scale_robot, cfg.theta_hat0_scale_object, cfg.friction_hat0_scale, cfg.phi_hat0_scale)?;
        if !cfg.estimates_hat0.is_empty() {
            if cfg.estimates_hat0.len() != init.len() {
                return Err(Error::config("controller.estimates_hat0", format!("needs {} values ([θ̂, φ̂, σ̂0, σ̂1] in state order), got {}", init.len(), cfg.estimates_hat0.len())));
            }
            if let Some(k) = cfg.estimates_hat0.iter().position(|v| !v.is_finite()) {
                return Err(Error::config(format!("controller.estimates_hat0[{k}]"), "must be finite"));
            }
            init.copy_from_slice(&cfg.estimates_hat0);
        }
        let ntf = w_theta.len();
        let (a, b, c2) = (ntf + 2 * nc, ntf + 3 * nc, ntf + 4 * nc);
        let bounds = block_bounds(
            &[
                ("controller.theta", &nominal_est[..ntf], &init[..ntf], &cfg.theta_lower, &cfg.theta_upper),
                ("controller.phi", &nominal_est[ntf..a], &init[ntf..a], &cfg.phi_lower, &cfg.phi_upper),
                ("controller.sigma0", &nominal_est[a..b], &init[a..b], &cfg.sigma0_lower, &cfg.sigma0_upper),
                ("controller.sigma1", &nominal_est[b..c2], &init[b..c2], &cfg.sigma1_lower, &cfg.sigma1_upper),
            ],
            cfg.bound_lower_scale,
            cfg.bound_upper_scale,
        )?;
        let mut x0 = init;
        x0.extend(std::iter::repeat_n(0.0, 3 * nc)); // ẑ0, ẑ1, F^d (set in init_state)
        Ok(Dsc {
            lambda: obj_gains("controller.lambda", &cfg.lambda)?,
            kd: obj_gains("controller.k_d", &cfg.k_d)?,
            tau0: cyl_gains("controller.tau0", &cfg.tau0, nc)?,
            k_f: cyl_gains("controller.k_f", &cfg.k_f, nc)?,
            gamma_f: cyl_gains("controller.gamma_f", &cfg.gamma_f, nc)?,
            w_theta,
            w_phi,
            w_s0: cyl_gains("controller.w_sigma0", &cfg.w_sigma0, nc)?,
            w_s1: cyl_gains("controller.w_sigma1", &cfg.w_sigma1, nc)?,
            gz0: cyl_gains("controller.gamma_z0", &cfg.gamma_z0, nc)?,
            gz1: cyl_gains("controller.gamma_z1", &cfg.gamma_z1, nc)?,
            f_int_d,
            x0,
            bounds,
            cfg,
            bristle,
            model,
            reference,
        })
    }

    /// Layout of the estimate and observer block.
    pub fn layout(&self) -> FrictionLayout {
        FrictionLayout { th: 0, nt: Mechanism::n_theta(&self.model) + self.model.nc(), nc: self.model.nc() }
    }

    /// Start of the filter state F^d.
    fn fd_offset(&self) -> usize {
        self.layout().end()
    }

    /// The update on any scalar (f64 to run, Dual64 to linearize). With
    /// `fbar_only`, only F̄ is written into `u` (for the filter's start).
    pub fn update_t<T: RealField + Copy>(&self, m: &Measurement<T>, xc: &[T], u: &mut [T], dxc: &mut [T], fbar_only: bool) -> Result<()> {
        let lay = self.layout();
        let (nt, nc) = (lay.nt, lay.nc);
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let lam = cv(&self.lambda);
        let th = &xc[..nt];
        let [rx, rv, ra, _] = self.reference.desired(m);
        let (x, xd) = (m.pose, m.vel);
        let e = x - rx;
        let ed = xd - rv;
        let xdr = rv - lam.component_mul(&e);
        let xddr = ra - lam.component_mul(&ed);
        let s = xd - xdr;
        let mut terms = self.model.blank_terms();
        self.model.terms_into(&x, &xd, &mut terms)?;
        let jas = self.model.ja_t(&terms, &s);
        // the regressor Θ(X; Ẋ_r, Ẋ_r, Ẍ_r) (7.7): F̄'s dynamics are Θ θ̂ and θ̂' uses Θᵀ s, both from
        // one pass that does not form Θ (regressor_products_f; Θ θ is dynamics_theta_f, tested there)
        let mut theta_s = [T::zero(); MAX_THETA_F];
        let dynamics = regressor_products_f(&self.model, &terms, &xdr, &xdr, &xddr, th, &s, &jas, &mut theta_s[..nt]);
        // F̄ (7.7)/(7.54) with F̂_fc (7.8)
        let td = dynamics - cv(&self.kd).component_mul(&s);
        let cmd = internal_command_m(&self.model, self.cfg.internal_basis, self.cfg.k_int, &self.f_int_d, m, &terms)?;
        let mut fbar = self.model.distribute(self.cfg.internal_basis, &terms, &td, &cmd);
        // the per-cylinder blocks of xc, each n_c long (φ̂ 2 n_c): [θ̂ | φ̂ | σ̂0 | σ̂1 | ẑ0 | ẑ1 | F^d]
        let (x_phi, rest) = xc[lay.phi()..].split_at(2 * nc);
        let (x_s0, rest) = rest.split_at(nc);
        let (x_s1, rest) = rest.split_at(nc);
        let (x_z0, rest) = rest.split_at(nc);
        let (x_z1, x_fd) = rest.split_at(nc);
        let x_fd = &x_fd[..nc];
        let mut ratio = [T::zero(); MAX_CYL];
        for k in 0..nc {
            ratio[k] = self.bristle.ratio(m.xd_piston[k]);
            fbar[k] += dry_estimate(x_s0[k], x_z0[k], x_s1[k], x_z1[k], ratio[k]);
        }
        if fbar_only {
            u[..nc].copy_from_slice(&fbar[..nc]);
            return Ok(());
        }
        // θ̂' = Proj(w_θ Y_θ), Y_θ = −Θᵀ s
        for k in 0..nt {
            let y = -theta_s[k] * c::<T>(self.w_theta[k]);
            dxc[k] = if self.cfg.adapt { self.bounds.proj(k, th[k], y) } else { T::zero() };
        }
        // the same blocks of dxc
        let (d_phi, rest) = dxc[lay.phi()..].split_at_mut(2 * nc);
        let (d_s0, rest) = rest.split_at_mut(nc);
        let (d_s1, rest) = rest.split_at_mut(nc);
        let (d_z0, rest) = rest.split_at_mut(nc);
        let (d_z1, d_fd) = rest.split_at_mut(nc);
        let d_fd = &mut d_fd[..nc];
        let (o_phi, o_s0, o_s1) = (lay.phi(), lay.s0(), lay.s1());
        let b = Some(&self.bounds);
        for k in 0..nc {
            let (s0, s1, z0, z1) = (x_s0[k], x_s1[k], x_z0[k], x_z1[k]);
            let (v, rk, ja) = (m.xd_piston[k], ratio[k], jas[k]);
            // friction estimates and observers
            d_s0[k] = gated(self.cfg.adapt, b, o_s0 + k, s0, -z0 * ja * c::<T>(self.w_s0[k]));
            d_s1[k] = gated(self.cfg.adapt, b, o_s1 + k, s1, rk * z1 * ja * c::<T>(self.w_s1[k]));
            d_z0[k] = v - rk * z0 - ja / c::<T>(self.gz0[k]);
            d_z1[k] = v - rk * z1 + rk * ja / c::<T>(self.gz1[k]);
            // the filter (7.6)
            let fd = x_fd[k];
            let fd_rate = -(fd - fbar[k]) / c::<T>(self.tau0[k]);
            d_fd[k] = fd_rate;
            // U (7.4)
            let f = self.model.actuator(k).force(m.p_in[k], m.p_out[k]);
            let f_err = f - fd;
            let (phi1, phi2) = (x_phi[2 * k], x_phi[2 * k + 1]);
            let feedback = ja / c::<T>(self.gamma_f[k]);
            let (uk, d1, d2) = self.model.valve_law(k, m, f_err, fd_rate, feedback, (phi1, phi2), self.k_f[k], self.gamma_f[k], (self.w_phi[2 * k], self.w_phi[2 * k + 1]));
            u[k] = uk;
            // φ̂' = Proj(w_φ ΦᵀΓ_F F̃)
            d_phi[2 * k] = gated(self.cfg.adapt, b, o_phi + 2 * k, phi1, d1);
            d_phi[2 * k + 1] = gated(self.cfg.adapt, b, o_phi + 2 * k + 1, phi2, d2);
        }
        Ok(())
    }
}

impl<M: Mechanism + 'static> Controller for Dsc<M> {
    fn n_states(&self) -> usize {
        self.layout().end() + self.model.nc()
    }

    fn state_names(&self) -> Vec<String> {
        let mut v = self.layout().names();
        v.extend((0..self.model.nc()).map(|k| format!("F_d[{k}]")));
        v
    }

    fn init_state(&self, m: &Measurement, xc: &mut [f64]) -> Result<()> {
        xc.copy_from_slice(&self.x0);
        // F^d(0) = F̄(0) (7.6)
        let mut fbar = [0.0; MAX_CYL];
        let mut scratch = vec![0.0; self.n_states()];
        self.update_t(m, xc, &mut fbar, &mut scratch, true)?;
        let (o, nc) = (self.fd_offset(), self.model.nc());
        xc[o..o + nc].copy_from_slice(&fbar[..nc]);
        Ok(())
    }

    controller_methods! { update: update_t(false); follows_reference; }

    fn friction_estimate(&self, xd_piston: &[f64], xc: &[f64], out: &mut [f64]) -> bool {
        self.layout().friction_estimate(&self.bristle, xd_piston, xc, out);
        true
    }

    fn project_state(&self, xc: &mut [f64]) {
        let nb = self.bounds.lo.len();
        self.bounds.clamp(&mut xc[..nb]);
    }
}
