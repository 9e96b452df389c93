//! What the adaptive integrators (dopri5, rodas4) share: the tolerances, the step-size guards of
//! [`StepLimits`], the step carried from one call to the next, the step counters and the scaled
//! error norm. A step limit is an [`Error::StepLimit`] naming the state with the largest error.

use crate::config::StepLimits;
use crate::error::{Error, Result};

/// The step-size state of an adaptive method.
#[derive(Debug, Clone)]
pub struct StepControl {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step (s).
    pub h_max: f64,
    /// Step-size guards: smallest step after a rejection, step budgets of the run and of one
    /// `integrate` call (one controller period); hitting one is [`Error::StepLimit`].
    pub limits: StepLimits,
    /// Step size carried between calls (s); 0 = the method chooses the first step.
    pub h: f64,
    /// Accepted steps so far.
    pub n_accepted: usize,
    /// Rejected steps so far.
    pub n_rejected: usize,
    /// Index of the state with the largest scaled error in the last attempted step.
    pub worst: usize,
}

impl StepControl {
    /// Tolerances and largest step (s), the default [`StepLimits`], no step taken yet.
    pub fn new(rtol: f64, atol: f64, h_max: f64) -> Self {
        StepControl { rtol, atol, h_max, limits: StepLimits::default(), h: 0.0, n_accepted: 0, n_rejected: 0, worst: 0 }
    }

    fn limit(&self, t: f64, message: String) -> Error {
        Error::StepLimit { t, h: self.h, state: self.worst, message }
    }

    /// Before each attempt at `t` of a call that ends at `t1`: the budgets checked
    /// ([`Error::StepLimit`] when the run's, or this call's, is spent), the attempt counted in
    /// `in_call`, and the step to try (the carried one, at most `h_max`, cut to end at `t1`) with
    /// whether it is the last of the call.
    pub fn begin_step(&self, t: f64, t1: f64, in_call: &mut u64) -> Result<(f64, bool)> {
        self.check_budget(t, *in_call)?;
        *in_call += 1;
        let h = self.h.min(self.h_max);
        Ok(if t + h >= t1 - 1e-12 * t1.abs().max(1.0) { (t1 - t, true) } else { (h, false) })
    }

    fn check_budget(&self, t: f64, in_call: u64) -> Result<()> {
        let (lim, h) = (&self.limits, self.h);
        if lim.max_steps > 0 && (self.n_accepted + self.n_rejected) as u64 >= lim.max_steps {
            return Err(self.limit(t, format!("step limit ({}) reached in the adaptive integrator (step {h:.3e} s)", lim.max_steps)));
        }
        if lim.max_steps_per_period > 0 && in_call >= lim.max_steps_per_period {
            return Err(self.limit(t, format!("step limit per period ({}) reached in the adaptive integrator (step {h:.3e} s)", lim.max_steps_per_period)));
        }
        Ok(())
    }

    /// An accepted step proposes `h_new`; after the `last` step of a call (cut to end there) a
    /// larger step than the carried one is not taken over.
    pub fn accepted(&mut self, h_new: f64, last: bool) {
        self.n_accepted += 1;
        if !last || h_new < self.h {
            self.h = h_new;
        }
    }

    /// A rejected step at `t` retries with `h_new`; [`Error::StepLimit`] when that is below `h_min`,
    /// or below 16 ulp of `t` (a step that t + h cannot resolve makes no progress: with `h_min` at
    /// its smallest, 1e-15 s, that floor is what ends the call late in a long run).
    pub fn rejected(&mut self, t: f64, h_new: f64) -> Result<()> {
        self.n_rejected += 1;
        self.h = h_new;
        if h_new < self.limits.h_min {
            return Err(self.limit(t, format!("step size {h_new:.3e} s below h_min ({:.3e} s)", self.limits.h_min)));
        }
        let floor = 16.0 * f64::EPSILON * t.abs();
        if h_new < floor {
            return Err(self.limit(t, format!("step size {h_new:.3e} s below the resolution of t = {t} s ({floor:.3e} s)")));
        }
        Ok(())
    }

    /// The error norm of a step from `y` to `y1` with error estimate `e(i)`: the RMS of
    /// e_i / (atol + rtol max(|y_i|, |y1_i|)); [`StepControl::worst`] becomes the index of the
    /// largest term (a NaN term is the largest of all).
    pub fn error_norm(&mut self, y: &[f64], y1: &[f64], e: impl Fn(usize) -> f64) -> f64 {
        let n = y.len();
        let (mut err, mut largest) = (0.0f64, 0.0f64);
        for i in 0..n {
            let sc = self.atol + self.rtol * y[i].abs().max(y1[i].abs());
            let r = (e(i) / sc).powi(2);
            err += r;
            if r > largest || (r.is_nan() && !largest.is_nan()) {
                largest = r;
                self.worst = i;
            }
        }
        (err / n as f64).sqrt()
    }

    /// (accepted, rejected) steps so far.
    pub fn steps(&self) -> (usize, usize) {
        (self.n_accepted, self.n_rejected)
    }
}
