//! Python bindings of cohydra (`cohydra._core`).
//!
//! Inputs are extracted first, the GIL is released (`py.detach`) around the
//! long Rust work, and arrays come back as numpy arrays built from the Rust
//! vectors without copying. Core errors map onto the `cohydra.errors`
//! hierarchy: `ConfigError` (also a `ValueError`), `StateError`, `SimulationError`.

mod batch;
mod cancel;
mod drawing;
mod friction;
mod fmu;
mod linear;
mod lyapunov;
mod rig;
mod scenario;
mod sim;

use cohydra_core::{Error, Plant, PlantConfig, MAX_CYL};
use cohydra_core::model::grasp;
use nalgebra::{Matrix3, Vector3};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub(crate) fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    let (cls, field) = match &e {
        Error::Config { field, .. } => ("ConfigError", Some(field.clone())),
        Error::InfeasibleInitialState { .. } => ("ConfigError", Some("initial".to_string())),
        Error::Shape { .. } | Error::NonFinite { .. } | Error::Unreachable { .. } => ("StateError", None),
        Error::Simulation { .. } | Error::StepLimit { .. } => ("SimulationError", None),
        Error::Interrupted { .. } => ("Interrupted", None),
    };
    error_of_class(cls, msg, field)
}

/// An instance of `cohydra.errors.<cls>(msg[, field])` as a PyErr.
fn error_of_class(cls: &str, msg: String, field: Option<String>) -> PyErr {
    Python::attach(|py| {
        let errors = match py.import("cohydra.errors") {
            Ok(m) => m,
            Err(err) => return err,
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

/// The message of a caught panic payload.
pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_else(|| "(no message)".into())
}

/// Run the body of a Python-facing function, turning a panic into `cohydra.SimulationError`
/// ("internal error (panic): …") instead of letting `pyo3_runtime.PanicException` (a BaseException)
/// cross into Python. Every `#[pyfunction]` and `#[pymethods]` function wraps its body in it
/// (`tests/test_core_boundary.py` checks the sources).
pub(crate) fn guard<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)) {
        Ok(r) => r,
        Err(p) => Err(error_of_class("SimulationError", format!("internal error (panic): {}", panic_message(p.as_ref())), None)),
    }
}

/// Panic with `message` inside [`guard`] (for the test that proves a panic becomes a SimulationError).
#[pyfunction]
fn _panic_for_test(message: &str) -> PyResult<()> {
    guard(|| panic!("{message}"))
}

pub(crate) fn config_err(field: &str, msg: impl Into<String>) -> PyErr {
    py_err(Error::config(field, msg))
}

pub(crate) fn arr1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

pub(crate) fn arr2<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = v.len().checked_div(cols).unwrap_or(0);
    Ok(PyArray1::from_vec(py, v).reshape([rows, cols])?.into_any())
}

pub(crate) fn arr3<'py>(py: Python<'py>, v: Vec<f64>, a: usize, b: usize) -> PyResult<Bound<'py, PyAny>> {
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
    guard(|| {
        let cfg = PlantConfig::from_json_str(config_json).map_err(py_err)?;
        // building the plant also checks the initial pose and load
        py.detach(|| Plant::new(&cfg)).map_err(py_err)?;
        Ok(cfg.to_json())
    })
}

/// The Rust plant (see `cohydra.Plant` for the documented wrapper).
#[pyclass(frozen, module = "cohydra._core")]
pub(crate) struct RsPlant {
    pub(crate) inner: Plant,
}

#[pymethods]
impl RsPlant {
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        guard(|| {
            let cfg = PlantConfig::from_json_str(config_json).map_err(py_err)?;
            Ok(RsPlant { inner: Plant::new(&cfg).map_err(py_err)? })
        })
    }

    #[getter]
    fn n_robots(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.n_robots()))
    }
    #[getter]
    fn n_cylinders(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.n_cyl()))
    }
    #[getter]
    fn n_states(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.n_states()))
    }
    #[getter]
    fn state_names(&self) -> PyResult<Vec<String>> {
        guard(|| Ok(self.inner.layout.names()))
    }

    fn config_json(&self) -> PyResult<String> {
        guard(|| Ok(self.inner.config.to_json()))
    }

    /// State derivative f(x, u).
    #[pyo3(signature = (t, x, u))]
    fn derivative<'py>(&self, py: Python<'py>, t: f64, x: PyReadonlyArray1<'py, f64>, u: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            let _ = t;
            let (x, u) = (x.as_slice()?, u.as_slice()?);
            let mut dx = vec![0.0; x.len()];
            self.inner.derivative(x, u, &mut dx).map_err(py_err)?;
            Ok(arr1(py, dx))
        })
    }

    /// All plant outputs at (x, u), as a dict of arrays.
    fn outputs<'py>(&self, py: Python<'py>, x: PyReadonlyArray1<'py, f64>, u: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let (x, u) = (x.as_slice()?, u.as_slice()?);
            let o = self.inner.outputs(x, u).map_err(py_err)?;
            let (n, nc) = (o.n, self.inner.n_cyl());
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
            d.set_item("p_in", arr1(py, o.p_in[..nc].to_vec()))?;
            d.set_item("p_out", arr1(py, o.p_out[..nc].to_vec()))?;
            d.set_item("z", arr1(py, o.z[..nc].to_vec()))?;
            if let Some(f_fc) = &o.f_fc {
                d.set_item("F_fc", arr1(py, f_fc[..nc].to_vec()))?;
            }
            d.set_item("Xddot", arr1(py, o.xdd.as_slice().to_vec()))?;
            d.set_item("F_int", arr1(py, o.f_int.as_slice().to_vec()))?;
            d.set_item("F_ext", arr1(py, o.f_ext.as_slice().to_vec()))?;
            d.set_item("F_ground", o.f_ground)?;
            d.set_item("F_fr_object", arr1(py, o.f_fr_object.as_slice().to_vec()))?;
            Ok(d)
        })
    }

    /// Static initial state of the configuration.
    fn initial_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            Ok(arr1(py, self.inner.initial_state().map_err(py_err)?))
        })
    }

    /// A state at rest at `pose` (ψ in rad) holding internal force `f_int`.
    fn static_state<'py>(&self, py: Python<'py>, pose: Vec<f64>, f_int: Vec<f64>, on_ground: bool) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            let s = self.inner.static_state(&vec3(&pose, "pose")?, &vec3(&f_int, "f_int")?, on_ground).map_err(py_err)?;
            Ok(arr1(py, s))
        })
    }

    /// Piston positions for an object pose (ψ in rad).
    fn piston_positions<'py>(&self, py: Python<'py>, pose: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            Ok(arr1(py, self.inner.piston_positions(&vec3(&pose, "pose")?).map_err(py_err)?))
        })
    }

    /// Energies: kinetic, potential, and oil (relative to `reference`, if given).
    #[pyo3(signature = (x, reference=None))]
    fn energy<'py>(&self, py: Python<'py>, x: PyReadonlyArray1<'py, f64>, reference: Option<PyReadonlyArray1<'py, f64>>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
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
        })
    }

    /// The grasp blocks of SPEC §1 at the object pose `pose` (`cohydra_core::model::grasp`): W_i
    /// (n × 3 × 3, (2.12)), W† (3n × 3, (2.14)) and V (3n × 3, (2.15)), with the grasp offsets r_i
    /// of the plant's kinematics at that pose.
    fn grasp_matrices<'py>(&self, py: Python<'py>, pose: Vec<f64>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        guard(|| {
            let x = vec3(&pose, "pose")?;
            let terms = self.inner.robot_terms(&x, &Vector3::zeros()).map_err(py_err)?;
            let n = self.inner.n_robots();
            let rows = |m: Matrix3<f64>| -> [f64; 9] { std::array::from_fn(|k| m[(k / 3, k % 3)]) };
            let (mut w, mut w_dag, mut v) = (Vec::with_capacity(9 * n), Vec::with_capacity(9 * n), Vec::with_capacity(9 * n));
            for (i, rob) in self.inner.robots.iter().enumerate() {
                let r = terms[i].r;
                w.extend(rows(grasp::w_block(&r)));
                w_dag.extend(rows(grasp::w_dagger_block(rob.alpha, &r)));
                v.extend(rows(grasp::v_block(rob.b, &r)));
            }
            Ok((arr3(py, w, 3, 3)?, arr2(py, w_dag, 3)?, arr2(py, v, 3)?))
        })
    }

    /// H, C, G of one robot's arm at (q, q̇) (Appendix D, absolute-angle gravity).
    fn arm_dynamics<'py>(&self, py: Python<'py>, robot: usize, q: Vec<f64>, qdot: Vec<f64>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyArray1<f64>>)> {
        guard(|| {
            let r = self.inner.robots.get(robot).ok_or_else(|| config_err("robot", format!("no robot {robot}")))?;
            let (q, qd) = (vec3(&q, "q")?, vec3(&qdot, "qdot")?);
            let h = r.dynamics.inertia_matrix(&q);
            let c = r.dynamics.coriolis_matrix(&q, &qd);
            let g = r.dynamics.gravity(&q);
            let rowmaj = |m: nalgebra::Matrix3<f64>| m.transpose().as_slice().to_vec();
            Ok((arr2(py, rowmaj(h), 3)?, arr2(py, rowmaj(c), 3)?, arr1(py, g.as_slice().to_vec())))
        })
    }
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(validate_config, m)?)?;
    sim::register(m)?;
    linear::register(m)?;
    fmu::register(m)?;
    drawing::register(m)?;
    m.add_class::<RsPlant>()?;
    m.add("Plant", m.getattr("RsPlant")?)?;
    friction::register(m)?;
    batch::register(m)?;
    cancel::register(m)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    lyapunov::register(m)?;
    rig::register(m)?;
    scenario::register(m)?;
    Ok(())
}
