//! Dynamic surface control (thesis Ch. 7): how the ultimate tracking error depends on K_d
//! and on the filter time constant τ0. The DSC bound (7.40)–(7.46) shrinks with 1/K_d and,
//! through the filter error |F^d − F̄| ≲ τ0 |dF̄/dt|, with τ0.
//!
//! Setting: R15-like, the Ch. 6 LuGre plant (F_st 2200 N, F_sl 1500 N), continuous mode
//! (dopri5, rtol 1e-8), a 1 Hz, 2 cm sinusoid in y about (1.15, −0.40, 0) for 8 periods.
//! Measure: max ‖(e_x, e_y)‖ over the last period (after the start transient: 0.04–1 mm
//! here, orders of magnitude above the integration error on positions).
//!
//! Measured (max ‖e‖ over the 8th period, mm):
//!
//! | K_d (τ0 = 0.01 s)     | 1000   | 2000   | 4000   |
//! |-----------------------|--------|--------|--------|
//! | Ch. 7 adaptive        | 0.337  | 0.247  | 0.165  |
//!
//! | τ0 (K_d = 2000)       | 0.04   | 0.02   | 0.01   | 0.005  | 0.0025 |
//! |-----------------------|--------|--------|--------|--------|--------|
//! | Ch. 7 adaptive        | 0.100  | 0.145  | 0.247  | 0.308  | 0.339  |
//! | exact, no adaptation  | 0.625  | 0.311  | 0.155  | 0.077  | 0.039  |
//!
//! So the error shrinks with K_d, and with τ0 when the estimates are exact (∝ τ0, as the
//! bound says), but with the Ch. 7 initial estimates (θ̂ 1.5×/0.5×, φ̂ 0.5×, friction 1.5×)
//! and adaptation gains it **grows** as τ0 shrinks: the adaptation transient, not the
//! filter, sets the error on this run. The tests assert all three facts.
#![allow(clippy::needless_range_loop)]

mod common;

use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::sim::simulate;
use cohydra_core::Plant;
use nalgebra::Vector3;

const PERIODS: f64 = 8.0;

fn sine() -> ReferenceConfig {
    ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.02], frequencies: vec![1.0], periods: vec![PERIODS] }
}

/// max ‖(e_x, e_y)‖ (m) over the last period. `exact`: initial estimates at the nominal
/// (true) values and every adaptation gain w × 1e-30 (the estimates stay put).
fn ultimate_error(k_d: f64, tau0: f64, exact: bool) -> f64 {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let mut dc = DscConfig::chapter7(sine());
    dc.k_d = vec![k_d];
    dc.tau0 = vec![tau0];
    if exact {
        dc.theta_hat0_scale_robot = 1.0;
        dc.theta_hat0_scale_object = 1.0;
        dc.friction_hat0_scale = 1.0;
        dc.phi_hat0_scale = 1.0;
        for v in [&mut dc.w_theta_robot, &mut dc.w_theta_object, &mut dc.w_theta_sigma12, &mut dc.w_phi, &mut dc.w_sigma0, &mut dc.w_sigma1] {
            v.iter_mut().for_each(|w| *w *= 1e-30);
        }
    }
    let ctrl = Dsc::new(&cfg, dc).unwrap();
    let x0 = plant.static_state(&Vector3::new(1.15, -0.40, 0.0), &Vector3::zeros(), false).unwrap();
    let tr = simulate(&plant, &ctrl, &x0, &common::continuous(PERIODS, 1e-8, 1e-10, 1), &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let ns = tr.n_states;
    let mut e = 0.0f64;
    for k in 0..tr.len() {
        if tr.t[k] >= PERIODS - 1.0 {
            let ex = tr.state[k * ns] - tr.x_d[k * 3];
            let ey = tr.state[k * ns + 1] - tr.x_d[k * 3 + 1];
            e = e.max(ex.hypot(ey));
        }
    }
    e
}

fn sweep(label: &str, points: &[(f64, f64)], exact: bool) -> Vec<f64> {
    points
        .iter()
        .map(|&(k, t)| {
            let e = ultimate_error(k, t, exact);
            eprintln!("{label}: K_d {k:6.0}, τ0 {t:.4} s: max ‖e‖ over the last period {:.4} mm", e * 1e3);
            e
        })
        .collect()
}

/// K_d ∈ {1000, 2000, 4000} at τ0 = 0.01 s, Ch. 7 settings: strictly decreasing.
#[test]
fn ultimate_error_shrinks_as_k_d_grows() {
    let e = sweep("Ch. 7", &[(1000.0, 0.01), (2000.0, 0.01), (4000.0, 0.01)], false);
    assert!(e[1] < e[0] && e[2] < e[1], "{e:?}");
}

/// τ0 ∈ {0.04, 0.02, 0.01} at K_d = 2000 with exact, non-adapting estimates: strictly
/// decreasing, and about proportional to τ0 (each halving within 0.4–0.6×).
#[test]
fn with_exact_estimates_the_error_shrinks_with_tau0() {
    let e = sweep("exact", &[(2000.0, 0.04), (2000.0, 0.02), (2000.0, 0.01)], true);
    for w in e.windows(2) {
        let r = w[1] / w[0];
        assert!(r > 0.4 && r < 0.6, "halving τ0 scaled the error by {r}: {e:?}");
    }
}

/// The same τ0 sweep with the Ch. 7 adaptive settings: the error *grows* as τ0 shrinks
/// (the monotonicity one would expect from the bound fails here; see the module doc).
/// This records the measured fact; if it changes, the module doc and the report must too.
#[test]
fn with_ch7_adaptation_the_tau0_trend_is_reversed() {
    let e = sweep("Ch. 7", &[(2000.0, 0.04), (2000.0, 0.02), (2000.0, 0.01)], false);
    assert!(e[0] < e[1] && e[1] < e[2], "{e:?}");
}
