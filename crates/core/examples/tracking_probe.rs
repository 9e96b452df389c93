//! Probe the Ch. 4 tracking controller on ptp / sine (development aid).
//! `cargo run --release --example tracking_probe -- ptp viscous 0`
use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::tracking::{Tracking, TrackingConfig};
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions};
use cohydra_core::Plant;
use nalgebra::Vector3;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let sine = a.get(1).map(String::as_str) == Some("sine");
    let lugre = a.get(2).map(String::as_str) == Some("lugre");
    let k_int: f64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let sampled = a.get(4).map(String::as_str) == Some("sampled");
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    if lugre {
        cfg.friction.model = FrictionModel::Lugre;
    }
    let reference = if sine {
        ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] }
    } else {
        ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 }
    };
    let plant = Plant::new(&cfg).unwrap();
    let mut tc = TrackingConfig::chapter4(reference);
    tc.k_int = k_int;
    let ctrl = Tracking::new(&cfg, tc).unwrap();
    let start = ctrl.reference.start();
    let x0 = plant.static_state(&start, &Vector3::zeros(), false).unwrap();
    let dur = if sine { 16.0 } else { 6.0 };
    let opts = SimOptions {
        duration: dur, period: 1e-3,
        integrator: if sampled { IntegratorKind::Rk4 { dt: 1e-4 } } else { IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 1e-3 } },
        record_every: 10, mode: if sampled { Mode::Sampled } else { Mode::Continuous }, xc_method: Default::default(), limits: Default::default(),
    };
    let t0 = std::time::Instant::now();
    let tr = match simulate(&plant, &ctrl, &x0, &opts, &mut |_| true) { Ok(t) => t, Err(e) => { println!("{e}"); return; } };
    let ns = tr.n_states;
    let nx = tr.n_xc;
    let mut emax = 0.0f64;
    for r in 0..tr.len() {
        let x = &tr.state[r * ns..];
        let e = ((x[0] - tr.x_d[3 * r]).powi(2) + (x[1] - tr.x_d[3 * r + 1]).powi(2)).sqrt();
        emax = emax.max(e);
        if r % (tr.len() / 24).max(1) == 0 {
            let umax = tr.u[r * 6..r * 6 + 6].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let xc = &tr.xc[r * nx..(r + 1) * nx];
            println!("t {:6.2} yd {:8.4} e {:9.3} mm | lift {:7.1} {:7.1} | Fint {:8.1} {:8.1} {:8.1} | |u| {:5.2} | m_hat {:.2} phi0 {:.3}",
                tr.t[r], tr.x_d[3*r+1], 1e3 * e, tr.f_c[r * 6 + 1], tr.f_c[r * 6 + 4], tr.f_int[3 * r], tr.f_int[3 * r + 1], tr.f_int[3 * r + 2], umax, xc[6 + 16], xc[6 + 18]);
        }
    }
    println!("stopped: {:?}", tr.stopped);
    println!("max |e| {:.3} mm; wall {:.2}s, steps {:?}", 1e3 * emax, t0.elapsed().as_secs_f64(), tr.steps);
}
