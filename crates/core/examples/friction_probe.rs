//! Probe the Ch. 6–7 friction-compensating controllers (development aid).
//! `cargo run --release --example friction_probe -- dsc ptp 3 continuous`
use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig};
use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::friction_comp::AbsForm;
use cohydra_core::control::friction_tracking::{FrictionTracking, FrictionTrackingConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::Controller;
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
use cohydra_core::Plant;
use nalgebra::Vector3;

/// The probe's environment overrides (EXACT, FRIC, PHI, THR, THO) on a Ch. 6 controller config.
macro_rules! with_env {
    ($fc:ident, $k_int:expr) => {
        $fc.k_int = $k_int;
        if std::env::var("EXACT").is_ok() {
            ($fc.theta_hat0_scale_robot, $fc.theta_hat0_scale_object, $fc.friction_hat0_scale, $fc.phi_hat0_scale) = (1.0, 1.0, 1.0, 1.0);
        }
        for (key, slot) in [("FRIC", &mut $fc.friction_hat0_scale), ("PHI", &mut $fc.phi_hat0_scale), ("THR", &mut $fc.theta_hat0_scale_robot), ("THO", &mut $fc.theta_hat0_scale_object)] {
            if let Ok(v) = std::env::var(key) {
                *slot = v.parse().unwrap();
            }
        }
    };
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let kind = a.get(1).cloned().unwrap_or_else(|| "dsc".into());
    let sine = a.get(2).map(String::as_str) == Some("sine");
    let k_int: f64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let mode = a.get(4).cloned().unwrap_or_else(|| "continuous".into());
    let period: f64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(1e-3);
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.friction.model = FrictionModel::Lugre;
    cfg.friction.f_st = 2200.0;
    cfg.friction.f_sl = 1500.0;
    let reference = if sine {
        ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] }
    } else {
        ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 }
    };
    let plant = Plant::new(&cfg).unwrap();
    let ctrl: Box<dyn Controller> = match kind.as_str() {
        "ft" | "ft_tanh" => {
            let mut fc = FrictionTrackingConfig::chapter6(reference.clone());
            with_env!(fc, k_int);
            if kind == "ft_tanh" {
                fc.abs_form = AbsForm::Tanh { eps: 1e-3, k_ds: 100.0 };
            }
            Box::new(FrictionTracking::new(&cfg, fc).unwrap())
        }
        "af" => {
            let mut fc = AccelFeedbackConfig::chapter6(reference.clone());
            with_env!(fc, k_int);
            Box::new(AccelFeedback::new(&cfg, fc).unwrap())
        }
        _ => {
            let mut dc = DscConfig::chapter7(reference.clone());
            dc.k_int = k_int;
            if std::env::var("EXACT").is_ok() {
                (dc.theta_hat0_scale_robot, dc.theta_hat0_scale_object, dc.friction_hat0_scale, dc.phi_hat0_scale) = (1.0, 1.0, 1.0, 1.0);
            }
            Box::new(Dsc::new(&cfg, dc).unwrap())
        }
    };
    let start = ctrl.reference(0.0);
    let x0 = plant.static_state(&start, &Vector3::zeros(), false).unwrap();
    let dur = if sine { 15.0 } else { 6.0 };
    let (m, xm) = match mode.as_str() {
        "continuous" => (Mode::Continuous, XcMethod::Euler),
        "rk4" => (Mode::Sampled, XcMethod::Rk4),
        _ => (Mode::Sampled, XcMethod::Euler),
    };
    let integrator = if std::env::var("RK4").is_ok() { IntegratorKind::Rk4 { dt: period } } else if m == Mode::Continuous { IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 1e-3 } } else { IntegratorKind::Dopri5 { rtol: 1e-5, atol: 1e-7, h_max: period } };
    let opts = SimOptions { duration: dur, period, integrator, record_every: 10, mode: m, xc_method: xm, limits: Default::default() };
    let t0 = std::time::Instant::now();
    let tr = match simulate(&plant, ctrl.as_ref(), &x0, &opts, &mut |_| true) {
        Ok(t) => t,
        Err(e) => {
            println!("{e}");
            return;
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let ns = tr.n_states;
    let (mut emax, mut emax_late, mut umax, mut fint) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for r in 0..tr.len() {
        let x = &tr.state[r * ns..];
        let e = ((x[0] - tr.x_d[3 * r]).powi(2) + (x[1] - tr.x_d[3 * r + 1]).powi(2)).sqrt();
        emax = emax.max(e);
        if tr.t[r] > 2.0 {
            emax_late = emax_late.max(e);
        }
        for k in 0..tr.n_cyl {
            umax = umax.max(tr.u[r * tr.n_cyl + k].abs());
        }
        if tr.t[r] > dur - 1.0 {
            fint = fint.max(tr.f_int[3 * r].abs());
        }
    }
    let last = tr.len() - 1;
    println!(
        "{kind} sine={sine} k_int={k_int} {mode}: t_end {:.2} stopped {:?} emax {:.3} mm, after 2 s {:.3} mm, |u|max {:.2}, F_int,x late {:.1} N, F_int end {:?}, wall {:.2} s ({:.0}x), steps {:?}",
        tr.t[last], tr.stopped, emax * 1e3, emax_late * 1e3, umax, fint, &tr.f_int[3 * last..3 * last + 3], wall, dur / wall, tr.steps
    );
}
