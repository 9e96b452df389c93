//! The test rig of thesis Ch. 8 as a second plant: the same DSC code on the
//! planar chain and on the single-axis line; the two-workstation loop reduces
//! to the plain sampled loop when its sensors are ideal and the network has
//! no delay; noise and delays are reproducible from a seed; the spring-coupled
//! object approaches the rigid one as the spring stiffens.
#![allow(clippy::needless_range_loop)]

mod common;

use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::line_model::LineModel;
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Mechanism};
use cohydra_core::model::rig::{RigConfig, RigPlant};
use cohydra_core::model::PlantModel;
use cohydra_core::sim::{simulate, simulate_rig, IntegratorKind, Mode, RigLoopConfig, SimOptions, Trajectory, XcMethod};
use cohydra_core::Plant;
use nalgebra::Vector3;

fn travel() -> ReferenceConfig {
    ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods: 1.0 }
}

/// Table 8.1 of the thesis (w_θ diag(1, 1e5) for (M, σ12): 1/3 per mass, ½·1e5 per σ12, see `LineModel`).
fn table_8_1(reference: ReferenceConfig) -> DscConfig {
    serde_json::from_value(serde_json::json!({
        "reference": reference, "lambda": [100.0], "tau0": [0.005], "k_d": [200.0], "k_f": [100.0, 200.0], "gamma_f": [0.01],
        "k_int": 2.25, "f_int_d": [0.0], "w_theta_robot": [1.0 / 3.0], "w_theta_object": [1.0 / 3.0], "w_theta_sigma12": [0.5e5],
        "w_phi": [8e-12, 2e6], "w_sigma0": [1e9], "w_sigma1": [1e4], "gamma_z0": [1.0], "gamma_z1": [1.0]
    }))
    .unwrap()
}

fn ideal_rig() -> RigConfig {
    let mut cfg = RigConfig::default();
    cfg.object.rigid = true;
    cfg.hydraulics.valve_lag = false;
    cfg
}

fn sampled(duration: f64, dt: f64) -> SimOptions {
    SimOptions { duration, period: 1e-3, integrator: IntegratorKind::Rk4 { dt }, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() }
}

/// max |e_x| after `t_from` (m) and the internal-force range (N).
fn metrics(tr: &Trajectory, t_from: f64) -> (f64, f64, f64) {
    let ns = tr.n_states;
    let (mut e, mut lo, mut hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for r in 0..tr.len() {
        if tr.t[r] >= t_from {
            e = e.max((tr.x_d[3 * r] - tr.state[ns * r]).abs());
        }
        lo = lo.min(tr.f_int[3 * r]);
        hi = hi.max(tr.f_int[3 * r]);
    }
    (e, lo, hi)
}

/// One generic function builds and runs the DSC on any mechanism: the
/// controller code is `Dsc<M>::update_t` for both the planar chain
/// (object DOF 3, 3R arms) and the rig (object DOF 1, one prismatic joint per robot).
fn dsc_on<M: Mechanism + 'static>(model: M, cfg: DscConfig, plant: &dyn PlantModel, x0: &[f64], opts: &SimOptions) -> Trajectory {
    let ctrl = Dsc::with_model(model, cfg).unwrap();
    assert_eq!(ctrl.n_states(), ctrl.layout().end() + ctrl.model.nc());
    simulate(plant, &ctrl, x0, opts, &mut |_| true).unwrap()
}

#[test]
fn the_same_dsc_code_runs_on_the_planar_chain_and_on_the_rig() {
    // planar: R15-like 1 Hz, 2 cm sinusoid on the Ch. 6 plant, sampled at 1 kHz
    let pcfg = common::chapter6_config();
    let plant = Plant::new(&pcfg).unwrap();
    let sine = ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.02], frequencies: vec![1.0], periods: vec![3.0] };
    let x0 = plant.static_state(&Vector3::new(1.15, -0.40, 0.0), &Vector3::zeros(), false).unwrap();
    let model = cohydra_core::control::model::ControllerModel::new(&pcfg).unwrap();
    let tr = dsc_on(model, DscConfig::chapter7(sine), &plant, &x0, &sampled(3.0, 1e-3));
    assert!(tr.stopped.is_none());
    let ns = tr.n_states;
    let e_planar = (0..tr.len()).filter(|&r| tr.t[r] > 2.0).map(|r| (tr.x_d[3 * r + 1] - tr.state[ns * r + 1]).abs()).fold(0.0, f64::max);
    // the rig: rigid, ideal valves, through the plain loop with ideal sensors
    let rcfg = ideal_rig();
    let rig = RigPlant::new(&rcfg).unwrap();
    let line = LineModel::new(&rcfg, None).unwrap();
    assert_eq!((line.dof(), line.n_theta_robot(), line.n_theta()), (1, 1, 3));
    let tr2 = dsc_on(line, table_8_1(travel()), &rig, &rig.initial_state(), &sampled(5.0, 1e-4));
    assert!(tr2.stopped.is_none());
    let (e_line, lo, hi) = metrics(&tr2, 0.5);
    // both track: measured 0.40 mm (planar, last period) and 1.1 mm (rig)
    assert!(e_planar < 1e-3, "planar {e_planar}");
    assert!(e_line < 2e-3, "rig {e_line}");
    assert!(lo > -200.0 && hi < 200.0, "rig internal force [{lo}, {hi}]");
    // the object components the line does not have stay exactly zero
    assert!((0..tr2.len()).all(|r| tr2.x_d[3 * r + 1] == 0.0 && tr2.f_int[3 * r + 1] == 0.0));
}

/// With ideal sensors and no network delay the two workstations see the
/// plant's ideal measurement and their states stay equal: the rig loop
/// is the plain sampled loop (the path every planar scenario takes) on the same plant.
#[test]
fn ideal_rig_loop_is_the_plain_loop() {
    let cfg = ideal_rig();
    let rig = RigPlant::new(&cfg).unwrap();
    let opts = sampled(4.0, 1e-4);
    let x0 = rig.initial_state();
    let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), table_8_1(travel())).unwrap();
    let plain = simulate(&rig, &ctrl, &x0, &opts, &mut |_| true).unwrap();
    let two = simulate_rig(&rig, &ctrl, &x0, &opts, &RigLoopConfig::ideal(), &mut |_| true).unwrap();
    assert_eq!(plain.len(), two.len());
    let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    for (name, a, b) in [("state", &plain.state, &two.state), ("u", &plain.u, &two.u), ("xc", &plain.xc, &two.xc), ("f_int", &plain.f_int, &two.f_int)] {
        let s = scale(a);
        let d = a.iter().zip(b.iter()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        // the rig loop reads the object position back from the piston position, x⁰ + d·X − x⁰ (one rounding)
        assert!(d <= 1e-9 * s, "{name}: max difference {d} (scale {s})");
    }
    // …and a delay of one sample changes the run
    let mut delayed = RigLoopConfig::ideal();
    delayed.network_delay = 1;
    let three = simulate_rig(&rig, &ctrl, &x0, &opts, &delayed, &mut |_| true).unwrap();
    let d = plain.u.iter().zip(&three.u).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(d > 1e-3, "the delay had no effect ({d})");
}

#[test]
fn noise_and_delay_are_reproducible_from_the_seed() {
    let cfg = RigConfig::default();
    let rig = RigPlant::new(&cfg).unwrap();
    let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), table_8_1(travel())).unwrap();
    let opts = sampled(1.5, 1e-4);
    let x0 = rig.initial_state();
    let run = |seed: u64| {
        let mut l = RigLoopConfig::default();
        l.sensors.seed = seed;
        simulate_rig(&rig, &ctrl, &x0, &opts, &l, &mut |_| true).unwrap()
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert_eq!(a.state, b.state);
    assert_eq!(a.u, b.u);
    assert_eq!(a.extra, b.extra);
    assert_ne!(a.u, c.u);
    // the load cell reads the spring force plus noise of the configured size
    let ne = a.extra_names.len();
    let j = a.extra_names.iter().position(|n| n == "load_cell").unwrap();
    let n = a.len();
    let resid: Vec<f64> = (0..n).map(|r| a.extra[r * ne + j] - a.f_c[r * 6]).collect();
    let sd = (resid.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    assert!((sd - 2.0).abs() < 0.15, "load-cell noise sd {sd} N (configured 2 N)");
    // the measured position is the encoder's: a multiple of 0.038 mm from the start
    let jx = a.extra_names.iter().position(|n| n == "x_measured").unwrap();
    for r in 0..n {
        let q = a.extra[r * ne + jx] / 0.038e-3;
        assert!((q - q.round()).abs() < 1e-6, "x_measured not quantized at row {r}");
    }
}

/// The spring-coupled object approaches the rigid one as the spring
/// stiffens (closed loop, ideal valves and sensors): the tracking error and
/// the internal force of the flexible rig converge to the rigid rig's.
#[test]
fn stiff_spring_approaches_the_rigid_object() {
    let opts = sampled(3.0, 2e-5);
    let run = |k: Option<f64>| {
        let mut cfg = RigConfig::default();
        cfg.hydraulics.valve_lag = false;
        match k {
            Some(k) => {
                cfg.object.stiffness = k;
                cfg.object.damping = 2.0 * (k * 1.5f64).sqrt(); // damping ratio ≈ 1 of the plate-B mode
            }
            None => cfg.object.rigid = true,
        }
        let rig = RigPlant::new(&cfg).unwrap();
        let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), table_8_1(travel())).unwrap();
        let tr = simulate(&rig, &ctrl, &rig.initial_state(), &opts, &mut |_| true).unwrap();
        let ns = tr.n_states;
        let e: Vec<f64> = (0..tr.len()).map(|r| tr.x_d[3 * r] - tr.state[ns * r]).collect();
        let f: Vec<f64> = (0..tr.len()).map(|r| tr.f_int[3 * r]).collect();
        (e, f)
    };
    let (er, fr) = run(None);
    let dist = |(e, f): &(Vec<f64>, Vec<f64>)| {
        let de = e.iter().zip(&er).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let df = f.iter().zip(&fr).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        (de, df)
    };
    let d1 = dist(&run(Some(6.0254e5)));
    let d2 = dist(&run(Some(6.0254e6)));
    let d3 = dist(&run(Some(6.0254e7)));
    println!("distance to rigid (error m, force N): {d1:?} {d2:?} {d3:?}");
    assert!(d3.0 < d2.0 && d2.0 < d1.0, "errors do not converge: {d1:?} {d2:?} {d3:?}");
    assert!(d3.1 < d1.1, "forces do not converge: {d1:?} {d3:?}");
    // measured: 1.1e-6 m / 0.061 N at the rig's 602.54 N/mm, 3.1e-8 m / 0.0075 N at 100× stiffer
    assert!(d3.0 < 1e-7 && d3.1 < 0.02, "{d3:?}");
}

/// The network delay drives the internal force through the pairing of the
/// delayed object position with the receiver's current X^d
/// (`reference_source = "clock"`): the two workstations then disagree on the
/// error by about Ẋ·T, and the σ̂0 adaptation of each integrates its own
/// error into a different friction estimate. When X^d travels with the
/// position (`"sender"`, Section 8.2.1) both see the same error one sample
/// apart, and the internal force is several times smaller. Scale errors off.
/// Measured over the second period of the R16 setting: ±≈200 N (clock)
/// against ±≈50 N (sender); each workstation on its own encoder ±≈20 N.
#[test]
fn delayed_object_position_drives_the_internal_force() {
    use cohydra_core::sim::{ObjectPosition, ReferenceSource};
    let mut cfg = RigConfig::default();
    cfg.hydraulics.supply_droop = 0.1;
    cfg.hydraulics.supply_ripple = 0.03;
    let rig = RigPlant::new(&cfg).unwrap();
    let reference = ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods: 2.0 };
    let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), table_8_1(reference)).unwrap();
    let opts = sampled(10.0, 1e-4);
    let range = |source: ObjectPosition, rs: ReferenceSource| {
        let mut l = RigLoopConfig::default();
        l.sensors.encoder_scale_error = [0.0; 2];
        l.object_position = source;
        l.reference_source = rs;
        let tr = simulate_rig(&rig, &ctrl, &rig.initial_state(), &opts, &l, &mut |_| true).unwrap();
        let f: Vec<f64> = (0..tr.len()).filter(|&r| tr.t[r] >= 5.0).map(|r| tr.f_int[3 * r]).collect();
        f.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    };
    let clock = range(ObjectPosition::Actuator1, ReferenceSource::Clock);
    let sender = range(ObjectPosition::Actuator1, ReferenceSource::Sender);
    let local = range(ObjectPosition::Local, ReferenceSource::Sender);
    println!("max |F_int| in period 2: clock {clock:.1} N, sender {sender:.1} N, local {local:.1} N");
    assert!(clock > 100.0 && clock > 2.5 * sender, "clock {clock} N, sender {sender} N");
    assert!(local < sender, "local {local} N, sender {sender} N");
}

/// Encoder scale errors (Section 8.1) make the uncoordinated P-control fight:
/// each actuator servoes its own encoder to X^d, so the pistons differ by
/// (ε1 − ε2)/(1 + ε)·X^d and the stiff object turns that into an internal
/// force k·(ε1 − ε2)·X^d. The valve integrates the position error, so the
/// fight does not depend on the gain: at the far end of the 0.12 m travel
/// the internal force is within 25 % of k (ε1 − ε2) X^d at 1000 and
/// 4000 V/m (the rest is the velocity-error and flow-pressure coupling),
/// and without scale errors it is several times smaller.
#[test]
fn encoder_scale_errors_make_p_control_fight_independently_of_the_gain() {
    use cohydra_core::control::ProportionalTracking;
    let mut cfg = RigConfig::default();
    cfg.hydraulics.supply_ripple = 0.0;
    let rig = RigPlant::new(&cfg).unwrap();
    let reference = ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods: 1.0 };
    let opts = sampled(5.0, 1e-4);
    let at_far_end = |gain: f64, eps: [f64; 2]| {
        let ctrl = ProportionalTracking::new(LineModel::new(&cfg, None).unwrap(), gain, &reference).unwrap();
        let mut l = RigLoopConfig::default();
        l.sensors.encoder_scale_error = eps;
        l.sensors.encoder_resolution = 0.0;
        let tr = simulate_rig(&rig, &ctrl, &rig.initial_state(), &opts, &l, &mut |_| true).unwrap();
        // mean over 2.4–2.6 s (X^d within 0.3 mm of 0.12 m)
        let f: Vec<f64> = (0..tr.len()).filter(|&r| (tr.t[r] - 2.5).abs() <= 0.1).map(|r| tr.f_int[3 * r]).collect();
        f.iter().sum::<f64>() / f.len() as f64
    };
    let k = cfg.object.stiffness;
    let eps = [0.005, 0.002];
    let predicted = k * (eps[0] - eps[1]) * 0.12;
    let (f1, f4) = (at_far_end(1000.0, eps), at_far_end(4000.0, eps));
    let f0 = at_far_end(2000.0, [0.0; 2]);
    println!("F_int at the far end: {f1:.1} N (1000 V/m), {f4:.1} N (4000 V/m), predicted ±{predicted:.1} N; no scale error {f0:.1} N");
    for f in [f1, f4] {
        assert!((f.abs() - predicted).abs() < 0.25 * predicted, "{f} N vs ±{predicted} N");
    }
    assert!((f1 - f4).abs() < 0.15 * predicted, "gain-dependent: {f1} vs {f4}");
    assert!(f0.abs() < 0.3 * predicted, "{f0}");
}

/// A Monte-Carlo sample of the rig: the streaming batch metrics of the two-workstation loop
/// equal the recorded trajectory's (max |e|, internal-force extremes), and a trace kept by the
/// batch has the rig's extra channels.
#[test]
fn batch_metrics_of_a_rig_run_equal_the_trajectory() {
    use cohydra_core::sim::batch::{run_one_rig, RunMetrics, Status};
    use cohydra_core::sim::CancelToken;
    let cfg = RigConfig::default();
    let rig = RigPlant::new(&cfg).unwrap();
    let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), table_8_1(travel())).unwrap();
    let opts = sampled(2.0, 1e-4);
    let l = RigLoopConfig::default();
    let tr = simulate_rig(&rig, &ctrl, &rig.initial_state(), &opts, &l, &mut |_| true).unwrap();
    let (e, lo, hi) = metrics(&tr, 0.0);
    let m = RunMetrics::new(&rig, &opts, &[], None).with_trace(&rig, &ctrl, &opts).unwrap();
    let out = run_one_rig(&rig, &ctrl, &rig.initial_state(), &opts, &l, m, &CancelToken::new()).unwrap();
    assert_eq!(out.status, Status::Ok);
    let get = |k: &str| out.metrics.iter().find(|(n, _)| n == k).map(|(_, v)| *v).unwrap_or_else(|| panic!("no metric {k}"));
    assert!((get("max_abs_error.x") - e).abs() <= 1e-12 * e, "{} vs {e}", get("max_abs_error.x"));
    assert!((get("max_abs_internal_force.fx") - lo.abs().max(hi)).abs() <= 1e-9 * hi.abs().max(1.0));
    let trace = out.trajectory.unwrap();
    assert_eq!(trace.extra_names, tr.extra_names);
    assert_eq!(trace.extra, tr.extra);
    assert_eq!(trace.u, tr.u);
}

/// The linearization of the loop's one-sample map: one row and column per
/// loop state (plant, both controller states, the two filters' last reading
/// and velocity, every delay slot), a derivative (two step sizes agree), and
/// refused while the map is not smooth (noise, quantization).
#[test]
fn loop_jacobian_is_the_derivative_of_the_one_sample_map() {
    use cohydra_core::sim::rig_loop::loop_jacobian;
    let cfg = RigConfig::default();
    let rig = RigPlant::new(&cfg).unwrap();
    let ctrl = Dsc::with_model(LineModel::new(&cfg, None).unwrap(), table_8_1(travel())).unwrap();
    let opts = sampled(2.0, 1e-4);
    let mut l = RigLoopConfig::default();
    assert!(loop_jacobian(&rig, &ctrl, &rig.initial_state(), &opts, &l, 500, 1e-6).is_err());
    l.sensors.encoder_resolution = 0.0;
    l.sensors.pressure_noise = 0.0;
    l.sensors.load_cell_noise = 0.0;
    let ns = PlantModel::n_states(&rig);
    for d in [0usize, 1, 3] {
        l.network_delay = d;
        let (_, n) = loop_jacobian(&rig, &ctrl, &rig.initial_state(), &opts, &l, 500, 1e-6).unwrap();
        assert_eq!(n, ns + 2 * ctrl.n_states() + 4 + 2 * 5 * (d + 1));
    }
    l.network_delay = 1;
    // sample 0 initializes the controller states (it would overwrite the perturbation); an adaptive integrator
    // would carry its step size from one perturbed evaluation into the next
    let e0 = loop_jacobian(&rig, &ctrl, &rig.initial_state(), &opts, &l, 0, 1e-6).unwrap_err().to_string();
    assert!(e0.contains("k_star"), "{e0}");
    let mut adaptive = opts;
    adaptive.integrator = cohydra_core::sim::IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 1e-4 };
    let ed = loop_jacobian(&rig, &ctrl, &rig.initial_state(), &adaptive, &l, 500, 1e-6).unwrap_err().to_string();
    assert!(ed.contains("rk4"), "{ed}");
    let (j1, n) = loop_jacobian(&rig, &ctrl, &rig.initial_state(), &opts, &l, 1250, 1e-6).unwrap();
    let (j2, _) = loop_jacobian(&rig, &ctrl, &rig.initial_state(), &opts, &l, 1250, 1e-7).unwrap();
    let big = j1.iter().fold(0.0f64, |m, v| m.max(v.abs())) * 1e-3;
    let mut rel: Vec<f64> = j1.iter().zip(&j2).filter(|(a, _)| a.abs() > big).map(|(a, b)| (a - b).abs() / a.abs()).collect();
    rel.sort_by(f64::total_cmp);
    assert!(rel[rel.len() / 2] < 1e-4, "median relative difference {}", rel[rel.len() / 2]);
    // the plant's position follows its velocity: ∂x₁(k+1)/∂ẋ₁(k) ≈ T for a free body (here within the loop)
    let (ix, iv) = (0, 2);
    assert!(j1[ix * n + iv] > 0.0 && j1[ix * n + iv] < 2e-3, "{}", j1[ix * n + iv]);
}
