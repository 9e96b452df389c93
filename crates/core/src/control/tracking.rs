//! Adaptive tracking controller with acceleration observer (thesis Ch. 4,
//! (4.1)–(4.15), force feedback (4.38)), in object space.
//!
//! With e = X − X^d, X̃ = X − X̂, Ẋ_r = Ẋ^d − λ1(X̂ − X^d), Ẋ_o = Ẋ̂ − λ2 X̃,
//! s1 = Ẋ − Ẋ_r, s2 = Ẋ − Ẋ_o:
//! - observer (4.7): Ẍ̂ = M̂⁻¹[T − D̂(X, Ẋ)Ẋ_o − Ĝ + L_p X̃ + K_d s1 + K'_d s2] + λ2(Ẋ − Ẋ̂);
//! - T^d (4.11) = M̂Ẍ_r + D̂(X, Ẋ_r)Ẋ_r + Ĝ − K_d(s1 − s2) − K_p e (s1 − s2 = Ẋ_o − Ẋ_r
//!   holds no measured velocity, so Ḟ^d needs no acceleration, Remark 3);
//! - F^d (4.38) = J̄⁻¹Jᵀ(W†T^d + V(F_int^d + K_int(F_int^d − F_int)));
//! - U (4.8) = Â_cq⁻¹(Â_ca + Ḟ^d − Γ_F⁻¹ J̄ A s1 − K_F F̃);
//! - θ̂' = −Γ_θ⁻¹[Θ1ᵀs1 + Θ2ᵀs2] (4.12)–(4.14), φ̂' = Γ_φ⁻¹ΦᵀΓ_F F̃ (4.15);
//!   optionally (`projection = true`, Remark 6.2.2(i)) through the discontinuous
//!   projection (7.10) with DSC-style bounds; `adapt = false` sets both to zero.
//!
//! Controller state: [X̂ (3), Ẋ̂ (3), θ̂ (8n + 2), φ̂ (2 n_c)]. Ḟ^d is exact
//! (dual numbers along Ẋ, the observer and estimate rates and the reference's
//! derivatives). θ order: SPEC §4 (see `control::model`).

use nalgebra::{RealField, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::config::PlantConfig;
use crate::control::defaults::{d_1_5, d_g_object, d_g_phi, d_g_robot, d_half, d_lower_scale, d_true, d_upper_scale};
use crate::control::fields::controller_config;
use crate::control::gains::{check_k_int, expand, positive_gains, robot_gains};
use crate::control::internal::{internal_target, InternalBasis, MAX_INT};
use crate::control::lift::TimeLift;
use crate::control::mechanism::Mechanism;
use crate::control::model::{distribute, internal_command, lever_arms, ControllerModel, MAX_THETA};
use crate::control::observer::{observer_velocities, ObserverGains, ObserverSignals};
use crate::control::projection::{block_bounds, gated, Bounds};
use crate::control::reference::{Reference, ReferenceConfig};
use crate::control::traits::{controller_methods, Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::arm::N_THETA_ARM;
use crate::model::spd3::solve_spd3;
use crate::MAX_CYL;

controller_config! {
    /// Gains and initial estimates of the tracking controller (SI; object-space
    /// gains apply to (x, y, ψ) with the same value unless three are given).
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct TrackingConfig {
        /// λ1 (1/s, in (0, 1e9]).
        pub lambda1: Vec<f64>,
        /// λ2 (1/s, in (0, 1e9]).
        pub lambda2: Vec<f64>,
        /// K_p (N/m, in (0, 1e9]).
        pub k_p: Vec<f64>,
        /// L_p (N/m, in (0, 1e9]).
        pub l_p: Vec<f64>,
        /// K_d (N s/m, in (0, 1e9]).
        pub k_d: Vec<f64>,
        /// K'_d (N s/m, in (0, 1e9]).
        pub k_d2: Vec<f64>,
        /// K_F per cylinder (1/s, in (0, 1e9]).
        pub k_f: Vec<f64>,
        /// Γ_F per cylinder (in [1e-40, 1e40]).
        pub gamma_f: Vec<f64>,
        @theta_gains,
        /// Γ_φ for (βKK_sp, β) of every cylinder (in [1e-40, 1e40]).
        #[serde(default = "d_g_phi")]
        pub gamma_phi: Vec<f64>,
        @internal_force(serde(default)),
        @theta_scales,
        /// φ̂(0) as a multiple of the nominal.
        #[serde(default = "d_half")]
        pub phi_hat0_scale: f64,
        /// Adaptation on (default `true`). With `adapt = false` every parameter
        /// estimate (θ̂, φ̂) stays at its initial value exactly (the update laws
        /// return zero); the acceleration observer (X̂, Ẋ̂) keeps running.
        #[serde(default = "d_true")]
        pub adapt: bool,
        /// The discontinuous projection (7.10) on θ̂ and φ̂ (Remark 6.2.2(i);
        /// default `false`, the printed law (4.12)–(4.15) without bounds). The
        /// bounds are set as for DSC: `theta_lower`/`theta_upper`,
        /// `phi_lower`/`phi_upper`, or `bound_lower_scale`/`bound_upper_scale` × nominal.
        #[serde(default)]
        pub projection: bool,
        @bounds,
        /// The reference trajectory.
        pub reference: ReferenceConfig,
    }
}

impl TrackingConfig {
    /// The Ch. 4 simulation settings (R5/R6): λ1 = λ2 = 50, K_p 1e4, L_p 3e3,
    /// K_d = K'_d = 700, and the Ch. 6 K_F 200, Γ_F 0.05, Γ_θ, Γ_φ; estimates
    /// 50 % off; no force feedback.
    pub fn chapter4(reference: ReferenceConfig) -> Self {
        TrackingConfig {
            lambda1: vec![50.0],
            lambda2: vec![50.0],
            k_p: vec![1e4],
            l_p: vec![3e3],
            k_d: vec![700.0],
            k_d2: vec![700.0],
            k_f: vec![200.0],
            gamma_f: vec![0.05],
            gamma_theta_robot: d_g_robot(),
            gamma_theta_object: d_g_object(),
            gamma_phi: d_g_phi(),
            k_int: 0.0,
            f_int_d: vec![],
            internal_basis: InternalBasis::Thesis,
            theta_hat0_scale_robot: d_1_5(),
            theta_hat0_scale_object: d_half(),
            phi_hat0_scale: d_half(),
            adapt: true,
            projection: false,
            bound_lower_scale: d_lower_scale(),
            bound_upper_scale: d_upper_scale(),
            theta_lower: vec![],
            theta_upper: vec![],
            phi_lower: vec![],
            phi_upper: vec![],
            reference,
        }
    }
}

/// The Ch. 4 tracking controller.
#[derive(Debug, Clone)]
pub struct Tracking {
    /// Settings.
    pub cfg: TrackingConfig,
    /// The controller's model.
    pub model: ControllerModel,
    /// The reference.
    pub reference: Reference,
    obs: ObserverGains,
    k_f: Vec<f64>,
    gamma_f: Vec<f64>,
    gamma_theta: Vec<f64>,
    gamma_phi: Vec<f64>,
    f_int_d: Vec<f64>,
    theta0: Vec<f64>,
    phi0: Vec<f64>,
    /// Projection bounds of [θ̂, φ̂] (with `projection = true`).
    pub bounds: Option<Bounds>,
}

impl Tracking {
    /// Build from the nominal configuration and the settings; errors name the field.
    pub fn new(nominal: &PlantConfig, cfg: TrackingConfig) -> Result<Self> {
        let model = ControllerModel::new(nominal)?;
        let (n, nc) = (model.n(), model.nc());
        let reference = Reference::new(&cfg.reference)?;
        let k_f = expand("controller.k_f", &cfg.k_f, nc)?;
        positive_gains("controller.k_f", &k_f)?;
        let gamma_f = expand("controller.gamma_f", &cfg.gamma_f, nc)?;
        positive_gains("controller.gamma_f", &gamma_f)?;
        let mut gamma_theta = robot_gains("controller.gamma_theta_robot", &cfg.gamma_theta_robot, N_THETA_ARM, n)?;
        if cfg.gamma_theta_object.len() != 2 {
            return Err(Error::config("controller.gamma_theta_object", "needs 2 values"));
        }
        positive_gains("controller.gamma_theta_object", &cfg.gamma_theta_object)?;
        gamma_theta.extend_from_slice(&cfg.gamma_theta_object);
        if cfg.gamma_phi.len() != 2 {
            return Err(Error::config("controller.gamma_phi", "needs 2 values (βKK_sp, β)"));
        }
        positive_gains("controller.gamma_phi", &cfg.gamma_phi)?;
        let gamma_phi: Vec<f64> = (0..nc).flat_map(|_| cfg.gamma_phi.clone()).collect();
        check_k_int(cfg.k_int)?;
        let f_int_d = internal_target(cfg.internal_basis == InternalBasis::Full, &cfg.f_int_d, n)?;
        for (f, v) in [
            ("controller.theta_hat0_scale_robot", cfg.theta_hat0_scale_robot),
            ("controller.theta_hat0_scale_object", cfg.theta_hat0_scale_object),
            ("controller.phi_hat0_scale", cfg.phi_hat0_scale),
        ] {
            positive_gains(f, &[v])?;
        }
        let mut theta0 = model.theta_nominal();
        for (k, v) in theta0.iter_mut().enumerate() {
            *v *= if k < N_THETA_ARM * n { cfg.theta_hat0_scale_robot } else { cfg.theta_hat0_scale_object };
        }
        let phi_nominal = model.phi_nominal();
        let phi0: Vec<f64> = phi_nominal.iter().map(|p| p * cfg.phi_hat0_scale).collect();
        let bounds = if cfg.projection {
            let th_nominal = model.theta_nominal();
            Some(block_bounds(
                &[
                    ("controller.theta", &th_nominal, &theta0, &cfg.theta_lower, &cfg.theta_upper),
                    ("controller.phi", &phi_nominal, &phi0, &cfg.phi_lower, &cfg.phi_upper),
                ],
                cfg.bound_lower_scale,
                cfg.bound_upper_scale,
            )?)
        } else {
            None
        };
        Ok(Tracking {
            bounds,
            obs: ObserverGains::new(&cfg.lambda1, &cfg.lambda2, &cfg.k_p, &cfg.l_p, &cfg.k_d, &cfg.k_d2, 0.0)?,
            k_f,
            gamma_f,
            gamma_theta,
            gamma_phi,
            f_int_d,
            theta0,
            phi0,
            cfg,
            model,
            reference,
        })
    }

    fn n_theta(&self) -> usize {
        self.model.n_theta()
    }

    /// F^d for any scalar: pose X, observer (X̂, Ẋ̂), θ̂ and the reference (X^d, Ẋ^d, Ẍ^d).
    #[allow(clippy::too_many_arguments)]
    pub fn desired_force<T: RealField + Copy>(
        &self,
        x: &Vector3<T>,
        xh: &Vector3<T>,
        xdh: &Vector3<T>,
        th: &[T],
        rf: &[Vector3<T>; 3],
        int_cmd: &[T],
    ) -> Result<[T; MAX_CYL]> {
        let n = self.model.n();
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let e = x - rf[0];
        let [xdr, xddr, xdo] = observer_velocities(&self.obs, x, xh, xdh, rf);
        let terms = self.model.terms(x, &xdr)?;
        let td = self.model.dynamics_theta(&terms[..n], th, &xdr, &xdr, &xddr)
            - cv(&self.obs.kd).component_mul(&(xdo - xdr))
            - cv(&self.obs.kp).component_mul(&e);
        let jbar = lever_arms(&self.model, &terms[..n]);
        Ok(distribute(&self.model, self.cfg.internal_basis, &terms[..n], &jbar, &td, int_cmd))
    }
}

impl Tracking {
    /// The update on any liftable scalar (f64 for running, Dual64 for linearizing).
    pub fn update_t<T: TimeLift>(&self, m: &Measurement<T>, xc: &[T], u: &mut [T], dxc: &mut [T]) -> Result<()> {
        let (n, nt) = (self.model.n(), self.n_theta());
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let (l2, lp, kd, kd2) = (cv(&self.obs.l2), cv(&self.obs.lp), cv(&self.obs.kd), cv(&self.obs.kd2));
        let th = &xc[6..6 + nt];
        let phi = &xc[6 + nt..];
        let ObserverSignals { r: [rx, rv, ra, rj], xh, xdh, xt, xdr, xddr, xdo, s1, s2 } = ObserverSignals::at(&self.reference, &self.obs, m, xc);
        let (x, xd) = (m.pose, m.vel);
        // measured actuator forces and their generalized force T = Σ Aᵀ J̄ F
        let terms = self.model.terms(&x, &xd)?;
        let mut f = [T::zero(); MAX_CYL];
        let mut jbar = [T::zero(); MAX_CYL];
        let mut tau = Vector3::zeros();
        for (i, rob) in self.model.plant.robots.iter().enumerate() {
            let mut ti = Vector3::zeros();
            for j in 0..3 {
                let k = 3 * i + j;
                f[k] = rob.actuators[j].force(m.p_in[k], m.p_out[k]);
                jbar[k] = terms[i].jbar[j];
                ti[j] = jbar[k] * f[k];
            }
            tau += terms[i].a.transpose() * ti;
        }
        // acceleration observer (4.7)
        let mh = self.model.mass_matrix_theta(&terms[..n], th);
        let dg = self.model.dynamics_theta(&terms[..n], th, &xd, &xdo, &Vector3::zeros());
        let rhs = tau - dg + lp.component_mul(&xt) + kd.component_mul(&s1) + kd2.component_mul(&s2);
        let xddh = solve_spd3(&mh, &rhs).ok_or_else(|| Error::Simulation { t: m.t, message: "the estimated M\u{302} is not positive definite".into() })?
            + l2.component_mul(&(xd - xdh));
        let xddo = xddh - l2.component_mul(&(xd - xdh));
        dxc[..3].copy_from_slice(xdh.as_slice());
        dxc[3..6].copy_from_slice(xddh.as_slice());
        // θ̂' = −Γ_θ⁻¹ [Θ1ᵀ s1 + Θ2ᵀ s2]
        let mut reg1 = [T::zero(); 3 * MAX_THETA];
        let mut reg2 = [T::zero(); 3 * MAX_THETA];
        self.model.regressor(&terms[..n], &xdr, &xdr, &xddr, &mut reg1[..3 * nt]);
        self.model.regressor(&terms[..n], &xd, &xdo, &xddo, &mut reg2[..3 * nt]);
        for k in 0..nt {
            let c1 = Vector3::new(reg1[3 * k], reg1[3 * k + 1], reg1[3 * k + 2]);
            let c2 = Vector3::new(reg2[3 * k], reg2[3 * k + 1], reg2[3 * k + 2]);
            let rate = -(c1.dot(&s1) + c2.dot(&s2)) / c::<T>(self.gamma_theta[k]);
            dxc[6 + k] = gated(self.cfg.adapt, self.bounds.as_ref(), k, th[k], rate);
        }
        // F^d and Ḟ^d (lifted scalars along every time dependence; the measured F_int's rate is neglected)
        let cmd = internal_command(&self.model, self.cfg.internal_basis, self.cfg.k_int, &self.f_int_d, m, Some(&terms[..n]))?;
        let int_cmd: [T::L; MAX_INT] = std::array::from_fn(|k| T::lift(cmd[k], T::zero()));
        let lift = |a: &Vector3<T>, b: &Vector3<T>| Vector3::from_fn(|k, _| T::lift(a[k], b[k]));
        let thd: Vec<T::L> = (0..nt).map(|k| T::lift(th[k], dxc[6 + k])).collect();
        let rf = [lift(&rx, &rv), lift(&rv, &ra), lift(&ra, &rj)];
        let fd = self.desired_force(&lift(&x, &xd), &lift(&xh, &xdh), &lift(&xdh, &xddh), &thd, &rf, &int_cmd)?;
        // U (4.8) and φ̂' (4.15)
        for (i, t) in terms.iter().enumerate().take(n) {
            let as1 = t.a * s1;
            for j in 0..3 {
                let k = 3 * i + j;
                let f_err = f[k] - T::value(fd[k]);
                let feedback = jbar[k] * as1[j] / c::<T>(self.gamma_f[k]);
                let rate_gain = (1.0 / self.gamma_phi[2 * k], 1.0 / self.gamma_phi[2 * k + 1]);
                let (uk, d1, d2) = self.model.valve_law(k, m, f_err, T::rate(fd[k]), feedback, (phi[2 * k], phi[2 * k + 1]), self.k_f[k], self.gamma_f[k], rate_gain);
                u[k] = uk;
                let b = self.bounds.as_ref();
                dxc[6 + nt + 2 * k] = gated(self.cfg.adapt, b, nt + 2 * k, phi[2 * k], d1);
                dxc[6 + nt + 2 * k + 1] = gated(self.cfg.adapt, b, nt + 2 * k + 1, phi[2 * k + 1], d2);
            }
        }
        Ok(())
    }
}

impl Controller for Tracking {
    fn n_states(&self) -> usize {
        6 + self.n_theta() + 2 * self.model.nc()
    }

    fn state_names(&self) -> Vec<String> {
        let mut v: Vec<String> = (0..3).map(|k| format!("X_hat[{k}]")).collect();
        v.extend((0..3).map(|k| format!("Xdot_hat[{k}]")));
        v.extend((0..self.n_theta()).map(|k| format!("theta_hat[{k}]")));
        for k in 0..self.model.nc() {
            v.push(format!("phi_hat[{k},0]"));
            v.push(format!("phi_hat[{k},1]"));
        }
        v
    }

    fn init_state(&self, m: &Measurement, xc: &mut [f64]) -> Result<()> {
        let nt = self.n_theta();
        xc[..3].copy_from_slice(m.pose.as_slice());
        xc[3..6].copy_from_slice(m.vel.as_slice());
        xc[6..6 + nt].copy_from_slice(&self.theta0);
        xc[6 + nt..].copy_from_slice(&self.phi0);
        Ok(())
    }

    controller_methods! { update: update_t; follows_reference; clamps_from: 6; }
}
