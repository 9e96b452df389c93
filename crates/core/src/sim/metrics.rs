//! Scalar metrics of a run: the only implementation (the Python package reads them).
//!
//! [`RunMetrics`] folds the recorded samples of a run into a fixed handful of
//! sums, maxima and last values (and the same per reporting segment of the
//! reference). It works in two modes:
//! - **streaming** ([`RunMetrics::new`], a [`Recorder`] for Monte-Carlo
//!   batches): the memory of a run does not depend on its length; the windows
//!   end at the [`planned_end`] of the run, and the steady-state (tail) values
//!   of windows a run did not finish are NaN;
//! - **single run** ([`run_metrics`], from the finished channels of a
//!   [`Trajectory`] or the arrays of a result): the windows end at the last
//!   recorded sample, a segment without samples is left out, and the sums of
//!   the per-sample position and angle errors keep their terms and add them
//!   pairwise exactly as NumPy's `sum`/`mean` does, so the values are the ones
//!   the Python package reported from the channels to the last bit.
//!
//! Windows: the steady state is the last 10 % of the run (of what was recorded,
//! `t ≥ t_end − 0.1 (t_end − t_0)`), a segment's steady state the last 10 % of
//! the segment (or its sample nearest to the segment's end, if the segment has
//! one there); a segment is `[t0, t1)`, the last one `[t0, t1]`.

use crate::control::Controller;
use crate::error::{Error, Result};
use crate::model::PlantModel;
use crate::config::SimOptions;
use crate::sim::estimate_metrics::{estimate_metrics, EstimateSums};
use crate::sim::sampled::{RecordSample, Recorder, Trajectory};
use crate::MAX_CYL;

/// Fraction of a window taken as its steady state.
const TAIL_FRACTION: f64 = 0.1;
/// |u| within this of u_max counts as saturated.
const SAT_TOL: f64 = 1e-9;

/// Time of the last recorded sample of a run that completes: records are
/// taken at k·period for k = 0, record_every, 2·record_every, … ≤ n_samples.
pub fn planned_end(opts: &SimOptions) -> f64 {
    let n_samples = (opts.duration / opts.period).round().max(1.0) as usize;
    let every = opts.record_every.max(1);
    ((n_samples / every) * every) as f64 * opts.period
}

/// A sum of the terms of a window: running (streaming) or, for a single run,
/// the terms kept and added pairwise like NumPy's `add.reduce` of a 1-d array.
#[derive(Debug, Clone)]
enum Sum {
    Running(f64),
    Terms(Vec<f64>),
}

impl Sum {
    fn new(keep_terms: bool) -> Self {
        if keep_terms {
            Sum::Terms(Vec::new())
        } else {
            Sum::Running(0.0)
        }
    }
    fn add(&mut self, v: f64) {
        match self {
            Sum::Running(s) => *s += v,
            Sum::Terms(t) => t.push(v),
        }
    }
    fn total(&self) -> f64 {
        match self {
            Sum::Running(s) => *s,
            Sum::Terms(t) => pairwise_sum(t),
        }
    }
}

/// NumPy's pairwise summation (blocks of 128 with eight accumulators).
fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        a.iter().fold(0.0, |s, v| s + v)
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&a[..8]);
        let full = n - n % 8;
        for chunk in a[8..full].chunks_exact(8) {
            for (rj, v) in r.iter_mut().zip(chunk) {
                *rj += v;
            }
        }
        let res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        a[full..].iter().fold(res, |s, v| s + v)
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise_sum(&a[..half]) + pairwise_sum(&a[half..])
    }
}

/// Max and mean-square of the position error (mm) and angle error (mrad) over a window.
#[derive(Debug, Clone)]
struct ErrStats {
    n: usize,
    max_pos: f64,
    sum_pos2: Sum,
    max_ang: f64,
    sum_ang2: Sum,
}

impl ErrStats {
    fn new(keep_terms: bool) -> Self {
        ErrStats { n: 0, max_pos: 0.0, sum_pos2: Sum::new(keep_terms), max_ang: 0.0, sum_ang2: Sum::new(keep_terms) }
    }
    fn push(&mut self, pos_mm: f64, ang_mrad: f64) {
        self.n += 1;
        self.max_pos = self.max_pos.max(pos_mm);
        self.max_ang = self.max_ang.max(ang_mrad);
        self.sum_pos2.add(pos_mm * pos_mm);
        self.sum_ang2.add(ang_mrad * ang_mrad);
    }
    fn emit(&self, prefix: &str, out: &mut Vec<(String, f64)>) {
        let (max_p, rms_p, max_a, rms_a) = if self.n == 0 {
            (f64::NAN, f64::NAN, f64::NAN, f64::NAN)
        } else {
            let n = self.n as f64;
            (self.max_pos, (self.sum_pos2.total() / n).sqrt(), self.max_ang, (self.sum_ang2.total() / n).sqrt())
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
    tail_sum_pos: Sum,
    /// The sample nearest to t1 (first of ties), in case the tail holds none:
    /// (distance, inside the segment, |e_xy| in m).
    nearest: (f64, bool, f64),
}

/// One recorded sample, as the metrics see it.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Time (s).
    pub t: f64,
    /// Tracking error e = X − X^d (7.1).
    pub e: [f64; 3],
    /// Internal force F_int.
    pub f_int: [f64; 3],
    /// Vertical contact force of each robot (N).
    pub lift: &'a [f64],
    /// Held valve inputs (V).
    pub u: &'a [f64],
    /// Blind-side chamber pressures (Pa).
    pub p_in: &'a [f64],
    /// Rod-side chamber pressures (Pa).
    pub p_out: &'a [f64],
    /// The plant's dry friction F_fc per cylinder (N); empty without LuGre.
    pub f_fc: &'a [f64],
    /// The controller's estimate F̂_fc (N); empty when it has none.
    pub f_fc_hat: &'a [f64],
}

/// Scalar metrics of one run (see the module docs); in streaming mode also a [`Recorder`].
#[derive(Debug, Clone)]
pub struct RunMetrics {
    n_robots: usize,
    u_max: f64,
    t_end: f64,
    tail_from: f64,
    /// Single-run mode: the windows end at the last sample, empty segments are left out.
    single: bool,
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
    tail_sum_pos: Sum,
    tail_sum_ang: Sum,
    tail_max_pos: f64,
    tail_sum_fint: [f64; 3],
    tail_sum_lift: Vec<f64>,
    fint_max_abs: [f64; 3],
    lift_last: Vec<f64>,
    lift_buf: Vec<f64>,
    peak_u: f64,
    sat_time: Sum,
    prev_sat: Option<(f64, bool)>,
    p_min: f64,
    p_max: f64,
    steps: (usize, usize),
    /// F̂_fc against F_fc ([`crate::sim::estimate_metrics`]).
    estimate: EstimateSums,
    stopped: Option<(f64, String)>,
    diverged: bool,
    /// The full trajectory, when traces are asked for.
    pub trace: Option<Trajectory>,
}

impl RunMetrics {
    /// Streaming metrics of a run of `opts` on `plant`, with reporting `segments` (t0, t1, label)
    /// clipped to [`planned_end`]; `max_position_error` (m) stops the run as diverged when exceeded.
    pub fn new(plant: &dyn PlantModel, opts: &SimOptions, segments: &[(f64, f64, String)], max_position_error: Option<f64>) -> Self {
        // the run starts at t = 0
        let mut m = Self::with_windows(plant.n_robots(), plant.u_max(), 0.0, planned_end(opts), segments, false);
        m.max_position_error = max_position_error;
        m
    }

    /// Metrics whose windows span [t0, t_end]; `single`: the single-run mode of the module docs.
    fn with_windows(n: usize, u_max: f64, t0: f64, t_end: f64, segments: &[(f64, f64, String)], single: bool) -> Self {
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
                    stats: ErrStats::new(single),
                    tail_n: 0,
                    tail_sum_pos: Sum::new(single),
                    nearest: (f64::INFINITY, false, f64::NAN),
                }
            })
            .filter(|s| s.t1 > s.t0)
            .collect();
        RunMetrics {
            n_robots: n,
            u_max,
            t_end,
            tail_from: t_end - TAIL_FRACTION * (t_end - t0),
            single,
            max_position_error: None,
            segments,
            n: 0,
            t_first: f64::NAN,
            t_last: f64::NAN,
            e_max_abs: [0.0; 3],
            e_sum2: [0.0; 3],
            e_last: [f64::NAN; 3],
            whole: ErrStats::new(single),
            tail_n: 0,
            tail_sum_pos: Sum::new(single),
            tail_sum_ang: Sum::new(single),
            tail_max_pos: 0.0,
            tail_sum_fint: [0.0; 3],
            tail_sum_lift: vec![0.0; n],
            fint_max_abs: [0.0; 3],
            lift_last: vec![f64::NAN; n],
            lift_buf: vec![0.0; n],
            peak_u: 0.0,
            sat_time: Sum::new(single),
            prev_sat: None,
            p_min: f64::INFINITY,
            p_max: f64::NEG_INFINITY,
            steps: (0, 0),
            estimate: EstimateSums::default(),
            stopped: None,
            diverged: false,
            trace: None,
        }
    }

    /// Keep the full trajectory as well (refused, naming `record_every`, when it would not fit in
    /// memory: [`Trajectory::for_run`]).
    pub fn with_trace(mut self, plant: &dyn PlantModel, controller: &dyn Controller, opts: &SimOptions) -> Result<Self> {
        self.trace = Some(Trajectory::for_run(plant, controller, opts)?);
        Ok(self)
    }

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Time of the last recorded sample (NaN before the first).
    pub fn t_last(&self) -> f64 {
        self.t_last
    }

    /// Whether the position-error limit stopped the run.
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// Why and when the run ended early, if it did.
    pub fn stopped(&self) -> Option<&(f64, String)> {
        self.stopped.as_ref()
    }

    /// Whether the run reached the end of its windows.
    fn complete(&self) -> bool {
        self.stopped.is_none() && !self.diverged && self.n > 0 && self.t_last >= self.t_end
    }

    /// Fold one recorded sample in; an error when it exceeds the position-error limit.
    pub fn push(&mut self, s: &Sample<'_>) -> Result<()> {
        let (t, e) = (s.t, s.e);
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
        if t >= self.tail_from && t <= self.t_end {
            self.tail_n += 1;
            self.tail_sum_pos.add(pos);
            self.tail_sum_ang.add(e[2].abs());
            self.tail_max_pos = self.tail_max_pos.max(pos_mm);
            for j in 0..3 {
                self.tail_sum_fint[j] += s.f_int[j];
            }
            for (acc, l) in self.tail_sum_lift.iter_mut().zip(s.lift) {
                *acc += l;
            }
        }
        for j in 0..3 {
            self.fint_max_abs[j] = self.fint_max_abs[j].max(s.f_int[j].abs());
        }
        for (last, l) in self.lift_last.iter_mut().zip(s.lift) {
            *last = *l;
        }
        for seg in &mut self.segments {
            let inside = t >= seg.t0 && if seg.last { t <= seg.t1 } else { t < seg.t1 };
            if inside {
                seg.stats.push(pos_mm, ang_mrad);
                if t >= seg.tail_from && t <= seg.t1 {
                    seg.tail_n += 1;
                    seg.tail_sum_pos.add(pos);
                }
            }
            let d = (t - seg.t1).abs();
            if d < seg.nearest.0 {
                seg.nearest = (d, inside, pos);
            }
        }
        let mut saturated = false;
        for &v in s.u {
            let a = v.abs();
            self.peak_u = self.peak_u.max(a);
            saturated |= a >= self.u_max - SAT_TOL;
        }
        if let Some((tp, sp)) = self.prev_sat {
            // the saturated share of the interval since the previous sample (0 if it was not)
            self.sat_time.add(if sp { t - tp } else { 0.0 });
        }
        self.prev_sat = Some((t, saturated));
        for &p in s.p_in.iter().chain(s.p_out) {
            self.p_min = self.p_min.min(p);
            self.p_max = self.p_max.max(p);
        }
        self.estimate.push(s.f_fc, s.f_fc_hat);
        if let Some(limit) = self.max_position_error {
            if pos > limit {
                self.diverged = true;
                return Err(Error::Simulation { t, message: format!("diverged: position error {pos_mm:.3} mm exceeds the limit {:.3} mm", limit * 1e3) });
            }
        }
        Ok(())
    }
}

impl RunMetrics {
    /// The metrics as (name, value) pairs, named like the flattened Python metrics dict
    /// (`max_abs_error.x`, `error.rms_position_error_mm`, `segments.<label>.max_position_error_mm`,
    /// `steady_internal_force.fx`, …); missing values are NaN. A single run's segments also
    /// give their `t0` and `t1`.
    pub fn values(&self, wall_time: f64) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = Vec::with_capacity(64 + 7 * self.segments.len());
        let nan = f64::NAN;
        let any = self.n > 0;
        let complete = self.complete();
        let duration = if any { self.t_last - self.t_first } else { nan };
        out.push(("duration".into(), duration));
        out.push(("samples".into(), self.n as f64));
        let nf = self.n as f64;
        let xyz = ["x", "y", "psi"];
        for (j, c) in xyz.iter().enumerate() {
            out.push((format!("max_abs_error.{c}"), if any { self.e_max_abs[j] } else { nan }));
        }
        for (j, c) in xyz.iter().enumerate() {
            out.push((format!("rms_error.{c}"), if any { (self.e_sum2[j] / nf).sqrt() } else { nan }));
        }
        for (j, c) in xyz.iter().enumerate() {
            out.push((format!("final_abs_error.{c}"), self.e_last[j].abs()));
        }
        self.whole.emit("error.", &mut out);
        let tail = complete && self.tail_n > 0;
        let tn = self.tail_n as f64;
        out.push(("steady_state.position_error_mm".into(), if tail { self.tail_sum_pos.total() / tn * 1e3 } else { nan }));
        out.push(("steady_state.angle_error_mrad".into(), if tail { self.tail_sum_ang.total() / tn * 1e3 } else { nan }));
        out.push(("steady_state.max_position_error_mm".into(), if tail { self.tail_max_pos } else { nan }));
        for s in &self.segments {
            if self.single && s.stats.n == 0 {
                continue;
            }
            let prefix = format!("segments.{}.", s.label);
            if self.single {
                out.push((format!("{prefix}t0"), s.t0));
                out.push((format!("{prefix}t1"), s.t1));
            }
            s.stats.emit(&prefix, &mut out);
            let finished = complete || (!s.last && self.n > 0 && self.t_last >= s.t1);
            let steady = if !finished || s.stats.n == 0 {
                nan
            } else if s.tail_n > 0 {
                s.tail_sum_pos.total() / s.tail_n as f64 * 1e3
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
        let sat = if any { self.sat_time.total() } else { nan };
        out.push(("saturation_time".into(), sat));
        out.push(("saturation_fraction".into(), if duration > 0.0 { sat / duration } else { nan }));
        out.push(("p_min".into(), if any { self.p_min } else { nan }));
        out.push(("p_max".into(), if any { self.p_max } else { nan }));
        out.push(("steps_accepted".into(), self.steps.0 as f64));
        out.push(("steps_rejected".into(), self.steps.1 as f64));
        out.push(("wall_time".into(), wall_time));
        let rtf = if wall_time > 0.0 && any { duration / wall_time } else { nan };
        out.push(("real_time_factor".into(), rtf));
        self.estimate.emit(&mut out);
        out
    }
}

/// The last `w` values of a channel (its last row), empty for an empty channel.
fn last_row(v: &[f64], w: usize) -> &[f64] {
    &v[v.len().saturating_sub(w)..]
}

impl Recorder for RunMetrics {
    fn record(&mut self, plant: &dyn PlantModel, rs: &RecordSample<'_>) -> Result<()> {
        let (t, xd, y, u) = (rs.t, rs.x_d, rs.y, rs.u);
        if let Some(mut tr) = self.trace.take() {
            // the trace has just computed this sample's outputs: fold its row, do not evaluate them again
            let res = tr.record(plant, rs).and_then(|()| {
                let (n, nc) = (plant.n_robots(), plant.n_cyl());
                let last = |v: &[f64], w: usize| v.len() - w;
                let (e, f) = (&tr.error[last(&tr.error, 3)..], &tr.f_int[last(&tr.f_int, 3)..]);
                let sample = Sample {
                    t,
                    e: [e[0], e[1], e[2]],
                    f_int: [f[0], f[1], f[2]],
                    lift: &tr.lift[last(&tr.lift, n)..],
                    u: &u[..nc],
                    p_in: &tr.p_in[last(&tr.p_in, nc)..],
                    p_out: &tr.p_out[last(&tr.p_out, nc)..],
                    f_fc: last_row(&tr.f_fc, nc),
                    f_fc_hat: last_row(&tr.f_fc_hat, nc),
                };
                self.push(&sample)
            });
            self.trace = Some(tr);
            return res;
        }
        let ns = plant.n_states();
        let nc = plant.n_cyl();
        let x = &y[..ns];
        let o = plant.outputs_at(x, u).map_err(|e| match e {
            e @ Error::Simulation { .. } => e,
            other => Error::Simulation { t, message: other.to_string() },
        })?;
        let pose = plant.pose(x);
        let e = [pose[0] - xd[0], pose[1] - xd[1], pose[2] - xd[2]]; // e = X − X^d (7.1)
        let mut lift = std::mem::take(&mut self.lift_buf);
        for (l, f) in lift.iter_mut().zip(&o.f_c[..self.n_robots]) {
            *l = f[1];
        }
        let (pi, po) = plant.pressure_offsets();
        let f_int = [o.f_int[0], o.f_int[1], o.f_int[2]];
        let mut est = [0.0; MAX_CYL];
        let (f_fc, f_fc_hat): (&[f64], &[f64]) = match &o.f_fc {
            Some(f) if rs.friction_estimate(ns, &o.xd_piston[..nc], &mut est[..nc]) => (&f[..nc], &est[..nc]),
            _ => (&[], &[]),
        };
        let res = self.push(&Sample { t, e, f_int, lift: &lift, u: &u[..nc], p_in: &x[pi..pi + nc], p_out: &x[po..po + nc], f_fc, f_fc_hat });
        self.lift_buf = lift;
        res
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

/// The recorded channels a single run's metrics are computed from, row-major with `t.len()`
/// rows; the width of each is its length / rows (an empty channel: width 0).
#[derive(Debug, Clone, Copy)]
pub struct Channels<'a> {
    /// Sample times (s).
    pub t: &'a [f64],
    /// Tracking error e (n_t × 3).
    pub error: &'a [f64],
    /// Internal force F_int (n_t × 3).
    pub f_int: &'a [f64],
    /// Vertical contact force of each robot (n_t × n_robots).
    pub lift: &'a [f64],
    /// Held valve inputs (n_t × n_cyl).
    pub u: &'a [f64],
    /// Blind-side chamber pressures (n_t × n_cyl).
    pub p_in: &'a [f64],
    /// Rod-side chamber pressures (n_t × n_cyl).
    pub p_out: &'a [f64],
    /// The plant's dry friction F_fc (n_t × n_cyl); empty without LuGre.
    pub f_fc: &'a [f64],
    /// The controller's estimate F̂_fc (n_t × n_cyl); empty when it has none.
    pub f_fc_hat: &'a [f64],
}

impl<'a> From<&'a Trajectory> for Channels<'a> {
    fn from(tr: &'a Trajectory) -> Self {
        Channels { t: &tr.t, error: &tr.error, f_int: &tr.f_int, lift: &tr.lift, u: &tr.u, p_in: &tr.p_in, p_out: &tr.p_out, f_fc: &tr.f_fc, f_fc_hat: &tr.f_fc_hat }
    }
}

/// The metrics of a finished single run (the single-run mode of the module docs) from its
/// channels, with the valve limit `u_max`, the reference's reporting `segments` (t0, t1, label)
/// and the run's wall time (s); named as in [`RunMetrics::values`]. Empty without samples.
pub fn run_metrics(ch: &Channels<'_>, u_max: f64, segments: &[(f64, f64, String)], steps: (usize, usize), wall_time: f64) -> Result<Vec<(String, f64)>> {
    let nt = ch.t.len();
    if nt == 0 {
        return Ok(Vec::new());
    }
    let width = |v: &[f64], name: &str| -> Result<usize> {
        if !v.len().is_multiple_of(nt) {
            return Err(Error::config(name, format!("{} values are not {nt} rows", v.len())));
        }
        Ok(v.len() / nt)
    };
    let (we, wf) = (width(ch.error, "e")?, width(ch.f_int, "F_int")?);
    let (wl, wu, wp, wq) = (width(ch.lift, "lift")?, width(ch.u, "u")?, width(ch.p_in, "p_in")?, width(ch.p_out, "p_out")?);
    let three = |v: &[f64], w: usize, r: usize| -> [f64; 3] { [0, 1, 2].map(|j| if j < w { v[r * w + j] } else { 0.0 }) };
    let (t0, t_end) = (ch.t[0], ch.t[nt - 1]);
    let mut m = RunMetrics::with_windows(wl, u_max, t0, t_end, segments, true);
    for r in 0..nt {
        m.push(&Sample {
            t: ch.t[r],
            e: three(ch.error, we, r),
            f_int: three(ch.f_int, wf, r),
            lift: &ch.lift[r * wl..(r + 1) * wl],
            u: &ch.u[r * wu..(r + 1) * wu],
            p_in: &ch.p_in[r * wp..(r + 1) * wp],
            p_out: &ch.p_out[r * wq..(r + 1) * wq],
            // F̂_fc against F_fc from the whole channels below (two passes, as NumPy)
            f_fc: &[],
            f_fc_hat: &[],
        })?;
    }
    m.steps = steps;
    let mut out = m.values(wall_time);
    if !ch.f_fc.is_empty() && !ch.f_fc_hat.is_empty() {
        let (wa, wb) = (width(ch.f_fc, "F_fc")?, width(ch.f_fc_hat, "F_fc_hat")?);
        if wa != wb {
            return Err(Error::config("F_fc_hat", format!("{wb} columns, F_fc has {wa}")));
        }
        estimate_metrics(ch.f_fc, ch.f_fc_hat, wa, &mut out);
    }
    Ok(out)
}
