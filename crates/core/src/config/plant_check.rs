//! The domains of the plant configuration ([`PlantConfig::validate`]): every numeric field finite and
//! in a physically meaningful range (bounds: the field docs of [`crate::config::plant`] and
//! [`crate::config::check::limits`]), and the constraints between fields; errors name the first bad
//! field and the allowed range.

use std::f64::consts::TAU;

use crate::config::check::{self, check, check_all, in_range, limits::*, num, positive_upto, Domain::{Positive, Range}};
use crate::config::plant::{ActuatorConfig, FrictionModel, HydraulicsConfig, PlantConfig, RobotConfig, B_MAX, GRAVITY_MAX, RELIEF_GAIN_MAX, SPOOL_GAIN_MAX, VALVE_GAIN_MAX, VALVE_TAU_MAX};
use crate::error::{Error, Result};

impl PlantConfig {
    /// Check every field's domain and every physical constraint (ranges with units: the field docs
    /// and [`crate::config::check::limits`]); the error names the first bad field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        check("gravity", self.gravity, Range(0.0, GRAVITY_MAX, "m/s²"))?;
        self.hydraulics.validate()?;
        let f = &self.friction;
        check("friction.k_damp", f.k_damp, Range(0.0, DAMPING, "N s/m"))?;
        check::lugre(f.sigma0, f.sigma1, f.sigma2, f.f_st, f.f_sl, f.v_s, f.model == FrictionModel::Lugre)?;
        let (o, g, init) = (&self.object, &self.ground, &self.initial);
        check_all("", &[
            ("object.mass", o.mass, Positive(MASS, "kg")),
            ("object.inertia", o.inertia, Positive(INERTIA, "kg m²")),
            ("object.width", o.width, Range(0.0, LENGTH, "m")),
            ("object.height", o.height, Range(0.0, LENGTH, "m")),
            ("ground.y_g", g.y_g, Range(-LENGTH, LENGTH, "m")),
            ("ground.k_g", g.k_g, Positive(STIFFNESS, "N/m")),
            ("ground.c_g", g.c_g, Range(0.0, DAMPING, "N s/m")),
            ("initial.pose[0]", init.pose[0], Range(-LENGTH, LENGTH, "m")),
            ("initial.pose[1]", init.pose[1], Range(-LENGTH, LENGTH, "m")),
            ("initial.pose[2]", init.pose[2], Range(-TAU, TAU, "rad")),
            ("initial.f_int[0]", init.f_int[0], Range(-FORCE, FORCE, "N")),
            ("initial.f_int[1]", init.f_int[1], Range(-FORCE, FORCE, "N")),
            ("initial.f_int[2]", init.f_int[2], Range(-FORCE, FORCE, "N m")),
        ])?;
        if self.robots.is_empty() {
            return Err(Error::config("robots", "at least one robot is needed"));
        }
        if self.robots.len() > crate::MAX_ROBOTS {
            return Err(Error::config("robots", format!("at most {} robots are supported, got {}", crate::MAX_ROBOTS, self.robots.len())));
        }
        for (i, r) in self.robots.iter().enumerate() {
            r.validate(&format!("robots[{i}]"))?;
        }
        let alpha_sum: f64 = self.robots.iter().map(|r| r.alpha).sum();
        let b_sum: f64 = self.robots.iter().map(|r| r.b).sum();
        if (alpha_sum - 1.0).abs() > 1e-9 {
            return Err(Error::config("robots[*].alpha", format!("load shares must sum to 1 (they sum to {alpha_sum})")));
        }
        if b_sum.abs() > 1e-9 {
            return Err(Error::config("robots[*].b", format!("internal-force coefficients must sum to 0 (they sum to {b_sum})")));
        }
        if self.robots.iter().all(|r| r.b == 0.0) && self.robots.len() > 1 {
            return Err(Error::config("robots[*].b", "at least one coefficient must be non-zero"));
        }
        Ok(())
    }
}

impl HydraulicsConfig {
    /// Domains of the supply and valve settings (`hydraulics.*`), and their order
    /// p_cav < P_e < P_s < p_relief.
    fn validate(&self) -> Result<()> {
        let h = self;
        check_all("hydraulics.", &[
            ("supply_pressure", h.supply_pressure, Positive(PRESSURE, "Pa")),
            ("return_pressure", h.return_pressure, Range(PRESSURE_MIN, PRESSURE, "Pa")),
            ("u_max", h.u_max, Positive(VOLTAGE, "V")),
            ("p_cav", h.p_cav, Range(PRESSURE_MIN, PRESSURE, "Pa")),
            ("cav_band", h.cav_band, Positive(PRESSURE, "Pa")),
            ("relief_gain", h.relief_gain, Range(0.0, RELIEF_GAIN_MAX, "m³/(s Pa)")),
            ("valve_tau", h.valve_tau, Range(0.0, VALVE_TAU_MAX, "s")),
        ])?;
        if h.return_pressure >= h.supply_pressure {
            return Err(Error::config("hydraulics.return_pressure", format!("must be below supply_pressure ({} Pa), got {}", num(h.supply_pressure), num(h.return_pressure))));
        }
        if let Some(d) = h.dp_lam {
            positive_upto("hydraulics.dp_lam", d, PRESSURE, "Pa")?;
        }
        if h.p_cav >= h.return_pressure {
            return Err(Error::config("hydraulics.p_cav", format!("cavitation floor must lie below return_pressure ({} Pa), got {}", num(h.return_pressure), num(h.p_cav))));
        }
        if let Some(p) = h.p_relief {
            in_range("hydraulics.p_relief", p, PRESSURE_MIN, PRESSURE, "Pa")?;
            if p <= h.supply_pressure {
                return Err(Error::config("hydraulics.p_relief", format!("must exceed supply_pressure ({} Pa), got {}", num(h.supply_pressure), num(p))));
            }
        }
        Ok(())
    }
}

impl RobotConfig {
    /// Domains of one robot's fields; `p` is its path (`robots[1]`).
    fn validate(&self, p: &str) -> Result<()> {
        let r = self;
        check_all(&format!("{p}."), &[
            ("base[0]", r.base[0], Range(-LENGTH, LENGTH, "m")),
            ("base[1]", r.base[1], Range(-LENGTH, LENGTH, "m")),
            ("base_angle_deg", r.base_angle_deg, Range(-ANGLE_DEG, ANGLE_DEG, "deg")),
        ])?;
        check::sign(&format!("{p}.elbow"), r.elbow)?;
        for j in 0..3 {
            let [lo, hi] = r.joint_range_deg[j];
            check_all(&format!("{p}."), &[
                (&format!("link_lengths[{j}]"), r.link_lengths[j], Positive(LENGTH, "m")),
                (&format!("link_masses[{j}]"), r.link_masses[j], Positive(MASS, "kg")),
                (&format!("link_inertias[{j}]"), r.link_inertias[j], Positive(INERTIA, "kg m²")),
                (&format!("link_com[{j}]"), r.link_com[j], Range(0.0, LENGTH, "m")),
                (&format!("joint_range_deg[{j}][0]"), lo, Range(-ANGLE_DEG, ANGLE_DEG, "deg")),
                (&format!("joint_range_deg[{j}][1]"), hi, Range(-ANGLE_DEG, ANGLE_DEG, "deg")),
            ])?;
            if !(hi > lo) || hi - lo > 360.0 {
                return Err(Error::config(format!("{p}.joint_range_deg[{j}]"), "needs lo < hi and a width of at most 360°"));
            }
            r.actuators[j].validate(&format!("{p}.actuators[{j}]"), hi - lo)?;
        }
        check_all(&format!("{p}."), &[
            ("grasp_point[0]", r.grasp_point[0], Range(-LENGTH, LENGTH, "m")),
            ("grasp_point[1]", r.grasp_point[1], Range(-LENGTH, LENGTH, "m")),
            ("grasp_angle_deg", r.grasp_angle_deg, Range(-ANGLE_DEG, ANGLE_DEG, "deg")),
            ("alpha", r.alpha, Positive(1.0, "")),
            ("b", r.b, Range(-B_MAX, B_MAX, "")),
        ])
    }
}

impl ActuatorConfig {
    /// Domains of one cylinder's fields; `q` is its path, `width_deg` the width of its joint range.
    fn validate(&self, q: &str, width_deg: f64) -> Result<()> {
        let a = self;
        check_all(&format!("{q}."), &[
            ("mount_a", a.mount_a, Positive(LENGTH, "m")),
            ("mount_b", a.mount_b, Positive(LENGTH, "m")),
            ("gamma_lo_deg", a.gamma_lo_deg, Range(-ANGLE_DEG, ANGLE_DEG, "deg")),
        ])?;
        if !(a.gamma_lo_deg > 0.0 && a.gamma_lo_deg + width_deg < 180.0) {
            return Err(Error::config(format!("{q}.gamma_lo_deg"), "the mount angle must stay inside (0°, 180°) over the joint range"));
        }
        check_all(&format!("{q}."), &[
            ("stroke", a.stroke, Positive(LENGTH, "m")),
            ("area_in", a.area_in, Positive(AREA, "m²")),
            ("area_out", a.area_out, Positive(AREA, "m²")),
            ("dead_volume_in", a.dead_volume_in, Positive(VOLUME, "m³")),
            ("dead_volume_out", a.dead_volume_out, Positive(VOLUME, "m³")),
        ])?;
        if a.dead_volume_out - a.area_out * a.stroke <= 0.0 {
            return Err(Error::config(format!("{q}.dead_volume_out"), "rod-side volume must stay positive over the stroke"));
        }
        check_all(&format!("{q}."), &[
            ("valve_gain", a.valve_gain, Positive(VALVE_GAIN_MAX, "√(m⁵/kg)")),
            ("spool_gain", a.spool_gain, Positive(SPOOL_GAIN_MAX, "m/V")),
            ("bulk_modulus", a.bulk_modulus, Positive(BULK_MODULUS, "Pa")),
        ])
    }
}
