//! The experimental rig of thesis Ch. 8 (SPEC §5) as a second plant: two
//! single-axis double-rod cylinders on one line holding an object made of two
//! parts joined by a spring.
//!
//! Line coordinate X positive to the right. Actuator 1 (left) extends to the
//! right (direction d₁ = +1), actuator 2 (right) extends to the left
//! (d₂ = −1). Body 1 = piston/rod 1 + plates A+C (the load cell sits between
//! rod 1 and plate A), body 2 = piston/rod 2 + plate B. With displacements
//! X₁, X₂ from the start, piston positions x_i = x_i⁰ + d_i X_i, and the
//! spring tension (the internal force, positive when stretched)
//! T = k (X₂ − X₁ + δ₀) + c (Ẋ₂ − Ẋ₁):
//!
//! m₁ Ẍ₁ = d₁(F₁ − F_fr,1) + T,  m₂ Ẍ₂ = d₂(F₂ − F_fr,2) − T,
//!
//! F_i = A(P_I − P_O) (2.35), LuGre friction (2.31)–(2.33) per cylinder,
//! chambers (2.25)–(2.26) with the plant's valve law. The load cell reads the
//! force of rod 1 on plate A, F_c¹ = m_AC Ẍ₁ − T; plate B gets F_c² = m_B Ẍ₂ + T
//! from rod 2. With a `rigid` object the two bodies move as one (X₁ = X₂) and
//! T = F_c² − m_B Ẍ (the force the rigid link carries at the spring's place),
//! the limit of the spring model.
//!
//! Non-idealities (SPEC §5): the spool of valve k follows its input with a
//! first-order lag τ_k ẋ_sp = sat(u) − x_sp, τ_k = rise time / 2.2; the supply
//! pressure is a state with τ_s ṗ_s = P_s⁰(1 + r sin 2πf_r t − δ Q/Q_rated) − p_s
//! (ripple r at f_r, droop δ at the rated flow of both valves). The controller
//! is told neither (its measurement carries the nominal P_s⁰).
//!
//! State: [X₁, X₂, Ẋ₁, Ẋ₂ (flexible) | X, Ẋ (rigid), P_I(2), P_O(2), z(2),
//! x_sp(2) (with valve lag), p_s].

use nalgebra::Vector3;

use crate::config::rig::RATED_LAND_DROP;
use crate::control::traits::Measurement;
use crate::error::{Error, Result};
use crate::model::friction::LuGre;
use crate::model::hydraulics::{Actuator, Hydraulics};
use crate::signal::{Needs, Outputs};
use crate::model::plant_model::PlantModel;
use crate::{MAX_CYL, MAX_ROBOTS};

/// The rig's configuration lives in [`crate::config::rig`]; re-exported where the plant is.
pub use crate::config::rig::{RigConfig, RigHydraulicsConfig, RigActuatorConfig, RigFrictionConfig, RigObjectConfig};

/// The rig plant.
#[derive(Debug, Clone, PartialEq)]
pub struct RigPlant {
    /// The configuration it was built from.
    pub config: RigConfig,
    /// The two cylinders (areas, volumes, valve gains, β).
    pub actuators: [Actuator; 2],
    /// Nominal supply and valve law.
    pub hydraulics: Hydraulics,
    /// LuGre friction.
    pub lugre: LuGre,
    /// Directions d_i.
    pub dir: [f64; 2],
    /// Start piston positions x_i⁰ (m).
    pub x0: [f64; 2],
    /// Body masses m₁ = rod 1 + plates A+C, m₂ = rod 2 + plate B (kg).
    pub body_mass: [f64; 2],
    /// Spool time constants τ_k (s) (0 when the valves are ideal).
    pub valve_tau: [f64; 2],
    /// Rated flow of both valves together (m³/s), for the droop.
    pub q_rated: f64,
}

/// Everything at one state that the derivative, the outputs and the sensors share.
#[derive(Debug, Clone, Copy)]
struct RigTerms {
    xp: [f64; 2],
    xdp: [f64; 2],
    force: [f64; 2],
    f_fr: [f64; 2],
    zd: [f64; 2],
    acc: [f64; 2],
    tension: f64,
    f_c: [f64; 2],
}

impl RigPlant {
    /// Build and validate.
    pub fn new(config: &RigConfig) -> Result<Self> {
        config.validate()?;
        let h = &config.hydraulics;
        let mk = |a: &RigActuatorConfig| {
            let k_valve = a.rated_flow_lpm / 60_000.0 / RATED_LAND_DROP.sqrt();
            Actuator {
                mount_a: 0.0,
                mount_b: 0.0,
                gamma_lo: 0.0,
                q_lo: 0.0,
                sign: 1.0,
                stroke: a.stroke,
                area_in: a.area,
                area_out: a.area,
                dead_in: h.line_volume,
                dead_out: h.line_volume + a.area * a.stroke,
                k_valve,
                k_sp: 1.0 / h.u_max,
                beta: h.bulk_modulus,
                len_lo: 0.0,
                kappa_sc: (0.0, 1.0),
            }
        };
        let hydraulics = Hydraulics {
            p_s: h.supply_pressure,
            p_e: h.return_pressure,
            u_max: h.u_max,
            dp_lam: 1e-3 * h.supply_pressure,
            p_cav: -0.1e6,
            cav_band: 0.2e6,
            relief: false,
            p_relief: 1.2 * h.supply_pressure,
            relief_gain: 0.0,
            valve_tau: 0.0, // the rig's spools are its own states (per valve)
        };
        let f = config.friction;
        let a = &config.actuators;
        let q_rated = (a[0].rated_flow_lpm + a[1].rated_flow_lpm) / 60_000.0;
        let tau = |x: &RigActuatorConfig| if h.valve_lag { x.rise_time / 2.2 } else { 0.0 };
        Ok(RigPlant {
            config: config.clone(),
            actuators: [mk(&a[0]), mk(&a[1])],
            hydraulics,
            lugre: LuGre { sigma0: f.sigma0, sigma1: f.sigma1, sigma2: f.sigma2, f_st: f.f_st, f_sl: f.f_sl, v_s: f.v_s },
            dir: [a[0].direction, a[1].direction],
            x0: [a[0].x0, a[1].x0],
            body_mass: [a[0].moving_mass + config.object.mass_1, a[1].moving_mass + config.object.mass_2],
            valve_tau: [tau(&a[0]), tau(&a[1])],
            q_rated,
        })
    }

    /// Whether the object is rigid (one body).
    pub fn rigid(&self) -> bool {
        self.config.object.rigid
    }
    fn nb(&self) -> usize {
        if self.rigid() {
            1
        } else {
            2
        }
    }
    /// Offset of the blind-side pressures.
    pub fn p_in(&self) -> usize {
        2 * self.nb()
    }
    /// Offset of the rod-side pressures.
    pub fn p_out(&self) -> usize {
        self.p_in() + 2
    }
    /// Offset of the bristle states.
    pub fn z(&self) -> usize {
        self.p_in() + 4
    }
    /// Offset of the spool states, with valve lag.
    pub fn spool(&self) -> Option<usize> {
        self.config.hydraulics.valve_lag.then_some(self.p_in() + 6)
    }
    /// Offset of the supply-pressure state.
    pub fn p_s(&self) -> usize {
        self.p_in() + 6 + if self.spool().is_some() { 2 } else { 0 }
    }
    /// Total mass of the object (kg).
    pub fn object_mass(&self) -> f64 {
        self.config.object.mass_1 + self.config.object.mass_2
    }

    /// Start state: at rest, pistons at x⁰, spring at its start tension held
    /// by balanced chamber pressures (P_I, P_O around P_s/2 so that each
    /// cylinder pushes ∓T), bristles relaxed, spools closed, supply nominal.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.n_states_rig()];
        let t0 = self.config.object.f_int0;
        let ps = self.hydraulics.p_s;
        for k in 0..2 {
            // body k holds −(±T): d_k F_k = −T (body 1), d_k F_k = +T (body 2)
            let f = (if k == 0 { -t0 } else { t0 }) * self.dir[k];
            let dp = f / self.actuators[k].area_in;
            x[self.p_in() + k] = 0.5 * ps + 0.5 * dp;
            x[self.p_out() + k] = 0.5 * ps - 0.5 * dp;
        }
        let ps_i = self.p_s();
        x[ps_i] = ps;
        x
    }

    fn n_states_rig(&self) -> usize {
        self.p_s() + 1
    }

    /// Positions and speeds of the two bodies.
    fn bodies(&self, x: &[f64]) -> ([f64; 2], [f64; 2]) {
        if self.rigid() {
            ([x[0], x[0]], [x[1], x[1]])
        } else {
            ([x[0], x[1]], [x[2], x[3]])
        }
    }

    fn terms(&self, x: &[f64]) -> RigTerms {
        let (pos, vel) = self.bodies(x);
        let mut t = RigTerms { xp: [0.0; 2], xdp: [0.0; 2], force: [0.0; 2], f_fr: [0.0; 2], zd: [0.0; 2], acc: [0.0; 2], tension: 0.0, f_c: [0.0; 2] };
        let mut line = [0.0; 2];
        for k in 0..2 {
            t.xp[k] = self.x0[k] + self.dir[k] * pos[k];
            t.xdp[k] = self.dir[k] * vel[k];
            t.force[k] = self.actuators[k].force(x[self.p_in() + k], x[self.p_out() + k]);
            let z = x[self.z() + k];
            let zd = self.lugre.zdot(t.xdp[k], z);
            t.zd[k] = zd;
            t.f_fr[k] = self.lugre.sigma0 * z + self.lugre.sigma1 * zd + self.lugre.sigma2 * t.xdp[k];
            line[k] = self.dir[k] * (t.force[k] - t.f_fr[k]);
        }
        let o = &self.config.object;
        let rods = [self.config.actuators[0].moving_mass, self.config.actuators[1].moving_mass];
        if self.rigid() {
            let a = (line[0] + line[1]) / (self.body_mass[0] + self.body_mass[1]);
            t.acc = [a, a];
            t.f_c = [line[0] - rods[0] * a, line[1] - rods[1] * a];
            t.tension = t.f_c[1] - o.mass_2 * a;
        } else {
            let tension = o.stiffness * (pos[1] - pos[0] + o.f_int0 / o.stiffness) + o.damping * (vel[1] - vel[0]);
            t.tension = tension;
            t.acc = [(line[0] + tension) / self.body_mass[0], (line[1] - tension) / self.body_mass[1]];
            t.f_c = [o.mass_1 * t.acc[0] - tension, o.mass_2 * t.acc[1] + tension];
        }
        t
    }

    /// The supply-line target P_s⁰(1 + r sin 2πf_r t − δ Q/Q_rated) at time t for supply flow q.
    pub fn supply_target(&self, t: f64, q: f64) -> f64 {
        let h = &self.config.hydraulics;
        h.supply_pressure * (1.0 + h.supply_ripple * (2.0 * std::f64::consts::PI * h.supply_ripple_hz * t).sin() - h.supply_droop * q / self.q_rated)
    }

    /// What a controller of the rig reads: the object position and velocity, the pistons'
    /// positions and speeds, the chamber pressures, the nominal supply, and — when `load` is
    /// given — the load cell on actuator 1 with F_c² = −F_c¹ (8.3). The plant's ideal sensors
    /// and the two workstations of [`crate::sim::rig_loop`] both assemble it here.
    pub fn line_measurement(&self, t: f64, object: (f64, f64), pistons: ([f64; 2], [f64; 2]), pressures: ([f64; 2], [f64; 2]), load: Option<f64>) -> Measurement {
        let mut m = Measurement {
            t,
            n: 2,
            pose: Vector3::new(object.0, 0.0, 0.0),
            vel: Vector3::new(object.1, 0.0, 0.0),
            q: [Vector3::zeros(); MAX_ROBOTS],
            qd: [Vector3::zeros(); MAX_ROBOTS],
            x_piston: [0.0; MAX_CYL],
            xd_piston: [0.0; MAX_CYL],
            p_in: [0.0; MAX_CYL],
            p_out: [0.0; MAX_CYL],
            p_s: self.hydraulics.p_s,
            f_c: None,
            acc: None,
            x_d_offset: Vector3::zeros(),
        };
        for k in 0..2 {
            m.q[k][0] = pistons.0[k];
            m.qd[k][0] = pistons.1[k];
            m.x_piston[k] = pistons.0[k];
            m.xd_piston[k] = pistons.1[k];
            m.p_in[k] = pressures.0[k];
            m.p_out[k] = pressures.1[k];
        }
        m.f_c = load.map(|f1| {
            let mut f = [Vector3::zeros(); MAX_ROBOTS];
            f[0][0] = f1;
            f[1][0] = -f1;
            f
        });
        m
    }

    /// The effective spool inputs: the spool states with valve lag, else sat(u).
    fn spools(&self, x: &[f64], u: &[f64]) -> [f64; 2] {
        match self.spool() {
            Some(o) => [x[o], x[o + 1]],
            None => [self.hydraulics.saturate(u[0]), self.hydraulics.saturate(u[1])],
        }
    }
}

impl PlantModel for RigPlant {
    fn n_states(&self) -> usize {
        self.n_states_rig()
    }
    fn n_cyl(&self) -> usize {
        2
    }
    fn n_robots(&self) -> usize {
        2
    }
    fn state_names(&self) -> Vec<String> {
        let mut v: Vec<String> = if self.rigid() {
            vec!["x_o".into(), "xdot_o".into()]
        } else {
            vec!["x_1".into(), "x_2".into(), "xdot_1".into(), "xdot_2".into()]
        };
        let mut blocks = vec!["p_in", "p_out", "z"];
        if self.spool().is_some() {
            blocks.push("x_sp");
        }
        for b in blocks {
            v.extend((0..2).map(|k| format!("{b}[{k}]")));
        }
        v.push("p_s".into());
        v
    }
    fn check_inputs(&self, x: &[f64], u: &[f64]) -> Result<()> {
        let ns = self.n_states_rig();
        if x.len() != ns {
            return Err(Error::Shape { what: "state".into(), got: x.len(), expected: ns });
        }
        if u.len() != 2 {
            return Err(Error::Shape { what: "u".into(), got: u.len(), expected: 2 });
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { what: "state".into(), index: k, name: self.state_names()[k].clone(), value: x[k] });
        }
        if let Some(k) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { what: "u".into(), index: k, name: format!("u[{k}]"), value: u[k] });
        }
        let (pos, _) = self.bodies(x);
        for k in 0..2 {
            let xp = self.x0[k] + self.dir[k] * pos[k];
            let stroke = self.config.actuators[k].stroke;
            if !(0.0..=stroke).contains(&xp) {
                return Err(Error::Simulation { t: f64::NAN, message: format!("the piston of actuator {} left its stroke: x = {xp:.4} m, stroke 0 … {stroke} m", k + 1) });
            }
        }
        Ok(())
    }
    fn derivative_at(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
        let tm = self.terms(x);
        let (_, vel) = self.bodies(x);
        if self.rigid() {
            dx[0] = vel[0];
            dx[1] = tm.acc[0];
        } else {
            dx[0] = vel[0];
            dx[1] = vel[1];
            dx[2] = tm.acc[0];
            dx[3] = tm.acc[1];
        }
        let ps_i = self.p_s();
        let h = &self.hydraulics;
        let sp = self.spools(x, u);
        let mut q_supply = 0.0;
        for k in 0..2 {
            let act = &self.actuators[k];
            let (pi, po) = (x[self.p_in() + k], x[self.p_out() + k]);
            // the flows at the supply state p_s, once: into the chambers and out of the supply
            let (qi, qo) = h.valve_flows_with_supply(act, sp[k], pi, po, x[ps_i]);
            let (dpi, dpo) = h.chamber_rates(act, tm.xp[k], tm.xdp[k], pi, po, qi, qo);
            dx[self.p_in() + k] = dpi;
            dx[self.p_out() + k] = dpo;
            dx[self.z() + k] = tm.zd[k];
            q_supply += if sp[k] >= 0.0 { qi.max(0.0) } else { (-qo).max(0.0) };
        }
        if let Some(o) = self.spool() {
            for k in 0..2 {
                dx[o + k] = (self.hydraulics.saturate(u[k]) - x[o + k]) / self.valve_tau[k];
            }
        }
        dx[ps_i] = (self.supply_target(t, q_supply) - x[ps_i]) / self.config.hydraulics.supply_tau;
        Ok(())
    }
    fn measure(&self, t: f64, x: &[f64], needs: Needs) -> Result<Measurement> {
        let (with_forces, with_acc) = (needs.forces, needs.acceleration);
        let tm = self.terms(x);
        let (pos, vel) = self.bodies(x);
        let pressures = ([x[self.p_in()], x[self.p_in() + 1]], [x[self.p_out()], x[self.p_out() + 1]]);
        let mut m = self.line_measurement(t, (pos[0], vel[0]), (tm.xp, tm.xdp), pressures, with_forces.then_some(tm.f_c[0]));
        if with_acc {
            m.acc = Some(Vector3::new(tm.acc[0], 0.0, 0.0));
        }
        Ok(m)
    }
    fn outputs_at(&self, x: &[f64], u: &[f64]) -> Result<Outputs> {
        PlantModel::check_inputs(self, x, u)?;
        let tm = self.terms(x);
        let (pos, vel) = self.bodies(x);
        let mut o = Outputs {
            pose: Vector3::new(pos[0], 0.0, 0.0),
            pose_rate: Vector3::new(vel[0], 0.0, 0.0),
            f_fc: Some([0.0; MAX_CYL]),
            xdd: Vector3::new(tm.acc[0], 0.0, 0.0),
            f_int: Vector3::new(tm.tension, 0.0, 0.0),
            f_ext: Vector3::new(tm.f_c[0] + tm.f_c[1], 0.0, 0.0),
            ..Outputs::zeros(2)
        };
        for k in 0..2 {
            o.q[k][0] = tm.xp[k];
            o.qd[k][0] = tm.xdp[k];
            o.qdd[k][0] = self.dir[k] * tm.acc[k];
            o.f_c[k][0] = tm.f_c[k];
            o.x_piston[k] = tm.xp[k];
            o.xd_piston[k] = self.dir[k] * vel[k];
            o.jbar[k] = 1.0;
            o.force[k] = tm.force[k];
            o.f_fr[k] = tm.f_fr[k];
            o.u_sat[k] = self.hydraulics.saturate(u[k]);
            o.f_fr_object[0] += self.dir[k] * tm.f_fr[k];
            o.p_in[k] = x[self.p_in() + k];
            o.p_out[k] = x[self.p_out() + k];
            o.z[k] = x[self.z() + k];
            if let Some(f_fc) = o.f_fc.as_mut() {
                f_fc[k] = self.lugre.dry_part(o.xd_piston[k], o.z[k]);
            }
        }
        Ok(o)
    }
    fn saturate(&self, u: f64) -> f64 {
        self.hydraulics.saturate(u)
    }
    fn u_max(&self) -> f64 {
        self.hydraulics.u_max
    }
    fn pose(&self, x: &[f64]) -> Vector3<f64> {
        Vector3::new(x[0], 0.0, 0.0)
    }
    fn pressure_offsets(&self) -> (usize, usize) {
        (self.p_in(), self.p_out())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rates(p: &RigPlant, x: &[f64], u: &[f64]) -> Vec<f64> {
        let mut dx = vec![0.0; x.len()];
        p.derivative_at(0.3, x, u, &mut dx).unwrap();
        dx
    }

    /// Momentum balance: the sum of the cylinders' line forces equals the
    /// rate of total momentum, the spring is internal (equal and opposite),
    /// and the contact forces sum to the object's momentum rate.
    #[test]
    fn momentum_and_contact_balance() {
        let p = RigPlant::new(&RigConfig::default()).unwrap();
        let mut x = p.initial_state();
        x[0] = 1e-3;
        x[1] = 0.4e-3;
        x[2] = 0.02;
        x[3] = -0.01;
        x[p.p_in()] = 5e6;
        x[p.p_out() + 1] = 6e6;
        x[p.z()] = 1e-3;
        let dx = rates(&p, &x, &[1.0, -2.0]);
        let tm = p.terms(&x);
        let line: f64 = (0..2).map(|k| p.dir[k] * (tm.force[k] - tm.f_fr[k])).sum();
        let momentum_rate = p.body_mass[0] * dx[2] + p.body_mass[1] * dx[3];
        assert!((line - momentum_rate).abs() < 1e-9 * line.abs().max(1.0));
        let o = &p.config.object;
        assert!((tm.f_c[0] + tm.f_c[1] - (o.mass_1 * dx[2] + o.mass_2 * dx[3])).abs() < 1e-9);
        // the spring tension follows Hooke's law
        assert!((tm.tension - (o.stiffness * (x[1] - x[0]) + o.damping * (x[3] - x[2]))).abs() < 1e-9);
    }

    /// At the start state the rig is at rest in equilibrium (with a preload too).
    #[test]
    fn initial_state_is_static() {
        for f0 in [0.0, -444.8] {
            let mut cfg = RigConfig::default();
            cfg.object.f_int0 = f0;
            let p = RigPlant::new(&cfg).unwrap();
            let x = p.initial_state();
            let dx = rates(&p, &x, &[0.0, 0.0]);
            assert!(dx.iter().all(|v| v.abs() < 1e-9), "{dx:?}");
            let o = p.outputs_at(&x, &[0.0, 0.0]).unwrap();
            assert!((o.f_int[0] - f0).abs() < 1e-9);
        }
    }

    /// The rigid object is the stiff-spring limit: the accelerations and the
    /// internal force of a very stiff, matched-state spring rig approach the
    /// rigid ones.
    #[test]
    fn rigid_is_the_stiff_limit() {
        let mut cfg = RigConfig::default();
        cfg.object.rigid = true;
        let pr = RigPlant::new(&cfg).unwrap();
        let mut xr = pr.initial_state();
        xr[1] = 0.03;
        xr[pr.p_in()] = 5e6;
        xr[pr.p_out() + 1] = 5.5e6;
        let tr = pr.terms(&xr);
        // the flexible rig with the spring deflected to carry the rigid link's force
        let mut cfg2 = RigConfig::default();
        cfg2.object.stiffness = 1e12;
        cfg2.object.damping = 0.0;
        let pf = RigPlant::new(&cfg2).unwrap();
        let mut xf = pf.initial_state();
        let defl = tr.tension / cfg2.object.stiffness;
        xf[0] = 0.0;
        xf[1] = defl;
        xf[2] = 0.03;
        xf[3] = 0.03;
        for k in 0..2 {
            xf[pf.p_in() + k] = xr[pr.p_in() + k];
            xf[pf.p_out() + k] = xr[pr.p_out() + k];
        }
        let tf = pf.terms(&xf);
        assert!((tf.tension - tr.tension).abs() < 1e-6 * tr.tension.abs().max(1.0), "{} vs {}", tf.tension, tr.tension);
        assert!((tf.acc[0] - tr.acc[0]).abs() < 1e-9 && (tf.acc[1] - tr.acc[0]).abs() < 1e-9);
    }

    /// The spool lag: ẋ_sp = (sat u − x_sp)/τ with τ = rise time / 2.2.
    #[test]
    fn spool_lag_rate() {
        let p = RigPlant::new(&RigConfig::default()).unwrap();
        let x = p.initial_state();
        let dx = rates(&p, &x, &[4.0, 20.0]);
        let o = p.spool().unwrap();
        assert!((dx[o] - 4.0 / (2e-3 / 2.2)).abs() < 1e-9);
        assert!((dx[o + 1] - 10.0 / (1.5e-3 / 2.2)).abs() < 1e-9);
    }

    /// The rated flow: at full input with 10.5 MPa across the land the valve passes the rated flow.
    #[test]
    fn rated_flow() {
        let p = RigPlant::new(&RigConfig::default()).unwrap();
        let mut h = p.hydraulics.clone();
        h.p_s = 21e6;
        let (qi, qo): (f64, f64) = h.valve_flows(&p.actuators[0], 10.0, 10.5e6, 10.5e6);
        let rated = 34.0 / 60_000.0;
        assert!((qi - rated).abs() < 1e-3 * rated && (qo - rated).abs() < 1e-3 * rated, "{qi} {qo}");
    }

    #[test]
    fn bad_fields_are_named() {
        let mut cfg = RigConfig::default();
        cfg.actuators[1].direction = 0.5;
        assert!(matches!(RigPlant::new(&cfg), Err(Error::Config { field, .. }) if field == "actuators[1].direction"));
        let mut cfg = RigConfig::default();
        cfg.object.f_int0 = -6000.0; // more than A P_s = 5067 N: no start pressures inside [P_e, P_s] hold it
        assert!(matches!(RigPlant::new(&cfg), Err(Error::Config { field, .. }) if field == "object.f_int0"));
        let mut cfg = RigConfig::default();
        cfg.hydraulics.return_pressure = 5e6;
        assert!(matches!(RigPlant::new(&cfg), Err(Error::Config { field, .. }) if field == "hydraulics.return_pressure"));
        // a piston beyond its stroke is refused, naming the actuator
        let p = RigPlant::new(&RigConfig::default()).unwrap();
        let mut x = p.initial_state();
        x[1] = 0.17; // body 2 moves 0.17 m right: piston 2 (direction −1) at −0.01 m
        let e = p.check_inputs(&x, &[0.0, 0.0]).unwrap_err().to_string();
        assert!(e.contains("actuator 2") && e.contains("stroke"), "{e}");
        let e = RigConfig::from_json_str(r#"{"object": {"mass_1": 3.0, "mass_2": 1.5, "stiffness": 1.0, "damping": 0.0, "springs": 2}}"#).unwrap_err();
        assert!(e.to_string().contains("springs"));
    }
}
