//! The tables of a scenario document the core owns — `[controller]`, `[simulation]`, `[reference]`
//! and the rig's `[rig]` — checked by their serde structs (the controller configurations through
//! [`planar_controller`] / [`rig_controller`], [`SimulationTable`], [`ReferenceConfig`],
//! [`RigLoopConfig`]) and returned normalized with the scenario defaults filled in. Errors name the
//! field (`controller.k_int`, `simulation.mode`, `reference.poses[2]`, `rig.sensors.pressure_noise`).
//!
//! A gain may be written as one value where the controller reads a list: the normalized table
//! holds it as a one-element list (the form the controllers read), and every number as a float.
//!
//! Scenario defaults differ from those of a direct [`SimulationTable`]: the thesis scenarios of the
//! planar benchmark are continuous-time with dopri5 ([`PLANAR_SIMULATION_DEFAULTS`]); the rig's
//! two-workstation loop is sampled only, at 1 kHz with RK4 steps of 0.1 ms ([`RIG_SIMULATION_DEFAULTS`]).

use nalgebra::Vector3;
use serde::Serialize;
use serde_json::{json, Map, Value};

use crate::config::check::{check, Domain};
use crate::config::{from_json_value, IntegratorName, Mode, PlantConfig, SimulationTable};
use crate::control::reference::{Reference, ReferenceConfig};
use crate::control::spec::{planar_controller, rig_controller, PLANAR_TYPES, RIG_TYPES};
use crate::error::{Error, Result};
use crate::model::{Plant, RigConfig};
use crate::sim::rig_loop::RigLoopConfig;
use crate::sim::sampled::RODAS4_NOT_FOR_RIG;

/// `[simulation]` defaults of a planar scenario (JSON): continuous-time, dopri5 with rtol 1e-6, atol 1e-8.
pub const PLANAR_SIMULATION_DEFAULTS: &str =
    r#"{"mode": "continuous", "period": 0.001, "integrator": "dopri5", "rtol": 1e-6, "atol": 1e-8, "record_every": 1}"#;
/// `[simulation]` defaults of a rig scenario (JSON): sampled at 1 kHz, RK4 with 0.1 ms.
pub const RIG_SIMULATION_DEFAULTS: &str = r#"{"mode": "sampled", "period": 0.001, "integrator": "rk4", "dt": 0.0001}"#;

/// The object of a table, or an error naming it.
fn object(v: Option<&Value>, field: &str) -> Result<Map<String, Value>> {
    match v {
        None | Some(Value::Null) => Ok(Map::new()),
        Some(Value::Object(m)) => Ok(m.clone()),
        Some(other) => Err(Error::config(field, format!("must be a table, got {other}"))),
    }
}

/// Prefix a field-naming error with `prefix.`.
fn prefixed(prefix: &str, e: Error) -> Error {
    match e {
        Error::Config { field, message } if !field.starts_with(&format!("{prefix}.")) => {
            Error::config(format!("{prefix}.{field}"), message)
        }
        other => other,
    }
}

/// `value` serialized, keeping only the keys of `keep` (the given fields and the defaults).
fn normalized<T: Serialize>(value: &T, keep: &Map<String, Value>) -> Value {
    let full = serde_json::to_value(value).unwrap_or(Value::Null);
    let Value::Object(full) = full else { return full };
    Value::Object(full.into_iter().filter(|(k, _)| keep.contains_key(k)).collect())
}

/// `[simulation]` with the scenario defaults (`rig`: the rig's, sampled only) filled in.
pub fn simulation_table(data: Option<&Value>, rig: bool) -> Result<Value> {
    let given = object(data, "simulation")?;
    if !given.contains_key("duration") {
        return Err(Error::config("simulation.duration", "is required"));
    }
    let defaults = if rig { RIG_SIMULATION_DEFAULTS } else { PLANAR_SIMULATION_DEFAULTS };
    let mut merged: Map<String, Value> = serde_json::from_str(defaults).unwrap_or_default();
    merged.extend(given);
    let table: SimulationTable = from_json_value("simulation", Value::Object(merged.clone()))?;
    table.to_options().map_err(|e| prefixed("simulation", e))?;
    if rig && table.mode != Mode::Sampled {
        return Err(Error::config("simulation.mode", "the rig's two-workstation loop is sampled only"));
    }
    if rig && table.integrator == IntegratorName::Rodas4 {
        return Err(Error::config("simulation.integrator", RODAS4_NOT_FOR_RIG));
    }
    Ok(normalized(&table, &merged))
}

/// A tagged enum reports a bad value at the table (`reference`): name the key whose removal
/// changes the error (a bad value fails while the keys are read, before missing keys are).
fn culprit(given: &Map<String, Value>, e: Error) -> Error {
    let Error::Config { field, message } = e else { return e };
    if field == "reference" && message.starts_with("unknown variant") {
        return Error::config("reference.type", message);
    }
    if field != "reference" || message.starts_with("missing field") {
        return missing_named(Error::config(field, message));
    }
    let found = given.keys().filter(|k| *k != "type").find(|k| {
        let mut less = given.clone();
        less.remove(*k);
        match from_json_value::<ReferenceConfig>("reference", Value::Object(less)) {
            Err(Error::Config { message: m, .. }) => m != message,
            _ => true,
        }
    });
    Error::config(found.map_or(field, |k| format!("reference.{k}")), message)
}

/// `[reference]` (a [`ReferenceConfig`], checked by [`Reference::new`]); the `axis` of `sine`
/// (default y) and `travel` (default x) and `t0` of `ptp` (default 0) filled in.
pub fn reference_table(data: Option<&Value>) -> Result<Value> {
    let mut given = object(data, "reference")?;
    let axis = match given.get("type").and_then(Value::as_str) {
        Some("sine") => Some(json!([0.0, 1.0, 0.0])),
        Some("travel") => Some(json!([1.0, 0.0, 0.0])),
        _ => None,
    };
    if let Some(axis) = axis {
        given.entry("axis").or_insert(axis);
    }
    let cfg: ReferenceConfig = from_json_value("reference", Value::Object(given.clone())).map_err(|e| culprit(&given, e))?;
    Reference::new(&cfg)?;
    Ok(serde_json::to_value(&cfg).unwrap_or(Value::Null))
}

/// The rig's `[rig]` table ([`RigLoopConfig`]) with every default filled in.
pub fn rig_table(data: Option<&Value>) -> Result<Value> {
    let given = object(data, "rig")?;
    let cfg: RigLoopConfig = from_json_value("rig", Value::Object(given))?;
    cfg.validate().map_err(|e| prefixed("rig", e))?;
    Ok(serde_json::to_value(cfg).unwrap_or(Value::Null))
}

/// The plant a scenario's controller is built for.
pub enum ScenarioPlant<'a> {
    /// The planar benchmark (Ch. 2–7).
    Planar(&'a PlantConfig),
    /// The single-axis test rig (Ch. 8).
    Rig(&'a RigConfig),
}

/// Every number of `v` as a float (the controller tables hold no integers).
fn floats(v: Value) -> Value {
    match v {
        Value::Number(n) => n.as_f64().map_or(Value::Number(n), |x| json!(x)),
        Value::Array(a) => Value::Array(a.into_iter().map(floats).collect()),
        Value::Object(m) => Value::Object(m.into_iter().map(|(k, v)| (k, floats(v))).collect()),
        other => other,
    }
}

/// A missing field reported at its table (`controller.abs_form`, "missing field `eps`") as the field
/// itself (`controller.abs_form.eps`).
fn missing_named(e: Error) -> Error {
    match e {
        Error::Config { field, message } if message.starts_with("missing field `") => {
            let key = message.trim_start_matches("missing field `").split('`').next().unwrap_or_default().to_string();
            Error::config(format!("{field}.{key}"), "is required")
        }
        other => other,
    }
}

/// A tracking controller starts the planar plant at rest at the reference's start X^d(0): the pose
/// must be reachable and holdable in static equilibrium, else the error names the start's field.
fn check_start(plant: &Plant, reference: &Value) -> Result<()> {
    let cfg: ReferenceConfig = from_json_value("reference", reference.clone())?;
    let start = Reference::new(&cfg)?.start();
    let field = match cfg {
        ReferenceConfig::Step { .. } => "reference.pose",
        ReferenceConfig::Steps { .. } => "reference.poses[0]",
        ReferenceConfig::Sine { .. } => "reference.center",
        ReferenceConfig::Ptp { .. } | ReferenceConfig::Travel { .. } => "reference.start",
    };
    match plant.static_state(&start, &Vector3::zeros(), false) {
        Ok(_) => Ok(()),
        Err(e) => Err(Error::config(field, format!("the plant cannot start at rest at the reference's start: {e}"))),
    }
}

/// `[controller]` for `plant` tracking `reference` (a normalized [`reference_table`]): its type,
/// which references it takes, and its fields, checked by building the controller. An optional
/// `nominal` must hold the resolved plant configuration; it is checked and left out of the result.
/// Returns the normalized table and the controller document the factories read (the table with the
/// reference as `targets` (regulating), `target` (the planar P baseline) or `reference`, no `nominal`).
pub fn controller_table(data: Option<&Value>, plant: &ScenarioPlant<'_>, reference: &Value) -> Result<(Value, Value)> {
    let mut given = object(data, "controller")?;
    given.remove("nominal");
    let kind = match given.get("type") {
        None => return Err(Error::config("controller.type", "is required")),
        Some(t) => t.as_str().map(str::to_string).ok_or_else(|| Error::config("controller.type", format!("must be a string, got {t}")))?,
    };
    let (types, rig): (&[&str], bool) = match plant {
        ScenarioPlant::Planar(_) => (&PLANAR_TYPES, false),
        ScenarioPlant::Rig(_) => (&RIG_TYPES, true),
    };
    if !types.contains(&kind.as_str()) {
        return Err(Error::config("controller.type", format!("unknown value {kind:?} (use one of: {})", types.join(", "))));
    }
    let rtype = reference["type"].as_str().unwrap_or_default();
    let allowed: &[&str] = match (rig, kind.as_str()) {
        (true, _) => &["ptp", "sine", "travel"],
        (false, "proportional") => &["step"],
        (false, "regulating") => &["step", "steps"],
        _ => &["step", "steps", "ptp", "sine", "travel"],
    };
    if !allowed.contains(&rtype) {
        let msg = format!("a {kind} controller takes a reference of type {}, got {rtype:?}", allowed.join(" or "));
        return Err(Error::config("reference.type", msg));
    }
    let mut spec = given.clone();
    let added = match (rig, kind.as_str()) {
        (false, "regulating") => {
            let targets = match reference {
                Value::Object(r) if rtype == "steps" => r["times"].as_array().zip(r["poses"].as_array()).map(|(t, p)| t.iter().zip(p).map(|(t, p)| json!([t, p])).collect()).unwrap_or_default(),
                _ => vec![json!([0.0, reference["pose"]])],
            };
            ("targets", Value::Array(targets))
        }
        (false, "proportional") => ("target", reference["pose"].clone()),
        _ => ("reference", reference.clone()),
    };
    spec.insert(added.0.into(), added.1.clone());
    if let Some(n) = data.and_then(|d| d.get("nominal")) {
        spec.insert("nominal".into(), n.clone());
    }
    let planar = match plant {
        ScenarioPlant::Planar(cfg) => Some(Plant::new(cfg)?),
        ScenarioPlant::Rig(_) => None,
    };
    if let (Some(p), false) = (&planar, matches!(kind.as_str(), "regulating" | "proportional")) {
        check_start(p, reference)?;
    }
    // a gain written as one value is the list of that value; retry once per such field
    for _ in 0..=given.len() {
        let spec_v = Value::Object(spec.clone());
        let built = match (plant, &planar) {
            (ScenarioPlant::Rig(cfg), _) => rig_controller(cfg, &spec_v).map(drop),
            (_, Some(p)) => planar_controller(p, &spec_v).map(drop),
            _ => Ok(()),
        };
        match built.map_err(missing_named) {
            Ok(()) => break,
            Err(Error::Config { field, message }) => {
                let key = field.strip_prefix("controller.").unwrap_or_default().to_string();
                let scalar = given.get(&key).is_some_and(|v| !v.is_array());
                if !(scalar && (message.contains("expected a sequence") || message.starts_with("must be a sequence"))) {
                    return Err(Error::config(field, message));
                }
                let wrapped = Value::Array(vec![given[&key].clone()]);
                given.insert(key.clone(), wrapped.clone());
                spec.insert(key, wrapped);
            }
            Err(other) => return Err(other),
        }
    }
    let mut document = given.clone();
    document.insert(added.0.into(), added.1);
    Ok((floats(Value::Object(given)), floats(Value::Object(document))))
}

/// The frequencies of a `sine` or `travel` reference (normalized, [`reference_table`]) with their fields.
fn reference_frequencies(reference: &Value) -> Vec<(String, f64)> {
    match (reference["type"].as_str(), &reference["frequencies"], &reference["frequency"]) {
        (Some("sine"), Value::Array(f), _) => f.iter().enumerate().map(|(k, f)| (format!("reference.frequencies[{k}]"), f.as_f64().unwrap_or(f64::NAN))).collect(),
        (Some("travel"), _, f) => vec![("reference.frequency".to_string(), f.as_f64().unwrap_or(f64::NAN))],
        _ => vec![],
    }
}

/// A sampled controller sees the reference only at its samples: a reference frequency above the
/// Nyquist frequency 1/(2 T) of the period T (500 Hz at 1 kHz) would be aliased, and is refused.
fn check_nyquist(reference: &Value, simulation: &Value) -> Result<()> {
    let (Some("sampled"), Some(period)) = (simulation["mode"].as_str(), simulation["period"].as_f64()) else { return Ok(()) };
    let nyquist = Domain::Positive(0.5 / period, "Hz (the Nyquist frequency 1/(2 simulation.period))");
    reference_frequencies(reference).iter().try_for_each(|(field, f)| check(field, *f, nyquist))
}

/// The core's tables of a scenario document `doc` for `plant`: `controller`, `simulation`,
/// `reference` and, for a rig scenario, `rig`, normalized, as one JSON object with those keys, and
/// `controller_document`, the controller as the factories read it (see [`controller_table`]).
pub fn validate_scenario(doc: &Value, plant: &ScenarioPlant<'_>) -> Result<Value> {
    let rig = matches!(plant, ScenarioPlant::Rig(_));
    let mut out = Map::new();
    let reference = reference_table(doc.get("reference"))?;
    let (controller, document) = controller_table(doc.get("controller"), plant, &reference)?;
    let simulation = simulation_table(doc.get("simulation"), rig)?;
    check_nyquist(&reference, &simulation)?;
    out.insert("controller".into(), controller);
    out.insert("controller_document".into(), document);
    out.insert("reference".into(), reference);
    out.insert("simulation".into(), simulation);
    if rig {
        out.insert("rig".into(), rig_table(doc.get("rig"))?);
    }
    Ok(Value::Object(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::check::config_error;
    use crate::config::magnum;

    fn step() -> Value {
        json!({"type": "step", "pose": [1.15, -0.35, 0.0]})
    }

    fn planar(change: impl FnOnce(&mut Value)) -> Result<Value> {
        let mut doc = json!({"controller": {"type": "proportional", "gain": 30}, "simulation": {"duration": 2}, "reference": step()});
        change(&mut doc);
        validate_scenario(&doc, &ScenarioPlant::Planar(&magnum()))
    }

    fn rig(change: impl FnOnce(&mut Value)) -> Result<Value> {
        let mut doc = json!({"controller": {"type": "proportional", "gain": 30.0}, "simulation": {"duration": 2.0},
                             "reference": {"type": "travel", "start": [0.5, 0.0, 0.0], "travel": 0.1, "frequency": 0.5, "periods": 1}});
        change(&mut doc);
        validate_scenario(&doc, &ScenarioPlant::Rig(&RigConfig::default()))
    }

    fn field(r: Result<Value>) -> String {
        match r {
            Err(Error::Config { field, .. }) => field,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn defaults_are_the_scenario_defaults() {
        let out = planar(|_| ()).unwrap();
        assert_eq!(out["simulation"]["mode"], "continuous");
        assert_eq!(out["simulation"]["integrator"], "dopri5");
        assert_eq!(out["simulation"]["duration"], json!(2.0));
        assert_eq!(out["controller"], json!({"type": "proportional", "gain": 30.0}));
        assert_eq!(out["controller_document"], json!({"type": "proportional", "gain": 30.0, "target": [1.15, -0.35, 0.0]}));
        assert!(out["simulation"].get("dt").is_none());
        let out = rig(|_| ()).unwrap();
        assert_eq!((out["simulation"]["mode"].as_str(), out["simulation"]["dt"].as_f64()), (Some("sampled"), Some(1e-4)));
        assert_eq!(out["reference"]["axis"], json!([1.0, 0.0, 0.0]));
        assert!(out["rig"]["sensors"].is_object() && out["rig"]["network_delay"].is_u64());
    }

    #[test]
    fn errors_name_the_field() {
        let sim = |s: Value| planar(move |d| d["simulation"] = s);
        assert_eq!(field(sim(json!({"duration": 1.0, "mode": "fast"}))), "simulation.mode");
        assert_eq!(field(sim(json!({"duration": 1.0, "tolerance": 1e-3}))), "simulation.tolerance");
        assert_eq!(field(sim(json!({"duration": 1.0, "period": 30.0}))), "simulation.period");
        assert_eq!(field(sim(json!({"duration": 1.0, "record_every": 0}))), "simulation.record_every");
        assert_eq!(field(sim(json!({"period": 1.0}))), "simulation.duration");
        assert_eq!(field(rig(|d| d["simulation"]["mode"] = json!("continuous"))), "simulation.mode");
        assert_eq!(field(planar(|d| d["reference"]["pose"] = json!([1.0, 2.0]))), "reference.pose");
        assert_eq!(field(rig(|d| d["rig"] = json!({"sensors": {"pressure_noise": -1.0}}))), "rig.sensors.pressure_noise");
        assert_eq!(field(planar(|d| d["controller"]["gain"] = json!(-1.0))), "controller.gain");
        assert_eq!(field(planar(|d| d["controller"]["k_int"] = json!(1.0))), "controller.k_int");
        assert_eq!(field(planar(|d| d["controller"] = json!({"gain": 1.0}))), "controller.type");
        assert_eq!(field(planar(|d| d["controller"] = json!({"type": "proportional"}))), "controller.gain");
        let tanh = json!({"type": "friction_tracking", "abs_form": {"type": "tanh"}});
        assert_eq!(field(planar(|d| d["controller"] = tanh)), "controller.abs_form.eps");
        assert_eq!(field(rig(|d| d["reference"] = step())), "reference.type");
    }

    #[test]
    fn absurd_values_are_refused_naming_the_field_and_the_range() {
        let message = |r: Result<Value>| {
            let (field, message) = config_error(r);
            format!("{field}: {message}")
        };
        let dsc = |key: &str, v: Value| {
            let mut c = json!({"type": "dsc", "w_theta_robot": [0.3], "w_theta_object": [0.3], "w_phi": [8e-12, 2e6], "lambda": 100.0, "tau0": 0.005});
            c[key] = v;
            rig(move |d| d["controller"] = c)
        };
        dsc("k_int", json!(3.0)).unwrap();
        for (key, v, want) in [
            ("k_int", json!(1e300), "controller.k_int: must lie in [0, 1e6], got 1e300"),
            ("theta_hat0_scale_robot", json!(1e300), "controller.theta_hat0_scale_robot: must be positive and at most 1e6 × nominal, got 1e300"),
            ("phi_hat0_scale", json!(-1.0), "controller.phi_hat0_scale: must be positive"),
            ("k_f", json!([100.0, "inf"]), "controller.k_f[1]: must be positive and at most 1e9 1/s, got inf"),
            ("tau0", json!(1e-9), "controller.tau0: must lie in [1e-6, 100] s"),
        ] {
            let m = message(dsc(key, v));
            assert!(m.starts_with(want) && m.len() < 120, "{m}");
        }
        let travel = |f: f64| rig(move |d| d["reference"]["frequency"] = json!(f));
        assert!(travel(500.0).is_ok());
        assert!(message(travel(1e300)).starts_with("reference.frequency: must lie in [1e-6, 1000] Hz"));
        // above the Nyquist frequency of the 1 ms period, below the fixed bound
        assert!(message(travel(501.0)).starts_with("reference.frequency: must be positive and at most 500 Hz"));
        let slow = |d: &mut Value| {
            d["reference"]["frequency"] = json!(600.0);
            d["simulation"]["period"] = json!(1e-4);
        };
        assert!(rig(slow).is_ok());
        assert!(message(rig(|d| d["rig"] = json!({"sensors": {"pressure_noise": 1e300}}))).starts_with("rig.sensors.pressure_noise: must lie in [0, 1e8] Pa"));
    }

    #[test]
    fn a_single_gain_becomes_a_list() {
        let dsc = json!({"type": "dsc", "lambda": 100, "k_d": [200.0], "tau0": 0.005, "w_theta_robot": 0.3, "w_theta_object": [0.3]});
        let out = rig(|d| d["controller"] = dsc).unwrap();
        assert_eq!(out["controller"]["lambda"], json!([100.0]));
        assert_eq!(out["controller"]["tau0"], json!([0.005]));
        assert_eq!(out["controller"]["k_d"], json!([200.0]));
        assert_eq!(out["controller"]["w_theta_robot"], json!([0.3]));
    }
}
