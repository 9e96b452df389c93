//! Domains of the numeric fields: the interval of values a field admits, with its unit, checked
//! before a run starts. Errors name the dotted field as the user wrote it (`controller.k_f[1]`,
//! `reference.frequency`, `rig.sensors.pressure_noise`) and give the interval and the value in a
//! readable form (`1e300`, never a 300-digit decimal).
//!
//! The bounds are wide: far above any sensible tuning, far below the magnitudes (1e300) at which
//! the arithmetic of a run overflows. Controller tables are checked key by key against
//! [`CONTROLLER_DOMAINS`] by [`check_table`] (the factories of `control::spec` call it on the table
//! as written, before it is read); the references and the rig loop check their typed fields with

use serde_json::{Map, Value};

use crate::config::check::{check, limits, Domain};
use crate::error::Result;

/// Largest feedback gain (λ, K_p, L_p, K_d, K_F, K_I, the P gain, the observer gains Γ_z):
/// 1e9 in SI units (1/s, N/m, N s/m, V/m …), five orders above the stiffest shipped tuning
/// (K_p = 1e4 N/m of Ch. 4).
pub const GAIN_MAX: f64 = 1e9;
/// Adaptation gains and weights (Γ, w) span the magnitudes of the parameters they adapt, from
/// w_φ = 8e-12 (rig) to w_σ0 = 2e9 (Ch. 7), and 1e-30 is the studies' way to switch one
/// adaptation off: admitted in [1e-40, 1e40], where their products and reciprocals (the laws use
/// Γ⁻¹) stay far from overflow.
pub const ADAPTATION: Domain = Domain::Range(1e-40, 1e40, "SI");
/// Largest internal-force feedback gain K_int (dimensionless; shipped: 0–20). Stiff values below
/// it are the adaptive integrator's step limits' concern, not the domain's.
pub const K_INT_MAX: f64 = 1e6;
/// Largest force or torque of a setpoint or an initial estimate (N, N m): the configuration's
/// largest force, 1e7 N, some 500 times the stall force of a benchmark cylinder (P_s A_I ≈ 22 kN).
pub const FORCE_MAX: f64 = limits::FORCE;
/// Largest time of a schedule (s): 1e7 s, about 116 days.
pub const TIME_MAX: f64 = 1e7;
/// Largest pose coordinate of a target or a reference (m, m, rad): 1e3, far outside any workspace.
pub const POSE_MAX: f64 = 1e3;
/// Largest magnitude of an explicit parameter estimate or projection bound (SI): 1e15, a million
/// times the largest nominal parameter (the bulk modulus β ≈ 7e8 Pa).
pub const PARAM_MAX: f64 = 1e15;
/// Scales of the initial estimates and of the default projection bounds (× nominal): (0, 1e6].
pub const SCALE: Domain = Domain::Positive(1e6, "× nominal");

/// The keys a domain applies to, and the domain.
pub type KeyDomains = (&'static [&'static str], Domain);

/// The domain of every numeric key of a `[controller]` table (of any type; a key means the same
/// in every controller that has it), by dotted key within the table; a list takes the domain for
/// each entry. The `reference` and `nominal` sub-tables are checked by their own types.
pub const CONTROLLER_DOMAINS: &[KeyDomains] = &[
    (&["gain"], Domain::Positive(GAIN_MAX, "V/m")),
    (&["lambda", "lambda1", "lambda2", "k_f", "gamma_z0", "gamma_z1"], Domain::Positive(GAIN_MAX, "1/s")),
    (&["k_p", "l_p"], Domain::Positive(GAIN_MAX, "N/m or N m/rad")),
    (&["k_d", "k_d2"], Domain::Positive(GAIN_MAX, "N s/m")),
    (&["k_i", "k_i_late"], Domain::Range(0.0, GAIN_MAX, "SI")),
    (&["k_i_switch_time"], Domain::Range(0.0, TIME_MAX, "s")),
    (&["k_int"], Domain::Range(0.0, K_INT_MAX, "")),
    // τ0 of the DSC filter: from 1 µs (a thousandth of the controller period) to the largest time constant, 100 s
    (&["tau0"], Domain::Range(1e-6, limits::TIME_CONSTANT, "s")),
    (
        &[
            "gamma", "gamma_f", "gamma_phi", "gamma_theta_robot", "gamma_theta_object", "gamma_theta_sigma12", "gamma_sigma0",
            "gamma_sigma1", "w_theta_robot", "w_theta_object", "w_theta_sigma12", "w_phi", "w_sigma0", "w_sigma1",
        ],
        ADAPTATION,
    ),
    (&["f_int_d", "g_hat0", "g_e_hat0"], Domain::Range(-FORCE_MAX, FORCE_MAX, "N or N m")),
    (&["theta_hat0_scale_robot", "theta_hat0_scale_object", "friction_hat0_scale", "phi_hat0_scale", "bound_lower_scale", "bound_upper_scale"], SCALE),
    (
        &["theta_lower", "theta_upper", "phi_lower", "phi_upper", "sigma0_lower", "sigma0_upper", "sigma1_lower", "sigma1_upper", "estimates_hat0"],
        Domain::Range(-PARAM_MAX, PARAM_MAX, "SI"),
    ),
    // bristle deflections are micrometres; a metre is far outside the model
    (&["z_hat0"], Domain::Range(-1.0, 1.0, "m")),
    (&["abs_form.eps"], Domain::Positive(1e3, "m/s")),
    (&["abs_form.k_ds"], Domain::Range(0.0, GAIN_MAX, "N s/m")),
    (&["alpha"], Domain::Range(0.0, 1.0, "")),
    (&["target"], Domain::Range(-POSE_MAX, POSE_MAX, "m, m, rad")),
    // (start time s, pose): the looser of the two bounds
    (&["targets"], Domain::Range(-TIME_MAX, TIME_MAX, "s; m, m, rad")),
];

/// The domain of `key` in `domains`.
fn domain_of(domains: &[KeyDomains], key: &str) -> Option<Domain> {
    domains.iter().find(|(keys, _)| keys.contains(&key)).map(|(_, d)| *d)
}

/// A non-finite number as the bindings send it (its text: `nan`, `inf`, `-inf`).
fn non_finite_text(s: &str) -> Option<f64> {
    match s.to_ascii_lowercase().as_str() {
        "nan" => Some(f64::NAN),
        "inf" | "+inf" | "infinity" => Some(f64::INFINITY),
        "-inf" | "-infinity" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// Check one value of `key` (a number, the text of a non-finite number, a list or a sub-table)
/// against its domain; `field` is its dotted name. Other types are left to the deserializer.
fn check_value(domains: &[KeyDomains], key: &str, field: &str, v: &Value) -> Result<()> {
    let x = match v {
        Value::Object(m) => return walk(domains, &format!("{key}."), &format!("{field}."), m, &[]),
        Value::Array(a) => return a.iter().enumerate().try_for_each(|(k, e)| check_value(domains, key, &format!("{field}[{k}]"), e)),
        Value::Number(n) => n.as_f64(),
        Value::String(s) => non_finite_text(s),
        _ => None,
    };
    match (domain_of(domains, key), x) {
        (Some(d), Some(x)) => check(field, x, d),
        _ => Ok(()),
    }
}

/// [`check_value`] for every entry of `table` but those in `skip`, keys and fields prefixed.
fn walk(domains: &[KeyDomains], key_prefix: &str, field_prefix: &str, table: &Map<String, Value>, skip: &[&str]) -> Result<()> {
    let keys = table.iter().filter(|(k, _)| !skip.contains(&k.as_str()));
    keys.into_iter().try_for_each(|(k, v)| check_value(domains, &format!("{key_prefix}{k}"), &format!("{field_prefix}{k}"), v))
}

/// Check every numeric leaf of `table` (a `[controller]` table as written, its sub-tables and lists
/// included) against `domains`, naming `prefix.key`, `prefix.key[k]` or `prefix.sub.key`; the keys
/// of `skip` (sub-tables with their own checks) are not visited, keys without a domain are left to
/// the table's deserializer (which refuses unknown ones).
pub fn check_table(prefix: &str, table: &Map<String, Value>, domains: &[KeyDomains], skip: &[&str]) -> Result<()> {
    walk(domains, "", &format!("{prefix}."), table, skip)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::accel_feedback::AccelFeedbackConfig;
    use crate::control::dsc::DscConfig;
    use crate::control::friction_tracking::FrictionTrackingConfig;
    use crate::control::reference::{lift, REST_POSE};
    use crate::control::regulating::{RegulatingConfig, RegulatingVariant};
    use crate::control::tracking::TrackingConfig;
    use crate::config::check::config_error;
    use serde_json::json;

    /// The dotted keys of `v` that hold a number (in a list or not), but those under `reference`.
    fn numeric_keys(prefix: &str, v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => m.iter().filter(|(k, _)| *k != "reference").for_each(|(k, v)| numeric_keys(&format!("{prefix}{k}."), v, out)),
            Value::Array(a) => a.iter().for_each(|e| numeric_keys(prefix, e, out)),
            Value::Number(_) => out.push(prefix.trim_end_matches('.').to_string()),
            _ => {}
        }
    }

    #[test]
    fn tables_name_the_leaf() {
        let t = |v: Value| check_table("controller", v.as_object().unwrap(), CONTROLLER_DOMAINS, &["reference"]);
        assert!(t(json!({"type": "dsc", "k_f": [100.0, 200.0], "k_int": 0, "adapt": false, "reference": {"v_max": -1}})).is_ok());
        let (f, m) = config_error(t(json!({"k_f": [100.0, 1e300]})));
        assert_eq!(f, "controller.k_f[1]");
        assert!(m.contains("at most 1e9 1/s") && m.contains("got 1e300") && m.len() < 80, "{m}");
        assert_eq!(config_error(t(json!({"k_int": -1.0}))).0, "controller.k_int");
        assert_eq!(config_error(t(json!({"tau0": "nan"}))).0, "controller.tau0");
        assert_eq!(config_error(t(json!({"abs_form": {"type": "tanh", "eps": 0.0}}))).0, "controller.abs_form.eps");
        assert_eq!(config_error(t(json!({"targets": [[0.0, [1.0, "inf", 0.0]]]}))).0, "controller.targets[0][1][1]");
        // a wrong type is left to the deserializer, which names the field too
        assert!(t(json!({"k_f": "fast", "bogus": 1e300})).is_ok());
    }

    #[test]
    fn every_numeric_field_of_every_controller_has_a_domain() {
        let r = lift(REST_POSE, 0.2);
        let mut regulating = RegulatingConfig::new(RegulatingVariant::Payload, 50.0, 1e-4, 10.0, 1.0, REST_POSE);
        (regulating.k_i_late, regulating.k_i_switch_time) = (Some(vec![0.1]), Some(10.0));
        let mut friction = FrictionTrackingConfig::chapter6(r.clone());
        friction.abs_form = crate::control::friction_comp::AbsForm::Tanh { eps: 1e-3, k_ds: 10.0 };
        let tables = [
            serde_json::to_value(DscConfig::chapter7(r.clone())).unwrap(),
            serde_json::to_value(friction).unwrap(),
            serde_json::to_value(AccelFeedbackConfig::chapter6(r.clone())).unwrap(),
            serde_json::to_value(TrackingConfig::chapter4(r)).unwrap(),
            serde_json::to_value(regulating).unwrap(),
            json!({"gain": 30.0, "target": REST_POSE, "alpha": [0.5, 0.5], "z_hat0": [0.0]}),
        ];
        let mut keys = Vec::new();
        tables.iter().for_each(|t| numeric_keys("", t, &mut keys));
        for k in ["k_p", "tau0", "w_sigma0", "abs_form.eps", "k_i_switch_time", "targets", "estimates_hat0"] {
            assert!(keys.iter().any(|x| x == k) || k == "estimates_hat0", "{k} not seen: {keys:?}");
        }
        let missing: Vec<_> = keys.iter().filter(|k| domain_of(CONTROLLER_DOMAINS, k).is_none()).collect();
        assert!(missing.is_empty(), "numeric controller fields without a domain: {missing:?}");
    }
}
