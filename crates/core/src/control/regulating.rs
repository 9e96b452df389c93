//! Regulating (set-point) controllers of thesis Ch. 3, in joint space.
//!
//! All three share the backstepping structure
//! F^d = J̄⁻¹(−JᵀW†WJ⁻ᵀK_p q̃ + Ĝ + JᵀV F_int^d − JᵀV K_int (F_int − F_int^d))  (3.12)/(3.34)/(3.55)
//! U = Â_cq⁻¹(Â_ca − Γ⁻¹J̄q̇ + Ḟ^d − K_F F̃),  F̃ = F − F^d                      (3.25)/(3.54)
//! and differ in the gravity term Ĝ and what they estimate:
//! - [`RegulatingVariant::Full`] (3.1): Ĝ_i = G_i(q) + J_iᵀW†_i g_o, all parameters known;
//! - [`RegulatingVariant::Payload`] (3.2): Ĝ_i = G_i(q) + J_iᵀW†_i ĝ_o with
//!   d/dt ĝ_o = −K_I W J⁻ᵀ K_p q̃ ((3.43), the dot is missing in print; ĝ_o is the
//!   object-space gravity wrench, true value (0, m g, 0));
//! - [`RegulatingVariant::General`] (3.3): Ĝ = Ĝ_E (joint space, 3 per robot) with
//!   d/dt Ĝ_E = −K_I K_p q̃ (3.56), hydraulic parameters φ̂ = (βKK_sp, β) per
//!   cylinder with d/dt φ̂ = Γ_φ⁻¹ Φᵀ Γ F̃ (3.57), and internal-force feedback K_int.
//!
//! Ḟ^d is exact: F^d is evaluated on dual numbers along (Ẋ, d/dt estimates)
//! (SPEC §4); the derivative of the measured F_int is neglected, as in the thesis.
//! The sign of U is resolved consistently ([`ControllerModel::solve_valve`]).

use nalgebra::{RealField, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::config::PlantConfig;
use crate::control::defaults::{d_g_phi, d_true};
use crate::control::gains::{check_k_int, expand, nonneg_gains, positive_gains};
use crate::control::internal::{internal_target, internal_wrench};
use crate::control::lift::TimeLift;
use crate::control::mechanism::Mechanism;
use crate::control::model::{internal_command, ControllerModel};
use crate::control::traits::{controller_methods, Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::grasp;
use crate::{MAX_CYL, MAX_ROBOTS};

/// The internal-force basis (defined in [`crate::control::internal`]; also here under its former path).
pub use crate::control::internal::InternalBasis;

/// Which regulating controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegulatingVariant {
    /// 3.1: full knowledge.
    Full,
    /// 3.2: unknown payload, integral-like estimate ĝ_o.
    Payload,
    /// 3.3: estimates Ĝ_E and φ̂, internal-force feedback.
    General,
}

fn zero_vec() -> Vec<f64> {
    vec![0.0]
}

/// Gains and initial estimates of the regulating controllers (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegulatingConfig {
    /// Which controller.
    pub variant: RegulatingVariant,
    /// K_p per joint (N m/rad, in (0, 1e9]): one value or 3n.
    pub k_p: Vec<f64>,
    /// Γ per cylinder (m/N, in [1e-40, 1e40]): one value or n_c.
    pub gamma: Vec<f64>,
    /// K_F per cylinder (1/s, in (0, 1e9]): one value or n_c.
    pub k_f: Vec<f64>,
    /// K_I: object space (3 values) for `payload`, per joint (3n) for `general`; one value broadcasts.
    #[serde(default = "zero_vec")]
    pub k_i: Vec<f64>,
    /// Optional K_I used from `k_i_switch_time` on (R3: 0.1 after the first step).
    #[serde(default)]
    pub k_i_late: Option<Vec<f64>>,
    /// Time of the K_I switch (s, in [0, 1e7]).
    #[serde(default)]
    pub k_i_switch_time: Option<f64>,
    /// Internal-force feedback gain K_int (dimensionless, in [0, 1e6]).
    #[serde(default)]
    pub k_int: f64,
    /// Γ_φ per cylinder for (βKK_sp, β) (in [1e-40, 1e40]): 2 values or 2 n_c (`general` only).
    #[serde(default = "d_g_phi")]
    pub gamma_phi: Vec<f64>,
    /// Desired internal force F_int^d (3, or 3(n − 1) for the full basis).
    #[serde(default)]
    pub f_int_d: Vec<f64>,
    /// Internal-force basis.
    #[serde(default)]
    pub internal_basis: InternalBasis,
    /// Initial ĝ_o (N, N, N m; within ±1e7) for `payload`.
    #[serde(default)]
    pub g_hat0: [f64; 3],
    /// Initial Ĝ_E (N m per joint within ±1e7, 1 or 3n values) for `general`.
    #[serde(default = "zero_vec")]
    pub g_e_hat0: Vec<f64>,
    /// Initial φ̂ as a multiple of the nominal φ (`general`; in (0, 1e6]).
    #[serde(default = "one_f")]
    pub phi_hat0_scale: f64,
    /// Target poses: (start time s, pose (m, m, rad)), in time order; the first starts at 0.
    pub targets: Vec<(f64, [f64; 3])>,
    /// Whether the valve-flow regressor uses the applied (saturated) U (default) or the commanded one.
    #[serde(default = "d_true")]
    pub adapt_on_applied_u: bool,
    /// Adaptation on (default `true`). With `adapt = false` the estimates
    /// (ĝ_o of `payload`, Ĝ_E and φ̂ of `general`) stay at their initial
    /// values exactly (the update laws return zero, and Ḟ^d sees no estimate
    /// rate). No effect on `full`, which estimates nothing.
    #[serde(default = "d_true")]
    pub adapt: bool,
}

fn one_f() -> f64 {
    1.0
}

impl RegulatingConfig {
    /// Settings with the given gains (K_p per joint, Γ, K_F per cylinder, K_I) and
    /// defaults for the rest: no force feedback, zero initial estimates, φ̂(0) = φ,
    /// the Ch. 6 Γ_φ, one target pose held from t = 0.
    pub fn new(variant: RegulatingVariant, k_p: f64, gamma: f64, k_f: f64, k_i: f64, target: [f64; 3]) -> Self {
        RegulatingConfig {
            variant,
            k_p: vec![k_p],
            gamma: vec![gamma],
            k_f: vec![k_f],
            k_i: vec![k_i],
            k_i_late: None,
            k_i_switch_time: None,
            k_int: 0.0,
            gamma_phi: d_g_phi(),
            f_int_d: vec![],
            internal_basis: InternalBasis::Thesis,
            g_hat0: [0.0; 3],
            g_e_hat0: vec![0.0],
            phi_hat0_scale: 1.0,
            targets: vec![(0.0, target)],
            adapt_on_applied_u: true,
            adapt: true,
        }
    }
}

/// A regulating controller (3.1, 3.2 or 3.3).
#[derive(Debug, Clone)]
pub struct Regulating {
    /// The settings.
    pub cfg: RegulatingConfig,
    /// The controller's model (nominal configuration).
    pub model: ControllerModel,
    k_p: Vec<f64>,
    gamma: Vec<f64>,
    k_f: Vec<f64>,
    k_i: Vec<f64>,
    k_i_late: Vec<f64>,
    gamma_phi: Vec<f64>,
    phi_nominal: Vec<f64>,
    f_int_d: Vec<f64>,
    /// Joint targets per target pose.
    q_targets: Vec<(f64, [Vector3<f64>; MAX_ROBOTS])>,
}

impl Regulating {
    /// Build from the nominal plant configuration and the settings; errors name the field.
    pub fn new(nominal: &PlantConfig, cfg: RegulatingConfig) -> Result<Self> {
        let model = ControllerModel::new(nominal)?;
        let (n, nc) = (model.n(), model.nc());
        let k_p = expand("controller.k_p", &cfg.k_p, 3 * n)?;
        positive_gains("controller.k_p", &k_p)?;
        let gamma = expand("controller.gamma", &cfg.gamma, nc)?;
        positive_gains("controller.gamma", &gamma)?;
        let k_f = expand("controller.k_f", &cfg.k_f, nc)?;
        positive_gains("controller.k_f", &k_f)?;
        let ni = match cfg.variant {
            RegulatingVariant::Payload => 3,
            RegulatingVariant::General => 3 * n,
            RegulatingVariant::Full => 0,
        };
        let (k_i, k_i_late) = if ni > 0 {
            let k = expand("controller.k_i", &cfg.k_i, ni)?;
            nonneg_gains("controller.k_i", &k)?;
            let late = match &cfg.k_i_late {
                Some(v) => expand("controller.k_i_late", v, ni)?,
                None => k.clone(),
            };
            nonneg_gains("controller.k_i_late", &late)?;
            (k, late)
        } else {
            (vec![], vec![])
        };
        if cfg.k_i_late.is_some() != cfg.k_i_switch_time.is_some() {
            let missing = if cfg.k_i_late.is_some() { "controller.k_i_switch_time" } else { "controller.k_i_late" };
            return Err(Error::config(missing, "k_i_late and k_i_switch_time go together"));
        }
        check_k_int(cfg.k_int)?;
        let gamma_phi = expand("controller.gamma_phi", &cfg.gamma_phi, 2 * nc).or_else(|_| {
            if cfg.gamma_phi.len() == 2 {
                Ok((0..nc).flat_map(|_| cfg.gamma_phi.clone()).collect())
            } else {
                Err(Error::config("controller.gamma_phi", "needs 2 values (βKK_sp, β) or 2 per cylinder"))
            }
        })?;
        positive_gains("controller.gamma_phi", &gamma_phi)?;
        if !(cfg.phi_hat0_scale.is_finite() && cfg.phi_hat0_scale > 0.0) {
            return Err(Error::config("controller.phi_hat0_scale", "must be positive"));
        }
        let f_int_d = internal_target(cfg.internal_basis == InternalBasis::Full, &cfg.f_int_d, n)?;
        if cfg.targets.is_empty() {
            return Err(Error::config("controller.targets", "at least one target pose is needed"));
        }
        let mut q_targets = Vec::new();
        let mut last = -1.0;
        for (k, (t, pose)) in cfg.targets.iter().enumerate() {
            if !(t.is_finite() && *t > last) || (k == 0 && *t != 0.0) {
                return Err(Error::config(format!("controller.targets[{k}]"), "start times must increase from 0"));
            }
            last = *t;
            let q = model
                .plant
                .joint_angles(&Vector3::from(*pose), 1e-9)
                .map_err(|e| Error::config(format!("controller.targets[{k}]"), e.to_string()))?;
            q_targets.push((*t, q));
        }
        let phi_nominal = model.phi_nominal();
        Ok(Regulating { cfg, model, k_p, gamma, k_f, k_i, k_i_late, gamma_phi, phi_nominal, f_int_d, q_targets })
    }

    fn target(&self, t: f64) -> usize {
        self.q_targets.iter().rposition(|(t0, _)| t >= *t0).unwrap_or(0)
    }

    /// The joint targets at `m`: the precomputed ones, or — with the host's reference shift δ
    /// ([`Measurement::x_d_offset`]) — the inverse kinematics of the shifted target pose. That is an
    /// iterative solve in f64: a shift that carries a derivative (a linear model's `reference` input)
    /// is refused.
    fn joint_targets<T: TimeLift>(&self, m: &Measurement<T>) -> Result<[Vector3<f64>; MAX_ROBOTS]> {
        let k = self.target(m.t);
        let mut delta = Vector3::zeros();
        for i in 0..3 {
            delta[i] = T::constant(m.x_d_offset[i]).ok_or_else(|| {
                Error::config("inputs", "the regulating controller's joint targets come from an iterative inverse kinematics: its loop cannot be linearized with respect to the reference")
            })?;
        }
        if delta == Vector3::zeros() {
            return Ok(self.q_targets[k].1);
        }
        let pose = Vector3::from(self.cfg.targets[k].1) + delta;
        self.model.plant.joint_angles(&pose, 1e-9).map_err(|e| Error::Simulation { t: m.t, message: format!("the shifted target pose {pose:?}: {e}") })
    }

    fn k_i_at(&self, t: f64) -> &[f64] {
        match self.cfg.k_i_switch_time {
            Some(ts) if t >= ts => &self.k_i_late,
            _ => &self.k_i,
        }
    }

    fn n_est(&self) -> usize {
        match self.cfg.variant {
            RegulatingVariant::Full => 0,
            RegulatingVariant::Payload => 3,
            RegulatingVariant::General => 3 * self.model.n(),
        }
    }

    /// F^d for any scalar (dual numbers give Ḟ^d). `est` are the estimates
    /// (ĝ_o or Ĝ_E; empty for `full`), `int_cmd` the internal-force command.
    pub fn desired_force<T: RealField + Copy>(&self, x: &Vector3<T>, est: &[T], qd: &[Vector3<f64>; MAX_ROBOTS], int_cmd: &[T]) -> Result<[T; MAX_CYL]> {
        let n = self.model.n();
        let terms = self.model.terms(x, &Vector3::zeros())?;
        // object-space joint-error wrench W J⁻ᵀ K_p q̃
        let mut f_p = Vector3::zeros();
        let mut kq = [Vector3::zeros(); MAX_ROBOTS];
        for i in 0..n {
            let t = &terms[i];
            kq[i] = Vector3::from_fn(|j, _| c::<T>(self.k_p[3 * i + j]) * (t.q[j] - c::<T>(qd[i][j])));
            f_p += grasp::w_block(&t.r) * (t.j_inv.transpose() * kq[i]);
        }
        let g_o = Vector3::new(T::zero(), c::<T>(self.model.plant.object.mass * self.model.plant.object.g), T::zero());
        let mut f = [T::zero(); MAX_CYL];
        for (i, rob) in self.model.plant.robots.iter().enumerate() {
            let t = &terms[i];
            let jt = t.j.transpose();
            let wd = grasp::w_dagger_block(c::<T>(rob.alpha), &t.r);
            let grav = match self.cfg.variant {
                RegulatingVariant::Full => t.g + jt * (wd * g_o),
                RegulatingVariant::Payload => t.g + jt * (wd * Vector3::new(est[0], est[1], est[2])),
                RegulatingVariant::General => Vector3::new(est[3 * i], est[3 * i + 1], est[3 * i + 2]),
            };
            let internal = internal_wrench(self.cfg.internal_basis == InternalBasis::Full, rob.b, &t.r, int_cmd, i, n);
            let td = -(jt * (wd * f_p)) + grav + jt * internal;
            for j in 0..3 {
                let jbar = t.jbar[j];
                f[3 * i + j] = td[j] / jbar;
            }
        }
        Ok(f)
    }

    /// Estimate rates (d/dt ĝ_o or d/dt Ĝ_E) at a measurement.
    fn estimate_rates<T: RealField + Copy>(&self, m: &Measurement<T>, qd: &[Vector3<f64>; MAX_ROBOTS], out: &mut [T]) -> Result<()> {
        let n = self.model.n();
        let k_i = self.k_i_at(m.t);
        if !self.cfg.adapt {
            out.iter_mut().for_each(|v| *v = T::zero());
            return Ok(());
        }
        match self.cfg.variant {
            RegulatingVariant::Full => {}
            RegulatingVariant::Payload => {
                let terms = self.model.terms(&m.pose, &Vector3::zeros())?;
                let mut f_p = Vector3::zeros();
                for i in 0..n {
                    let kq = Vector3::from_fn(|j, _| c::<T>(self.k_p[3 * i + j]) * (m.q[i][j] - c::<T>(qd[i][j])));
                    f_p += grasp::w_block(&terms[i].r) * (terms[i].j_inv.transpose() * kq);
                }
                for a in 0..3 {
                    out[a] = -c::<T>(k_i[a]) * f_p[a];
                }
            }
            RegulatingVariant::General => {
                for (i, (q_i, qd_i)) in m.q.iter().zip(qd).enumerate().take(n) {
                    for (j, (q, q_d)) in q_i.iter().zip(qd_i.iter()).enumerate() {
                        let k = 3 * i + j;
                        out[k] = -c::<T>(k_i[k] * self.k_p[k]) * (*q - c::<T>(*q_d));
                    }
                }
            }
        }
        Ok(())
    }

    /// F^d and Ḟ^d at a measurement (exact: F^d on the lifted scalar along (Ẋ, estimate rates)).
    pub fn desired_force_and_rate_t<T: TimeLift>(&self, m: &Measurement<T>, xc: &[T]) -> Result<([T; MAX_CYL], [T; MAX_CYL])> {
        let ne = self.n_est();
        let qd = &self.joint_targets(m)?;
        let mut rates = [T::zero(); 3 * MAX_ROBOTS];
        self.estimate_rates(m, qd, &mut rates[..ne])?;
        // the derivative of the measured F_int is neglected, as in the thesis
        let int_cmd: Vec<T::L> = {
            let cmd = internal_command(&self.model, self.cfg.internal_basis, self.cfg.k_int, &self.f_int_d, m, None)?;
            cmd.iter().take(self.f_int_d.len()).map(|v| T::lift(*v, T::zero())).collect()
        };
        let x = Vector3::from_fn(|k, _| T::lift(m.pose[k], m.vel[k]));
        let est: Vec<T::L> = (0..ne).map(|k| T::lift(xc[k], rates[k])).collect();
        let fd = self.desired_force(&x, &est, qd, &int_cmd)?;
        Ok((fd.map(T::value), fd.map(T::rate)))
    }

    /// F^d and Ḟ^d at a measurement (f64).
    pub fn desired_force_and_rate(&self, m: &Measurement, xc: &[f64]) -> Result<([f64; MAX_CYL], [f64; MAX_CYL])> {
        self.desired_force_and_rate_t(m, xc)
    }

    /// The update on any liftable scalar.
    fn update_t<T: TimeLift>(&self, m: &Measurement<T>, xc: &[T], u: &mut [T], dxc: &mut [T]) -> Result<()> {
        let nc = self.model.nc();
        let ne = self.n_est();
        let qd = &self.joint_targets(m)?;
        self.estimate_rates(m, qd, &mut dxc[..ne])?;
        let (fd, fd_dot) = self.desired_force_and_rate_t(m, xc)?;
        for k in 0..nc {
            let act = self.model.actuator(k);
            let f = act.force(m.p_in[k], m.p_out[k]);
            let f_err = f - fd[k];
            let (phi1, phi2) = match self.cfg.variant {
                RegulatingVariant::General => (xc[ne + 2 * k], xc[ne + 2 * k + 1]),
                _ => (c::<T>(self.phi_nominal[2 * k]), c::<T>(self.phi_nominal[2 * k + 1])),
            };
            let xd = m.xd_piston[k];
            let b = self.model.hydraulic_b(k, m.x_piston[k]);
            let rhs = phi2 * b * xd - xd / c::<T>(self.gamma[k]) + fd_dot[k] - c::<T>(self.k_f[k]) * f_err;
            // sgn U = sgn rhs (SPEC §4); the same a_k serves the φ̂ adaptation
            let (uk, a) = self.model.solve_valve(k, rhs, phi1, m.x_piston[k], m.p_in[k], m.p_out[k], m.p_s);
            u[k] = uk;
            if self.cfg.variant == RegulatingVariant::General && !self.cfg.adapt {
                dxc[ne + 2 * k] = T::zero();
                dxc[ne + 2 * k + 1] = T::zero();
            } else if self.cfg.variant == RegulatingVariant::General {
                let ua = if self.cfg.adapt_on_applied_u { self.model.plant.hydraulics.saturate(u[k]) } else { u[k] };
                // d/dt φ̂ = Γ_φ⁻¹ Φᵀ Γ F̃ with Φ_k = (a_k U, −b_k ẋ)
                dxc[ne + 2 * k] = a * ua * c::<T>(self.gamma[k] / self.gamma_phi[2 * k]) * f_err;
                dxc[ne + 2 * k + 1] = -b * xd * c::<T>(self.gamma[k] / self.gamma_phi[2 * k + 1]) * f_err;
            }
        }
        Ok(())
    }
}

impl Controller for Regulating {
    fn n_states(&self) -> usize {
        self.n_est() + if self.cfg.variant == RegulatingVariant::General { 2 * self.model.nc() } else { 0 }
    }

    fn state_names(&self) -> Vec<String> {
        let mut v: Vec<String> = match self.cfg.variant {
            RegulatingVariant::Full => vec![],
            RegulatingVariant::Payload => (0..3).map(|k| format!("g_hat[{k}]")).collect(),
            RegulatingVariant::General => (0..self.n_est()).map(|k| format!("G_E_hat[{k}]")).collect(),
        };
        if self.cfg.variant == RegulatingVariant::General {
            for k in 0..self.model.nc() {
                v.push(format!("phi_hat[{k},0]"));
                v.push(format!("phi_hat[{k},1]"));
            }
        }
        v
    }

    fn init_state(&self, _m: &Measurement, xc: &mut [f64]) -> Result<()> {
        match self.cfg.variant {
            RegulatingVariant::Full => {}
            RegulatingVariant::Payload => xc[..3].copy_from_slice(&self.cfg.g_hat0),
            RegulatingVariant::General => {
                let ne = self.n_est();
                let g0 = expand("controller.g_e_hat0", &self.cfg.g_e_hat0, ne)?;
                xc[..ne].copy_from_slice(&g0);
                for (k, p) in self.phi_nominal.iter().enumerate() {
                    xc[ne + k] = p * self.cfg.phi_hat0_scale;
                }
            }
        }
        Ok(())
    }

    controller_methods! { update: update_t; }

    fn reference(&self, t: f64) -> Vector3<f64> {
        Vector3::from(self.cfg.targets[self.target(t)].1)
    }

    fn needs_contact_forces(&self) -> bool {
        self.cfg.k_int > 0.0
    }
}
