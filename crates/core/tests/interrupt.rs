//! A stop requested through the progress callback ends a run with the typed
//! `Error::Interrupted` at the simulated time it was noticed — triggered by a
//! count of progress calls, never by wall-clock time.

mod common;

use cohydra_core::control::Proportional;
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions};
use cohydra_core::Error;
use nalgebra::Vector3;

fn options(duration: f64) -> SimOptions {
    SimOptions { duration, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1, mode: Mode::Sampled, xc_method: Default::default(), limits: Default::default() }
}

#[test]
fn a_refused_progress_call_interrupts_at_its_sample() {
    let plant = common::benchmark();
    let ctrl = Proportional::new(&plant, 30.0, Vector3::new(1.15, -0.35, 0.0)).unwrap();
    let x0 = plant.initial_state().unwrap();
    // progress is called every n_samples/100 = 10 periods; refuse the fourth call (sample 30)
    let mut calls = 0;
    let mut progress = |_f: f64| {
        calls += 1;
        calls < 4
    };
    match simulate(&plant, &ctrl, &x0, &options(1.0), &mut progress) {
        Err(Error::Interrupted { t }) => assert!((t - 0.031).abs() < 1e-12, "t = {t}"),
        other => panic!("expected Error::Interrupted, got {other:?}"),
    }
    // an accepting callback lets the same run finish
    let tr = simulate(&plant, &ctrl, &x0, &options(1.0), &mut |_| true).unwrap();
    assert_eq!(tr.len(), 1001);
    assert!(tr.stopped.is_none());
}
