//! The controllers' model against the plant, and the controllers in closed loop
//! (thesis Ch. 3–4, SPEC §4, §7).
//!
//! 1. Linear parameterization of the mechanics: Θ(X, w, v, a) θ = M a + D(X, w) v + G,
//!    with the regressor, `dynamics_theta` and the plant's own assembly agreeing.
//! 2. Linear parameterization of the hydraulics: Φ φ = Ḟ = A_I Ṗ_I − A_O Ṗ_O.
//! 3. Ḟ^d (dual numbers) is the time derivative of F^d along closed-loop trajectories.
//! 4. Three-robot lift with 3.2: target, payload estimate, internal-force bases.
//! 5. Invalid gains are rejected, naming the field.

mod common;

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
    // Scale: the largest of the three terms; all three are sums of a few hundred
    // products of O(1e3) numbers, so agreement is to rounding (≈ 1e-14 relative).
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

fn hydraulics_strategy() -> impl Strategy<Value = (Vector3<f64>, Vector3<f64>, Vec<f64>, Vec<f64>, Vec<f64>)> {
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
    let (a_pos, b_pos) = model.hydraulic_coefficients(0, 0.1, 5e6, 1e6, p_s, 1.0);
    let (a_neg, b_neg) = model.hydraulic_coefficients(0, 0.1, 5e6, 1e6, p_s, -1.0);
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
fn rate_errors(f: &[[f64; MAX_CYL]], rate: &[[f64; MAX_CYL]], nc: usize, window: std::ops::Range<usize>, h: f64) -> (f64, f64) {
    let (mut e4, mut e2) = (0.0f64, 0.0f64);
    for c in 0..nc {
        let scale = window.clone().map(|k| rate[k][c].abs()).fold(0.0, f64::max);
        for k in window.clone() {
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
    let tr = simulate(&plant, &ctrl, &x0, &common::continuous(2.0, 1e-10, 1e-10, 1), &mut |_| true).unwrap();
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
    // The object rests on the (stiff, unilateral) ground until ĝ_o has grown enough to
    // lift it: the lift-off is a kink in the motion. Use the samples from 50 ms after
    // the last ground contact on.
    let lift_off = (0..nt).rposition(|k| tr.f_ground[k] > 0.0).expect("starts on the ground");
    let start = lift_off + 50;
    assert!(start + 200 < nt - 2, "lift-off at {} s leaves no window", tr.t[lift_off]);
    let sat = (0..nt * nc).filter(|&i| tr.u[i].abs() >= plant.hydraulics.u_max).count();
    let (e4, e2) = rate_errors(&f, &rate, nc, start..nt - 2, h);
    let (e4_all, _) = rate_errors(&f, &rate, nc, 2..nt - 2, h);
    eprintln!("regulating: lift-off {:.3} s, window {:.3}..{:.3} s, saturated samples {sat}; rel. error 4th order {e4:.2e}, 2nd order {e2:.2e}, 4th order incl. lift-off {e4_all:.2e}",
        tr.t[lift_off], tr.t[start], tr.t[nt - 3]);
    // Tolerance: stencil truncation h⁴ f⁽⁵⁾/30 plus integration noise amplified by 1.5/h
    // (rtol 1e-10 on F^d ~ 1e3 N gives ~1e-4 N/s against Ḟ^d ~ 1e3 N/s); see the report.
    assert!(e4 < 1e-5, "4th-order FD disagrees with Ḟ^d: {e4:.3e}");
    // and the comparison is sharp: the 2nd-order stencil is visibly worse (O(h²) ≫ O(h⁴))
    assert!(e2 > 10.0 * e4, "2nd order {e2:.3e} vs 4th order {e4:.3e}");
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
    // the observer and θ̂ start with a fast transient (estimates 50 % off): skip its first 0.2 s
    let start = 200;
    let (e4, e2) = rate_errors(&f, &rate, nc, start..nt - 2, h);
    let (e4_all, _) = rate_errors(&f, &rate, nc, 2..nt - 2, h);
    eprintln!("tracking: window {:.3}..{:.3} s, saturated samples {sat}; rel. error 4th order {e4:.2e}, 2nd order {e2:.2e}, 4th order from 2 ms {e4_all:.2e}", tr.t[start], tr.t[nt - 3]);
    assert!(e4 < 1e-5, "4th-order FD disagrees with Ḟ^d: {e4:.3e}");
    assert!(e2 > 10.0 * e4, "2nd order {e2:.3e} vs 4th order {e4:.3e}");
}
