//! Closed-chain reduced dynamics of robots + object in object coordinates
//! (thesis (2.36)–(2.43), SPEC §3.4):
//! M(X) Ẍ + D(X, Ẋ) Ẋ + G(X) = T + F_env.
//!
//! With A_i = J_i⁻¹ W_iᵀ (so q̇_i = A_i Ẋ, (2.8), E = I in the plane):
//! M = Σ A_iᵀ H_i A_i + M_o, G = Σ A_iᵀ G_i + G_o, T = Σ A_iᵀ T_i and
//! D = Σ A_iᵀ (C_i A_i + H_i Ȧ_i), the thesis form (2.38), with
//! Ȧ_i = J_i⁻¹ (Ẇ_iᵀ − J̇_i A_i). Because q = q(X) is holonomic, A_i is a
//! Jacobian and C_i is the Christoffel form, so this D is the Christoffel
//! matrix of M: Ṁ − 2D is skew (Property 2.10) and D(X, y) z = D(X, z) y
//! (Property 2.11). q̈ = A Ẍ + Ȧ Ẋ is the corrected (2.9) (SPEC §3.1).

use nalgebra::{Matrix3, RealField, Vector2, Vector3};

use crate::c;
use crate::error::{Error, Result};
use crate::model::arm::{ArmParams, ArmTrig};
use crate::model::grasp::times_w_transpose;
use crate::model::kinematics::Arm3R;

/// Everything about robot i that the chain needs at (X, Ẋ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotTerms<T: RealField + Copy> {
    /// Joint angles q_i (rad).
    pub q: Vector3<T>,
    /// Joint rates q̇_i = A_i Ẋ (rad/s).
    pub qd: Vector3<T>,
    /// Jacobian J_i.
    pub j: Matrix3<T>,
    /// J_i⁻¹.
    pub j_inv: Matrix3<T>,
    /// A_i = J_i⁻¹ W_iᵀ.
    pub a: Matrix3<T>,
    /// Ȧ_i Ẋ, the velocity-product part of q̈_i.
    pub adot_xd: Vector3<T>,
    /// Arm inertia H_i(q_i).
    pub h: Matrix3<T>,
    /// Arm Coriolis/centrifugal torque C_i(q_i, q̇_i) q̇_i (N m; the matrix itself is
    /// [`ArmParams::coriolis_matrix_theta`], formed only where a product with another vector is needed).
    pub c_qd: Vector3<T>,
    /// Arm gravity G_i(q_i).
    pub g: Vector3<T>,
    /// Grasp offset r_i = p_e − p_o in world axes (m).
    pub r: Vector2<T>,
    /// Trigonometry of q_i, for evaluating H, C, G with other parameters.
    pub trig: ArmTrig<T>,
    /// (sin, cos) of the absolute link angles, for J̇ at other velocities.
    pub link_trig: [(T, T); 3],
    /// Piston positions x_j (m) of the robot's actuators (filled by `Plant::robot_terms`).
    pub xp: Vector3<T>,
    /// Piston lever arms J̄_j = dx_j/dq_j (m/rad) (filled by `Plant::robot_terms`).
    pub jbar: Vector3<T>,
}

impl<T: RealField + Copy> RobotTerms<T> {
    /// All-zero terms (placeholder in fixed-capacity arrays). Always inlined: the zeros are then seen
    /// as such and an array of terms is cleared at once, instead of built once and copied per entry.
    #[inline(always)]
    pub fn zeros() -> Self {
        RobotTerms {
            q: Vector3::zeros(),
            qd: Vector3::zeros(),
            j: Matrix3::zeros(),
            j_inv: Matrix3::zeros(),
            a: Matrix3::zeros(),
            adot_xd: Vector3::zeros(),
            h: Matrix3::zeros(),
            c_qd: Vector3::zeros(),
            g: Vector3::zeros(),
            r: Vector2::zeros(),
            trig: ArmTrig { c2: T::zero(), s2: T::zero(), c3: T::zero(), s3: T::zero(), c23: T::zero(), s23: T::zero(), cabs: [T::zero(); 3] },
            link_trig: [(T::zero(), T::zero()); 3],
            xp: Vector3::zeros(),
            jbar: Vector3::zeros(),
        }
    }

    /// Ẇ_iᵀ as a matrix, for the object angular rate ψ̇.
    #[inline]
    pub fn w_t_dot(&self, psid: T) -> Matrix3<T> {
        let mut m = Matrix3::zeros();
        m[(0, 2)] = -psid * self.r[0];
        m[(1, 2)] = -psid * self.r[1];
        m
    }

    /// Ȧ_i(Ẋ) v without forming Ȧ_i, from q̇ = A Ẋ (`qd`), the object angular rate ψ̇ (`psid`) and
    /// A v (`av`), which the caller has: J⁻¹ (Ẇᵀ(ψ̇) v − J̇(q̇) A v), two matrix-vector products
    /// instead of [`RobotTerms::a_dot`]'s two matrix products (the test compares them).
    #[inline]
    pub fn a_dot_times(&self, arm: &Arm3R, qd: &Vector3<T>, psid: T, v: &Vector3<T>, av: &Vector3<T>) -> Vector3<T> {
        let wv = Vector3::new(-psid * self.r[0] * v[2], -psid * self.r[1] * v[2], T::zero());
        self.j_inv * (wv - arm.jacobian_dot_times_from_trig(&self.link_trig, qd, av))
    }

    /// Ȧ_i as a matrix, for object velocity Ẋ (any velocity: q̇ = A Ẋ is
    /// recomputed, so the terms may have been evaluated at another velocity).
    #[inline]
    pub fn a_dot(&self, arm: &Arm3R, xd: &Vector3<T>) -> Matrix3<T> {
        let qd = self.a * xd;
        let jdot = arm.jacobian_dot_from_trig(&self.link_trig, &qd);
        self.j_inv * (self.w_t_dot(xd[2]) - jdot * self.a)
    }
}

/// A rigid grasp (fixed in the object frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// Grasp point in the object frame (m).
    pub point: [f64; 2],
    /// Absolute end-effector angle when ψ_o = 0 (rad).
    pub angle: f64,
    /// (sin, cos) of `angle` (derived).
    pub angle_sc: (f64, f64),
}

impl Grasp {
    /// A grasp at `point` (object frame, m) with end-effector angle `angle` (rad) at ψ_o = 0.
    pub fn new(point: [f64; 2], angle: f64) -> Self {
        Grasp { point, angle, angle_sc: angle.sin_cos() }
    }

    /// End-effector pose, world offset r and (sin φ_e, cos φ_e) for object pose X, given
    /// (sin ψ_o, cos ψ_o) = `sc_x` of its angle (computed once for all the robots).
    #[inline]
    pub fn end_effector_sc<T: RealField + Copy>(&self, x: &Vector3<T>, sc_x: (T, T)) -> (Vector3<T>, Vector2<T>, (T, T)) {
        let (s, co) = sc_x;
        let (px, py) = (c::<T>(self.point[0]), c::<T>(self.point[1]));
        let r = Vector2::new(co * px - s * py, s * px + co * py);
        let (sa, ca) = (c::<T>(self.angle_sc.0), c::<T>(self.angle_sc.1));
        (Vector3::new(x[0] + r[0], x[1] + r[1], x[2] + c::<T>(self.angle)), r, (s * ca + co * sa, co * ca - s * sa))
    }

    /// End-effector pose (x, y, φ) and world offset r for object pose X.
    #[inline]
    pub fn end_effector<T: RealField + Copy>(&self, x: &Vector3<T>) -> (Vector3<T>, Vector2<T>) {
        let (s, co) = x[2].sin_cos();
        let (px, py) = (c::<T>(self.point[0]), c::<T>(self.point[1]));
        let r = Vector2::new(co * px - s * py, s * px + co * py);
        (Vector3::new(x[0] + r[0], x[1] + r[1], x[2] + c::<T>(self.angle)), r)
    }
}

/// Which of [`RobotTerms`] a caller needs: the kinematic terms (J, J⁻¹, A, q̇, r, the trigonometry,
/// the pistons) are always computed. What is not asked for is NaN, never a stale value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TermsNeed {
    /// The joint angles q (an acos and two atan2 an arm; only a measurement reads them).
    pub angles: bool,
    /// The arm's nominal dynamics H, C q̇, G and the velocity product Ȧ Ẋ (the plant's right-hand
    /// side; a controller's mechanism forms its own from its estimates).
    pub dynamics: bool,
}

impl TermsNeed {
    /// Every term.
    pub const ALL: TermsNeed = TermsNeed { angles: true, dynamics: true };
    /// What a plant derivative needs: all but the joint angles.
    pub const RATES: TermsNeed = TermsNeed { angles: false, dynamics: true };
    /// Kinematics alone (a controller's mechanism).
    pub const KINEMATICS: TermsNeed = TermsNeed { angles: false, dynamics: false };
}

/// Compute robot i's terms at object state (X, Ẋ).
#[inline]
pub fn robot_terms<T: RealField + Copy>(
    arm: &Arm3R,
    dynamics: &ArmParams,
    grasp: &Grasp,
    x: &Vector3<T>,
    xd: &Vector3<T>,
    robot: usize,
) -> Result<RobotTerms<T>> {
    let mut t = RobotTerms::zeros();
    robot_terms_into(arm, dynamics, grasp, x, x[2].sin_cos(), xd, robot, TermsNeed::ALL, &mut t)?;
    Ok(t)
}

/// [`robot_terms`] written into `out` in place (the terms are 90 numbers: returning them by value
/// through a `Result` cost a copy per robot on the per-step path). `xp` and `jbar` are left as they were.
/// `need` says which terms beyond the kinematics to compute ([`TermsNeed`]; the others are NaN).
/// `sc_x` is (sin ψ_o, cos ψ_o) of the object angle x[2], shared by the robots.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn robot_terms_into<T: RealField + Copy>(
    arm: &Arm3R,
    dynamics: &ArmParams,
    grasp: &Grasp,
    x: &Vector3<T>,
    sc_x: (T, T),
    xd: &Vector3<T>,
    robot: usize,
    need: TermsNeed,
    out: &mut RobotTerms<T>,
) -> Result<()> {
    let (pose, r, sc_phi) = grasp.end_effector_sc(x, sc_x);
    let (q, trig) = if need.angles {
        arm.ik_with_trig_sc(&pose, sc_phi, robot)?
    } else {
        (Vector3::repeat(c::<T>(f64::NAN)), arm.ik_trig_sc(&pose, sc_phi, robot)?)
    };
    let j = arm.jacobian_from_trig(&trig);
    let j_inv = j.try_inverse().ok_or_else(|| Error::Unreachable {
        robot,
        message: "the arm Jacobian is singular at this pose".into(),
    })?;
    let a = times_w_transpose(&j_inv, &r); // J⁻¹ Wᵀ
    let qd = a * xd;
    // relative-angle trigonometry from the absolute one (q2 = θ2 − θ1, q3 = θ3 − θ2)
    let diff = |a: (T, T), b: (T, T)| (a.0 * b.1 - a.1 * b.0, a.1 * b.1 + a.0 * b.0);
    let (s2, c2) = diff(trig[1], trig[0]);
    let (s3, c3) = diff(trig[2], trig[1]);
    let (s23, c23) = diff(trig[2], trig[0]);
    let atrig = ArmTrig { c2, s2, c3, s3, c23, s23, cabs: [trig[0].1, trig[1].1, trig[2].1] };
    if need.dynamics {
        // Ẇᵀ Ẋ = −ψ̇² (r_x, r_y, 0)
        let w2 = xd[2] * xd[2];
        let wdot_xd = Vector3::new(-w2 * r[0], -w2 * r[1], T::zero());
        out.adot_xd = j_inv * (wdot_xd - arm.jacobian_dot_qd_from_trig(&trig, &qd));
        let th = dynamics.theta().map(c::<T>);
        out.h = dynamics.inertia_matrix_theta(&th, &atrig);
        out.c_qd = dynamics.coriolis_vector_theta(&th, &atrig, &qd);
        out.g = dynamics.gravity_theta(&th, &atrig);
    } else {
        let nan = c::<T>(f64::NAN);
        out.adot_xd = Vector3::repeat(nan);
        out.h = Matrix3::repeat(nan);
        out.c_qd = Vector3::repeat(nan);
        out.g = Vector3::repeat(nan);
    }
    out.q = q;
    out.qd = qd;
    out.j = j;
    out.j_inv = j_inv;
    out.a = a;
    out.r = r;
    out.trig = atrig;
    out.link_trig = trig;
    Ok(())
}

/// Reduced dynamics terms at (X, Ẋ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainTerms<T: RealField + Copy> {
    /// M(X).
    pub m: Matrix3<T>,
    /// D(X, Ẋ) Ẋ.
    pub d_xd: Vector3<T>,
    /// G(X).
    pub g: Vector3<T>,
}

impl<T: RealField + Copy> ChainTerms<T> {
    /// The object's own terms, M = M_o, D Ẋ = 0, G = G_o: the start of the sum over robots.
    #[inline]
    pub fn object(m_o: Matrix3<T>, g_o: Vector3<T>) -> Self {
        ChainTerms { m: m_o, d_xd: Vector3::zeros(), g: g_o }
    }

    /// Add one robot's share (2.45)–(2.46): M += Aᵀ H A, D Ẋ += Aᵀ (C q̇ + H Ȧ Ẋ), G += Aᵀ G_i.
    #[inline]
    pub fn add(&mut self, t: &RobotTerms<T>) {
        add_mass(&mut self.m, t);
        let at = t.a.transpose();
        self.d_xd += at * (t.c_qd + t.h * t.adot_xd);
        self.g += at * t.g;
    }
}

/// M += Aᵀ H A (2.45), one robot's share: H A, then the six entries of the symmetric product, each
/// written to both of its places (M stays exactly symmetric; the full product costs half again).
#[inline]
fn add_mass<T: RealField + Copy>(m: &mut Matrix3<T>, t: &RobotTerms<T>) {
    let ha = t.h * t.a;
    for i in 0..3 {
        for j in i..3 {
            let v = t.a[(0, i)] * ha[(0, j)] + t.a[(1, i)] * ha[(1, j)] + t.a[(2, i)] * ha[(2, j)];
            m[(i, j)] += v;
            if i != j {
                m[(j, i)] += v;
            }
        }
    }
}

/// M(X) and the generalized force of (2.39) without the environment's,
/// f = F_ext − G_o + Σ_i A_iᵀ (τ_i − C_i q̇_i − H_i Ȧ_i Ẋ − G_i): what Ẍ = M⁻¹ (f + F_env) needs.
/// The same sum as [`ChainTerms`] with Aᵀ τ, but one product with A_iᵀ a robot instead of three
/// (the plant's right-hand side; the controllers and tests use [`ChainTerms`]'s separate terms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainForce<T: RealField + Copy> {
    /// M(X).
    pub m: Matrix3<T>,
    /// The generalized force f (N, N, N m).
    pub f: Vector3<T>,
}

impl<T: RealField + Copy> ChainForce<T> {
    /// The object's own terms and the external wrench `f_ext`: M = M_o, f = F_ext − G_o.
    #[inline]
    pub fn object(m_o: Matrix3<T>, g_o: Vector3<T>, f_ext: &Vector3<T>) -> Self {
        ChainForce { m: m_o, f: f_ext - g_o }
    }

    /// Add robot terms `t` with joint torques `tau`: M += Aᵀ H A, f += Aᵀ (τ − C q̇ − H Ȧ Ẋ − G).
    #[inline]
    pub fn add(&mut self, t: &RobotTerms<T>, tau: &Vector3<T>) {
        add_mass(&mut self.m, t);
        self.f += t.a.tr_mul(&(tau - t.c_qd - t.h * t.adot_xd - t.g));
    }
}

/// Assemble M, D Ẋ and G from the robots' terms and the object's M_o, G_o.
#[inline]
pub fn assemble<T: RealField + Copy>(terms: &[RobotTerms<T>], m_o: Matrix3<T>, g_o: Vector3<T>) -> ChainTerms<T> {
    let mut chain = ChainTerms::object(m_o, g_o);
    for t in terms {
        chain.add(t);
    }
    chain
}

/// D(X, Ẋ) as a matrix (controllers need D̂(X, Ẋ_r), SPEC §3.4).
#[inline]
pub fn d_matrix<T: RealField + Copy>(arms: &[(&Arm3R, &ArmParams)], terms: &[RobotTerms<T>], xd: &Vector3<T>) -> Matrix3<T> {
    let mut d = Matrix3::zeros();
    for ((arm, dynamics), t) in arms.iter().zip(terms) {
        let c = dynamics.coriolis_matrix_theta(&dynamics.theta().map(c::<T>), &t.trig, &t.qd);
        d += t.a.transpose() * (c * t.a + t.h * t.a_dot(arm, xd));
    }
    d
}
