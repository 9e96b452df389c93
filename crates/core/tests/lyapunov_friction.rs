//! Lyapunov functions with LuGre friction in the plant (SPEC §7).
//!
//! **Controller 6.1** (thesis (6.5)–(6.30)), continuous mode, exact Ḟ^d and
//! the true acceleration, Ch. 6 plant (LuGre F_st 2200 N, F_sl 1500 N, σ0 2e5,
//! σ1 400, σ2 200, ẋ_s 0.002; no ground), the controller's nominal = the plant:
//!
//! ```text
//! V2 = ½sᵀMs + ½θ̃ᵀΓ_θθ̃ + ½φ̃ᵀΓ_φφ̃ + ½σ̃0ᵀΓ_σ0σ̃0 + ½σ̃1ᵀΓ_σ1σ̃1
//!    + ½z̃0ᵀΓ_z0[σ0]z̃0 + ½z̃1ᵀΓ_z1[σ1]z̃1 + ½F̃ᵀΓ_F F̃          (6.19)–(6.20)
//! V̇2 = −sᵀK_d s − sᵀJ_a[σ12]J_aᵀs − F̃ᵀK_FΓ_F F̃
//!      − z̃0ᵀ[|ẋ|/g][σ0]Γ_z0 z̃0 − z̃1ᵀ[|ẋ|/g][σ1]Γ_z1 z̃1         (6.30)
//! ```
//!
//! with θ = (θ_robots, m_o, I_o, σ12 = σ1 + σ2), z̃ = ẑ − z (z the plant's
//! bristle state), F̃ = F − F^d. (6.30) holds exactly for the default
//! Slotine–Li τ^d (D̂(X, Ẋ)Ẋ_r). For the printed τ^d (D̂(X, Ẋ_r)Ẋ_r,
//! `CoriolisForm::Reference`) the error dynamics (6.21) are wrong: the exact
//! rate is (6.30) − sᵀD(X, s)Ẋ_r, a cubic term of either sign that the thesis's
//! proof misses; the tests show both.
//!
//! Conditions under which (6.30) is an identity for this plant, asserted at
//! every right-hand-side evaluation of the integrator (a generated case that
//! violates one is outside the proposition and is rejected, not failed):
//! - no valve input saturates (U cancels Ḟ only as computed);
//! - the controller's flow floor √(1e-3 P_s) is inactive (its Â_cq is then the
//!   plant's regularized orifice law exactly);
//! - every chamber pressure stays in [0.2 MPa, P_s] (no cavitation softening,
//!   no relief) and no chamber volume reaches its floor;
//! - φ̂1 = (βKK_sp)^ > 0, so that sgn U = sgn of the right-hand side of (6.8)
//!   and the controller's orifice branch is the plant's.
//!
//! **Regulating controller 3.1 with LuGre** (SPEC §7 (d)): with S = Σ½σ0z²,
//! d/dt (V2 + S) = −Σ_k [(σ12 − σ1 w_k)ẋ_k² + σ0 g(ẋ_k)|ẋ_k| w_k²] − F̃ᵀΓK_F F̃,
//! w = sgn(ẋ) z/g(ẋ), which is ≤ 0 at any speed when |z| ≤ F_st/σ0 and
//! σ2 ≥ σ1 (F_st − F_sl)/F_sl.
#![allow(clippy::needless_range_loop)]

mod common;

use std::sync::Mutex;

use cohydra_core::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig, CoriolisForm};
/// Room for the internal-force command (3(n − 1) for the full basis).
const MAX_INT: usize = 3 * (cohydra_core::MAX_ROBOTS - 1);
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::model::hydraulics::MIN_VOLUME_FRACTION;
use cohydra_core::sim::simulate;
use cohydra_core::{Plant, Result};
use common::accel_v2::{self, Lyap};
use nalgebra::Vector3;
use proptest::prelude::*;

/// What the run did at every right-hand-side evaluation.
#[derive(Debug, Clone, Copy)]
struct Watch {
    max_u: f64,
    p_min: f64,
    p_max: f64,
    /// Smallest pressure drop across an open land on the controller's branch (Pa).
    min_dp: f64,
    /// Smallest chamber volume over its dead volume.
    min_vol: f64,
    /// Smallest φ̂1.
    min_phi1: f64,
    evals: usize,
}

impl Watch {
    fn new() -> Self {
        Watch { max_u: 0.0, p_min: f64::INFINITY, p_max: f64::NEG_INFINITY, min_dp: f64::INFINITY, min_vol: f64::INFINITY, min_phi1: f64::INFINITY, evals: 0 }
    }

    fn record(&mut self, plant: &Plant, m: &Measurement, u: &[f64], phi1: impl Fn(usize) -> f64) {
        let h = &plant.hydraulics;
        self.evals += 1;
        for k in 0..plant.n_cyl() {
            let act = &plant.robots[k / 3].actuators[k % 3];
            let (pi, po) = (m.p_in[k], m.p_out[k]);
            self.max_u = self.max_u.max(u[k].abs());
            self.p_min = self.p_min.min(pi).min(po);
            self.p_max = self.p_max.max(pi).max(po);
            let (d1, d2) = if u[k] >= 0.0 { (h.p_s - pi, po - h.p_e) } else { (pi - h.p_e, h.p_s - po) };
            self.min_dp = self.min_dp.min(d1).min(d2);
            let x = m.x_piston[k];
            self.min_vol = self.min_vol.min((act.dead_in + act.area_in * x) / act.dead_in).min((act.dead_out - act.area_out * x) / act.dead_out);
            self.min_phi1 = self.min_phi1.min(phi1(k));
        }
    }

    /// The conditions of the module doc; `Err` names the one that failed.
    fn conditions(&self, plant: &Plant) -> std::result::Result<(), String> {
        let h = &plant.hydraulics;
        if self.max_u >= h.u_max {
            return Err(format!("an input saturated: max |u| = {:.3} V", self.max_u));
        }
        if !(self.p_min >= 0.2e6 && self.p_max <= h.p_s) {
            return Err(format!("pressures left [0.2 MPa, P_s]: [{:.4}, {:.4}] MPa", self.p_min * 1e-6, self.p_max * 1e-6));
        }
        if h.orifice(self.min_dp) <= (1e-3 * h.p_s).sqrt() {
            return Err(format!("the controller's flow floor was active (Δp = {:.1} Pa)", self.min_dp));
        }
        if self.min_vol <= MIN_VOLUME_FRACTION {
            return Err("a chamber volume reached its floor".into());
        }
        if self.min_phi1 <= 0.0 {
            return Err("φ̂1 ≤ 0".into());
        }
        Ok(())
    }
}

/// Controller 6.1 with a given initial state, recording `Watch`.
struct Watched<'a> {
    inner: &'a AccelFeedback,
    plant: &'a Plant,
    xc0: Vec<f64>,
    watch: Mutex<Watch>,
}

impl Controller for Watched<'_> {
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }
    fn init_state(&self, _m: &Measurement, xc: &mut [f64]) -> Result<()> {
        xc.copy_from_slice(&self.xc0);
        Ok(())
    }
    fn update(&self, m: &Measurement, xc: &[f64], u: &mut [f64], dxc: &mut [f64]) -> Result<()> {
        self.inner.update(m, xc, u, dxc)?;
        let p = self.inner.layout().phi();
        self.watch.lock().unwrap().record(self.plant, m, u, |k| xc[p + 2 * k]);
        Ok(())
    }
    fn reference(&self, t: f64) -> Vector3<f64> {
        self.inner.reference(t)
    }
    fn needs_acceleration(&self) -> bool {
        true
    }
}

/// Initial errors, reference and gains of one 6.1 run.
#[derive(Debug, Clone)]
struct Case {
    /// Pose offset from the reference start (m, m, rad) and initial velocity.
    pose: [f64; 3],
    vel: [f64; 3],
    /// Plant bristle states z(0) and observer errors z̃0(0), z̃1(0) (m).
    z: Vec<f64>,
    zh0: Vec<f64>,
    zh1: Vec<f64>,
    /// F̃(0) per cylinder (N) and the rod-side pressure offsets (Pa).
    df: Vec<f64>,
    dp_out: Vec<f64>,
    /// θ̂(0)/θ per element (robots, object, σ12), φ̂(0)/φ, σ̂0(0)/σ0, σ̂1(0)/σ1.
    theta: Vec<f64>,
    phi: Vec<f64>,
    s0: Vec<f64>,
    s1: Vec<f64>,
    /// ptp displacement (m, m) and cruise speed (m/s).
    delta: [f64; 2],
    v_max: f64,
    /// λ, K_d (object space), K_F, Γ_F, Γ_z0, Γ_z1 (per cylinder), and
    /// multipliers of the Section 6.3 Γ_θ, Γ_φ, Γ_σ0, Γ_σ1.
    lambda: f64,
    k_d: f64,
    k_f: Vec<f64>,
    gamma_f: Vec<f64>,
    gamma_z0: Vec<f64>,
    gamma_z1: Vec<f64>,
    g_theta: f64,
    g_phi: f64,
    g_sigma: f64,
}

const START: [f64; 3] = [1.15, -0.5, 0.0];
const DURATION: f64 = 0.3;
const RTOL: f64 = 1e-10;
/// Absolute floor of the scale of the pointwise comparison (W). At an exact
/// equilibrium (exact estimates, at rest: V2 ~ 1e-24 J) every error is at
/// rounding level and the rounding of Ḟ^d, a sum of terms of size |F^d| ~ 1e4 N
/// times rates, is not represented in `Point::scale`; 1 µW covers it there
/// (measured mismatch ≤ 4e-18 W) and is far below the generated runs' scales.
const SCALE_FLOOR: f64 = 1e-6;

struct Run {
    plant: Plant,
    ctrl: AccelFeedback,
    lyap: Lyap,
    t: Vec<f64>,
    /// Closed-loop states (plant ++ controller), one per recorded sample.
    y: Vec<Vec<f64>>,
    watch: Watch,
}

fn build(c: &Case, form: CoriolisForm) -> (Plant, AccelFeedback, Vec<f64>, Vec<f64>) {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let (nc, l) = (plant.n_cyl(), plant.layout);
    let reference = ReferenceConfig::Ptp { start: START, delta: [c.delta[0], c.delta[1], 0.0], v_max: c.v_max, a_max: 0.5, t0: 0.0 };
    let mut ac = AccelFeedbackConfig::chapter6(reference);
    ac.coriolis = form;
    ac.lambda = vec![c.lambda];
    ac.k_d = vec![c.k_d];
    ac.k_f = c.k_f.clone();
    ac.gamma_f = c.gamma_f.clone();
    ac.gamma_z0 = c.gamma_z0.clone();
    ac.gamma_z1 = c.gamma_z1.clone();
    let sc = |v: &mut Vec<f64>, f: f64| v.iter_mut().for_each(|g| *g *= f);
    sc(&mut ac.gamma_theta_robot, c.g_theta);
    sc(&mut ac.gamma_theta_object, c.g_theta);
    sc(&mut ac.gamma_theta_sigma12, c.g_theta);
    sc(&mut ac.gamma_phi, c.g_phi);
    sc(&mut ac.gamma_sigma0, c.g_sigma);
    sc(&mut ac.gamma_sigma1, c.g_sigma);
    // the nominal is the plant: the controller's nominal values are the true ones
    let ctrl = AccelFeedback::new(&cfg, ac).unwrap();
    let lyap = Lyap::new(&ctrl);
    let lay = ctrl.layout();
    let mut xc0 = vec![0.0; lay.end()];
    for k in 0..lay.nt {
        xc0[lay.th + k] = lyap.theta[k] * c.theta[k];
    }
    for k in 0..2 * nc {
        xc0[lay.phi() + k] = lyap.phi[k] * c.phi[k];
    }
    for k in 0..nc {
        xc0[lay.s0() + k] = lyap.sigma0 * c.s0[k];
        xc0[lay.s1() + k] = lyap.sigma1 * c.s1[k];
        xc0[lay.z0() + k] = c.z[k] + c.zh0[k];
        xc0[lay.z1() + k] = c.z[k] + c.zh1[k];
    }
    let pose = Vector3::new(START[0] + c.pose[0], START[1] + c.pose[1], START[2] + c.pose[2]);
    let mut x0 = plant.static_state(&pose, &Vector3::zeros(), false).unwrap();
    x0[3..6].copy_from_slice(&c.vel);
    let r = ctrl.reference.eval(0.0);
    let fd = ctrl.desired_force(&pose, &Vector3::from(c.vel), &xc0, &[r.x, r.v, r.a], &[0.0; MAX_INT]).unwrap();
    for k in 0..nc {
        let act = &plant.robots[k / 3].actuators[k % 3];
        let p_out = 0.5 * plant.hydraulics.p_s + c.dp_out[k];
        x0[l.p_out() + k] = p_out;
        x0[l.p_in() + k] = (fd[k] + c.df[k] + act.area_out * p_out) / act.area_in;
        x0[l.z() + k] = c.z[k];
    }
    (plant, ctrl, x0, xc0)
}

fn run(c: &Case, form: CoriolisForm) -> Run {
    let (plant, ctrl, x0, xc0) = build(c, form);
    let lyap = Lyap::new(&ctrl);
    let ns = plant.n_states();
    let watched = Watched { inner: &ctrl, plant: &plant, xc0, watch: Mutex::new(Watch::new()) };
    let tr = simulate(&plant, &watched, &x0, &common::continuous(DURATION, RTOL, 1e-10, 1), &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let watch = *watched.watch.lock().unwrap();
    let nx = tr.n_xc;
    let y = (0..tr.len())
        .map(|k| {
            let mut v = common::row(&tr.state, k, ns).to_vec();
            v.extend_from_slice(common::row(&tr.xc, k, nx));
            v
        })
        .collect();
    drop(watched);
    Run { t: tr.t.clone(), y, watch, plant, ctrl, lyap }
}

/// What the checks measure along one run.
#[derive(Debug)]
struct Outcome {
    watch: Watch,
    v0: f64,
    v_end: f64,
    /// max over samples of |V̇2 − expected| / scale.
    pointwise: f64,
    /// max over samples of |V̇2 − (6.30)| / scale (equals `pointwise` for the Slotine–Li form).
    vs_630: f64,
    /// max over samples of |sᵀD(X, s)Ẋ_r| / scale, of |sᵀD(X, s)Ẋ_r| / |(6.30)|, and its largest value (W).
    coriolis_rel: f64,
    coriolis_vs_rate: f64,
    /// Smallest `Point::scale` met (W).
    min_scale: f64,
    coriolis_max: f64,
    /// Largest increase of V2 between consecutive 1 ms samples (J), and the
    /// smallest decrease Σ|ΔV2| would need to hide it.
    max_increase: f64,
    /// V2(0) − V2(T) and ∫(−(6.30)) dt over the samples by the trapezoid rule (J).
    drop: f64,
    dissipated: f64,
    samples: usize,
}

fn evaluate(r: &Run, lv: &Lyap, form: CoriolisForm) -> Outcome {
    let mut pts = Vec::with_capacity(r.t.len());
    for (k, y) in r.y.iter().enumerate() {
        pts.push(accel_v2::point(&r.plant, &r.ctrl, &r.lyap, lv, r.t[k], y));
    }
    let mut o = Outcome {
        watch: r.watch,
        v0: pts[0].v2,
        v_end: pts[pts.len() - 1].v2,
        pointwise: 0.0,
        vs_630: 0.0,
        coriolis_rel: 0.0,
        coriolis_vs_rate: 0.0,
        min_scale: f64::INFINITY,
        coriolis_max: 0.0,
        max_increase: f64::NEG_INFINITY,
        drop: pts[0].v2 - pts[pts.len() - 1].v2,
        dissipated: 0.0,
        samples: pts.len(),
    };
    for (k, p) in pts.iter().enumerate() {
        let expected = match form {
            CoriolisForm::Measured => p.rhs,
            CoriolisForm::Reference => p.rhs + p.coriolis,
        };
        let scale = p.scale + SCALE_FLOOR;
        o.pointwise = o.pointwise.max((p.v2_dot - expected).abs() / scale);
        o.vs_630 = o.vs_630.max((p.v2_dot - p.rhs).abs() / scale);
        o.coriolis_rel = o.coriolis_rel.max(p.coriolis.abs() / scale);
        o.min_scale = o.min_scale.min(p.scale);
        o.coriolis_max = o.coriolis_max.max(p.coriolis.abs());
        o.coriolis_vs_rate = o.coriolis_vs_rate.max(p.coriolis.abs() / p.rhs.abs());
        if k > 0 {
            o.max_increase = o.max_increase.max(p.v2 - pts[k - 1].v2);
            o.dissipated -= 0.5 * (p.rhs + pts[k - 1].rhs) * (r.t[k] - r.t[k - 1]);
        }
    }
    o
}

fn describe(o: &Outcome) -> String {
    let w = &o.watch;
    format!(
        "V2 {:.6e} → {:.6e} J (drop {:.4e} J, ∫−(6.30) {:.4e} J); rate rel {:.2e} (vs (6.30) {:.2e}); |sᵀD(X,s)Ẋ_r| ≤ {:.3e} W (rel {:.2e}, ≤ {:.2e} |(6.30)|); max ΔV2 {:.3e} J; min scale {:.2e} W; max|u| {:.2} V; p ∈ [{:.3}, {:.3}] MPa; {} evaluations, {} samples",
        o.v0, o.v_end, o.drop, o.dissipated, o.pointwise, o.vs_630, o.coriolis_max, o.coriolis_rel, o.coriolis_vs_rate, o.max_increase, o.min_scale, w.max_u, w.p_min * 1e-6, w.p_max * 1e-6, w.evals, o.samples
    )
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

fn case_strategy() -> impl Strategy<Value = Case> {
    let nc = 6;
    let nt = 8 * 2 + 2 + nc;
    let v3 = |r: f64, rpsi: f64| (-r..r, -r..r, -rpsi..rpsi).prop_map(|(a, b, c)| [a, b, c]);
    let vec = |lo: f64, hi: f64, n: usize| prop::collection::vec(lo..hi, n);
    let z = 0.2 * 2200.0 / 2e5;
    (
        (v3(0.002, 0.002), v3(0.005, 0.005), vec(-z, z, nc), vec(-5e-4, 5e-4, nc), vec(-5e-4, 5e-4, nc), vec(-50.0, 50.0, nc), vec(-3e5, 3e5, nc)),
        (vec(0.7, 1.3, nt), vec(0.95, 1.05, 2 * nc), vec(0.7, 1.3, nc), vec(0.7, 1.3, nc)),
        ((-0.03f64..0.03, -0.03f64..0.03), 0.02f64..0.05),
        (log_uniform(20.0, 60.0), log_uniform(300.0, 1200.0), prop::collection::vec(log_uniform(50.0, 300.0), nc), prop::collection::vec(log_uniform(0.01, 0.1), nc)),
        (prop::collection::vec(log_uniform(2.0, 30.0), nc), prop::collection::vec(log_uniform(2.0, 30.0), nc), log_uniform(0.3, 3.0), log_uniform(0.3, 3.0), log_uniform(0.3, 3.0)),
    )
        .prop_map(|((pose, vel, z, zh0, zh1, df, dp_out), (theta, phi, s0, s1), (d, v_max), (lambda, k_d, k_f, gamma_f), (gamma_z0, gamma_z1, g_theta, g_phi, g_sigma))| Case {
            pose,
            vel,
            z,
            zh0,
            zh1,
            df,
            dp_out,
            theta,
            phi,
            s0,
            s1,
            delta: [d.0, d.1],
            v_max,
            lambda,
            k_d,
            k_f,
            gamma_f,
            gamma_z0,
            gamma_z1,
            g_theta,
            g_phi,
            g_sigma,
        })
}

/// Pointwise: an exact identity evaluated in f64 at one state, so agreement to rounding
/// relative to what cancels (`Point::scale` + 1 µW). Measured ≤ 8e-14 over the generated
/// runs; a run with saturated inputs gives 0.1–1, and scaling one Γ of V2 by 1.5 gives
/// ≥ 3e-10 (the weakest, Γ_σ1, whose term is a small part of the scale) and up to 0.2.
const TOL: f64 = 1e-10;

fn check_conditions(r: &Run) -> std::result::Result<(), TestCaseError> {
    match r.watch.conditions(&r.plant) {
        Ok(()) => Ok(()),
        Err(why) => Err(TestCaseError::reject(why)),
    }
}

/// (a) and (b) for one run.
fn check_6_30(o: &Outcome) -> std::result::Result<(), TestCaseError> {
    prop_assert!(o.pointwise < TOL, "V̇2 ≠ (6.30): {}", describe(o));
    // (a) Between 1 ms samples V2 falls by the integral of −(6.30) > 0 (measured: by ≥ 5 J
    // per sample); only integration error could make it rise: rtol 1e-10 on states whose
    // quadratic terms make V2 ~ 1e9–1e11 J (the φ̃ terms with Γ_φ = (4.2e8, 5e-7) dominate)
    // bounds that by ~1e-9 V2(0).
    prop_assert!(o.max_increase <= 1e-9 * o.v0, "V2 increased by {} J: {}", o.max_increase, describe(o));
    prop_assert!(o.v_end < o.v0);
    // The total fall equals ∫−(6.30) dt; the trapezoid rule over 1 ms samples has relative
    // error ~ (h²/12)|V̈2'|/|V̇2| (measured ≤ 1e-3 of the fall); 2 % is the quadrature bound
    // with margin, and a V2 that misses a dissipation term would fail it.
    prop_assert!((o.drop - o.dissipated).abs() <= 0.02 * o.drop, "V2 fell by {} J, ∫−(6.30) = {} J: {}", o.drop, o.dissipated, describe(o));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Generated initial errors (pose ±2 mm/mrad, velocity ±5 mm/s, z(0) ±0.2 F_st/σ0, z̃(0)
    /// ±0.5 mm, F̃(0) ±50 N, θ̂, σ̂ ±30 %, φ̂ ±5 % per element), ptp references up to 4 cm at
    /// ≤ 5 cm/s and gains (λ 20–60, K_d 300–1200, K_F 50–300, Γ_F 0.01–0.1, Γ_z 2–30 per
    /// cylinder, Γ_θ, Γ_φ, Γ_σ × 0.3–3): with the default Slotine–Li τ^d, V2 is
    /// non-increasing and V̇2 = (6.30). φ̂ errors of ±20 % saturate the valves in most runs
    /// (the β̂ error makes Â_ca wrong by ~1e5 N/s), hence ±5 %.
    #[test]
    fn v2_of_6_1_is_non_increasing_and_its_rate_is_6_30(c in case_strategy()) {
        let r = run(&c, CoriolisForm::Measured);
        let o = evaluate(&r, &r.lyap, CoriolisForm::Measured);
        eprintln!("6.1 (Slotine–Li): {}", describe(&o));
        check_conditions(&r)?;
        check_6_30(&o)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// The printed τ^d, D̂(X, Ẋ_r)Ẋ_r: the exact rate is (6.30) − sᵀD(X, s)Ẋ_r, which the
    /// thesis's (6.21)–(6.30) miss. The rate matches (6.30) + the extra term to rounding
    /// and misses (6.30) alone by the size of the term (measured 7e-9 to 1.5e-5 of the
    /// scale, up to ~1 W on these runs: small here because the term is cubic in the speeds,
    /// but of either sign and not in the proof).
    #[test]
    fn printed_tau_d_adds_minus_s_d_s_xr_to_6_30(c in case_strategy()) {
        let r = run(&c, CoriolisForm::Reference);
        let o = evaluate(&r, &r.lyap, CoriolisForm::Reference);
        eprintln!("6.1 (printed τ^d): {}", describe(&o));
        check_conditions(&r)?;
        prop_assert!(o.pointwise < TOL, "V̇2 ≠ (6.30) − sᵀD(X,s)Ẋ_r: {}", describe(&o));
        prop_assert!(o.vs_630 > 10.0 * TOL, "the extra term is not resolved: {}", describe(&o));
    }
}

fn fixed_case() -> Case {
    let nc = 6;
    let alt = |v: f64| (0..nc).map(|k| if k % 2 == 0 { v } else { -0.6 * v }).collect::<Vec<_>>();
    let ramp = |a: f64, b: f64, n: usize| (0..n).map(|k| a + (b - a) * k as f64 / (n - 1) as f64).collect::<Vec<_>>();
    Case {
        pose: [0.0015, -0.001, 0.001],
        vel: [0.003, -0.002, 0.004],
        z: alt(1.5e-3),
        zh0: alt(4e-4),
        zh1: alt(-3e-4),
        df: alt(30.0),
        dp_out: alt(1e5),
        theta: ramp(0.75, 1.25, 24),
        phi: ramp(0.97, 1.03, 2 * nc),
        s0: ramp(1.2, 0.8, nc),
        s1: ramp(0.8, 1.2, nc),
        delta: [0.02, 0.03],
        v_max: 0.04,
        lambda: 40.0,
        k_d: 700.0,
        k_f: vec![200.0; nc],
        gamma_f: vec![0.05; nc],
        gamma_z0: vec![10.0; nc],
        gamma_z1: vec![10.0; nc],
        g_theta: 1.0,
        g_phi: 1.0,
        g_sigma: 1.0,
    }
}

/// The rate test can fail: scaling any one Γ of V2 by 1.5 (the controller unchanged)
/// breaks the identity, by far more than the tolerance.
#[test]
fn a_mutated_gamma_fails_the_rate_test() {
    let r = run(&fixed_case(), CoriolisForm::Measured);
    r.watch.conditions(&r.plant).unwrap();
    let o = evaluate(&r, &r.lyap, CoriolisForm::Measured);
    eprintln!("unmutated: {}", describe(&o));
    assert!(o.pointwise < TOL);
    for b in accel_v2::BLOCKS {
        let om = evaluate(&r, &r.lyap.mutated(b, 1.5), CoriolisForm::Measured);
        eprintln!("Γ of {b:?} × 1.5: rate mismatch {:.2e}", om.pointwise);
        assert!(om.pointwise > 2.0 * TOL, "{b:?}: {}", describe(&om));
    }
}

/// D(X, w)v as the test computes it (the regressor with a = 0, minus G) is the plant's
/// Coriolis term at w = v = Ẋ, and it is linear in w.
#[test]
fn d_times_is_the_plants_coriolis_term() {
    let (plant, ctrl, _, _) = build(&fixed_case(), CoriolisForm::Measured);
    let l = Lyap::new(&ctrl);
    let x = Vector3::new(1.16, -0.49, 0.01);
    let v = Vector3::new(0.05, -0.08, 0.12);
    let w = Vector3::new(-0.03, 0.11, 0.07);
    let dv = accel_v2::d_times(&ctrl, &l, &x, &v, &v);
    let chain = plant.chain(&x, &v).unwrap();
    assert!((dv - chain.d_xd).norm() <= 1e-12 * chain.d_xd.norm(), "{dv} vs {}", chain.d_xd);
    let lin = accel_v2::d_times(&ctrl, &l, &x, &(v * 2.0 + w), &v) - accel_v2::d_times(&ctrl, &l, &x, &v, &v) * 2.0 - accel_v2::d_times(&ctrl, &l, &x, &w, &v);
    assert!(lin.norm() <= 1e-12 * dv.norm(), "{lin}");
}

// ---------------------------------------------------------------------------
// Regulating controller 3.1 with LuGre friction in the plant (SPEC §7 (d)).

use cohydra_core::config::{magnum, FrictionModel, PlantConfig};
use cohydra_core::control::regulating::{Regulating, RegulatingVariant};
use cohydra_core::model::friction::{Friction, LuGre};
use nalgebra::RealField;
use num_dual::Dual64;

/// The Ch. 5 LuGre values (F_st 1100 N, F_sl 900 N, σ0 2e5, ẋ_s 0.002) with σ1, σ2 given; no ground.
fn chapter5_config(sigma1: f64, sigma2: f64) -> PlantConfig {
    let mut c = magnum();
    c.ground.enabled = false;
    c.friction.model = FrictionModel::Lugre;
    c.friction.f_st = 1100.0;
    c.friction.f_sl = 900.0;
    c.friction.sigma0 = 2.0e5;
    c.friction.sigma1 = sigma1;
    c.friction.sigma2 = sigma2;
    c.friction.v_s = 0.002;
    c
}

fn lugre_of(plant: &Plant) -> LuGre {
    match plant.friction {
        Friction::LuGre(p) => p,
        _ => panic!("LuGre expected"),
    }
}

struct RegWatched<'a> {
    inner: &'a Regulating,
    plant: &'a Plant,
    watch: Mutex<Watch>,
}

impl Controller for RegWatched<'_> {
    fn update(&self, m: &Measurement, xc: &[f64], u: &mut [f64], dxc: &mut [f64]) -> Result<()> {
        self.inner.update(m, xc, u, dxc)?;
        self.watch.lock().unwrap().record(self.plant, m, u, |_| 1.0);
        Ok(())
    }
    fn reference(&self, t: f64) -> Vector3<f64> {
        self.inner.reference(t)
    }
}

/// ½ẊᵀMẊ, ½q̃ᵀK_p q̃, ½F̃ᵀΓF̃ (3.22) and S = Σ½σ0z², with F and F^d, on any scalar.
struct RegParts<T> {
    terms: [T; 4],
    f: Vec<T>,
    fd: Vec<T>,
}

fn reg_parts<T: RealField + Copy>(plant: &Plant, ctrl: &Regulating, qd: &[Vector3<f64>; cohydra_core::MAX_ROBOTS], kp: &[f64], gamma: &[f64], x: &[T]) -> RegParts<T> {
    let cst = |v: f64| -> T { nalgebra::convert(v) };
    let l = plant.layout;
    let pose = Vector3::new(x[0], x[1], x[2]);
    let vel = Vector3::new(x[3], x[4], x[5]);
    let kin = plant.mechanical_energy_t(x).unwrap().0;
    let terms = plant.robot_terms(&pose, &vel).unwrap();
    let mut pot = T::zero();
    for i in 0..plant.n_robots() {
        for j in 0..3 {
            let e = terms[i].q[j] - cst(qd[i][j]);
            pot += cst(0.5 * kp[3 * i + j]) * e * e;
        }
    }
    let fd_all = ctrl.desired_force(&pose, &[], qd, &[T::zero(); 3]).unwrap();
    let sigma0 = lugre_of(plant).sigma0;
    let (mut force, mut s) = (T::zero(), T::zero());
    let (mut f, mut fd) = (Vec::new(), Vec::new());
    for k in 0..plant.n_cyl() {
        let fk = plant.robots[k / 3].actuators[k % 3].force(x[l.p_in() + k], x[l.p_out() + k]);
        let ft = fk - fd_all[k];
        force += cst(0.5 * gamma[k]) * ft * ft;
        let z = x[l.z() + k];
        s += cst(0.5 * sigma0) * z * z;
        f.push(fk);
        fd.push(fd_all[k]);
    }
    RegParts { terms: [kin, pot, force, s], f, fd }
}

/// d/dt(V2 + S) (exact), the expected −Σ[(σ12 − σ1w)ẋ² + s(ẋ)|ẋ|w²] − F̃ᵀΓK_F F̃, the scale
/// of what cancels, V2 + S, and the friction part alone, at plant state x.
fn reg_point(plant: &Plant, ctrl: &Regulating, qd: &[Vector3<f64>; cohydra_core::MAX_ROBOTS], kp: &[f64], gamma: &[f64], kf: &[f64], x: &[f64]) -> (f64, f64, f64, f64, f64) {
    let (dx, _) = accel_v2::closed_loop(plant, ctrl, 0.0, x);
    let xd: Vec<Dual64> = x.iter().zip(&dx).map(|(a, b)| Dual64::new(*a, *b)).collect();
    let p = reg_parts(plant, ctrl, qd, kp, gamma, &xd);
    let rate: f64 = p.terms.iter().map(|t| t.eps).sum();
    let lg = lugre_of(plant);
    let m = Measurement::from_plant(plant, 0.0, x, false).unwrap();
    let l = plant.layout;
    let mut friction = 0.0;
    let mut expected = 0.0;
    let mut scale = p.terms[0].eps.abs() + p.terms[1].eps.abs() + p.terms[3].eps.abs();
    for k in 0..plant.n_cyl() {
        let v = m.xd_piston[k];
        let z = x[l.z() + k];
        let sv = lg.stribeck(v);
        let w = v.signum() * z * lg.sigma0 / sv;
        let d = (lg.sigma1 + lg.sigma2 - lg.sigma1 * w) * v * v + sv * v.abs() * w * w;
        friction += d;
        let ft = p.f[k].re - p.fd[k].re;
        expected -= d + gamma[k] * kf[k] * ft * ft;
        scale += gamma[k] * ft.abs() * (p.f[k].eps.abs() + p.fd[k].eps.abs());
    }
    let value: f64 = p.terms.iter().map(|t| t.re).sum();
    (rate, expected, scale + expected.abs(), value, friction)
}

#[derive(Debug, Clone)]
struct RegCase {
    pose: [f64; 3],
    vel: [f64; 3],
    /// z(0) as a fraction of F_st/σ0 (so |z(0)| ≤ F_st/σ0 and, by SPEC §7 (a), always).
    z: Vec<f64>,
    dp_out: Vec<f64>,
    df: Vec<f64>,
    target: [f64; 3],
    kp: Vec<f64>,
    gamma: Vec<f64>,
    kf: Vec<f64>,
}

fn reg_setup(cfg: &PlantConfig, c: &RegCase) -> (Plant, Regulating, Vec<f64>, [Vector3<f64>; cohydra_core::MAX_ROBOTS]) {
    let plant = Plant::new(cfg).unwrap();
    let l = plant.layout;
    let lg = lugre_of(&plant);
    let pose = Vector3::new(1.15 + c.pose[0], -0.45 + c.pose[1], c.pose[2]);
    let mut x0 = plant.static_state(&pose, &Vector3::zeros(), false).unwrap();
    x0[3..6].copy_from_slice(&c.vel);
    for k in 0..plant.n_cyl() {
        let act = &plant.robots[k / 3].actuators[k % 3];
        x0[l.p_out() + k] += c.dp_out[k];
        x0[l.p_in() + k] += (act.area_out * c.dp_out[k] + c.df[k]) / act.area_in;
        x0[l.z() + k] = c.z[k] * lg.f_st / lg.sigma0;
    }
    let target = pose + Vector3::from(c.target);
    let mut rc = common::regulating_cfg(RegulatingVariant::Full, 1.0, 1.0, 1.0, 1.0, target.into());
    rc.k_p = c.kp.clone();
    rc.gamma = c.gamma.clone();
    rc.k_f = c.kf.clone();
    // full knowledge: the nominal is the plant (3.1 does not model friction at all)
    let ctrl = Regulating::new(cfg, rc).unwrap();
    let qd = plant.joint_angles(&target, 1e-9).unwrap();
    (plant, ctrl, x0, qd)
}

#[derive(Debug)]
struct RegOutcome {
    watch: Watch,
    pointwise: f64,
    max_increase: f64,
    v0: f64,
    v_end: f64,
    /// Largest |ẋ| (m/s), largest w = sgn(ẋ)z/g(ẋ), largest |z|σ0/F_st.
    max_speed: f64,
    max_w: f64,
    max_z: f64,
}

fn reg_run(cfg: &PlantConfig, c: &RegCase, duration: f64) -> RegOutcome {
    let (plant, ctrl, x0, qd) = reg_setup(cfg, c);
    let ns = plant.n_states();
    let lg = lugre_of(&plant);
    let watched = RegWatched { inner: &ctrl, plant: &plant, watch: Mutex::new(Watch::new()) };
    let tr = simulate(&plant, &watched, &x0, &common::continuous(duration, RTOL, 1e-10, 1), &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let mut o = RegOutcome { watch: *watched.watch.lock().unwrap(), pointwise: 0.0, max_increase: f64::NEG_INFINITY, v0: 0.0, v_end: 0.0, max_speed: 0.0, max_w: 0.0, max_z: 0.0 };
    let mut prev = f64::NAN;
    for k in 0..tr.len() {
        let x = common::row(&tr.state, k, ns);
        let (rate, expected, scale, value, _) = reg_point(&plant, &ctrl, &qd, &c.kp, &c.gamma, &c.kf, x);
        o.pointwise = o.pointwise.max((rate - expected).abs() / (scale + SCALE_FLOOR));
        if k == 0 {
            o.v0 = value;
        } else {
            o.max_increase = o.max_increase.max(value - prev);
        }
        prev = value;
        o.v_end = value;
        let m = Measurement::from_plant(&plant, tr.t[k], x, false).unwrap();
        for j in 0..plant.n_cyl() {
            let (v, z) = (m.xd_piston[j], x[plant.layout.z() + j]);
            o.max_speed = o.max_speed.max(v.abs());
            o.max_w = o.max_w.max(v.signum() * z * lg.sigma0 / lg.stribeck(v));
            o.max_z = o.max_z.max(z.abs() * lg.sigma0 / lg.f_st);
        }
    }
    o
}

fn reg_case_strategy() -> impl Strategy<Value = RegCase> {
    let v3 = |r: f64, rpsi: f64| (-r..r, -r..r, -rpsi..rpsi).prop_map(|(a, b, c)| [a, b, c]);
    (
        (v3(0.05, 0.05), v3(0.05, 0.05), prop::collection::vec(-1.0f64..=1.0, 6), prop::collection::vec(-3e5f64..3e5, 6), prop::collection::vec(-100.0f64..100.0, 6), v3(0.014, 0.01)),
        (prop::collection::vec(log_uniform(20.0, 200.0), 6), prop::collection::vec(log_uniform(1e-5, 1e-3), 6), prop::collection::vec(log_uniform(2.0, 50.0), 6)),
    )
        .prop_map(|((pose, vel, z, dp_out, df, target), (kp, gamma, kf))| RegCase { pose, vel, z, dp_out, df, target, kp, gamma, kf })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// 3.1 on the Ch. 5 LuGre plant (σ2 = 200 ≥ σ1 (F_st − F_sl)/F_sl = 88.9): generated start
    /// (±5 cm, velocities ±0.05 m/s, z(0) anywhere in [−F_st/σ0, F_st/σ0], pressure and
    /// force offsets), target and gains. V2 + Σ½σ0z² is non-increasing and its exact rate is
    /// −Σ[(σ12 − σ1w)ẋ² + s(ẋ)|ẋ|w²] − F̃ᵀΓK_F F̃ ≤ 0.
    #[test]
    fn regulating_v2_plus_bristle_energy_is_non_increasing(c in reg_case_strategy()) {
        let cfg = chapter5_config(400.0, 200.0);
        let o = reg_run(&cfg, &c, 1.0);
        eprintln!("3.1 + LuGre: {o:?}");
        if let Err(why) = o.watch.conditions(&Plant::new(&cfg).unwrap()) {
            return Err(TestCaseError::reject(why));
        }
        prop_assert!(o.max_z <= 1.0 + 1e-9, "|z| left F_st/σ0: {o:?}");
        prop_assert!(o.pointwise < TOL, "rate ≠ the dissipation identity: {o:?}");
        // rtol 1e-10 on V2 + S ~ 1e3–1e4 J; measured increments are all negative
        prop_assert!(o.max_increase <= 1e-9 * o.v0, "V2 + S increased by {} J: {o:?}", o.max_increase);
        prop_assert!(o.v_end < o.v0);
    }
}

/// (d)'s bound for a parameter set that violates the condition: with σ2 = 0 and the Ch. 5
/// F_st, F_sl, σ1, the per-cylinder dissipation ẋF_fr − d/dt(½σ0z²) at the largest
/// admissible bristle state |z| = F_st/σ0 turns negative only above
/// F_sl w²/(σ1(w − 1) − σ2) ≈ 15.1 m/s (w = F_st/F_sl): far beyond the ≲ 0.2 m/s piston
/// speeds of this plant, so no closed-loop run can exhibit it. With σ2 = 200 it stays
/// positive at any speed.
#[test]
fn lugre_dissipation_bound_when_the_condition_fails() {
    let p = LuGre { sigma0: 2e5, sigma1: 400.0, sigma2: 0.0, f_st: 1100.0, f_sl: 900.0, v_s: 0.002 };
    assert!(!p.is_passive());
    let w = p.f_st / p.f_sl;
    let v_star = p.f_sl * w * w / (p.sigma1 * (w - 1.0) - p.sigma2);
    eprintln!("σ2 = 0: dissipation < 0 above {v_star:.2} m/s");
    assert!((v_star - 15.1).abs() < 0.1, "{v_star}");
    let diss = |p: &LuGre, v: f64| {
        let z = p.f_st / p.sigma0;
        let (f, zd) = Friction::LuGre(*p).eval(v, z);
        v * f - p.sigma0 * z * zd
    };
    assert!(diss(&p, 0.99 * v_star) > 0.0 && diss(&p, 1.01 * v_star) < 0.0);
    let q = LuGre { sigma2: 200.0, ..p };
    assert!(q.is_passive());
    for v in [1e-4, 1e-2, 1.0, v_star, 10.0 * v_star, 1e3] {
        assert!(diss(&q, v) > 0.0 && diss(&q, -v) > 0.0, "{v}");
    }
}

/// A parameter set that violates the condition at a reachable speed (σ2 = 0 and an unphysical
/// σ1 = 1e6 N s/m: the bound is ≈ 6 mm/s): in the closed loop of 3.1, at a state sliding at
/// up to 4 cm/s with
/// the bristles at their largest deflection and F̃ = 0, d/dt(V2 + S) > 0, and V2 + S rises
/// over the next microseconds; the identity still holds, so it is the friction term. The
/// Ch. 5 set at the same state dissipates.
#[test]
fn violating_parameters_let_v2_plus_s_rise() {
    for (sigma1, sigma2, violating) in [(1e6, 0.0, true), (400.0, 200.0, false)] {
        let cfg = chapter5_config(sigma1, sigma2);
        let c = RegCase {
            pose: [0.0; 3],
            vel: [0.0, 0.1, 0.0],
            z: vec![0.0; 6],
            dp_out: vec![0.0; 6],
            df: vec![0.0; 6],
            target: [0.0, 0.01, 0.0],
            kp: vec![50.0; 6],
            gamma: vec![1e-4; 6],
            kf: vec![10.0; 6],
        };
        let (plant, ctrl, mut x0, qd) = reg_setup(&cfg, &c);
        let lg = lugre_of(&plant);
        let l = plant.layout;
        // bristles at ±F_st/σ0 in the direction of sliding, and F = F^d (F̃ = 0)
        let m = Measurement::from_plant(&plant, 0.0, &x0, false).unwrap();
        let fd = ctrl.desired_force(&m.pose, &[], &qd, &[0.0; 3]).unwrap();
        for k in 0..plant.n_cyl() {
            let act = &plant.robots[k / 3].actuators[k % 3];
            x0[l.z() + k] = m.xd_piston[k].signum() * lg.f_st / lg.sigma0;
            x0[l.p_in() + k] = (fd[k] + act.area_out * x0[l.p_out() + k]) / act.area_in;
        }
        let speeds: Vec<f64> = (0..plant.n_cyl()).map(|k| m.xd_piston[k].abs()).collect();
        let (rate, expected, scale, v0, friction) = reg_point(&plant, &ctrl, &qd, &c.kp, &c.gamma, &c.kf, &x0);
        let (_, u) = accel_v2::closed_loop(&plant, &ctrl, 0.0, &x0);
        eprintln!(
            "σ1 {sigma1}, σ2 {sigma2}: piston speeds {speeds:.3?} m/s; d/dt(V2 + S) = {rate:.4e} W (identity {expected:.4e}); Σ friction dissipation {friction:.4e} W; max|u| {:.2} V",
            u.iter().fold(0.0f64, |a, b| a.max(b.abs()))
        );
        assert!(u.iter().all(|v| v.abs() < plant.hydraulics.u_max));
        assert!((rate - expected).abs() < TOL * scale);
        if violating {
            assert!(rate > 0.0 && friction < 0.0);
            // and along the trajectory: V2 + S after 10 µs is larger
            let opts = cohydra_core::sim::SimOptions { period: 1e-6, ..common::continuous(1e-5, RTOL, 1e-12, 1) };
            let tr = simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap();
            let ns = plant.n_states();
            let v1 = reg_point(&plant, &ctrl, &qd, &c.kp, &c.gamma, &c.kf, common::row(&tr.state, tr.len() - 1, ns)).3;
            eprintln!("  V2 + S: {v0:.6e} → {v1:.6e} J after {} s", tr.t[tr.len() - 1]);
            assert!(v1 > v0);
        } else {
            assert!(rate < 0.0 && friction > 0.0);
        }
    }
}
