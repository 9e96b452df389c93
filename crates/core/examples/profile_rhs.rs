//! The per-step work of R15 (2 robots, LuGre, DSC), repeated, for profilers that count
//! instructions rather than seconds (the machines are too noisy for 1.5× decisions by time):
//!
//! ```text
//! cargo build --release --example profile_rhs
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/profile_rhs derivative 20000
//! callgrind_annotate cg.out | head -40
//! ```
//!
//! `WHAT` is `derivative` (the plant derivative of the criterion benchmark "derivative/2 robots/lugre"),
//! `dsc` (the DSC update of "controller/7 DSC update"), `r15` (the whole R15 run sampled at 1 kHz with
//! one RK4 step per period) or `none` (the set-up alone, to subtract). It prints the wall time per
//! repetition; under callgrind, (total − `none`'s total) / N is the instruction count of one repetition.
//! Only public API that predates the performance work is used, so the same file builds against an
//! older checkout for a baseline.

use std::hint::black_box;
use std::time::Instant;

use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
use cohydra_core::Plant;
use nalgebra::Vector3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("derivative", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);

    // the set-up of the criterion benchmarks: magnum, ground off, a moving, loaded state
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.friction.model = FrictionModel::Lugre;
    let p = Plant::new(&cfg).unwrap();
    let mut x = p.static_state(&Vector3::new(1.15, -0.45, 0.02), &Vector3::new(50.0, 0.0, 10.0), false).unwrap();
    x[3] = 0.05;
    x[4] = 0.1;
    x[5] = -0.05;
    let nc = p.n_cyl();
    for c in 0..nc {
        x[6 + 2 * nc + c] = 2e-3;
    }
    let u = [1.0, -2.0, 0.5, -1.0, 2.0, -0.5];

    let start = Instant::now();
    match what {
        "none" => {}
        "derivative" => {
            let mut dx = vec![0.0; x.len()];
            for _ in 0..n {
                p.derivative_t(black_box(&x), black_box(&u), &mut dx).unwrap();
            }
            black_box(&dx);
        }
        "dsc" => {
            let mut fcfg = cfg.clone();
            fcfg.friction.f_st = 2200.0;
            fcfg.friction.f_sl = 1500.0;
            let ptp = ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 };
            let mut dc = DscConfig::chapter7(ptp);
            dc.k_int = 0.0;
            let ctrl = Dsc::new(&fcfg, dc).unwrap();
            let fp = Plant::new(&fcfg).unwrap();
            let m = Measurement::from_plant(&fp, 0.3, &x, false).unwrap();
            let mut xc = vec![0.0; ctrl.n_states()];
            ctrl.init_state(&m, &mut xc).unwrap();
            let (mut uo, mut dxc) = ([0.0; 6], vec![0.0; xc.len()]);
            for _ in 0..n {
                ctrl.update(black_box(&m), &xc, &mut uo, &mut dxc).unwrap();
            }
            black_box(&dxc);
        }
        "r15" => {
            let sine = ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] };
            let ctrl = Dsc::new(&cfg, DscConfig::chapter7(sine)).unwrap();
            let x0 = p.static_state(&ctrl.reference.start(), &Vector3::zeros(), false).unwrap();
            let opts = SimOptions { duration: 15.0, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-3 }, record_every: 10, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
            for _ in 0..n {
                black_box(simulate(&p, &ctrl, &x0, &opts, &mut |_| true).unwrap());
            }
        }
        other => {
            eprintln!("unknown WHAT {other:?}: derivative | dsc | r15 | none");
            std::process::exit(2);
        }
    }
    let per = start.elapsed().as_secs_f64() / n.max(1) as f64;
    println!("{what}: {n} repetitions, {:.3} µs each", per * 1e6);
}
