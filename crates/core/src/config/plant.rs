//! Plant configuration: plain serde structs with documented units.
//!
//! The same field names are used in Rust, in Python and in the TOML files
//! (`python/cohydra/data/magnum.toml` is the canonical benchmark of SPEC §2).
//! Angles in configuration files are in degrees and their names end in
//! `_deg`; they are converted to radians when the model is built.
//! Unknown keys are rejected, and [`PlantConfig::validate`] (in `plant_check`) checks every
//! field's domain and every physical constraint, naming the offending field.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

fn default_gravity() -> f64 {
    9.81
}

/// Complete description of a plant: robots, hydraulics, friction, object, ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Name of the configuration (informational).
    #[serde(default)]
    pub name: String,
    /// Gravitational acceleration along −y (m/s²), in [0, 100] ([`GRAVITY_MAX`]).
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Supply, valves and chamber-model settings shared by all cylinders.
    pub hydraulics: HydraulicsConfig,
    /// Friction model of every cylinder.
    pub friction: FrictionConfig,
    /// The carried rigid object.
    pub object: ObjectConfig,
    /// Optional compliant ground under the object centre.
    #[serde(default)]
    pub ground: GroundConfig,
    /// Initial condition rule.
    pub initial: InitialConfig,
    /// The robots, in order (robot 1 first).
    pub robots: Vec<RobotConfig>,
}

/// Hydraulic supply and valve settings (Table 3.2, SPEC §3.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HydraulicsConfig {
    /// Supply pressure P_s (Pa, gauge), in (0, 1e9].
    pub supply_pressure: f64,
    /// Return (tank) pressure P_e (Pa, gauge), in [−1e6, 1e9] and below `supply_pressure`.
    #[serde(default)]
    pub return_pressure: f64,
    /// Valve input saturation |u| ≤ u_max (V), in (0, 1e3].
    #[serde(default = "default_u_max")]
    pub u_max: f64,
    /// Width of the laminar region of the regularized orifice law (Pa).
    /// q = K x_sp Δp / (Δp² + dp_lam²)^(1/4). Default 0.1 % of P_s; in (0, 1e9].
    #[serde(default)]
    pub dp_lam: Option<f64>,
    /// Cavitation floor p_cav (Pa, gauge): no chamber pressure falls below it. In [−1e6, 1e9] and
    /// below `return_pressure`.
    #[serde(default = "default_p_cav")]
    pub p_cav: f64,
    /// Width of the band above p_cav in which the effective bulk modulus of
    /// an emptying chamber falls smoothly to zero (Pa), in (0, 1e9].
    #[serde(default = "default_cav_band")]
    pub cav_band: f64,
    /// Whether a relief valve vents each chamber above `p_relief`.
    #[serde(default = "default_true")]
    pub relief: bool,
    /// Relief pressure (Pa). Default 1.2 P_s; given, in [−1e6, 1e9] and above `supply_pressure`.
    #[serde(default)]
    pub p_relief: Option<f64>,
    /// Relief flow gain (m³/(s·Pa)): q_relief = relief_gain · max(0, p − p_relief).
    /// The default 4e-10 passes a servovalve's full flow (≈ 3e-4 m³/s) at ≈ 10 %
    /// override of the relief pressure, and keeps β k_r / V_min below the RK4
    /// stability limit at dt = 1e-4 s. In [0, 1e-6] ([`RELIEF_GAIN_MAX`]).
    #[serde(default = "default_relief_gain")]
    pub relief_gain: f64,
    /// Servovalve spool time constant τ (s): the spool follows the saturated
    /// input as a first-order lag, τ ẋ_sp = sat(u) − x_sp (SPEC §5; a rated
    /// rise time t_r gives τ = t_r / 2.2). The default 0 is an ideal valve
    /// (x_sp = sat(u) at every instant, no spool states), as in the thesis. In [0, 1] s
    /// ([`VALVE_TAU_MAX`]).
    #[serde(default)]
    pub valve_tau: f64,
}

fn default_u_max() -> f64 {
    10.0
}
fn default_p_cav() -> f64 {
    -1.0e5
}
fn default_cav_band() -> f64 {
    2.0e5
}
fn default_true() -> bool {
    true
}
fn default_relief_gain() -> f64 {
    4.0e-10
}

/// Friction model selector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrictionModel {
    /// LuGre (2.31)–(2.33).
    Lugre,
    /// Viscous only, F_fr = k_damp ẋ (the friction-free chapters, (3.6)).
    Viscous,
    /// No friction at all (energy-conservation checks).
    None,
}

/// Cylinder friction parameters (LuGre (2.31)–(2.33), or viscous).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionConfig {
    /// Which model is active.
    pub model: FrictionModel,
    /// Viscous coefficient of the `viscous` model (N s/m), in [0, 1e9].
    #[serde(default = "default_k_damp")]
    pub k_damp: f64,
    /// LuGre bristle stiffness σ0 (N/m), in [0, 1e13] (> 0 with the LuGre model).
    #[serde(default = "default_sigma0")]
    pub sigma0: f64,
    /// LuGre bristle damping σ1 (N s/m), in [0, 1e9].
    #[serde(default = "default_sigma1")]
    pub sigma1: f64,
    /// LuGre viscous coefficient σ2 (N s/m), in [0, 1e9].
    #[serde(default = "default_k_damp")]
    pub sigma2: f64,
    /// Stiction force F_st (N), in [0, 1e7] (> 0 with the LuGre model).
    #[serde(default = "default_f_st")]
    pub f_st: f64,
    /// Coulomb (slip) force F_sl (N), in [0, 1e7] (> 0 with the LuGre model).
    #[serde(default = "default_f_sl")]
    pub f_sl: f64,
    /// Stribeck velocity ẋ_s (m/s), in [0, 10] (> 0 with the LuGre model).
    #[serde(default = "default_v_s")]
    pub v_s: f64,
}

fn default_k_damp() -> f64 {
    200.0
}
fn default_sigma0() -> f64 {
    2.0e5
}
fn default_sigma1() -> f64 {
    400.0
}
fn default_f_st() -> f64 {
    1100.0
}
fn default_f_sl() -> f64 {
    900.0
}
fn default_v_s() -> f64 {
    0.002
}

/// The carried rigid object (payload).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectConfig {
    /// Mass (kg), in (0, 1e6].
    pub mass: f64,
    /// Moment of inertia about the centre of mass (kg m²), in (0, 1e7].
    pub inertia: f64,
    /// Width of the drawn box (m), for figures only; in [0, 100].
    #[serde(default)]
    pub width: f64,
    /// Height of the drawn box (m), for figures only; in [0, 100].
    #[serde(default)]
    pub height: f64,
}

/// Unilateral compliant support under the object centre (SPEC §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundConfig {
    /// Whether the ground is present.
    #[serde(default)]
    pub enabled: bool,
    /// Ground level y_g (m), in [−100, 100].
    #[serde(default = "default_y_g")]
    pub y_g: f64,
    /// Stiffness k_g (N/m), in (0, 1e13].
    #[serde(default = "default_k_g")]
    pub k_g: f64,
    /// Damping c_g (N s/m), in [0, 1e9].
    #[serde(default = "default_c_g")]
    pub c_g: f64,
}

fn default_y_g() -> f64 {
    -0.55
}
fn default_k_g() -> f64 {
    1.0e6
}
fn default_c_g() -> f64 {
    1.0e4
}

impl Default for GroundConfig {
    fn default() -> Self {
        GroundConfig { enabled: false, y_g: default_y_g(), k_g: default_k_g(), c_g: default_c_g() }
    }
}

/// Static initial-state rule (SPEC §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialConfig {
    /// Object pose (x_o (m), y_o (m), ψ_o (rad)): positions in [−100, 100] m, ψ_o in [−2π, 2π].
    pub pose: [f64; 3],
    /// With the ground on and the pose at or below ground level: start
    /// settled on the ground, y_o = y_g − m g / k_g.
    #[serde(default = "default_true")]
    pub settle_on_ground: bool,
    /// Desired internal force held at rest, F_int^d (N, N, N m), each in [−1e7, 1e7].
    #[serde(default)]
    pub f_int: [f64; 3],
}

/// One planar 3R hydraulic robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Name (informational).
    #[serde(default)]
    pub name: String,
    /// Base position (m), each in [−100, 100].
    pub base: [f64; 2],
    /// Base angle θ_b (deg), in [−360, 360].
    #[serde(default)]
    pub base_angle_deg: f64,
    /// Mirror image of a standard arm: joint ranges, elbow branch and actuator
    /// formulas use −q_j where a standard arm uses q_j (SPEC §2).
    #[serde(default)]
    pub mirror: bool,
    /// Elbow branch: +1 takes s·q2 > 0 (s = −1 if mirrored), −1 the other (exactly ±1).
    #[serde(default = "default_elbow")]
    pub elbow: f64,
    /// Link lengths l_j (m), each in (0, 100].
    pub link_lengths: [f64; 3],
    /// Link masses m_j (kg), each in (0, 1e6].
    pub link_masses: [f64; 3],
    /// Link inertias about their centres of mass I_j (kg m²), each in (0, 1e7].
    pub link_inertias: [f64; 3],
    /// Distance of each link's centre of mass from its joint a_j (m), each in [0, 100].
    pub link_com: [f64; 3],
    /// Ranges of s·q_j (deg), [[lo, hi]; 3]: ends in [−360, 360], lo < hi, width ≤ 360.
    pub joint_range_deg: [[f64; 2]; 3],
    /// Grasp point r_e in the object frame (m), each in [−100, 100].
    pub grasp_point: [f64; 2],
    /// Absolute end-effector (link 3) angle when ψ_o = 0 (deg), in [−360, 360].
    pub grasp_angle_deg: f64,
    /// Load share α^i of (2.14), in (0, 1]; Σα = 1.
    pub alpha: f64,
    /// Internal-force coefficient b^i of (2.15), in [−100, 100] ([`B_MAX`]); Σb = 0.
    pub b: f64,
    /// The three joint actuators, joint 1 first.
    pub actuators: [ActuatorConfig; 3],
}

fn default_elbow() -> f64 {
    1.0
}

/// A hydraulic cylinder with its triangle mount and servovalve (Table 3.2, SPEC §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Triangle side a (m), in (0, 100].
    pub mount_a: f64,
    /// Triangle side b (m), in (0, 100].
    pub mount_b: f64,
    /// Mount angle γ at the lower end of the joint range (deg): γ stays inside (0°, 180°) over the range.
    pub gamma_lo_deg: f64,
    /// Stroke (m); x ∈ [0, stroke]. In (0, 100].
    pub stroke: f64,
    /// Blind-side area A_I (m²), in (0, 10].
    pub area_in: f64,
    /// Rod-side area A_O (m²), in (0, 10].
    pub area_out: f64,
    /// Blind-side volume at x = 0, V̄_I (m³), in (0, 1e3].
    pub dead_volume_in: f64,
    /// Rod-side volume at x = 0, V̄_O (m³), in (0, 1e3] and above A_O · stroke.
    pub dead_volume_out: f64,
    /// Valve flow gain K = C_d w √(2/ρ) (m^(5/2)/(s·√kg) … i.e. √(m⁵/kg)), in (0, 1] ([`VALVE_GAIN_MAX`]).
    pub valve_gain: f64,
    /// Spool gain K_sp (m/V), in (0, 1] ([`SPOOL_GAIN_MAX`]).
    pub spool_gain: f64,
    /// Effective bulk modulus β (Pa), in (0, 1e11].
    pub bulk_modulus: f64,
}

impl PlantConfig {
    /// Parse a TOML document; unknown keys and wrong shapes name their field.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let de = toml::Deserializer::parse(text)
            .map_err(|e| Error::config("<toml>", e.to_string()))?;
        let cfg: PlantConfig = serde_path_to_error::deserialize(de)
            .map_err(|e| field_error(&e.path().to_string(), e.inner().message()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parse a JSON document (what the Python layer sends); validated.
    pub fn from_json_str(text: &str) -> Result<Self> {
        let mut de = serde_json::Deserializer::from_str(text);
        let cfg: PlantConfig = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            field_error(&e.path().to_string(), &e.inner().to_string())
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Serialize to JSON (defaults filled in).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("configuration serializes")
    }

    /// Number of cylinders (3 per robot).
    pub fn n_cylinders(&self) -> usize {
        3 * self.robots.len()
    }

    /// Laminar region width, with its default of 0.1 % of P_s.
    pub fn dp_lam(&self) -> f64 {
        self.hydraulics.dp_lam.unwrap_or(1e-3 * self.hydraulics.supply_pressure)
    }

    /// Relief pressure, with its default of 1.2 P_s.
    pub fn p_relief(&self) -> f64 {
        self.hydraulics.p_relief.unwrap_or(1.2 * self.hydraulics.supply_pressure)
    }
}

/// Largest gravitational acceleration (m/s²): ten times the Earth's.
pub const GRAVITY_MAX: f64 = 100.0;
/// Largest relief flow gain (m³/(s·Pa)): 2500 times the default 4e-10, which already passes a
/// servovalve's full flow at 10 % override.
pub const RELIEF_GAIN_MAX: f64 = 1e-6;
/// Largest valve flow gain K = C_d w √(2/ρ) (√(m⁵/kg)): over 3000 times the benchmark's 2.94e-4.
pub const VALVE_GAIN_MAX: f64 = 1.0;
/// Largest spool gain K_sp (m/V): a metre of spool travel per volt (the benchmark's is 4.06e-5).
pub const SPOOL_GAIN_MAX: f64 = 1.0;
/// Largest valve spool time constant (s): a very slow proportional valve is 0.1 s.
pub const VALVE_TAU_MAX: f64 = 1.0;
/// Largest magnitude of an internal-force coefficient b^i of (2.15) (dimensionless; (2.16) gives ±1).
pub const B_MAX: f64 = 100.0;

/// A deserialization error as a configuration error whose field is the full
/// dotted path (for an unknown key, the path of the key itself).
fn field_error(path: &str, message: &str) -> Error {
    let message = &crate::config::json::readable(message);
    let path = if path == "." { "" } else { path };
    if let Some(rest) = message.strip_prefix("unknown field `") {
        if let Some(key) = rest.split('`').next() {
            let field = if path.is_empty() || path == key {
                key.to_string()
            } else if path.ends_with(&format!(".{key}")) {
                path.to_string()
            } else {
                format!("{path}.{key}")
            };
            return Error::config(field, message);
        }
    }
    Error::config(if path.is_empty() { "<root>" } else { path }, message)
}

/// The canonical benchmark of SPEC §2 (two mirrored Magnum-like arms).
pub const MAGNUM_TOML: &str = include_str!("../../../../python/cohydra/data/magnum.toml");

/// Parse the canonical benchmark configuration.
pub fn magnum() -> PlantConfig {
    PlantConfig::from_toml_str(MAGNUM_TOML).expect("the shipped benchmark configuration is valid")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::check;

    fn field_of(text: &str) -> String {
        match PlantConfig::from_toml_str(text) {
            Err(Error::Config { field, .. }) => field,
            other => panic!("expected a configuration error, got {other:?}"),
        }
    }

    #[test]
    fn errors_name_the_field() {
        assert_eq!(field_of(&MAGNUM_TOML.replace("[object]\n", "[object]\nbogus = 1\n")), "object.bogus");
        assert_eq!(field_of(&format!("bogus = 1\n{MAGNUM_TOML}")), "bogus");
        assert_eq!(field_of(&MAGNUM_TOML.replace("mass = 80.0", "mass = -80.0")), "object.mass");
        assert_eq!(field_of(&MAGNUM_TOML.replacen("link_lengths = [0.537, 0.336, 0.606]", "link_lengths = [0.537, 0.336]", 1)), "robots[0].link_lengths");
        assert_eq!(field_of(&MAGNUM_TOML.replacen("alpha = 0.5", "alpha = 0.6", 1)), "robots[*].alpha");
        assert_eq!(field_of(&MAGNUM_TOML.replacen("b = -1.0", "b = -2.0", 1)), "robots[*].b");
        assert_eq!(field_of(&MAGNUM_TOML.replacen("area_in = 3.167e-3", "area_in = 0.0", 1)), "robots[0].actuators[0].area_in");
        assert_eq!(field_of(&MAGNUM_TOML.replacen("dead_volume_in = 2.14e-5", "dead_volume_in = nan", 1)), "robots[0].actuators[0].dead_volume_in");
    }

    fn field_and_message(cfg: &PlantConfig) -> (String, String) {
        check::config_error(cfg.validate())
    }

    #[test]
    fn absurd_magnitudes_are_refused_with_the_range() {
        type Set = fn(&mut PlantConfig, f64);
        let cases: [(&str, Set, &str); 7] = [
            ("object.mass", |c, v| c.object.mass = v, "at most 1e6 kg"),
            ("robots[1].link_masses[2]", |c, v| c.robots[1].link_masses[2] = v, "at most 1e6 kg"),
            ("robots[0].actuators[1].bulk_modulus", |c, v| c.robots[0].actuators[1].bulk_modulus = v, "at most 1e11 Pa"),
            ("hydraulics.supply_pressure", |c, v| c.hydraulics.supply_pressure = v, "at most 1e9 Pa"),
            ("initial.pose[2]", |c, v| c.initial.pose[2] = v, "[-6.283185307179586, 6.283185307179586] rad"),
            ("friction.sigma0", |c, v| c.friction.sigma0 = v, "[0, 1e13] N/m"),
            ("ground.y_g", |c, v| c.ground.y_g = v, "[-100, 100] m"),
        ];
        for (field, set, range) in cases {
            for v in [1e300, -1e300, f64::NAN, f64::INFINITY] {
                let mut cfg = magnum();
                set(&mut cfg, v);
                let (f, msg) = field_and_message(&cfg);
                assert_eq!(f, field, "{v}");
                assert!(msg.contains(range) && msg.len() < 120, "{field} = {v}: {msg}");
            }
        }
        // signs, counts and the LuGre parameters of the active model
        let mut cfg = magnum();
        cfg.robots[0].elbow = 0.5;
        assert_eq!(field_and_message(&cfg).0, "robots[0].elbow");
        let mut cfg = magnum();
        cfg.friction.model = FrictionModel::Lugre;
        cfg.friction.v_s = 0.0;
        assert_eq!(field_and_message(&cfg).0, "friction.v_s");
        cfg.friction.model = FrictionModel::Viscous;
        assert!(cfg.validate().is_ok(), "an unused LuGre parameter may be zero");
        let mut cfg = magnum();
        cfg.robots = vec![cfg.robots[0].clone(); crate::MAX_ROBOTS + 1];
        assert_eq!(field_and_message(&cfg).0, "robots");
    }

    #[test]
    fn wrong_types_are_named_readably() {
        let text = MAGNUM_TOML.replacen("mass = 80.0", "mass = \"heavy\"", 1);
        let (field, message) = check::config_error(PlantConfig::from_toml_str(&text));
        assert_eq!((field.as_str(), message.as_str()), ("object.mass", "must be a finite number, got the string \"heavy\""));
        let json = magnum().to_json().replacen("\"mass\":80.0", "\"mass\":[80.0]", 1);
        let (field, message) = check::config_error(PlantConfig::from_json_str(&json));
        assert_eq!((field.as_str(), message.as_str()), ("object.mass", "must be a finite number, got a list"));
    }

    #[test]
    fn the_benchmark_round_trips_through_json() {
        let cfg = magnum();
        assert_eq!(PlantConfig::from_json_str(&cfg.to_json()).unwrap(), cfg);
    }
}
