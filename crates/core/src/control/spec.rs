//! The built-in controllers from their configuration table: `type = "…"` and the
//! controller's own fields (the structs of each controller module, serde-derived
//! with their defaults), plus an optional `nominal` plant the controller's model
//! is built from (default: the plant itself). The one factory the bindings, the
//! batches and the scenarios go through; errors name `controller.<field>`.

use nalgebra::Vector3;
use serde::Deserialize;
use serde_json::{Map, Value};

use crate::config::{from_json_value, PlantConfig};
use crate::control::accel_feedback::{AccelFeedback, AccelFeedbackConfig};
use crate::control::domain::{check_table, CONTROLLER_DOMAINS};
use crate::control::dsc::{Dsc, DscConfig};
use crate::control::friction_tracking::{FrictionTracking, FrictionTrackingConfig};
use crate::control::line_model::LineModel;
use crate::control::proportional::{Proportional, ProportionalTracking};
use crate::control::reference::ReferenceConfig;
use crate::control::regulating::{Regulating, RegulatingConfig};
use crate::control::tracking::{Tracking, TrackingConfig};
use crate::control::traits::Controller;
use crate::error::{Error, Result};
use crate::model::{Plant, RigConfig};

/// The controller types of the planar benchmark.
pub const PLANAR_TYPES: [&str; 6] = ["proportional", "regulating", "tracking", "accel_feedback", "friction_tracking", "dsc"];
/// The controller types of the rig.
pub const RIG_TYPES: [&str; 2] = ["dsc", "proportional"];

/// `[controller]` of the uncoordinated P baseline on the planar benchmark (Ch. 8's, per cylinder).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProportionalConfig {
    /// K_P (V/m, in (0, 1e9]).
    gain: f64,
    /// Target object pose (m, m, rad).
    target: [f64; 3],
}

/// `[controller]` of the P baseline on the rig: it tracks a reference.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigProportionalConfig {
    /// K_P (V/m, in (0, 1e9]).
    gain: f64,
    /// The reference it tracks.
    reference: ReferenceConfig,
}

/// The table as a JSON object without its `type`, and the type; every numeric field (but those of
/// the `reference` and `nominal` sub-tables, checked by their own types) checked against its
/// domain ([`CONTROLLER_DOMAINS`]) as written.
fn split(spec: &Value) -> Result<(Option<String>, Map<String, Value>)> {
    let mut obj = spec.as_object().cloned().ok_or_else(|| Error::config("controller", "must be a table"))?;
    let kind = obj.remove("type").and_then(|t| t.as_str().map(str::to_string));
    check_table("controller", &obj, CONTROLLER_DOMAINS, &["reference", "nominal"])?;
    Ok((kind, obj))
}

/// Prefix a nested configuration's error field with `prefix`.
fn nested(prefix: &str, e: Error) -> Error {
    match e {
        Error::Config { field, message } => Error::config(format!("{prefix}.{field}"), message),
        other => other,
    }
}

fn read<T: serde::de::DeserializeOwned>(obj: Map<String, Value>) -> Result<T> {
    from_json_value("controller", Value::Object(obj))
}

/// The nominal plant a controller's model is built from: the table's `nominal`, else the plant's.
fn planar_nominal(plant: &Plant, obj: &mut Map<String, Value>) -> Result<PlantConfig> {
    match obj.remove("nominal") {
        None | Some(Value::Null) => Ok(plant.config.clone()),
        Some(n) => PlantConfig::from_json_str(&n.to_string()).map_err(|e| nested("controller.nominal", e)),
    }
}

/// The regulating controller (Ch. 3) itself, for what only it offers (its desired force F^d and rate).
pub fn regulating_controller(plant: &Plant, spec: &Value) -> Result<Regulating> {
    let (kind, mut obj) = split(spec)?;
    if kind.as_deref() != Some("regulating") {
        return Err(Error::config("controller.type", format!("must be \"regulating\", got {kind:?}")));
    }
    let nominal = planar_nominal(plant, &mut obj)?;
    Regulating::new(&nominal, read::<RegulatingConfig>(obj)?)
}

/// A built-in controller of the planar benchmark for `plant` from its table (`type` one of [`PLANAR_TYPES`]).
pub fn planar_controller(plant: &Plant, spec: &Value) -> Result<Box<dyn Controller>> {
    let (kind, mut obj) = split(spec)?;
    if kind.as_deref() == Some("regulating") {
        return Ok(Box::new(regulating_controller(plant, spec)?));
    }
    let nominal = planar_nominal(plant, &mut obj)?;
    Ok(match kind.as_deref() {
        Some("proportional") => {
            let c: ProportionalConfig = read(obj)?;
            if let Some(k) = c.target.iter().position(|x| !x.is_finite()) {
                return Err(Error::config(format!("controller.target[{k}]"), "must be finite (x m, y m, psi rad)"));
            }
            Box::new(Proportional::new(plant, c.gain, Vector3::from(c.target))?)
        }
        Some("tracking") => Box::new(Tracking::new(&nominal, read::<TrackingConfig>(obj)?)?),
        Some("accel_feedback") => Box::new(AccelFeedback::new(&nominal, read::<AccelFeedbackConfig>(obj)?)?),
        Some("friction_tracking") => Box::new(FrictionTracking::new(&nominal, read::<FrictionTrackingConfig>(obj)?)?),
        Some("dsc") => Box::new(Dsc::new(&nominal, read::<DscConfig>(obj)?)?),
        other => return Err(Error::config("controller.type", format!("unknown controller {other:?} ({})", PLANAR_TYPES.join(", ")))),
    })
}

/// A controller of one rig workstation from its table (`type` one of [`RIG_TYPES`]; optional
/// `nominal` rig and `alpha`, the two load shares).
pub fn rig_controller(plant: &RigConfig, spec: &Value) -> Result<Box<dyn Controller>> {
    let (kind, mut obj) = split(spec)?;
    let nominal = match obj.remove("nominal") {
        None | Some(Value::Null) => plant.clone(),
        Some(n) => {
            let cfg: RigConfig = from_json_value("controller.nominal", n)?;
            cfg.validate().map_err(|e| nested("controller.nominal", e))?;
            cfg
        }
    };
    let alpha = match obj.remove("alpha") {
        None | Some(Value::Null) => None,
        Some(a) => Some(from_json_value::<[f64; 2]>("controller.alpha", a)?),
    };
    let model = LineModel::new(&nominal, alpha)?;
    Ok(match kind.as_deref() {
        Some("dsc") => Box::new(Dsc::with_model(model, read::<DscConfig>(obj)?)?),
        Some("proportional") => {
            let c: RigProportionalConfig = read(obj)?;
            Box::new(ProportionalTracking::new(model, c.gain, &c.reference)?)
        }
        other => return Err(Error::config("controller.type", format!("unknown rig controller {other:?} ({})", RIG_TYPES.join(", ")))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::magnum;

    fn field(e: Result<Box<dyn Controller>>) -> String {
        match e {
            Err(Error::Config { field, .. }) => field,
            Err(other) => panic!("{other:?}"),
            Ok(_) => panic!("accepted"),
        }
    }

    #[test]
    fn tables_build_and_bad_ones_name_the_field() {
        let plant = Plant::new(&magnum()).unwrap();
        let p = serde_json::json!({"type": "proportional", "gain": 30.0, "target": [1.15, -0.35, 0.0]});
        assert_eq!(planar_controller(&plant, &p).unwrap().n_states(), 0);
        // every other type is built from the shipped scenarios' tables by the Python tests (tests/test_scenario.py)
        assert_eq!(field(planar_controller(&plant, &serde_json::json!({"type": "pid"}))), "controller.type");
        assert_eq!(field(planar_controller(&plant, &serde_json::json!({"type": "proportional", "gain": 30.0, "target": [1.0, 2.0]}))), "controller.target");
        assert_eq!(field(planar_controller(&plant, &serde_json::json!({"type": "tracking", "reference": {"type": "step", "pose": [1.15, -0.35, 0.0]}, "k_bogus": 1}))), "controller.k_bogus");
    }
}
