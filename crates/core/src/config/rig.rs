//! Configuration of the experimental rig of thesis Ch. 8 (SPEC §5): the two
//! cylinders, their valves and supply, LuGre friction, the two-part object and
//! its spring; plain serde structs with documented units and defaults, checked
//! by [`RigConfig::validate`] (errors name the field). The plant built from it
//! is [`crate::model::rig::RigPlant`].

use serde::{Deserialize, Serialize};

use crate::config::check::{self, check_all, limits::*, num, Domain::{Positive, Range}};
use crate::config::json::{from_json_value, readable};
use crate::error::{Error, Result};

/// Pressure across each valve land at which the rated flow is given (Pa): the
/// rated flow at 21 MPa valve drop is reached with 10.5 MPa across each land.
pub const RATED_LAND_DROP: f64 = 10.5e6;

fn d_name() -> String {
    "rig".into()
}
fn d_ps() -> f64 {
    8e6
}
fn d_umax() -> f64 {
    10.0
}
fn d_beta() -> f64 {
    689e6
}
fn d_line() -> f64 {
    4e-5
}
fn d_tau_s() -> f64 {
    0.02
}
fn d_ripple_hz() -> f64 {
    2.0
}
fn d_true() -> bool {
    true
}
fn d_k() -> f64 {
    602.54e3
}
fn d_c() -> f64 {
    200.0
}
fn d_actuators() -> [RigActuatorConfig; 2] {
    [
        RigActuatorConfig { stroke: 0.610, area: 6.334e-4, rated_flow_lpm: 34.0, rise_time: 2e-3, moving_mass: 2.0, direction: 1.0, x0: 0.20 },
        RigActuatorConfig { stroke: 0.203, area: 6.334e-4, rated_flow_lpm: 26.0, rise_time: 1.5e-3, moving_mass: 2.0, direction: -1.0, x0: 0.16 },
    ]
}
fn d_friction() -> RigFrictionConfig {
    RigFrictionConfig { sigma0: 2e5, sigma1: 400.0, sigma2: 200.0, f_st: 1300.0, f_sl: 1100.0, v_s: 0.002 }
}
fn d_object() -> RigObjectConfig {
    RigObjectConfig { mass_1: 3.0, mass_2: 1.5, stiffness: d_k(), damping: d_c(), rigid: false, f_int0: 0.0 }
}
fn d_hyd() -> RigHydraulicsConfig {
    serde_json::from_value(serde_json::json!({})).expect("defaults are complete")
}

/// The rig (defaults: SPEC §5; assumptions marked).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// Name.
    #[serde(default = "d_name")]
    pub name: String,
    /// Supply, valves and oil.
    #[serde(default = "d_hyd")]
    pub hydraulics: RigHydraulicsConfig,
    /// The two cylinders (actuator 1 left, actuator 2 right).
    #[serde(default = "d_actuators")]
    pub actuators: [RigActuatorConfig; 2],
    /// LuGre friction of each cylinder (Ch. 5 values with F_st 1300 N, F_sl 1100 N).
    #[serde(default = "d_friction")]
    pub friction: RigFrictionConfig,
    /// The spring-coupled object.
    #[serde(default = "d_object")]
    pub object: RigObjectConfig,
}

/// Supply, valves and oil of the rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigHydraulicsConfig {
    /// Nominal supply pressure P_s⁰ (Pa), 8 MPa; in (0, 1e9].
    #[serde(default = "d_ps")]
    pub supply_pressure: f64,
    /// Return pressure (Pa), in [0, 1e9] and below half the supply.
    #[serde(default)]
    pub return_pressure: f64,
    /// Input saturation (V), in (0, 1e3].
    #[serde(default = "d_umax")]
    pub u_max: f64,
    /// Bulk modulus (Pa) (assumption: the benchmark's 689 MPa); in (0, 1e11].
    #[serde(default = "d_beta")]
    pub bulk_modulus: f64,
    /// Line and dead volume of each chamber beyond the swept volume (m³) (assumption); in (0, 1e3].
    #[serde(default = "d_line")]
    pub line_volume: f64,
    /// Spool lag on (τ = rise time / 2.2 per valve); off = ideal valves.
    #[serde(default = "d_true")]
    pub valve_lag: bool,
    /// Supply ripple amplitude r (fraction of P_s⁰), in [0, 0.9]; ripple + droop < 0.9.
    #[serde(default)]
    pub supply_ripple: f64,
    /// Supply ripple frequency f_r (Hz), in (0, 1e5] ([`RIPPLE_HZ_MAX`]).
    #[serde(default = "d_ripple_hz")]
    pub supply_ripple_hz: f64,
    /// Supply droop δ (fraction of P_s⁰ lost at the rated flow of both valves), in [0, 0.9].
    #[serde(default)]
    pub supply_droop: f64,
    /// Supply-line time constant τ_s (s), in (0, 100].
    #[serde(default = "d_tau_s")]
    pub supply_tau: f64,
}

/// One rig cylinder with its valve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigActuatorConfig {
    /// Stroke (m): 0.610 (actuator 1), 0.203 (actuator 2); in (0, 100].
    pub stroke: f64,
    /// Piston area A_I = A_O (m²), bore 38.1 mm, rod 25.4 mm; in (0, 10].
    pub area: f64,
    /// Rated flow at full input, 10.5 MPa per land (L/min): 34 (D765), 26 (Moog 31); in (0, 1e5]
    /// ([`RATED_FLOW_MAX`]).
    pub rated_flow_lpm: f64,
    /// Valve rise time (s): 2 ms, 1.5 ms; in (0, 10] ([`RISE_TIME_MAX`]).
    pub rise_time: f64,
    /// Piston and rod mass (kg) (assumption); in (0, 1e6].
    pub moving_mass: f64,
    /// Direction d of extension along the line (exactly +1 or −1).
    pub direction: f64,
    /// Piston position at the start (m), strictly inside (0, stroke).
    pub x0: f64,
}

/// LuGre parameters of the rig cylinders.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigFrictionConfig {
    /// σ0 (N/m), in (0, 1e13].
    pub sigma0: f64,
    /// σ1 (N s/m), in [0, 1e9].
    pub sigma1: f64,
    /// σ2 (N s/m), in [0, 1e9].
    pub sigma2: f64,
    /// Stiction F_st (N), in (0, 1e7].
    pub f_st: f64,
    /// Slip F_sl (N), in (0, 1e7].
    pub f_sl: f64,
    /// Stribeck velocity (m/s), in (0, 10].
    pub v_s: f64,
}

/// The two-part object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigObjectConfig {
    /// Plates A+C on actuator 1 (kg) (assumption: 3.0 of the 4.5 kg); in (0, 1e6].
    pub mass_1: f64,
    /// Plate B on actuator 2 (kg), in (0, 1e6].
    pub mass_2: f64,
    /// Spring stiffness k (N/m), 602.54 N/mm; in (0, 1e13] (any value in [0, 1e13] when `rigid`).
    pub stiffness: f64,
    /// Spring damping c (N s/m) (assumption); in [0, 1e9].
    pub damping: f64,
    /// Treat the object as rigid (no spring states).
    #[serde(default)]
    pub rigid: bool,
    /// Spring tension at the start (N) (negative: squeezed); |f_int0| < A (P_s − 2 P_e).
    #[serde(default)]
    pub f_int0: f64,
}

impl Default for RigConfig {
    fn default() -> Self {
        serde_json::from_value(serde_json::json!({})).expect("defaults are complete")
    }
}

impl RigConfig {
    /// Parse from JSON; a bad, missing or unknown field is an error naming it (`plant.object.mass_1`).
    pub fn from_json_str(s: &str) -> Result<Self> {
        let v: serde_json::Value = serde_json::from_str(s).map_err(|e| Error::config("plant", readable(&e.to_string())))?;
        from_json_value("plant", v)
    }

    /// Check every field's domain (ranges with units: the field docs and
    /// [`crate::config::check::limits`]); errors name the field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let h = &self.hydraulics;
        let (fr, o) = (&self.friction, &self.object);
        let stiffness = if o.rigid { Range(0.0, STIFFNESS, "N/m") } else { Positive(STIFFNESS, "N/m") };
        check_all("", &[
            ("hydraulics.supply_pressure", h.supply_pressure, Positive(PRESSURE, "Pa")),
            ("hydraulics.return_pressure", h.return_pressure, Range(0.0, PRESSURE, "Pa")),
            ("hydraulics.u_max", h.u_max, Positive(VOLTAGE, "V")),
            ("hydraulics.bulk_modulus", h.bulk_modulus, Positive(BULK_MODULUS, "Pa")),
            ("hydraulics.line_volume", h.line_volume, Positive(VOLUME, "m³")),
            ("hydraulics.supply_ripple", h.supply_ripple, Range(0.0, 0.9, "")),
            ("hydraulics.supply_ripple_hz", h.supply_ripple_hz, Positive(RIPPLE_HZ_MAX, "Hz")),
            ("hydraulics.supply_droop", h.supply_droop, Range(0.0, 0.9, "")),
            ("hydraulics.supply_tau", h.supply_tau, Positive(TIME_CONSTANT, "s")),
        ])?;
        check::lugre(fr.sigma0, fr.sigma1, fr.sigma2, fr.f_st, fr.f_sl, fr.v_s, true)?;
        check_all("object.", &[
            ("mass_1", o.mass_1, Positive(MASS, "kg")),
            ("mass_2", o.mass_2, Positive(MASS, "kg")),
            ("stiffness", o.stiffness, stiffness),
            ("damping", o.damping, Range(0.0, DAMPING, "N s/m")),
            ("f_int0", o.f_int0, Range(-FORCE, FORCE, "N")),
        ])?;
        if h.supply_ripple + h.supply_droop >= 0.9 {
            return Err(Error::config("hydraulics.supply_droop", "ripple + droop must stay below 0.9 of the supply"));
        }
        for (i, a) in self.actuators.iter().enumerate() {
            check_all(&format!("actuators[{i}]."), &[
                ("stroke", a.stroke, Positive(LENGTH, "m")),
                ("area", a.area, Positive(AREA, "m²")),
                ("rated_flow_lpm", a.rated_flow_lpm, Positive(RATED_FLOW_MAX, "L/min")),
                ("rise_time", a.rise_time, Positive(RISE_TIME_MAX, "s")),
                ("moving_mass", a.moving_mass, Positive(MASS, "kg")),
            ])?;
            check::sign(&format!("actuators[{i}].direction"), a.direction)?;
            if !(a.x0.is_finite() && a.x0 > 0.0 && a.x0 < a.stroke) {
                return Err(Error::config(format!("actuators[{i}].x0"), format!("must lie inside the stroke (0, {}) m, got {}", num(a.stroke), num(a.x0))));
            }
        }
        if h.return_pressure >= 0.5 * h.supply_pressure {
            return Err(Error::config("hydraulics.return_pressure", format!("must be below half the supply ({} Pa), got {}", num(0.5 * h.supply_pressure), num(h.return_pressure))));
        }
        // the start state holds the preload with chamber pressures P_s/2 ± F/(2A) inside [P_e, P_s]
        let f_max = self.actuators.iter().map(|a| a.area).fold(f64::INFINITY, f64::min) * (h.supply_pressure - 2.0 * h.return_pressure);
        if o.f_int0.abs() >= f_max {
            return Err(Error::config("object.f_int0", format!("|f_int0| must be below A (P_s − 2 P_e) = {f_max:.0} N, got {}", num(o.f_int0))));
        }
        Ok(())
    }
}

/// Largest supply-ripple frequency (Hz): a pump's piston frequency is a few hundred hertz.
pub const RIPPLE_HZ_MAX: f64 = 1e5;
/// Largest rated valve flow (L/min): the largest servovalves pass a few thousand.
pub const RATED_FLOW_MAX: f64 = 1e5;
/// Largest valve rise time (s).
pub const RISE_TIME_MAX: f64 = 10.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(cfg: &RigConfig) -> (String, String) {
        check::config_error(cfg.validate())
    }

    #[test]
    fn every_bound_names_its_field() {
        assert!(RigConfig::default().validate().is_ok());
        type Set = fn(&mut RigConfig, f64);
        let cases: [(&str, Set); 6] = [
            ("hydraulics.supply_pressure", |c, v| c.hydraulics.supply_pressure = v),
            ("hydraulics.supply_ripple_hz", |c, v| c.hydraulics.supply_ripple_hz = v),
            ("actuators[1].stroke", |c, v| c.actuators[1].stroke = v),
            ("actuators[0].rated_flow_lpm", |c, v| c.actuators[0].rated_flow_lpm = v),
            ("object.stiffness", |c, v| c.object.stiffness = v),
            ("friction.f_sl", |c, v| c.friction.f_sl = v),
        ];
        for (field, set) in cases {
            for v in [1e300, -1.0, 0.0, f64::NAN, f64::NEG_INFINITY] {
                let mut cfg = RigConfig::default();
                set(&mut cfg, v);
                let (f, msg) = field_of(&cfg);
                assert_eq!(f, field, "{v}");
                assert!(msg.contains("at most") && msg.len() < 120, "{field} = {v}: {msg}");
            }
        }
        // a stiff spring of 1e12 N/m is a rigid link, not an error
        let mut cfg = RigConfig::default();
        cfg.object.stiffness = 1e12;
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn json_errors_name_the_field() {
        let (field, message) = check::config_error(RigConfig::from_json_str(r#"{"hydraulics": {"supply_pressure": "inf"}}"#));
        assert_eq!((field.as_str(), message.as_str()), ("plant.hydraulics.supply_pressure", "must be a finite number, got inf"));
    }
}
