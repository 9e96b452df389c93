//! Monte-Carlo batches: many independent closed-loop runs, in parallel on a
//! rayon thread pool, each folded into scalar metrics while it runs.
//!
//! [`RunMetrics`] is a streaming [`Recorder`]: it keeps a fixed handful of
//! sums, maxima and last values per run (and per reference segment), so the
//! memory of a sample does not depend on the run length. It reproduces the
//! scalar metrics that the Python package computes from a full trajectory
//! (`cohydra.result.compute_metrics` and `cohydra._metrics.scenario_metrics`):
//! the same samples (every `record_every` periods), the same windows (the
//! last 10 % of the run or of a segment) and the same formulas, so the two
//! agree to rounding.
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

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use crate::control::Controller;
use crate::error::{Error, Result};
use crate::model::PlantModel;
use crate::config::SimOptions;
use crate::sim::sampled::{simulate_into, Recorder, Trajectory};

/// Fraction of a window taken as its steady state (as in the Python metrics).
const TAIL_FRACTION: f64 = 0.1;
/// |u| within this of u_max counts as saturated (as in the Python metrics).
const SAT_TOL: f64 = 1e-9;

/// Time of the last recorded sample of a run that completes: records are
/// taken at k·period for k = 0, record_every, 2·record_every, … ≤ n_samples.
pub fn planned_end(opts: &SimOptions) -> f64 {
    let n_samples = (opts.duration / opts.period).round().max(1.0) as usize;
    let every = opts.record_every.max(1);
    ((n_samples / every) * every) as f64 * opts.period
}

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

/// Max and mean-square of the position error (mm) and angle error (mrad) over a window.
#[derive(Debug, Clone, Copy, Default)]
struct ErrStats {
    n: usize,
    max_pos: f64,
    sum_pos2: f64,
    max_ang: f64,
    sum_ang2: f64,
}

impl ErrStats {
    fn push(&mut self, pos_mm: f64, ang_mrad: f64) {
        self.n += 1;
        self.max_pos = self.max_pos.max(pos_mm);
        self.max_ang = self.max_ang.max(ang_mrad);
        self.sum_pos2 += pos_mm * pos_mm;
        self.sum_ang2 += ang_mrad * ang_mrad;
    }
    fn emit(&self, prefix: &str, out: &mut Vec<(String, f64)>) {
        let (max_p, rms_p, max_a, rms_a) = if self.n == 0 {
            (f64::NAN, f64::NAN, f64::NAN, f64::NAN)
        } else {
            let n = self.n as f64;
            (self.max_pos, (self.sum_pos2 / n).sqrt(), self.max_ang, (self.sum_ang2 / n).sqrt())
        };
        out.push((format!("{prefix}max_position_error_mm"), max_p));
        out.push((format!("{prefix}rms_position_error_mm"), rms_p));
        out.push((format!("{prefix}max_angle_error_mrad"), max_a));
        out.push((format!("{prefix}rms_angle_error_mrad"), rms_a));
    }
}

/// A reporting interval of the reference with its running statistics.
#[derive(Debug, Clone)]
struct Segment {
    label: String,
    t0: f64,
    t1: f64,
    /// The last segment includes its end time.
    last: bool,
    tail_from: f64,
    stats: ErrStats,
    tail_n: usize,
    tail_sum_pos: f64,
    /// The sample nearest to t1 (first of ties), in case the tail holds none:
    /// (distance, inside the segment, |e_xy| in m).
    nearest: (f64, bool, f64),
}

/// Streaming scalar metrics of one run (see the module docs); also a [`Recorder`].
#[derive(Debug, Clone)]
pub struct RunMetrics {
    n_robots: usize,
    u_max: f64,
    t_end: f64,
    tail_from: f64,
    max_position_error: Option<f64>,
    segments: Vec<Segment>,
    n: usize,
    t_first: f64,
    t_last: f64,
    e_max_abs: [f64; 3],
    e_sum2: [f64; 3],
    e_last: [f64; 3],
    whole: ErrStats,
    tail_n: usize,
    tail_sum_pos: f64,
    tail_sum_ang: f64,
    tail_max_pos: f64,
    tail_sum_fint: [f64; 3],
    tail_sum_lift: Vec<f64>,
    fint_max_abs: [f64; 3],
    lift_last: Vec<f64>,
    peak_u: f64,
    sat_time: f64,
    prev_sat: Option<(f64, bool)>,
    p_min: f64,
    p_max: f64,
    steps: (usize, usize),
    stopped: Option<(f64, String)>,
    diverged: bool,
    /// The full trajectory, when traces are asked for.
    pub trace: Option<Trajectory>,
}

impl RunMetrics {
    /// Metrics of a run of `opts` on `plant`, with reporting `segments` (t0, t1, label) already
    /// clipped to [`planned_end`]; `max_position_error` (m) stops the run as diverged when exceeded.
    pub fn new(plant: &dyn PlantModel, opts: &SimOptions, segments: &[(f64, f64, String)], max_position_error: Option<f64>) -> Self {
        let t_end = planned_end(opts);
        let segments = segments
            .iter()
            .map(|(a, b, label)| {
                let (a, b) = (a.max(0.0), b.min(t_end));
                Segment {
                    label: label.clone(),
                    t0: a,
                    t1: b,
                    last: b >= t_end,
                    tail_from: b - TAIL_FRACTION * (b - a),
                    stats: ErrStats::default(),
                    tail_n: 0,
                    tail_sum_pos: 0.0,
                    nearest: (f64::INFINITY, false, f64::NAN),
                }
            })
            .filter(|s| s.t1 > s.t0)
            .collect();
        let n = plant.n_robots();
        RunMetrics {
            n_robots: n,
            u_max: plant.u_max(),
            t_end,
            // the run starts at t = 0: the Python metrics' t[-1] - 0.1 (t[-1] - t[0])
            tail_from: t_end - TAIL_FRACTION * (t_end - 0.0),
            max_position_error,
            segments,
            n: 0,
            t_first: f64::NAN,
            t_last: f64::NAN,
            e_max_abs: [0.0; 3],
            e_sum2: [0.0; 3],
            e_last: [f64::NAN; 3],
            whole: ErrStats::default(),
            tail_n: 0,
            tail_sum_pos: 0.0,
            tail_sum_ang: 0.0,
            tail_max_pos: 0.0,
            tail_sum_fint: [0.0; 3],
            tail_sum_lift: vec![0.0; n],
            fint_max_abs: [0.0; 3],
            lift_last: vec![f64::NAN; n],
            peak_u: 0.0,
            sat_time: 0.0,
            prev_sat: None,
            p_min: f64::INFINITY,
            p_max: f64::NEG_INFINITY,
            steps: (0, 0),
            stopped: None,
            diverged: false,
            trace: None,
        }
    }

    /// Keep the full trajectory as well.
    pub fn with_trace(mut self, plant: &dyn PlantModel, controller: &dyn Controller, opts: &SimOptions) -> Self {
        self.trace = Some(Trajectory::for_run(plant, controller, opts));
        self
    }

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Why and when the run ended early, if it did.
    pub fn stopped(&self) -> Option<&(f64, String)> {
        self.stopped.as_ref()
    }

    /// Whether the run reached the planned end.
    fn complete(&self) -> bool {
        self.stopped.is_none() && !self.diverged && self.n > 0 && self.t_last >= self.t_end
    }

    /// The metrics as (name, value) pairs, named like the flattened Python metrics dict
    /// (`max_abs_error.x`, `error.rms_position_error_mm`, `segments.<label>.max_position_error_mm`,
    /// `steady_internal_force.fx`, …); missing values are NaN.
    pub fn values(&self, wall_time: f64) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = Vec::with_capacity(64 + 5 * self.segments.len());
        let nan = f64::NAN;
        let any = self.n > 0;
        let complete = self.complete();
        let duration = if any { self.t_last - self.t_first } else { nan };
        out.push(("duration".into(), duration));
        out.push(("samples".into(), self.n as f64));
        let nf = self.n as f64;
        for (j, c) in ["x", "y", "psi"].iter().enumerate() {
            out.push((format!("max_abs_error.{c}"), if any { self.e_max_abs[j] } else { nan }));
        }
        for (j, c) in ["x", "y", "psi"].iter().enumerate() {
            out.push((format!("rms_error.{c}"), if any { (self.e_sum2[j] / nf).sqrt() } else { nan }));
        }
        for (j, c) in ["x", "y", "psi"].iter().enumerate() {
            out.push((format!("final_abs_error.{c}"), self.e_last[j].abs()));
        }
        self.whole.emit("error.", &mut out);
        let tail = complete && self.tail_n > 0;
        let tn = self.tail_n as f64;
        out.push(("steady_state.position_error_mm".into(), if tail { self.tail_sum_pos / tn * 1e3 } else { nan }));
        out.push(("steady_state.angle_error_mrad".into(), if tail { self.tail_sum_ang / tn * 1e3 } else { nan }));
        out.push(("steady_state.max_position_error_mm".into(), if tail { self.tail_max_pos } else { nan }));
        for s in &self.segments {
            let prefix = format!("segments.{}.", s.label);
            s.stats.emit(&prefix, &mut out);
            let finished = complete || (!s.last && self.n > 0 && self.t_last >= s.t1);
            let steady = if !finished || s.stats.n == 0 {
                nan
            } else if s.tail_n > 0 {
                s.tail_sum_pos / s.tail_n as f64 * 1e3
            } else if s.nearest.1 {
                s.nearest.2 * 1e3
            } else {
                nan
            };
            out.push((format!("{prefix}steady_position_error_mm"), steady));
        }
        for (j, c) in ["fx", "fy", "tau"].iter().enumerate() {
            out.push((format!("steady_internal_force.{c}"), if tail { self.tail_sum_fint[j] / tn } else { nan }));
        }
        for (j, c) in ["fx", "fy", "tau"].iter().enumerate() {
            out.push((format!("max_abs_internal_force.{c}"), if any { self.fint_max_abs[j] } else { nan }));
        }
        for i in 0..self.n_robots {
            out.push((format!("final_lift.{i}"), self.lift_last[i]));
        }
        let steady_lift: Vec<f64> = self.tail_sum_lift.iter().map(|s| if tail { s / tn } else { nan }).collect();
        for (i, v) in steady_lift.iter().enumerate() {
            out.push((format!("steady_lift.{i}"), *v));
        }
        let ratio = if self.n_robots >= 2 && steady_lift[self.n_robots - 1] != 0.0 { steady_lift[0] / steady_lift[1] } else { nan };
        out.push(("lift_ratio".into(), ratio));
        out.push(("peak_abs_u".into(), if any { self.peak_u } else { nan }));
        let sat = if any { self.sat_time } else { nan };
        out.push(("saturation_time".into(), sat));
        out.push(("saturation_fraction".into(), if duration > 0.0 { sat / duration } else { nan }));
        out.push(("p_min".into(), if any { self.p_min } else { nan }));
        out.push(("p_max".into(), if any { self.p_max } else { nan }));
        out.push(("steps_accepted".into(), self.steps.0 as f64));
        out.push(("steps_rejected".into(), self.steps.1 as f64));
        out.push(("wall_time".into(), wall_time));
        let rtf = if wall_time > 0.0 && any { duration / wall_time } else { nan };
        out.push(("real_time_factor".into(), rtf));
        out
    }
}

impl Recorder for RunMetrics {
    fn record(&mut self, plant: &dyn PlantModel, controller: &dyn Controller, t: f64, y: &[f64], u: &[f64]) -> Result<()> {
        if let Some(tr) = self.trace.as_mut() {
            tr.record(plant, controller, t, y, u)?;
        }
        let ns = plant.n_states();
        let nc = plant.n_cyl();
        let x = &y[..ns];
        let o = plant.outputs_at(x, u).map_err(|e| match e {
            e @ Error::Simulation { .. } => e,
            other => Error::Simulation { t, message: other.to_string() },
        })?;
        let xd = controller.reference(t);
        let pose = plant.pose(x);
        let e = [pose[0] - xd[0], pose[1] - xd[1], pose[2] - xd[2]]; // e = X − X^d (7.1)
        if self.n == 0 {
            self.t_first = t;
        }
        self.n += 1;
        self.t_last = t;
        for ((m, s2), v) in self.e_max_abs.iter_mut().zip(self.e_sum2.iter_mut()).zip(e) {
            *m = m.max(v.abs());
            *s2 += v * v;
        }
        self.e_last = e;
        let pos = e[0].hypot(e[1]);
        let (pos_mm, ang_mrad) = (pos * 1e3, e[2].abs() * 1e3);
        self.whole.push(pos_mm, ang_mrad);
        let lift: Vec<f64> = (0..self.n_robots).map(|i| o.f_c[i][1]).collect();
        if t >= self.tail_from && t <= self.t_end {
            self.tail_n += 1;
            self.tail_sum_pos += pos;
            self.tail_sum_ang += e[2].abs();
            self.tail_max_pos = self.tail_max_pos.max(pos_mm);
            for j in 0..3 {
                self.tail_sum_fint[j] += o.f_int[j];
            }
            for (s, l) in self.tail_sum_lift.iter_mut().zip(&lift) {
                *s += l;
            }
        }
        for j in 0..3 {
            self.fint_max_abs[j] = self.fint_max_abs[j].max(o.f_int[j].abs());
        }
        self.lift_last = lift;
        for s in &mut self.segments {
            let inside = t >= s.t0 && if s.last { t <= s.t1 } else { t < s.t1 };
            if inside {
                s.stats.push(pos_mm, ang_mrad);
                if t >= s.tail_from && t <= s.t1 {
                    s.tail_n += 1;
                    s.tail_sum_pos += pos;
                }
            }
            let d = (t - s.t1).abs();
            if d < s.nearest.0 {
                s.nearest = (d, inside, pos);
            }
        }
        let mut saturated = false;
        for &v in &u[..nc] {
            let a = v.abs();
            self.peak_u = self.peak_u.max(a);
            saturated |= a >= self.u_max - SAT_TOL;
        }
        if let Some((tp, sp)) = self.prev_sat {
            if sp {
                self.sat_time += t - tp;
            }
        }
        self.prev_sat = Some((t, saturated));
        let (pi, po) = plant.pressure_offsets();
        for &p in x[pi..pi + nc].iter().chain(&x[po..po + nc]) {
            self.p_min = self.p_min.min(p);
            self.p_max = self.p_max.max(p);
        }
        if let Some(limit) = self.max_position_error {
            if pos > limit {
                self.diverged = true;
                return Err(Error::Simulation { t, message: format!("diverged: position error {pos_mm:.3} mm exceeds the limit {:.3} mm", limit * 1e3) });
            }
        }
        Ok(())
    }
    fn is_empty(&self) -> bool {
        self.n == 0
    }
    fn stop(&mut self, t: f64, reason: String) {
        if let Some(tr) = self.trace.as_mut() {
            tr.stop(t, reason.clone());
        }
        self.stopped = Some((t, reason));
    }
    fn finish(&mut self, steps: (usize, usize)) {
        if let Some(tr) = self.trace.as_mut() {
            tr.finish(steps);
        }
        self.steps = steps;
    }
    fn extra_names(&mut self, names: &[&str]) {
        if let Some(tr) = self.trace.as_mut() {
            tr.extra_names(names);
        }
    }
    fn record_extra(&mut self, values: &[f64]) {
        if let Some(tr) = self.trace.as_mut() {
            tr.record_extra(values);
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
/// `None` if `cancel` was raised while it ran (the sample did not finish).
pub fn run_one(plant: &dyn PlantModel, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, metrics: RunMetrics, cancel: &AtomicBool) -> Option<RunOutcome> {
    run_with(metrics, cancel, |progress, m| simulate_into(plant, controller, x0, opts, progress, m))
}

/// [`run_one`] on the test rig through its two-workstation loop ([`crate::sim::rig_loop`]).
pub fn run_one_rig(
    plant: &crate::model::rig::RigPlant,
    controller: &dyn Controller,
    x0: &[f64],
    opts: &SimOptions,
    rig: &crate::sim::rig_loop::RigLoopConfig,
    metrics: RunMetrics,
    cancel: &AtomicBool,
) -> Option<RunOutcome> {
    run_with(metrics, cancel, |progress, m| crate::sim::rig_loop::simulate_rig_into(plant, controller, x0, opts, rig, progress, m))
}

fn run_with(mut metrics: RunMetrics, cancel: &AtomicBool, sim: impl FnOnce(&mut dyn FnMut(f64) -> bool, &mut RunMetrics) -> Result<()>) -> Option<RunOutcome> {
    let start = Instant::now();
    let mut progress = |_f: f64| !cancel.load(Ordering::Relaxed);
    let res = sim(&mut progress, &mut metrics);
    let wall_time = start.elapsed().as_secs_f64();
    let (status, reason, stopped_at) = match res {
        Err(Error::Interrupted { .. }) if cancel.load(Ordering::Relaxed) => return None,
        Err(e) if metrics.is_empty() => (Status::Failed, Some(e.to_string()), None),
        Err(e) => {
            let t = match &e {
                Error::Simulation { t, .. } => Some(*t),
                _ => Some(metrics.t_last),
            };
            let status = if metrics.diverged { Status::Diverged } else { Status::Stopped };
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

/// Shared state of a running batch: finished-sample counter and cancel flag.
#[derive(Debug, Default)]
pub struct BatchControl {
    /// Samples finished so far (including failed ones).
    pub done: AtomicUsize,
    /// Raise to stop: samples not yet started are skipped, running ones are interrupted.
    pub cancel: AtomicBool,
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
                if control.cancel.load(Ordering::Relaxed) {
                    return None;
                }
                let out = job(i);
                if out.is_some() {
                    control.done.fetch_add(1, Ordering::Relaxed);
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
            if control.cancel.load(Ordering::Relaxed) {
                return;
            }
            if let Some(r) = job(i, j) {
                control.done.fetch_add(1, Ordering::Relaxed);
                out.lock().unwrap_or_else(|e| e.into_inner()).push((i, r));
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
    use crate::sim::sampled::simulate;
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
            xc_method: Default::default(),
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
        let out = run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &segs, None), &AtomicBool::new(false)).unwrap();
        assert_eq!(out.status, Status::Ok);
        let m = &out.metrics;
        let nt = tr.len();
        assert_eq!(get(m, "samples") as usize, nt);
        assert_eq!(tr.t[nt - 1], planned_end(&opts));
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
        assert!(out.trajectory.is_none());
    }

    #[test]
    fn divergence_limit_stops_with_a_reason() {
        let (plant, ctrl, x0, opts) = setup(0.2, 30.0);
        let out = run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], Some(1e-6)), &AtomicBool::new(false)).unwrap();
        assert_eq!(out.status, Status::Diverged);
        assert!(out.reason.unwrap().contains("exceeds the limit"));
        assert!(get(&out.metrics, "steady_state.position_error_mm").is_nan());
    }

    #[test]
    fn parallel_results_do_not_depend_on_threads_and_cancel_skips() {
        let (plant, _, x0, opts) = setup(0.05, 30.0);
        let job = |i: usize| {
            let ctrl = Proportional::new(&plant, 10.0 + i as f64, Vector3::new(1.15, -0.35, 0.0)).unwrap();
            run_one(&plant, &ctrl, &x0, &opts, RunMetrics::new(&plant, &opts, &[], None), &AtomicBool::new(false)).map(|o| get(&o.metrics, "max_abs_error.y"))
        };
        let c1 = BatchControl::default();
        let a = run_parallel(6, 1, &c1, job).unwrap();
        let c2 = BatchControl::default();
        let b = run_parallel(6, 2, &c2, job).unwrap();
        assert_eq!(a, b);
        assert_eq!(c2.done.load(Ordering::Relaxed), 6);
        let c3 = BatchControl::default();
        c3.cancel.store(true, Ordering::Relaxed);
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
}
