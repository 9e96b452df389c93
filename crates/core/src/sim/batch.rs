//! Monte-Carlo batches: many independent closed-loop runs, in parallel on a
//! rayon thread pool, each folded into scalar metrics while it runs
//! ([`RunMetrics`] in its streaming mode, [`crate::sim::metrics`]).
//!
//! A run that stops early (the loop's own stop: a non-finite state, a singular
//! model) or exceeds the optional position-error limit is reported with its
//! status and reason; its metrics cover what was recorded, and the
//! steady-state (tail) values of windows that did not finish are NaN.
//!
//! [`run_parallel`] maps a job over sample indices with a given number of
//! threads, [`run_stream`] runs jobs as they arrive on a channel; a shared
//! [`BatchControl`] counts finished samples (for a progress
//! bar) and carries a cancel flag that in-flight runs poll.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;

use crate::control::Controller;
use crate::error::{Error, Result};
use crate::model::PlantModel;
use crate::config::SimOptions;
use crate::sim::cancel::CancelToken;
use crate::sim::sampled::Trajectory;
use crate::sim::session::simulate_into;
pub use crate::sim::metrics::{planned_end, RunMetrics};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Ran the whole duration.
    Ok,
    /// Ended early: the loop stopped it (non-finite state, singular model, …).
    Stopped,
    /// Ended early: the position error exceeded the study's limit.
    Diverged,
    /// Could not run at all (invalid sample, infeasible initial state, failure before the first record).
    Failed,
}

impl Status {
    /// Lower-case name (`"ok"`, `"stopped"`, `"diverged"`, `"failed"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Stopped => "stopped",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
        }
    }
}

/// What one sample of a batch produced.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// How it ended.
    pub status: Status,
    /// Why it ended early or failed.
    pub reason: Option<String>,
    /// Simulated time at which it ended early (s).
    pub stopped_at: Option<f64>,
    /// Wall time of the closed-loop run (s).
    pub wall_time: f64,
    /// Scalar metrics (see [`RunMetrics::values`]); empty for a failed sample.
    pub metrics: Vec<(String, f64)>,
    /// The full trajectory, when traces were asked for.
    pub trajectory: Option<Trajectory>,
}

impl RunOutcome {
    /// A sample that could not run.
    pub fn failed(reason: impl Into<String>) -> Self {
        RunOutcome { status: Status::Failed, reason: Some(reason.into()), stopped_at: None, wall_time: 0.0, metrics: Vec::new(), trajectory: None }
    }
}

/// Run one sample: the closed loop from `x0`, folded into `metrics`. Returns
/// `None` if `cancel` fired while it ran (the sample did not finish).
pub fn run_one(plant: &dyn PlantModel, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, metrics: RunMetrics, cancel: &CancelToken) -> Option<RunOutcome> {
    run_with(metrics, cancel, opts.duration, |progress, m| simulate_into(plant, controller, x0, opts, progress, m))
}

/// [`run_one`] on the test rig through its two-workstation loop ([`crate::sim::rig_loop`]).
pub fn run_one_rig(
    plant: &crate::model::rig::RigPlant,
    controller: &dyn Controller,
    x0: &[f64],
    opts: &SimOptions,
    rig: &crate::sim::rig_loop::RigLoopConfig,
    metrics: RunMetrics,
    cancel: &CancelToken,
) -> Option<RunOutcome> {
    run_with(metrics, cancel, opts.duration, |progress, m| crate::sim::rig_loop::simulate_rig_into(plant, controller, x0, opts, rig, progress, m))
}

/// Run `sim` (a run of `duration` s) into `metrics`, polling `cancel` at each progress report.
fn run_with(mut metrics: RunMetrics, cancel: &CancelToken, duration: f64, sim: impl FnOnce(&mut dyn FnMut(f64) -> bool, &mut RunMetrics) -> Result<()>) -> Option<RunOutcome> {
    let start = Instant::now();
    let mut progress = |f: f64| cancel.keep_going(f * duration);
    let res = sim(&mut progress, &mut metrics);
    let wall_time = start.elapsed().as_secs_f64();
    let (status, reason, stopped_at) = match res {
        Err(Error::Interrupted { .. }) if cancel.is_cancelled() => return None,
        Err(e) if metrics.is_empty() => (Status::Failed, Some(e.to_string()), None),
        Err(e) => {
            let t = match &e {
                Error::Simulation { t, .. } | Error::StepLimit { t, .. } => Some(*t),
                _ => Some(metrics.t_last()),
            };
            let status = if metrics.diverged() { Status::Diverged } else { Status::Stopped };
            let msg = match e {
                Error::Simulation { message, .. } => message,
                other => other.to_string(),
            };
            if let Some(tr) = metrics.trace.as_mut() {
                tr.stopped = Some((t.unwrap_or(f64::NAN), msg.clone()));
            }
            (status, Some(msg), t)
        }
        Ok(()) => match metrics.stopped() {
            Some((t, why)) => (Status::Stopped, Some(why.clone()), Some(*t)),
            None => (Status::Ok, None, None),
        },
    };
    let values = metrics.values(wall_time);
    Some(RunOutcome { status, reason, stopped_at, wall_time, metrics: values, trajectory: metrics.trace.take() })
}

/// Shared state of a running batch: finished-sample counter and cancellation token.
#[derive(Debug, Default)]
pub struct BatchControl {
    /// Samples finished so far (including failed ones).
    pub done: AtomicUsize,
    /// Cancel to stop: samples not yet started are skipped, running ones are interrupted; its
    /// sample trigger ([`CancelToken::cancel_after_samples`]) counts this batch's finished samples.
    pub cancel: Arc<CancelToken>,
}

impl BatchControl {
    /// A control that stops when `cancel` is cancelled.
    pub fn with_token(cancel: Arc<CancelToken>) -> Self {
        BatchControl { done: AtomicUsize::new(0), cancel }
    }

    /// A sample finished: count it and fire the sample trigger.
    fn finished_one(&self) {
        self.finished_outside(1);
    }

    /// `n` samples finished without running here (e.g. refused while a caller prepared them): count
    /// them with the others, so the sample trigger sees one count of every finished sample.
    pub fn finished_outside(&self, n: usize) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        self.cancel.sample_finished(done);
    }
}

/// Map `job` over the sample indices `0..n` on `threads` threads (0: one per
/// core). Each index is one task (work stealing balances uneven run times);
/// `job` returns `None` for a sample interrupted by the cancel flag. The
/// result is indexed by sample, independent of the number of threads.
pub fn run_parallel<T, F>(n: usize, threads: usize, control: &BatchControl, job: F) -> Result<Vec<Option<T>>>
where
    T: Send,
    F: Fn(usize) -> Option<T> + Sync,
{
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("cohydra-batch-{i}"))
        .build()
        .map_err(|e| Error::config("workers", format!("cannot start the thread pool: {e}")))?;
    Ok(pool.install(|| {
        (0..n)
            .into_par_iter()
            .with_max_len(1)
            .map(|i| {
                if control.cancel.is_cancelled() {
                    return None;
                }
                let out = job(i);
                if out.is_some() {
                    control.finished_one();
                }
                out
            })
            .collect()
    }))
}

/// Like [`run_parallel`], for jobs that arrive while the batch runs (e.g. prepared by a
/// caller in another thread): runs every `(index, job)` received on `jobs` until the
/// sender is dropped, and returns the finished `(index, output)` pairs sorted by index.
/// After a cancel, the remaining jobs are drained without running.
pub fn run_stream<J, T, F>(jobs: Receiver<(usize, J)>, threads: usize, control: &BatchControl, job: F) -> Result<Vec<(usize, T)>>
where
    J: Send,
    T: Send,
    F: Fn(usize, J) -> Option<T> + Sync,
{
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("cohydra-batch-{i}"))
        .build()
        .map_err(|e| Error::config("workers", format!("cannot start the thread pool: {e}")))?;
    let out = Mutex::new(Vec::new());
    pool.install(|| {
        jobs.into_iter().par_bridge().for_each(|(i, j)| {
            if control.cancel.is_cancelled() {
                return;
            }
            if let Some(r) = job(i, j) {
                out.lock().unwrap_or_else(|e| e.into_inner()).push((i, r));
                control.finished_one();
            }
        })
    });
    let mut v = out.into_inner().unwrap_or_else(|e| e.into_inner());
    v.sort_by_key(|(i, _)| *i);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::magnum;
    use crate::model::Plant;
    use crate::control::Proportional;
    use crate::config::{IntegratorKind, Mode};
    use crate::sim::session::simulate;
    use nalgebra::Vector3;

    fn setup(duration: f64, gain: f64) -> (Plant, Proportional, Vec<f64>, SimOptions) {
        let plant = Plant::new(&magnum()).unwrap();
        let x0 = plant.initial_state().unwrap();
        let target = Vector3::new(1.15, -0.35, 0.0);
        let ctrl = Proportional::new(&plant, gain, target).unwrap();
        let opts = SimOptions {
            duration,
            period: 1e-3,
            integrator: IntegratorKind::Rk4 { dt: 1e-4 },
            record_every: 7,
            mode: Mode::Sampled,
            xc_method: Default::default(), limits: Default::default(),
        };
        (plant, ctrl, x0, opts)
    }

    fn get(v: &[(String, f64)], k: &str) -> f64 {
        v.iter().find(|(n, _)| n == k).unwrap_or_else(|| panic!("no metric {k}")).1
    }

    #[test]
    fn streaming_metrics_match_the_trajectory() {
        let (plant, ctrl, x0, opts) = setup(0.3, 30.0);
        let tr = simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap();
        let segs = vec![(0.0, 0.1, "a".to_string()), (0.1, 1.0, "b".to_string())];
        let out = run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &segs, None), &CancelToken::new()).unwrap();
        assert_eq!(out.status, Status::Ok);
        assert!(out.trajectory.is_none());
        let nt = tr.len();
        assert_eq!(tr.t[nt - 1], planned_end(&opts));
        // the single-run mode of the same metrics, from the finished trajectory
        let single = crate::sim::metrics::run_metrics(&(&tr).into(), plant.u_max(), &segs, tr.steps, 1.0).unwrap();
        let m = &out.metrics;
        for (name, v) in m {
            if name == "wall_time" || name == "real_time_factor" {
                continue;
            }
            let w = get(&single, name);
            assert!((v - w).abs() <= 1e-12 * v.abs().max(1e-300) || (v.is_nan() && w.is_nan()), "{name}: {v} vs {w}");
        }
        assert_eq!(get(&single, "segments.b.t0"), 0.1);
        assert_eq!(get(&single, "segments.b.t1"), tr.t[nt - 1]);
        // and against the channels directly
        assert_eq!(get(m, "samples") as usize, nt);
        let e: Vec<[f64; 3]> = (0..nt).map(|r| [0, 1, 2].map(|j| tr.state[r * tr.n_states + j] - tr.x_d[3 * r + j])).collect();
        let max_y = e.iter().map(|v| v[1].abs()).fold(0.0, f64::max);
        assert_eq!(get(m, "max_abs_error.y"), max_y);
        let pos: Vec<f64> = e.iter().map(|v| v[0].hypot(v[1]) * 1e3).collect();
        let rms = (pos.iter().map(|p| p * p).sum::<f64>() / nt as f64).sqrt();
        assert!((get(m, "error.rms_position_error_mm") - rms).abs() <= 1e-12 * rms.max(1.0));
        let t_end = tr.t[nt - 1];
        let tail: Vec<usize> = (0..nt).filter(|&r| tr.t[r] >= t_end - 0.1 * t_end).collect();
        let fy = tail.iter().map(|&r| tr.f_int[3 * r + 1]).sum::<f64>() / tail.len() as f64;
        assert!((get(m, "steady_internal_force.fy") - fy).abs() <= 1e-9 * fy.abs().max(1.0));
        let seg_a: Vec<f64> = (0..nt).filter(|&r| tr.t[r] < 0.1).map(|r| pos[r]).collect();
        assert_eq!(get(m, "segments.a.max_position_error_mm"), seg_a.iter().cloned().fold(0.0, f64::max));
        let peak = tr.u.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert_eq!(get(m, "peak_abs_u"), peak);
    }

    #[test]
    fn single_run_sums_add_pairwise_like_numpy() {
        let (plant, ctrl, x0, mut opts) = setup(0.3, 30.0);
        opts.record_every = 1;
        let tr = simulate(&plant, &ctrl, &x0, &opts, &mut |_| true).unwrap();
        let single = crate::sim::metrics::run_metrics(&(&tr).into(), plant.u_max(), &[], tr.steps, 1.0).unwrap();
        let pos2: Vec<f64> = (0..tr.len()).map(|r| (tr.error[3 * r].hypot(tr.error[3 * r + 1]) * 1e3).powi(2)).collect();
        assert!(pos2.len() > 256);
        let naive = (pos2.iter().sum::<f64>() / pos2.len() as f64).sqrt();
        let rms = get(&single, "error.rms_position_error_mm");
        assert!((rms - naive).abs() <= 1e-12 * naive);
    }

    #[test]
    fn divergence_limit_stops_with_a_reason() {
        let (plant, ctrl, x0, opts) = setup(0.2, 30.0);
        let out = run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], Some(1e-6)), &CancelToken::new()).unwrap();
        assert_eq!(out.status, Status::Diverged);
        assert!(out.reason.unwrap().contains("exceeds the limit"));
        assert!(get(&out.metrics, "steady_state.position_error_mm").is_nan());
    }

    #[test]
    fn parallel_results_do_not_depend_on_threads_and_cancel_skips() {
        let (plant, _, x0, opts) = setup(0.05, 30.0);
        let job = |i: usize| {
            let ctrl = Proportional::new(&plant, 10.0 + i as f64, Vector3::new(1.15, -0.35, 0.0)).unwrap();
            run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], None), &CancelToken::new()).map(|o| get(&o.metrics, "max_abs_error.y"))
        };
        let c1 = BatchControl::default();
        let a = run_parallel(6, 1, &c1, job).unwrap();
        let c2 = BatchControl::default();
        let b = run_parallel(6, 2, &c2, job).unwrap();
        assert_eq!(a, b);
        assert_eq!(c2.done.load(Ordering::Relaxed), 6);
        let c3 = BatchControl::default();
        c3.cancel.cancel();
        let c = run_parallel(6, 2, &c3, job).unwrap();
        assert!(c.iter().all(Option::is_none));
        let (tx, rx) = std::sync::mpsc::channel();
        let feeder = std::thread::spawn(move || {
            for i in (0..6).rev() {
                tx.send((i, ())).unwrap();
            }
        });
        let c4 = BatchControl::default();
        let d = run_stream(rx, 2, &c4, |i, ()| job(i)).unwrap();
        feeder.join().unwrap();
        assert_eq!(d.iter().map(|(i, _)| *i).collect::<Vec<_>>(), (0..6).collect::<Vec<_>>());
        assert_eq!(d.into_iter().map(|(_, v)| Some(v)).collect::<Vec<_>>(), a);
    }

    /// The token's triggers stop a batch after N finished samples and a run at a simulated time, the
    /// same on every run (no wall clock): with one thread exactly N samples finish; with two, the
    /// sample in flight when the N-th finishes is interrupted (or finishes at the same moment).
    #[test]
    fn token_triggers_stop_after_samples_and_at_a_time() {
        let (plant, _, x0, opts) = setup(0.05, 30.0);
        for threads in [1, 2] {
            let c = BatchControl::with_token(Arc::new(CancelToken::new()));
            c.cancel.cancel_after_samples(2);
            let job = |i: usize| {
                let ctrl = Proportional::new(&plant, 10.0 + i as f64, Vector3::new(1.15, -0.35, 0.0)).unwrap();
                run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], None), &c.cancel)
            };
            let out = run_parallel(8, threads, &c, job).unwrap();
            let n = out.iter().filter(|o| o.is_some()).count();
            assert!(c.cancel.is_cancelled());
            assert_eq!(n, c.done.load(Ordering::Relaxed));
            assert!(n >= 2 && n < 2 + threads, "{threads} threads: {n} finished");
        }
        // samples finished outside the batch share its count: one counted before, trigger at 3 → 2 run
        let c = BatchControl::with_token(Arc::new(CancelToken::new()));
        c.cancel.cancel_after_samples(3);
        c.finished_outside(1);
        assert!(!c.cancel.is_cancelled());
        let job = |i: usize| {
            let ctrl = Proportional::new(&plant, 10.0 + i as f64, Vector3::new(1.15, -0.35, 0.0)).unwrap();
            run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], None), &c.cancel)
        };
        let ran = run_parallel(8, 1, &c, job).unwrap().iter().filter(|o| o.is_some()).count();
        assert_eq!((ran, c.done.load(Ordering::Relaxed)), (2, 3));
        let token = CancelToken::new();
        token.cancel_at_time(0.02);
        let ctrl = Proportional::new(&plant, 30.0, Vector3::new(1.15, -0.35, 0.0)).unwrap();
        assert!(run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], None), &token).is_none());
        assert!(token.is_cancelled());
        let mut reached = 0.0;
        let t2 = CancelToken::new();
        t2.cancel_at_time(0.02);
        let err = simulate(&plant, &ctrl, &x0, &opts, &mut |f| {
            reached = f * opts.duration;
            t2.keep_going(reached)
        })
        .unwrap_err();
        match err {
            // the loop reports at each sample (50 samples < 100 reports) and stops before the next one
            Error::Interrupted { t } => assert!((t - 0.021).abs() < 1e-12 && (reached - 0.02).abs() < 1e-12, "stopped at {t}"),
            other => panic!("{other:?}"),
        }
    }
}
