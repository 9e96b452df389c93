//! Monte-Carlo batches from Python (`cohydra.montecarlo`).
//!
//! `BatchRun(workers, traces, cancel=None)` starts a background thread that holds no GIL
//! and runs samples on a rayon pool of `workers` threads (0: one per core) as
//! they are queued with `submit(index, …)` (so Python can prepare the next
//! samples while the first ones run). Python polls `done()` for a progress
//! bar and `take()` for the samples finished since the last call (to write them
//! out as they complete), and `wait(timeout)` blocks (GIL released) until one finishes; `cancel()` — or the `CancelToken` given, by `cancel()` or its
//! trigger after N finished samples — stops it (queued samples are skipped, running ones are
//! interrupted); `join()` closes the queue, waits with the GIL released and
//! returns `(index, dict)` for every finished sample not yet taken.
//!
//! A job is four JSON documents: the plant configuration, the controller (as
//! for `_core.simulate`, with its `nominal` configuration), the simulation
//! options, and `{"x0": "initial" | {"static": [x, y, psi], "on_ground": bool},
//! "reference": {…} | null (its reporting segments), "max_position_error": m | null}`; a rig sample adds
//! `"rig": {sensors, network_delay, object_position}` to the extras, its plant is a rig
//! configuration and it runs through the two-workstation loop (no traces: replay it instead).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use std::thread::JoinHandle;

use cohydra_core::model::rig::{RigConfig, RigPlant};
use cohydra_core::sim::batch::{run_one, run_one_rig, run_stream, BatchControl, RunMetrics, RunOutcome};
use cohydra_core::config::from_json_value;
use cohydra_core::control::reference::{Reference, ReferenceConfig};
use cohydra_core::sim::{CancelToken, RigLoopConfig};
use cohydra_core::{Plant, PlantConfig};
use nalgebra::Vector3;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

use crate::cancel::CancelToken as PyCancelToken;
use crate::sim::{build_controller, parse_options, trajectory_dict};
use crate::{guard, panic_message};

type Job = (String, String, String, String);
type Finished = Result<(), String>;
/// Finished samples not yet handed to Python, and whether the batch thread has ended; `ready` is
/// notified on either.
#[derive(Default)]
struct Queue {
    state: Mutex<(Vec<(usize, RunOutcome)>, bool)>,
    ready: Condvar,
}

impl Queue {
    fn lock(&self) -> std::sync::MutexGuard<'_, (Vec<(usize, RunOutcome)>, bool)> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
    fn push(&self, item: (usize, RunOutcome)) {
        self.lock().0.push(item);
        self.ready.notify_all();
    }
    fn end(&self) {
        self.lock().1 = true;
        self.ready.notify_all();
    }
}

type Pending = Arc<Queue>;

fn extra_x0(plant: &Plant, v: &Value) -> Result<Vec<f64>, String> {
    match v.get("x0") {
        None | Some(Value::Null) => plant.initial_state().map_err(|e| e.to_string()),
        Some(Value::String(s)) if s == "initial" => plant.initial_state().map_err(|e| e.to_string()),
        Some(Value::Object(o)) => {
            let pose: Vec<f64> = o
                .get("static")
                .and_then(Value::as_array)
                .map(|a| a.iter().filter_map(Value::as_f64).collect())
                .filter(|p: &Vec<f64>| p.len() == 3)
                .ok_or("x0.static must be 3 numbers")?;
            let on_ground = o.get("on_ground").and_then(Value::as_bool).unwrap_or(false);
            plant
                .static_state(&Vector3::new(pose[0], pose[1], pose[2]), &Vector3::zeros(), on_ground)
                .map_err(|e| e.to_string())
        }
        Some(other) => Err(format!("x0 must be \"initial\" or {{\"static\": pose}}, got {other}")),
    }
}

/// The reporting segments of the sample's reference (`"reference"` in the extras, as the
/// scenario's `[reference]`; none for a null reference), by the core's `Reference::segments`;
/// `RunMetrics::new` clips them to the run's planned end.
fn extra_segments(v: &Value) -> Result<Vec<(f64, f64, String)>, String> {
    match v.get("reference") {
        None | Some(Value::Null) => Ok(Vec::new()),
        Some(r) => {
            let cfg: ReferenceConfig = from_json_value("reference", r.clone()).map_err(|e| e.to_string())?;
            Ok(Reference::new(&cfg).map_err(|e| e.to_string())?.segments())
        }
    }
}

/// A rig sample (the extras carry `"rig": {sensors, network_delay, object_position}`): the rig plant,
/// its controller and the two-workstation loop, from the rest state.
fn run_rig_job(job: &Job, rig: &Value, traces: bool, cancel: &CancelToken) -> Option<RunOutcome> {
    let (plant_json, controller_json, options_json, extra_json) = job;
    let setup = || -> Result<_, String> {
        let cfg: RigConfig = serde_json::from_str(plant_json).map_err(|e| format!("plant: {e}"))?;
        let plant = RigPlant::new(&cfg).map_err(|e| e.to_string())?;
        let opts = parse_options(options_json).map_err(|e| e.to_string())?;
        let ctrl = crate::rig::build(&cfg, controller_json).map_err(|e| e.to_string())?;
        let loop_cfg: RigLoopConfig = serde_json::from_value(rig.clone()).map_err(|e| format!("rig: {e}"))?;
        let extra: Value = serde_json::from_str(extra_json).map_err(|e| format!("sample extras: {e}"))?;
        let segments = extra_segments(&extra)?;
        let limit = extra.get("max_position_error").and_then(Value::as_f64);
        let x0 = plant.initial_state();
        Ok((plant, opts, ctrl, loop_cfg, x0, segments, limit))
    };
    let work = || match setup() {
        Err(msg) => Some(RunOutcome::failed(msg)),
        Ok((plant, opts, ctrl, loop_cfg, x0, segments, limit)) => {
            let metrics = RunMetrics::new(&plant, &opts, &segments, limit);
            let _ = traces; // traces of rig samples: replay the sample (cohydra.replay)
            run_one_rig(&plant, ctrl.as_ref(), &x0, &opts, &loop_cfg, metrics, cancel)
        }
    };
    match catch_unwind(AssertUnwindSafe(work)) {
        Ok(out) => out,
        Err(p) => Some(RunOutcome::failed(format!("internal error (panic): {}", panic_message(p.as_ref())))),
    }
}

/// Build and run one sample; every failure becomes a `failed` outcome naming its cause.
fn run_job(job: &Job, traces: bool, cancel: &CancelToken) -> Option<RunOutcome> {
    let (plant_json, controller_json, options_json, extra_json) = job;
    if let Ok(extra) = serde_json::from_str::<Value>(extra_json) {
        if let Some(rig) = extra.get("rig") {
            return run_rig_job(job, rig, traces, cancel);
        }
    }
    let setup = || -> Result<_, String> {
        let cfg = PlantConfig::from_json_str(plant_json).map_err(|e| e.to_string())?;
        let plant = Plant::new(&cfg).map_err(|e| e.to_string())?;
        let opts = parse_options(options_json).map_err(|e| e.to_string())?;
        let ctrl = build_controller(&plant, controller_json).map_err(|e| e.to_string())?;
        let extra: Value = serde_json::from_str(extra_json).map_err(|e| format!("sample extras: {e}"))?;
        let x0 = extra_x0(&plant, &extra)?;
        let segments = extra_segments(&extra)?;
        let limit = extra.get("max_position_error").and_then(Value::as_f64);
        Ok((plant, opts, ctrl, x0, segments, limit))
    };
    let work = || match setup() {
        Err(msg) => Some(RunOutcome::failed(msg)),
        Ok((plant, opts, ctrl, x0, segments, limit)) => {
            let mut metrics = RunMetrics::new(&plant, &opts, &segments, limit);
            if traces {
                metrics = match metrics.with_trace(&plant, ctrl.as_ref(), &opts) {
                    Ok(m) => m,
                    Err(e) => return Some(RunOutcome::failed(e.to_string())),
                };
            }
            run_one(&plant, ctrl.as_ref(), &x0, &opts, metrics, cancel)
        }
    };
    match catch_unwind(AssertUnwindSafe(work)) {
        Ok(out) => out,
        Err(p) => Some(RunOutcome::failed(format!("internal error (panic): {}", panic_message(p.as_ref())))),
    }
}

/// A batch of closed-loop runs in a background thread (see the module docs).
#[pyclass(frozen, module = "cohydra._core")]
struct BatchRun {
    control: Arc<BatchControl>,
    pending: Pending,
    sender: Mutex<Option<Sender<(usize, Job)>>>,
    submitted: AtomicUsize,
    handle: Mutex<Option<JoinHandle<Finished>>>,
}

#[pymethods]
impl BatchRun {
    /// Start the batch thread with `workers` threads (0: one per core); `traces` keeps full trajectories;
    /// `cancel` (a `CancelToken`) stops the batch when cancelled (default: a token of its own).
    #[new]
    #[pyo3(signature = (workers=0, traces=false, cancel=None))]
    fn new(workers: usize, traces: bool, cancel: Option<PyRef<'_, PyCancelToken>>) -> PyResult<Self> {
        guard(|| {
            let token = cancel.map_or_else(|| Arc::new(CancelToken::new()), |c| Arc::clone(&c.inner));
            let control = Arc::new(BatchControl::with_token(token));
            let pending: Pending = Arc::default();
            let (ctl, out) = (Arc::clone(&control), Arc::clone(&pending));
            let (tx, rx) = channel::<(usize, Job)>();
            let handle = std::thread::Builder::new()
                .name("cohydra-batch".into())
                .spawn(move || {
                    // a finished sample goes to `pending` before it is counted, so `take()` after `done()` sees it
                    let job = |i: usize, job: Job| run_job(&job, traces, &ctl.cancel).map(|o| out.push((i, o)));
                    let res = run_stream(rx, workers, &ctl, job).map(|_| ()).map_err(|e| e.to_string());
                    out.end();
                    res
                })
                .map_err(|e| PyRuntimeError::new_err(format!("cannot start the batch thread: {e}")))?;
            Ok(BatchRun { control, pending, sender: Mutex::new(Some(tx)), submitted: AtomicUsize::new(0), handle: Mutex::new(Some(handle)) })
        })
    }

    /// `[(index, dict), …]` of the samples finished since the last `take()` (or since the start), sorted by index.
    fn take<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard(|| outcomes_list(py, std::mem::take(&mut self.pending.lock().0)))
    }

    /// Block, with the GIL released, until `at_least` finished samples are waiting for `take()`, the
    /// batch thread has ended, or `timeout` seconds have passed (instead of polling with sleeps, which
    /// kept the end of a study waiting up to a poll interval). Returns whether a sample is waiting.
    /// A caller with work queued waits for several samples and handles them in a burst: woken once a
    /// sample, its thread spends more CPU a sample (`benches/calling_thread.py` measures both).
    #[pyo3(signature = (timeout, at_least=1))]
    fn wait(&self, py: Python<'_>, timeout: f64, at_least: usize) -> PyResult<bool> {
        guard(|| {
            let dur = Duration::try_from_secs_f64(timeout.max(0.0)).unwrap_or(Duration::MAX);
            let n = at_least.max(1);
            Ok(py.detach(|| {
                let g = self.pending.lock();
                let (g, _) = self.pending.ready.wait_timeout_while(g, dur, |s| s.0.len() < n && !s.1).unwrap_or_else(|e| e.into_inner());
                !g.0.is_empty()
            }))
        })
    }

    /// Queue sample `index` (its four JSON documents); it starts as soon as a thread is free.
    fn submit(&self, index: usize, plant: String, controller: String, options: String, extra: String) -> PyResult<()> {
        guard(|| {
            let guard = self.sender.lock().unwrap();
            let tx = guard.as_ref().ok_or_else(|| PyRuntimeError::new_err("the batch is closed"))?;
            tx.send((index, (plant, controller, options, extra))).map_err(|_| PyRuntimeError::new_err("the batch thread has ended"))?;
            self.submitted.fetch_add(1, Ordering::Relaxed);
            Ok(())
        })
    }

    /// A sample was refused before it could be queued (the caller found it invalid; its row is the
    /// caller's): count it as queued and finished, so `done()` and the token's sample trigger count every finished sample
    /// in one place (a second count kept by the caller would race this one).
    fn submit_refused(&self) -> PyResult<()> {
        guard(|| {
            self.submitted.fetch_add(1, Ordering::Relaxed);
            self.control.finished_outside(1);
            Ok(())
        })
    }

    /// No more samples: the batch ends when the queued ones are done.
    fn close(&self) -> PyResult<()> {
        guard(|| {
            self.sender.lock().unwrap().take();
            Ok(())
        })
    }

    /// Samples finished so far.
    fn done(&self) -> PyResult<usize> {
        guard(|| Ok(self.control.done.load(Ordering::Relaxed)))
    }

    /// Samples queued so far.
    fn submitted(&self) -> PyResult<usize> {
        guard(|| Ok(self.submitted.load(Ordering::Relaxed)))
    }

    /// Whether the batch thread has ended (closed and all samples done, or cancelled and closed).
    fn finished(&self) -> PyResult<bool> {
        guard(|| Ok(self.handle.lock().unwrap().as_ref().is_none_or(|h| h.is_finished())))
    }

    /// Stop: queued samples are skipped, running ones interrupted; also closes the queue.
    fn cancel(&self) -> PyResult<()> {
        guard(|| {
            self.control.cancel.cancel();
            self.close()
        })
    }

    /// Close the queue, wait for the batch (GIL released) and return `[(index, dict), …]` for the
    /// samples that finished and were not taken by `take()`, sorted by index.
    fn join<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard(|| {
            self.close()?;
            let handle = self.handle.lock().unwrap().take().ok_or_else(|| PyRuntimeError::new_err("the batch was already joined"))?;
            let res = py.detach(|| handle.join());
            match res {
                Ok(Ok(())) => {}
                Ok(Err(msg)) => return Err(PyRuntimeError::new_err(msg)),
                Err(_) => return Err(PyRuntimeError::new_err("the batch thread panicked")),
            };
            self.take(py)
        })
    }
}

impl Drop for BatchRun {
    fn drop(&mut self) {
        self.control.cancel.cancel();
        if let Ok(mut s) = self.sender.lock() {
            s.take();
        }
    }
}

/// The Python list of finished samples, sorted by index.
fn outcomes_list<'py>(py: Python<'py>, mut outcomes: Vec<(usize, RunOutcome)>) -> PyResult<Bound<'py, PyList>> {
    outcomes.sort_by_key(|(i, _)| *i);
    let out = PyList::empty(py);
    for (i, o) in outcomes {
        out.append((i, outcome_dict(py, o)?))?;
    }
    Ok(out)
}

fn outcome_dict<'py>(py: Python<'py>, o: RunOutcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("status", o.status.as_str())?;
    d.set_item("reason", o.reason)?;
    d.set_item("stopped_at", o.stopped_at)?;
    d.set_item("wall_time", o.wall_time)?;
    let m = PyDict::new(py);
    for (k, v) in o.metrics {
        m.set_item(k, v)?;
    }
    d.set_item("metrics", m)?;
    match o.trajectory {
        Some(tr) => d.set_item("trace", trajectory_dict(py, tr, o.wall_time)?)?,
        None => d.set_item("trace", py.None())?,
    }
    Ok(d)
}

/// Register the class of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<BatchRun>()
}
