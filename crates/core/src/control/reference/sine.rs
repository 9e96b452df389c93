//! The periodic references: the sequence of sine segments (`type = "sine"`)
//! and the rig's back-and-forth travel (`type = "travel"`).

use nalgebra::Vector3;

use crate::control::reference::sample::RefSample;
use crate::control::reference::validate::{check_axis, check_in, check_vec3, check_whole_periods, err, FREQUENCY, LENGTH};
use crate::error::Result;

/// Precomputed sine segment.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SineSegment {
    /// Start time t_k (s).
    pub(super) t_start: f64,
    /// End time t_k + periods_k / f_k (s).
    pub(super) t_end: f64,
    /// Amplitude (m).
    amp: f64,
    /// Frequency (Hz), for labels.
    pub(super) freq: f64,
    /// Angular frequency 2π f (rad/s).
    omega: f64,
}

/// Sinusoidal segments about a centre along an axis (see `ReferenceConfig::Sine`).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Sine {
    center: Vector3<f64>,
    axis: Vector3<f64>,
    /// The segments, in time order (at least one).
    pub(super) segs: Vec<SineSegment>,
}

impl Sine {
    /// Validate the `sine` fields and precompute the segment times.
    pub(super) fn from_config(center: &[f64; 3], axis: &[f64; 3], amplitudes: &[f64], frequencies: &[f64], periods: &[f64]) -> Result<Self> {
        let center = check_vec3("center", center)?;
        let axis = check_axis("axis", axis)?;
        if amplitudes.is_empty() {
            return Err(err("amplitudes", "must not be empty"));
        }
        if frequencies.len() != amplitudes.len() {
            return Err(err("frequencies", format!("has {} entries, `amplitudes` has {}", frequencies.len(), amplitudes.len())));
        }
        if periods.len() != amplitudes.len() {
            return Err(err("periods", format!("has {} entries, `amplitudes` has {}", periods.len(), amplitudes.len())));
        }
        let mut segs = Vec::with_capacity(amplitudes.len());
        let mut t = 0.0;
        for k in 0..amplitudes.len() {
            let amp = check_in(&format!("amplitudes[{k}]"), amplitudes[k], LENGTH)?;
            let freq = check_in(&format!("frequencies[{k}]"), frequencies[k], FREQUENCY)?;
            let per = check_whole_periods(&format!("periods[{k}]"), periods[k])?;
            let t_end = t + per / freq;
            if !t_end.is_finite() {
                return Err(err(&format!("periods[{k}]"), "gives a segment end time that is not finite"));
            }
            segs.push(SineSegment { t_start: t, t_end, amp, freq, omega: 2.0 * std::f64::consts::PI * freq });
            t = t_end;
        }
        Ok(Sine { center, axis, segs })
    }

    /// End of the last segment (s).
    pub(super) fn t_end(&self) -> f64 {
        self.segs[self.segs.len() - 1].t_end
    }

    /// The sample at time `t`; the centre is held outside the segments.
    pub(super) fn eval(&self, t: f64) -> RefSample {
        let (center, axis) = (&self.center, &self.axis);
        // segment k covers [t_start, t_end); NaN or out-of-range times hold the centre
        let k = self.segs.partition_point(|s| s.t_end <= t);
        match self.segs.get(k) {
            Some(s) if t >= s.t_start => {
                let (sin, cos) = (s.omega * (t - s.t_start)).sin_cos();
                let w = s.omega;
                let a = s.amp;
                RefSample {
                    x: center + axis * (a * sin),
                    v: axis * (a * w * cos),
                    a: axis * (-a * w * w * sin),
                    j: axis * (-a * w * w * w * cos),
                }
            }
            _ => RefSample::hold(*center),
        }
    }
}

/// Back-and-forth travel from rest (see `ReferenceConfig::Travel`).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Travel {
    start: Vector3<f64>,
    axis: Vector3<f64>,
    /// Half the travel (m).
    half: f64,
    /// 2π f (rad/s).
    omega: f64,
    /// Frequency (Hz), for labels.
    pub(super) freq: f64,
    /// End of the motion periods / f (s).
    pub(super) t_end: f64,
}

impl Travel {
    /// Validate the `travel` fields.
    pub(super) fn from_config(start: &[f64; 3], axis: &[f64; 3], travel: f64, frequency: f64, periods: f64) -> Result<Self> {
        let start = check_vec3("start", start)?;
        let axis = check_axis("axis", axis)?;
        let travel = check_in("travel", travel, LENGTH)?;
        let freq = check_in("frequency", frequency, FREQUENCY)?;
        let per = check_whole_periods("periods", periods)?;
        Ok(Travel { start, axis, half: 0.5 * travel, omega: 2.0 * std::f64::consts::PI * freq, freq, t_end: per / freq })
    }

    /// The sample at time `t`; the start pose is held outside [0, t_end].
    pub(super) fn eval(&self, t: f64) -> RefSample {
        if !(t >= 0.0 && t <= self.t_end) {
            return RefSample::hold(self.start);
        }
        let (start, axis) = (&self.start, &self.axis);
        let (sin, cos) = (self.omega * t).sin_cos();
        let (h, w) = (self.half, self.omega);
        RefSample {
            x: start + axis * (h * (1.0 - cos)),
            v: axis * (h * w * sin),
            a: axis * (h * w * w * cos),
            j: axis * (-h * w * w * w * sin),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::test_util::{check_derivatives, field_of, spec_sine};
    use crate::control::reference::{Reference, ReferenceConfig};
    use std::f64::consts::PI;

    #[test]
    fn sine_spec_case() {
        let r = Reference::new(&spec_sine()).unwrap();
        let center = Vector3::new(1.15, -0.40, 0.0);
        let v_join = 0.04 * PI;
        assert_eq!(r.start(), center);
        assert_eq!(r.duration_hint(), 15.0);
        let s0 = r.eval(0.0);
        assert!((s0.v - Vector3::new(0.0, v_join, 0.0)).norm() < 1e-15, "v(0) = {:?}", s0.v);
        assert_eq!(r.eval(-0.5), RefSample::hold(center));
        // amplitude 0.1 m at t = 1.25 s (quarter period of 0.2 Hz)
        assert!((r.eval(1.25).x.y - (-0.30)).abs() < 1e-14);
        // the join at 10 s: positions at the centre, velocities 0.04π, accelerations 0 on both sides
        let t1 = 10.0;
        let (lo, hi) = (r.eval(t1 - 1e-12), r.eval(t1));
        assert!((lo.x - hi.x).norm() < 1e-12 && (hi.x - center).norm() < 1e-15);
        assert!((lo.v.y - v_join).abs() < 1e-12 && (hi.v.y - v_join).abs() < 1e-15);
        assert!(lo.a.norm() < 1e-9 && hi.a.norm() < 1e-15);
        // the jerk jumps there (from −A0 ω0³ to −A1 ω1³), as documented
        assert!((lo.j.y - hi.j.y).abs() > 1.0);
        // 1 Hz segment: amplitude 0.02 m at 10.25 s
        assert!((r.eval(10.25).x.y - (-0.38)).abs() < 1e-13);
        // end at 15 s: continuous into the held centre
        let before = r.eval(15.0 - 1e-12);
        assert!((before.x - center).norm() < 1e-12 && before.a.norm() < 1e-9);
        for t in [15.0, 15.5, 100.0] {
            assert_eq!(r.eval(t), RefSample::hold(center));
        }
    }

    #[test]
    fn sine_derivatives_match_finite_differences() {
        let r = Reference::new(&spec_sine()).unwrap();
        let h = 1e-4;
        // away from the jerk jumps at 0, 10 and 15 s by more than the stencil half-width 2h
        let mut times: Vec<f64> = (1..300).map(|i| i as f64 * 0.05 + 0.0123).filter(|t| (t - 10.0f64).abs() > 3.0 * h).collect();
        times.extend([3.0 * h, 10.0 - 3.0 * h, 10.0 + 3.0 * h, 15.0 - 3.0 * h, 15.0 + 3.0 * h, 20.0]);
        check_derivatives(&r, &times);
    }

    #[test]
    fn sine_axis_is_normalized() {
        let ReferenceConfig::Sine { center, amplitudes, frequencies, periods, .. } = spec_sine() else { unreachable!() };
        let scaled = ReferenceConfig::Sine { center, axis: [0.0, 2.5, 0.0], amplitudes, frequencies, periods };
        let (a, b) = (Reference::new(&spec_sine()).unwrap(), Reference::new(&scaled).unwrap());
        for t in [0.3, 4.0, 11.1] {
            assert_eq!(a.eval(t), b.eval(t));
        }
        let oblique = ReferenceConfig::Sine {
            center: [0.0; 3],
            axis: [3.0, 4.0, 0.0],
            amplitudes: vec![0.1],
            frequencies: vec![0.25],
            periods: vec![1.0],
        };
        let s = Reference::new(&oblique).unwrap().eval(1.0); // quarter period: full amplitude
        assert!((s.x - Vector3::new(0.06, 0.08, 0.0)).norm() < 1e-15);
    }

    /// The rig's travel reference: starts and ends at rest at `start`, peaks
    /// at start + travel, and its derivatives are those of its position
    /// (central differences, independent of the analytic forms).
    #[test]
    fn travel_starts_at_rest_and_derivatives_agree() {
        let cfg = ReferenceConfig::Travel { start: [0.2, 0.0, 0.0], axis: [2.0, 0.0, 0.0], travel: 0.12, frequency: 0.2, periods: 2.0 };
        let r = Reference::new(&cfg).unwrap();
        assert!((r.duration_hint() - 10.0).abs() < 1e-12);
        let s0 = r.eval(0.0);
        assert!((s0.x[0] - 0.2).abs() < 1e-15 && s0.v.norm() < 1e-15);
        assert!((r.eval(2.5).x[0] - 0.32).abs() < 1e-12);
        assert!((r.eval(10.0).x[0] - 0.2).abs() < 1e-12 && r.eval(10.0).v.norm() < 1e-12);
        assert_eq!(r.eval(12.0).x, Vector3::new(0.2, 0.0, 0.0));
        let h = 1e-5;
        for &t in &[0.3, 1.7, 4.2, 8.9] {
            let (p, m, c) = (r.eval(t + h), r.eval(t - h), r.eval(t));
            assert!(((p.x - m.x) / (2.0 * h) - c.v).norm() < 1e-8);
            assert!(((p.v - m.v) / (2.0 * h) - c.a).norm() < 1e-7);
            assert!(((p.a - m.a) / (2.0 * h) - c.j).norm() < 1e-6);
        }
        let bad = ReferenceConfig::Travel { start: [0.0; 3], axis: [1.0, 0.0, 0.0], travel: 0.1, frequency: 0.2, periods: 1.5 };
        assert_eq!(field_of(Reference::new(&bad).unwrap_err()), "reference.periods");
    }
}
