//! Closed-loop simulation from Python: built-in controllers (configured by
//! JSON), Python controllers (a callable driving the same loop), reference
//! trajectories.

use std::sync::{Arc, Mutex};

use cohydra_core::config::from_json_value;
use cohydra_core::control::spec::{planar_controller, regulating_controller};
use cohydra_core::control::trajectory::{Reference, ReferenceConfig};
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::config::SimulationTable;
use cohydra_core::sim::{describe_metric, run_metrics as core_run_metrics, simulate as core_simulate, Channels, SimOptions, Trajectory};
use cohydra_core::model::PlantModel;
use cohydra_core::{Error, Plant};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::guard;
use crate::cancel::CancelToken;
use crate::{arr1, arr2, arr3, config_err, py_err, RsPlant};

pub(crate) fn parse_options(text: &str) -> PyResult<SimOptions> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err("options", e.to_string()))?;
    let table: SimulationTable = from_value("", v)?;
    table.to_options().map_err(py_err)
}

/// Deserialize a JSON object into a core settings struct, naming bad fields `prefix.<path>`.
pub(crate) fn from_value<T: DeserializeOwned>(prefix: &str, v: Value) -> PyResult<T> {
    from_json_value(prefix, v).map_err(py_err)
}

/// Build a built-in controller from its JSON description (`cohydra_core::control::spec`).
pub(crate) fn build_controller(plant: &Plant, text: &str) -> PyResult<Box<dyn Controller>> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err("controller", e.to_string()))?;
    planar_controller(plant, &v).map_err(py_err)
}

/// The result dict of a run: every channel the core recorded, as NumPy arrays (nt rows), and the run's statistics.
pub(crate) fn trajectory_dict<'py>(py: Python<'py>, tr: Trajectory, wall: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (ns, nc, n, nx) = (tr.n_states, tr.n_cyl, tr.n_robots, tr.n_xc);
    let nt = tr.len();
    let ne = tr.extra_names.len();
    for (j, name) in tr.extra_names.iter().enumerate() {
        let v: Vec<f64> = (0..nt).map(|r| tr.extra[r * ne + j]).collect();
        d.set_item(name.as_str(), arr1(py, v))?;
    }
    d.set_item("steps_accepted", tr.steps.0)?;
    d.set_item("steps_rejected", tr.steps.1)?;
    d.set_item("wall_time", wall)?;
    match &tr.stopped {
        Some((t, why)) => {
            d.set_item("stopped_at", *t)?;
            d.set_item("stopped_reason", why.clone())?;
        }
        None => {
            d.set_item("stopped_at", py.None())?;
            d.set_item("stopped_reason", py.None())?;
        }
    }
    d.set_item("xc_names", PyList::new(py, &tr.xc_names)?)?;
    if nx > 0 {
        d.set_item("xc", arr2(py, tr.xc, nx)?)?;
    } else {
        d.set_item("xc", PyArray1::<f64>::zeros(py, [0], false).reshape([nt, 0])?)?;
    }
    if !tr.f_fc.is_empty() {
        d.set_item("F_fc", arr2(py, tr.f_fc, nc)?)?;
    }
    if !tr.f_fc_hat.is_empty() {
        d.set_item("F_fc_hat", arr2(py, tr.f_fc_hat, nc)?)?;
    }
    for (name, data, width) in [
        ("X", tr.pose, 3),
        ("Xdot", tr.pose_rate, 3),
        ("p_in", tr.p_in, nc),
        ("p_out", tr.p_out, nc),
        ("z", tr.z, nc),
        ("e", tr.error, 3),
        ("lift", tr.lift, n),
        ("xdot_piston", tr.xdot_piston, nc),
        ("state", tr.state, ns),
        ("u", tr.u, nc),
        ("X_d", tr.x_d, 3),
        ("x_piston", tr.x_piston, nc),
        ("F", tr.force, nc),
        ("F_fr", tr.f_fr, nc),
        ("F_int", tr.f_int, 3),
        ("F_ext", tr.f_ext, 3),
    ] {
        d.set_item(name, arr2(py, data, width)?)?;
    }
    d.set_item("F_c", arr3(py, tr.f_c, n, 3)?)?;
    d.set_item("F_ground", arr1(py, tr.f_ground))?;
    d.set_item("t", arr1(py, tr.t))?;
    Ok(d)
}

/// The result dict of a single run ([`trajectory_dict`]) with its scalar metrics (`metrics`: (name, value)
/// pairs, `cohydra_core::sim::metrics` in single-run mode) when the caller gives the run's reference
/// (JSON, for the reporting segments); `u_max` is the plant's valve limit.
pub(crate) fn run_dict<'py>(py: Python<'py>, tr: Trajectory, wall: f64, u_max: f64, reference_json: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
    let metrics = match reference_json {
        Some(text) => Some(core_run_metrics(&(&tr).into(), u_max, &reference_from(text)?.segments(), tr.steps, wall).map_err(py_err)?),
        None => None,
    };
    let d = trajectory_dict(py, tr, wall)?;
    if let Some(m) = metrics {
        d.set_item("metrics", m)?;
    }
    Ok(d)
}

/// Run `work` (a run of `duration` s) with the GIL released, handing it a progress callback that calls
/// `progress(fraction)` (with the GIL held only for the call), checks for Ctrl-C and polls `cancel`
/// (its time trigger at the simulated time reached); Ctrl-C cancels the token too. Returns the result
/// and the wall time, or the Python error (KeyboardInterrupt, an error of the callback) that stopped it.
pub(crate) fn run_detached<T: Send>(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    cancel: Option<PyRef<'_, CancelToken>>,
    duration: f64,
    work: impl FnOnce(&mut dyn FnMut(f64) -> bool) -> T + Send,
) -> PyResult<(T, f64)> {
    let token = cancel.map(|c| Arc::clone(&c.inner));
    let mut interrupt: Option<PyErr> = None;
    let (res, wall) = py.detach(|| {
        let start = std::time::Instant::now();
        let mut cb = |f: f64| {
            let stop = Python::attach(|py| {
                let r = match &progress {
                    Some(cb) => cb.call1(py, (f,)).map(|_| ()),
                    None => Ok(()),
                }
                .and_then(|_| py.check_signals());
                r.err()
            });
            if let Some(e) = stop {
                if let Some(t) = &token {
                    t.cancel();
                }
                interrupt = Some(e);
                return false;
            }
            token.as_ref().is_none_or(|t| t.keep_going(f * duration))
        };
        let r = work(&mut cb);
        (r, start.elapsed().as_secs_f64())
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    Ok((res, wall))
}

/// Run `ctrl` on the plant with the GIL released; progress, Ctrl-C and `cancel` may stop it.
fn run<'py>(py: Python<'py>, p: &Plant, ctrl: &dyn Controller, x0: Vec<f64>, opts: SimOptions, progress: Option<Py<PyAny>>, cancel: Option<PyRef<'py, CancelToken>>) -> PyResult<(Result<Trajectory, Error>, f64)> {
    run_detached(py, progress, cancel, opts.duration, |cb| core_simulate(p, ctrl, &x0, &opts, cb))
}

/// Run the closed loop with a built-in controller.
///
/// `controller_json`: `{"type": "proportional" | "regulating" | "tracking", …}` (see `cohydra.scenario`).
/// `options_json`: `{"duration", "period", "integrator": "rk4"|"dopri5", "dt", "rtol", "atol", "h_max", "record_every", "mode": "sampled"|"continuous"}`.
/// `progress(fraction)` is called about a hundred times, with the GIL held only for the call.
/// With `reference_json` (the run's reference) the dict holds the run's `metrics` ([`run_dict`]).
/// `cancel` (a `CancelToken`) stops the run with `cohydra.Interrupted` when cancelled.
#[pyfunction]
#[pyo3(signature = (plant, x0, controller_json, options_json, progress=None, reference_json=None, cancel=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    plant: &RsPlant,
    x0: PyReadonlyArray1<'py, f64>,
    controller_json: &str,
    options_json: &str,
    progress: Option<Py<PyAny>>,
    reference_json: Option<&str>,
    cancel: Option<PyRef<'py, CancelToken>>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let x0 = x0.as_slice()?.to_vec();
        let opts = parse_options(options_json)?;
        let ctrl = build_controller(&plant.inner, controller_json)?;
        let (res, wall) = run(py, &plant.inner, ctrl.as_ref(), x0, opts, progress, cancel)?;
        run_dict(py, res.map_err(py_err)?, wall, PlantModel::u_max(&plant.inner), reference_json)
    })
}

/// A controller written in Python: `callback(measurement: dict, xc: ndarray)`
/// returns `u` or `(u, dxc)`. The measurement dict has `t`, `X`, `Xdot`, `q`,
/// `qdot` (n × 3), `x_piston`, `xdot_piston`, `p_in`, `p_out`, `p_s` and, when
/// force sensing is asked for, `F_c` (n × 3).
struct PyController {
    callback: Py<PyAny>,
    reference: Option<Py<PyAny>>,
    n_states: usize,
    xc0: Vec<f64>,
    forces: bool,
    n_cyl: usize,
    error: Mutex<Option<PyErr>>,
}

impl PyController {
    fn fail(&self, t: f64, e: PyErr) -> Error {
        let msg = e.to_string();
        *self.error.lock().unwrap() = Some(e);
        Error::Simulation { t, message: format!("the Python controller raised: {msg}") }
    }
}

fn measurement_dict<'py>(py: Python<'py>, m: &Measurement, nc: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = m.n;
    let rows = |v: &[Vector3<f64>]| -> Vec<f64> { v[..n].iter().flat_map(|q| q.iter().copied()).collect() };
    d.set_item("t", m.t)?;
    d.set_item("X", arr1(py, m.pose.as_slice().to_vec()))?;
    d.set_item("Xdot", arr1(py, m.vel.as_slice().to_vec()))?;
    d.set_item("q", arr2(py, rows(&m.q), 3)?)?;
    d.set_item("qdot", arr2(py, rows(&m.qd), 3)?)?;
    d.set_item("x_piston", arr1(py, m.x_piston[..nc].to_vec()))?;
    d.set_item("xdot_piston", arr1(py, m.xd_piston[..nc].to_vec()))?;
    d.set_item("p_in", arr1(py, m.p_in[..nc].to_vec()))?;
    d.set_item("p_out", arr1(py, m.p_out[..nc].to_vec()))?;
    d.set_item("p_s", m.p_s)?;
    if let Some(fc) = &m.f_c {
        d.set_item("F_c", arr2(py, rows(fc), 3)?)?;
    }
    Ok(d)
}

fn extract_vec(obj: &Bound<'_, PyAny>, len: usize, what: &str) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = obj.extract()?;
    if v.len() != len {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("the Python controller returned {what} of length {}, expected {len}", v.len())));
    }
    Ok(v)
}

impl Controller for PyController {
    fn n_states(&self) -> usize {
        self.n_states
    }
    fn init_state(&self, _m: &Measurement, xc: &mut [f64]) -> cohydra_core::Result<()> {
        xc.copy_from_slice(&self.xc0);
        Ok(())
    }
    fn update(&self, m: &Measurement, xc: &[f64], u: &mut [f64], dxc: &mut [f64]) -> cohydra_core::Result<()> {
        Python::attach(|py| -> PyResult<()> {
            let md = measurement_dict(py, m, self.n_cyl)?;
            let out = self.callback.call1(py, (md, arr1(py, xc.to_vec())))?;
            let out = out.bind(py);
            if self.n_states > 0 {
                let (uu, dd): (Bound<'_, PyAny>, Bound<'_, PyAny>) = out.extract()?;
                u.copy_from_slice(&extract_vec(&uu, self.n_cyl, "u")?);
                dxc.copy_from_slice(&extract_vec(&dd, self.n_states, "dxc")?);
            } else {
                u.copy_from_slice(&extract_vec(out, self.n_cyl, "u")?);
            }
            Ok(())
        })
        .map_err(|e| self.fail(m.t, e))
    }
    fn reference(&self, t: f64) -> Vector3<f64> {
        match &self.reference {
            None => Vector3::zeros(),
            Some(f) => Python::attach(|py| f.call1(py, (t,)).and_then(|v| v.extract::<Vec<f64>>(py)))
                .ok()
                .filter(|v| v.len() == 3)
                .map(|v| Vector3::new(v[0], v[1], v[2]))
                .unwrap_or_else(|| Vector3::repeat(f64::NAN)),
        }
    }
    fn needs_contact_forces(&self) -> bool {
        self.forces
    }
}

/// Run the closed loop with a controller written in Python (see `cohydra.simulate_python`).
#[pyfunction]
#[pyo3(signature = (plant, x0, callback, options_json, n_states=0, xc0=None, reference=None, contact_forces=false, progress=None, cancel=None))]
#[allow(clippy::too_many_arguments)]
fn simulate_callback<'py>(
    py: Python<'py>,
    plant: &RsPlant,
    x0: PyReadonlyArray1<'py, f64>,
    callback: Py<PyAny>,
    options_json: &str,
    n_states: usize,
    xc0: Option<Vec<f64>>,
    reference: Option<Py<PyAny>>,
    contact_forces: bool,
    progress: Option<Py<PyAny>>,
    cancel: Option<PyRef<'py, CancelToken>>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let x0 = x0.as_slice()?.to_vec();
        let opts = parse_options(options_json)?;
        let xc0 = xc0.unwrap_or_else(|| vec![0.0; n_states]);
        if xc0.len() != n_states {
            return Err(config_err("xc0", format!("needs {n_states} values")));
        }
        let ctrl = PyController { callback, reference, n_states, xc0, forces: contact_forces, n_cyl: plant.inner.n_cyl(), error: Mutex::new(None) };
        let (res, wall) = run(py, &plant.inner, &ctrl, x0, opts, progress, cancel)?;
        if let Some(e) = ctrl.error.lock().unwrap().take() {
            return Err(e);
        }
        trajectory_dict(py, res.map_err(py_err)?, wall)
    })
}

fn reference_from(text: &str) -> PyResult<Reference> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err("reference", e.to_string()))?;
    let cfg: ReferenceConfig = from_value("reference", v)?;
    Reference::new(&cfg).map_err(py_err)
}

/// Evaluate a reference trajectory: dict of x, v, a, j (n_t × 3 each).
#[pyfunction]
fn reference_eval<'py>(py: Python<'py>, reference_json: &str, t: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let r = reference_from(reference_json)?;
        let t = t.as_slice()?;
        let mut out: [Vec<f64>; 4] = Default::default();
        for &ti in t {
            let s = r.eval(ti);
            for (o, v) in out.iter_mut().zip([s.x, s.v, s.a, s.j]) {
                o.extend_from_slice(v.as_slice());
            }
        }
        let d = PyDict::new(py);
        for (name, v) in ["x", "v", "a", "j"].iter().zip(out) {
            d.set_item(*name, arr2(py, v, 3)?)?;
        }
        Ok(d)
    })
}

/// Segments of a reference for per-segment metrics: list of (t0, t1, label), clipped to `t_end`.
#[pyfunction]
fn reference_segments(reference_json: &str, t_end: f64) -> PyResult<Vec<(f64, f64, String)>> {
    guard(|| {
        let r = reference_from(reference_json)?;
        Ok(r.segments().into_iter().filter(|(t0, _, _)| *t0 < t_end).map(|(t0, t1, l)| (t0, t1.min(t_end), l)).collect())
    })
}

/// Scalar metrics of a finished run from its channels (`cohydra_core::sim::metrics`, single-run
/// mode): flattened (name, value) pairs; the arrays are row-major (`t` has the rows, an empty
/// array is a channel the run does not have), `segments` the reference's reporting intervals; with
/// `f_fc` and `f_fc_hat` (F_fc and F̂_fc, n_t × n_cyl) also the `friction_estimate.*` metrics.
#[pyfunction]
#[pyo3(signature = (t, e, f_int, lift, u, p_in, p_out, u_max, segments, wall_time, f_fc=None, f_fc_hat=None))]
#[allow(clippy::too_many_arguments)]
fn run_metrics(
    t: PyReadonlyArray1<'_, f64>,
    e: PyReadonlyArray1<'_, f64>,
    f_int: PyReadonlyArray1<'_, f64>,
    lift: PyReadonlyArray1<'_, f64>,
    u: PyReadonlyArray1<'_, f64>,
    p_in: PyReadonlyArray1<'_, f64>,
    p_out: PyReadonlyArray1<'_, f64>,
    u_max: f64,
    segments: Vec<(f64, f64, String)>,
    wall_time: f64,
    f_fc: Option<PyReadonlyArray1<'_, f64>>,
    f_fc_hat: Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Vec<(String, f64)>> {
    guard(|| {
        let (f_fc, f_fc_hat) = match (&f_fc, &f_fc_hat) {
            (Some(a), Some(b)) => (a.as_slice()?, b.as_slice()?),
            _ => (&[][..], &[][..]),
        };
        let ch = Channels { t: t.as_slice()?, error: e.as_slice()?, f_int: f_int.as_slice()?, lift: lift.as_slice()?, u: u.as_slice()?, p_in: p_in.as_slice()?, p_out: p_out.as_slice()?, f_fc, f_fc_hat };
        core_run_metrics(&ch, u_max, &segments, (0, 0), wall_time).map_err(py_err)
    })
}

/// The readable label and unit of each metric name (`cohydra_core::sim::metric_names`), `None`
/// for a name the core does not emit (a varied parameter, a status column).
#[pyfunction]
fn metric_info(names: Vec<String>) -> PyResult<Vec<Option<(String, &'static str)>>> {
    guard(|| Ok(names.iter().map(|n| describe_metric(n).map(|m| (m.label, m.unit))).collect()))
}

/// Linearize the continuous closed loop with a built-in controller at time `t`
/// and point `y` = [plant state, controller state] (exact, dual numbers).
/// Returns `A` (n × n), `names`, `eigenvalues` (complex, largest real part first).
#[pyfunction]
fn linearize<'py>(py: Python<'py>, plant: &RsPlant, controller_json: &str, y: PyReadonlyArray1<'py, f64>, t: f64) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let y = y.as_slice()?.to_vec();
        let ctrl = build_controller(&plant.inner, controller_json)?;
        let lin = py.detach(|| cohydra_core::sim::linearize(&plant.inner, ctrl.as_ref(), t, &y)).map_err(py_err)?;
        let n = lin.names.len();
        let d = PyDict::new(py);
        let rows: Vec<f64> = (0..n).flat_map(|i| (0..n).map(move |k| (i, k))).map(|(i, k)| lin.a[(i, k)]).collect();
        d.set_item("A", arr2(py, rows, n)?)?;
        d.set_item("names", PyList::new(py, &lin.names)?)?;
        d.set_item("eigenvalues_re", arr1(py, lin.eigenvalues.iter().map(|c| c.re).collect()))?;
        d.set_item("eigenvalues_im", arr1(py, lin.eigenvalues.iter().map(|c| c.im).collect()))?;
        Ok(d)
    })
}

/// Initial controller state of a built-in controller at the plant state `x` (t = 0).
#[pyfunction]
fn controller_initial_state<'py>(py: Python<'py>, plant: &RsPlant, controller_json: &str, x: PyReadonlyArray1<'py, f64>) -> PyResult<(Bound<'py, PyArray1<f64>>, Vec<String>)> {
    guard(|| {
        let x = x.as_slice()?;
        let ctrl = build_controller(&plant.inner, controller_json)?;
        plant.inner.check_inputs(x, &vec![0.0; plant.inner.n_cyl()]).map_err(py_err)?;
        let m = Measurement::for_controller(&plant.inner, 0.0, x, ctrl.as_ref()).map_err(py_err)?;
        let mut xc = vec![0.0; ctrl.n_states()];
        ctrl.init_state(&m, &mut xc).map_err(py_err)?;
        Ok((arr1(py, xc), ctrl.state_names()))
    })
}

/// F^d and its exact rate Ḟ^d of a regulating controller at plant state `x`,
/// controller state `xc` and time `t` (for Lyapunov checks from Python).
#[pyfunction]
fn regulating_desired_force<'py>(py: Python<'py>, plant: &RsPlant, controller_json: &str, x: PyReadonlyArray1<'py, f64>, xc: Vec<f64>, t: f64) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
    guard(|| {
        let v: Value = serde_json::from_str(controller_json).map_err(|e| config_err("controller", e.to_string()))?;
        let ctrl = regulating_controller(&plant.inner, &v).map_err(py_err)?;
        if xc.len() != ctrl.n_states() {
            return Err(config_err("xc", format!("needs {} values", ctrl.n_states())));
        }
        let m = Measurement::from_plant(&plant.inner, t, x.as_slice()?, ctrl.needs_contact_forces()).map_err(py_err)?;
        let (fd, rate) = ctrl.desired_force_and_rate(&m, &xc).map_err(py_err)?;
        let nc = plant.inner.n_cyl();
        Ok((arr1(py, fd[..nc].to_vec()), arr1(py, rate[..nc].to_vec())))
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_callback, m)?)?;
    m.add_function(wrap_pyfunction!(reference_eval, m)?)?;
    m.add_function(wrap_pyfunction!(reference_segments, m)?)?;
    m.add_function(wrap_pyfunction!(run_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(metric_info, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(controller_initial_state, m)?)?;
    m.add_function(wrap_pyfunction!(regulating_desired_force, m)?)?;
    Ok(())
}
