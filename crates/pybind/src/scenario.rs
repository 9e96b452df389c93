//! `validate_scenario`: the core's tables of a scenario document, checked and normalized
//! (`cohydra_core::sim::scenario`); JSON in, JSON out.

use cohydra_core::model::RigConfig;
use cohydra_core::sim::scenario::{rig_table, validate_scenario as core_validate, ScenarioPlant};
use cohydra_core::PlantConfig;
use pyo3::prelude::*;

use crate::guard;
use crate::{config_err, py_err};

/// The `controller`, `reference`, `simulation` (and, with `rig`, `rig`) tables of the scenario
/// document `doc_json` for the plant `plant_json` (a planar configuration, or with `rig` the rig's),
/// normalized with the scenario defaults, as JSON; errors name the field.
#[pyfunction]
fn validate_scenario(py: Python<'_>, doc_json: &str, plant_json: &str, rig: bool) -> PyResult<String> {
    guard(|| {
        let doc: serde_json::Value = serde_json::from_str(doc_json).map_err(|e| config_err("<root>", e.to_string()))?;
        let out = if rig {
            let cfg = RigConfig::from_json_str(plant_json).map_err(py_err)?;
            py.detach(|| core_validate(&doc, &ScenarioPlant::Rig(&cfg)))
        } else {
            let cfg = PlantConfig::from_json_str(plant_json).map_err(py_err)?;
            py.detach(|| core_validate(&doc, &ScenarioPlant::Planar(&cfg)))
        };
        Ok(out.map_err(py_err)?.to_string())
    })
}

/// The rig's `[rig]` table `rig_json` (sensors, network) with every default filled in, as JSON.
#[pyfunction]
fn validate_rig_loop(rig_json: &str) -> PyResult<String> {
    guard(|| {
        let table: serde_json::Value = serde_json::from_str(rig_json).map_err(|e| config_err("rig", e.to_string()))?;
        Ok(rig_table(Some(&table)).map_err(py_err)?.to_string())
    })
}

/// Register the functions of this module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(validate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(validate_rig_loop, m)?)?;
    Ok(())
}
