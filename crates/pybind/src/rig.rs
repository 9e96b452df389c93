//! The test rig of thesis Ch. 8 from Python: the rig plant, its controllers
//! (the same DSC code on the single-axis mechanism, and the proportional
//! baseline) and the two-workstation loop with its sensors and network.

use cohydra_core::control::spec::rig_controller;
use cohydra_core::control::Controller;
use cohydra_core::model::rig::{RigConfig, RigPlant};
use cohydra_core::model::PlantModel;
use cohydra_core::sim::{simulate_rig as core_simulate_rig, RigLoopConfig, SimOptions};
use cohydra_core::Error;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

use crate::guard;
use crate::sim::{from_value, parse_options, run_detached, run_dict};
use crate::{arr2, config_err, py_err};

/// Parse a rig configuration; errors name `plant.<field>`.
fn rig_config(text: &str, prefix: &str) -> PyResult<RigConfig> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err(prefix, e.to_string()))?;
    let cfg: RigConfig = from_value(prefix, v)?;
    cfg.validate().map_err(|e| match e {
        Error::Config { field, message } => config_err(&format!("{prefix}.{field}"), message),
        other => py_err(other),
    })?;
    Ok(cfg)
}

/// Build a rig workstation's controller from its JSON description (`cohydra_core::control::spec`).
pub(crate) fn build(plant_cfg: &RigConfig, text: &str) -> PyResult<Box<dyn Controller>> {
    let v: Value = serde_json::from_str(text).map_err(|e| config_err("controller", e.to_string()))?;
    rig_controller(plant_cfg, &v).map_err(py_err)
}

/// Run a controller on the rig through the two-workstation loop.
///
/// `plant_json`: the rig configuration (`cohydra.rig`); `controller_json`:
/// `{"type": "dsc" | "proportional", …}` (DSC fields as for the planar
/// benchmark, with per-robot θ gains of length 1 and object gains of length
/// 1; optional `nominal` rig and `alpha`); `options_json`: the simulation
/// options; `rig_json`: `{"sensors": {…}, "network_delay": …}`; `x0`: start
/// state (default: the rig's rest state); with `reference_json` (the run's reference) the dict holds
/// the run's `metrics`.
#[pyfunction]
#[pyo3(signature = (plant_json, controller_json, options_json, rig_json, x0=None, progress=None, reference_json=None, cancel=None))]
#[allow(clippy::too_many_arguments)]
fn simulate_rig<'py>(
    py: Python<'py>,
    plant_json: &str,
    controller_json: &str,
    options_json: &str,
    rig_json: &str,
    x0: Option<PyReadonlyArray1<'py, f64>>,
    progress: Option<Py<PyAny>>,
    reference_json: Option<&str>,
    cancel: Option<PyRef<'py, crate::cancel::CancelToken>>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let (plant, ctrl, opts, rig) = rig_run(plant_json, controller_json, options_json, rig_json)?;
        let x0 = match x0 {
            Some(a) => a.as_slice()?.to_vec(),
            None => plant.initial_state(),
        };
        let (res, wall) = run_detached(py, progress, cancel, opts.duration, |cb| core_simulate_rig(&plant, ctrl.as_ref(), &x0, &opts, &rig, cb))?;
        let tr = res.map_err(py_err)?;
        let d = run_dict(py, tr, wall, plant.u_max(), reference_json)?;
        d.set_item("state_names", PlantModel::state_names(&plant))?;
        Ok(d)
    })
}

/// The one-sample map of the two-workstation loop linearized at sample
/// `k_star` (`cohydra_core::sim::rig_loop::loop_jacobian`): the Jacobian
/// (n × n) of the loop state (plant, both controller states, filters, delay
/// slots) by central differences with relative step `rel`.
/// The plant, controller, options and loop settings of a rig run, from their JSON documents.
fn rig_run(plant_json: &str, controller_json: &str, options_json: &str, rig_json: &str) -> PyResult<(RigPlant, Box<dyn Controller>, SimOptions, RigLoopConfig)> {
    let cfg = rig_config(plant_json, "plant")?;
    let plant = RigPlant::new(&cfg).map_err(py_err)?;
    let ctrl = build(&cfg, controller_json)?;
    let opts = parse_options(options_json)?;
    let rv: Value = serde_json::from_str(rig_json).map_err(|e| config_err("rig", e.to_string()))?;
    let rig: RigLoopConfig = from_value("rig", rv)?;
    Ok((plant, ctrl, opts, rig))
}

#[pyfunction]
#[pyo3(signature = (plant_json, controller_json, options_json, rig_json, k_star, rel=1e-6))]
fn rig_loop_jacobian<'py>(py: Python<'py>, plant_json: &str, controller_json: &str, options_json: &str, rig_json: &str, k_star: usize, rel: f64) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let (plant, ctrl, opts, rig) = rig_run(plant_json, controller_json, options_json, rig_json)?;
        let x0 = plant.initial_state();
        let (jac, n) = py.detach(|| cohydra_core::sim::rig_loop::loop_jacobian(&plant, ctrl.as_ref(), &x0, &opts, &rig, k_star, rel)).map_err(py_err)?;
        arr2(py, jac, n)
    })
}

/// The rig's rest state and its state names.
#[pyfunction]
fn rig_initial_state<'py>(py: Python<'py>, plant_json: &str) -> PyResult<(Bound<'py, PyArray1<f64>>, Vec<String>)> {
    guard(|| {
        let plant = RigPlant::new(&rig_config(plant_json, "plant")?).map_err(py_err)?;
        Ok((PyArray1::from_vec(py, plant.initial_state()), PlantModel::state_names(&plant)))
    })
}

/// The rig configuration with every default filled in (JSON).
#[pyfunction]
fn rig_config_normalized(plant_json: &str) -> PyResult<String> {
    guard(|| {
        let cfg = rig_config(plant_json, "plant")?;
        serde_json::to_string(&cfg).map_err(|e| config_err("plant", e.to_string()))
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate_rig, m)?)?;
    m.add_function(wrap_pyfunction!(rig_initial_state, m)?)?;
    m.add_function(wrap_pyfunction!(rig_loop_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(rig_config_normalized, m)?)?;
    Ok(())
}
