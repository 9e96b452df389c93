//! Lyapunov function of the full-knowledge regulating controller 3.1 (thesis
//! (3.10)–(3.26), SPEC §7), along continuous-mode closed-loop trajectories of the
//! exact model with viscous friction and no ground:
//!
//! V2 = ½ẊᵀM(X)Ẋ + ½q̃ᵀK_p q̃ + ½F̃ᵀΓF̃            (3.22)
//! V̇2 = −q̇ᵀK_damp J̄² q̇ − F̃ᵀΓK_F F̃                (3.26)
//!    = −Σ_k K_damp ẋ_k² − Σ_k Γ_k K_F,k F̃_k².
//!
//! Conditions under which (3.26) is an identity for this plant (each is asserted
//! along every run, at every right-hand-side evaluation of the integrator):
//! - the valve law of the plant is the regularized orifice and the controller's
//!   Â_cq, Â_ca use the same law, so (3.25) cancels Ḟ exactly only while no input
//!   saturates (|u| < u_max) and the controller's flow floor √(1e-3 P_s) is inactive;
//! - no chamber enters the cavitation band or the relief region (pressures stay
//!   in [0.2 MPa, P_s]);
//! - (3.20), q̇ᵀJᵀ(I − W†W) = 0, holds for the W† of (2.14) (here α = (½, ½)).
//!
//! Three checks per run: (a) the exact V̇2 (dual numbers along the closed-loop
//! state derivative) equals −D pointwise, to rounding; (b) V2 is non-increasing
//! between the recorded samples (every 1 ms) of the continuous-mode loop, to the
//! integration tolerance; (c) V2(t) + ∫₀ᵗ D dt stays equal to V2(0), with ∫D
//! integrated as an extra state of the same ODE, to the integration tolerance.
//!
//! The third caveat is not a restriction: (3.20) only needs W W† = I, i.e. Σα = 1
//! (q̇ᵀJᵀ(I − W†W) = ẊᵀW(I − W†W) = Ẋᵀ(W − WW†W) = 0), and a separate test checks
//! (3.26) with α = (⅔, ⅓).
#![allow(clippy::needless_range_loop)]

mod common;

use std::sync::Mutex;

use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::regulating::{Regulating, RegulatingVariant};
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::{simulate, Dopri5, System};
use cohydra_core::{Plant, Result, MAX_CYL, MAX_ROBOTS};
use nalgebra::{RealField, Vector3};
use num_dual::Dual64;
use proptest::prelude::*;

fn cst<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

/// What the run did at every right-hand-side evaluation.
#[derive(Debug, Clone, Copy)]
struct Watch {
    /// Largest commanded |u| (V), before saturation.
    max_u: f64,
    /// Smallest and largest chamber pressure (Pa).
    p_min: f64,
    p_max: f64,
    /// Smallest pressure drop across an open valve land on the branch the controller used (Pa).
    min_dp: f64,
    evals: usize,
}

/// A controller that forwards to 3.1 and records `Watch`.
struct Watched<'a> {
    inner: &'a Regulating,
    plant: &'a Plant,
    watch: Mutex<Watch>,
}

impl Controller for Watched<'_> {
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }
    fn init_state(&self, m: &Measurement, xc: &mut [f64]) -> Result<()> {
        self.inner.init_state(m, xc)
    }
    fn update(&self, m: &Measurement, xc: &[f64], u: &mut [f64], dxc: &mut [f64]) -> Result<()> {
        self.inner.update(m, xc, u, dxc)?;
        let h = &self.plant.hydraulics;
        let mut w = self.watch.lock().unwrap();
        w.evals += 1;
        for k in 0..self.plant.n_cyl() {
            let (pi, po) = (m.p_in[k], m.p_out[k]);
            w.max_u = w.max_u.max(u[k].abs());
            w.p_min = w.p_min.min(pi).min(po);
            w.p_max = w.p_max.max(pi).max(po);
            let (d1, d2) = if u[k] >= 0.0 { (h.p_s - pi, po - h.p_e) } else { (pi - h.p_e, h.p_s - po) };
            w.min_dp = w.min_dp.min(d1).min(d2);
        }
        Ok(())
    }
    fn reference(&self, t: f64) -> Vector3<f64> {
        self.inner.reference(t)
    }
}

/// The three parts of V2 and the pieces of F̃, on any scalar.
struct Parts<T> {
    kin: T,
    pot: T,
    force: T,
    f: [T; MAX_CYL],
    fd: [T; MAX_CYL],
}

fn v2_parts<T: RealField + Copy>(plant: &Plant, ctrl: &Regulating, qd: &[Vector3<f64>; MAX_ROBOTS], kp: &[f64], gamma: &[f64], x: &[T]) -> Parts<T> {
    let l = plant.layout;
    let pose = Vector3::new(x[0], x[1], x[2]);
    let vel = Vector3::new(x[3], x[4], x[5]);
    let kin = plant.mechanical_energy_t(x).unwrap().0;
    let terms = plant.robot_terms(&pose, &vel).unwrap();
    let mut pot = T::zero();
    for i in 0..plant.n_robots() {
        for j in 0..3 {
            let e = terms[i].q[j] - cst::<T>(qd[i][j]);
            pot += cst::<T>(0.5 * kp[3 * i + j]) * e * e;
        }
    }
    let fd = ctrl.desired_force(&pose, &[], qd, &[T::zero(); 3]).unwrap();
    let mut f = [T::zero(); MAX_CYL];
    let mut force = T::zero();
    for k in 0..plant.n_cyl() {
        let act = &plant.robots[k / 3].actuators[k % 3];
        f[k] = act.force(x[l.p_in() + k], x[l.p_out() + k]);
        let ft = f[k] - fd[k];
        force += cst::<T>(0.5 * gamma[k]) * ft * ft;
    }
    Parts { kin, pot, force, f, fd }
}

/// One initial condition, target and set of gains.
#[derive(Debug, Clone)]
struct Case {
    /// Start pose offset from (1.15, −0.45, 0) (m, m, rad).
    pose: [f64; 3],
    /// Internal force held by the initial static state (N, N, N m).
    f_int: [f64; 3],
    /// Initial velocity (m/s, m/s, rad/s).
    vel: [f64; 3],
    /// Rod-side pressure offsets from the static state (Pa).
    dp_out: Vec<f64>,
    /// Actuator force offsets (N): the blind side moves by (A_O dp_out + dF) / A_I.
    df: Vec<f64>,
    /// Target offset from the start pose (m, m, rad).
    target: [f64; 3],
    /// K_p per joint (N m/rad), Γ (m/N) and K_F (1/s) per cylinder.
    kp: Vec<f64>,
    gamma: Vec<f64>,
    kf: Vec<f64>,
}

#[derive(Debug)]
struct Outcome {
    watch: Watch,
    u_max: f64,
    p_s: f64,
    /// Smallest orifice value on an open land over the floor √(1e-3 P_s) of the controller.
    orifice_margin: f64,
    v0: f64,
    v_end: f64,
    /// max over samples of |V̇2 + D| / (sum of the magnitudes of the terms of V̇2).
    pointwise: f64,
    /// Largest increase of V2 between consecutive 1 ms samples (J).
    max_increase: f64,
    /// max |V2(t) + ∫₀ᵗD − V2(0)| with ∫D integrated with the state (J).
    integral: f64,
    /// Largest excursion |X − X(0)|₁ (m + rad).
    excursion: f64,
    samples: usize,
}

const DURATION: f64 = 1.5;
const RTOL: f64 = 1e-10;

/// The closed loop with ∫D as one more state (for check (c)).
struct WithDissipation<'a> {
    plant: &'a Plant,
    ctrl: &'a Regulating,
    k_damp: f64,
    gamma: &'a [f64],
    kf: &'a [f64],
}

impl WithDissipation<'_> {
    fn dissipation(&self, m: &Measurement) -> f64 {
        let (fd, _) = self.ctrl.desired_force_and_rate(m, &[]).unwrap();
        (0..self.plant.n_cyl())
            .map(|k| {
                let act = &self.plant.robots[k / 3].actuators[k % 3];
                let ft = act.force(m.p_in[k], m.p_out[k]) - fd[k];
                self.k_damp * m.xd_piston[k] * m.xd_piston[k] + self.gamma[k] * self.kf[k] * ft * ft
            })
            .sum()
    }
}

impl System for WithDissipation<'_> {
    fn dim(&self) -> usize {
        self.plant.n_states() + 1
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        let (ns, nc) = (self.plant.n_states(), self.plant.n_cyl());
        let m = Measurement::from_plant(self.plant, t, &y[..ns], false)?;
        let mut u = [0.0; MAX_CYL];
        self.ctrl.update(&m, &[], &mut u[..nc], &mut [])?;
        for v in u[..nc].iter_mut() {
            *v = self.plant.hydraulics.saturate(*v);
        }
        self.plant.derivative(&y[..ns], &u[..nc], &mut dy[..ns])?;
        dy[ns] = self.dissipation(&m);
        Ok(())
    }
}

fn run(c: &Case, alpha: f64) -> Outcome {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.friction.model = FrictionModel::Viscous;
    cfg.robots[0].alpha = alpha;
    cfg.robots[1].alpha = 1.0 - alpha;
    let k_damp = cfg.friction.k_damp;
    let plant = Plant::new(&cfg).unwrap();
    let (nc, ns) = (plant.n_cyl(), plant.n_states());
    let l = plant.layout;
    let pose = Vector3::new(1.15 + c.pose[0], -0.45 + c.pose[1], c.pose[2]);
    let mut x0 = plant.static_state(&pose, &Vector3::from(c.f_int), false).unwrap();
    x0[3..6].copy_from_slice(&c.vel);
    for k in 0..nc {
        let act = &plant.robots[k / 3].actuators[k % 3];
        x0[l.p_out() + k] += c.dp_out[k];
        x0[l.p_in() + k] += (act.area_out * c.dp_out[k] + c.df[k]) / act.area_in;
    }
    let target = pose + Vector3::from(c.target);
    let mut rc = common::regulating_cfg(RegulatingVariant::Full, 1.0, 1.0, 1.0, 1.0, target.into());
    rc.k_p = c.kp.clone();
    rc.gamma = c.gamma.clone();
    rc.k_f = c.kf.clone();
    let ctrl = Regulating::new(&cfg, rc).unwrap();
    assert_eq!(ctrl.n_states(), 0);
    let qd = plant.joint_angles(&target, 1e-9).unwrap();
    let watched = Watched {
        inner: &ctrl,
        plant: &plant,
        watch: Mutex::new(Watch { max_u: 0.0, p_min: f64::INFINITY, p_max: f64::NEG_INFINITY, min_dp: f64::INFINITY, evals: 0 }),
    };
    let tr = simulate(&plant, &watched, &x0, &common::continuous(DURATION, RTOL, 1e-10, 1), &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let watch = *watched.watch.lock().unwrap();
    let nt = tr.len();

    // (a) and (b) along the recorded trajectory
    let mut v = Vec::with_capacity(nt);
    let mut pointwise = 0.0f64;
    let mut excursion = 0.0f64;
    let mut u = [0.0; MAX_CYL];
    let mut dx = vec![0.0; ns];
    for k in 0..nt {
        let s = common::row(&tr.state, k, ns);
        excursion = excursion.max((Vector3::new(s[0], s[1], s[2]) - pose).abs().sum());
        let m = Measurement::from_plant(&plant, tr.t[k], s, false).unwrap();
        ctrl.update(&m, &[], &mut u[..nc], &mut []).unwrap();
        for uk in u[..nc].iter_mut() {
            *uk = plant.hydraulics.saturate(*uk);
        }
        plant.derivative(s, &u[..nc], &mut dx).unwrap();
        // V2 on dual numbers whose ε part is the closed-loop state derivative: ε = dV2/dt
        let sd: Vec<Dual64> = s.iter().zip(&dx).map(|(a, b)| Dual64::new(*a, *b)).collect();
        let p = v2_parts(&plant, &ctrl, &qd, &c.kp, &c.gamma, &sd);
        let v2_dot = p.kin.eps + p.pot.eps + p.force.eps;
        let mut d = 0.0;
        let mut scale = p.kin.eps.abs() + p.pot.eps.abs();
        for j in 0..nc {
            let ft = p.f[j].re - p.fd[j].re;
            d += k_damp * m.xd_piston[j] * m.xd_piston[j] + c.gamma[j] * c.kf[j] * ft * ft;
            scale += c.gamma[j] * ft.abs() * (p.f[j].eps.abs() + p.fd[j].eps.abs());
        }
        pointwise = pointwise.max((v2_dot + d).abs() / (scale + d + f64::MIN_POSITIVE));
        v.push(p.kin.re + p.pot.re + p.force.re);
    }
    let max_increase = v.windows(2).map(|w| w[1] - w[0]).fold(f64::NEG_INFINITY, f64::max);

    // (c) V2 + ∫D along the augmented ODE
    let sys = WithDissipation { plant: &plant, ctrl: &ctrl, k_damp, gamma: &c.gamma, kf: &c.kf };
    let mut y = x0.clone();
    y.push(0.0);
    let v2_of = |y: &[f64]| {
        let p = v2_parts(&plant, &ctrl, &qd, &c.kp, &c.gamma, &y[..ns]);
        p.kin + p.pot + p.force
    };
    let v_start = v2_of(&y);
    let mut dp = Dopri5::dopri5(ns + 1, RTOL, 1e-10, 1e-3);
    let mut integral = 0.0f64;
    for k in 0..(DURATION / 1e-3).round() as usize {
        dp.integrate(&sys, k as f64 * 1e-3, (k + 1) as f64 * 1e-3, &mut y).unwrap();
        integral = integral.max((v2_of(&y) + y[ns] - v_start).abs());
    }

    let h = &plant.hydraulics;
    let floor = (1e-3 * h.p_s).sqrt();
    Outcome {
        watch,
        u_max: h.u_max,
        p_s: h.p_s,
        orifice_margin: h.orifice(watch.min_dp) / floor,
        v0: v[0],
        v_end: v[nt - 1],
        pointwise,
        max_increase,
        integral,
        excursion,
        samples: nt,
    }
}

fn describe(o: &Outcome) -> String {
    format!(
        "V2 {:.4e} → {:.4e} J; |V̇2 + D| rel {:.2e}; max ΔV2 {:.3e} J; |V2 + ∫D − V2(0)| {:.3e} J; max|u| {:.2} V; p ∈ [{:.3}, {:.3}] MPa; orifice / floor ≥ {:.1}; excursion {:.4}; {} evaluations, {} samples",
        o.v0, o.v_end, o.pointwise, o.max_increase, o.integral, o.watch.max_u, o.watch.p_min * 1e-6, o.watch.p_max * 1e-6, o.orifice_margin, o.excursion, o.watch.evals, o.samples
    )
}

/// The conditions under which (3.26) is an identity for this plant, at every evaluation.
/// A generated case that violates them is outside the theorem and is rejected (not
/// failed); the generator keeps such cases rare (about 1 in 25 saturates), and
/// `saturation_breaks_the_identity` shows what happens outside.
fn check_conditions(o: &Outcome) -> std::result::Result<(), TestCaseError> {
    prop_assume!(o.watch.max_u < o.u_max, "an input saturated: max |u| = {} V", o.watch.max_u);
    prop_assume!(o.watch.p_min >= 0.2e6 && o.watch.p_max <= o.p_s, "pressures left [0.2 MPa, P_s]: {:?} Pa", (o.watch.p_min, o.watch.p_max));
    prop_assume!(o.orifice_margin > 1.0, "the controller's flow floor was active");
    Ok(())
}

/// (a)–(c) with their tolerances.
fn check_lyapunov(o: &Outcome) -> std::result::Result<(), TestCaseError> {
    // (a) An exact identity, evaluated in f64 at one state: agreement to rounding relative
    // to the terms that cancel (|dE_kin/dt|, |q̇ᵀK_p q̃|, Σ Γ|F̃|(|Ḟ| + |Ḟ^d|)).
    // Measured ≤ 1.1e-12 over 25 runs; a saturating run gives 0.87.
    prop_assert!(o.pointwise < 1e-10, "V̇2 ≠ −D: {}", describe(o));
    // (b) Between samples V2 falls by ∫D > 0; only integration error could make it rise.
    // rtol 1e-10 bounds that by ~1e-10 V2(0) per step (measured by (c): the whole run
    // drifts ≤ 5e-12 V2(0)). Measured: V2 strictly decreases, by ≥ 7e-6 J per 1 ms step.
    prop_assert!(o.max_increase <= 1e-9 * o.v0, "V2 increased by {} J: {}", o.max_increase, describe(o));
    prop_assert!(o.v_end < o.v0);
    // (c) ∫D rides along as a state of the same ODE, so only integration error remains:
    // measured ≤ 7.5e-11 J (≤ 5e-12 V2(0)); 1e-9 V2(0) is the integration tolerance with margin.
    prop_assert!(o.integral <= 1e-9 * o.v0, "V2 + ∫D drifts by {} J: {}", o.integral, describe(o));
    Ok(())
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

/// Start within ±8 cm / ±0.08 rad of (1.15, −0.45, 0) at the static state holding an
/// internal force of ±20 N (±4 N m), plus velocities of ±0.02 m/s (rad/s), target within
/// 2 cm (0.01 rad), K_p ∈ [20, 200] N m/rad per joint, Γ ∈ [1e-5, 1e-3] m/N and
/// K_F ∈ [2, 50] 1/s per cylinder (log-uniform).
///
/// Pressure offsets: both chambers of each cylinder move by up to ±0.3 MPa, but the force
/// only by ±100 N (the blind side follows the rod side by A_O/A_I). Independent ±0.3 MPa
/// offsets make force errors of ~1 kN and ½ΓF̃² up to ~1e3 J; with a weak force loop
/// (small K_F, large Γ) that drives the valves into saturation (9 of 10 such random
/// cases), outside the conditions of (3.26) (see `saturation_breaks_the_identity`).
fn case_strategy() -> impl Strategy<Value = Case> {
    let v3 = |r: f64, rpsi: f64| (-r..r, -r..r, -rpsi..rpsi).prop_map(|(a, b, c)| [a, b, c]);
    (
        v3(0.08, 0.08),
        v3(20.0, 4.0),
        v3(0.02, 0.02),
        prop::collection::vec(-3e5f64..3e5, 6),
        prop::collection::vec(-100.0f64..100.0, 6),
        // within 2 cm in (x, y), 0.01 rad in ψ
        v3(0.014, 0.01),
        prop::collection::vec(log_uniform(20.0, 200.0), 6),
        prop::collection::vec(log_uniform(1e-5, 1e-3), 6),
        prop::collection::vec(log_uniform(2.0, 50.0), 6),
    )
        .prop_map(|(pose, f_int, vel, dp_out, df, target, kp, gamma, kf)| Case { pose, f_int, vel, dp_out, df, target, kp, gamma, kf })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20))]

    /// Random reachable start at rest-plus-velocity with pressure offsets, random target
    /// within 2 cm, random gains: V2 is non-increasing and V̇2 = −D (3.26).
    #[test]
    fn v2_is_non_increasing_and_its_rate_is_3_26(c in case_strategy()) {
        let o = run(&c, 0.5);
        eprintln!("α = ½: {}", describe(&o));
        check_conditions(&o)?;
        check_lyapunov(&o)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(5))]

    /// (3.20) needs only W W† = I: with α = (⅔, ⅓) (3.26) holds just the same.
    #[test]
    fn v2_rate_is_3_26_for_unequal_load_sharing(c in case_strategy()) {
        let o = run(&c, 2.0 / 3.0);
        eprintln!("α = ⅔: {}", describe(&o));
        check_conditions(&o)?;
        check_lyapunov(&o)?;
    }
}

/// The saturation caveat is real, and the checks see it: with independent ±0.3 MPa
/// offsets in both chambers (force errors of ~1 kN) and a weak force loop, the inputs
/// saturate, (3.25) no longer cancels Ḟ, and V̇2 ≠ −D; V2 even increases.
#[test]
fn saturation_breaks_the_identity() {
    let c = Case {
        pose: [-0.001, 0.073, 0.065],
        f_int: [-22.7, -23.4, -7.2],
        vel: [-0.0039, -0.0071, 0.0193],
        dp_out: vec![-262061.0, 235445.3, -205928.5, -251377.5, 275969.2, 276057.7],
        // the blind side offsets (125768.7, −47673.4, 35486.5, −183633.0, 81304.9, −163893.0) Pa as force offsets
        df: [125768.7, -47673.4, 35486.5, -183633.0, 81304.9, -163893.0]
            .iter()
            .zip([-262061.0, 235445.3, -205928.5, -251377.5, 275969.2, 276057.7])
            .map(|(dpi, dpo)| 3.167e-3 * dpi - 2.6603e-3 * dpo)
            .collect(),
        target: [-0.0038, 0.0036, -0.0057],
        kp: vec![126.8, 125.8, 23.5, 119.5, 39.8, 80.4],
        gamma: vec![2.91e-5, 2.11e-5, 3.72e-5, 3.26e-4, 2.92e-4, 5.69e-5],
        kf: vec![8.27, 2.09, 2.57, 6.80, 2.69, 3.78],
    };
    let o = run(&c, 0.5);
    eprintln!("saturating case: {}", describe(&o));
    assert!(o.watch.max_u > o.u_max, "expected saturation: {}", describe(&o));
    assert!(o.pointwise > 1e-2, "{}", describe(&o));
}
