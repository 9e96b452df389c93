//! The controllers' model against the plant, and the controllers in closed loop
//! (thesis Ch. 3–4, SPEC §4, §7).
//!
//! 1. Linear parameterization of the mechanics: Θ(X, w, v, a) θ = M a + D(X, w) v + G,
//!    with the regressor, `dynamics_theta` and the plant's own assembly agreeing.
//! 2. Linear parameterization of the hydraulics: Φ φ = Ḟ = A_I Ṗ_I − A_O Ṗ_O.
//! 3. Ḟ^d (dual numbers) is the time derivative of F^d along closed-loop trajectories.
//! 4. Three-robot lift with 3.2: target, payload estimate, internal-force bases.
//! 5. Invalid gains are rejected, naming the field.
#![allow(clippy::needless_range_loop)]

mod common;

use cohydra_core::control::Mechanism;
use cohydra_core::config::{magnum, PlantConfig};
use cohydra_core::control::model::ControllerModel;
use cohydra_core::control::regulating::{InternalBasis, Regulating, RegulatingVariant};
use cohydra_core::control::tracking::Tracking;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::model::grasp::internal_wrenches_full;
use cohydra_core::sim::simulate;
use cohydra_core::{Error, Plant, MAX_CYL};
use nalgebra::{Vector2, Vector3};
use num_dual::Dual64;
use proptest::prelude::*;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

fn sym(r: f64) -> std::ops::Range<f64> {
    -r..r
}

/// A pose near (1.15, −0.45, 0) ± (0.1, 0.1, 0.1) and three vectors with entries ±`r`.
fn state_strategy(r: f64) -> impl Strategy<Value = (Vector3<f64>, [Vector3<f64>; 3])> {
    (
        (sym(0.1), sym(0.1), sym(0.1)),
        prop::array::uniform3((sym(r), sym(r), sym(r))),
    )
        .prop_map(|((dx, dy, dp), vs)| (Vector3::new(1.15 + dx, -0.45 + dy, dp), vs.map(|(a, b, c)| Vector3::new(a, b, c))))
}

// ---------------------------------------------------------------------------
// 1. Θ θ = M Ẍ + D Ẋ + G
// ---------------------------------------------------------------------------

/// Checks of the mechanical parameterization at one state; Err(()) when unreachable.
fn check_theta(cfg: &PlantConfig, x: &Vector3<f64>, w: &Vector3<f64>, v: &Vector3<f64>, a: &Vector3<f64>) -> Result<(), TestCaseError> {
    let plant = Plant::new(cfg).unwrap();
    let model = ControllerModel::new(cfg).unwrap();
    if plant.joint_angles(x, 0.0).is_err() {
        return Err(TestCaseError::reject("unreachable"));
    }
    let n = model.n();
    let nt = model.n_theta();
    let th = model.theta_nominal();
    prop_assert_eq!(th.len(), nt);
    let rel = |a: Vector3<f64>, b: Vector3<f64>, scale: f64| (a - b).norm() / scale;

    // w ≠ v: Θ(X, w, v, a) θ, dynamics_theta and M a + D(X, w) v + G
    let terms = model.terms(x, w).unwrap();
    let mut reg = vec![0.0; 3 * nt];
    model.regressor(&terms[..n], w, v, a, &mut reg);
    let theta_theta: Vector3<f64> = (0..nt).fold(Vector3::zeros(), |acc, j| acc + Vector3::new(reg[3 * j], reg[3 * j + 1], reg[3 * j + 2]) * th[j]);
    let dyn_wv = model.dynamics_theta(&terms[..n], &th, w, v, a);
    let chain = plant.chain(x, w).unwrap();
    let d_w = plant.d_matrix(x, w).unwrap();
    let plant_wv = chain.m * a + d_w * v + chain.g;
    // Scale: the sum of the three terms' sizes. All sides are sums of a few hundred
    // products, so agreement is to rounding: measured ≤ 5e-16 relative over 3000 states
    // (n = 2 and 3); 1e-12 allows for unlucky cancellation and still catches any wrong
    // parameter (one θ entry is ≥ 1e-2 of the total).
    let scale = (chain.m * a).norm() + (d_w * v).norm() + chain.g.norm();
    prop_assert!(rel(theta_theta, dyn_wv, scale) < 1e-12, "Θθ {} vs dynamics_theta {}", theta_theta, dyn_wv);
    prop_assert!(rel(dyn_wv, plant_wv, scale) < 1e-12, "dynamics_theta {} vs M a + D(X,w) v + G {}", dyn_wv, plant_wv);

    // w = v = Ẋ: against the plant's own assembly M a + (D Ẋ)Ẋ + G (chain.d_xd is built from
    // C q̇ + H Ȧ Ẋ directly, not from a_dot as a matrix)
    let terms = model.terms(x, v).unwrap();
    model.regressor(&terms[..n], v, v, a, &mut reg);
    let theta_theta: Vector3<f64> = (0..nt).fold(Vector3::zeros(), |acc, j| acc + Vector3::new(reg[3 * j], reg[3 * j + 1], reg[3 * j + 2]) * th[j]);
    let dyn_vv = model.dynamics_theta(&terms[..n], &th, v, v, a);
    let chain = plant.chain(x, v).unwrap();
    let plant_vv = chain.m * a + chain.d_xd + chain.g;
    let scale = (chain.m * a).norm() + chain.d_xd.norm() + chain.g.norm();
    prop_assert!(rel(theta_theta, plant_vv, scale) < 1e-12, "Θθ {} vs plant {}", theta_theta, plant_vv);
    prop_assert!(rel(dyn_vv, plant_vv, scale) < 1e-12, "dynamics_theta {} vs plant {}", dyn_vv, plant_vv);

    // M(θ)
    let m_th = model.mass_matrix_theta(&terms[..n], &th);
    prop_assert!((m_th - chain.m).norm() < 1e-12 * chain.m.norm(), "M(θ) {} vs M {}", m_th, chain.m);

    // the parameterization is linear: each regressor column is the dynamics with θ = e_j
    // (spot-check two columns: a robot parameter and the object mass)
    for j in [3, nt - 2] {
        let mut e = vec![0.0; nt];
        e[j] = 1.0;
        let col = model.dynamics_theta(&terms[..n], &e, v, v, a);
        let rc = Vector3::new(reg[3 * j], reg[3 * j + 1], reg[3 * j + 2]);
        prop_assert!((col - rc).norm() <= 1e-12 * (col.norm() + 1.0), "column {}: {} vs {}", j, rc, col);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn mechanics_regressor_matches_the_plant((x, [w, v, a]) in state_strategy(0.5)) {
        // accelerations ±1 m/s², ±1 rad/s² (a from the same ±0.5 range, doubled)
        check_theta(&magnum(), &x, &w, &v, &(a * 2.0))?;
    }

    #[test]
    fn mechanics_regressor_matches_the_plant_for_three_robots((x, [w, v, a]) in state_strategy(0.5)) {
        check_theta(&common::magnum3(), &x, &w, &v, &(a * 2.0))?;
    }
}

// ---------------------------------------------------------------------------
// 2. Φ φ = Ḟ
// ---------------------------------------------------------------------------

/// (pose, velocity, p_in, p_out, u).
type HydraulicState = (Vector3<f64>, Vector3<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn hydraulics_strategy() -> impl Strategy<Value = HydraulicState> {
    (
        state_strategy(0.5),
        prop::collection::vec(1e6f64..6e6, MAX_CYL),
        prop::collection::vec(1e6f64..6e6, MAX_CYL),
        prop::collection::vec(-9.0f64..9.0, MAX_CYL),
    )
        .prop_map(|((x, [xd, _, _]), pi, po, u)| (x, xd, pi, po, u))
}

fn check_phi(cfg: &PlantConfig, x: Vector3<f64>, xd: Vector3<f64>, pi: &[f64], po: &[f64], u: &[f64]) -> Result<(), TestCaseError> {
    let plant = Plant::new(cfg).unwrap();
    let model = ControllerModel::new(cfg).unwrap();
    if plant.joint_angles(&x, 0.0).is_err() {
        return Err(TestCaseError::reject("unreachable"));
    }
    let nc = plant.n_cyl();
    let l = plant.layout;
    let mut s = vec![0.0; plant.n_states()];
    s[..3].copy_from_slice(x.as_slice());
    s[3..6].copy_from_slice(xd.as_slice());
    s[l.p_in()..l.p_in() + nc].copy_from_slice(&pi[..nc]);
    s[l.p_out()..l.p_out() + nc].copy_from_slice(&po[..nc]);
    let u = &u[..nc];
    let mut ds = vec![0.0; s.len()];
    plant.derivative(&s, u, &mut ds).unwrap();
    let o = plant.outputs(&s, u).unwrap();
    let phi = model.phi_nominal();
    prop_assert_eq!(phi.len(), 2 * nc);
    let p_s = plant.hydraulics.p_s;
    let floor = (1e-3 * p_s).sqrt();
    for k in 0..nc {
        let act = model.actuator(k);
        // the chamber volumes are not floored and the flows not clipped at these states
        let vi = act.dead_in + act.area_in * o.x_piston[k];
        let vo = act.dead_out - act.area_out * o.x_piston[k];
        prop_assert!(vi > 0.05 * act.dead_in && vo > 0.05 * act.dead_out);
        for dp in [p_s - pi[k], po[k], pi[k], p_s - po[k]] {
            prop_assert!(plant.hydraulics.orifice(dp) > floor);
        }
        let f_dot = act.area_in * ds[l.p_in() + k] - act.area_out * ds[l.p_out() + k];
        let sign = if u[k] >= 0.0 { 1.0 } else { -1.0 };
        let (a_k, b_k) = model.hydraulic_coefficients(k, o.x_piston[k], pi[k], po[k], p_s, sign);
        let phi_f = phi[2 * k] * a_k * u[k] - phi[2 * k + 1] * b_k * o.xd_piston[k];
        // Both sides are the same regularized orifice law; the two terms of Ḟ are
        // O(1e6–1e7) N/s and cancel only partly, so compare to their sum of magnitudes.
        // Measured ≤ 6e-16 relative over 3000 states; 1e-12 is rounding with a margin.
        let scale = (phi[2 * k] * a_k * u[k]).abs() + (phi[2 * k + 1] * b_k * o.xd_piston[k]).abs();
        prop_assert!((f_dot - phi_f).abs() <= 1e-12 * scale, "cylinder {}: Ḟ {} vs Φφ {} (u {})", k, f_dot, phi_f, u[k]);
        // φ = (βKK_sp, β) of the nominal actuator
        prop_assert_eq!(phi[2 * k], act.beta * act.k_valve * act.k_sp);
        prop_assert_eq!(phi[2 * k + 1], act.beta);
        // and the measured force is A_I P_I − A_O P_O
        prop_assert!((o.force[k] - (act.area_in * pi[k] - act.area_out * po[k])).abs() <= 1e-9 * act.area_in * p_s);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn hydraulic_regressor_matches_the_pressure_rates((x, xd, pi, po, u) in hydraulics_strategy()) {
        check_phi(&magnum(), x, xd, &pi, &po, &u)?;
    }

    #[test]
    fn hydraulic_regressor_matches_the_pressure_rates_for_three_robots((x, xd, pi, po, u) in hydraulics_strategy()) {
        check_phi(&common::magnum3(), x, xd, &pi, &po, &u)?;
    }
}

/// The coefficient a_k depends on sgn(U): using the other sign's coefficients is wrong
/// by far more than rounding (so the check above can fail).
#[test]
fn hydraulic_coefficients_depend_on_the_valve_direction() {
    let cfg = magnum();
    let model = ControllerModel::new(&cfg).unwrap();
    let p_s = model.plant.hydraulics.p_s;
    let (a_pos, b_pos): (f64, f64) = model.hydraulic_coefficients(0, 0.1, 5e6, 1e6, p_s, 1.0);
    let (a_neg, b_neg): (f64, f64) = model.hydraulic_coefficients(0, 0.1, 5e6, 1e6, p_s, -1.0);
    assert_eq!(b_pos, b_neg);
    assert!((a_pos - a_neg).abs() > 0.1 * a_pos, "{a_pos} vs {a_neg}");
}

// ---------------------------------------------------------------------------
// 3. Ḟ^d is the time derivative of F^d along the closed loop
// ---------------------------------------------------------------------------

/// Fourth-order central difference of `f` (sampled every `h`) at sample k:
/// (f₋₂ − 8f₋₁ + 8f₊₁ − f₊₂) / 12h, truncation error h⁴ f⁽⁵⁾ / 30.
fn central4(f: &[[f64; MAX_CYL]], k: usize, c: usize, h: f64) -> f64 {
    (f[k - 2][c] - 8.0 * f[k - 1][c] + 8.0 * f[k + 1][c] - f[k + 2][c]) / (12.0 * h)
}

/// Second-order central difference (for the convergence check).
fn central2(f: &[[f64; MAX_CYL]], k: usize, c: usize, h: f64) -> f64 {
    (f[k + 1][c] - f[k - 1][c]) / (2.0 * h)
}

/// Largest |Ḟ^d − FD(F^d)| over the samples in `window`, relative to the largest
/// |Ḟ^d| of that cylinder over the window, for the 4th- and the 2nd-order stencils.
fn rate_errors(f: &[[f64; MAX_CYL]], rate: &[[f64; MAX_CYL]], nc: usize, window: &[usize], h: f64) -> (f64, f64) {
    let (mut e4, mut e2) = (0.0f64, 0.0f64);
    for c in 0..nc {
        let scale = window.iter().map(|&k| rate[k][c].abs()).fold(0.0, f64::max);
        for &k in window {
            e4 = e4.max((rate[k][c] - central4(f, k, c, h)).abs() / scale);
            e2 = e2.max((rate[k][c] - central2(f, k, c, h)).abs() / scale);
        }
    }
    (e4, e2)
}

/// R1-like lift with 3.2: from the rest pose on the ground to (1.15, −0.35, 0).
#[test]
fn regulating_desired_force_rate_is_its_time_derivative() {
    let cfg = magnum();
    let plant = Plant::new(&cfg).unwrap();
    let ctrl = Regulating::new(&cfg, common::regulating_cfg(RegulatingVariant::Payload, 50.0, 1e-4, 10.0, 1.0, [1.15, -0.35, 0.0])).unwrap();
    let x0 = plant.initial_state().unwrap();
    let h = 1e-3;
    let tr = simulate(&plant, &ctrl, &x0, &common::continuous(4.0, 1e-10, 1e-10, 1), &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let (nt, ns, nx, nc) = (tr.len(), tr.n_states, tr.n_xc, plant.n_cyl());
    let mut f = Vec::with_capacity(nt);
    let mut rate = Vec::with_capacity(nt);
    for k in 0..nt {
        let m = Measurement::from_plant(&plant, tr.t[k], common::row(&tr.state, k, ns), false).unwrap();
        let (fd, fd_dot) = ctrl.desired_force_and_rate(&m, common::row(&tr.xc, k, nx)).unwrap();
        f.push(fd);
        rate.push(fd_dot);
    }
    // The object rests on the compliant ground until ĝ_o has grown enough to lift it
    // (≈ 2.2 s with K_I = 1): the unilateral contact makes the lift-off a kink in the
    // motion, and so does every start or end of valve saturation (the input is clipped:
    // Ṗ has a kink, F^d a jump in its 4th derivative). Use every sample more than 10 ms
    // away from both.
    let lift_off = (0..nt).rposition(|k| tr.f_ground[k] > 0.0).expect("starts on the ground");
    assert!(lift_off < nt - 1000, "lift-off at {} s leaves no window in flight", tr.t[lift_off]);
    let saturated: Vec<usize> = (0..nt).filter(|&k| (0..nc).any(|c| tr.u[k * nc + c].abs() >= plant.hydraulics.u_max)).collect();
    let window: Vec<usize> = (2..nt - 2).filter(|&k| k.abs_diff(lift_off) > 10 && saturated.iter().all(|&j| k.abs_diff(j) > 10)).collect();
    assert!(window.len() > nt / 2);
    let all: Vec<usize> = (2..nt - 2).collect();
    let (e4, e2) = rate_errors(&f, &rate, nc, &window, h);
    let (e4_all, _) = rate_errors(&f, &rate, nc, &all, h);
    eprintln!("regulating: lift-off {:.3} s, {} saturated samples ({:.3}..{:.3} s); rel. error 4th order {e4:.2e}, 2nd order {e2:.2e}, 4th order incl. lift-off and saturation {e4_all:.2e}",
        tr.t[lift_off], saturated.len(), saturated.first().map_or(f64::NAN, |&k| tr.t[k]), saturated.last().map_or(f64::NAN, |&k| tr.t[k]));
    // Measured: 1.4e-8 (2nd order 1.8e-5; 4.3e-7 with the saturation interval included).
    // The error is the stencil's truncation h⁴ f⁽⁵⁾/30, not the integrator's: rtol 1e-12
    // gives the same numbers, and integration noise (rtol 1e-10 on F^d ~ 1e3 N, amplified
    // by 1.5/h) is ~1e-4 N/s, ~1e-7 of Ḟ^d ~ 1e3 N/s. 1e-6 leaves a margin of ~70 and still
    // resolves any missing term of Ḟ^d (ĝ_o' alone is ≈ 250 N/s while the object is on the ground).
    assert!(e4 < 1e-6, "4th-order FD disagrees with Ḟ^d: {e4:.3e}");
    assert!(e4_all < 1e-4, "including the non-smooth instants: {e4_all:.3e}");
    // and the comparison is sharp: the 2nd-order stencil is far worse (O(h²) ≫ O(h⁴))
    assert!(e2 > 100.0 * e4, "2nd order {e2:.3e} vs 4th order {e4:.3e}");
}

/// The Ch. 4 tracking controller on the ptp reference (R5 gains, estimates off).
#[test]
fn tracking_desired_force_rate_is_its_time_derivative() {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    let plant = Plant::new(&cfg).unwrap();
    let ctrl = Tracking::new(&cfg, common::tracking_cfg(common::ptp_reference())).unwrap();
    let x0 = plant.static_state(&ctrl.reference.start(), &Vector3::zeros(), false).unwrap();
    let h = 1e-3;
    let tr = simulate(&plant, &ctrl, &x0, &common::continuous(3.0, 1e-10, 1e-10, 1), &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let (nt, ns, nx, nc) = (tr.len(), tr.n_states, tr.n_xc, plant.n_cyl());
    let nt_th = ctrl.model.n_theta();
    let int_cmd = [Dual64::from(0.0); 3];
    let mut f = Vec::with_capacity(nt);
    let mut rate = Vec::with_capacity(nt);
    let mut u = [0.0; MAX_CYL];
    let mut dxc = vec![0.0; nx];
    for k in 0..nt {
        let s = common::row(&tr.state, k, ns);
        let xc = common::row(&tr.xc, k, nx);
        let m = Measurement::from_plant(&plant, tr.t[k], s, false).unwrap();
        // the controller-state rates (observer, θ̂') at this sample
        ctrl.update(&m, xc, &mut u[..nc], &mut dxc).unwrap();
        let dual = |a: &[f64], b: &[f64]| Vector3::from_fn(|i, _| Dual64::new(a[i], b[i]));
        let th: Vec<Dual64> = (0..nt_th).map(|i| Dual64::new(xc[6 + i], dxc[6 + i])).collect();
        let rf = ctrl.reference.eval_dual(tr.t[k]);
        let fd = ctrl.desired_force(&dual(&s[..3], &s[3..6]), &dual(&xc[..3], &dxc[..3]), &dual(&xc[3..6], &dxc[3..6]), &th, &rf, &int_cmd).unwrap();
        f.push(fd.map(|v| v.re));
        rate.push(fd.map(|v| v.eps));
    }
    let sat = (0..nt * nc).filter(|&i| tr.u[i].abs() >= plant.hydraulics.u_max).count();
    // The reference is C⁴ (velocity shaped by a 7th-order smoothstep): its 5th derivative
    // jumps where the ramps meet the cruise and the hold, at t_a, t_a + t_c and T, and F^d
    // (which holds Ẍ^d) has a jump in its 3rd derivative there, where the 4th-order stencil
    // is only O(h²). Skip 5 ms around those instants, and the first 0.1 s (the observer and
    // θ̂ start from 50 %-off estimates: fast transient modes, large f⁽⁵⁾).
    let t_a = 35.0 / 16.0 * 0.15 / 0.6;
    let t_c = 0.3 / 0.15 - t_a;
    let joints = [t_a, t_a + t_c, 2.0 * t_a + t_c];
    let window: Vec<usize> = (100..nt - 2).filter(|&k| joints.iter().all(|tj| (tr.t[k] - tj).abs() > 5e-3)).collect();
    let all: Vec<usize> = (2..nt - 2).collect();
    let (e4, e2) = rate_errors(&f, &rate, nc, &window, h);
    let (e4_all, _) = rate_errors(&f, &rate, nc, &all, h);
    eprintln!("tracking: saturated samples {sat}; rel. error 4th order {e4:.2e}, 2nd order {e2:.2e}, 4th order incl. the reference's joints {e4_all:.2e}");
    // Measured: 3.1e-8 (2nd order 5.2e-5). With the first 0.1 s (observer and θ̂ transient
    // from 50 %-off estimates, fast modes) and the reference's joints included: 3.6e-4, at
    // the first samples. Same tolerance argument as for the regulating controller.
    assert!(e4 < 1e-6, "4th-order FD disagrees with Ḟ^d: {e4:.3e}");
    assert!(e4_all < 1e-3, "including the start and the reference's joints: {e4_all:.3e}");
    assert!(e2 > 100.0 * e4, "2nd order {e2:.3e} vs 4th order {e4:.3e}");
}

// ---------------------------------------------------------------------------
// 4. Three-robot lift with 3.2 and the internal-force bases
// ---------------------------------------------------------------------------

struct LiftResult {
    final_pose_error: f64,
    g_hat: Vector3<f64>,
    /// Largest |internal wrench| (full basis, N and N m) over the last second.
    internal_late: f64,
    /// Largest |internal wrench| over the whole run.
    internal_peak: f64,
    wall: f64,
}

fn three_robot_lift(basis: InternalBasis, k_int: f64, f_int_d: Vec<f64>) -> LiftResult {
    let cfg = common::magnum3();
    assert!(cfg.ground.enabled);
    let plant = Plant::new(&cfg).unwrap();
    let target = [1.15, -0.35, 0.0];
    let mut rc = common::regulating_cfg(RegulatingVariant::Payload, 50.0, 1e-4, 10.0, 1.0, target);
    rc.internal_basis = basis;
    rc.k_int = k_int;
    rc.f_int_d = f_int_d.clone();
    let ctrl = Regulating::new(&cfg, rc).unwrap();
    let x0 = plant.initial_state().unwrap();
    let t0 = std::time::Instant::now();
    let tr = simulate(&plant, &ctrl, &x0, &common::continuous(20.0, 1e-8, 1e-8, 10), &mut |_| true).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    let (nt, ns, n) = (tr.len(), tr.n_states, plant.n_robots());
    let last = common::row(&tr.state, nt - 1, ns);
    let final_pose_error = (v3(target) - Vector3::new(last[0], last[1], last[2])).norm();
    let xc = common::row(&tr.xc, nt - 1, tr.n_xc);
    let g_hat = Vector3::new(xc[0], xc[1], xc[2]);
    let alpha: Vec<f64> = plant.robots.iter().map(|r| r.alpha).collect();
    let internal = |k: usize| -> f64 {
        let s = common::row(&tr.state, k, ns);
        let terms = plant.robot_terms(&Vector3::new(s[0], s[1], s[2]), &Vector3::zeros()).unwrap();
        let r: Vec<Vector2<f64>> = (0..n).map(|i| terms[i].r).collect();
        let fc: Vec<Vector3<f64>> = (0..n).map(|i| Vector3::from_column_slice(&tr.f_c[(k * n + i) * 3..(k * n + i) * 3 + 3])).collect();
        let y = internal_wrenches_full(&r, &alpha, &fc);
        y.iter().enumerate().map(|(j, yj)| (yj - Vector3::from_column_slice(f_int_d.get(3 * j..3 * j + 3).unwrap_or(&[0.0; 3]))).amax()).fold(0.0, f64::max)
    };
    let late = (0..nt).filter(|&k| tr.t[k] >= 19.0).map(internal).fold(0.0, f64::max);
    let peak = (0..nt).map(internal).fold(0.0, f64::max);
    LiftResult { final_pose_error, g_hat, internal_late: late, internal_peak: peak, wall }
}

fn check_lift(label: &str, r: &LiftResult) {
    let mg = 80.0 * 9.81;
    eprintln!(
        "{label}: |X − X^d| {:.3e} m, ĝ_o − (0, m g, 0) = ({:.2e}, {:.2e}, {:.2e}), internal wrench max {:.3e} (last s) / {:.3e} (peak), wall {:.1} s",
        r.final_pose_error, r.g_hat[0], r.g_hat[1] - mg, r.g_hat[2], r.internal_late, r.internal_peak, r.wall
    );
    assert!(r.final_pose_error < 1e-3, "{label}: final pose error {} m", r.final_pose_error);
    assert!((r.g_hat[1] - mg).abs() < 0.01 * mg, "{label}: ĝ_o,y = {} N", r.g_hat[1]);
    assert!(r.g_hat[0].abs() < 0.01 * mg && r.g_hat[2].abs() < 0.01 * mg, "{label}: ĝ_o = {}", r.g_hat);
}

#[test]
fn three_robot_lift_with_the_full_internal_basis() {
    let r = three_robot_lift(InternalBasis::Full, 0.0, vec![]);
    check_lift("3 robots, full basis, K_int 0", &r);
}

#[test]
fn three_robot_lift_with_the_thesis_internal_basis() {
    let r = three_robot_lift(InternalBasis::Thesis, 0.0, vec![]);
    check_lift("3 robots, thesis basis, K_int 0", &r);
}

#[test]
fn three_robot_lift_with_internal_force_feedback() {
    let r = three_robot_lift(InternalBasis::Full, 1.0, vec![]);
    check_lift("3 robots, full basis, K_int 1", &r);
    // At the equilibrium F = F^d, so the contact wrenches' internal part is the commanded
    // F_int^d − K_int (F_int − F_int^d), whose fixed point is F_int = F_int^d = 0.
    // Measured: 3e-5 over the last second (peak 14 N during the lift, 24 N without K_int).
    // 1 N is ~0.4 % of the 262 N each robot carries.
    assert!(r.internal_late < 1.0, "internal wrenches settle at {} (N, N m)", r.internal_late);
}

/// A non-zero F_int^d in the full basis: the command (through (W^i)⁻¹(y_{i−1} − y_i)) and
/// the measurement (`internal_wrenches_full`) must use the same coordinates, or the
/// feedback settles elsewhere.
#[test]
fn three_robot_lift_holds_a_commanded_internal_wrench() {
    let f_int_d = vec![100.0, -50.0, 20.0, -80.0, 30.0, 10.0];
    for k_int in [0.0, 1.0] {
        let r = three_robot_lift(InternalBasis::Full, k_int, f_int_d.clone());
        check_lift(&format!("3 robots, full basis, K_int {k_int}, F_int^d {f_int_d:?}"), &r);
        assert!(r.internal_late < 1.0, "K_int {k_int}: internal wrenches settle {} (N, N m) away from F_int^d", r.internal_late);
    }
}

// ---------------------------------------------------------------------------
// 5. Invalid gains are rejected, naming the field
// ---------------------------------------------------------------------------

fn config_field<T: std::fmt::Debug>(r: cohydra_core::Result<T>) -> String {
    match r {
        Err(Error::Config { field, .. }) => field,
        other => panic!("expected a configuration error, got {other:?}"),
    }
}

fn bad_gain() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(-0.0), -1e3f64..-1e-12, Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// The regulating gains per field: (name, length for 2 robots and the variant).
fn regulating_lists(variant: RegulatingVariant) -> Vec<(&'static str, usize)> {
    let mut v = vec![("k_p", 6), ("gamma", 6), ("k_f", 6)];
    match variant {
        RegulatingVariant::Payload => v.push(("k_i", 3)),
        RegulatingVariant::General => v.push(("k_i", 6)),
        RegulatingVariant::Full => {}
    }
    v
}

fn set_regulating(rc: &mut cohydra_core::control::regulating::RegulatingConfig, name: &str, v: Vec<f64>) {
    match name {
        "k_p" => rc.k_p = v,
        "gamma" => rc.gamma = v,
        "k_f" => rc.k_f = v,
        "k_i" => rc.k_i = v,
        "gamma_phi" => rc.gamma_phi = v,
        _ => unreachable!(),
    }
}

const TRACKING_LISTS: [(&str, usize); 11] = [
    ("lambda1", 3),
    ("lambda2", 3),
    ("k_p", 3),
    ("l_p", 3),
    ("k_d", 3),
    ("k_d2", 3),
    ("k_f", 6),
    ("gamma_f", 6),
    ("gamma_theta_robot", 8),
    ("gamma_theta_object", 2),
    ("gamma_phi", 2),
];

fn set_tracking(tc: &mut cohydra_core::control::tracking::TrackingConfig, name: &str, v: Vec<f64>) {
    match name {
        "lambda1" => tc.lambda1 = v,
        "lambda2" => tc.lambda2 = v,
        "k_p" => tc.k_p = v,
        "l_p" => tc.l_p = v,
        "k_d" => tc.k_d = v,
        "k_d2" => tc.k_d2 = v,
        "k_f" => tc.k_f = v,
        "gamma_f" => tc.gamma_f = v,
        "gamma_theta_robot" => tc.gamma_theta_robot = v,
        "gamma_theta_object" => tc.gamma_theta_object = v,
        "gamma_phi" => tc.gamma_phi = v,
        _ => unreachable!(),
    }
}

fn variant_strategy() -> impl Strategy<Value = RegulatingVariant> {
    prop_oneof![Just(RegulatingVariant::Full), Just(RegulatingVariant::Payload), Just(RegulatingVariant::General)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    /// A full-length list of valid gains with one entry replaced by a non-positive or
    /// non-finite value is rejected as `controller.<name>[<index>]`; the list without
    /// the bad entry is accepted.
    #[test]
    fn regulating_rejects_a_bad_gain_entry(variant in variant_strategy(), which in 0usize..4, idx in 0usize..6, good in prop::collection::vec(1e-3f64..1e3, 6), bad in bad_gain()) {
        let cfg = magnum();
        let lists = regulating_lists(variant);
        let (name, len) = lists[which % lists.len()];
        let idx = idx % len;
        let mut rc = common::regulating_cfg(variant, 50.0, 1e-4, 10.0, 1.0, [1.15, -0.35, 0.0]);
        set_regulating(&mut rc, name, good[..len].to_vec());
        prop_assert!(Regulating::new(&cfg, rc.clone()).is_ok());
        // K_I = 0 is allowed (no adaptation): for k_i, zero is not a bad value
        let bad = if name == "k_i" && bad == 0.0 { -1.0 } else { bad };
        let mut v = good[..len].to_vec();
        v[idx] = bad;
        set_regulating(&mut rc, name, v);
        prop_assert_eq!(config_field(Regulating::new(&cfg, rc)), format!("controller.{name}[{idx}]"));
    }

    #[test]
    fn tracking_rejects_a_bad_gain_entry(which in 0usize..TRACKING_LISTS.len(), idx in 0usize..8, good in prop::collection::vec(1e-3f64..1e3, 8), bad in bad_gain()) {
        let mut cfg = magnum();
        cfg.ground.enabled = false;
        let (name, len) = TRACKING_LISTS[which];
        let idx = idx % len;
        let mut tc = common::tracking_cfg(common::ptp_reference());
        set_tracking(&mut tc, name, good[..len].to_vec());
        prop_assert!(Tracking::new(&cfg, tc.clone()).is_ok());
        let mut v = good[..len].to_vec();
        v[idx] = bad;
        set_tracking(&mut tc, name, v);
        prop_assert_eq!(config_field(Tracking::new(&cfg, tc)), format!("controller.{name}[{idx}]"));
    }
}

#[test]
fn regulating_rejects_bad_scalars_and_wrong_lengths() {
    let cfg = magnum();
    let base = || common::regulating_cfg(RegulatingVariant::Payload, 50.0, 1e-4, 10.0, 1.0, [1.15, -0.35, 0.0]);
    assert!(Regulating::new(&cfg, base()).is_ok());
    // a single value broadcasts, so a bad single value is entry 0
    for (name, field) in [("k_p", "controller.k_p[0]"), ("gamma", "controller.gamma[0]"), ("k_f", "controller.k_f[0]"), ("k_i", "controller.k_i[0]")] {
        for bad in [0.0, -1.0, f64::NAN] {
            if name == "k_i" && bad == 0.0 {
                continue; // K_I = 0 is allowed: no adaptation
            }
            let mut rc = base();
            set_regulating(&mut rc, name, vec![bad]);
            assert_eq!(config_field(Regulating::new(&cfg, rc)), field, "{name} = {bad}");
        }
    }
    // the example of the brief: the third joint gain
    let mut rc = base();
    rc.k_p = vec![50.0, 50.0, 0.0, 50.0, 50.0, 50.0];
    assert_eq!(config_field(Regulating::new(&cfg, rc)), "controller.k_p[2]");
    // K_int ≥ 0 (0 is allowed)
    for bad in [-1.0, -1e-9, f64::NAN, f64::INFINITY] {
        let mut rc = base();
        rc.k_int = bad;
        assert_eq!(config_field(Regulating::new(&cfg, rc)), "controller.k_int", "k_int = {bad}");
    }
    // wrong lengths (one value or one per joint / cylinder / estimate)
    for (name, len) in [("k_p", 2), ("k_p", 7), ("gamma", 3), ("k_f", 5), ("k_i", 2), ("k_i", 6), ("gamma_phi", 3)] {
        let mut rc = base();
        set_regulating(&mut rc, name, vec![1.0; len]);
        assert_eq!(config_field(Regulating::new(&cfg, rc)), format!("controller.{name}"), "{name} with {len} values");
    }
    // 3.3 takes K_I per joint
    let mut rc = base();
    rc.variant = RegulatingVariant::General;
    rc.k_i = vec![1.0; 3];
    assert_eq!(config_field(Regulating::new(&cfg, rc)), "controller.k_i");
    // the internal-force target must fit the basis (3 for the thesis's V, 3(n−1) for the full one)
    let cfg3 = common::magnum3();
    let mut rc = base();
    rc.internal_basis = InternalBasis::Full;
    rc.f_int_d = vec![0.0; 3];
    assert_eq!(config_field(Regulating::new(&cfg3, rc.clone())), "controller.f_int_d");
    rc.f_int_d = vec![0.0; 6];
    assert!(Regulating::new(&cfg3, rc).is_ok());
}

#[test]
fn tracking_rejects_bad_scalars_and_wrong_lengths() {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    let base = || common::tracking_cfg(common::ptp_reference());
    assert!(Tracking::new(&cfg, base()).is_ok());
    for (name, _) in TRACKING_LISTS.iter().take(8) {
        for bad in [0.0, -1.0, f64::NAN] {
            let mut tc = base();
            set_tracking(&mut tc, name, vec![bad]);
            assert_eq!(config_field(Tracking::new(&cfg, tc)), format!("controller.{name}[0]"), "{name} = {bad}");
        }
    }
    for bad in [-1.0, f64::NAN] {
        let mut tc = base();
        tc.k_int = bad;
        let field = config_field(Tracking::new(&cfg, tc));
        // (Regulating names this field `controller.k_int`, Tracking `controller.k_int[0]`)
        assert!(field == "controller.k_int" || field == "controller.k_int[0]", "k_int = {bad}: {field}");
    }
    for (name, len) in [("lambda1", 2), ("lambda2", 4), ("k_p", 2), ("l_p", 6), ("k_d", 2), ("k_d2", 2), ("k_f", 3), ("gamma_f", 7), ("gamma_theta_robot", 7), ("gamma_theta_object", 3), ("gamma_phi", 4)] {
        let mut tc = base();
        set_tracking(&mut tc, name, vec![1.0; len]);
        assert_eq!(config_field(Tracking::new(&cfg, tc)), format!("controller.{name}"), "{name} with {len} values");
    }
    for (name, v) in [("controller.theta_hat0_scale_robot", 0.0), ("controller.theta_hat0_scale_object", -1.0), ("controller.phi_hat0_scale", f64::NAN)] {
        let mut tc = base();
        match name {
            "controller.theta_hat0_scale_robot" => tc.theta_hat0_scale_robot = v,
            "controller.theta_hat0_scale_object" => tc.theta_hat0_scale_object = v,
            _ => tc.phi_hat0_scale = v,
        }
        assert_eq!(config_field(Tracking::new(&cfg, tc)), format!("{name}[0]"));
    }
}
