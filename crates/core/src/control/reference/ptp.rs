//! The C³ point-to-point motion (`type = "ptp"`) and its timing.
//!
//! Let L = |delta|, e = delta / L, and let S(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷
//! be the 7th-order smoothstep (S(0) = 0, S(1) = 1, S′, S″, S‴ zero at both
//! ends, S(u) + S(1 − u) = 1). Its derivatives are S′(u) = 140u³(1 − u)³
//! (largest at u = ½: 35/16) and S″(u) = 420u²(1 − u)²(1 − 2u), and its
//! integral is I(u) = ∫₀ᵘ S = 7u⁵ − 14u⁶ + 10u⁷ − (5/2)u⁸, I(1) = ½.
//! With τ = t − t0 and the ramp time T_a, the speed along the path is
//! - ramp up, 0 ≤ τ < T_a: ṡ = v_c S(τ/T_a), so s = v_c T_a I(τ/T_a),
//!   s̈ = v_c S′/T_a, s⃛ = v_c S″/T_a²; it covers v_c T_a / 2;
//! - cruise, T_a ≤ τ < T_a + T_c: ṡ = v_c, covering v_c T_c;
//! - ramp down, the mirror image: s(t) = L − s_up(T − τ) with T = 2T_a + T_c.
//!
//! The peak acceleration is v_c (35/16) / T_a, so T_a = 35 v_c / (16 a_max)
//! makes it exactly a_max, and the distance is v_c T_a + v_c T_c = L.
//! With v_c = v_max this needs L ≥ 35 v_max² / (16 a_max) (so that T_c ≥ 0).
//! For a shorter path there is no cruise (T_c = 0) and v_c is lowered until
//! the two ramps alone cover L: v_c T_a = 35 v_c² / (16 a_max) = L, i.e.
//! v_c = √(16 a_max L / 35) < v_max; the peak acceleration is still exactly
//! a_max (and this is the fastest motion of this shape within both limits).
//! Both cases are v_c = min(v_max, √(16 a_max L / 35)), T_c = L / v_c − T_a.
//! X^d = start + delta·(s / L), so the end pose start + delta is reached exactly.

use nalgebra::Vector3;

use crate::control::reference::sample::RefSample;
use crate::control::reference::validate::{check_in, check_vec3, err, ACCELERATION, SPEED, TIME};
use crate::error::Result;

/// Largest value of S′ for the 7th-order smoothstep S: S′(1/2) = 140/64 = 35/16.
pub(super) const SMOOTHSTEP_PEAK_SLOPE: f64 = 35.0 / 16.0;

/// Precomputed point-to-point motion.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Ptp {
    pub(super) start: Vector3<f64>,
    pub(super) delta: Vector3<f64>,
    /// Path length |delta|.
    pub(super) len: f64,
    pub(super) t0: f64,
    /// Cruise speed (= v_max when the path is long enough).
    pub(super) v_c: f64,
    /// Duration of each ramp.
    pub(super) t_a: f64,
    /// Duration of the cruise (0 when v_max is not reached).
    pub(super) t_c: f64,
}

/// Up-ramp of the point-to-point profile at time τ into the ramp:
/// (s, ṡ, s̈, s⃛) along the path.
#[inline]
pub(super) fn ramp_up(v_c: f64, t_a: f64, tau: f64) -> [f64; 4] {
    let u = tau / t_a;
    let w = 1.0 - u;
    let u2 = u * u;
    let u3 = u2 * u;
    let u4 = u2 * u2;
    let u5 = u4 * u;
    // I(u) = 7u⁵ − 14u⁶ + 10u⁷ − 5/2 u⁸, S = I′, S′ = 140u³(1−u)³, S″ = 420u²(1−u)²(1−2u)
    let i = u5 * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)));
    let s = u4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
    let ds = 140.0 * u3 * w * w * w;
    let dds = 420.0 * u2 * w * w * (1.0 - 2.0 * u);
    [v_c * t_a * i, v_c * s, v_c * ds / t_a, v_c * dds / (t_a * t_a)]
}

impl Ptp {
    /// Validate the `ptp` fields and precompute the timing.
    pub(super) fn from_config(start: &[f64; 3], delta: &[f64; 3], v_max: f64, a_max: f64, t0: f64) -> Result<Self> {
        let start = check_vec3("start", start)?;
        let delta = check_vec3("delta", delta)?;
        let v_max = check_in("v_max", v_max, SPEED)?;
        let a_max = check_in("a_max", a_max, ACCELERATION)?;
        let t0 = check_in("t0", t0, TIME)?;
        Self::new(start, delta, v_max, a_max, t0)
    }

    fn new(start: Vector3<f64>, delta: Vector3<f64>, v_max: f64, a_max: f64, t0: f64) -> Result<Self> {
        let len = delta.norm();
        if len == 0.0 {
            return Err(err("delta", "must be non-zero"));
        }
        // See the module doc: the two ramps at v_max cover
        // 35 v_max² / (16 a_max); if that is not shorter than L there is no
        // cruise (T_c = 0 exactly) and v_c = √(16 a_max L / 35).
        let (v_c, t_c) = if SMOOTHSTEP_PEAK_SLOPE * v_max * v_max / a_max < len {
            (v_max, len / v_max - SMOOTHSTEP_PEAK_SLOPE * v_max / a_max)
        } else {
            ((a_max * len / SMOOTHSTEP_PEAK_SLOPE).sqrt(), 0.0)
        };
        let t_a = SMOOTHSTEP_PEAK_SLOPE * v_c / a_max;
        if !(t0 + 2.0 * t_a + t_c).is_finite() || t_a <= 0.0 {
            return Err(err("v_max", format!("gives a motion time that is not finite (v_max {v_max}, a_max {a_max}, |delta| {len})")));
        }
        Ok(Ptp { start, delta, len, t0, v_c, t_a, t_c })
    }

    /// Duration of the motion 2T_a + T_c (s).
    pub(super) fn duration(&self) -> f64 {
        2.0 * self.t_a + self.t_c
    }

    /// The sample at time `t`: the start pose before t0, the end pose after the motion.
    pub(super) fn eval(&self, t: f64) -> RefSample {
        let tau = t - self.t0;
        let total = self.duration();
        if tau <= 0.0 {
            return RefSample::hold(self.start);
        }
        if tau >= total || tau.is_nan() {
            return RefSample::hold(self.start + self.delta);
        }
        let [s, ds, dds, ddds] = if tau < self.t_a {
            ramp_up(self.v_c, self.t_a, tau)
        } else if tau < self.t_a + self.t_c {
            [self.v_c * (0.5 * self.t_a + (tau - self.t_a)), self.v_c, 0.0, 0.0]
        } else {
            let [s, ds, dds, ddds] = ramp_up(self.v_c, self.t_a, total - tau);
            [self.len - s, ds, -dds, ddds]
        };
        let e = self.delta / self.len;
        RefSample { x: self.start + self.delta * (s / self.len), v: e * ds, a: e * dds, j: e * ddds }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::test_util::{check_derivatives, peaks, ptp_boundaries, spec_ptp};
    use crate::control::reference::trajectory::Kind;
    use crate::control::reference::{Reference, ReferenceConfig, REST_POSE};

    #[test]
    fn smoothstep_integral_and_derivatives() {
        // ramp_up with v_c = T_a = 1 gives (I, S, S′, S″); check against the polynomial S and by differences
        let s = |u: f64| 35.0 * u.powi(4) - 84.0 * u.powi(5) + 70.0 * u.powi(6) - 20.0 * u.powi(7);
        assert_eq!(ramp_up(1.0, 1.0, 1.0), [0.5, 1.0, 0.0, 0.0]);
        assert_eq!(ramp_up(1.0, 1.0, 0.0), [0.0, 0.0, 0.0, 0.0]);
        let peak = ramp_up(1.0, 1.0, 0.5)[2];
        assert!((peak - SMOOTHSTEP_PEAK_SLOPE).abs() < 1e-15);
        for i in 1..20 {
            let u = i as f64 / 20.0;
            let [ii, ss, ds, dds] = ramp_up(1.0, 1.0, u);
            assert!((ss - s(u)).abs() < 1e-14);
            let h = 1e-4;
            let fd = |f: &dyn Fn(f64) -> f64| (f(u - 2.0 * h) - 8.0 * f(u - h) + 8.0 * f(u + h) - f(u + 2.0 * h)) / (12.0 * h);
            assert!((fd(&|u| ramp_up(1.0, 1.0, u)[0]) - ss).abs() < 1e-10, "I' != S at {u} ({ii})");
            assert!((fd(&s) - ds).abs() < 1e-9);
            assert!((fd(&|u| ramp_up(1.0, 1.0, u)[2]) - dds).abs() < 1e-8);
        }
    }

    #[test]
    fn ptp_derivatives_match_finite_differences() {
        for cfg in [
            spec_ptp(),
            // short path (never reaches v_max), oblique in (x, y, ψ), delayed start
            ReferenceConfig::Ptp { start: [1.0, -0.5, 0.1], delta: [0.03, -0.04, 0.02], v_max: 0.15, a_max: 0.6, t0: 0.5 },
        ] {
            let r = Reference::new(&cfg).unwrap();
            let mut times: Vec<f64> = (0..400).map(|i| -0.1 + i as f64 * (r.duration_hint() + 0.5) / 400.0).collect();
            for tb in ptp_boundaries(&r) {
                // right on and next to the phase boundaries (the stencil straddles them: the profile is C³)
                times.extend([tb - 3e-4, tb - 1e-5, tb, tb + 1e-5, tb + 3e-4]);
            }
            check_derivatives(&r, &times);
        }
    }

    #[test]
    fn ptp_spec_case_travel_and_peaks() {
        let r = Reference::new(&spec_ptp()).unwrap();
        let start = Vector3::from(REST_POSE);
        let end = start + Vector3::new(0.0, 0.3, 0.0);
        let t_end = r.duration_hint();
        // T_a = 35·0.15/(16·0.6) = 0.546875 s, cruise 0.3/0.15 − T_a = 1.453125 s
        assert!((t_end - 2.546875).abs() < 1e-12, "T = {t_end}");
        assert_eq!(r.start(), start);
        assert_eq!(r.eval(t_end).x, end);
        assert_eq!(r.eval(t_end + 5.0), RefSample::hold(end));
        assert_eq!(r.eval(-1.0), RefSample::hold(start));
        assert!((r.eval(t_end - 1e-9).x - end).norm() < 1e-15);
        // symmetric profile: half-way at half-time
        assert!((r.eval(t_end / 2.0).x - (start + end) / 2.0).norm() < 1e-14);
        let (v_peak, a_peak) = peaks(&r, t_end, 1e-4);
        assert!((v_peak / 0.15 - 1.0).abs() < 1e-3 && v_peak <= 0.15 * (1.0 + 1e-12), "peak speed {v_peak}");
        assert!((a_peak / 0.6 - 1.0).abs() < 1e-3 && a_peak <= 0.6 * (1.0 + 1e-12), "peak acceleration {a_peak}");
        // motion is along +y only
        for i in 0..100 {
            let s = r.eval(i as f64 * t_end / 100.0);
            assert!(s.v.x == 0.0 && s.v.z == 0.0 && s.v.y >= 0.0);
        }
    }

    #[test]
    fn ptp_is_c3_at_phase_boundaries() {
        for cfg in [
            spec_ptp(),
            ReferenceConfig::Ptp { start: [0.0; 3], delta: [0.05, 0.0, 0.0], v_max: 0.15, a_max: 0.6, t0: 1.0 },
        ] {
            let r = Reference::new(&cfg).unwrap();
            for tb in ptp_boundaries(&r) {
                let eps = 1e-12 * tb.abs().max(1.0);
                let (lo, hi) = (r.eval(tb - eps), r.eval(tb + eps));
                assert!((lo.x - hi.x).norm() < 1e-12, "x jumps at {tb}");
                assert!((lo.v - hi.v).norm() < 1e-10, "v jumps at {tb}");
                assert!((lo.a - hi.a).norm() < 1e-9, "a jumps at {tb}");
                assert!((lo.j - hi.j).norm() < 1e-9, "j jumps at {tb}: {:?} vs {:?}", lo.j, hi.j);
            }
        }
    }

    #[test]
    fn ptp_short_distance_never_reaches_v_max() {
        // 35 v_max² / (16 a_max) = 0.0820 m > 0.05 m: no cruise
        let cfg = ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.05, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 };
        let r = Reference::new(&cfg).unwrap();
        let end = Vector3::new(1.15, -0.50, 0.0);
        let t_end = r.duration_hint();
        assert_eq!(r.eval(t_end).x, end);
        assert_eq!(r.eval(t_end + 1.0).x, end);
        let Kind::Ptp(p) = &r.kind else { unreachable!() };
        assert_eq!(p.t_c, 0.0);
        let v_c = (16.0 * 0.6 * 0.05 / 35.0_f64).sqrt();
        assert!((p.v_c - v_c).abs() < 1e-15);
        let (v_peak, a_peak) = peaks(&r, t_end, 1e-5);
        assert!(v_peak < 0.15 && (v_peak / v_c - 1.0).abs() < 1e-6, "peak speed {v_peak}");
        assert!(a_peak <= 0.6 * (1.0 + 1e-12) && a_peak > 0.6 * (1.0 - 1e-3), "peak acceleration {a_peak}");
        // distance also by integrating the speed (trapezoidal rule)
        let n = 20000;
        let dt = t_end / n as f64;
        let dist: f64 = (0..n).map(|i| 0.5 * (r.eval(i as f64 * dt).v.y + r.eval((i + 1) as f64 * dt).v.y) * dt).sum();
        assert!((dist - 0.05).abs() < 1e-9, "integrated distance {dist}");
    }

    #[test]
    fn ptp_with_rotation_travels_delta() {
        let cfg = ReferenceConfig::Ptp { start: [1.0, -0.5, 0.1], delta: [0.2, 0.1, -0.3], v_max: 0.2, a_max: 0.5, t0: 0.25 };
        let r = Reference::new(&cfg).unwrap();
        let (start, delta) = (Vector3::new(1.0, -0.5, 0.1), Vector3::new(0.2, 0.1, -0.3));
        assert_eq!(r.start(), start);
        assert_eq!(r.eval(0.2), RefSample::hold(start));
        assert_eq!(r.eval(r.duration_hint()).x, start + delta);
        // on the segment: X − start parallel to delta
        let s = r.eval(1.0);
        assert!((s.x - start).cross(&delta).norm() < 1e-15);
        assert!(s.v.cross(&delta).norm() < 1e-15);
        let seg = r.segments();
        assert_eq!(seg.len(), 3);
        assert_eq!(seg[0], (0.0, 0.25, "rest".to_string()));
        assert_eq!((seg[1].0, seg[1].1, seg[1].2.as_str()), (0.25, r.duration_hint(), "motion"));
        assert_eq!((seg[2].0, seg[2].1, seg[2].2.as_str()), (r.duration_hint(), f64::INFINITY, "hold"));
    }
}
