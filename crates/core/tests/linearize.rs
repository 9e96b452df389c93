//! The exact closed-loop linearization agrees with finite differences of the
//! closed loop, for every controller family (the dual path of each controller
//! update is the f64 path differentiated), and reproduces SPEC §4's R1t modes.

mod common;

use cohydra_core::config::magnum;
use cohydra_core::control::regulating::{Regulating, RegulatingConfig, RegulatingVariant};
use cohydra_core::control::tracking::{Tracking, TrackingConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::linearize;
use cohydra_core::Plant;
use nalgebra::Vector3;

fn regulating(variant: RegulatingVariant, kp: f64, gamma: f64, kf: f64, ki: f64, g0: f64) -> Regulating {
    let mut rc = RegulatingConfig::new(variant, kp, gamma, kf, ki, [1.15, -0.35, 0.0]);
    rc.g_hat0 = [0.0, g0, 0.0];
    rc.g_e_hat0 = vec![5.0];
    rc.phi_hat0_scale = 0.7;
    Regulating::new(&magnum(), rc).unwrap()
}

fn tracking() -> Tracking {
    Tracking::new(&magnum(), TrackingConfig::chapter4(ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 })).unwrap()
}

/// A moving state near `pose`, with the controller state perturbed from its initial value.
fn point(plant: &Plant, ctrl: &dyn Controller, pose: Vector3<f64>) -> Vec<f64> {
    let mut x = plant.static_state(&pose, &Vector3::new(40.0, 0.0, 8.0), false).unwrap();
    x[3] = 0.01;
    x[4] = 0.03;
    x[5] = -0.02;
    for k in 0..6 {
        x[6 + k] += 1e4 * (k as f64 + 1.0);
        x[12 + k] -= 7e3 * (k as f64 + 0.5);
    }
    let m = Measurement::from_plant(plant, 0.4, &x, false).unwrap();
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&m, &mut xc).unwrap();
    for (k, v) in xc.iter_mut().enumerate() {
        *v *= 1.0 + 0.01 * ((k % 5) as f64 - 2.0);
        *v += 1e-3 * (k as f64).sin();
    }
    x.extend(xc);
    x
}

/// Closed-loop right-hand side (continuous mode, f64).
fn rhs(plant: &Plant, ctrl: &dyn Controller, t: f64, y: &[f64]) -> Vec<f64> {
    let ns = plant.n_states();
    let m = Measurement::from_plant(plant, t, &y[..ns], false).unwrap();
    let mut u = [0.0; 6];
    let mut dy = vec![0.0; y.len()];
    let (dp, dxc) = dy.split_at_mut(ns);
    ctrl.update(&m, &y[ns..], &mut u, dxc).unwrap();
    for v in u.iter_mut() {
        *v = plant.hydraulics.saturate(*v);
    }
    plant.derivative(&y[..ns], &u, dp).unwrap();
    dy
}

fn check(name: &str, plant: &Plant, ctrl: &dyn Controller, y: &[f64]) {
    let t = 0.4;
    let lin = linearize(plant, ctrl, t, y).unwrap();
    let n = y.len();
    let mut worst = 0.0f64;
    let mut at = (0, 0);
    // a typical size per entry: 1 mm / 1 mrad for the mechanics, 1 unit for the rest
    let typ = |k: usize| y[k].abs().max(if k < 6 { 1e-3 } else { 1.0 });
    for k in 0..n {
        let h = 1e-6 * typ(k);
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        yp[k] += h;
        ym[k] -= h;
        let (fp, fm) = (rhs(plant, ctrl, t, &yp), rhs(plant, ctrl, t, &ym));
        let col_scale = (0..n).map(|i| lin.a[(i, k)].abs() * typ(k)).fold(0.0, f64::max) + 1e-9;
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            // compare in units of the column's largest response to a unit relative change
            let err = (fd - lin.a[(i, k)]).abs() * typ(k) / col_scale;
            if err > worst {
                worst = err;
                at = (i, k);
            }
        }
    }
    println!("{name}: worst relative mismatch {worst:.2e} at ∂{}/∂{}", lin.names[at.0], lin.names[at.1]);
    // central differences with h = 1e-6 relative: truncation ~1e-12, rounding ~1e-10/1e-6
    assert!(worst < 1e-4, "{name}: dual Jacobian differs from finite differences by {worst:.2e} at ∂{}/∂{}", lin.names[at.0], lin.names[at.1]);
}

#[test]
fn dual_jacobians_match_finite_differences_for_every_controller() {
    let plant = common::benchmark_with(|c| c.ground.enabled = false);
    for (name, ctrl) in [
        ("3.1", regulating(RegulatingVariant::Full, 50.0, 1e-4, 10.0, 1.0, 700.0)),
        ("3.2", regulating(RegulatingVariant::Payload, 50.0, 1e-4, 10.0, 1.0, 700.0)),
        ("3.3", regulating(RegulatingVariant::General, 12.0, 0.01, 40.0, 2.0, 0.0)),
    ] {
        let y = point(&plant, &ctrl, Vector3::new(1.152, -0.353, 0.004));
        check(name, &plant, &ctrl, &y);
    }
    let ctrl = tracking();
    let y = point(&plant, &ctrl, Vector3::new(1.152, -0.45, 0.004));
    check("4", &plant, &ctrl, &y);
}

#[test]
fn r1t_gains_are_unstable_at_the_lifted_equilibrium() {
    // SPEC §4: with Kp 8, Γ 0.01, K_F 40, K_I 5 the R1 loop has eigenvalues ≈ +0.82 ± 2.26j 1/s
    let plant = Plant::new(&magnum()).unwrap();
    let ctrl = regulating(RegulatingVariant::Payload, 8.0, 0.01, 40.0, 5.0, 80.0 * 9.81);
    let mut y = plant.static_state(&Vector3::new(1.15, -0.35, 0.0), &Vector3::zeros(), false).unwrap();
    y.extend([0.0, 80.0 * 9.81, 0.0]);
    let lin = linearize(&plant, &ctrl, 1.0, &y).unwrap();
    let top = lin.eigenvalues[0];
    println!("R1t: {:+.3} ± {:.3}j", top.re, top.im.abs());
    assert!((top.re - 0.82).abs() < 0.01 && (top.im.abs() - 2.26).abs() < 0.01, "{top}");
    // and the retuned gains of R1 are stable there (only the zero modes of the pressure
    // combinations that move nothing and of the bristle states remain on the axis)
    let ctrl = regulating(RegulatingVariant::Payload, 50.0, 1e-4, 10.0, 1.0, 80.0 * 9.81);
    let lin = linearize(&plant, &ctrl, 1.0, &y).unwrap();
    assert!(lin.eigenvalues[0].re < 1e-6, "{}", lin.eigenvalues[0]);
}
