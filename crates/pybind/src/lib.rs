//! Python bindings of cohydra (`cohydra._core`).
//!
//! Inputs are extracted first, the GIL is released (`py.detach`) around the
//! long Rust work, and arrays come back as numpy arrays built from the Rust
//! vectors without copying. Core errors map onto the `cohydra.errors`
//! hierarchy: `ConfigError` (also a `ValueError`), `StateError`, `SimulationError`.

mod friction;

use cohydra_core::control::Proportional;
use cohydra_core::sim::{simulate as core_simulate, IntegratorKind, SimOptions, Trajectory};
use cohydra_core::{Error, Plant, PlantConfig, MAX_CYL};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

fn py_err(e: Error) -> PyErr {
    Python::attach(|py| {
        let errors = match py.import("cohydra.errors") {
            Ok(m) => m,
            Err(err) => return err,
        };
        let msg = e.to_string();
        let (cls, field) = match &e {
            Error::Config { field, .. } => ("ConfigError", Some(field.clone())),
            Error::InfeasibleInitialState { .. } => ("ConfigError", Some("initial".to_string())),
            Error::Shape { .. } | Error::NonFinite { .. } | Error::Unreachable { .. } => ("StateError", None),
            Error::Simulation { .. } => ("SimulationError", None),
        };
        match errors.getattr(cls) {
            Ok(c) => {
                let r = match field {
                    Some(f) => c.call1((msg, f)),
                    None => c.call1((msg,)),
                };
                match r {
                    Ok(inst) => PyErr::from_value(inst),
                    Err(err) => err,
                }
            }
            Err(err) => err,
        }
    })
}

fn config_err(field: &str, msg: impl Into<String>) -> PyErr {
    py_err(Error::config(field, msg))
}

fn arr1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

fn arr2<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = if cols == 0 { 0 } else { v.len() / cols };
    Ok(PyArray1::from_vec(py, v).reshape([rows, cols])?.into_any())
}

fn arr3<'py>(py: Python<'py>, v: Vec<f64>, a: usize, b: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = v.len() / (a * b).max(1);
    Ok(PyArray1::from_vec(py, v).reshape([rows, a, b])?.into_any())
}

fn vec3(v: &[f64], what: &str) -> PyResult<Vector3<f64>> {
    if v.len() != 3 {
        return Err(py_err(Error::Shape { what: what.into(), got: v.len(), expected: 3 }));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// Validate a configuration given as JSON; returns the normalized JSON (defaults filled in).
#[pyfunction]
fn validate_config(py: Python<'_>, config_json: &str) -> PyResult<String> {
    let cfg = PlantConfig::from_json_str(config_json).map_err(py_err)?;
    // building the plant also checks the initial pose and load
    py.detach(|| Plant::new(&cfg)).map_err(py_err)?;
    Ok(cfg.to_json())
}

/// The Rust plant (see `cohydra.Plant` for the documented wrapper).
#[pyclass(frozen, module = "cohydra._core")]
struct RsPlant {
    inner: Plant,
}

#[pymethods]
impl RsPlant {
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let cfg = PlantConfig::from_json_str(config_json).map_err(py_err)?;
        Ok(RsPlant { inner: Plant::new(&cfg).map_err(py_err)? })
    }

    #[getter]
    fn n_robots(&self) -> usize {
        self.inner.n_robots()
    }
    #[getter]
    fn n_cylinders(&self) -> usize {
        self.inner.n_cyl()
    }
    #[getter]
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.inner.layout.names()
    }

    fn config_json(&self) -> String {
        self.inner.config.to_json()
    }

    /// State derivative f(x, u).
    #[pyo3(signature = (t, x, u))]
    fn derivative<'py>(&self, py: Python<'py>, t: f64, x: PyReadonlyArray1<'py, f64>, u: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let _ = t;
        let (x, u) = (x.as_slice()?, u.as_slice()?);
        let mut dx = vec![0.0; x.len()];
        self.inner.derivative(x, u, &mut dx).map_err(py_err)?;
        Ok(arr1(py, dx))
    }

    /// All plant outputs at (x, u), as a dict of arrays.
    fn outputs<'py>(&self, py: Python<'py>, x: PyReadonlyArray1<'py, f64>, u: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyDict>> {
        let (x, u) = (x.as_slice()?, u.as_slice()?);
        let o = self.inner.outputs(x, u).map_err(py_err)?;
        let (n, nc) = (o.n, self.inner.n_cyl());
        let l = self.inner.layout;
        let d = PyDict::new(py);
        let per_robot = |v: &[Vector3<f64>]| -> Vec<f64> { v[..n].iter().flat_map(|q| q.iter().copied()).collect() };
        d.set_item("q", arr2(py, per_robot(&o.q), 3)?)?;
        d.set_item("qdot", arr2(py, per_robot(&o.qd), 3)?)?;
        d.set_item("qddot", arr2(py, per_robot(&o.qdd), 3)?)?;
        d.set_item("F_c", arr2(py, per_robot(&o.f_c), 3)?)?;
        d.set_item("lift", arr1(py, (0..n).map(|i| o.f_c[i][1]).collect()))?;
        d.set_item("x_piston", arr1(py, o.x_piston[..nc].to_vec()))?;
        d.set_item("xdot_piston", arr1(py, o.xd_piston[..nc].to_vec()))?;
        d.set_item("Jbar", arr1(py, o.jbar[..nc].to_vec()))?;
        d.set_item("F", arr1(py, o.force[..nc].to_vec()))?;
        d.set_item("F_fr", arr1(py, o.f_fr[..nc].to_vec()))?;
        d.set_item("u_sat", arr1(py, o.u_sat[..nc].to_vec()))?;
        d.set_item("p_in", arr1(py, x[l.p_in()..l.p_in() + nc].to_vec()))?;
        d.set_item("p_out", arr1(py, x[l.p_out()..l.p_out() + nc].to_vec()))?;
        d.set_item("z", arr1(py, x[l.z()..l.z() + nc].to_vec()))?;
        d.set_item("Xddot", arr1(py, o.xdd.as_slice().to_vec()))?;
        d.set_item("F_int", arr1(py, o.f_int.as_slice().to_vec()))?;
        d.set_item("F_ext", arr1(py, o.f_ext.as_slice().to_vec()))?;
        d.set_item("F_ground", o.f_ground)?;
        Ok(d)
    }

    /// Static initial state of the configuration.
    fn initial_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(arr1(py, self.inner.initial_state().map_err(py_err)?))
    }

    /// A state at rest at `pose` (ψ in rad) holding internal force `f_int`.
    fn static_state<'py>(&self, py: Python<'py>, pose: Vec<f64>, f_int: Vec<f64>, on_ground: bool) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = self.inner.static_state(&vec3(&pose, "pose")?, &vec3(&f_int, "f_int")?, on_ground).map_err(py_err)?;
        Ok(arr1(py, s))
    }

    /// Piston positions for an object pose (ψ in rad).
    fn piston_positions<'py>(&self, py: Python<'py>, pose: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(arr1(py, self.inner.piston_positions(&vec3(&pose, "pose")?).map_err(py_err)?))
    }

    /// Energies: kinetic, potential, and oil (relative to `reference`, if given).
    #[pyo3(signature = (x, reference=None))]
    fn energy<'py>(&self, py: Python<'py>, x: PyReadonlyArray1<'py, f64>, reference: Option<PyReadonlyArray1<'py, f64>>) -> PyResult<Bound<'py, PyDict>> {
        let x = x.as_slice()?;
        self.inner.check_inputs(x, &[0.0; MAX_CYL][..self.inner.n_cyl()]).map_err(py_err)?;
        let (kin, pot) = self.inner.mechanical_energy_t(x).map_err(py_err)?;
        let d = PyDict::new(py);
        d.set_item("kinetic", kin)?;
        d.set_item("potential", pot)?;
        if let Some(r) = reference {
            let r = r.as_slice()?;
            self.inner.check_inputs(r, &[0.0; MAX_CYL][..self.inner.n_cyl()]).map_err(py_err)?;
            d.set_item("oil", self.inner.oil_energy(x, r).map_err(py_err)?)?;
        }
        Ok(d)
    }

    /// H, C, G of one robot's arm at (q, q̇) (Appendix D, absolute-angle gravity).
    fn arm_dynamics<'py>(&self, py: Python<'py>, robot: usize, q: Vec<f64>, qdot: Vec<f64>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyArray1<f64>>)> {
        let r = self.inner.robots.get(robot).ok_or_else(|| config_err("robot", format!("no robot {robot}")))?;
        let (q, qd) = (vec3(&q, "q")?, vec3(&qdot, "qdot")?);
        let h = r.dynamics.inertia_matrix(&q);
        let c = r.dynamics.coriolis_matrix(&q, &qd);
        let g = r.dynamics.gravity(&q);
        let rowmaj = |m: nalgebra::Matrix3<f64>| m.transpose().as_slice().to_vec();
        Ok((arr2(py, rowmaj(h), 3)?, arr2(py, rowmaj(c), 3)?, arr1(py, g.as_slice().to_vec())))
    }
}

fn get_f64(v: &Value, key: &str, default: Option<f64>) -> PyResult<f64> {
    match v.get(key) {
        None | Some(Value::Null) => default.ok_or_else(|| config_err(key, "is required")),
        Some(x) => x.as_f64().ok_or_else(|| config_err(key, format!("must be a number, got {x}"))),
    }
}

fn parse_options(text: &str) -> PyResult<SimOptions> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err("options", e.to_string()))?;
    let known = ["duration", "period", "integrator", "dt", "rtol", "atol", "h_max", "record_every"];
    if let Some(obj) = v.as_object() {
        if let Some(k) = obj.keys().find(|k| !known.contains(&k.as_str())) {
            return Err(config_err(k, "unknown simulation option"));
        }
    }
    let duration = get_f64(&v, "duration", None)?;
    let period = get_f64(&v, "period", Some(1e-3))?;
    let integrator = match v.get("integrator").and_then(Value::as_str).unwrap_or("rk4") {
        "rk4" => IntegratorKind::Rk4 { dt: get_f64(&v, "dt", Some(period / 10.0))? },
        "dopri5" => IntegratorKind::Dopri5 {
            rtol: get_f64(&v, "rtol", Some(1e-6))?,
            atol: get_f64(&v, "atol", Some(1e-8))?,
            h_max: get_f64(&v, "h_max", Some(period))?,
        },
        other => return Err(config_err("integrator", format!("unknown integrator `{other}` (use \"rk4\" or \"dopri5\")"))),
    };
    let record_every = get_f64(&v, "record_every", Some(1.0))?;
    if !(record_every >= 1.0 && record_every.fract() == 0.0) {
        return Err(config_err("record_every", "must be a positive integer"));
    }
    let o = SimOptions { duration, period, integrator, record_every: record_every as usize, mode: Default::default() };
    o.validate().map_err(py_err)?;
    Ok(o)
}

fn build_controller(plant: &Plant, text: &str) -> PyResult<Proportional> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err("controller", e.to_string()))?;
    match v.get("type").and_then(Value::as_str) {
        Some("proportional") => {
            let gain = get_f64(&v, "gain", None).map_err(|_| config_err("controller.gain", "must be a number"))?;
            let target: Vec<f64> = v
                .get("target")
                .and_then(Value::as_array)
                .map(|a| a.iter().filter_map(Value::as_f64).collect())
                .ok_or_else(|| config_err("controller.target", "must be a list of 3 numbers"))?;
            if target.len() != 3 || target.iter().any(|x| !x.is_finite()) {
                return Err(config_err("controller.target", "must be 3 finite numbers (x m, y m, psi rad)"));
            }
            Proportional::new(plant, gain, Vector3::new(target[0], target[1], target[2])).map_err(py_err)
        }
        other => Err(config_err("controller.type", format!("unknown controller {other:?}"))),
    }
}

fn trajectory_dict<'py>(py: Python<'py>, tr: Trajectory, wall: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (ns, nc, n) = (tr.n_states, tr.n_cyl, tr.n_robots);
    let nt = tr.len();
    let col = |k: usize| -> Vec<f64> { (0..nt).map(|r| tr.state[r * ns + k]).collect() };
    let block = |off: usize, w: usize| -> Vec<f64> { (0..nt).flat_map(|r| tr.state[r * ns + off..r * ns + off + w].iter().copied()).collect() };
    let x: Vec<f64> = block(0, 3);
    let e: Vec<f64> = tr.x_d.iter().zip(&x).map(|(a, b)| a - b).collect();
    let lift: Vec<f64> = (0..nt).flat_map(|r| (0..n).map(move |i| (r, i))).map(|(r, i)| tr.f_c[r * 3 * n + 3 * i + 1]).collect();
    let _ = col;
    d.set_item("X", arr2(py, x, 3)?)?;
    d.set_item("Xdot", arr2(py, block(3, 3), 3)?)?;
    d.set_item("p_in", arr2(py, block(6, nc), nc)?)?;
    d.set_item("p_out", arr2(py, block(6 + nc, nc), nc)?)?;
    d.set_item("z", arr2(py, block(6 + 2 * nc, nc), nc)?)?;
    d.set_item("e", arr2(py, e, 3)?)?;
    d.set_item("lift", arr2(py, lift, n)?)?;
    d.set_item("steps_accepted", tr.steps.0)?;
    d.set_item("steps_rejected", tr.steps.1)?;
    d.set_item("wall_time", wall)?;
    d.set_item("t", arr1(py, tr.t))?;
    d.set_item("state", arr2(py, tr.state, ns)?)?;
    d.set_item("u", arr2(py, tr.u, nc)?)?;
    d.set_item("X_d", arr2(py, tr.x_d, 3)?)?;
    d.set_item("x_piston", arr2(py, tr.x_piston, nc)?)?;
    d.set_item("F", arr2(py, tr.force, nc)?)?;
    d.set_item("F_fr", arr2(py, tr.f_fr, nc)?)?;
    d.set_item("F_c", arr3(py, tr.f_c, n, 3)?)?;
    d.set_item("F_int", arr2(py, tr.f_int, 3)?)?;
    d.set_item("F_ext", arr2(py, tr.f_ext, 3)?)?;
    d.set_item("F_ground", arr1(py, tr.f_ground))?;
    Ok(d)
}

/// Run the sampled-data loop with a built-in controller.
///
/// `controller_json`: {"type": "proportional", "gain": V/m, "target": [x, y, psi_rad]}.
/// `options_json`: {"duration", "period", "integrator": "rk4"|"dopri5", "dt", "rtol", "atol", "h_max", "record_every"}.
/// `progress(fraction)` is called about a hundred times, with the GIL held only for the call.
#[pyfunction]
#[pyo3(signature = (plant, x0, controller_json, options_json, progress=None))]
fn simulate<'py>(
    py: Python<'py>,
    plant: &RsPlant,
    x0: PyReadonlyArray1<'py, f64>,
    controller_json: &str,
    options_json: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let x0 = x0.as_slice()?.to_vec();
    let opts = parse_options(options_json)?;
    let ctrl = build_controller(&plant.inner, controller_json)?;
    let p = &plant.inner;
    let mut interrupt: Option<PyErr> = None;
    let (res, wall) = py.detach(|| {
        let start = std::time::Instant::now();
        // the callback and pending signals (Ctrl-C) may stop the run
        let mut cb = |f: f64| {
            Python::attach(|py| {
                let r = match &progress {
                    Some(cb) => cb.call1(py, (f,)).map(|_| ()),
                    None => Ok(()),
                }
                .and_then(|_| py.check_signals());
                match r {
                    Ok(()) => true,
                    Err(e) => {
                        interrupt = Some(e);
                        false
                    }
                }
            })
        };
        let r = core_simulate(p, &ctrl, &x0, &opts, &mut cb);
        (r, start.elapsed().as_secs_f64())
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let tr = res.map_err(py_err)?;
    trajectory_dict(py, tr, wall)
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(validate_config, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<RsPlant>()?;
    m.add("Plant", m.getattr("RsPlant")?)?;
    friction::register(m)?;
    Ok(())
}
