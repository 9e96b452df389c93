//! The discontinuous projection (7.10) of the DSC adaptation laws:
//! - (7.14): μ̃ᵀ(Proj(wY) − wY) ≤ 0 for every adaptation function Y, every
//!   estimate in [μ_L, μ_U] (at a bound or inside) and every true μ in the bounds;
//! - (7.13): the estimates stay in their bounds — in the loop, in continuous
//!   and in sampled mode (the rate law stops at a bound, `project_state` removes
//!   the overshoot of a finite step), with bounds tight enough that the
//!   adaptation does reach them.
#![allow(clippy::needless_range_loop)]

mod common;

use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::projection::Bounds;
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
use cohydra_core::Plant;
use num_dual::Dual64;
use proptest::prelude::*;

/// Bounds, estimates (a third of them exactly at a bound), true values inside, w and Y.
fn projection_case() -> impl Strategy<Value = (Bounds, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)> {
    (1usize..12).prop_flat_map(|n| {
        (
            prop::collection::vec((-1e3f64..1e3, 1e-6f64..1e3), n),
            prop::collection::vec((0u8..3, 0.0f64..=1.0), n),
            prop::collection::vec(0.0f64..=1.0, n),
            prop::collection::vec((-12.0f64..9.0).prop_map(|e| 10f64.powf(e)), n),
            prop::collection::vec(prop_oneof![Just(0.0), -1e6f64..1e6, (-1e-9f64..1e-9)], n),
        )
            .prop_map(|(lw, est, tru, w, y)| {
                let lo: Vec<f64> = lw.iter().map(|(l, _)| *l).collect();
                let hi: Vec<f64> = lw.iter().map(|(l, w)| l + w).collect();
                let mu_hat = (0..lo.len())
                    .map(|k| match est[k].0 {
                        0 => lo[k],
                        1 => hi[k],
                        _ => (lo[k] + est[k].1 * (hi[k] - lo[k])).clamp(lo[k], hi[k]),
                    })
                    .collect();
                let mu = (0..lo.len()).map(|k| (lo[k] + tru[k] * (hi[k] - lo[k])).clamp(lo[k], hi[k])).collect();
                (Bounds { lo, hi }, mu_hat, mu, w, y)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// (7.14) element by element (hence for the sum), and Proj differs from wY only at a
    /// bound in the outward direction, where it is zero.
    #[test]
    fn proj_satisfies_7_14((b, mu_hat, mu, w, y) in projection_case()) {
        let mut sum = 0.0;
        for k in 0..mu.len() {
            let rate = w[k] * y[k];
            let p = b.proj(k, mu_hat[k], rate);
            let term = (mu_hat[k] - mu[k]) * (p - rate);
            prop_assert!(term <= 0.0, "element {k}: μ̂ {} μ {} wY {} Proj {}", mu_hat[k], mu[k], rate, p);
            sum += term;
            let outward = (mu_hat[k] >= b.hi[k] && rate > 0.0) || (mu_hat[k] <= b.lo[k] && rate < 0.0);
            if outward {
                prop_assert_eq!(p, 0.0);
            } else {
                prop_assert_eq!(p, rate);
            }
            // the generic (dual-number) path is the same law
            let pd = b.proj(k, Dual64::new(mu_hat[k], 1.0), Dual64::new(rate, 0.5));
            prop_assert_eq!(pd.re, p);
        }
        prop_assert!(sum <= 0.0);
    }

    /// (7.13) for a discretized adaptation: Euler steps of Proj(wY) with random Y from inside
    /// the bounds, followed by `clamp`, never leave [μ_L, μ_U]; without `clamp` a step may
    /// overshoot, by at most one step.
    #[test]
    fn euler_with_projection_and_clamp_stays_in_bounds(
        lo in -10.0f64..10.0, width in 1e-3f64..10.0, start in 0.0f64..=1.0,
        ys in prop::collection::vec(-1e3f64..1e3, 1..200), h in 1e-4f64..1e-1,
    ) {
        let b = Bounds { lo: vec![lo], hi: vec![lo + width] };
        let mut x = [(lo + start * width).clamp(lo, lo + width)];
        for y in ys {
            let rate = b.proj(0, x[0], y);
            let next = x[0] + h * rate;
            prop_assert!(next >= lo - h * y.abs() && next <= lo + width + h * y.abs());
            x[0] = next;
            b.clamp(&mut x);
            prop_assert!(x[0] >= lo && x[0] <= lo + width);
        }
    }
}

/// The product in (7.14) is strictly negative when a bound stops an outward rate with the
/// true value strictly inside (so the inequality is not vacuous), and the projection does
/// not stop an inward rate.
#[test]
fn proj_strict_cases() {
    let b = Bounds { lo: vec![1.0], hi: vec![2.0] };
    let mu = 1.5;
    assert_eq!(b.proj(0, 2.0, 3.0), 0.0);
    assert!((2.0 - mu) * (b.proj(0, 2.0, 3.0) - 3.0) < 0.0);
    assert_eq!(b.proj(0, 1.0, -3.0), 0.0);
    assert!((1.0 - mu) * (b.proj(0, 1.0, -3.0) + 3.0) < 0.0);
    assert_eq!(b.proj(0, 2.0, -3.0), -3.0);
    assert_eq!(b.proj(0, 1.0, 3.0), 3.0);
    assert_eq!(b.proj(0, 1.5, 3.0), 3.0);
    // a state pushed beyond a bound (a finite step) is held there by an outward rate
    assert_eq!(b.proj(0, 2.1, 1.0), 0.0);
    assert_eq!(b.proj(0, 0.9, -1.0), 0.0);
    let mut x = [2.1];
    b.clamp(&mut x);
    assert_eq!(x[0], 2.0);
    // construction checks the initial estimate and the order of the bounds
    assert!(Bounds::new("t", &[1.0], &[], &[], 0.9, 1.1, &[1.2]).is_err());
    assert!(Bounds::new("t", &[1.0], &[2.0], &[1.0], 0.9, 1.1, &[1.5]).is_err());
    let ok = Bounds::new("t", &[1.0, -2.0], &[], &[], 0.9, 1.1, &[1.0, -2.0]);
    assert!(ok.is_err(), "scales of a negative nominal give lo > hi: refused, not silently swapped");
}

/// The R13-like run: DSC with the Ch. 7 gains on the ptp of R5/R10, LuGre 2200/1500
/// plant, force feedback K_int 3, with every estimate bounded to [0.9, 1.1] × its
/// nominal value and started inside (θ̂ robots 1.05×, object 0.95×, friction 1.05×,
/// φ̂ 0.95×).
fn tight_run(mode: Mode, bounds: (f64, f64)) -> (Dsc, cohydra_core::sim::Trajectory) {
    let cfg = common::chapter6_config();
    let plant = Plant::new(&cfg).unwrap();
    let mut dc = DscConfig::chapter7(common::ptp_reference());
    dc.bound_lower_scale = bounds.0;
    dc.bound_upper_scale = bounds.1;
    dc.theta_hat0_scale_robot = 1.05;
    dc.theta_hat0_scale_object = 0.95;
    dc.friction_hat0_scale = 1.05;
    dc.phi_hat0_scale = 0.95;
    let ctrl = Dsc::new(&cfg, dc).unwrap();
    let pose = nalgebra::Vector3::new(1.15, -0.55, 0.0);
    let x0 = plant.static_state(&pose, &nalgebra::Vector3::zeros(), false).unwrap();
    let opts = match mode {
        Mode::Continuous => common::continuous(1.0, 1e-6, 1e-8, 1),
        Mode::Sampled => SimOptions { duration: 1.0, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() },
    };
    let tr = simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap();
    assert!(tr.stopped.is_none(), "{:?}", tr.stopped);
    (ctrl, tr)
}

/// Every recorded estimate lies in its bounds; count the estimates that touched a bound.
fn check_bounds(ctrl: &Dsc, tr: &cohydra_core::sim::Trajectory) -> (usize, usize) {
    let nb = ctrl.bounds.lo.len();
    let nx = tr.n_xc;
    let mut touched = vec![false; nb];
    for k in 0..tr.len() {
        let xc = common::row(&tr.xc, k, nx);
        for j in 0..nb {
            let (lo, hi) = (ctrl.bounds.lo[j], ctrl.bounds.hi[j]);
            assert!(xc[j] >= lo && xc[j] <= hi, "sample {k} (t = {}): {} = {} outside [{lo}, {hi}]", tr.t[k], tr.xc_names[j], xc[j]);
            if xc[j] == lo || xc[j] == hi {
                touched[j] = true;
            }
        }
    }
    (touched.iter().filter(|t| **t).count(), nb)
}

/// (7.13) in the loop, both modes, with bounds the adaptation reaches.
#[test]
fn dsc_estimates_stay_in_tight_bounds() {
    for mode in [Mode::Continuous, Mode::Sampled] {
        let (ctrl, tr) = tight_run(mode, (0.9, 1.1));
        let (touched, nb) = check_bounds(&ctrl, &tr);
        eprintln!("{mode:?}: {touched} of {nb} estimates reached a bound; {} samples", tr.len());
        assert!(touched > 0, "no estimate reached its bound: the test could not fail");
        // and the run still tracks (the projection does not break the loop)
        let ns = tr.n_states;
        let e: f64 = (0..tr.len()).map(|k| (tr.state[k * ns + 1] - tr.x_d[k * 3 + 1]).abs()).fold(0.0, f64::max);
        assert!(e < 0.01, "{mode:?}: tracking error {e} m");
    }
}

/// Without the tight bounds (the [0.1, 10] of R13) the same run takes some estimate
/// outside [0.9, 1.1] × nominal: it is the projection that keeps them in.
#[test]
fn without_tight_bounds_the_estimates_leave_the_interval() {
    let (ctrl, tr) = tight_run(Mode::Continuous, (0.1, 10.0));
    let nb = ctrl.bounds.lo.len();
    let nx = tr.n_xc;
    // nominal = bound / 0.1 (lower bound is 0.1 × nominal)
    let mut left = 0;
    for j in 0..nb {
        let nominal = ctrl.bounds.lo[j] / 0.1;
        let (a, b) = if nominal > 0.0 { (0.9 * nominal, 1.1 * nominal) } else { (1.1 * nominal, 0.9 * nominal) };
        if (0..tr.len()).any(|k| {
            let v = common::row(&tr.xc, k, nx)[j];
            v < a || v > b
        }) {
            left += 1;
        }
    }
    eprintln!("{left} of {nb} estimates leave [0.9, 1.1] × nominal without the tight bounds");
    assert!(left > 0);
}
