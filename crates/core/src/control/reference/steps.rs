//! Piecewise-constant references (`type = "step" | "steps"`): `poses[k]` from
//! `times[k]` on, right-continuous, all derivatives zero.

use nalgebra::Vector3;

use crate::config::check::num;
use crate::control::reference::sample::RefSample;
use crate::control::reference::validate::{check_in, check_vec3, err, TIME};
use crate::error::Result;

/// How long the last (or only) pose of a `step`/`steps` reference is held in
/// [`crate::control::reference::Reference::duration_hint`] when there is no
/// previous step interval to copy (s).
pub const DEFAULT_HOLD: f64 = 10.0;

/// Validated switching times and poses.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Steps {
    /// Switching times (s), `times[0] = 0`, increasing.
    pub(super) times: Vec<f64>,
    poses: Vec<Vector3<f64>>,
    /// How long the last pose is held in the duration hint (s).
    hold: f64,
}

impl Steps {
    /// One pose held from t = 0 (`type = "step"`).
    pub(super) fn single(pose: &[f64; 3]) -> Result<Self> {
        let pose = check_vec3("pose", pose)?;
        Ok(Steps { times: vec![0.0], poses: vec![pose], hold: DEFAULT_HOLD })
    }

    /// Validate `times` (from 0, strictly increasing) and one pose per time (`type = "steps"`).
    pub(super) fn from_config(times: &[f64], poses: &[[f64; 3]]) -> Result<Self> {
        if times.is_empty() {
            return Err(err("times", "must not be empty"));
        }
        if poses.len() != times.len() {
            return Err(err("poses", format!("has {} entries, `times` has {}", poses.len(), times.len())));
        }
        if times[0] != 0.0 {
            return Err(err("times[0]", format!("must be 0, got {}", num(times[0]))));
        }
        for k in 1..times.len() {
            check_in(&format!("times[{k}]"), times[k], TIME)?;
            if times[k] <= times[k - 1] {
                return Err(err(&format!("times[{k}]"), format!("must be greater than times[{}] = {}, got {}", k - 1, num(times[k - 1]), num(times[k]))));
            }
        }
        let poses = poses.iter().enumerate().map(|(k, p)| check_vec3(&format!("poses[{k}]"), p)).collect::<Result<Vec<_>>>()?;
        let n = times.len();
        let hold = if n >= 2 { times[n - 1] - times[n - 2] } else { DEFAULT_HOLD };
        Ok(Steps { times: times.to_vec(), poses, hold })
    }

    /// The last step time plus the hold (s).
    pub(super) fn t_end(&self) -> f64 {
        self.times[self.times.len() - 1] + self.hold
    }

    /// The pose of the last step at or before `t` (the first one before t = 0).
    pub(super) fn eval(&self, t: f64) -> RefSample {
        let k = self.times.partition_point(|&tk| tk <= t).saturating_sub(1);
        RefSample::hold(self.poses[k])
    }
}

#[cfg(test)]
mod tests {
    use crate::control::reference::test_util::check_derivatives;
    use crate::control::reference::{r3_step_series, Reference};

    #[test]
    fn steps_derivatives_zero_between_jumps() {
        let r = Reference::new(&r3_step_series()).unwrap();
        check_derivatives(&r, &[1.0, 5.0, 12.5, 33.3, 69.0]);
        // right-continuous jumps
        assert!((r.eval(10.0).x - r.eval(10.5).x).norm() == 0.0);
        assert!((r.eval(10.0 - 1e-9).x - r.eval(10.0).x).norm() > 0.05);
    }
}
