//! Scenario data of SPEC §6 that the references are built from: the rest
//! pose of the benchmark, the step series R3 and the "lift" step.

use crate::control::reference::config::ReferenceConfig;

/// Rest pose X0 of the canonical benchmark (SPEC §2): object centre (m, m, rad).
pub const REST_POSE: [f64; 3] = [1.15, -0.55, 0.0];

/// Object-centre offsets (Δx, Δy) of the step series R3 from the rest pose (m, SPEC §6).
const R3_OFFSETS: [[f64; 2]; 7] = [[0.0, 0.2], [0.1, 0.2], [0.1, 0.3], [-0.1, 0.3], [-0.1, 0.1], [0.05, 0.05], [0.0, 0.2]];

/// How long each pose of the step series R3 is held (s, SPEC §6).
const R3_HOLD: f64 = 10.0;

/// The step series R3 of SPEC §6: object-centre offsets (0, +0.2), (+0.1, +0.2),
/// (+0.1, +0.3), (−0.1, +0.3), (−0.1, +0.1), (+0.05, +0.05), (0, +0.2) m from
/// the rest pose [`REST_POSE`], ψ = 0, each held 10 s (times 0, 10, …, 60 s).
pub fn r3_step_series() -> ReferenceConfig {
    let times = (0..R3_OFFSETS.len()).map(|k| k as f64 * R3_HOLD).collect();
    let poses = R3_OFFSETS.iter().map(|d| [REST_POSE[0] + d[0], REST_POSE[1] + d[1], 0.0]).collect();
    ReferenceConfig::Steps { times, poses }
}

/// The "lift" reference of SPEC §6: a step to `rest + (0, dy, 0)` (m), measured
/// from the rest pose (not from the settled pose).
pub fn lift(rest: [f64; 3], dy: f64) -> ReferenceConfig {
    ReferenceConfig::Step { pose: [rest[0], rest[1] + dy, rest[2]] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::{RefSample, Reference, DEFAULT_HOLD};
    use nalgebra::Vector3;

    #[test]
    fn r3_step_series_values_and_segments() {
        let r = Reference::new(&r3_step_series()).unwrap();
        let offsets = [[0.0, 0.2], [0.1, 0.2], [0.1, 0.3], [-0.1, 0.3], [-0.1, 0.1], [0.05, 0.05], [0.0, 0.2]];
        let x0 = Vector3::new(1.15, -0.55, 0.0);
        for (k, d) in offsets.iter().enumerate() {
            let target = x0 + Vector3::new(d[0], d[1], 0.0);
            for t in [10.0 * k as f64, 10.0 * k as f64 + 5.0, 10.0 * k as f64 + 9.999] {
                let s = r.eval(t);
                assert!((s.x - target).norm() < 1e-15, "t = {t}: {:?} vs {target:?}", s.x);
                assert_eq!((s.v, s.a, s.j), (Vector3::zeros(), Vector3::zeros(), Vector3::zeros()));
            }
        }
        assert_eq!(r.eval(-1.0).x, r.start());
        assert!((r.start() - (x0 + Vector3::new(0.0, 0.2, 0.0))).norm() < 1e-15);
        assert!((r.eval(1e3).x - (x0 + Vector3::new(0.0, 0.2, 0.0))).norm() < 1e-15);
        assert_eq!(r.duration_hint(), 70.0);
        let expected: Vec<(f64, f64, String)> =
            (0..7).map(|k| (10.0 * k as f64, if k < 6 { 10.0 * (k + 1) as f64 } else { f64::INFINITY }, format!("step {}", k + 1))).collect();
        assert_eq!(r.segments(), expected);
    }

    #[test]
    fn step_and_lift() {
        let cfg = lift(REST_POSE, 0.2);
        assert_eq!(cfg, ReferenceConfig::Step { pose: [1.15, -0.55 + 0.2, 0.0] });
        let r = Reference::new(&cfg).unwrap();
        let target = Vector3::new(1.15, -0.35, 0.0);
        for t in [-1.0, 0.0, 3.0, 1e4] {
            let s = r.eval(t);
            assert!((s.x - target).norm() < 1e-15);
            assert_eq!(s, RefSample::hold(s.x));
        }
        assert_eq!(r.duration_hint(), DEFAULT_HOLD);
        assert_eq!(r.segments(), vec![(0.0, f64::INFINITY, "step 1".to_string())]);
    }
}
