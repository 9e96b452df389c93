//! The pieces of an exported FMU that come from Rust: the binary (built from `crates/fmu` by
//! build.rs, embedded here) and `modelDescription.xml` (from the variable table the binary uses).

use cohydra_core::PlantConfig;
use cohydra_fmu::{loop_document, model_description, DescriptionInfo, Instance, PLANT_IDENTIFIER};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde_json::Value;

use crate::sim::from_value;
use crate::{config_err, guard};

/// The FMU binary for linux64 (`binaries/linux64/<fmu_model_identifier()>.so`).
static BINARY: &[u8] = include_bytes!(env!("COHYDRA_FMU_BINARY"));

/// The FMU binary (bytes of a shared library with the fmi2 C functions, no Python inside).
#[pyfunction]
fn fmu_binary(py: Python<'_>) -> PyResult<Bound<'_, PyBytes>> {
    guard(|| Ok(PyBytes::new(py, BINARY)))
}

/// The model identifier (the binary's file name without `.so`).
#[pyfunction]
fn fmu_model_identifier() -> PyResult<&'static str> {
    guard(|| Ok(PLANT_IDENTIFIER))
}

/// `modelDescription.xml` of the FMU for the configuration `plant_json` and, for a closed loop,
/// `loop_json` (`{"controller": …, "simulation": …}`), validated here by building the FMU's own
/// instance: the variables are the table the binary uses.
#[pyfunction]
#[pyo3(signature = (plant_json, guid, model_name, description, tool, stop_time, step, loop_json=None))]
#[allow(clippy::too_many_arguments)]
fn fmu_description(plant_json: &str, guid: &str, model_name: &str, description: &str, tool: &str, stop_time: f64, step: f64, loop_json: Option<&str>) -> PyResult<String> {
    guard(|| {
        let v: Value = serde_json::from_str(plant_json).map_err(|e| config_err("plant", e.to_string()))?;
        let cfg: PlantConfig = from_value("plant", v)?;
        if !(stop_time.is_finite() && stop_time > 0.0 && step.is_finite() && step > 0.0) {
            return Err(config_err("stop_time", format!("stop time {stop_time} s and step {step} s must be positive")));
        }
        let inst = match loop_json {
            None => Instance::new(cfg),
            Some(text) => {
                let doc: Value = serde_json::from_str(text).map_err(|e| config_err("loop", e.to_string()))?;
                let (controller, options) = loop_document(&doc).map_err(|e| config_err("loop", e.0))?;
                Instance::new_loop(cfg, controller, options)
            }
        }
        .map_err(|e| config_err("plant", e.0))?;
        let info = DescriptionInfo { model_name, description, guid, tool, stop_time, step };
        Ok(model_description(&info, inst.variables()))
    })
}

/// Register the functions of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fmu_binary, m)?)?;
    m.add_function(wrap_pyfunction!(fmu_model_identifier, m)?)?;
    m.add_function(wrap_pyfunction!(fmu_description, m)?)?;
    Ok(())
}
