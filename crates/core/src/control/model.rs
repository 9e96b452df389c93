//! What a controller knows about the plant: geometry and kinematics (link
//! lengths, bases, grasps, actuator mounts, piston areas, dead volumes,
//! supply) but not the true inertial, friction or hydraulic parameters —
//! those enter only through estimates (θ̂, φ̂, ĝ_o, Ĝ_E) or, for the
//! full-knowledge controller 3.1, through nominal values it is given.
//!
//! Linear parameterizations (SPEC §4):
//! - M(X)a + D(X, w)v + G(X) = Θ(X, w, v, a) θ with
//!   θ = (θ_robot 1, …, θ_robot n, m_o, I_o), θ_robot = (I1+m1a1², I2+m2a2²,
//!   I3+m3a3², m2, m3, m1a1, m2a2, m3a3) — (2.44), (4.13)–(4.14).
//! - per cylinder Ḟ = Φ(q, q̇, U) φ with φ = (β K K_sp, β) — (2.50):
//!   Ḟ = βKK_sp (A_I Q_I/V_I + A_O Q_O/V_O) U − β (A_I²/V_I + A_O²/V_O) ẋ.
//!
//! Both are obtained from the model by linearity (the dynamics are written in
//! θ, the hydraulics in φ) and checked against the plant in the tests.

use nalgebra::{Matrix3, RealField, Vector3};

use crate::c;
use crate::config::PlantConfig;
use crate::control::internal::{internal_command_from, internal_wrench, InternalBasis, MAX_INT};
use crate::control::mechanism::Mechanism;
use crate::error::{Error, Result};
use crate::model::arm::N_THETA_ARM;
use crate::model::closed_chain::{RobotTerms, TermsNeed};
use crate::model::friction::{Friction, LuGre};
use crate::model::grasp;
use crate::model::hydraulics::{Actuator, Hydraulics};
use crate::model::plant::Robot;
use crate::model::Plant;
use crate::signal::Measurement;
use crate::{MAX_CYL, MAX_ROBOTS};

pub use crate::control::mechanism::MAX_THETA;

/// The controller's model of the plant.
#[derive(Debug, Clone)]
pub struct ControllerModel {
    /// A plant built from the nominal configuration: its kinematics, grasps,
    /// mounts and valve law are what the controller uses. Its inertial and
    /// hydraulic parameters are used only where a controller is told to
    /// (full knowledge) and to produce true values for tests.
    pub plant: Plant,
}

impl ControllerModel {
    /// Model from a nominal configuration.
    pub fn new(cfg: &PlantConfig) -> Result<Self> {
        Ok(ControllerModel { plant: Plant::new(cfg)? })
    }

    /// Number of robots.
    pub fn n(&self) -> usize {
        self.plant.n_robots()
    }

    /// Number of cylinders.
    pub fn nc(&self) -> usize {
        self.plant.n_cyl()
    }

    /// Length of θ.
    pub fn n_theta(&self) -> usize {
        N_THETA_ARM * self.n() + 2
    }

    /// θ of the nominal configuration (the true θ when the nominal is the plant).
    pub fn theta_nominal(&self) -> Vec<f64> {
        let mut th: Vec<f64> = self.plant.robots.iter().flat_map(|r| r.dynamics.theta()).collect();
        th.push(self.plant.object.mass);
        th.push(self.plant.object.inertia);
        th
    }

    /// φ = (βKK_sp, β) per cylinder of the nominal configuration (length 2 n_c).
    pub fn phi_nominal(&self) -> Vec<f64> {
        self.plant.robots.iter().flat_map(|r| r.actuators.iter().flat_map(|a| [a.beta * a.k_valve * a.k_sp, a.beta])).collect()
    }

    /// Kinematic (and nominal dynamic) terms of every robot at (X, w).
    #[inline]
    pub fn terms<T: RealField + Copy>(&self, x: &Vector3<T>, w: &Vector3<T>) -> Result<[RobotTerms<T>; MAX_ROBOTS]> {
        self.plant.robot_terms(x, w)
    }

    /// Y = M(θ) a + D(θ; X, w) v + G(θ) with `terms` computed at (X, w).
    #[inline]
    pub fn dynamics_theta<T: RealField + Copy>(&self, terms: &[RobotTerms<T>], th: &[T], w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>) -> Vector3<T> {
        let g = c::<T>(self.plant.object.g);
        let n = self.n();
        let (mo, io) = (th[N_THETA_ARM * n], th[N_THETA_ARM * n + 1]);
        let mut y = Vector3::new(mo * a[0], mo * (a[1] + g), io * a[2]);
        for (i, r) in self.plant.robots.iter().enumerate() {
            let t = &terms[i];
            let thi: [T; N_THETA_ARM] = std::array::from_fn(|k| th[N_THETA_ARM * i + k]);
            let qd_w = t.a * w;
            let av = t.a * v;
            let b = t.a * a + t.a_dot_times(&r.arm, &qd_w, w[2], v, &av);
            let h = r.dynamics.inertia_matrix_theta(&thi, &t.trig);
            let cm = r.dynamics.coriolis_matrix_theta(&thi, &t.trig, &qd_w);
            let gv = r.dynamics.gravity_theta(&thi, &t.trig);
            y += t.a.transpose() * (h * b + cm * av + gv);
        }
        y
    }

    /// M(θ) at the terms' pose.
    #[inline]
    pub fn mass_matrix_theta<T: RealField + Copy>(&self, terms: &[RobotTerms<T>], th: &[T]) -> Matrix3<T> {
        let n = self.n();
        let (mo, io) = (th[N_THETA_ARM * n], th[N_THETA_ARM * n + 1]);
        let mut m = Matrix3::from_diagonal(&Vector3::new(mo, mo, io));
        for (i, r) in self.plant.robots.iter().enumerate() {
            let t = &terms[i];
            let thi: [T; N_THETA_ARM] = std::array::from_fn(|k| th[N_THETA_ARM * i + k]);
            m += t.a.transpose() * r.dynamics.inertia_matrix_theta(&thi, &t.trig) * t.a;
        }
        m
    }

    /// Regressor Θ(X, w, v, a) (3 × n_θ, column-major into `out`): column k is
    /// `dynamics_theta` with θ = e_k. `out` must hold 3 n_θ entries.
    pub fn regressor<T: RealField + Copy>(&self, terms: &[RobotTerms<T>], w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, out: &mut [T]) {
        let n = self.n();
        let g = c::<T>(self.plant.object.g);
        for (i, r) in self.plant.robots.iter().enumerate() {
            let t = &terms[i];
            let at = t.a.transpose();
            let cols = joint_theta_columns(r, t, w, v, a);
            for (k, y) in cols.iter().enumerate() {
                let col = at * y;
                let j = N_THETA_ARM * i + k;
                out[3 * j..3 * j + 3].copy_from_slice(col.as_slice());
            }
        }
        let j = N_THETA_ARM * n;
        let [m_col, i_col] = object_columns(a, g);
        out[3 * j..3 * j + 3].copy_from_slice(m_col.as_slice());
        out[3 * j + 3..3 * j + 6].copy_from_slice(i_col.as_slice());
    }

    /// Θ θ and Θᵀ s (into `out`) of [`ControllerModel::regressor`] without forming Θ: robot i's
    /// columns are A_iᵀ y_k with y_k its joint-space θ-columns, so Σ_k θ_k A_iᵀ y_k = A_iᵀ Σ_k θ_k y_k
    /// and (A_iᵀ y_k)·s = y_k·(A_i s): two 3 × 3 products a robot instead of eight.
    #[allow(clippy::too_many_arguments)]
    pub fn regressor_products<T: RealField + Copy>(&self, terms: &[RobotTerms<T>], w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, th: &[T], s: &Vector3<T>, out: &mut [T]) -> Vector3<T> {
        let n = self.n();
        let g = c::<T>(self.plant.object.g);
        let mut theta = Vector3::zeros();
        for (i, r) in self.plant.robots.iter().enumerate() {
            let t = &terms[i];
            let cols = joint_theta_columns(r, t, w, v, a);
            let a_s = t.a * s;
            let mut sum = Vector3::zeros();
            for (k, y) in cols.iter().enumerate() {
                let j = N_THETA_ARM * i + k;
                sum += y * th[j];
                out[j] = y.dot(&a_s);
            }
            theta += t.a.transpose() * sum;
        }
        let j = N_THETA_ARM * n;
        let [m_col, i_col] = object_columns(a, g);
        theta += m_col * th[j] + i_col * th[j + 1];
        out[j] = m_col.dot(s);
        out[j + 1] = i_col.dot(s);
        theta
    }

    /// Measured internal-force coordinates from the contact wrenches (thesis V or full basis).
    pub fn internal_coordinates<T: RealField + Copy>(&self, pose: &Vector3<T>, f_c: &[Vector3<T>], full: bool) -> Result<Vec<T>> {
        let n = self.n();
        let terms = self.terms(pose, &Vector3::zeros())?;
        let r: Vec<_> = (0..n).map(|i| terms[i].r).collect();
        let alpha: Vec<f64> = self.plant.robots.iter().map(|r| r.alpha).collect();
        Ok(if full {
            grasp::internal_wrenches_full(&r, &alpha, &f_c[..n]).iter().flat_map(|v| v.iter().copied()).collect()
        } else {
            let b: Vec<f64> = self.plant.robots.iter().map(|r| r.b).collect();
            grasp::internal_force(&r, &alpha, &b, &f_c[..n]).as_slice().to_vec()
        })
    }
}

/// Robot `r`'s eight θ-columns in joint space, y_k = H_k b + C_k(q̇) c + G_k with q̇ = A w,
/// b = A a + Ȧ v, c = A v ([`crate::model::arm::ArmParams::theta_columns`]); its columns of Θ are
/// A_iᵀ y_k.
#[inline]
fn joint_theta_columns<T: RealField + Copy>(r: &Robot, t: &RobotTerms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>) -> [Vector3<T>; N_THETA_ARM] {
    let qd_w = t.a * w;
    let av = t.a * v;
    let b = t.a * a + t.a_dot_times(&r.arm, &qd_w, w[2], v, &av);
    r.dynamics.theta_columns(&t.trig, &qd_w, &b, &av)
}

/// The object's two columns of Θ: m_o (a_x, a_y + g, 0) and I_o (0, 0, a_ψ).
#[inline]
fn object_columns<T: RealField + Copy>(a: &Vector3<T>, g: T) -> [Vector3<T>; 2] {
    [Vector3::new(a[0], a[1] + g, T::zero()), Vector3::new(T::zero(), T::zero(), a[2])]
}

/// The internal-force command F_int^d + K_int(F_int^d − F_int) into a fixed
/// array; `terms` (at the measured pose, if at hand) give the grasp offsets.
pub fn internal_command<T: RealField + Copy>(
    model: &ControllerModel,
    basis: InternalBasis,
    k_int: f64,
    f_int_d: &[f64],
    m: &Measurement<T>,
    terms: Option<&[RobotTerms<T>]>,
) -> Result<[T; MAX_INT]> {
    internal_command_from(k_int, f_int_d, |meas| {
        let f_c = m.f_c.ok_or_else(|| Error::config("controller.k_int", "internal-force feedback needs force sensing"))?;
        let n = model.n();
        let own;
        let terms = match terms {
            Some(t) => t,
            None => {
                own = model.terms(&m.pose, &Vector3::zeros())?;
                &own[..n]
            }
        };
        planar_internal_measured(model, basis, &f_c, terms, meas);
        Ok(())
    })
}

/// Measured internal-force coordinates of the planar chain from contact wrenches `f_c` (thesis V or full basis).
fn planar_internal_measured<T: RealField + Copy>(model: &ControllerModel, basis: InternalBasis, f_c: &[Vector3<T>; MAX_ROBOTS], terms: &[RobotTerms<T>], meas: &mut [T]) {
    let n = model.n();
    let r: [nalgebra::Vector2<T>; MAX_ROBOTS] = std::array::from_fn(|i| if i < n { terms[i].r } else { nalgebra::Vector2::zeros() });
    let alpha: [f64; MAX_ROBOTS] = std::array::from_fn(|i| if i < n { model.plant.robots[i].alpha } else { 0.0 });
    if basis == InternalBasis::Full {
        for (k, w) in grasp::internal_wrenches_full(&r[..n], &alpha[..n], &f_c[..n]).iter().enumerate() {
            meas[3 * k..3 * k + 3].copy_from_slice(w.as_slice());
        }
    } else {
        let b: [f64; MAX_ROBOTS] = std::array::from_fn(|i| if i < n { model.plant.robots[i].b } else { 0.0 });
        meas[..3].copy_from_slice(grasp::internal_force(&r[..n], &alpha[..n], &b[..n], &f_c[..n]).as_slice());
    }
}

/// The piston lever arms J̄_k of every cylinder at the terms' pose.
#[inline]
pub fn lever_arms<T: RealField + Copy>(model: &ControllerModel, terms: &[RobotTerms<T>]) -> [T; MAX_CYL] {
    let mut jbar = [T::zero(); MAX_CYL];
    for i in 0..model.n() {
        for j in 0..3 {
            jbar[3 * i + j] = terms[i].jbar[j];
        }
    }
    jbar
}

/// J_aᵀ v: the piston speeds for object velocity v.
#[inline]
pub fn ja_t<T: RealField + Copy>(terms: &[RobotTerms<T>], jbar: &[T; MAX_CYL], v: &Vector3<T>) -> [T; MAX_CYL] {
    let mut out = [T::zero(); MAX_CYL];
    for (i, t) in terms.iter().enumerate() {
        let qv = t.a * v;
        for j in 0..3 {
            out[3 * i + j] = jbar[3 * i + j] * qv[j];
        }
    }
    out
}

/// J_a y: the object-space generalized force of cylinder forces y.
#[inline]
pub fn ja<T: RealField + Copy>(terms: &[RobotTerms<T>], jbar: &[T; MAX_CYL], y: &[T]) -> Vector3<T> {
    let mut out = Vector3::zeros();
    for (i, t) in terms.iter().enumerate() {
        let yi = Vector3::new(jbar[3 * i] * y[3 * i], jbar[3 * i + 1] * y[3 * i + 1], jbar[3 * i + 2] * y[3 * i + 2]);
        out += t.a.transpose() * yi;
    }
    out
}

/// J̄⁻¹Jᵀ(W†τ + V cmd) per cylinder: the actuator forces that produce the
/// object wrench τ shared by α and the internal command (F^d without F̂_fc).
pub fn distribute<T: RealField + Copy>(model: &ControllerModel, basis: InternalBasis, terms: &[RobotTerms<T>], jbar: &[T; MAX_CYL], tau: &Vector3<T>, cmd: &[T]) -> [T; MAX_CYL] {
    let n = model.n();
    let mut f = [T::zero(); MAX_CYL];
    for (i, rob) in model.plant.robots.iter().enumerate() {
        let t = &terms[i];
        let wd = grasp::w_dagger_block(c::<T>(rob.alpha), &t.r);
        let internal = internal_wrench(basis == InternalBasis::Full, rob.b, &t.r, cmd, i, n);
        let ti = t.j.transpose() * (wd * tau + internal);
        for j in 0..3 {
            f[3 * i + j] = ti[j] / jbar[3 * i + j];
        }
    }
    f
}

/// The planar chain's kinematic terms at one (pose, velocity): every robot's
/// terms and the piston lever arms J̄.
#[derive(Debug, Clone, Copy)]
pub struct PlanarTerms<T: RealField + Copy> {
    /// Terms of each robot.
    pub robots: [RobotTerms<T>; MAX_ROBOTS],
    /// J̄ per cylinder.
    pub jbar: [T; MAX_CYL],
}

impl Mechanism for ControllerModel {
    type Terms<T: RealField + Copy> = PlanarTerms<T>;

    fn n(&self) -> usize {
        self.plant.n_robots()
    }
    fn nc(&self) -> usize {
        self.plant.n_cyl()
    }
    fn dof(&self) -> usize {
        3
    }
    fn n_theta_robot(&self) -> usize {
        N_THETA_ARM
    }
    fn n_theta_object(&self) -> usize {
        2
    }
    fn theta_nominal(&self) -> Vec<f64> {
        ControllerModel::theta_nominal(self)
    }
    fn phi_nominal(&self) -> Vec<f64> {
        ControllerModel::phi_nominal(self)
    }
    fn lugre(&self) -> Option<LuGre> {
        match self.plant.friction {
            Friction::LuGre(p) => Some(p),
            _ => None,
        }
    }
    fn hydraulics(&self) -> &Hydraulics {
        &self.plant.hydraulics
    }
    #[inline]
    fn actuator(&self, k: usize) -> &Actuator {
        &self.plant.robots[k / 3].actuators[k % 3]
    }
    fn piston_positions(&self, pose: &Vector3<f64>) -> Result<[f64; MAX_CYL]> {
        self.plant.piston_positions_t(pose)
    }
    #[inline]
    fn terms_into<T: RealField + Copy>(&self, x: &Vector3<T>, w: &Vector3<T>, t: &mut PlanarTerms<T>) -> Result<()> {
        // kinematics alone: no method of the mechanism reads the joint angles or the nominal H, C q̇,
        // G, Ȧ Ẋ (they are NaN here: the laws form their own from θ̂; the joint-space laws use
        // `ControllerModel::terms`)
        self.plant.robot_terms_into(x, w, TermsNeed::KINEMATICS, &mut t.robots)?;
        for i in 0..self.n() {
            for j in 0..3 {
                t.jbar[3 * i + j] = t.robots[i].jbar[j];
            }
        }
        Ok(())
    }
    #[inline(always)]
    fn blank_terms<T: RealField + Copy>(&self) -> PlanarTerms<T> {
        PlanarTerms { robots: [RobotTerms::zeros(); MAX_ROBOTS], jbar: [T::zero(); MAX_CYL] }
    }
    #[inline]
    fn ja_t<T: RealField + Copy>(&self, t: &PlanarTerms<T>, v: &Vector3<T>) -> [T; MAX_CYL] {
        ja_t(&t.robots[..self.n()], &t.jbar, v)
    }
    #[inline]
    fn ja<T: RealField + Copy>(&self, t: &PlanarTerms<T>, y: &[T]) -> Vector3<T> {
        ja(&t.robots[..self.n()], &t.jbar, y)
    }
    #[inline]
    fn ja_column<T: RealField + Copy>(&self, t: &PlanarTerms<T>, k: usize) -> Vector3<T> {
        t.robots[k / 3].a.row(k % 3).transpose() * t.jbar[k]
    }
    #[inline]
    fn dynamics_theta<T: RealField + Copy>(&self, t: &PlanarTerms<T>, th: &[T], w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>) -> Vector3<T> {
        ControllerModel::dynamics_theta(self, &t.robots[..self.n()], th, w, v, a)
    }
    #[inline]
    fn regressor<T: RealField + Copy>(&self, t: &PlanarTerms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, out: &mut [T]) {
        ControllerModel::regressor(self, &t.robots[..self.n()], w, v, a, out)
    }
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn regressor_products<T: RealField + Copy>(&self, t: &PlanarTerms<T>, w: &Vector3<T>, v: &Vector3<T>, a: &Vector3<T>, th: &[T], s: &Vector3<T>, out: &mut [T]) -> Vector3<T> {
        ControllerModel::regressor_products(self, &t.robots[..self.n()], w, v, a, th, s, out)
    }
    #[inline]
    fn distribute<T: RealField + Copy>(&self, basis: InternalBasis, t: &PlanarTerms<T>, tau: &Vector3<T>, cmd: &[T]) -> [T; MAX_CYL] {
        distribute(self, basis, &t.robots[..self.n()], &t.jbar, tau, cmd)
    }
    fn n_internal(&self, basis: InternalBasis) -> usize {
        if basis == InternalBasis::Full {
            3 * (self.n() - 1)
        } else {
            3
        }
    }
    fn internal_measured<T: RealField + Copy>(&self, basis: InternalBasis, m: &Measurement<T>, t: &PlanarTerms<T>, out: &mut [T]) -> Result<()> {
        let f_c = m.f_c.ok_or_else(|| Error::config("controller.k_int", "internal-force feedback needs force sensing"))?;
        planar_internal_measured(self, basis, &f_c, &t.robots[..self.n()], out);
        Ok(())
    }
}
