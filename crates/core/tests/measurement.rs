//! The measurement's dynamics (Ẍ for 6.1, F_c for force feedback) come from
//! one evaluation of the robot terms; they must equal the plant's own
//! derivative and outputs at any state.

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::control::{Measurement, Needs};
use nalgebra::Vector3;

#[test]
fn measured_acceleration_and_contact_forces_equal_the_plant_outputs() {
    let plant = common::benchmark_with(|c| {
        c.friction.model = FrictionModel::Lugre;
        c.ground.enabled = false;
    });
    let nc = plant.n_cyl();
    let l = plant.layout;
    for (k, (pose, vel)) in [
        (Vector3::new(1.15, -0.55, 0.0), Vector3::new(0.05, -0.1, 0.2)),
        (Vector3::new(1.15, -0.40, 0.0), Vector3::new(-0.02, 0.3, -0.1)),
    ]
    .into_iter()
    .enumerate()
    {
        let mut x = plant.static_state(&pose, &Vector3::zeros(), false).unwrap();
        x[3..6].copy_from_slice(vel.as_slice());
        for i in 0..nc {
            x[l.p_in() + i] += 1e5 * (i as f64 + k as f64).sin();
            x[l.z() + i] = 1e-3 * (i as f64 - 2.5);
        }
        let u = vec![0.0; nc];
        let o = plant.outputs(&x, &u).unwrap();
        let mut m = Measurement::from_plant(&plant, 0.0, &x, true).unwrap();
        m.acc = Some(plant.acceleration_t(&x).unwrap());
        let fc = m.f_c.unwrap();
        for i in 0..plant.n_robots() {
            assert!((fc[i] - o.f_c[i]).norm() <= 1e-9 * o.f_c[i].norm().max(1.0), "robot {i}: {} vs {}", fc[i], o.f_c[i]);
        }
        assert!((m.acc.unwrap() - o.xdd).norm() <= 1e-12 * o.xdd.norm().max(1.0));
    }
}

/// `impl PlantModel` for a wrapper of the plant (field 0) forwarding every method but
/// `measured_derivative`, which is the extra items given (none: the trait's default).
macro_rules! forward_plant_model {
    ($ty:ty { $($extra:item)* }) => {
        impl cohydra_core::model::PlantModel for $ty {
            fn n_states(&self) -> usize { self.0.n_states() }
            fn n_cyl(&self) -> usize { self.0.n_cyl() }
            fn n_robots(&self) -> usize { self.0.n_robots() }
            fn state_names(&self) -> Vec<String> { self.0.layout.names() }
            fn check_inputs(&self, x: &[f64], u: &[f64]) -> cohydra_core::Result<()> { self.0.check_inputs(x, u) }
            fn derivative_at(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> cohydra_core::Result<()> { self.0.derivative(x, u, dx) }
            fn measure(&self, t: f64, x: &[f64], needs: Needs) -> cohydra_core::Result<Measurement> { Measurement::measure_plant(self.0, t, x, needs) }
            fn outputs_at(&self, x: &[f64], u: &[f64]) -> cohydra_core::Result<cohydra_core::model::Outputs> { self.0.outputs(x, u) }
            fn saturate(&self, u: f64) -> f64 { self.0.hydraulics.saturate(u) }
            fn u_max(&self) -> f64 { self.0.hydraulics.u_max }
            fn pose(&self, x: &[f64]) -> Vector3<f64> { Vector3::new(x[0], x[1], x[2]) }
            fn pressure_offsets(&self) -> (usize, usize) { (self.0.layout.p_in(), self.0.layout.p_out()) }
            $($extra)*
        }
    };
}

/// The plant through the trait's default `measured_derivative` (measure, then differentiate).
struct Separate<'a>(&'a cohydra_core::model::Plant);
forward_plant_model!(Separate<'_> {});

#[test]
fn one_pass_right_hand_side_equals_measuring_then_differentiating() {
    use cohydra_core::model::PlantModel;
    // The planar plant's one-pass closed-loop right-hand side (one evaluation of the robot terms and
    // of M's factorization for both the measurement and ẋ) against the trait's default, which measures
    // and then calls the checked `Plant::derivative`: the law must see the same measurement (every
    // needs combination), and ẋ must be the same bit for bit, with and without valve dynamics.
    for tau in [0.0, 2e-3] {
        let plant = common::benchmark_with(|c| {
            c.friction.model = FrictionModel::Lugre;
            c.hydraulics.valve_tau = tau;
        });
        let (ns, nc, l) = (plant.n_states(), plant.n_cyl(), plant.layout);
        let mut x = plant.static_state(&Vector3::new(1.15, -0.5, 0.02), &Vector3::new(30.0, 0.0, -5.0), false).unwrap();
        x[3..6].copy_from_slice(&[0.04, -0.08, 0.15]);
        for i in 0..nc {
            x[l.p_in() + i] += 2e5 * (1.3 * i as f64).sin();
            x[l.z() + i] = 1e-4 * (i as f64 - 2.5);
            if let Some(s) = l.spool() {
                x[s + i] = 0.3 * (i as f64).cos();
            }
        }
        for k in 0..8 {
            let needs = Needs { forces: k & 1 != 0, acceleration: k & 2 != 0, angles: k & 4 != 0 };
            let mut seen: Vec<Measurement> = Vec::new();
            let mut outs = Vec::new();
            for model in [&plant as &dyn PlantModel, &Separate(&plant)] {
                let (mut u, mut dx) = (vec![0.0; nc], vec![0.0; ns]);
                let mut calls = 0;
                let mut law = |m: &Measurement, u: &mut [f64]| {
                    calls += 1;
                    seen.push(*m);
                    for (k, v) in u.iter_mut().enumerate() {
                        *v = 1e3 * m.x_piston[k] - 2.0 * k as f64; // an input that depends on the measurement
                    }
                    Ok(())
                };
                model.measured_derivative(0.25, &x, needs, &mut u, &mut law, &mut dx).unwrap();
                assert_eq!(calls, 1);
                outs.push((u, dx));
            }
            if !needs.angles {
                // not asked for: NaN in both (not a stale or zero value), and everything else the same
                for m in seen.iter_mut() {
                    assert!(m.q[..m.n].iter().all(|q| q.iter().all(|v| v.is_nan())), "needs {needs:?}: q {:?}", m.q);
                    m.q = [Vector3::zeros(); cohydra_core::MAX_ROBOTS];
                }
            }
            assert_eq!(seen[0], seen[1], "needs {needs:?}: the measurements differ");
            assert_eq!(seen[0].f_c.is_some(), needs.forces);
            assert_eq!(seen[0].acc.is_some(), needs.acceleration);
            assert_eq!(outs[0], outs[1], "needs {needs:?}, valve_tau {tau}: the derivatives differ");
        }
    }
}

/// The plant, but its one-pass right-hand side always fails: the sampled loop then measures alone
/// and lets the integrator evaluate its first stage, as it did before the measurement's evaluation
/// was handed to the integrator.
struct NoOnePass<'a>(&'a cohydra_core::model::Plant);
forward_plant_model!(NoOnePass<'_> {
    fn measured_derivative(&self, t: f64, _x: &[f64], _n: Needs, _u: &mut [f64], _law: &mut dyn FnMut(&Measurement, &mut [f64]) -> cohydra_core::Result<()>, _dx: &mut [f64]) -> cohydra_core::Result<()> {
        Err(cohydra_core::Error::Simulation { t, message: "no one-pass right-hand side here".into() })
    }
});

#[test]
fn sampled_loop_takes_the_first_stage_from_the_measurement_bit_for_bit() {
    // In sampled mode the measurement's evaluation of the plant at x_k also gives the integrator's first
    // stage ẋ(x_k, u_k); the run must be the same, bit for bit, as one whose integrator evaluates it:
    // rk4 with one and with several steps a period, dopri5, a controller with and without force sensing.
    use cohydra_core::control::dsc::{Dsc, DscConfig};
    use cohydra_core::control::trajectory::ReferenceConfig;
    use cohydra_core::control::{Controller, Proportional};
    use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
    let plant = common::benchmark_with(|c| {
        c.friction.model = FrictionModel::Lugre;
        c.ground.enabled = false;
    });
    let sine = ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] };
    let dsc = Dsc::new(&plant.config, DscConfig::chapter7(sine)).unwrap();
    assert!(dsc.needs_contact_forces());
    let p = Proportional::new(&plant, 400.0, Vector3::new(1.15, -0.35, 0.0)).unwrap();
    let x0 = plant.static_state(&dsc.reference.start(), &Vector3::zeros(), false).unwrap();
    for (ctrl, name) in [(&dsc as &dyn Controller, "dsc"), (&p as &dyn Controller, "proportional")] {
        for integrator in [IntegratorKind::Rk4 { dt: 1e-3 }, IntegratorKind::Rk4 { dt: 2.5e-4 }, IntegratorKind::Dopri5 { rtol: 1e-6, atol: 1e-8, h_max: 1e-3 }] {
            let opts = SimOptions { duration: 0.2, period: 1e-3, integrator, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
            let given = simulate(&plant, ctrl, &x0, &opts, &mut |_| true).unwrap();
            let evaluated = simulate(&NoOnePass(&plant), ctrl, &x0, &opts, &mut |_| true).unwrap();
            assert_eq!(given.t.len(), 201);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&given.state), bits(&evaluated.state), "{name}, {integrator:?}: plant states differ");
            assert_eq!(bits(&given.xc), bits(&evaluated.xc), "{name}, {integrator:?}: controller states differ");
        }
    }
}

#[test]
fn object_space_laws_read_no_joint_angles() {
    // The controllers that declare `needs_joint_angles() == false` get measurements with q = NaN;
    // given the same measurement with the true angles they must give the same input and state rate,
    // bit for bit (a law that read q would give NaN). The joint-space law says it reads them.
    use cohydra_core::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig};
    use cohydra_core::control::dsc::{Dsc, DscConfig};
    use cohydra_core::control::friction_tracking::{FrictionTracking, FrictionTrackingConfig};
    use cohydra_core::control::regulating::{Regulating, RegulatingVariant};
    use cohydra_core::control::tracking::{Tracking, TrackingConfig};
    use cohydra_core::control::Controller;
    let cfg = common::chapter6_config();
    let plant = cohydra_core::Plant::new(&cfg).unwrap();
    let mut dc = DscConfig::chapter7(common::ptp_reference());
    dc.k_int = 1.0; // with contact forces too
    let laws: Vec<(&str, Box<dyn Controller>)> = vec![
        ("Ch. 4", Box::new(Tracking::new(&cfg, TrackingConfig::chapter4(common::ptp_reference())).unwrap())),
        ("6.1", Box::new(AccelFeedback::new(&cfg, AccelFeedbackConfig::chapter6(common::ptp_reference())).unwrap())),
        ("6.2", Box::new(FrictionTracking::new(&cfg, FrictionTrackingConfig::chapter6(common::ptp_reference())).unwrap())),
        ("DSC", Box::new(Dsc::new(&cfg, dc).unwrap())),
    ];
    let mut x = plant.static_state(&Vector3::new(1.15, -0.5, 0.02), &Vector3::new(30.0, 0.0, -5.0), false).unwrap();
    x[3..6].copy_from_slice(&[0.04, -0.08, 0.15]);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (name, ctrl) in &laws {
        assert!(!ctrl.needs_joint_angles(), "{name}");
        let mut needs = Needs::of(ctrl.as_ref());
        let m_nan = Measurement::measure_plant(&plant, 0.3, &x, needs).unwrap();
        assert!(m_nan.q[0][0].is_nan(), "{name}");
        needs.angles = true;
        let m = Measurement::measure_plant(&plant, 0.3, &x, needs).unwrap();
        assert!(m.q[0].iter().all(|v| v.is_finite()), "{name}");
        let mut xc = vec![0.0; ctrl.n_states()];
        ctrl.init_state(&m, &mut xc).unwrap();
        let nc = plant.n_cyl();
        let (mut u, mut dxc, mut u_nan, mut dxc_nan) = (vec![0.0; nc], vec![0.0; xc.len()], vec![0.0; nc], vec![0.0; xc.len()]);
        ctrl.update(&m, &xc, &mut u, &mut dxc).unwrap();
        ctrl.update(&m_nan, &xc, &mut u_nan, &mut dxc_nan).unwrap();
        assert!(u.iter().all(|v| v.is_finite()), "{name}: {u:?}");
        assert_eq!(bits(&u), bits(&u_nan), "{name}: the input depends on q");
        assert_eq!(bits(&dxc), bits(&dxc_nan), "{name}: the state rate depends on q");
    }
    let reg = Regulating::new(&cfg, common::regulating_cfg(RegulatingVariant::Full, 50.0, 1e-4, 10.0, 1.0, [1.15, -0.50, 0.0])).unwrap();
    assert!(reg.needs_joint_angles());
}
