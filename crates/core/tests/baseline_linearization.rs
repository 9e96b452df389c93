//! The proportional baseline on the closed chain (SPEC §4): linearized at the
//! lifted target with exact (dual-number) Jacobians, the 2000 V/m loop of the
//! rig has an unstable mode near 43 Hz, while the demo gain is stable.

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::Plant;
use nalgebra::{DMatrix, Vector3};
use num_dual::Dual64;

/// Closed-loop Jacobian ∂f/∂x of ẋ = f(x, K_P (x_d − x_piston(x))) at x.
///
/// At u = 0 the valve flow has a kink (which orifice opens depends on sgn u,
/// (2.22)–(2.23)); the dual numbers then take the u ≥ 0 side. `side = −1`
/// takes the u < 0 side instead (an input offset of −1e-300 V).
fn closed_loop_jacobian(p: &Plant, x: &[f64], gain: f64, x_d: &[f64]) -> DMatrix<f64> {
    closed_loop_jacobian_side(p, x, gain, x_d, 1.0)
}

fn closed_loop_jacobian_side(p: &Plant, x: &[f64], gain: f64, x_d: &[f64], side: f64) -> DMatrix<f64> {
    let n = x.len();
    let nc = p.n_cyl();
    let mut a = DMatrix::zeros(n, n);
    for k in 0..n {
        let xd: Vec<Dual64> = (0..n).map(|i| Dual64::new(x[i], if i == k { 1.0 } else { 0.0 })).collect();
        let pose = Vector3::new(xd[0], xd[1], xd[2]);
        let xp = p.piston_positions_t(&pose).unwrap();
        let offset = if side < 0.0 { -1e-300 } else { 0.0 };
        let u: Vec<Dual64> = (0..nc).map(|c| (Dual64::from(x_d[c]) - xp[c]) * gain + offset).collect();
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
    // u = 0 at the equilibrium, where the valve gain differs between u > 0 and u < 0:
    // small oscillations see both sides equally, so take the mean of the one-sided
    // Jacobians (what a central difference gives)
    let a = (closed_loop_jacobian_side(&p, &x, gain, &x_d, 1.0) + closed_loop_jacobian_side(&p, &x, gain, &x_d, -1.0)) * 0.5;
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
    // SPEC §4 quotes ≈ +7.6 ± 272.7j 1/s (43 Hz) at the static equilibrium with
    // P_O = P_s/2; the bounds are the rounding of the quoted figures. (One-sided
    // Jacobians give +7.16 (u ≥ 0) and +8.02 (u < 0), see `print_spectra`.)
    assert!(re > 0.0, "expected an unstable mode, got {re} ± {im}j");
    assert!((re - 7.6).abs() < 0.05 && (im - 272.7).abs() < 0.05, "{re} ± {im}j");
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
    for gain in [0.0, 1e-3, 30.0, 50.0, 200.0, 2000.0] {
        let ap = closed_loop_jacobian_side(&p, &x, gain, &x_d, 1.0);
        let am = closed_loop_jacobian_side(&p, &x, gain, &x_d, -1.0);
        for (name, a) in [("u>=0", ap.clone()), ("u<0", am.clone()), ("mean", (ap + am) * 0.5)] {
            let mut e: Vec<_> = a.complex_eigenvalues().iter().copied().collect();
            e.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap());
            println!("gain {gain} ({name}): {:?}", e.iter().take(6).map(|c| format!("{:.3}{:+.3}j", c.re, c.im)).collect::<Vec<_>>());
        }
    }
}

#[test]
fn exact_jacobian_matches_finite_differences_and_closed_valves_are_conservative() {
    let p = common::benchmark_with(|c| {
        c.friction.model = FrictionModel::None;
        c.ground.enabled = false;
    });
    let target = Vector3::new(1.15, -0.35, 0.0);
    // away from u = 0: there the valve flow has a kink (the orifice that opens
    // depends on sgn u, (2.22)–(2.23)), and the dual numbers take the u ≥ 0 side
    let off = target + Vector3::new(0.003, -0.004, 0.002);
    let mut x = p.static_state(&off, &Vector3::new(30.0, 0.0, 5.0), false).unwrap();
    x[3] = 0.02;
    x[5] = -0.03;
    let x_d = p.piston_positions(&target).unwrap();
    let n = x.len();
    let nc = p.n_cyl();
    // central differences of the unbalanced right-hand side, in the balanced units
    let a = closed_loop_jacobian(&p, &x, 100.0, &x_d);
    let scale = |i: usize| if (6..6 + 2 * nc).contains(&i) { 1e6 } else { 1.0 };
    let f = |y: &[f64]| {
        let xp = p.piston_positions_t(&Vector3::new(y[0], y[1], y[2])).unwrap();
        let u: Vec<f64> = (0..nc).map(|c| 100.0 * (x_d[c] - xp[c])).collect();
        let mut d = vec![0.0; n];
        p.derivative(y, &u, &mut d).unwrap();
        d
    };
    let mut worst = 0.0f64;
    for k in 0..n {
        let h = 1e-6 * scale(k);
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += h;
        xm[k] -= h;
        let (dp, dm) = (f(&xp), f(&xm));
        for i in 0..n {
            let fd = (dp[i] - dm[i]) / (2.0 * h) * scale(k) / scale(i);
            worst = worst.max((fd - a[(i, k)]).abs() / (a.column(k).norm() + 1e-12));
        }
    }
    // second-order differences with h = 1e-6 (relative): truncation ≈ 1e-12, rounding ≈ 1e-10
    assert!(worst < 1e-6, "dual-number Jacobian vs finite differences: {worst:.2e}");
    // valves closed, no friction: every eigenvalue is on the imaginary axis
    let a0 = closed_loop_jacobian(&p, &p.static_state(&off, &Vector3::zeros(), false).unwrap(), 0.0, &x_d);
    let max_re = a0.complex_eigenvalues().iter().map(|e| e.re.abs()).fold(0.0, f64::max);
    assert!(max_re < 1e-6, "a conservative linearization has |Re λ| = {max_re:.2e}");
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
        let opts = SimOptions { duration: 20.0, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1000, mode: Default::default(), xc_method: Default::default(), limits: Default::default() };
        let tr = simulate(&p, &ctrl, &x0, &opts, &mut |_| true).unwrap();
        let ns = tr.n_states;
        let xf = &tr.state[(tr.len() - 1) * ns..];
        let a = closed_loop_jacobian(&p, xf, gain, &x_d);
        let m = a.complex_eigenvalues().iter().copied().max_by(|a, b| a.re.partial_cmp(&b.re).unwrap()).unwrap();
        let ey = target[1] - xf[1];
        println!("reached eq, gain {gain}: e_y {ey:.2e}, max re {:.4}{:+.3}j, F_int_end {:?}", m.re, m.im, &tr.f_int[tr.f_int.len() - 3..]);
    }
}
