//! Linear models with inputs and outputs (`cohydra_core::sim::linear_model`) for Python.

use cohydra_core::sim::{closed_loop_linear_model, plant_linear_model, LinInput, LinOutput, LinearModel, ValveSide};
use nalgebra::DMatrix;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::guard;
use crate::sim::build_controller;
use crate::{arr1, arr2, config_err, py_err, RsPlant};

/// A snake_case choice (`"valves"`, `"internal_force"`, `"mean"`) into its enum, or a ConfigError
/// naming the field and the choices.
fn choice<T: DeserializeOwned>(field: &str, name: &str, choices: &str) -> PyResult<T> {
    serde_json::from_value(Value::String(name.to_string())).map_err(|_| config_err(field, format!("unknown {field} {name:?} (choose from {choices})")))
}

/// The snake_case names of some enum values (their serde names).
fn names<T: serde::Serialize>(all: &[T]) -> Vec<String> {
    all.iter().map(|v| serde_json::to_value(v).ok().and_then(|j| j.as_str().map(String::from)).unwrap_or_default()).collect()
}

fn parse(inputs: &[String], outputs: &[String], side: &str) -> PyResult<(Vec<LinInput>, Vec<LinOutput>, ValveSide)> {
    if inputs.is_empty() || outputs.is_empty() {
        return Err(config_err(if inputs.is_empty() { "inputs" } else { "outputs" }, "name at least one signal group"));
    }
    let (in_choices, out_choices) = (names(&LinInput::ALL).join(", "), names(&LinOutput::ALL).join(", "));
    let ins = inputs.iter().map(|s| choice("inputs", s, &in_choices)).collect::<PyResult<Vec<_>>>()?;
    let outs = outputs.iter().map(|s| choice("outputs", s, &out_choices)).collect::<PyResult<Vec<_>>>()?;
    let side = choice("valve_side", side, &names(&[ValveSide::Positive, ValveSide::Negative, ValveSide::Mean]).join(", "))?;
    Ok((ins, outs, side))
}

/// Check input and output groups and a valve side without linearizing (a ConfigError naming the
/// field): `linearize` checks them before it runs the scenario.
#[pyfunction]
fn check_linear_groups(inputs: Vec<String>, outputs: Vec<String>, valve_side: &str) -> PyResult<()> {
    guard(|| parse(&inputs, &outputs, valve_side).map(|_| ()))
}

fn rows(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |k| (i, k))).map(|(i, k)| m[(i, k)]).collect()
}

fn model_dict<'py>(py: Python<'py>, lm: LinearModel) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("A", arr2(py, rows(&lm.a), lm.a.ncols())?)?;
    d.set_item("B", arr2(py, rows(&lm.b), lm.b.ncols())?)?;
    d.set_item("C", arr2(py, rows(&lm.c), lm.c.ncols())?)?;
    d.set_item("D", arr2(py, rows(&lm.d), lm.d.ncols())?)?;
    d.set_item("states", PyList::new(py, &lm.states)?)?;
    d.set_item("inputs", PyList::new(py, &lm.inputs)?)?;
    d.set_item("outputs", PyList::new(py, &lm.outputs)?)?;
    d.set_item("eigenvalues_re", arr1(py, lm.eigenvalues.iter().map(|c| c.re).collect()))?;
    d.set_item("eigenvalues_im", arr1(py, lm.eigenvalues.iter().map(|c| c.im).collect()))?;
    Ok(d)
}

/// The plant's linear model at state `x` with valve voltages `u` held: `A, B, C, D` (NumPy),
/// `states`, `inputs`, `outputs` (names). `inputs` from "valves", "wrench" ("reference" is a closed
/// loop's); `outputs` from "pose",
/// "velocity", "pistons", "pressures", "internal_force", "valves"; `valve_side` "positive",
/// "negative" or "mean" (the Jacobian at u = 0, where the flow law has a kink).
#[pyfunction]
#[pyo3(signature = (plant, x, u, inputs, outputs, valve_side = "mean"))]
fn plant_linear<'py>(py: Python<'py>, plant: &RsPlant, x: PyReadonlyArray1<'py, f64>, u: PyReadonlyArray1<'py, f64>, inputs: Vec<String>, outputs: Vec<String>, valve_side: &str) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let (x, u) = (x.as_slice()?.to_vec(), u.as_slice()?.to_vec());
        let (ins, outs, side) = parse(&inputs, &outputs, valve_side)?;
        let lm = py.detach(|| plant_linear_model(&plant.inner, &x, &u, &ins, &outs, side)).map_err(py_err)?;
        model_dict(py, lm)
    })
}

/// The continuous closed loop's linear model with a built-in controller at time `t` and point `y` =
/// [plant state, controller state]; the valve input adds to the controller's output. Returns as
/// [`plant_linear`].
#[pyfunction]
#[pyo3(signature = (plant, controller_json, y, t, inputs, outputs, valve_side = "positive"))]
#[allow(clippy::too_many_arguments)]
fn closed_loop_linear<'py>(py: Python<'py>, plant: &RsPlant, controller_json: &str, y: PyReadonlyArray1<'py, f64>, t: f64, inputs: Vec<String>, outputs: Vec<String>, valve_side: &str) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let y = y.as_slice()?.to_vec();
        let (ins, outs, side) = parse(&inputs, &outputs, valve_side)?;
        let ctrl = build_controller(&plant.inner, controller_json)?;
        let lm = py.detach(|| closed_loop_linear_model(&plant.inner, ctrl.as_ref(), t, &y, &ins, &outs, side)).map_err(py_err)?;
        model_dict(py, lm)
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plant_linear, m)?)?;
    m.add_function(wrap_pyfunction!(check_linear_groups, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_linear, m)?)?;
    Ok(())
}
