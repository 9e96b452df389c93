//! Development aid: one rig run with DSC or P control, printing the key metrics.
//! `cargo run --release --example rig_probe -- {dsc|p|dsc0|fixed} [delay] [res_mm] [valve_lag 0/1] [k_int] [f_int_d]`
use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::line_model::LineModel;
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, ProportionalTracking};
use cohydra_core::model::rig::{RigConfig, RigPlant};
use cohydra_core::sim::{simulate_rig, IntegratorKind, Mode, RigLoopConfig, SimOptions, XcMethod};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let kind = a.get(1).map(String::as_str).unwrap_or("dsc");
    let delay: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let res: f64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.038);
    let lag = a.get(4).map(|s| s != "0").unwrap_or(true);
    let k_int: f64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(2.25);
    let f_int_d: f64 = a.get(6).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let mut cfg = RigConfig::default();
    cfg.hydraulics.valve_lag = lag;
    cfg.hydraulics.supply_droop = 0.1;
    cfg.hydraulics.supply_ripple = 0.03;
    let plant = RigPlant::new(&cfg).unwrap();
    let periods: f64 = std::env::var("PERIODS").ok().and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let reference = ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods };
    let model = LineModel::new(&cfg, None).unwrap();
    let mut d: DscConfig = serde_json::from_value(serde_json::json!({
        "reference": reference, "lambda": [100.0], "tau0": [0.005], "k_d": [200.0], "k_f": [100.0, 200.0], "gamma_f": [0.01],
        "k_int": k_int, "f_int_d": [f_int_d], "w_theta_robot": [1.0 / 3.0], "w_theta_object": [1.0 / 3.0], "w_theta_sigma12": [0.5e5],
        "w_phi": [8e-12, 2e6], "w_sigma0": [1e9], "w_sigma1": [1e4], "gamma_z0": [1.0], "gamma_z1": [1.0]
    })).unwrap();
    if kind == "fixed" {
        d.w_theta_robot = vec![1e-12]; d.w_theta_object = vec![1e-12]; d.w_theta_sigma12 = vec![1e-12];
        d.w_phi = vec![1e-30, 1e-12]; d.w_sigma0 = vec![1e-12]; d.w_sigma1 = vec![1e-12];
    }
    if kind == "dsc0" { d.k_int = 0.0; }
    let ctrl: Box<dyn Controller> = if kind == "p" { Box::new(ProportionalTracking::new(model, 2000.0, &reference).unwrap()) } else { Box::new(Dsc::with_model(model, d).unwrap()) };
    let opts = SimOptions { duration: 5.0 * periods, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
    let mut rig = RigLoopConfig { network_delay: delay, ..Default::default() };
    if std::env::var("LOCAL").is_ok() {
        rig.object_position = cohydra_core::sim::ObjectPosition::Local;
    }
    rig.sensors.encoder_resolution = res * 1e-3;
    let x0 = plant.initial_state();
    let t0 = std::time::Instant::now();
    let tr = simulate_rig(&plant, ctrl.as_ref(), &x0, &opts, &rig, &mut |_| true).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let ns = tr.n_states;
    let n = tr.len();
    let (mut emax, mut fmin, mut fmax, mut umax, mut psmin, mut psmax) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for r in 0..n {
        let e = tr.x_d[3 * r] - tr.state[ns * r];
        if tr.t[r] > 0.5 { emax = emax.max(e.abs()); }
        fmin = fmin.min(tr.f_int[3 * r]);
        fmax = fmax.max(tr.f_int[3 * r]);
        umax = umax.max(tr.u[2 * r].abs()).max(tr.u[2 * r + 1].abs());
        let ps = tr.extra[6 * r + 5];
        psmin = psmin.min(ps); psmax = psmax.max(ps);
    }
    if let Ok(path) = std::env::var("DUMP") {
        let mut out = String::from("t,e,u0,u1,fint,x2mx1\n");
        for r in 0..n {
            out += &format!("{},{},{},{},{},{}\n", tr.t[r], tr.x_d[3 * r] - tr.state[ns * r], tr.u[2 * r], tr.u[2 * r + 1], tr.f_int[3 * r], tr.state[ns * r + 1] - tr.state[ns * r]);
        }
        std::fs::write(path, out).unwrap();
    }
    println!("{kind}: stopped {:?}; max|e| (t>0.5) {:.3} mm; F_int [{:.1}, {:.1}] N; max|u| {:.2} V; p_s [{:.2}, {:.2}] MPa; wall {:.3} s", tr.stopped, emax * 1e3, fmin, fmax, umax, psmin / 1e6, psmax / 1e6, wall);
}
