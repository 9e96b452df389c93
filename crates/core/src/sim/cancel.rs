//! A cancellation token shared by a run (or a batch of runs) and whoever may stop it: Ctrl-C in the
//! bindings, a caller's thread, or a trigger set in advance — after a number of finished samples of a
//! batch, or once a run reaches a simulated time. The triggers make interruption deterministic (tests
//! stop a study after N samples, not after a wall-clock delay).
//!
//! The loops poll the token where they report progress ([`CancelToken::keep_going`], about a hundred
//! times per run); a batch calls [`CancelToken::sample_finished`] after every finished sample.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// See the module documentation. All methods take `&self` (atomics): share it through an `Arc`.
#[derive(Debug)]
pub struct CancelToken {
    flag: AtomicBool,
    /// Cancel once this many samples have finished (`usize::MAX`: never).
    after_samples: AtomicUsize,
    /// Cancel once a run reaches this simulated time (f64 bits; +∞: never).
    at_time: AtomicU64,
}

impl Default for CancelToken {
    fn default() -> Self {
        CancelToken { flag: AtomicBool::new(false), after_samples: AtomicUsize::new(usize::MAX), at_time: AtomicU64::new(f64::INFINITY.to_bits()) }
    }
}

impl CancelToken {
    /// A token that is not cancelled and has no trigger.
    pub fn new() -> Self {
        Self::default()
    }

    /// Cancel now.
    pub fn cancel(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    /// Whether it was cancelled (by [`CancelToken::cancel`] or a trigger).
    pub fn is_cancelled(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    /// Cancel once `n` samples of a batch have finished (counted by [`CancelToken::sample_finished`]).
    pub fn cancel_after_samples(&self, n: usize) {
        self.after_samples.store(n, Ordering::Relaxed);
        if n == 0 {
            self.cancel();
        }
    }

    /// Cancel once a run reaches simulated time `t` (s), at the first progress report at or after `t`.
    pub fn cancel_at_time(&self, t: f64) {
        self.at_time.store(t.to_bits(), Ordering::Relaxed);
    }

    /// The sample trigger, if set.
    pub fn after_samples(&self) -> Option<usize> {
        Some(self.after_samples.load(Ordering::Relaxed)).filter(|&n| n != usize::MAX)
    }

    /// The time trigger (s), if set.
    pub fn at_time(&self) -> Option<f64> {
        Some(f64::from_bits(self.at_time.load(Ordering::Relaxed))).filter(|t| t.is_finite())
    }

    /// A batch has finished `done` samples in all: fires the sample trigger when reached.
    pub fn sample_finished(&self, done: usize) {
        if done >= self.after_samples.load(Ordering::Relaxed) {
            self.cancel();
        }
    }

    /// Called by a run at simulated time `t`: fires the time trigger when reached; `false` once cancelled.
    pub fn keep_going(&self, t: f64) -> bool {
        if t >= f64::from_bits(self.at_time.load(Ordering::Relaxed)) {
            self.cancel();
        }
        !self.is_cancelled()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triggers_fire_at_their_count_and_time() {
        let c = CancelToken::new();
        assert!(c.keep_going(1e9) && !c.is_cancelled() && c.after_samples().is_none() && c.at_time().is_none());
        c.cancel_after_samples(3);
        c.sample_finished(2);
        assert!(!c.is_cancelled());
        c.sample_finished(3);
        assert!(c.is_cancelled() && !c.keep_going(0.0));
        let c = CancelToken::new();
        c.cancel_at_time(0.5);
        assert_eq!(c.at_time(), Some(0.5));
        assert!(c.keep_going(0.49));
        assert!(!c.keep_going(0.5) && c.is_cancelled());
        let c = CancelToken::new();
        c.cancel_after_samples(0);
        assert!(c.is_cancelled());
        let c = CancelToken::new();
        c.cancel();
        assert!(!c.keep_going(0.0));
    }
}
