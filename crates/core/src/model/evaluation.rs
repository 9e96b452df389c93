//! One evaluation of the planar plant at a state: the part of the right-hand
//! side that does not depend on the valve input.
//!
//! The mechanical acceleration of the closed chain, (2.39) with (2.45)–(2.46),
//!
//! M(X) Ẍ = Σ_i A_iᵀ τ_i + F_env − D(X, Ẋ) Ẋ − G(X),   τ_ij = J̄_ij (F_ij − F_fr,ij),
//!
//! depends on the state only (the actuator force F = A_I P_I − A_O P_O is the
//! pressures', the friction F_fr the piston speed's and the bristle state's); the
//! valve input enters the pressure rates (2.19)–(2.20) and the spool rate alone.
//! So a closed-loop right-hand side — measure, let the controller choose u,
//! differentiate — needs the robot terms, M's Cholesky factorization and the
//! cylinder terms once: [`Plant::evaluate`] computes them, [`Plant::derivative_from`]
//! finishes ẋ for an input, and [`Plant::contact_forces_from`] gives the contact
//! wrenches (2.10) F_c,i = J_i⁻ᵀ (τ_i − H_i q̈_i − C_i q̇_i − G_i) with q̈_i = A_i Ẍ + Ȧ_i Ẋ.

use nalgebra::{RealField, Vector3};

use crate::error::{Error, Result};
use crate::model::closed_chain::{assemble, RobotTerms};
use crate::model::plant::{CylinderTerms, Plant};
use crate::{MAX_CYL, MAX_ROBOTS};

/// The input-independent part of the plant's right-hand side at one state.
#[derive(Debug, Clone, Copy)]
pub struct PlantEval<T: RealField + Copy> {
    /// Robot terms at (X, Ẋ).
    pub terms: [RobotTerms<T>; MAX_ROBOTS],
    /// Cylinder terms, cylinder k = 3 i + j.
    pub cyl: [CylinderTerms<T>; MAX_CYL],
    /// Joint torques τ_i = J̄ (F − F_fr) of each robot (N m).
    pub tau: [Vector3<T>; MAX_ROBOTS],
    /// Object acceleration Ẍ.
    pub xdd: Vector3<T>,
}

impl<T: RealField + Copy> PlantEval<T> {
    /// All-zero evaluation, to be filled by [`Plant::evaluate_into`] (always inlined, as `RobotTerms::zeros`).
    #[inline(always)]
    pub fn zeros() -> Self {
        let z = T::zero();
        PlantEval {
            terms: [RobotTerms::zeros(); MAX_ROBOTS],
            cyl: [CylinderTerms { x: z, jbar: z, xd: z, force: z, f_fr: z, zd: z }; MAX_CYL],
            tau: [Vector3::zeros(); MAX_ROBOTS],
            xdd: Vector3::zeros(),
        }
    }
}

impl Plant {
    /// The input-independent part of the right-hand side at state `x` (unchecked lengths).
    #[inline]
    pub fn evaluate<T: RealField + Copy>(&self, x: &[T]) -> Result<PlantEval<T>> {
        let mut ev = PlantEval::zeros();
        self.evaluate_into(x, &mut ev)?;
        Ok(ev)
    }

    /// [`Plant::evaluate`] written into `ev` in place: the per-step path keeps one evaluation on its
    /// stack (the struct is a few KiB; returning it, and the robot terms, by value through `Result`s
    /// was a quarter of a derivative's instructions in copies).
    #[inline]
    pub fn evaluate_into<T: RealField + Copy>(&self, x: &[T], ev: &mut PlantEval<T>) -> Result<()> {
        self.evaluate_with(x, true, ev)
    }

    /// [`Plant::evaluate_into`] without the joint angles (NaN in `terms[i].q`): what
    /// [`Plant::derivative_from`] needs and no more (the angles are a measurement's).
    #[inline]
    pub fn evaluate_rate_into<T: RealField + Copy>(&self, x: &[T], ev: &mut PlantEval<T>) -> Result<()> {
        self.evaluate_with(x, false, ev)
    }

    /// The evaluation at `x`, with or without the joint angles.
    #[inline]
    fn evaluate_with<T: RealField + Copy>(&self, x: &[T], angles: bool, ev: &mut PlantEval<T>) -> Result<()> {
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        self.robot_terms_into(&pose, &vel, angles, &mut ev.terms)?;
        self.complete(x, ev)
    }

    /// [`Plant::evaluate`] with the robot terms at (X, Ẋ) already computed.
    #[inline]
    pub fn evaluate_from_terms<T: RealField + Copy>(&self, x: &[T], terms: &[RobotTerms<T>; MAX_ROBOTS]) -> Result<PlantEval<T>> {
        let mut ev = PlantEval { terms: *terms, ..PlantEval::zeros() };
        self.complete(x, &mut ev)?;
        Ok(ev)
    }

    /// Cylinder terms, joint torques and Ẍ of an evaluation whose robot terms are set.
    #[inline]
    fn complete<T: RealField + Copy>(&self, x: &[T], ev: &mut PlantEval<T>) -> Result<()> {
        let n = self.n_robots();
        let chain = assemble(&ev.terms[..n], self.object.mass_matrix(), self.object.gravity());
        let mut gen = Vector3::zeros();
        for (i, r) in self.robots.iter().enumerate() {
            let t = &ev.terms[i];
            for j in 0..3 {
                let k = 3 * i + j;
                ev.cyl[k] = self.cylinder(&r.actuators[j], k, t, j, x);
                ev.tau[i][j] = ev.cyl[k].jbar * (ev.cyl[k].force - ev.cyl[k].f_fr);
            }
            gen += t.a.transpose() * ev.tau[i];
        }
        let f_env = Vector3::new(T::zero(), self.ground.force(x[1], x[4]), T::zero());
        let rhs = gen + f_env - chain.d_xd - chain.g;
        ev.xdd = chain.m.cholesky().ok_or_else(|| Error::Simulation { t: f64::NAN, message: "M(X) is not positive definite".into() })?.solve(&rhs);
        Ok(())
    }

    /// State derivative for any scalar type (unchecked lengths: the caller
    /// passes slices of the layout's sizes): [`Plant::evaluate_rate_into`], then [`Plant::derivative_from`].
    #[inline]
    pub fn derivative_t<T: RealField + Copy>(&self, x: &[T], u: &[T], dx: &mut [T]) -> Result<()> {
        let mut ev = PlantEval::zeros();
        self.evaluate_rate_into(x, &mut ev)?;
        self.derivative_from(x, u, &ev, dx);
        Ok(())
    }

    /// ẋ = f(x, u) from the evaluation `ev` at `x` (unchecked lengths): pose rates, Ẍ, the
    /// pressure rates (2.19)–(2.20) for the valve opening (the spool state with valve dynamics,
    /// else sat(u)), the spool rates and the bristle rates.
    #[inline]
    pub fn derivative_from<T: RealField + Copy>(&self, x: &[T], u: &[T], ev: &PlantEval<T>, dx: &mut [T]) {
        let l = &self.layout;
        let hy = &self.hydraulics;
        for (i, r) in self.robots.iter().enumerate() {
            for j in 0..3 {
                let k = 3 * i + j;
                let cyl = &ev.cyl[k];
                let x_sp = match l.spool() {
                    Some(s) => {
                        dx[s + k] = hy.spool_rate(u[k], x[s + k]);
                        x[s + k]
                    }
                    None => hy.saturate(u[k]),
                };
                let (dpi, dpo) = hy.pressure_rates_at_spool(&r.actuators[j], cyl.x, cyl.xd, x[l.p_in() + k], x[l.p_out() + k], x_sp);
                dx[l.p_in() + k] = dpi;
                dx[l.p_out() + k] = dpo;
                dx[l.z() + k] = cyl.zd;
            }
        }
        dx[..3].copy_from_slice(&x[3..6]);
        dx[3] = ev.xdd[0];
        dx[4] = ev.xdd[1];
        dx[5] = ev.xdd[2];
    }

    /// Contact wrenches F_c,i on the object from the evaluation (2.10).
    #[inline]
    pub fn contact_forces_from<T: RealField + Copy>(&self, ev: &PlantEval<T>) -> [Vector3<T>; MAX_ROBOTS] {
        let mut f_c = [Vector3::zeros(); MAX_ROBOTS];
        for (i, f) in f_c.iter_mut().enumerate().take(self.n_robots()) {
            let t = &ev.terms[i];
            let qdd = t.a * ev.xdd + t.adot_xd;
            *f = t.j_inv.transpose() * (ev.tau[i] - t.h * qdd - t.c * t.qd - t.g);
        }
        f_c
    }
}
