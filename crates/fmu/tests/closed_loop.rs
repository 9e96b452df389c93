//! The closed-loop FMU instance against the core's own loop: stepped at the controller period it
//! is the run of `simulate` sample by sample (sampled and continuous mode), a longer communication
//! step is the same periods taken at once, a shift of the reference equals a controller built for
//! the shifted target, and a step that is not a whole number of periods is refused.

use cohydra_core::config::magnum;
use cohydra_core::control::spec::planar_controller;
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
use cohydra_core::{Plant, PlantConfig};
use cohydra_fmu::{Instance, Phase};
use serde_json::{json, Value};

fn config() -> PlantConfig {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.initial.pose = [1.15, -0.35, 0.0];
    cfg
}

/// The P baseline (30 V/m, below the 33.7 V/m stability limit) regulating to `target`.
fn proportional(target: [f64; 3]) -> Value {
    json!({"type": "proportional", "gain": 30.0, "target": target})
}

fn options(mode: Mode, integrator: IntegratorKind) -> SimOptions {
    SimOptions { duration: 0.2, period: 1e-3, integrator, record_every: 1, mode, xc_method: XcMethod::Euler, limits: Default::default() }
}

const TARGET: [f64; 3] = [1.15, -0.3125, 0.0];

fn vr(inst: &Instance, name: &str) -> u32 {
    inst.variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name}")).vr
}

fn started(controller: Value, opts: &SimOptions, shift: [f64; 3]) -> Instance {
    let mut inst = Instance::new_loop(config(), controller, *opts).unwrap();
    inst.setup(0.0, Some(opts.duration)).unwrap();
    for (name, v) in ["dx_d", "dy_d", "dpsi_d"].iter().zip(shift) {
        inst.set_real(vr(&inst, name), v).unwrap();
    }
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    inst
}

/// Poses and valve voltages of the core's run at every sample.
fn core_run(controller: &Value, opts: &SimOptions) -> (Vec<[f64; 3]>, Vec<Vec<f64>>) {
    let plant = Plant::new(&config()).unwrap();
    let ctrl = planar_controller(&plant, controller).unwrap();
    let tr = simulate(&plant, ctrl.as_ref(), &plant.initial_state().unwrap(), opts, &mut |_| true).unwrap();
    let nc = plant.n_cyl();
    let poses = (0..tr.len()).map(|k| [tr.pose[3 * k], tr.pose[3 * k + 1], tr.pose[3 * k + 2]]).collect();
    let u = (0..tr.len()).map(|k| tr.u[nc * k..nc * (k + 1)].to_vec()).collect();
    (poses, u)
}

fn fmu_pose(inst: &Instance) -> [f64; 3] {
    ["x_o", "y_o", "psi_o"].map(|s| inst.get_real(vr(inst, s)).unwrap())
}

#[test]
fn stepped_at_the_period_the_fmu_is_the_core_run_sample_by_sample() {
    let tsit5 = IntegratorKind::Tsit5 { rtol: 1e-6, atol: 1e-8, h_max: 5e-3 };
    for (mode, integrator) in [(Mode::Sampled, IntegratorKind::Rk4 { dt: 1e-4 }), (Mode::Continuous, tsit5), (Mode::Sampled, tsit5)] {
        let opts = options(mode, integrator);
        let c = proportional(TARGET);
        let (poses, us) = core_run(&c, &opts);
        let mut inst = started(c, &opts, [0.0; 3]);
        for k in 0..poses.len() {
            assert_eq!(fmu_pose(&inst), poses[k], "{mode:?} {integrator:?}: pose at sample {k}");
            let u: Vec<f64> = (0..6).map(|j| inst.get_real(vr(&inst, &format!("u[{j}]"))).unwrap()).collect();
            assert_eq!(u, us[k], "{mode:?}: valve voltages at sample {k}");
            if k + 1 < poses.len() {
                inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            }
        }
        let moved = (poses[poses.len() - 1][1] - poses[0][1]).abs();
        assert!(moved > 1e-3, "{mode:?}: the loop moves the object toward the target ({moved} m)");
    }
}

#[test]
fn a_longer_communication_step_takes_the_same_periods() {
    let opts = options(Mode::Continuous, IntegratorKind::Tsit5 { rtol: 1e-6, atol: 1e-8, h_max: 5e-3 });
    let (mut a, mut b) = (started(proportional(TARGET), &opts, [0.0; 3]), started(proportional(TARGET), &opts, [0.0; 3]));
    for k in 0..50 {
        a.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    for k in 0..10 {
        b.do_step(k as f64 * 5e-3, 5e-3).unwrap();
    }
    assert_eq!(fmu_pose(&a), fmu_pose(&b));
    assert!((a.time() - 0.05).abs() < 1e-15);
    let e = b.do_step(b.time(), 1.5e-3).unwrap_err().to_string();
    assert!(e.contains("whole number of controller periods"), "{e}");
    assert_eq!(b.phase, Phase::StepMode, "a refused step changes nothing");
}

#[test]
fn a_reference_shift_is_a_controller_built_for_the_shifted_target() {
    // exact in binary: the shifted target is the same number either way
    let shift = [0.0, 0.0625, 0.0];
    let shifted = [TARGET[0], TARGET[1] + shift[1], TARGET[2]];
    for mode in [Mode::Sampled, Mode::Continuous] {
        let opts = options(mode, IntegratorKind::Rk4 { dt: 1e-4 });
        let (poses, _) = core_run(&proportional(shifted), &opts);
        let mut inst = started(proportional(TARGET), &opts, shift);
        let y_d = inst.get_real(vr(&inst, "y_d")).unwrap();
        assert_eq!(y_d, shifted[1], "the reference output is X^d + δ");
        for k in 0..poses.len() - 1 {
            inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        let (p, want) = (fmu_pose(&inst), poses[poses.len() - 1]);
        assert!(p.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12), "{mode:?}: {p:?} vs {want:?}");
        let (unshifted, _) = core_run(&proportional(TARGET), &opts);
        assert!((p[1] - unshifted[unshifted.len() - 1][1]).abs() > 1e-3, "{mode:?}: the shift matters");
    }
}

/// y_o after 0.2 s with the reference shifted by 10 mm at 0.1 s, at relative tolerance `rtol`; and
/// the valve voltage u[1] just before and just after the shift.
fn shifted_midway(rtol: f64) -> (f64, f64, f64, [f64; 3]) {
    let opts = options(Mode::Continuous, IntegratorKind::Tsit5 { rtol, atol: rtol * 1e-2, h_max: 5e-3 });
    let mut inst = started(proportional(TARGET), &opts, [0.0; 3]);
    for k in 0..100 {
        inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let at_shift = fmu_pose(&inst);
    let u_before = inst.get_real(vr(&inst, "u[1]")).unwrap();
    inst.set_real(vr(&inst, "dy_d"), 0.01).unwrap();
    let u_after = inst.get_real(vr(&inst, "u[1]")).unwrap();
    for k in 100..200 {
        inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    (fmu_pose(&inst)[1], u_before, u_after, at_shift)
}

#[test]
fn a_shift_during_the_run_restarts_the_continuous_integrator_there() {
    let opts = options(Mode::Continuous, IntegratorKind::Tsit5 { rtol: 1e-8, atol: 1e-10, h_max: 5e-3 });
    let (unshifted, _) = core_run(&proportional(TARGET), &opts);
    let (y, u_before, u_after, at_shift) = shifted_midway(1e-8);
    assert_eq!(at_shift, unshifted[100], "up to the shift the run is the unshifted one");
    assert!((u_after - u_before).abs() > 0.01, "the valve outputs feel the shift at once ({u_before} → {u_after})");
    let y0 = unshifted[200][1];
    assert!(y - y0 > 1e-4, "the shifted loop rises above the unshifted one ({y} vs {y0})");
    // a stepper that carried its stage from before the shift across it would integrate part of a
    // step with the old reference: an error that does not shrink with the tolerance
    let (tight, ..) = shifted_midway(1e-11);
    assert!((y - tight).abs() < 1e-9, "converges with the tolerance: {y} vs {tight}");
}

#[test]
fn the_closed_loop_starts_at_zero_and_builds_its_controller_at_instantiation() {
    let opts = options(Mode::Sampled, IntegratorKind::Rk4 { dt: 1e-4 });
    let mut inst = Instance::new_loop(config(), proportional(TARGET), opts).unwrap();
    assert!(inst.setup(1.0, None).unwrap_err().to_string().contains("starts at 0 s"));
    let bad = Instance::new_loop(config(), json!({"type": "proportional", "gain": -1.0, "target": TARGET}), opts).err().unwrap();
    assert!(bad.to_string().contains("controller.gain"), "{bad}");
}
