//! What an object-space cooperative controller needs to know of the robots
//! and the object, as one trait, so that the same controller code (the DSC of
//! thesis Ch. 7) runs on the planar benchmark ([`crate::control::model::ControllerModel`]: 3R arms,
//! object (x, y, ψ)) and on the single-axis test rig of Ch. 8
//! ([`crate::control::line_model::LineModel`]: robots of one prismatic joint,
//! object DOF 1).
//!
//! Object-space quantities are 3-vectors; a mechanism with fewer object DOF
//! uses the first [`Mechanism::dof`] components and keeps the others zero
//! (its J_a has zero rows there, so they never reach a cylinder).
//!
//! The parts every controller shares are default methods: the hydraulic
//! regressor Φ_k of (2.50), the sign-consistent valve inversion (SPEC §4) and
//! the backstepping valve law of (4.8), (6.8), (6.48), (7.4).

use nalgebra::{RealField, Vector3};

use crate::c;
use crate::control::internal::{internal_command_from, InternalBasis, MAX_INT};
use crate::error::Result;
use crate::model::friction::LuGre;
use crate::model::hydraulics::{Actuator, Hydraulics};
use crate::signal::Measurement;
use crate::model::arm::N_THETA_ARM;
use crate::{MAX_CYL, MAX_ROBOTS};

/// Largest θ: 8 per robot plus the object's (m_o, I_o).
pub const MAX_THETA: usize = N_THETA_ARM * MAX_ROBOTS + 2;

/// The controller's model of a cooperative robots–object system.
pub trait Mechanism: Clone + std::fmt::Debug + Send + Sync {
    /// Kinematic terms at one (pose, velocity), computed once per update.
    type Terms<T: RealField + Copy>;

    /// Number of robots.
    fn n(&self) -> usize;
    /// Number of cylinders.
    fn nc(&self) -> usize;
    /// Object degrees of freedom (3 planar, 1 on a line).
    fn dof(&self) -> usize;
    /// Inertial parameters per robot in θ.
    fn n_theta_robot(&self) -> usize;
    /// Inertial parameters of the object in θ.
    fn n_theta_object(&self) -> usize;
    /// Length of the inertial θ (robots, then object).
    fn n_theta(&self) -> usize {
        self.n() * self.n_theta_robot() + self.n_theta_object()
    }
    /// Nominal inertial θ (the true one when the nominal is the plant).
    fn theta_nominal(&self) -> Vec<f64>;
    /// Nominal φ = (βKK_sp, β) per cylinder.
    fn phi_nominal(&self) -> Vec<f64>;
    /// The nominal LuGre parameters, if the nominal model has LuGre friction.
    fn lugre(&self) -> Option<LuGre>;
    /// Nominal viscous coefficient σ12 = σ1 + σ2 per cylinder (0 without LuGre).
    fn sigma12_nominal(&self) -> f64 {
        self.lugre().map_or(0.0, |p| p.sigma1 + p.sigma2)
    }
    /// Supply and valve settings.
    fn hydraulics(&self) -> &Hydraulics;
    /// Cylinder k.
    fn actuator(&self, k: usize) -> &Actuator;

    /// Piston positions at object pose `pose` (inverse kinematics).
    fn piston_positions(&self, pose: &Vector3<f64>) -> Result<[f64; MAX_CYL]>;
    /// Kinematic terms at pose `x`, velocity `w`.
    fn terms<T: RealField + Copy>(&self, x: &Vector3<T>, w: &Vector3<T>) -> Result<Self::Terms<T>> {
        let mut t = self.blank_terms();
        self.terms_into(x, w, &mut t)?;
        Ok(t)
    }
    /// [`Mechanism::terms`] written into `out` (from [`Mechanism::blank_terms`]): the per-step path
    /// keeps the terms in place instead of moving a few KiB through a `Result`.
    fn terms_into<T: RealField + Copy>(&self, x: &Vector3<T>, w: &Vector3<T>, out: &mut Self::Terms<T>) -> Result<()>;
    /// Storage for [`Mechanism::terms_into`].
    fn blank_terms<T: RealField + Copy>(&self) -> Self::Terms<T>;
    /// J_aᵀ v: the piston speeds for object velocity v.
    fn ja_t<T: RealField + Copy>(&self, t: &Self::Terms<T>, v: &Vector3<T>) -> [T; MAX_CYL];
    /// J_a y: the object generalized force of cylinder forces y.
    fn ja<T: RealField + Copy>(&self, t: &Self::Terms<T>, y: &[T]) -> Vector3<T>;
    /// Column k of J_a.
    fn ja_column<T: RealField + Copy>(&self, t: &Self::Terms<T>, k: usize) -> Vector3<T>;
    /// M(θ) a + D(θ; X, w) v + G(θ).
    fn dynamics_theta<T: RealField + Copy>(&self, t: &Self::Terms<T>, th: &[T], w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>) -> Vector3<T>;
    /// Its regressor (3 × n_θ, column-major into `out`).
    fn regressor<T: RealField + Copy>(&self, t: &Self::Terms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, out: &mut [T]);
    /// Θ θ and Θᵀ s of the [`Mechanism::regressor`] Θ(X; w, v, a) at `th` and `s` (Θᵀ s into
    /// `out`, n_θ entries), what an adaptive law needs of Θ. The default forms Θ; a mechanism may
    /// compute the two products without it.
    #[allow(clippy::too_many_arguments)]
    fn regressor_products<T: RealField + Copy>(&self, t: &Self::Terms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, th: &[T], s: &Vector3<T>, out: &mut [T]) -> Vector3<T> {
        let nt = self.n_theta();
        let mut reg = [T::zero(); 3 * MAX_THETA];
        self.regressor(t, w, v, a, &mut reg[..3 * nt]);
        let mut theta = Vector3::zeros();
        for k in 0..nt {
            let col = Vector3::new(reg[3 * k], reg[3 * k + 1], reg[3 * k + 2]);
            theta += col * th[k];
            out[k] = col.dot(s);
        }
        theta
    }
    /// Cylinder forces that give the object wrench τ, shared by α, plus the
    /// internal-force command `cmd` (J̄⁻¹Jᵀ(W†τ + V cmd) on the planar chain).
    fn distribute<T: RealField + Copy>(&self, basis: InternalBasis, t: &Self::Terms<T>, tau: &Vector3<T>, cmd: &[T]) -> [T; MAX_CYL];
    /// Number of internal-force components in a basis.
    fn n_internal(&self, basis: InternalBasis) -> usize;
    /// Measured internal-force coordinates from the measurement's contact forces.
    fn internal_measured<T: RealField + Copy>(&self, basis: InternalBasis, m: &Measurement<T>, t: &Self::Terms<T>, out: &mut [T]) -> Result<()>;

    /// The hydraulic regressor row Φ_k = (a_k(sgn U) U, −b_k ẋ) with
    /// a_k = A_I Q_I/V_I + A_O Q_O/V_O and b_k = A_I²/V_I + A_O²/V_O, so that
    /// Ḟ_k = φ1 a_k U − φ2 b_k ẋ. Returns (a_k, b_k) for the sign of `u`.
    /// Q uses the same regularized orifice law as the plant; it is floored at
    /// √(10⁻³ P_s) so that Â_cq stays invertible when a chamber leaves [P_e, P_s].
    #[inline]
    fn hydraulic_coefficients<T: RealField + Copy>(&self, k: usize, x_piston: T, p_in: T, p_out: T, p_s: f64, u_sign: T) -> (T, T) {
        let act = self.actuator(k);
        let h = self.hydraulics();
        let (vi, vo) = act.volumes(x_piston);
        let floor = c::<T>((1e-3 * p_s).sqrt());
        let ps = c::<T>(p_s);
        let pe = c::<T>(h.p_e);
        let (qi, qo) = if u_sign >= T::zero() {
            (h.orifice(ps - p_in), h.orifice(p_out - pe))
        } else {
            (h.orifice(p_in - pe), h.orifice(ps - p_out))
        };
        let fl = |q: T| if q > floor { q } else { floor };
        let (qi, qo) = (fl(qi), fl(qo));
        let (ai, ao) = (c::<T>(act.area_in), c::<T>(act.area_out));
        let a = ai * qi / vi + ao * qo / vo;
        let b = ai * ai / vi + ao * ao / vo;
        (a, b)
    }

    /// b_k = A_I²/V_I + A_O²/V_O (sign-independent part of Φ_k).
    #[inline]
    fn hydraulic_b<T: RealField + Copy>(&self, k: usize, x_piston: T) -> T {
        let act = self.actuator(k);
        let (vi, vo) = act.volumes(x_piston);
        let (ai, ao) = (c::<T>(act.area_in), c::<T>(act.area_out));
        ai * ai / vi + ao * ao / vo
    }

    /// Solve φ1 a_k(sgn U) U = rhs for U with the sign consistent (SPEC §4):
    /// sgn(U) = sgn(rhs), then divide by Â_cq for that sign. Returns (U, a_k);
    /// a_k also serves the φ̂ adaptation (saturation keeps the sign of U).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn solve_valve<T: RealField + Copy>(&self, k: usize, rhs: T, phi1: T, x_piston: T, p_in: T, p_out: T, p_s: f64) -> (T, T) {
        let (a, _) = self.hydraulic_coefficients(k, x_piston, p_in, p_out, p_s, rhs);
        (rhs / (phi1 * a), a)
    }

    /// The backstepping valve law shared by the tracking-type controllers
    /// ((4.8), (6.8), (6.48), (7.4)) for cylinder k: with F̃ = F − F^d,
    /// U = Â_cq⁻¹(Â_ca + Ḟ^d − `feedback` − K_F F̃), Â_ca = φ̂2 b_k ẋ, and the
    /// φ̂ adaptation direction Φ_kᵀ Γ_F F̃ = (a_k U_sat, −b_k ẋ) Γ_F F̃ scaled by
    /// `rate_gain` (Γ_φ⁻¹ for backstepping, w_φ for DSC). `feedback` is the
    /// Γ_F⁻¹ J_aᵀ s term. Returns (U, φ̂1', φ̂2') before any projection.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn valve_law<T: RealField + Copy>(
        &self,
        k: usize,
        m: &Measurement<T>,
        f_err: T,
        fd_rate: T,
        feedback: T,
        phi: (T, T),
        k_f: f64,
        gamma_f: f64,
        rate_gain: (f64, f64),
    ) -> (T, T, T) {
        let xdp = m.xd_piston[k];
        let b = self.hydraulic_b(k, m.x_piston[k]);
        let rhs = phi.1 * b * xdp + fd_rate - feedback - c::<T>(k_f) * f_err;
        // sgn U = sgn rhs (SPEC §4); the same a_k serves the φ̂ adaptation
        let (uk, a) = self.solve_valve(k, rhs, phi.0, m.x_piston[k], m.p_in[k], m.p_out[k], m.p_s);
        let ua = self.hydraulics().saturate(uk);
        (uk, a * ua * c::<T>(gamma_f * rate_gain.0) * f_err, -b * xdp * c::<T>(gamma_f * rate_gain.1) * f_err)
    }
}

/// The internal-force command F_int^d + K_int(F_int^d − F_int) for any
/// mechanism (the DSC path); `terms` are at the measured pose.
pub fn internal_command_m<M: Mechanism, T: RealField + Copy>(model: &M, basis: InternalBasis, k_int: f64, f_int_d: &[f64], m: &Measurement<T>, terms: &M::Terms<T>) -> Result<[T; MAX_INT]> {
    internal_command_from(k_int, f_int_d, |meas| model.internal_measured(basis, m, terms, meas))
}
