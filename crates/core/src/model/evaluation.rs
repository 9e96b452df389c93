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
use crate::model::closed_chain::{ChainForce, RobotTerms, TermsNeed};
use crate::model::spd3::solve_spd3;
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
        self.evaluate_with(x, true, &Vector3::zeros(), ev)
    }

    /// [`Plant::evaluate_into`] with an external wrench `f_ext` = (F_x, F_y, M_z) (N, N, N m, world
    /// axes) on the object at its centre, added to the generalized force of (2.39).
    #[inline]
    pub fn evaluate_wrench_into<T: RealField + Copy>(&self, x: &[T], f_ext: &Vector3<T>, ev: &mut PlantEval<T>) -> Result<()> {
        self.evaluate_with(x, true, f_ext, ev)
    }

    /// [`Plant::evaluate_into`] without the joint angles (NaN in `terms[i].q`): what
    /// [`Plant::derivative_from`] needs and no more (the angles are a measurement's).
    #[inline]
    pub fn evaluate_rate_into<T: RealField + Copy>(&self, x: &[T], ev: &mut PlantEval<T>) -> Result<()> {
        self.evaluate_with(x, false, &Vector3::zeros(), ev)
    }

    /// The evaluation at `x` with the external wrench `f_ext`, with or without the joint angles.
    #[inline]
    fn evaluate_with<T: RealField + Copy>(&self, x: &[T], angles: bool, f_ext: &Vector3<T>, ev: &mut PlantEval<T>) -> Result<()> {
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        self.robot_terms_into(&pose, &vel, if angles { TermsNeed::ALL } else { TermsNeed::RATES }, &mut ev.terms)?;
        self.complete(x, f_ext, ev)
    }

    /// [`Plant::evaluate`] with the robot terms at (X, Ẋ) already computed.
    #[inline]
    pub fn evaluate_from_terms<T: RealField + Copy>(&self, x: &[T], terms: &[RobotTerms<T>; MAX_ROBOTS]) -> Result<PlantEval<T>> {
        let mut ev = PlantEval { terms: *terms, ..PlantEval::zeros() };
        self.complete(x, &Vector3::zeros(), &mut ev)?;
        Ok(ev)
    }

    /// Cylinder terms, joint torques and Ẍ of an evaluation whose robot terms are set, with the
    /// external wrench `f_ext`.
    #[inline]
    fn complete<T: RealField + Copy>(&self, x: &[T], f_ext: &Vector3<T>, ev: &mut PlantEval<T>) -> Result<()> {
        let mut chain = ChainForce::object(self.object.mass_matrix(), self.object.gravity(), f_ext);
        for i in 0..self.n_robots() {
            let t = &ev.terms[i];
            let cyl: &mut [CylinderTerms<T>; 3] = (&mut ev.cyl[3 * i..3 * i + 3]).try_into().expect("three cylinders a robot");
            ev.tau[i] = self.robot_cylinders(i, t, x, cyl);
            chain.add(t, &ev.tau[i]);
        }
        ev.xdd = self.object_acceleration(x, &chain)?;
        Ok(())
    }

    /// Cylinder terms of robot `i` (its terms `t`) and its joint torques τ_i = J̄ (F − F_fr).
    #[inline]
    fn robot_cylinders<T: RealField + Copy>(&self, i: usize, t: &RobotTerms<T>, x: &[T], cyl: &mut [CylinderTerms<T>; 3]) -> Vector3<T> {
        let r = &self.robots[i];
        let mut tau = Vector3::zeros();
        for j in 0..3 {
            cyl[j] = self.cylinder(&r.actuators[j], 3 * i + j, t, j, x);
            tau[j] = cyl[j].jbar * (cyl[j].force - cyl[j].f_fr);
        }
        tau
    }

    /// Ẍ = M⁻¹ (Σ Aᵀτ + F_ext + F_env − D Ẋ − G) (2.39) from the assembled chain and force.
    #[inline]
    fn object_acceleration<T: RealField + Copy>(&self, x: &[T], chain: &ChainForce<T>) -> Result<Vector3<T>> {
        let mut rhs = chain.f;
        rhs[1] += self.ground.force(x[1], x[4]);
        solve_spd3(&chain.m, &rhs).ok_or_else(|| Error::Simulation { t: f64::NAN, message: "M(X) is not positive definite".into() })
    }

    /// State derivative for any scalar type (unchecked lengths: the caller passes slices of the
    /// layout's sizes). The same terms as [`Plant::evaluate_rate_into`] then [`Plant::derivative_from`],
    /// robot by robot: one robot's terms at a time are kept, not an evaluation of every robot's (a
    /// derivative's stack was a few KiB of terms, cleared each call).
    #[inline]
    pub fn derivative_t<T: RealField + Copy>(&self, x: &[T], u: &[T], dx: &mut [T]) -> Result<()> {
        self.derivative_wrench_t(x, u, &Vector3::zeros(), dx)
    }

    /// [`Plant::derivative_t`] with an external wrench `f_ext` = (F_x, F_y, M_z) (N, N, N m, world
    /// axes) on the object at its centre (the linearization's and a co-simulation's disturbance input).
    #[inline]
    pub fn derivative_wrench_t<T: RealField + Copy>(&self, x: &[T], u: &[T], f_ext: &Vector3<T>, dx: &mut [T]) -> Result<()> {
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        let mut t = RobotTerms::zeros();
        let z = T::zero();
        let mut cyl = [CylinderTerms { x: z, jbar: z, xd: z, force: z, f_fr: z, zd: z }; 3];
        let mut chain = ChainForce::object(self.object.mass_matrix(), self.object.gravity(), f_ext);
        let sc_x = pose[2].sin_cos();
        for i in 0..self.n_robots() {
            self.robot_term_into(i, &pose, sc_x, &vel, TermsNeed::RATES, &mut t)?;
            let tau = self.robot_cylinders(i, &t, x, &mut cyl);
            chain.add(&t, &tau);
            for (j, c) in cyl.iter().enumerate() {
                self.cylinder_rates(i, j, c, x, u, dx);
            }
        }
        let xdd = self.object_acceleration(x, &chain)?;
        Self::mechanical_rates(x, &xdd, dx);
        Ok(())
    }

    /// ẋ = f(x, u) from the evaluation `ev` at `x` (unchecked lengths): pose rates, Ẍ, the
    /// pressure rates (2.19)–(2.20) for the valve opening (the spool state with valve dynamics,
    /// else sat(u)), the spool rates and the bristle rates.
    #[inline]
    pub fn derivative_from<T: RealField + Copy>(&self, x: &[T], u: &[T], ev: &PlantEval<T>, dx: &mut [T]) {
        for i in 0..self.n_robots() {
            for j in 0..3 {
                self.cylinder_rates(i, j, &ev.cyl[3 * i + j], x, u, dx);
            }
        }
        Self::mechanical_rates(x, &ev.xdd, dx);
    }

    /// The rates of cylinder k = 3 i + j: pressures (2.19)–(2.20) for the valve opening (the spool
    /// state with valve dynamics, else sat(u)), spool and bristles.
    #[inline]
    fn cylinder_rates<T: RealField + Copy>(&self, i: usize, j: usize, cyl: &CylinderTerms<T>, x: &[T], u: &[T], dx: &mut [T]) {
        let l = &self.layout;
        let hy = &self.hydraulics;
        let k = 3 * i + j;
        let x_sp = match l.spool() {
            Some(s) => {
                dx[s + k] = hy.spool_rate(u[k], x[s + k]);
                x[s + k]
            }
            None => hy.saturate(u[k]),
        };
        let (dpi, dpo) = hy.pressure_rates_at_spool(&self.robots[i].actuators[j], cyl.x, cyl.xd, x[l.p_in() + k], x[l.p_out() + k], x_sp);
        dx[l.p_in() + k] = dpi;
        dx[l.p_out() + k] = dpo;
        dx[l.z() + k] = cyl.zd;
    }

    /// Pose rates Ẋ and the object acceleration Ẍ into dx[..6].
    #[inline]
    fn mechanical_rates<T: RealField + Copy>(x: &[T], xdd: &Vector3<T>, dx: &mut [T]) {
        dx[..3].copy_from_slice(&x[3..6]);
        dx[3] = xdd[0];
        dx[4] = xdd[1];
        dx[5] = xdd[2];
    }

    /// Contact wrenches F_c,i on the object from the evaluation (2.10).
    #[inline]
    pub fn contact_forces_from<T: RealField + Copy>(&self, ev: &PlantEval<T>) -> [Vector3<T>; MAX_ROBOTS] {
        let mut f_c = [Vector3::zeros(); MAX_ROBOTS];
        for (i, f) in f_c.iter_mut().enumerate().take(self.n_robots()) {
            let t = &ev.terms[i];
            let qdd = t.a * ev.xdd + t.adot_xd;
            *f = t.j_inv.transpose() * (ev.tau[i] - t.h * qdd - t.c_qd - t.g);
        }
        f_c
    }
}
