//! The assembled plant: n hydraulic 3R robots rigidly holding one object
//! (thesis (2.39) and (2.45)–(2.46), SPEC §3).
//!
//! [`Plant::derivative`] is the allocation-free hot path. Its generic twin
//! [`Plant::derivative_t`] runs the same code on dual numbers for exact
//! Jacobians and time derivatives.

use nalgebra::{Matrix3, RealField, Vector2, Vector3};

use crate::c;
use crate::config::{FrictionModel, PlantConfig};
use crate::error::{Error, Result};
use crate::signal::Outputs;
use crate::model::arm::ArmParams;
use crate::model::closed_chain::{assemble, d_matrix, robot_terms_into, Grasp, RobotTerms, TermsNeed};
use crate::model::contact::Ground;
use crate::model::friction::{Friction, LuGre};
use crate::model::grasp;
use crate::model::hydraulics::{Actuator, Hydraulics};
use crate::model::kinematics::Arm3R;
use crate::model::object::ObjectParams;
use crate::model::state::StateLayout;
use crate::{MAX_CYL, MAX_ROBOTS};

/// One robot of the plant (SI units, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Kinematics.
    pub arm: Arm3R,
    /// Inertial parameters.
    pub dynamics: ArmParams,
    /// Rigid grasp on the object.
    pub grasp: Grasp,
    /// Load share α^i.
    pub alpha: f64,
    /// Internal-force coefficient b^i.
    pub b: f64,
    /// The three cylinders, joint 1 first.
    pub actuators: [Actuator; 3],
}

/// Mechanical and friction quantities of one cylinder at a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderTerms<T> {
    /// Piston position x (m).
    pub x: T,
    /// J̄ = dx/dq (m/rad).
    pub jbar: T,
    /// Piston speed ẋ = J̄ q̇ (m/s).
    pub xd: T,
    /// Actuator force A_I P_I − A_O P_O (N).
    pub force: T,
    /// Friction force (N).
    pub f_fr: T,
    /// Bristle rate ż (m/s).
    pub zd: T,
}

/// The plant.
#[derive(Debug, Clone)]
pub struct Plant {
    /// Robots in order.
    pub robots: Vec<Robot>,
    /// Payload.
    pub object: ObjectParams,
    /// Shared hydraulics.
    pub hydraulics: Hydraulics,
    /// Friction model of every cylinder.
    pub friction: Friction,
    /// Ground support.
    pub ground: Ground,
    /// State layout.
    pub layout: StateLayout,
    /// The configuration this plant was built from.
    pub config: PlantConfig,
}

impl Plant {
    /// Build a plant from a validated configuration; checks the initial pose.
    pub fn new(cfg: &PlantConfig) -> Result<Self> {
        cfg.validate()?;
        let g = cfg.gravity;
        let robots = cfg
            .robots
            .iter()
            .map(|r| {
                let sign = if r.mirror { -1.0 } else { 1.0 };
                let range = r.joint_range_deg.map(|[lo, hi]| [lo.to_radians(), hi.to_radians()]);
                let arm = Arm3R {
                    base: r.base,
                    base_angle: r.base_angle_deg.to_radians(),
                    l: r.link_lengths,
                    sign,
                    elbow: r.elbow,
                    range,
                    base_sc: (0.0, 1.0),
                }
                .with_derived();
                let dynamics = ArmParams {
                    l: r.link_lengths,
                    m: r.link_masses,
                    inertia: r.link_inertias,
                    a: r.link_com,
                    base_angle: r.base_angle_deg.to_radians(),
                    base_y: r.base[1],
                    g,
                };
                let actuators = std::array::from_fn(|j| {
                    let a = &r.actuators[j];
                    let mut act = Actuator {
                        mount_a: a.mount_a,
                        mount_b: a.mount_b,
                        gamma_lo: a.gamma_lo_deg.to_radians(),
                        q_lo: range[j][0],
                        sign,
                        stroke: a.stroke,
                        area_in: a.area_in,
                        area_out: a.area_out,
                        dead_in: a.dead_volume_in,
                        dead_out: a.dead_volume_out,
                        k_valve: a.valve_gain,
                        k_sp: a.spool_gain,
                        beta: a.bulk_modulus,
                        len_lo: 0.0,
                        kappa_sc: (0.0, 1.0),
                    };
                    act = act.with_derived();
                    act
                });
                Robot {
                    arm,
                    dynamics,
                    grasp: Grasp::new(r.grasp_point, r.grasp_angle_deg.to_radians()),
                    alpha: r.alpha,
                    b: r.b,
                    actuators,
                }
            })
            .collect();
        let h = &cfg.hydraulics;
        let f = &cfg.friction;
        let friction = match f.model {
            FrictionModel::None => Friction::None,
            FrictionModel::Viscous => Friction::Viscous(f.k_damp),
            FrictionModel::Lugre => Friction::LuGre(LuGre {
                sigma0: f.sigma0,
                sigma1: f.sigma1,
                sigma2: f.sigma2,
                f_st: f.f_st,
                f_sl: f.f_sl,
                v_s: f.v_s,
            }),
        };
        let plant = Plant {
            robots,
            object: ObjectParams { mass: cfg.object.mass, inertia: cfg.object.inertia, g },
            hydraulics: Hydraulics {
                p_s: h.supply_pressure,
                p_e: h.return_pressure,
                u_max: h.u_max,
                dp_lam: cfg.dp_lam(),
                p_cav: h.p_cav,
                cav_band: h.cav_band,
                relief: h.relief,
                p_relief: cfg.p_relief(),
                relief_gain: h.relief_gain,
                valve_tau: h.valve_tau,
            },
            friction,
            ground: Ground { enabled: cfg.ground.enabled, y_g: cfg.ground.y_g, k_g: cfg.ground.k_g, c_g: cfg.ground.c_g },
            layout: StateLayout::new(cfg.robots.len(), h.valve_tau > 0.0),
            config: cfg.clone(),
        };
        // the initial pose must be reachable, inside the joint ranges and statically feasible
        plant.initial_state().map_err(|e| match e {
            Error::Unreachable { robot, message } => Error::config("initial.pose", format!("robot {robot}: {message}")),
            other => other,
        })?;
        Ok(plant)
    }

    /// Number of robots.
    pub fn n_robots(&self) -> usize {
        self.robots.len()
    }

    /// Number of cylinders.
    pub fn n_cyl(&self) -> usize {
        self.layout.n_cyl
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.layout.len()
    }

    /// Robot terms for all robots at (X, Ẋ), in a fixed-capacity array.
    #[inline]
    pub fn robot_terms<T: RealField + Copy>(&self, x: &Vector3<T>, xd: &Vector3<T>) -> Result<[RobotTerms<T>; MAX_ROBOTS]> {
        let mut terms = [RobotTerms::zeros(); MAX_ROBOTS];
        self.robot_terms_into(x, xd, TermsNeed::ALL, &mut terms)?;
        Ok(terms)
    }

    /// [`Plant::robot_terms`] written into `terms` in place (entries past the robots are left as they were),
    /// the terms `need` asks for (the others NaN, see [`TermsNeed`]).
    #[inline]
    pub fn robot_terms_into<T: RealField + Copy>(&self, x: &Vector3<T>, xd: &Vector3<T>, need: TermsNeed, terms: &mut [RobotTerms<T>; MAX_ROBOTS]) -> Result<()> {
        let sc_x = x[2].sin_cos();
        for (i, t) in terms.iter_mut().enumerate().take(self.n_robots()) {
            self.robot_term_into(i, x, sc_x, xd, need, t)?;
        }
        Ok(())
    }

    /// The terms of robot `i` alone, written into `t` (every field: those `need` does not ask for NaN);
    /// `sc_x` is (sin, cos) of the object angle x[2].
    #[inline]
    pub fn robot_term_into<T: RealField + Copy>(&self, i: usize, x: &Vector3<T>, sc_x: (T, T), xd: &Vector3<T>, need: TermsNeed, t: &mut RobotTerms<T>) -> Result<()> {
        let r = &self.robots[i];
        robot_terms_into(&r.arm, &r.dynamics, &r.grasp, x, sc_x, xd, i, need, t)?;
        // joint trigonometry: q1 = θ1 − θ_b, q2 and q3 from the relative-angle trig
        let (sb, cb) = r.arm.base_sc;
        let (s1, c1) = t.link_trig[0];
        let sc = [(s1 * c::<T>(cb) - c1 * c::<T>(sb), c1 * c::<T>(cb) + s1 * c::<T>(sb)), (t.trig.s2, t.trig.c2), (t.trig.s3, t.trig.c3)];
        for j in 0..3 {
            let (xp, jbar) = r.actuators[j].piston_from_trig(sc[j].0, sc[j].1);
            t.xp[j] = xp;
            t.jbar[j] = jbar;
        }
        Ok(())
    }

    /// D(X, Ẋ) as a matrix.
    pub fn d_matrix(&self, x: &Vector3<f64>, xd: &Vector3<f64>) -> Result<Matrix3<f64>> {
        let terms = self.robot_terms(x, xd)?;
        let arms: [(&Arm3R, &ArmParams); MAX_ROBOTS] = std::array::from_fn(|i| {
            let r = &self.robots[i.min(self.n_robots() - 1)];
            (&r.arm, &r.dynamics)
        });
        let n = self.n_robots();
        Ok(d_matrix(&arms[..n], &terms[..n], xd))
    }

    /// M(X), D(X, Ẋ)Ẋ and G(X).
    pub fn chain<T: RealField + Copy>(&self, x: &Vector3<T>, xd: &Vector3<T>) -> Result<crate::model::ChainTerms<T>> {
        let terms = self.robot_terms(x, xd)?;
        Ok(assemble(&terms[..self.n_robots()], self.object.mass_matrix(), self.object.gravity()))
    }

    /// Piston, force and friction of cylinder `k` (joint j of robot i, with
    /// `t` that robot's terms: the piston position and lever arm are cached there).
    #[inline]
    pub fn cylinder<T: RealField + Copy>(&self, act: &Actuator, k: usize, t: &RobotTerms<T>, j: usize, x: &[T]) -> CylinderTerms<T> {
        let l = &self.layout;
        let (xp, jbar) = (t.xp[j], t.jbar[j]);
        let xdp = jbar * t.qd[j];
        let (f_fr, zd) = self.friction.eval(xdp, x[l.z() + k]);
        CylinderTerms { x: xp, jbar, xd: xdp, force: act.force(x[l.p_in() + k], x[l.p_out() + k]), f_fr, zd }
    }

    /// Check lengths and finiteness of a state and an input.
    pub fn check_inputs(&self, x: &[f64], u: &[f64]) -> Result<()> {
        let (ns, nc) = (self.n_states(), self.n_cyl());
        if x.len() != ns {
            return Err(Error::Shape { what: "state".into(), got: x.len(), expected: ns });
        }
        if u.len() != nc {
            return Err(Error::Shape { what: "u".into(), got: u.len(), expected: nc });
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { what: "state".into(), index: k, name: self.layout.names()[k].clone(), value: x[k] });
        }
        if let Some(k) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { what: "u".into(), index: k, name: format!("u[{k}]"), value: u[k] });
        }
        Ok(())
    }

    /// State derivative ẋ = f(x, u) (checked: shapes and finiteness).
    pub fn derivative(&self, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        self.check_inputs(x, u)?;
        if dx.len() != x.len() {
            return Err(Error::Shape { what: "dx".into(), got: dx.len(), expected: x.len() });
        }
        self.derivative_t(x, u, dx)?;
        self.check_derivative(dx)
    }

    /// A finite but absurd state (e.g. ẋ = 1e200) must not give a silent NaN: the first non-finite
    /// entry of `dx` is an error naming it.
    fn check_derivative(&self, dx: &[f64]) -> Result<()> {
        match dx.iter().position(|v| !v.is_finite()) {
            Some(k) => Err(Error::NonFinite { what: "derivative".into(), index: k, name: self.layout.names()[k].clone(), value: dx[k] }),
            None => Ok(()),
        }
    }

    /// All outputs at state `x` and input `u` (checked).
    pub fn outputs(&self, x: &[f64], u: &[f64]) -> Result<Outputs> {
        self.outputs_with_wrench(x, u, &Vector3::zeros())
    }

    /// [`Plant::outputs`] with an external wrench `f_ext` (N, N, N m) on the object at its centre
    /// (it moves Ẍ and with it the contact and internal forces; `f_ext` in the outputs stays W F_c).
    pub fn outputs_with_wrench(&self, x: &[f64], u: &[f64], f_ext: &Vector3<f64>) -> Result<Outputs> {
        self.check_inputs(x, u)?;
        let l = &self.layout;
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        let mut dx = [0.0; 6 + 4 * MAX_CYL];
        self.derivative_wrench_t(x, u, f_ext, &mut dx[..l.len()])?;
        self.check_derivative(&dx[..l.len()])?;
        let xdd = Vector3::new(dx[3], dx[4], dx[5]);
        let terms = self.robot_terms(&pose, &vel)?;
        let n = self.n_robots();
        let mut o = Outputs { pose, pose_rate: vel, xdd, f_ground: self.ground.force(pose[1], vel[1]), ..Outputs::zeros(n) };
        let mut r = [Vector2::zeros(); MAX_ROBOTS];
        for (i, rob) in self.robots.iter().enumerate() {
            let t = &terms[i];
            let mut ti = Vector3::zeros();
            for j in 0..3 {
                let k = 3 * i + j;
                let cyl = self.cylinder(&rob.actuators[j], k, t, j, x);
                o.x_piston[k] = cyl.x;
                o.xd_piston[k] = cyl.xd;
                o.jbar[k] = cyl.jbar;
                o.force[k] = cyl.force;
                o.f_fr[k] = cyl.f_fr;
                o.u_sat[k] = self.hydraulics.saturate(u[k]);
                ti[j] = cyl.jbar * (cyl.force - cyl.f_fr);
            }
            let fr = Vector3::new(o.jbar[3 * i] * o.f_fr[3 * i], o.jbar[3 * i + 1] * o.f_fr[3 * i + 1], o.jbar[3 * i + 2] * o.f_fr[3 * i + 2]);
            o.f_fr_object += t.a.transpose() * fr;
            let qdd = t.a * xdd + t.adot_xd;
            o.q[i] = t.q;
            o.qd[i] = t.qd;
            o.qdd[i] = qdd;
            // robot i: H q̈ + C q̇ + G = T − Jᵀ F_c  (2.10)
            o.f_c[i] = t.j_inv.transpose() * (ti - t.h * qdd - t.c_qd - t.g);
            r[i] = t.r;
        }
        let nc = self.n_cyl();
        o.p_in[..nc].copy_from_slice(&x[l.p_in()..l.p_in() + nc]);
        o.p_out[..nc].copy_from_slice(&x[l.p_out()..l.p_out() + nc]);
        o.z[..nc].copy_from_slice(&x[l.z()..l.z() + nc]);
        if let Friction::LuGre(p) = &self.friction {
            let mut f_fc = [0.0; MAX_CYL];
            for k in 0..nc {
                f_fc[k] = p.dry_part(o.xd_piston[k], o.z[k]);
            }
            o.f_fc = Some(f_fc);
        }
        o.f_ext = grasp::external_wrench(&r[..n], &o.f_c[..n]);
        o.f_int = self.internal_force_of(&terms, &o.f_c);
        Ok(o)
    }

    /// Internal force F_int = V⁺ (I − W†W) F_c (2.13) of contact wrenches `f_c`, with the grasp
    /// offsets of `terms` and the robots' α and b, any scalar.
    pub fn internal_force_of<T: RealField + Copy>(&self, terms: &[RobotTerms<T>; MAX_ROBOTS], f_c: &[Vector3<T>; MAX_ROBOTS]) -> Vector3<T> {
        let n = self.n_robots();
        let mut r = [Vector2::zeros(); MAX_ROBOTS];
        let mut alpha = [0.0; MAX_ROBOTS];
        let mut b = [0.0; MAX_ROBOTS];
        for (i, rob) in self.robots.iter().enumerate() {
            r[i] = terms[i].r;
            alpha[i] = rob.alpha;
            b[i] = rob.b;
        }
        grasp::internal_force(&r[..n], &alpha[..n], &b[..n], &f_c[..n])
    }

    /// Object acceleration Ẍ and contact wrenches F_c at state x from robot
    /// terms already evaluated at (X, Ẋ) (what a measurement needs, without
    /// recomputing the kinematics): the equations of `derivative_t` and
    /// `outputs`, checked against them in `tests/measurement.rs`.
    pub fn accel_and_contacts_from_terms<T: RealField + Copy>(&self, x: &[T], terms: &[RobotTerms<T>; MAX_ROBOTS]) -> Result<(Vector3<T>, [Vector3<T>; MAX_ROBOTS])> {
        let ev = self.evaluate_from_terms(x, terms)?;
        Ok((ev.xdd, self.contact_forces_from(&ev)))
    }

    /// Object acceleration Ẍ at state x, any scalar (independent of the valve inputs).
    pub fn acceleration_t<T: RealField + Copy>(&self, x: &[T]) -> Result<Vector3<T>> {
        let terms = self.robot_terms(&Vector3::new(x[0], x[1], x[2]), &Vector3::new(x[3], x[4], x[5]))?;
        Ok(self.accel_and_contacts_from_terms(x, &terms)?.0)
    }

    /// Contact wrenches F_c of every robot at state x, any scalar (the
    /// accelerations do not depend on the valve inputs, so none are needed).
    pub fn contact_forces_t<T: RealField + Copy>(&self, x: &[T]) -> Result<[Vector3<T>; MAX_ROBOTS]> {
        let terms = self.robot_terms(&Vector3::new(x[0], x[1], x[2]), &Vector3::new(x[3], x[4], x[5]))?;
        Ok(self.accel_and_contacts_from_terms(x, &terms)?.1)
    }

    /// Joint angles of every robot for object pose X (rad), checking reach
    /// and joint ranges (tolerance `tol` rad).
    pub fn joint_angles(&self, pose: &Vector3<f64>, tol: f64) -> Result<[Vector3<f64>; MAX_ROBOTS]> {
        let terms = self.robot_terms(pose, &Vector3::zeros())?;
        for (i, r) in self.robots.iter().enumerate() {
            if !r.arm.in_range(&terms[i].q, tol) {
                let q = terms[i].q.map(f64::to_degrees);
                return Err(Error::Unreachable {
                    robot: i,
                    message: format!(
                        "pose ({:.4} m, {:.4} m, {:.2}°) needs joint angles ({:.2}°, {:.2}°, {:.2}°) outside the joint ranges",
                        pose[0], pose[1], pose[2].to_degrees(), q[0], q[1], q[2]
                    ),
                });
            }
        }
        Ok(std::array::from_fn(|i| terms[i].q))
    }

    /// Piston positions for object pose X, any scalar (no range check; m).
    pub fn piston_positions_t<T: RealField + Copy>(&self, pose: &Vector3<T>) -> Result<[T; MAX_CYL]> {
        let terms = self.robot_terms(pose, &Vector3::zeros())?;
        let mut xs = [T::zero(); MAX_CYL];
        for (i, r) in self.robots.iter().enumerate() {
            for j in 0..3 {
                xs[3 * i + j] = r.actuators[j].piston(terms[i].q[j]).0;
            }
        }
        Ok(xs)
    }

    /// Piston positions for object pose X (m), flat cylinder order.
    pub fn piston_positions(&self, pose: &Vector3<f64>) -> Result<Vec<f64>> {
        let q = self.joint_angles(pose, 1e-9)?;
        Ok(self
            .robots
            .iter()
            .enumerate()
            .flat_map(|(i, r)| (0..3).map(move |j| r.actuators[j].piston(q[i][j]).0))
            .collect())
    }

    /// Static initial state of the configuration (SPEC §2).
    pub fn initial_state(&self) -> Result<Vec<f64>> {
        let ini = &self.config.initial;
        let pose = Vector3::from(ini.pose);
        self.static_state(&pose, &Vector3::from(ini.f_int), self.ground.enabled && ini.settle_on_ground)
    }

    /// A state at rest at `pose` (ψ in rad) with chamber pressures that hold
    /// it in static equilibrium (SPEC §2): F_c = W†(G_o − F_g) + V F_int^d,
    /// T_i = G_i + J_iᵀ F_c^i, F = T/J̄, P_O = P_s/2, P_I = (F + A_O P_O)/A_I.
    /// With `on_ground` and a pose at or below ground level, y_o is replaced
    /// by the settled height y_g − m g/k_g (the ground carries the weight).
    /// The bristle states are 0 and, with valve dynamics, the spool states
    /// x_sp are 0 V: the state is held by closed valves (u = 0, no flow), so
    /// it is an equilibrium of the plant with u = 0.
    pub fn static_state(&self, pose: &Vector3<f64>, f_int: &Vector3<f64>, on_ground: bool) -> Result<Vec<f64>> {
        let mut pose = *pose;
        if on_ground && self.ground.enabled && pose[1] <= self.ground.y_g + 1e-9 {
            pose[1] = self.ground.settled_height(self.object.mass * self.object.g);
        }
        for (k, v) in pose.iter().chain(f_int.iter()).enumerate() {
            if !v.is_finite() {
                return Err(Error::NonFinite { what: "static pose / f_int".into(), index: k, name: String::new(), value: *v });
            }
        }
        self.joint_angles(&pose, 1e-9)?;
        let terms = self.robot_terms(&pose, &Vector3::zeros())?;
        let f_g = self.ground.force(pose[1], 0.0);
        let f_ext = self.object.gravity::<f64>() - Vector3::new(0.0, f_g, 0.0);
        let l = self.layout;
        let mut s = vec![0.0; l.len()];
        s[0] = pose[0];
        s[1] = pose[1];
        s[2] = pose[2];
        let h = &self.hydraulics;
        for (i, r) in self.robots.iter().enumerate() {
            let t = &terms[i];
            let fc = grasp::w_dagger_block(r.alpha, &t.r) * f_ext + grasp::v_block(r.b, &t.r) * f_int;
            let torque = t.g + t.j.transpose() * fc;
            for j in 0..3 {
                let k = 3 * i + j;
                let act = &r.actuators[j];
                let (_, jbar) = act.piston(t.q[j]);
                let force = torque[j] / jbar;
                let p_out = 0.5 * h.p_s;
                let p_in = (force + act.area_out * p_out) / act.area_in;
                if !(p_in >= h.p_e && p_in <= h.p_s) {
                    return Err(Error::InfeasibleInitialState { cylinder: k, p_in, p_min: h.p_e, p_max: h.p_s });
                }
                s[l.p_in() + k] = p_in;
                s[l.p_out() + k] = p_out;
                s[l.z() + k] = 0.0;
                if let Some(sp) = l.spool() {
                    s[sp + k] = 0.0;
                }
            }
        }
        Ok(s)
    }

    /// Kinetic and gravitational potential energy of robots + object (J), any scalar.
    pub fn mechanical_energy_t<T: RealField + Copy>(&self, x: &[T]) -> Result<(T, T)> {
        let pose = Vector3::new(x[0], x[1], x[2]);
        let vel = Vector3::new(x[3], x[4], x[5]);
        let chain = self.chain(&pose, &vel)?;
        let kin = (vel.transpose() * chain.m * vel)[(0, 0)] * c::<T>(0.5);
        let terms = self.robot_terms(&pose, &vel)?;
        let mut pot = c::<T>(self.object.mass * self.object.g) * pose[1];
        for (i, r) in self.robots.iter().enumerate() {
            pot += r.dynamics.potential_energy(&terms[i].q);
        }
        Ok((kin, pot))
    }

    /// Energy stored by compressing the oil of every chamber relative to a
    /// reference state, for a constant bulk modulus (SPEC §7):
    /// E = β (V ln(V/V0) − V + V0) − P0 (V − V0) per chamber (J).
    pub fn oil_energy(&self, x: &[f64], reference: &[f64]) -> Result<f64> {
        let pose = Vector3::new(x[0], x[1], x[2]);
        let pose0 = Vector3::new(reference[0], reference[1], reference[2]);
        let q = self.robot_terms(&pose, &Vector3::zeros())?;
        let q0 = self.robot_terms(&pose0, &Vector3::zeros())?;
        let l = self.layout;
        let mut e = 0.0;
        for (i, r) in self.robots.iter().enumerate() {
            for j in 0..3 {
                let k = 3 * i + j;
                let act = &r.actuators[j];
                let (v_i, v_o) = act.volumes(act.piston(q[i].q[j]).0);
                let (v_i0, v_o0) = act.volumes(act.piston(q0[i].q[j]).0);
                for (v, v0, p0) in [(v_i, v_i0, reference[l.p_in() + k]), (v_o, v_o0, reference[l.p_out() + k])] {
                    e += act.beta * (v * (v / v0).ln() - v + v0) - p0 * (v - v0);
                }
            }
        }
        Ok(e)
    }

    /// Power delivered to the mechanism: Σ ẋ (F − F_fr) over cylinders, and the ground power ẏ_o F_g (W).
    pub fn power(&self, x: &[f64], u: &[f64]) -> Result<(f64, f64)> {
        let o = self.outputs(x, u)?;
        let p: f64 = (0..self.n_cyl()).map(|k| o.xd_piston[k] * (o.force[k] - o.f_fr[k])).sum();
        Ok((p, x[4] * o.f_ground))
    }
}
