//! Criterion benchmarks of the per-step path: one plant derivative (2 robots,
//! LuGre on), one RK4 step, one controller period with the adaptive
//! integrator, the outputs, every controller's update, R15 (DSC) run
//! sampled at 1 kHz, and one closed-loop right-hand side split into its parts.
//! Run with `cargo bench`; compare figures as ratios within one run.

use std::hint::black_box;

use cohydra_core::config::{magnum, FrictionModel, PlantConfig};
use cohydra_core::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig};
use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::friction_tracking::{FrictionTracking, FrictionTrackingConfig};
use cohydra_core::control::regulating::{Regulating, RegulatingConfig, RegulatingVariant};
use cohydra_core::control::tracking::{Tracking, TrackingConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement, Proportional};
use cohydra_core::sim::{simulate, Dopri5, IntegratorKind, Mode, Rk4, SimOptions, System, XcMethod};
use cohydra_core::{Plant, Result};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

fn plant(model: FrictionModel, three: bool) -> Plant {
    let mut cfg = if three {
        PlantConfig::from_toml_str(include_str!("../../../python/cohydra/data/magnum3.toml")).unwrap()
    } else {
        magnum()
    };
    cfg.friction.model = model;
    cfg.ground.enabled = false;
    Plant::new(&cfg).unwrap()
}

/// A moving, loaded state away from equilibrium.
fn moving_state(p: &Plant) -> Vec<f64> {
    let mut x = p.static_state(&Vector3::new(1.15, -0.45, 0.02), &Vector3::new(50.0, 0.0, 10.0), false).unwrap();
    x[3] = 0.05;
    x[4] = 0.1;
    x[5] = -0.05;
    let nc = p.n_cyl();
    for c in 0..nc {
        x[6 + 2 * nc + c] = 2e-3;
    }
    x
}

struct Held<'a>(&'a Plant, [f64; 6]);
impl System for Held<'_> {
    fn dim(&self) -> usize {
        self.0.n_states()
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.0.derivative_t(y, &self.1, dy)
    }
}

fn benches(c: &mut Criterion) {
    let u = [1.0, -2.0, 0.5, -1.0, 2.0, -0.5];
    for (name, model) in [("lugre", FrictionModel::Lugre), ("viscous", FrictionModel::Viscous)] {
        let p = plant(model, false);
        let x = moving_state(&p);
        let mut dx = vec![0.0; x.len()];
        c.bench_function(&format!("derivative/2 robots/{name}"), |b| {
            b.iter(|| p.derivative_t(black_box(&x), black_box(&u), &mut dx).unwrap())
        });
    }
    let p3 = plant(FrictionModel::Lugre, true);
    let x3 = moving_state(&p3);
    let u3 = [0.5; 9];
    let mut dx3 = vec![0.0; x3.len()];
    c.bench_function("derivative/3 robots/lugre", |b| b.iter(|| p3.derivative_t(black_box(&x3), black_box(&u3), &mut dx3).unwrap()));

    let p = plant(FrictionModel::Lugre, false);
    let x = moving_state(&p);
    let mut dx = vec![0.0; x.len()];
    c.bench_function("derivative/2 robots/lugre/checked", |b| b.iter(|| p.derivative(black_box(&x), black_box(&u), &mut dx).unwrap()));
    let sys = Held(&p, u);
    let mut rk = Rk4::new(x.len());
    let mut y = x.clone();
    c.bench_function("rk4 step (dt = 1e-4 s)", |b| {
        b.iter(|| {
            y.copy_from_slice(&x);
            rk.step(&sys, 0.0, black_box(&mut y), 1e-4).unwrap()
        })
    });
    let mut dp = Dopri5::dopri5(x.len(), 1e-6, 1e-8, 1e-3);
    c.bench_function("dopri5 one 1 ms period (rtol 1e-6)", |b| {
        b.iter(|| {
            y.copy_from_slice(&x);
            dp.invalidate();
            dp.integrate(&sys, 0.0, 1e-3, black_box(&mut y)).unwrap()
        })
    });
    c.bench_function("outputs/2 robots", |b| b.iter(|| p.outputs(black_box(&x), black_box(&u)).unwrap()));
    let ctrl = Proportional::new(&p, 400.0, Vector3::new(1.15, -0.35, 0.0)).unwrap();
    let mut uo = [0.0; 6];
    c.bench_function("controller/proportional (measurement + update)", |b| {
        b.iter(|| {
            let m = Measurement::from_plant(&p, 0.0, black_box(&x), false).unwrap();
            ctrl.update(&m, &[], &mut uo, &mut []).unwrap();
        })
    });
}

fn controller_benches(c: &mut Criterion) {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    let p = Plant::new(&cfg).unwrap();
    let x = moving_state(&p);
    let m = Measurement::from_plant(&p, 0.3, &x, false).unwrap();
    let mut u = [0.0; 6];
    for (name, variant) in [("3.1 full", RegulatingVariant::Full), ("3.2 payload", RegulatingVariant::Payload), ("3.3 general", RegulatingVariant::General)] {
        let mut rc = RegulatingConfig::new(variant, 50.0, 1e-4, 10.0, 1.0, [1.15, -0.35, 0.0]);
        rc.g_hat0 = [0.0, 700.0, 0.0];
        rc.phi_hat0_scale = 0.5;
        let ctrl = Regulating::new(&cfg, rc).unwrap();
        let mut xc = vec![0.0; ctrl.n_states()];
        ctrl.init_state(&m, &mut xc).unwrap();
        let mut dxc = vec![0.0; xc.len()];
        c.bench_function(&format!("controller/{name} update"), |b| b.iter(|| ctrl.update(black_box(&m), &xc, &mut u, &mut dxc).unwrap()));
    }
    let tc = TrackingConfig::chapter4(ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 });
    let ctrl = Tracking::new(&cfg, tc).unwrap();
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&m, &mut xc).unwrap();
    let mut dxc = vec![0.0; xc.len()];
    c.bench_function("controller/4 tracking update", |b| b.iter(|| ctrl.update(black_box(&m), &xc, &mut u, &mut dxc).unwrap()));
    c.bench_function("controller/measurement (kinematics only)", |b| b.iter(|| Measurement::from_plant(&p, 0.3, black_box(&x), false).unwrap()));
}

fn friction_controller_benches(c: &mut Criterion) {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.friction.model = FrictionModel::Lugre;
    cfg.friction.f_st = 2200.0;
    cfg.friction.f_sl = 1500.0;
    let p = Plant::new(&cfg).unwrap();
    let x = moving_state(&p);
    let ptp = ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 };
    let sine = ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] };
    let mut u = [0.0; 6];
    let mut bench = |name: &str, ctrl: &dyn Controller, forces: bool| {
        let mut m = Measurement::from_plant(&p, 0.3, &x, forces).unwrap();
        if ctrl.needs_acceleration() {
            m.acc = Some(p.acceleration_t(&x).unwrap());
        }
        let mut xc = vec![0.0; ctrl.n_states()];
        ctrl.init_state(&m, &mut xc).unwrap();
        let mut dxc = vec![0.0; xc.len()];
        c.bench_function(name, |b| b.iter(|| ctrl.update(black_box(&m), &xc, &mut u, &mut dxc).unwrap()));
    };
    let mut dc = DscConfig::chapter7(ptp.clone());
    dc.k_int = 0.0;
    bench("controller/7 DSC update", &Dsc::new(&cfg, dc).unwrap(), false);
    bench("controller/7 DSC update (K_int 3, forces measured)", &Dsc::new(&cfg, DscConfig::chapter7(ptp.clone())).unwrap(), true);
    bench("controller/6.2 friction tracking update", &FrictionTracking::new(&cfg, FrictionTrackingConfig::chapter6(ptp.clone())).unwrap(), false);
    bench("controller/6.1 acceleration feedback update", &AccelFeedback::new(&cfg, AccelFeedbackConfig::chapter6(ptp)).unwrap(), false);
    c.bench_function("controller/measurement with contact forces", |b| b.iter(|| Measurement::from_plant(&p, 0.3, black_box(&x), true).unwrap()));
    // R15 (DSC, sinusoid, K_int 3) at 1 kHz with zero-order hold, one full 15 s run
    let ctrl = Dsc::new(&cfg, DscConfig::chapter7(sine)).unwrap();
    let x0 = p.static_state(&ctrl.reference.start(), &Vector3::zeros(), false).unwrap();
    let mut group = c.benchmark_group("R15 sampled 1 kHz (15 s simulated)");
    group.sample_size(10);
    for (name, integrator) in [("dopri5 rtol 1e-5", IntegratorKind::Dopri5 { rtol: 1e-5, atol: 1e-7, h_max: 1e-3 }), ("rk4 dt 1 ms", IntegratorKind::Rk4 { dt: 1e-3 })] {
        let opts = SimOptions { duration: 15.0, period: 1e-3, integrator, record_every: 10, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
        group.bench_function(name, |b| b.iter(|| simulate(&p, &ctrl, &x0, &opts, &mut |_| true).unwrap()));
    }
    group.finish();
}

/// The rig of Ch. 8: plant derivative, DSC update on the line mechanism, and a
/// whole 10 s R16-like run through the two-workstation loop.
fn rig_benches(c: &mut Criterion) {
    use cohydra_core::control::line_model::LineModel;
    use cohydra_core::model::rig::{RigConfig, RigPlant};
    use cohydra_core::model::PlantModel;
    use cohydra_core::sim::{simulate_rig, RigLoopConfig};
    let mut cfg = RigConfig::default();
    cfg.hydraulics.supply_droop = 0.1;
    cfg.hydraulics.supply_ripple = 0.03;
    let rig = RigPlant::new(&cfg).unwrap();
    let mut x = rig.initial_state();
    x[2] = 0.05;
    x[3] = 0.049;
    let mut dx = vec![0.0; x.len()];
    c.bench_function("rig/plant derivative", |b| b.iter(|| rig.derivative_at(0.1, black_box(&x), &[1.0, -1.0], &mut dx).unwrap()));
    let reference = ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods: 2.0 };
    let dc: DscConfig = serde_json::from_value(serde_json::json!({
        "reference": reference, "lambda": [100.0], "tau0": [0.005], "k_d": [200.0], "k_f": [100.0, 200.0], "gamma_f": [0.01],
        "k_int": 2.25, "f_int_d": [0.0], "w_theta_robot": [1.0 / 3.0], "w_theta_object": [1.0 / 3.0], "w_theta_sigma12": [0.5e5],
        "w_phi": [8e-12, 2e6], "w_sigma0": [1e9], "w_sigma1": [1e4], "gamma_z0": [1.0], "gamma_z1": [1.0]
    }))
    .unwrap();
    let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), dc).unwrap();
    let m = rig.measure(0.1, &x, cohydra_core::control::Needs::new(true, false)).unwrap();
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&m, &mut xc).unwrap();
    let mut dxc = vec![0.0; xc.len()];
    let mut u = [0.0; 2];
    c.bench_function("rig/DSC update (line mechanism)", |b| b.iter(|| ctrl.update(black_box(&m), &xc, &mut u, &mut dxc).unwrap()));
    let mut group = c.benchmark_group("rig R16 (10 s simulated, 1 kHz, two workstations)");
    group.sample_size(10);
    let opts = SimOptions { duration: 10.0, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
    let x0 = rig.initial_state();
    group.bench_function("rk4 dt 0.1 ms", |b| b.iter(|| simulate_rig(&rig, &ctrl, &x0, &opts, &RigLoopConfig::default(), &mut |_| true).unwrap()));
    group.finish();
}

/// Where one closed-loop right-hand side of R15 (2 robots, LuGre, DSC with K_int 3) goes: the robot
/// terms (kinematics and arm dynamics H, C, G), the closed-chain assembly, M's factorization and
/// solve, the hydraulics and the friction of the six cylinders, the measurement and the controller;
/// then the whole right-hand side in one pass (`measured_derivative`) and as measure-then-derive.
fn rhs_split_benches(c: &mut Criterion) {
    use cohydra_core::model::closed_chain::assemble;
    use cohydra_core::model::PlantModel;
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.friction.model = FrictionModel::Lugre;
    let p = Plant::new(&cfg).unwrap();
    let x = moving_state(&p);
    let sine = ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] };
    let ctrl = Dsc::new(&cfg, DscConfig::chapter7(sine)).unwrap();
    let needs = cohydra_core::control::Needs::of(&ctrl);
    let m0 = Measurement::measure_plant(&p, 0.3, &x, needs).unwrap();
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&m0, &mut xc).unwrap();
    let mut dxc = vec![0.0; xc.len()];
    let (pose, vel) = (Vector3::new(x[0], x[1], x[2]), Vector3::new(x[3], x[4], x[5]));
    let terms = p.robot_terms(&pose, &vel).unwrap();
    let n = p.n_robots();
    let chain = assemble(&terms[..n], p.object.mass_matrix(), p.object.gravity());
    let l = p.layout;
    let mut g = c.benchmark_group("rhs split (R15: 2 robots, LuGre, DSC)");
    g.bench_function("1 robot terms (kinematics, H, C, G)", |b| b.iter(|| p.robot_terms(black_box(&pose), black_box(&vel)).unwrap()));
    g.bench_function("2 closed-chain assembly", |b| b.iter(|| assemble(black_box(&terms[..n]), p.object.mass_matrix(), p.object.gravity())));
    let rhs = Vector3::new(10.0, -700.0, 3.0);
    g.bench_function("3 factorization and solve", |b| b.iter(|| black_box(chain.m).cholesky().unwrap().solve(black_box(&rhs))));
    let hy = &p.hydraulics;
    g.bench_function("4 hydraulics (6 cylinders)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for k in 0..p.n_cyl() {
                let act = &p.robots[k / 3].actuators[k % 3];
                let (a, d) = hy.pressure_rates_at_spool(act, black_box(0.3), black_box(0.01), x[l.p_in() + k], x[l.p_out() + k], black_box(0.2));
                acc += a + d;
            }
            acc
        })
    });
    g.bench_function("5 friction (6 cylinders)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for k in 0..p.n_cyl() {
                let (f, zd) = p.friction.eval(black_box(0.01 * k as f64), x[l.z() + k]);
                acc += f + zd;
            }
            acc
        })
    });
    g.bench_function("6 measurement from the evaluation", |b| {
        let ev = p.evaluate(&x).unwrap();
        b.iter(|| Measurement::from_eval(&p, 0.3, black_box(&x), &ev, needs.forces, needs.acceleration))
    });
    let mut u = [0.0; 6];
    g.bench_function("7 controller update (DSC)", |b| b.iter(|| ctrl.update(black_box(&m0), &xc, &mut u, &mut dxc).unwrap()));
    let mut dx = vec![0.0; x.len()];
    g.bench_function("8 plant evaluate + derivative_from", |b| {
        b.iter(|| {
            let ev = p.evaluate(black_box(&x)).unwrap();
            p.derivative_from(&x, &u, &ev, &mut dx);
        })
    });
    let mut law = |m: &Measurement, u: &mut [f64]| ctrl.update(m, &xc, u, &mut dxc);
    g.bench_function("9 closed-loop rhs, one pass", |b| {
        b.iter(|| PlantModel::measured_derivative(&p, 0.3, black_box(&x), needs, &mut u, &mut law, &mut dx).unwrap())
    });
    g.bench_function("10 closed-loop rhs, measure then derive", |b| {
        b.iter(|| {
            let m = Measurement::measure_plant(&p, 0.3, black_box(&x), needs).unwrap();
            law(&m, &mut u).unwrap();
            p.derivative_t(&x, &u, &mut dx).unwrap();
        })
    });
    g.finish();
}

criterion_group! {
    name = plant_benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches, controller_benches, friction_controller_benches, rig_benches, rhs_split_benches
}
criterion_main!(plant_benches);
