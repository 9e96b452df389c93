//! The Lyapunov function (6.19)–(6.20) of controller 6.1 and the right-hand side of (6.30) at
//! closed-loop states, for the property tests from Python (`tests/test_lyapunov_friction.py`):
//! the computation is `cohydra_core::analysis::lyapunov`; this file converts.

use cohydra_core::analysis::lyapunov::{lyapunov_accel_feedback as core_lyapunov, COLUMNS};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

use crate::guard;
use crate::{arr1, config_err, py_err, RsPlant};

/// V2, its exact rate, the right-hand side of (6.30) and the conditions of (6.30) per row of
/// `state`/`xc` at times `t` (`cohydra_core::analysis::lyapunov::lyapunov_accel_feedback`).
#[pyfunction]
#[pyo3(signature = (plant, controller_json, t, state, xc, gamma_scale=None))]
pub(crate) fn lyapunov_accel_feedback<'py>(
    py: Python<'py>,
    plant: &RsPlant,
    controller_json: &str,
    t: PyReadonlyArray1<'py, f64>,
    state: PyReadonlyArray2<'py, f64>,
    xc: PyReadonlyArray2<'py, f64>,
    gamma_scale: Option<(String, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let v: Value = serde_json::from_str(controller_json).map_err(|e| config_err("controller", e.to_string()))?;
        let (t, state, xc) = (t.as_slice()?.to_vec(), state.as_array().iter().copied().collect::<Vec<f64>>(), xc.as_array().iter().copied().collect::<Vec<f64>>());
        let p = &plant.inner;
        let out = py.detach(|| core_lyapunov(p, &v, &t, &state, &xc, gamma_scale.as_ref().map(|(b, f)| (b.as_str(), *f)))).map_err(py_err)?;
        let d = PyDict::new(py);
        for (name, v) in COLUMNS.iter().zip(out) {
            d.set_item(*name, arr1(py, v))?;
        }
        Ok(d)
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lyapunov_accel_feedback, m)?)?;
    Ok(())
}
