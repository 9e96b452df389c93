//! Linear models with inputs and outputs (`sim::linear_model`): each block checked against an
//! independent computation — the closed-loop A against `sim::linearize`, C against finite
//! differences of the plant's own output functions, B's wrench columns against M(X)⁻¹, B's valve
//! columns against a one-sided finite difference of the derivative, the reference columns against
//! central differences of the loop's f64 right-hand side with the reference shifted, and the valve
//! sides against each other.

mod common;

use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::tracking::{Tracking, TrackingConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::{closed_loop_linear_model, linearize, plant_linear_model, LinInput, LinOutput, ValveSide};
use cohydra_core::control::Proportional;
use cohydra_core::Plant;
use nalgebra::{DMatrix, Vector3};

const ALL_OUT: [LinOutput; 6] = LinOutput::ALL;
const ALL_IN: [LinInput; 3] = LinInput::ALL;
const PLANT_IN: [LinInput; 2] = [LinInput::Valves, LinInput::Wrench];

fn plant() -> Plant {
    common::benchmark_with(|c| {
        c.ground.enabled = false;
        c.friction.model = FrictionModel::Viscous;
    })
}

/// A held, moving state with pressures away from the static ones.
fn moving_state(p: &Plant) -> Vec<f64> {
    let mut x = p.static_state(&Vector3::new(1.15, -0.4, 0.02), &Vector3::new(30.0, 0.0, 5.0), false).unwrap();
    x[3] = 0.02;
    x[4] = -0.03;
    x[5] = 0.01;
    x
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).abs().max() / b.abs().max().max(1e-300)
}

#[test]
fn closed_loop_state_matrix_is_that_of_linearize() {
    let p = Plant::new(&magnum()).unwrap();
    let ctrl = Tracking::new(&magnum(), TrackingConfig::chapter4(ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 })).unwrap();
    let mut y = p.static_state(&Vector3::new(1.15, -0.5, 0.0), &Vector3::new(20.0, 0.0, 3.0), false).unwrap();
    y[4] = 0.05;
    let m = Measurement::from_plant(&p, 0.4, &y, false).unwrap();
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&m, &mut xc).unwrap();
    y.extend(xc);
    let lin = linearize(&p, &ctrl, 0.4, &y).unwrap();
    let lm = closed_loop_linear_model(&p, &ctrl, 0.4, &y, &ALL_IN, &ALL_OUT, ValveSide::Positive).unwrap();
    assert!(rel(&lm.a, &lin.a) < 1e-12, "A differs from linearize's by {}", rel(&lm.a, &lin.a));
    assert_eq!(lm.states, lin.names);
    assert_eq!((lm.b.ncols(), lm.c.nrows()), (6 + 3 + 3, 3 + 3 + 6 + 12 + 3 + 6));
    // the valve input adds to the controller's output: ∂u_sat/∂δu = I where u is not saturated
    let nc = p.n_cyl();
    let rows = lm.outputs.iter().position(|s| s == "u_sat[0]").unwrap();
    let d_uu = lm.d.view((rows, 0), (nc, nc)).into_owned();
    assert!(rel(&d_uu, &DMatrix::identity(nc, nc)) < 1e-15, "{d_uu}");
}

#[test]
fn output_matrix_is_the_derivative_of_the_plants_outputs() {
    let p = plant();
    let x = moving_state(&p);
    let u = [0.5, -0.3, 0.2, -0.1, 0.4, -0.6];
    let lm = plant_linear_model(&p, &x, &u, &PLANT_IN, &ALL_OUT, ValveSide::Positive).unwrap();
    // central differences of Plant::outputs (f64, an independent path: it recomputes every term)
    let out = |x: &[f64]| {
        let o = p.outputs(x, &u).unwrap();
        let mut v: Vec<f64> = o.pose.iter().chain(o.pose_rate.iter()).copied().collect();
        v.extend_from_slice(&o.x_piston[..6]);
        v.extend_from_slice(&o.p_in[..6]);
        v.extend_from_slice(&o.p_out[..6]);
        v.extend(o.f_int.iter());
        v.extend_from_slice(&o.u_sat[..6]);
        v
    };
    let n = x.len();
    let scale = |i: usize| if (6..18).contains(&i) { 1e3 } else { 1e-6 };
    let mut fd = DMatrix::zeros(lm.c.nrows(), n);
    for k in 0..n {
        let h = scale(k);
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += h;
        xm[k] -= h;
        let (a, b) = (out(&xp), out(&xm));
        for i in 0..a.len() {
            fd[(i, k)] = (a[i] - b[i]) / (2.0 * h);
        }
    }
    for i in 0..lm.c.nrows() {
        let row_scale = lm.c.row(i).abs().max().max(fd.row(i).abs().max()).max(1e-12);
        let err = (lm.c.row(i) - fd.row(i)).abs().max() / row_scale;
        assert!(err < 1e-5, "C row {} ({}): {err:.2e}\n{}\n{}", i, lm.outputs[i], lm.c.row(i), fd.row(i));
    }
    // D: only the applied valve voltages (= u) and the internal force (through Ẍ, from the wrench) feed through
    let fint = lm.outputs.iter().position(|s| s == "F_int_x").unwrap();
    for i in 0..lm.d.nrows() {
        for k in 0..lm.d.ncols() {
            let expect_zero = !(lm.outputs[i].starts_with("u_sat") && k < 6 || (fint..fint + 3).contains(&i) && k >= 6);
            if expect_zero {
                assert_eq!(lm.d[(i, k)], 0.0, "D[{}, {}]", lm.outputs[i], lm.inputs[k]);
            }
        }
    }
}

#[test]
fn wrench_columns_are_the_inverse_mass_matrix() {
    let p = plant();
    let x = moving_state(&p);
    let lm = plant_linear_model(&p, &x, &[0.0; 6], &[LinInput::Wrench], &[LinOutput::Pose], ValveSide::Positive).unwrap();
    let chain = p.chain(&Vector3::new(x[0], x[1], x[2]), &Vector3::new(x[3], x[4], x[5])).unwrap();
    let m_inv = chain.m.try_inverse().unwrap();
    let b_acc = lm.b.view((3, 0), (3, 3)).into_owned();
    let expect = DMatrix::from_iterator(3, 3, m_inv.iter().copied());
    assert!(rel(&b_acc, &expect) < 1e-12, "{b_acc} vs {expect}");
    // nothing else responds instantly to a force: pose rates, pressures and bristles have no wrench column
    assert!(lm.b.view((0, 0), (3, 3)).iter().chain(lm.b.view((6, 0), (x.len() - 6, 3)).iter()).all(|v| *v == 0.0));
}

#[test]
fn valve_columns_are_one_sided_differences_of_the_derivative() {
    let p = plant();
    // held by closed valves: u = 0, where the flow law has its kink
    let x = p.static_state(&Vector3::new(1.15, -0.35, 0.0), &Vector3::zeros(), false).unwrap();
    let n = x.len();
    let f = |u: &[f64]| {
        let mut dx = vec![0.0; n];
        p.derivative(&x, u, &mut dx).unwrap();
        dx
    };
    let pos = plant_linear_model(&p, &x, &[0.0; 6], &[LinInput::Valves], &[LinOutput::Pose], ValveSide::Positive).unwrap();
    let neg = plant_linear_model(&p, &x, &[0.0; 6], &[LinInput::Valves], &[LinOutput::Pose], ValveSide::Negative).unwrap();
    let mean = plant_linear_model(&p, &x, &[0.0; 6], &[LinInput::Valves], &[LinOutput::Pose], ValveSide::Mean).unwrap();
    let f0 = f(&[0.0; 6]);
    let h = 1e-6;
    for k in 0..6 {
        for (side, lm) in [(1.0, &pos), (-1.0, &neg)] {
            let mut u = [0.0; 6];
            u[k] = side * h;
            let fk = f(&u);
            for i in 0..n {
                let fd = (fk[i] - f0[i]) / (side * h);
                assert!((lm.b[(i, k)] - fd).abs() <= 1e-6 * fd.abs().max(1.0), "side {side}, ∂{}/∂u[{k}]: {} vs {fd}", pos.states[i], lm.b[(i, k)]);
            }
        }
    }
    // the sides differ at u = 0 (supply vs tank orifice), and the mean is their average
    assert!(rel(&pos.b, &neg.b) > 1e-3);
    assert!(rel(&mean.b, &((&pos.b + &neg.b) * 0.5)) < 1e-15);
    assert!(rel(&mean.a, &pos.a) < 1e-15, "A does not depend on the side at u = 0 (the flow is 0 on both)");
}

#[test]
fn bad_points_are_errors_naming_the_entry() {
    let p = plant();
    let mut x = moving_state(&p);
    x[7] = f64::NAN;
    let e = plant_linear_model(&p, &x, &[0.0; 6], &PLANT_IN, &ALL_OUT, ValveSide::Mean).unwrap_err().to_string();
    assert!(e.contains("p_in[1]"), "{e}");
    let e = plant_linear_model(&p, &x[..10], &[0.0; 6], &PLANT_IN, &ALL_OUT, ValveSide::Mean).unwrap_err().to_string();
    assert!(e.contains("state"), "{e}");
}

/// [plant rate; controller rate] of the closed loop at `y` with the reference shifted by `shift`, in
/// f64 through the controller's own update (no dual numbers).
fn loop_rate(p: &Plant, ctrl: &dyn Controller, t: f64, y: &[f64], shift: Vector3<f64>) -> Vec<f64> {
    let ns = p.n_states();
    let mut m = Measurement::from_plant(p, t, &y[..ns], ctrl.needs_contact_forces()).unwrap();
    m.x_d_offset = shift;
    let mut u = vec![0.0; p.n_cyl()];
    let mut dy = vec![0.0; y.len()];
    ctrl.update(&m, &y[ns..], &mut u, &mut dy[ns..]).unwrap();
    let u: Vec<f64> = u.iter().map(|v| p.hydraulics.saturate(*v)).collect();
    p.derivative_t(&y[..ns], &u, &mut dy[..ns]).unwrap();
    dy
}

#[test]
fn reference_columns_are_central_differences_of_the_shifted_loop() {
    let p = plant();
    let tracking = Tracking::new(&p.config, TrackingConfig::chapter4(ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 })).unwrap();
    let proportional = Proportional::new(&p, 20.0, Vector3::new(1.15, -0.38, 0.01)).unwrap();
    for (name, ctrl) in [("tracking", &tracking as &dyn Controller), ("proportional", &proportional)] {
        let mut y = moving_state(&p);
        let m = Measurement::from_plant(&p, 0.4, &y, false).unwrap();
        let mut xc = vec![0.0; ctrl.n_states()];
        ctrl.init_state(&m, &mut xc).unwrap();
        y.extend(xc);
        let lm = closed_loop_linear_model(&p, ctrl, 0.4, &y, &[LinInput::Reference], &[LinOutput::Valves], ValveSide::Positive).unwrap();
        assert_eq!(lm.inputs, ["dx_d", "dy_d", "dpsi_d"]);
        let h = 1e-6;
        let mut fd = DMatrix::zeros(y.len(), 3);
        for j in 0..3 {
            let e = Vector3::from_fn(|i, _| if i == j { h } else { 0.0 });
            let (up, down) = (loop_rate(&p, ctrl, 0.4, &y, e), loop_rate(&p, ctrl, 0.4, &y, -e));
            for i in 0..y.len() {
                fd[(i, j)] = (up[i] - down[i]) / (2.0 * h);
            }
        }
        // central differences: truncation h² |f‴| and rounding ε|f|/h, about 1e-7 of the largest entry
        assert!(rel(&lm.b, &fd) < 1e-6, "{name}: B differs from the differences by {}", rel(&lm.b, &fd));
        assert!(lm.b.abs().max() > 1.0, "{name}: the reference moves the loop");
    }
}

#[test]
fn the_plant_alone_has_no_reference_input() {
    let p = plant();
    let x = moving_state(&p);
    let e = plant_linear_model(&p, &x, &[0.0; 6], &[LinInput::Reference], &[LinOutput::Pose], ValveSide::Mean).unwrap_err();
    assert!(e.to_string().contains("closed loop"), "{e}");
}
