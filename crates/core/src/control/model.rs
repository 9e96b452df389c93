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
use crate::error::{Error, Result};
use crate::model::arm::N_THETA_ARM;
use crate::model::closed_chain::RobotTerms;
use crate::model::hydraulics::{Actuator, Hydraulics};
use crate::control::regulating::InternalBasis;
use crate::control::traits::Measurement;
use crate::model::Plant;
use crate::control::mechanism::Mechanism;
use crate::control::friction_comp::{ja, ja_t};
use crate::model::friction::{Friction, LuGre};
use crate::{MAX_CYL, MAX_ROBOTS};

/// Largest θ: 8 per robot plus the object's (m_o, I_o).
pub const MAX_THETA: usize = N_THETA_ARM * MAX_ROBOTS + 2;
/// Largest internal-force command (full basis, 3(n − 1)).
pub const MAX_INT: usize = 3 * (MAX_ROBOTS - 1);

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
            let adot = t.a_dot(&r.arm, w);
            let qd_w = t.a * w;
            let b = t.a * a + adot * v;
            let h = r.dynamics.inertia_matrix_theta(&thi, &t.trig);
            let cm = r.dynamics.coriolis_matrix_theta(&thi, &t.trig, &qd_w);
            let gv = r.dynamics.gravity_theta(&thi, &t.trig);
            y += t.a.transpose() * (h * b + cm * (t.a * v) + gv);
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
            let adot = t.a_dot(&r.arm, w);
            let qd_w = t.a * w;
            let b = t.a * a + adot * v;
            let av = t.a * v;
            let at = t.a.transpose();
            let cols = r.dynamics.theta_columns(&t.trig, &qd_w, &b, &av);
            for (k, y) in cols.iter().enumerate() {
                let col = at * y;
                let j = N_THETA_ARM * i + k;
                out[3 * j..3 * j + 3].copy_from_slice(col.as_slice());
            }
        }
        let j = N_THETA_ARM * n;
        out[3 * j..3 * j + 3].copy_from_slice(&[a[0], a[1] + g, T::zero()]);
        out[3 * j + 3..3 * j + 6].copy_from_slice(&[T::zero(), T::zero(), a[2]]);
    }

    /// Measured internal-force coordinates from the contact wrenches (thesis V or full basis).
    pub fn internal_coordinates<T: RealField + Copy>(&self, pose: &Vector3<T>, f_c: &[Vector3<T>], full: bool) -> Result<Vec<T>> {
        let n = self.n();
        let terms = self.terms(pose, &Vector3::zeros())?;
        let r: Vec<_> = (0..n).map(|i| terms[i].r).collect();
        let alpha: Vec<f64> = self.plant.robots.iter().map(|r| r.alpha).collect();
        Ok(if full {
            crate::model::grasp::internal_wrenches_full(&r, &alpha, &f_c[..n]).iter().flat_map(|v| v.iter().copied()).collect()
        } else {
            let b: Vec<f64> = self.plant.robots.iter().map(|r| r.b).collect();
            crate::model::grasp::internal_force(&r, &alpha, &b, &f_c[..n]).as_slice().to_vec()
        })
    }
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
    let mut cmd = [T::zero(); MAX_INT];
    for (k, v) in f_int_d.iter().enumerate() {
        cmd[k] = c::<T>(*v);
    }
    if k_int > 0.0 {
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
        let mut meas = [T::zero(); MAX_INT];
        planar_internal_measured(model, basis, &f_c, terms, &mut meas);
        for (k, cm) in cmd.iter_mut().enumerate().take(f_int_d.len()) {
            *cm += c::<T>(k_int) * (c::<T>(f_int_d[k]) - meas[k]);
        }
    }
    Ok(cmd)
}

/// Measured internal-force coordinates of the planar chain from contact wrenches `f_c` (thesis V or full basis).
fn planar_internal_measured<T: RealField + Copy>(model: &ControllerModel, basis: InternalBasis, f_c: &[Vector3<T>; MAX_ROBOTS], terms: &[RobotTerms<T>], meas: &mut [T]) {
    let n = model.n();
    let r: [nalgebra::Vector2<T>; MAX_ROBOTS] = std::array::from_fn(|i| if i < n { terms[i].r } else { nalgebra::Vector2::zeros() });
    let alpha: [f64; MAX_ROBOTS] = std::array::from_fn(|i| if i < n { model.plant.robots[i].alpha } else { 0.0 });
    if basis == InternalBasis::Full {
        for (k, w) in crate::model::grasp::internal_wrenches_full(&r[..n], &alpha[..n], &f_c[..n]).iter().enumerate() {
            meas[3 * k..3 * k + 3].copy_from_slice(w.as_slice());
        }
    } else {
        let b: [f64; MAX_ROBOTS] = std::array::from_fn(|i| if i < n { model.plant.robots[i].b } else { 0.0 });
        meas[..3].copy_from_slice(crate::model::grasp::internal_force(&r[..n], &alpha[..n], &b[..n], &f_c[..n]).as_slice());
    }
}

/// The internal-force command F_int^d + K_int(F_int^d − F_int) for any
/// mechanism (the DSC path); `terms` are at the measured pose.
pub fn internal_command_m<M: Mechanism, T: RealField + Copy>(model: &M, basis: InternalBasis, k_int: f64, f_int_d: &[f64], m: &Measurement<T>, terms: &M::Terms<T>) -> Result<[T; MAX_INT]> {
    let mut cmd = [T::zero(); MAX_INT];
    for (k, v) in f_int_d.iter().enumerate() {
        cmd[k] = c::<T>(*v);
    }
    if k_int > 0.0 {
        let mut meas = [T::zero(); MAX_INT];
        model.internal_measured(basis, m, terms, &mut meas)?;
        for (k, cm) in cmd.iter_mut().enumerate().take(f_int_d.len()) {
            *cm += c::<T>(k_int) * (c::<T>(f_int_d[k]) - meas[k]);
        }
    }
    Ok(cmd)
}

/// The internal-force command of robot i as a wrench at its grasp (world
/// axes): V_i·cmd for the thesis's basis, (W_i)⁻¹(cmd_{i−1} − cmd_i) for the
/// full basis of consecutive-grasp wrenches (`grasp::internal_wrenches_full`).
#[inline]
pub fn internal_wrench<T: RealField + Copy>(full: bool, b: f64, r: &nalgebra::Vector2<T>, cmd: &[T], i: usize, n: usize) -> Vector3<T> {
    if !full {
        return crate::model::grasp::v_block(c::<T>(b), r) * Vector3::new(cmd[0], cmd[1], cmd[2]);
    }
    let y = |k: isize| -> Vector3<T> {
        if k < 0 || k as usize >= n - 1 {
            Vector3::zeros()
        } else {
            let k = k as usize;
            Vector3::new(cmd[3 * k], cmd[3 * k + 1], cmd[3 * k + 2])
        }
    };
    crate::model::grasp::w_inverse_block(r) * (y(i as isize - 1) - y(i as isize))
}

/// The desired internal force F_int^d for a basis (thesis: 3 values, full:
/// 3(n − 1)); empty means zero. Errors name `controller.f_int_d`.
pub fn internal_target(full: bool, f_int_d: &[f64], n: usize) -> Result<Vec<f64>> {
    internal_target_n(if full { 3 * (n - 1) } else { 3 }, f_int_d)
}

/// [`internal_target`] for `n_int` internal-force components.
pub fn internal_target_n(n_int: usize, f_int_d: &[f64]) -> Result<Vec<f64>> {
    let v = if f_int_d.is_empty() { vec![0.0; n_int] } else { f_int_d.to_vec() };
    if v.len() != n_int {
        return Err(Error::config("controller.f_int_d", format!("needs {n_int} values for this internal-force basis")));
    }
    all_finite("controller.f_int_d", &v)?;
    Ok(v)
}

fn all_finite(field: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(k) => Err(Error::config(format!("{field}[{k}]"), format!("must be finite, got {}", v[k]))),
        None => Ok(()),
    }
}

/// Validate a positive gain vector, naming the field.
pub fn positive_gains(field: &str, v: &[f64]) -> Result<()> {
    for (k, g) in v.iter().enumerate() {
        if !(g.is_finite() && *g > 0.0) {
            return Err(Error::config(format!("{field}[{k}]"), format!("must be positive and finite, got {g}")));
        }
    }
    Ok(())
}

/// Validate a non-negative gain vector, naming the field.
pub fn nonneg_gains(field: &str, v: &[f64]) -> Result<()> {
    for (k, g) in v.iter().enumerate() {
        if !(g.is_finite() && *g >= 0.0) {
            return Err(Error::config(format!("{field}[{k}]"), format!("must be non-negative and finite, got {g}")));
        }
    }
    Ok(())
}

/// Expand a gain given as one value or as a full list to length `n`.
pub fn expand(field: &str, v: &[f64], n: usize) -> Result<Vec<f64>> {
    match v.len() {
        1 => Ok(vec![v[0]; n]),
        len if len == n => Ok(v.to_vec()),
        len => Err(Error::config(field, format!("needs 1 or {n} values, got {len}"))),
    }
}

/// Fixed-capacity copy of cylinder data.
pub fn cyl_array(v: &[f64]) -> [f64; MAX_CYL] {
    let mut a = [0.0; MAX_CYL];
    a[..v.len()].copy_from_slice(v);
    a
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
    fn terms<T: RealField + Copy>(&self, x: &Vector3<T>, w: &Vector3<T>) -> Result<PlanarTerms<T>> {
        let robots = self.plant.robot_terms(x, w)?;
        let mut jbar = [T::zero(); MAX_CYL];
        for i in 0..self.n() {
            for j in 0..3 {
                jbar[3 * i + j] = robots[i].jbar[j];
            }
        }
        Ok(PlanarTerms { robots, jbar })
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
    fn distribute<T: RealField + Copy>(&self, basis: InternalBasis, t: &PlanarTerms<T>, tau: &Vector3<T>, cmd: &[T]) -> [T; MAX_CYL] {
        crate::control::dsc::distribute(self, basis, &t.robots[..self.n()], &t.jbar, tau, cmd)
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
