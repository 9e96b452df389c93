//! Shared helpers of the reference tests: the SPEC §6 cases, finite-difference
//! checks of the derivatives, and the ptp phase boundaries.

use nalgebra::Vector3;

use crate::control::reference::trajectory::Kind;
use crate::control::reference::{RefSample, Reference, ReferenceConfig, REST_POSE};
use crate::error::Error;

pub(super) fn spec_ptp() -> ReferenceConfig {
    ReferenceConfig::Ptp { start: REST_POSE, delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 }
}

pub(super) fn spec_sine() -> ReferenceConfig {
    ReferenceConfig::Sine {
        center: [1.15, -0.40, 0.0],
        axis: [0.0, 1.0, 0.0],
        amplitudes: vec![0.1, 0.02],
        frequencies: vec![0.2, 1.0],
        periods: vec![2.0, 5.0],
    }
}

pub(super) fn field_of(e: Error) -> String {
    match e {
        Error::Config { field, .. } => field,
        other => panic!("expected a config error, got {other:?}"),
    }
}

/// 5-point central difference of `f` at `t` with step `h`.
pub(super) fn d5(f: &dyn Fn(f64) -> Vector3<f64>, t: f64, h: f64) -> Vector3<f64> {
    (f(t - 2.0 * h) - f(t - h) * 8.0 + f(t + h) * 8.0 - f(t + 2.0 * h)) / (12.0 * h)
}

/// Check v, a, j against finite differences of x, v, a at `times`;
/// tolerances are relative to the largest magnitude of each derivative seen,
/// plus the round-off of the stencil (≈ 10 ε |f| / h).
pub(super) fn check_derivatives(r: &Reference, times: &[f64]) {
    let h = 1e-4;
    let scale = |g: &dyn Fn(&RefSample) -> Vector3<f64>| {
        times.iter().map(|&t| g(&r.eval(t)).norm()).fold(0.0, f64::max).max(1e-12)
    };
    let (sx, sv, sa, sj) = (scale(&|s| s.x), scale(&|s| s.v), scale(&|s| s.a), scale(&|s| s.j));
    let round = |f: f64| 10.0 * f64::EPSILON * f / h;
    for &t in times {
        let s = r.eval(t);
        let fv = d5(&|t| r.eval(t).x, t, h);
        let fa = d5(&|t| r.eval(t).v, t, h);
        let fj = d5(&|t| r.eval(t).a, t, h);
        assert!((fv - s.v).norm() <= 1e-7 * sv + round(sx), "t = {t}: dx/dt {fv:?} vs v {:?}", s.v);
        assert!((fa - s.a).norm() <= 1e-7 * sa + round(sv), "t = {t}: dv/dt {fa:?} vs a {:?}", s.a);
        assert!((fj - s.j).norm() <= 1e-6 * sj + round(sa), "t = {t}: da/dt {fj:?} vs j {:?}", s.j);
    }
}

/// Phase boundaries of a ptp reference (start, end of ramp up, end of cruise, end).
pub(super) fn ptp_boundaries(r: &Reference) -> Vec<f64> {
    match &r.kind {
        Kind::Ptp(p) => vec![p.t0, p.t0 + p.t_a, p.t0 + p.t_a + p.t_c, p.t0 + p.duration()],
        _ => panic!("not a ptp"),
    }
}

/// Largest |v| and |a| sampled every `dt` over [0, t_end].
pub(super) fn peaks(r: &Reference, t_end: f64, dt: f64) -> (f64, f64) {
    let n = (t_end / dt).ceil() as usize;
    (0..=n).map(|i| r.eval(i as f64 * dt)).fold((0.0, 0.0), |(v, a), s| (f64::max(v, s.v.norm()), f64::max(a, s.a.norm())))
}
