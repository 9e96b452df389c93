//! The stiff integrator on the plant: the Jacobians Rodas4 uses are linearize's (closed loop,
//! exactly) and the held plant's ∂f/∂x (finite differences agree), and a sampled run with Rodas4
//! agrees with dopri5 at tight tolerances.

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::control::tracking::Tracking;
use cohydra_core::control::Proportional;
use cohydra_core::sim::linearize::{closed_loop_jacobian, plant_jacobian};
use cohydra_core::sim::{linearize, simulate, DualScratch, IntegratorKind, Mode, SimOptions};
use cohydra_core::Plant;
use nalgebra::{DMatrix, Vector3};

/// The stiff R5 loop (K_int = 1e6) run for 20 ms with Rodas4: the plant, the controller and the
/// last recorded point (t, [plant state, controller state], held input).
fn stiff_point() -> (Plant, Tracking, f64, Vec<f64>, Vec<f64>) {
    let plant = common::free_benchmark(FrictionModel::Viscous);
    let mut cfg = common::tracking_cfg(common::ptp_reference());
    cfg.k_int = 1e6;
    let ctrl = Tracking::new(&plant.config, cfg).unwrap();
    let x0 = plant.static_state(&Vector3::new(1.15, -0.55, 0.0), &Vector3::zeros(), false).unwrap();
    let mut opts = common::continuous(0.02, 1e-6, 1e-8, 1);
    opts.integrator = IntegratorKind::Rodas4 { rtol: 1e-6, atol: 1e-8, h_max: 1e-3 };
    let tr = simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let (k, ns, nxc, nc) = (tr.len() - 1, tr.n_states, tr.n_xc, tr.n_cyl);
    let mut y = common::row(&tr.state, k, ns).to_vec();
    y.extend_from_slice(common::row(&tr.xc, k, nxc));
    (plant, ctrl, tr.t[k], y, common::row(&tr.u, k, nc).to_vec())
}

/// The closed-loop Jacobian of the continuous-mode Rodas4 is linearize's A, entry for entry, on
/// the stiff trajectory (where it has a mode far faster than the 1 ms period).
#[test]
fn the_continuous_loop_jacobian_is_linearizes_a() {
    let (plant, ctrl, t, y, _) = stiff_point();
    let n = y.len();
    let mut a = DMatrix::from_element(n, n, f64::NAN);
    closed_loop_jacobian(&plant, &ctrl, t, &y, &mut a, &mut DualScratch::new(n)).unwrap();
    let lin = linearize(&plant, &ctrl, t, &y).unwrap();
    assert_eq!(a, lin.a);
    let fastest = lin.eigenvalues.iter().map(|e| e.re).fold(0.0, f64::min);
    assert!(fastest < -1e6, "fastest mode {fastest:.3e} 1/s");
}

/// The held plant's Jacobian (sampled mode) agrees with central differences of `Plant::derivative`
/// at the same point, with its held input.
#[test]
fn the_held_plant_jacobian_matches_finite_differences() {
    let (plant, _, _, y, u) = stiff_point();
    let x = &y[..plant.n_states()];
    let n = x.len();
    let mut a = DMatrix::zeros(n, n);
    plant_jacobian(&plant, x, &u, &mut a, &mut DualScratch::new(n)).unwrap();
    let f = |x: &[f64]| {
        let mut dx = vec![0.0; n];
        plant.derivative(x, &u, &mut dx).unwrap();
        dx
    };
    // a typical size per entry: 1 mm / 1 mrad for the mechanics, the value itself for the rest
    let typ = |k: usize| x[k].abs().max(if k < 6 { 1e-3 } else { 1.0 });
    let mut worst = 0.0f64;
    for k in 0..n {
        let h = 1e-6 * typ(k);
        let shifted = |d: f64| f(&x.iter().enumerate().map(|(i, v)| if i == k { v + d } else { *v }).collect::<Vec<_>>());
        let (fp, fm) = (shifted(h), shifted(-h));
        let scale = (0..n).map(|i| a[(i, k)].abs()).fold(0.0, f64::max) + 1e-9;
        for i in 0..n {
            worst = worst.max(((fp[i] - fm[i]) / (2.0 * h) - a[(i, k)]).abs() / scale);
        }
    }
    // central differences with h = 1e-6 of the entry: truncation and rounding near 1e-8 of a column
    assert!(worst < 1e-5, "largest relative difference {worst:.3e}");
}

/// A sampled lift (the proportional baseline, 30 V/m, 0.3 s) with Rodas4 at rtol 1e-9 agrees with
/// dopri5 at rtol 1e-11. Measured: |ΔX| = 1.6e-11 m, |Δp| = 7.5e-9 P_s (1632 Rodas4 steps, 1792
/// dopri5 steps); the bounds are about 10× that.
#[test]
fn sampled_rodas4_agrees_with_dopri5() {
    let plant = common::benchmark();
    let ctrl = Proportional::new(&plant, 30.0, Vector3::new(1.15, -0.35, 0.0)).unwrap();
    let x0 = plant.initial_state().unwrap();
    let run = |integrator| {
        let opts = SimOptions { duration: 0.3, period: 1e-3, integrator, record_every: 1, mode: Mode::Sampled, xc_method: Default::default(), limits: Default::default() };
        simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap()
    };
    let ro = run(IntegratorKind::Rodas4 { rtol: 1e-9, atol: 1e-9, h_max: 1e-3 });
    let dp = run(IntegratorKind::Dopri5 { rtol: 1e-11, atol: 1e-11, h_max: 1e-3 });
    assert!(ro.stopped.is_none() && ro.len() == 301);
    let dx = ro.pose.iter().zip(&dp.pose).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let p_s = plant.hydraulics.p_s;
    let dpr = [(&ro.p_in, &dp.p_in), (&ro.p_out, &dp.p_out)].iter().flat_map(|(a, b)| a.iter().zip(b.iter()).map(|(x, y)| (x - y).abs() / p_s)).fold(0.0, f64::max);
    let rise = dp.pose[3 * 300 + 1] - dp.pose[1];
    assert!(rise > 5e-3, "the object rose only {rise} m");
    assert!(dx < 2e-10, "max |ΔX| = {dx:.3e} m");
    assert!(dpr < 1e-7, "max |Δp|/P_s = {dpr:.3e}");
}
