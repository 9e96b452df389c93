//! The adaptation switch, the projection option of Ch. 4 / 6.2 and the
//! per-robot adaptation gains:
//! - `adapt = false` holds every parameter estimate exactly at its initial value
//!   (regulating 3.2/3.3, Ch. 4, 6.1, 6.2, DSC) while the state observers keep
//!   running; with `adapt = true` the same estimates move;
//! - with every `*_hat0_scale` at 1 and the nominal being the plant, the initial
//!   estimates are the plant's own parameters, bit for bit;
//! - `projection = true` keeps the Ch. 4 and 6.2 estimates inside their bounds
//!   (continuous and sampled), with bounds tight enough to be reached, and
//!   without it the same runs leave them;
//! - the robot lists of Γ_θ / w_θ take 8 (every robot) or 8 n values.
#![allow(clippy::needless_range_loop)]

mod common;

use cohydra_core::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig};
use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::friction_tracking::{FrictionTracking, FrictionTrackingConfig};
use cohydra_core::control::projection::Bounds;
use cohydra_core::control::regulating::{Regulating, RegulatingVariant};
use cohydra_core::control::tracking::{Tracking, TrackingConfig};
use cohydra_core::control::Controller;
use cohydra_core::error::Error;
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, Trajectory, XcMethod};
use cohydra_core::Plant;
use nalgebra::Vector3;

fn run(plant: &Plant, ctrl: &dyn Controller, start: [f64; 3], duration: f64, mode: Mode) -> Trajectory {
    let x0 = plant.static_state(&Vector3::from(start), &Vector3::zeros(), false).unwrap();
    let opts = match mode {
        Mode::Continuous => common::continuous(duration, 1e-6, 1e-8, 5),
        Mode::Sampled => SimOptions { duration, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 5, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() },
    };
    let tr = simulate(plant, ctrl, &x0, &opts, &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    tr
}

/// Largest change of controller state `j` from its first recorded value.
fn change(tr: &Trajectory, j: usize) -> f64 {
    let nx = tr.n_xc;
    (0..tr.len()).map(|k| (tr.xc[k * nx + j] - tr.xc[j]).abs()).fold(0.0, f64::max)
}

fn columns(tr: &Trajectory, prefixes: &[&str]) -> Vec<usize> {
    (0..tr.n_xc).filter(|&j| prefixes.iter().any(|p| tr.xc_names[j].starts_with(p))).collect()
}

/// With `off` every estimate column is constant (exactly) and some observer
/// column moves; with `on` every estimate block moves.
fn check_switch(name: &str, on: &Trajectory, off: &Trajectory, estimates: &[&str], observers: &[&str]) {
    for p in estimates {
        let cols = columns(off, &[p]);
        assert!(!cols.is_empty(), "{name}: no state named {p}*");
        for &j in &cols {
            assert_eq!(change(off, j), 0.0, "{name}: {} moved with adapt = false", off.xc_names[j]);
        }
        let moved = cols.iter().map(|&j| change(on, j)).fold(0.0, f64::max);
        assert!(moved > 0.0, "{name}: no {p}* moved with adapt = true");
    }
    for p in observers {
        let cols = columns(off, &[p]);
        assert!(!cols.is_empty(), "{name}: no state named {p}*");
        let moved = cols.iter().map(|&j| change(off, j)).fold(0.0, f64::max);
        assert!(moved > 0.0, "{name}: the observer {p}* stopped with adapt = false");
    }
}

const START: [f64; 3] = [1.15, -0.55, 0.0];

#[test]
fn regulating_adapt_false_holds_the_estimates() {
    let plant = common::benchmark();
    for (variant, est) in [(RegulatingVariant::Payload, vec!["g_hat"]), (RegulatingVariant::General, vec!["G_E_hat", "phi_hat"])] {
        let mut rc = common::regulating_cfg(variant, 50.0, 1e-4, 10.0, 1.0, [1.15, -0.50, 0.0]);
        if variant == RegulatingVariant::General {
            rc.phi_hat0_scale = 0.8;
        }
        let on = run(&plant, &Regulating::new(&plant.config, rc.clone()).unwrap(), START, 0.3, Mode::Continuous);
        rc.adapt = false;
        let off = run(&plant, &Regulating::new(&plant.config, rc).unwrap(), START, 0.3, Mode::Continuous);
        check_switch(&format!("{variant:?}"), &on, &off, &est, &[]);
    }
}

#[test]
fn tracking_adapt_false_holds_the_estimates() {
    let plant = common::benchmark_with(|c| c.ground.enabled = false);
    let mut tc = TrackingConfig::chapter4(common::ptp_reference());
    let on = run(&plant, &Tracking::new(&plant.config, tc.clone()).unwrap(), START, 0.3, Mode::Continuous);
    tc.adapt = false;
    let off = run(&plant, &Tracking::new(&plant.config, tc).unwrap(), START, 0.3, Mode::Continuous);
    check_switch("Ch. 4", &on, &off, &["theta_hat", "phi_hat"], &["X_hat", "Xdot_hat"]);
}

#[test]
fn friction_controllers_adapt_false_hold_the_estimates() {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let est = ["theta_hat", "phi_hat", "sigma0_hat", "sigma1_hat"];
    let mut ac = AccelFeedbackConfig::chapter6(common::ptp_reference());
    let on = run(&plant, &AccelFeedback::new(&cfg, ac.clone()).unwrap(), START, 0.3, Mode::Continuous);
    ac.adapt = false;
    let off = run(&plant, &AccelFeedback::new(&cfg, ac).unwrap(), START, 0.3, Mode::Continuous);
    check_switch("6.1", &on, &off, &est, &["z0_hat", "z1_hat"]);

    let mut fc = FrictionTrackingConfig::chapter6(common::ptp_reference());
    let on = run(&plant, &FrictionTracking::new(&cfg, fc.clone()).unwrap(), START, 0.3, Mode::Continuous);
    fc.adapt = false;
    let off = run(&plant, &FrictionTracking::new(&cfg, fc).unwrap(), START, 0.3, Mode::Continuous);
    check_switch("6.2", &on, &off, &est, &["X_hat", "z0_hat", "z1_hat"]);

    for mode in [Mode::Continuous, Mode::Sampled] {
        let mut dc = DscConfig::chapter7(common::ptp_reference());
        let on = run(&plant, &Dsc::new(&cfg, dc.clone()).unwrap(), START, 0.3, mode);
        dc.adapt = false;
        let off = run(&plant, &Dsc::new(&cfg, dc).unwrap(), START, 0.3, mode);
        check_switch(&format!("DSC {mode:?}"), &on, &off, &est, &["z0_hat", "z1_hat", "F_d"]);
    }
}

/// Exact estimates: every `*_hat0_scale` at 1 with the plant as the nominal gives the
/// plant's own θ (with σ12 = σ1 + σ2), φ, σ0 and σ1 — and with adapt = false they stay.
#[test]
fn unit_scales_give_the_plant_parameters_exactly() {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let mut dc = DscConfig::chapter7(common::ptp_reference());
    dc.theta_hat0_scale_robot = 1.0;
    dc.theta_hat0_scale_object = 1.0;
    dc.friction_hat0_scale = 1.0;
    dc.phi_hat0_scale = 1.0;
    dc.adapt = false;
    let ctrl = Dsc::new(&cfg, dc).unwrap();
    let mut truth: Vec<f64> = plant.robots.iter().flat_map(|r| r.dynamics.theta()).collect();
    truth.push(plant.object.mass);
    truth.push(plant.object.inertia);
    let nc = plant.n_cyl();
    truth.extend(std::iter::repeat_n(cfg.friction.sigma1 + cfg.friction.sigma2, nc));
    truth.extend(plant.robots.iter().flat_map(|r| r.actuators.iter().flat_map(|a| [a.beta * a.k_valve * a.k_sp, a.beta])));
    truth.extend(std::iter::repeat_n(cfg.friction.sigma0, nc));
    truth.extend(std::iter::repeat_n(cfg.friction.sigma1, nc));
    let tr = run(&plant, &ctrl, START, 0.2, Mode::Sampled);
    assert_eq!(&tr.xc[..truth.len()], &truth[..], "initial estimates are not the plant's values");
    let last = (tr.len() - 1) * tr.n_xc;
    assert_eq!(&tr.xc[last..last + truth.len()], &truth[..], "estimates moved");
}

/// Every recorded estimate lies in its bounds (state offset `off`); the number that touched one.
fn check_bounds(b: &Bounds, off: usize, tr: &Trajectory) -> usize {
    let nb = b.lo.len();
    let mut touched = vec![false; nb];
    for k in 0..tr.len() {
        let xc = common::row(&tr.xc, k, tr.n_xc);
        for j in 0..nb {
            let v = xc[off + j];
            assert!(v >= b.lo[j] && v <= b.hi[j], "t = {}: {} = {v} outside [{}, {}]", tr.t[k], tr.xc_names[off + j], b.lo[j], b.hi[j]);
            touched[j] |= v == b.lo[j] || v == b.hi[j];
        }
    }
    touched.iter().filter(|t| **t).count()
}

/// How many of the first `nb` estimates (offset `off`) leave [lo, hi] of `b`.
fn count_outside(b: &Bounds, off: usize, tr: &Trajectory) -> usize {
    (0..b.lo.len()).filter(|&j| (0..tr.len()).any(|k| {
        let v = common::row(&tr.xc, k, tr.n_xc)[off + j];
        v < b.lo[j] || v > b.hi[j]
    })).count()
}

/// Half-width of the tight bounds (× nominal): the Ch. 4 / 6.2 laws adapt slowly
/// with the printed gains, so the bounds must be close for the run to reach them.
const TIGHT: f64 = 0.01;

#[test]
fn ch4_projection_keeps_estimates_in_tight_bounds() {
    let plant = common::benchmark_with(|c| c.ground.enabled = false);
    let mut tc = TrackingConfig::chapter4(common::ptp_reference());
    tc.theta_hat0_scale_robot = 1.0 + TIGHT / 2.0;
    tc.theta_hat0_scale_object = 1.0 - TIGHT / 2.0;
    tc.phi_hat0_scale = 1.0 - TIGHT / 2.0;
    tc.bound_lower_scale = 1.0 - TIGHT;
    tc.bound_upper_scale = 1.0 + TIGHT;
    // defaults: projection off, and the printed law ignores the bound fields
    assert!(Tracking::new(&plant.config, tc.clone()).unwrap().bounds.is_none());
    let free = run(&plant, &Tracking::new(&plant.config, tc.clone()).unwrap(), START, 1.0, Mode::Continuous);
    tc.projection = true;
    for mode in [Mode::Continuous, Mode::Sampled] {
        let ctrl = Tracking::new(&plant.config, tc.clone()).unwrap();
        let b = ctrl.bounds.clone().unwrap();
        assert_eq!(b.lo.len(), ctrl.n_states() - 6);
        let tr = run(&plant, &ctrl, START, 1.0, mode);
        let touched = check_bounds(&b, 6, &tr);
        eprintln!("Ch. 4 {mode:?}: {touched} of {} estimates reached a bound", b.lo.len());
        assert!(touched > 0, "no estimate reached a bound: the test could not fail");
        let left = count_outside(&b, 6, &free);
        eprintln!("Ch. 4 without projection: {left} estimates leave the bounds");
        assert!(left > 0);
    }
}

#[test]
fn ch62_projection_keeps_estimates_in_tight_bounds() {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let mut fc = FrictionTrackingConfig::chapter6(common::ptp_reference());
    fc.theta_hat0_scale_robot = 1.0 + TIGHT / 2.0;
    fc.theta_hat0_scale_object = 1.0 - TIGHT / 2.0;
    fc.friction_hat0_scale = 1.0 + TIGHT / 2.0;
    fc.phi_hat0_scale = 1.0 - TIGHT / 2.0;
    fc.bound_lower_scale = 1.0 - TIGHT;
    fc.bound_upper_scale = 1.0 + TIGHT;
    // faster adaptation (Γ / 1000) so that the one-second run reaches the bounds
    for g in [&mut fc.gamma_theta_robot, &mut fc.gamma_theta_object, &mut fc.gamma_theta_sigma12, &mut fc.gamma_phi, &mut fc.gamma_sigma0, &mut fc.gamma_sigma1] {
        g.iter_mut().for_each(|v| *v /= 1000.0);
    }
    let free = run(&plant, &FrictionTracking::new(&cfg, fc.clone()).unwrap(), START, 1.0, Mode::Continuous);
    fc.projection = true;
    for mode in [Mode::Continuous, Mode::Sampled] {
        let ctrl = FrictionTracking::new(&cfg, fc.clone()).unwrap();
        let b = ctrl.bounds.clone().unwrap();
        assert_eq!(b.lo.len(), ctrl.layout().z0() - 6, "bounds cover θ̂, φ̂, σ̂0, σ̂1");
        let tr = run(&plant, &ctrl, START, 1.0, mode);
        let touched = check_bounds(&b, 6, &tr);
        eprintln!("6.2 {mode:?}: {touched} of {} estimates reached a bound", b.lo.len());
        assert!(touched > 0, "no estimate reached a bound: the test could not fail");
        let left = count_outside(&b, 6, &free);
        eprintln!("6.2 without projection: {left} estimates leave the bounds");
        assert!(left > 0);
    }
}

fn field(e: Error) -> String {
    match e {
        Error::Config { field, .. } => field,
        other => panic!("not a config error: {other}"),
    }
}

#[test]
fn projection_bounds_are_checked() {
    let cfg = common::chapter6_config();
    let mut fc = FrictionTrackingConfig::chapter6(common::ptp_reference());
    fc.projection = true;
    // the default initial friction estimates are 1.5 × nominal: outside [0.9, 1.1]
    fc.bound_lower_scale = 0.9;
    fc.bound_upper_scale = 1.1;
    assert!(field(FrictionTracking::new(&cfg, fc.clone()).unwrap_err()).starts_with("controller.theta_lower["));
    fc.bound_upper_scale = 10.0;
    fc.bound_lower_scale = -1.0;
    assert!(field(FrictionTracking::new(&cfg, fc.clone()).unwrap_err()).starts_with("controller.bound_lower_scale"));
    fc.bound_lower_scale = 0.1;
    fc.sigma0_lower = vec![1.0, 2.0, 3.0];
    assert_eq!(field(FrictionTracking::new(&cfg, fc).unwrap_err()), "controller.sigma0_lower");
    let mut tc = TrackingConfig::chapter4(common::ptp_reference());
    tc.projection = true;
    tc.phi_upper = vec![1.0];
    assert!(field(Tracking::new(&cfg, tc).unwrap_err()).starts_with("controller.phi_lower["));
}

#[test]
fn robot_gains_take_8_or_8n_values() {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let mut dc = DscConfig::chapter7(common::ptp_reference());
    let one = run(&plant, &Dsc::new(&cfg, dc.clone()).unwrap(), START, 0.2, Mode::Sampled);
    let r1 = dc.w_theta_robot.clone();
    dc.w_theta_robot = r1.iter().chain(r1.iter()).copied().collect();
    let both = run(&plant, &Dsc::new(&cfg, dc.clone()).unwrap(), START, 0.2, Mode::Sampled);
    assert_eq!(one.xc, both.xc, "8 values must mean the same 8 for every robot");
    dc.w_theta_robot[8 + 6] *= 5.0;
    let own = run(&plant, &Dsc::new(&cfg, dc.clone()).unwrap(), START, 0.2, Mode::Sampled);
    assert_ne!(one.xc, own.xc, "robot 2's own entry must be used");
    dc.w_theta_robot.push(1.0);
    assert_eq!(field(Dsc::new(&cfg, dc).unwrap_err()), "controller.w_theta_robot");
    for n in [9usize, 16] {
        let mut fc = FrictionTrackingConfig::chapter6(common::ptp_reference());
        fc.gamma_theta_robot = vec![1.0; n];
        let r = FrictionTracking::new(&cfg, fc);
        assert_eq!(r.is_ok(), n == 16, "{n} values");
        let mut tc = TrackingConfig::chapter4(common::ptp_reference());
        tc.gamma_theta_robot = vec![1.0; n];
        let r = Tracking::new(&cfg, tc);
        if n == 9 {
            assert_eq!(field(r.unwrap_err()), "controller.gamma_theta_robot");
        } else {
            assert!(r.is_ok());
        }
    }
}

/// `estimates_hat0` replaces the scaled initial estimates element by element: the
/// scaled values given explicitly reproduce the run bit for bit, a changed element
/// is used, and lengths and bounds are checked.
#[test]
fn dsc_explicit_initial_estimates() {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let dc = DscConfig::chapter7(common::ptp_reference());
    let ctrl = Dsc::new(&cfg, dc.clone()).unwrap();
    let nb = ctrl.bounds.lo.len();
    let base = run(&plant, &ctrl, START, 0.1, Mode::Sampled);
    let mut ex = dc.clone();
    ex.estimates_hat0 = base.xc[..nb].to_vec();
    let same = run(&plant, &Dsc::new(&cfg, ex.clone()).unwrap(), START, 0.1, Mode::Sampled);
    assert_eq!(base.xc, same.xc);
    ex.estimates_hat0[nb - 1] *= 2.0;
    let other = run(&plant, &Dsc::new(&cfg, ex.clone()).unwrap(), START, 0.1, Mode::Sampled);
    assert_eq!(other.xc[nb - 1], 2.0 * base.xc[nb - 1]);
    ex.estimates_hat0[nb - 1] = 100.0 * ctrl.bounds.hi[nb - 1];
    assert!(field(Dsc::new(&cfg, ex.clone()).unwrap_err()).starts_with("controller.sigma1_lower["));
    ex.estimates_hat0.pop();
    assert_eq!(field(Dsc::new(&cfg, ex).unwrap_err()), "controller.estimates_hat0");
}
