//! The FMU instance's parameters, phases and inputs through the safe API (the C API wraps it): each
//! parameter against the core run with the configuration changed by hand, the parameter checks,
//! the start time, termination, inputs set before initialization, the wrench's direct feedthrough
//! and the adaptive solver. (The cases `cargo mutants -f crates/fmu/src/instance.rs` found unchecked.)

use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
use cohydra_core::{Plant, PlantConfig};
use cohydra_fmu::{plant_variables, Instance, Phase};
use nalgebra::Vector3;

fn config(friction: FrictionModel) -> PlantConfig {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.initial.pose = [1.15, -0.35, 0.0];
    cfg.friction.model = friction;
    cfg
}

fn vr(name: &str) -> u32 {
    plant_variables(2, [0.0; 5]).iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name}")).vr
}

fn started(cfg: PlantConfig, params: &[(&str, f64)]) -> Instance {
    let mut inst = Instance::new(cfg).unwrap();
    for (name, v) in params {
        inst.set_real(vr(name), *v).unwrap();
    }
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    inst
}

const U: [f64; 6] = [0.05, -0.03, 0.02, -0.04, 0.03, 0.01];

/// Pose and a pressure after `n` steps of 1 ms with the input `U` held.
fn run(inst: &mut Instance, n: usize) -> [f64; 4] {
    for (k, v) in U.iter().enumerate() {
        inst.set_real(vr(&format!("u[{k}]")), *v).unwrap();
    }
    let t0 = inst.time();
    for k in 0..n {
        inst.do_step(t0 + k as f64 * 1e-3, 1e-3).unwrap();
    }
    ["x_o", "y_o", "psi_o", "p_in[2]"].map(|s| inst.get_real(vr(s)).unwrap())
}

struct Constant;
impl Controller for Constant {
    fn update(&self, _m: &Measurement, _xc: &[f64], u: &mut [f64], _dxc: &mut [f64]) -> cohydra_core::Result<()> {
        u.copy_from_slice(&U);
        Ok(())
    }
    fn reference(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// The same through the core's sampled loop for a configuration changed by hand.
fn core_run(cfg: &PlantConfig, n: usize) -> [f64; 4] {
    let plant = Plant::new(cfg).unwrap();
    let x0 = plant.initial_state().unwrap();
    let opts = SimOptions { duration: 1e-3 * n as f64, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
    let tr = simulate(&plant, &Constant, &x0, &opts, &mut |_| true).unwrap();
    let ns = plant.n_states();
    let x = &tr.state[(tr.t.len() - 1) * ns..tr.t.len() * ns];
    [x[0], x[1], x[2], x[6 + 2]]
}

fn close(a: [f64; 4], b: [f64; 4]) -> bool {
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-12 * (1.0 + y.abs()))
}

#[test]
fn each_parameter_is_the_configuration_changed_by_hand() {
    for model in [FrictionModel::Viscous, FrictionModel::Lugre] {
        let base = config(model);
        let mut changed = base.clone();
        changed.object.mass *= 1.3;
        changed.hydraulics.supply_pressure *= 0.9;
        match model {
            FrictionModel::Viscous => changed.friction.k_damp *= 2.5,
            _ => {
                changed.friction.f_st *= 2.5;
                changed.friction.f_sl *= 2.5;
                changed.friction.sigma2 *= 2.5;
            }
        }
        let params = [("payload_mass", changed.object.mass), ("supply_pressure", changed.hydraulics.supply_pressure), ("friction_scale", 2.5)];
        let fmu = run(&mut started(base.clone(), &params), 30);
        let want = core_run(&changed, 30);
        assert!(close(fmu, want), "{model:?}: FMU {fmu:?} vs core with the changed configuration {want:?}");
        // and each parameter matters: the unchanged plant moves differently
        assert!(!close(fmu, core_run(&base, 30)), "{model:?}");
        for (k, p) in params.iter().enumerate() {
            let mut one = base.clone();
            match k {
                0 => one.object.mass = p.1,
                1 => one.hydraulics.supply_pressure = p.1,
                _ => match model {
                    FrictionModel::Viscous => one.friction.k_damp *= 2.5,
                    _ => {
                        one.friction.f_st *= 2.5;
                        one.friction.f_sl *= 2.5;
                        one.friction.sigma2 *= 2.5;
                    }
                },
            }
            assert!(close(run(&mut started(base.clone(), &[*p]), 30), core_run(&one, 30)), "{model:?}, {}", p.0);
        }
    }
}

#[test]
fn parameters_are_checked_and_fixed_after_initialization() {
    let mut inst = Instance::new(config(FrictionModel::Viscous)).unwrap();
    for (name, bad) in [("payload_mass", 0.0), ("supply_pressure", 0.0), ("solver_step", 0.0), ("friction_scale", -0.1), ("solver_tolerance", -1e-6)] {
        let e = inst.set_real(vr(name), bad).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    for (name, ok) in [("friction_scale", 0.0), ("solver_tolerance", 0.0), ("payload_mass", 50.0)] {
        inst.set_real(vr(name), ok).unwrap();
        assert_eq!(inst.get_real(vr(name)).unwrap(), ok);
    }
    inst.enter_initialization().unwrap();
    inst.set_real(vr("payload_mass"), 60.0).unwrap(); // still allowed in initialization mode
    inst.exit_initialization().unwrap();
    assert!(inst.set_real(vr("payload_mass"), 70.0).unwrap_err().to_string().contains("before fmi2ExitInitializationMode"));
    assert_eq!(inst.get_real(vr("payload_mass")).unwrap(), 60.0);
    assert_eq!(inst.state().len(), Plant::new(&config(FrictionModel::Viscous)).unwrap().n_states());
    assert_eq!(inst.variables().len(), plant_variables(2, [0.0; 5]).len());
}

#[test]
fn the_start_time_the_phases_and_termination() {
    let mut inst = Instance::new(config(FrictionModel::Viscous)).unwrap();
    assert!(inst.do_step(0.0, 1e-3).is_err(), "stepping before initialization");
    assert!(inst.terminate().is_err(), "terminating before initialization");
    inst.setup(1.5, None).unwrap();
    assert!(inst.setup(f64::NAN, None).is_err());
    inst.enter_initialization().unwrap();
    assert!(inst.setup(0.0, None).is_err(), "setup only right after instantiation");
    assert!(inst.enter_initialization().is_err());
    inst.exit_initialization().unwrap();
    assert!(inst.exit_initialization().is_err());
    assert!(inst.do_step(0.0, 1e-3).is_err(), "the FMU starts at 1.5 s");
    inst.do_step(1.5, 1e-3).unwrap();
    assert!((inst.time() - 1.501).abs() < 1e-12);
    inst.terminate().unwrap();
    assert_eq!(inst.phase, Phase::Terminated);
    assert!(inst.do_step(1.501, 1e-3).is_err(), "no step after termination");
    inst.reset();
    assert_eq!((inst.phase, inst.time()), (Phase::Instantiated, 0.0));
}

#[test]
fn inputs_set_before_initialization_are_held_and_the_wrench_feeds_through() {
    let base = config(FrictionModel::Viscous);
    let mut early = Instance::new(base.clone()).unwrap();
    for (k, v) in U.iter().enumerate() {
        early.set_real(vr(&format!("u[{k}]")), *v).unwrap();
    }
    early.enter_initialization().unwrap();
    early.exit_initialization().unwrap();
    for k in 0..20 {
        early.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let got = ["x_o", "y_o", "psi_o", "p_in[2]"].map(|s| early.get_real(vr(s)).unwrap());
    assert!(close(got, core_run(&base, 20)));
    // a wrench changes the contact forces at once (Ẍ moves), before any step
    let mut inst = started(base, &[]);
    let before = inst.get_real(vr("F_c[0].y")).unwrap();
    inst.set_real(vr("F_ext_y"), 500.0).unwrap();
    let after = inst.get_real(vr("F_c[0].y")).unwrap();
    assert!((after - before).abs() > 1.0, "{before} → {after}");
    assert_eq!(inst.get_real(vr("F_ext_y")).unwrap(), 500.0);
}

#[test]
fn the_adaptive_solver_agrees_with_fine_rk4() {
    // communication steps of 20 ms, about a period of the hydraulic modes: the tolerance, not the
    // communication step, limits tsit5's steps
    let base = config(FrictionModel::Viscous);
    let steps = |inst: &mut Instance| {
        for (k, v) in U.iter().enumerate() {
            inst.set_real(vr(&format!("u[{k}]")), *v).unwrap();
        }
        for k in 0..5 {
            inst.do_step(k as f64 * 0.02, 0.02).unwrap();
        }
        ["x_o", "y_o", "psi_o"].map(|s| inst.get_real(vr(s)).unwrap())
    };
    let adaptive = steps(&mut started(base.clone(), &[("solver_tolerance", 1e-9), ("solver_step", 0.02)]));
    let fine = steps(&mut started(base.clone(), &[("solver_step", 1e-5)]));
    let loose = steps(&mut started(base, &[("solver_tolerance", 1e-3), ("solver_step", 0.02)]));
    for k in 0..3 {
        assert!((adaptive[k] - fine[k]).abs() < 1e-9, "{k}: {} vs {}", adaptive[k], fine[k]);
    }
    assert!((0..3).any(|k| (loose[k] - fine[k]).abs() > 1e-9), "the tolerance sets the accuracy");
}

#[test]
fn the_host_time_must_be_the_fmus() {
    let mut inst = started(config(FrictionModel::Viscous), &[]);
    assert!(inst.do_step(0.0, 0.0).unwrap_err().to_string().contains("communication step 0"));
    inst.do_step(1e-12, 1e-3).unwrap(); // a host's rounding of the communication point is accepted
    assert!(inst.do_step(inst.time() + 1e-6, 1e-3).is_err(), "a different time is not");
}
