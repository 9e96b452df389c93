//! Probe the Ch. 3 regulating controllers on the lift (development aid).
//! `cargo run --release --example regulating_probe -- payload 50 1e-4 10 1 20`
use cohydra_core::config::magnum;
use cohydra_core::control::regulating::{Regulating, RegulatingConfig, RegulatingVariant};
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions};
use cohydra_core::Plant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let variant = match a.get(1).map(String::as_str).unwrap_or("payload") {
        "full" => RegulatingVariant::Full,
        "general" => RegulatingVariant::General,
        _ => RegulatingVariant::Payload,
    };
    let f = |i: usize, d: f64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (kp, gamma, kf, ki, dur) = (f(2, 50.0), f(3, 1e-4), f(4, 10.0), f(5, 1.0), f(6, 20.0));
    let cfg = magnum();
    let plant = Plant::new(&cfg).unwrap();
    let x0 = plant.initial_state().unwrap();
    let mut rc = RegulatingConfig::new(variant, kp, gamma, kf, ki, [1.15, -0.35, 0.0]);
    rc.k_int = f(7, 0.0);
    rc.phi_hat0_scale = f(8, 1.0);
    let ctrl = Regulating::new(&cfg, rc).unwrap();
    let opts = SimOptions { duration: dur, period: 1e-3, integrator: IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 1e-3 }, record_every: 100, mode: Mode::Continuous, xc_method: Default::default(), limits: Default::default() };
    let t0 = std::time::Instant::now();
    let tr = simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap();
    let ns = tr.n_states;
    for r in (0..tr.len()).step_by((tr.len() / 20).max(1)) {
        let x = &tr.state[r * ns..];
        let xc = &tr.xc[r * tr.n_xc..(r + 1) * tr.n_xc];
        let umax = tr.u[r * 6..r * 6 + 6].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        println!(
            "t {:6.2} y {:8.4} x {:8.5} psi {:9.2e} | lift {:7.1} {:7.1} | Fint {:8.1} {:8.1} {:8.1} | |u| {:5.2} | xc {:?}",
            tr.t[r], x[1], x[0], x[2], tr.f_c[r * 6 + 1], tr.f_c[r * 6 + 4], tr.f_int[3 * r], tr.f_int[3 * r + 1], tr.f_int[3 * r + 2], umax,
            xc.iter().take(3).map(|v| format!("{v:.2}")).collect::<Vec<_>>()
        );
    }
    println!("wall {:.2}s, steps {:?}", t0.elapsed().as_secs_f64(), tr.steps);
}
