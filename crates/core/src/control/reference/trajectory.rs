//! A validated reference trajectory X^d(t): built from a [`ReferenceConfig`],
//! evaluated at any time without allocating.

use nalgebra::{RealField, Vector3};
use num_dual::Dual64;

use crate::control::reference::config::ReferenceConfig;
use crate::control::reference::ptp::Ptp;
use crate::control::reference::sample::RefSample;
use crate::control::reference::sine::{Sine, Travel};
use crate::control::reference::steps::Steps;
use crate::error::Result;
use crate::signal::Measurement;
use crate::c;

/// The precomputed form of each kind of reference.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Kind {
    /// `step` and `steps`.
    Steps(Steps),
    /// `ptp`.
    Ptp(Ptp),
    /// `sine`.
    Sine(Sine),
    /// `travel`.
    Travel(Travel),
}

/// A validated reference trajectory, built from a [`ReferenceConfig`]; the
/// point-to-point timing is derived in the `ptp` module.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    cfg: ReferenceConfig,
    pub(super) kind: Kind,
}

impl Reference {
    /// Validate `cfg` and precompute the timing. Errors name the offending
    /// field, e.g. `reference.v_max` or `reference.poses[2][1]`.
    pub fn new(cfg: &ReferenceConfig) -> Result<Self> {
        let kind = match cfg {
            ReferenceConfig::Step { pose } => Kind::Steps(Steps::single(pose)?),
            ReferenceConfig::Steps { times, poses } => Kind::Steps(Steps::from_config(times, poses)?),
            ReferenceConfig::Ptp { start, delta, v_max, a_max, t0 } => Kind::Ptp(Ptp::from_config(start, delta, *v_max, *a_max, *t0)?),
            ReferenceConfig::Sine { center, axis, amplitudes, frequencies, periods } => Kind::Sine(Sine::from_config(center, axis, amplitudes, frequencies, periods)?),
            ReferenceConfig::Travel { start, axis, travel, frequency, periods } => Kind::Travel(Travel::from_config(start, axis, *travel, *frequency, *periods)?),
        };
        Ok(Reference { cfg: cfg.clone(), kind })
    }

    /// The configuration this reference was built from.
    pub fn config(&self) -> &ReferenceConfig {
        &self.cfg
    }

    /// Pose and its first three time derivatives at time `t` (s); allocation-free.
    ///
    /// Before the start (t < 0, or t < t0 for `ptp`) the start pose is held
    /// with zero derivatives; after the end the end pose (`ptp`), the last
    /// pose (`steps`) or the centre (`sine`) is held with zero derivatives.
    /// Step references are right-continuous: at `times[k]` the value is `poses[k]`.
    pub fn eval(&self, t: f64) -> RefSample {
        match &self.kind {
            Kind::Steps(s) => s.eval(t),
            Kind::Ptp(p) => p.eval(t),
            Kind::Sine(s) => s.eval(t),
            Kind::Travel(r) => r.eval(t),
        }
    }

    /// What a controller follows at the measurement `m`: (X^d + δ, Ẋ^d, Ẍ^d, X^d‴) at `m.t` on the
    /// measurement's scalar, with δ = `m.x_d_offset` the host's shift of the reference (held between
    /// its updates, so it adds nothing to the derivatives). Every controller that tracks a reference
    /// reads it here, so a shift reaches them all alike.
    #[inline]
    pub fn desired<T: RealField + Copy>(&self, m: &Measurement<T>) -> [Vector3<T>; 4] {
        let s = self.eval(m.t);
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        [cv(&s.x) + m.x_d_offset, cv(&s.v), cv(&s.a), cv(&s.j)]
    }

    /// (X^d, Ẋ^d, Ẍ^d) at time `t` as dual numbers whose ε parts are their time
    /// derivatives (Ẋ^d, Ẍ^d, X^d‴), for exact differentiation along time.
    pub fn eval_dual(&self, t: f64) -> [Vector3<Dual64>; 3] {
        let s = self.eval(t);
        let d = |re: &Vector3<f64>, eps: &Vector3<f64>| Vector3::from_fn(|i, _| Dual64::new(re[i], eps[i]));
        [d(&s.x, &s.v), d(&s.v, &s.a), d(&s.a, &s.j)]
    }

    /// Natural end time (s): the last step time plus a hold (the last step
    /// interval, or [`crate::control::reference::DEFAULT_HOLD`] for a single
    /// pose), the end of the `ptp` motion, or the end of the last sine segment.
    pub fn duration_hint(&self) -> f64 {
        match &self.kind {
            Kind::Steps(s) => s.t_end(),
            Kind::Ptp(p) => p.t0 + p.duration(),
            Kind::Sine(s) => s.t_end(),
            Kind::Travel(r) => r.t_end,
        }
    }

    /// The reference's start point X^d(0) (m, m, rad).
    pub fn start(&self) -> Vector3<f64> {
        self.eval(0.0).x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::test_util::{field_of, spec_ptp, spec_sine};
    use crate::control::reference::{lift, r3_step_series, REST_POSE};

    #[test]
    fn eval_dual_carries_time_derivatives() {
        for (cfg, t) in [(spec_ptp(), 0.3), (spec_ptp(), 2.2), (spec_sine(), 12.1)] {
            let r = Reference::new(&cfg).unwrap();
            let s = r.eval(t);
            let [x, v, a] = r.eval_dual(t);
            for i in 0..3 {
                assert_eq!((x[i].re, x[i].eps), (s.x[i], s.v[i]));
                assert_eq!((v[i].re, v[i].eps), (s.v[i], s.a[i]));
                assert_eq!((a[i].re, a[i].eps), (s.a[i], s.j[i]));
            }
            assert!(v[1].eps != 0.0 && a[1].eps != 0.0);
        }
    }

    #[test]
    fn validation_errors_name_the_field() {
        let ptp = |start: [f64; 3], delta: [f64; 3], v_max: f64, a_max: f64, t0: f64| ReferenceConfig::Ptp { start, delta, v_max, a_max, t0 };
        let sine = |axis: [f64; 3], amplitudes: Vec<f64>, frequencies: Vec<f64>, periods: Vec<f64>| ReferenceConfig::Sine {
            center: [0.0; 3],
            axis,
            amplitudes,
            frequencies,
            periods,
        };
        let steps = |times: Vec<f64>, poses: Vec<[f64; 3]>| ReferenceConfig::Steps { times, poses };
        let y = [0.0, 1.0, 0.0];
        let cases: Vec<(ReferenceConfig, &str)> = vec![
            (ReferenceConfig::Step { pose: [0.0, f64::NAN, 0.0] }, "reference.pose[1]"),
            (ptp([0.0; 3], y, 0.0, 0.6, 0.0), "reference.v_max"),
            (ptp([0.0; 3], y, -0.1, 0.6, 0.0), "reference.v_max"),
            (ptp([0.0; 3], y, f64::INFINITY, 0.6, 0.0), "reference.v_max"),
            (ptp([0.0; 3], y, 0.15, 0.0, 0.0), "reference.a_max"),
            (ptp([0.0; 3], y, 0.15, f64::NAN, 0.0), "reference.a_max"),
            (ptp([0.0; 3], [0.0; 3], 0.15, 0.6, 0.0), "reference.delta"),
            (ptp([0.0; 3], [0.0, f64::INFINITY, 0.0], 0.15, 0.6, 0.0), "reference.delta[1]"),
            (ptp([f64::NAN, 0.0, 0.0], y, 0.15, 0.6, 0.0), "reference.start[0]"),
            (ptp([0.0; 3], y, 0.15, 0.6, -1.0), "reference.t0"),
            (ptp([0.0; 3], y, 1e-310, 0.6, 0.0), "reference.v_max"),
            (steps(vec![], vec![]), "reference.times"),
            (steps(vec![0.0, 1.0], vec![[0.0; 3]]), "reference.poses"),
            (steps(vec![0.5, 1.0], vec![[0.0; 3]; 2]), "reference.times[0]"),
            (steps(vec![0.0, 2.0, 2.0], vec![[0.0; 3]; 3]), "reference.times[2]"),
            (steps(vec![0.0, 2.0, 1.0], vec![[0.0; 3]; 3]), "reference.times[2]"),
            (steps(vec![0.0, f64::NAN], vec![[0.0; 3]; 2]), "reference.times[1]"),
            (steps(vec![0.0, 1.0, 3.0], vec![[0.0; 3], [0.0; 3], [0.0, 0.0, f64::NAN]]), "reference.poses[2][2]"),
            (sine([0.0; 3], vec![0.1], vec![1.0], vec![1.0]), "reference.axis"),
            (sine([0.0, f64::NAN, 0.0], vec![0.1], vec![1.0], vec![1.0]), "reference.axis[1]"),
            (sine(y, vec![], vec![], vec![]), "reference.amplitudes"),
            (sine(y, vec![0.1, 0.1], vec![1.0], vec![1.0, 1.0]), "reference.frequencies"),
            (sine(y, vec![0.1, 0.1], vec![1.0, 1.0], vec![1.0]), "reference.periods"),
            (sine(y, vec![0.1, -0.1], vec![1.0, 1.0], vec![1.0, 1.0]), "reference.amplitudes[1]"),
            (sine(y, vec![0.1, 0.1], vec![1.0, 0.0], vec![1.0, 1.0]), "reference.frequencies[1]"),
            (sine(y, vec![0.1, 0.1], vec![1.0, 1.0], vec![1.0, -2.0]), "reference.periods[1]"),
            (sine(y, vec![0.1], vec![1.0], vec![1.5]), "reference.periods[0]"),
            (sine(y, vec![f64::NAN], vec![1.0], vec![1.0]), "reference.amplitudes[0]"),
        ];
        for (cfg, field) in cases {
            let e = Reference::new(&cfg).expect_err(&format!("{cfg:?} should be rejected"));
            assert_eq!(field_of(e), field, "for {cfg:?}");
        }
        // zero amplitude is allowed
        assert!(Reference::new(&sine(y, vec![0.0], vec![1.0], vec![1.0])).is_ok());
    }

    #[test]
    fn toml_round_trip() {
        let text = r#"
            type = "ptp"
            start = [1.15, -0.55, 0.0]
            delta = [0.0, 0.3, 0.0]
            v_max = 0.15
            a_max = 0.6
        "#;
        let cfg: ReferenceConfig = toml::from_str(text).unwrap();
        assert_eq!(cfg, spec_ptp());
        for cfg in [spec_ptp(), spec_sine(), r3_step_series(), lift(REST_POSE, 0.2)] {
            let s = toml::to_string(&cfg).unwrap();
            assert_eq!(toml::from_str::<ReferenceConfig>(&s).unwrap(), cfg, "{s}");
        }
        let sine: ReferenceConfig = toml::from_str(
            "type = \"sine\"\ncenter = [1.15, -0.4, 0]\naxis = [0, 1, 0]\namplitudes = [0.1, 0.02]\nfrequencies = [0.2, 1]\nperiods = [2, 5]\n",
        )
        .unwrap();
        assert_eq!(sine, spec_sine());
        // unknown keys and unknown types are rejected
        assert!(toml::from_str::<ReferenceConfig>(&format!("{text}\nvmax = 1.0")).is_err());
        assert!(toml::from_str::<ReferenceConfig>("type = \"ramp\"\npose = [0, 0, 0]").is_err());
    }
}
