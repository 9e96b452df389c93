//! The proportional baseline on the closed chain (SPEC §4): linearized at the
//! lifted target with exact (dual-number) Jacobians, the 2000 V/m loop of the
//! rig has an unstable mode near 43 Hz, while the demo gain is stable.

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::Plant;
use nalgebra::{DMatrix, Vector3};
use num_dual::Dual64;

/// Closed-loop Jacobian ∂f/∂x of ẋ = f(x, K_P (x_d − x_piston(x))) at x.
fn closed_loop_jacobian(p: &Plant, x: &[f64], gain: f64, x_d: &[f64]) -> DMatrix<f64> {
    let n = x.len();
    let nc = p.n_cyl();
    let mut a = DMatrix::zeros(n, n);
    for k in 0..n {
        let xd: Vec<Dual64> = (0..n).map(|i| Dual64::new(x[i], if i == k { 1.0 } else { 0.0 })).collect();
        let pose = Vector3::new(xd[0], xd[1], xd[2]);
        let xp = p.piston_positions_t(&pose).unwrap();
        let u: Vec<Dual64> = (0..nc).map(|c| (Dual64::from(x_d[c]) - xp[c]) * gain).collect();
        let mut dx = vec![Dual64::from(0.0); n];
        p.derivative_t(&xd, &u, &mut dx).unwrap();
        for i in 0..n {
            a[(i, k)] = dx[i].eps;
        }
    }
    // balance: pressures in MPa (a similarity transform; the spectrum is unchanged,
    // but entries of 1e11 next to 1e-5 otherwise cost the eigen-solver its accuracy)
    let scale = |i: usize| if (6..6 + 2 * nc).contains(&i) { 1e6 } else { 1.0 };
    for i in 0..n {
        for k in 0..n {
            a[(i, k)] *= scale(k) / scale(i);
        }
    }
    a
}

fn dominant_mode(gain: f64) -> (f64, f64) {
    let p = common::benchmark_with(|c| c.friction.model = FrictionModel::Viscous);
    let target = Vector3::new(1.15, -0.35, 0.0);
    let x = p.static_state(&target, &Vector3::zeros(), false).unwrap();
    let x_d = p.piston_positions(&target).unwrap();
    let a = closed_loop_jacobian(&p, &x, gain, &x_d);
    let eig = a.complex_eigenvalues();
    // the largest real part among the oscillatory modes (the zero eigenvalues of the
    // pressure combinations that move nothing and of the bristle states are excluded)
    let m = eig.iter().filter(|e| e.im.abs() > 1.0).max_by(|a, b| a.re.partial_cmp(&b.re).unwrap()).unwrap();
    (m.re, m.im.abs())
}

#[test]
fn rig_gain_is_unstable_on_the_closed_chain() {
    let (re, im) = dominant_mode(2000.0);
    println!("2000 V/m: most unstable mode {re:+.3} ± {im:.2}j 1/s ({:.1} Hz)", im / std::f64::consts::TAU);
    // SPEC §4 quotes ≈ +7.6 ± 272.7j 1/s (43 Hz). The frequency is set by the geometry
    // and the oil stiffness; the growth rate also depends on the equilibrium pressures
    // (not stated in SPEC; here P_O = P_s/2), hence the looser bound on the real part.
    assert!(re > 0.0, "expected an unstable mode, got {re} ± {im}j");
    assert!((re - 7.6).abs() < 1.0 && (im - 272.7).abs() < 2.0, "{re} ± {im}j");
}

#[test]
fn only_low_gains_are_stable_and_the_demo_gain_is_one() {
    // With viscous friction only (K_damp = 200 N s/m) the ≈ 43 Hz hydraulic mode has
    // damping ratio ≈ 5e-4, so the proportional loop tolerates only a small gain.
    let (re_demo, im_demo) = dominant_mode(30.0);
    println!("30 V/m (demo): least damped oscillatory mode {re_demo:+.4} ± {im_demo:.1}j 1/s");
    assert!(re_demo < 0.0);
    let (re_200, _) = dominant_mode(200.0);
    assert!(re_200 > 0.0, "200 V/m should already be unstable: {re_200}");
    // stability threshold by bisection
    let (mut lo, mut hi) = (30.0, 200.0);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if dominant_mode(mid).0 < 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    println!("largest stable proportional gain ≈ {lo:.1} V/m");
    assert!(lo > 30.0 && lo < 60.0, "{lo}");
}

#[test]
#[ignore]
fn print_spectra() {
    let p = common::benchmark_with(|c| c.friction.model = FrictionModel::Viscous);
    let target = Vector3::new(1.15, -0.35, 0.0);
    let x = p.static_state(&target, &Vector3::zeros(), false).unwrap();
    let x_d = p.piston_positions(&target).unwrap();
    for gain in [0.0, 1e-3, 50.0, 200.0, 2000.0] {
        let a = closed_loop_jacobian(&p, &x, gain, &x_d);
        let mut e: Vec<_> = a.complex_eigenvalues().iter().copied().collect();
        e.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap());
        println!("gain {gain}: {:?}", e.iter().map(|c| format!("{:.3}{:+.3}j", c.re, c.im)).collect::<Vec<_>>());
    }
}

#[test]
#[ignore]
fn print_open_loop() {
    for model in [FrictionModel::None, FrictionModel::Viscous] {
        let p = common::benchmark_with(|c| { c.friction.model = model; c.ground.enabled = false; });
        let target = Vector3::new(1.15, -0.35, 0.0);
        let x = p.static_state(&target, &Vector3::zeros(), false).unwrap();
        let x_d = p.piston_positions(&target).unwrap();
        let a = closed_loop_jacobian(&p, &x, 0.0, &x_d);
        // finite-difference check
        let n = x.len();
        let mut fd = DMatrix::zeros(n, n);
        let u = vec![0.0; 6];
        for k in 0..n {
            let h = if k < 6 { 1e-7 } else { 1.0 };
            let mut xp = x.clone(); xp[k] += h;
            let mut xm = x.clone(); xm[k] -= h;
            let mut dp = vec![0.0; n]; let mut dm = vec![0.0; n];
            p.derivative(&xp, &u, &mut dp).unwrap();
            p.derivative(&xm, &u, &mut dm).unwrap();
            for i in 0..n { fd[(i, k)] = (dp[i] - dm[i]) / (2.0 * h); }
        }
        println!("{model:?}: |A - FD| / |A| = {:.2e}", (&a - &fd).norm() / a.norm());
        let mut e: Vec<_> = a.complex_eigenvalues().iter().copied().collect();
        e.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap());
        println!("{model:?}: {:?}", e.iter().map(|c| format!("{:.3}{:+.3}j", c.re, c.im)).collect::<Vec<_>>());
        // mechanical block only: stiffness K = -∂Ẍ/∂X with pressures fixed
        let kx = a.view((3, 0), (3, 3)).clone_owned();
        println!("{model:?}: dXdd/dX = {kx}");
    }
}

#[test]
#[ignore]
fn print_at_reached_equilibrium() {
    use cohydra_core::control::Proportional;
    use cohydra_core::sim::{simulate, IntegratorKind, SimOptions};
    let p = common::benchmark_with(|c| c.friction.model = FrictionModel::Viscous);
    let target = Vector3::new(1.15, -0.35, 0.0);
    let x_d = p.piston_positions(&target).unwrap();
    let xs = p.static_state(&target, &Vector3::zeros(), false).unwrap();
    for gain in [10.0, 20.0, 30.0, 40.0] {
        let a = closed_loop_jacobian(&p, &xs, gain, &x_d);
        let m = a.complex_eigenvalues().iter().copied().max_by(|a, b| a.re.partial_cmp(&b.re).unwrap()).unwrap();
        let slow = a.complex_eigenvalues().iter().copied().filter(|e| e.re < -1e-6).max_by(|a, b| a.re.partial_cmp(&b.re).unwrap()).unwrap();
        println!("static eq, gain {gain}: max re {:.4}{:+.3}j, slowest decaying {:.4}{:+.3}j", m.re, m.im, slow.re, slow.im);
    }
    let x0 = p.initial_state().unwrap();
    for gain in [30.0, 100.0, 200.0, 400.0] {
        let ctrl = Proportional::new(&p, gain, target).unwrap();
        let opts = SimOptions { duration: 20.0, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1000 };
        let tr = simulate(&p, &ctrl, &x0, &opts, &mut |_| true).unwrap();
        let ns = tr.n_states;
        let xf = &tr.state[(tr.len() - 1) * ns..];
        let a = closed_loop_jacobian(&p, xf, gain, &x_d);
        let m = a.complex_eigenvalues().iter().copied().max_by(|a, b| a.re.partial_cmp(&b.re).unwrap()).unwrap();
        let ey = target[1] - xf[1];
        println!("reached eq, gain {gain}: e_y {ey:.2e}, max re {:.4}{:+.3}j, F_int_end {:?}", m.re, m.im, &tr.f_int[tr.f_int.len() - 3..]);
    }
}
