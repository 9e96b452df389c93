//! What each metric of [`RunMetrics::values`](crate::sim::RunMetrics::values) is, for people: a
//! readable label and its unit, from the metric's name. Tables and figures label their columns with
//! these (the metrics are computed and named once, in [`crate::sim::metrics`]).

/// A metric's readable label and unit (`""` for a pure number).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetricInfo {
    /// e.g. "max position error", "steady F_int,x (segment 2)".
    pub label: String,
    /// e.g. "mm", "N", "N m", "s".
    pub unit: &'static str,
}

fn info(label: impl Into<String>, unit: &'static str) -> Option<MetricInfo> {
    Some(MetricInfo { label: label.into(), unit })
}

/// The error statistics of a window (`error.`, `segments.<label>.`).
fn error_stat(stat: &str) -> Option<MetricInfo> {
    match stat {
        "max_position_error_mm" => info("max position error", "mm"),
        "rms_position_error_mm" => info("rms position error", "mm"),
        "max_angle_error_mrad" => info("max angle error", "mrad"),
        "rms_angle_error_mrad" => info("rms angle error", "mrad"),
        "steady_position_error_mm" => info("steady position error", "mm"),
        "t0" => info("start", "s"),
        "t1" => info("end", "s"),
        _ => None,
    }
}

/// A pose component's symbol and unit (`x`, `y`, `psi`).
fn pose_component(c: &str) -> Option<(&'static str, &'static str)> {
    match c {
        "x" => Some(("e_x", "m")),
        "y" => Some(("e_y", "m")),
        "psi" => Some(("e_ψ", "rad")),
        _ => None,
    }
}

/// An internal-force component's symbol and unit (`fx`, `fy`, `tau`).
fn force_component(c: &str) -> Option<(&'static str, &'static str)> {
    match c {
        "fx" => Some(("F_int,x", "N")),
        "fy" => Some(("F_int,y", "N")),
        "tau" => Some(("M_int", "N m")),
        _ => None,
    }
}

/// The label and unit of the metric `name`, or `None` for a name the core does not emit.
pub fn describe(name: &str) -> Option<MetricInfo> {
    if let Some(stat) = name.strip_prefix("error.") {
        return error_stat(stat);
    }
    if let Some(rest) = name.strip_prefix("segments.") {
        let (label, stat) = rest.rsplit_once('.')?;
        let m = error_stat(stat)?;
        return info(format!("{} (segment {label})", m.label), m.unit);
    }
    if let Some(rest) = name.strip_prefix("friction_estimate.") {
        let (stat, k) = rest.rsplit_once('.')?;
        let k: usize = k.parse().ok()?;
        return match stat {
            "rms_F_fc_N" => info(format!("rms F_fc, cylinder {k}"), "N"),
            "rms_error_N" => info(format!("rms F̂_fc − F_fc, cylinder {k}"), "N"),
            "relative_rms_error" => info(format!("rms F̂_fc − F_fc / rms F_fc, cylinder {k}"), ""),
            "correlation" => info(format!("correlation of F̂_fc with F_fc, cylinder {k}"), ""),
            _ => None,
        };
    }
    if let Some((family, part)) = name.split_once('.') {
        let pose = pose_component(part);
        let force = force_component(part);
        let robot = part.parse::<usize>().ok();
        return match (family, pose, force, robot) {
            ("max_abs_error", Some((s, u)), ..) => info(format!("max |{s}|"), u),
            ("rms_error", Some((s, u)), ..) => info(format!("rms {s}"), u),
            ("final_abs_error", Some((s, u)), ..) => info(format!("final |{s}|"), u),
            ("steady_internal_force", _, Some((s, u)), _) => info(format!("steady {s}"), u),
            ("max_abs_internal_force", _, Some((s, u)), _) => info(format!("max |{s}|"), u),
            ("final_lift", _, _, Some(i)) => info(format!("final lifting force, robot {i}"), "N"),
            ("steady_lift", _, _, Some(i)) => info(format!("steady lifting force, robot {i}"), "N"),
            ("steady_state", ..) => match part {
                "position_error_mm" => info("steady position error", "mm"),
                "angle_error_mrad" => info("steady angle error", "mrad"),
                "max_position_error_mm" => info("steady max position error", "mm"),
                _ => None,
            },
            _ => None,
        };
    }
    match name {
        "duration" => info("simulated time", "s"),
        "samples" => info("recorded samples", ""),
        "lift_ratio" => info("steady lift ratio, robot 0 / robot 1", ""),
        "peak_abs_u" => info("peak |u|", "V"),
        "saturation_time" => info("time at the valve limit", "s"),
        "saturation_fraction" => info("fraction of time at the valve limit", ""),
        "p_min" => info("lowest chamber pressure", "Pa"),
        "p_max" => info("highest chamber pressure", "Pa"),
        "steps_accepted" => info("integrator steps accepted", ""),
        "steps_rejected" => info("integrator steps rejected", ""),
        "wall_time" => info("wall time", "s"),
        "real_time_factor" => info("real-time factor", ""),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::metrics::{run_metrics, Channels};

    #[test]
    fn every_metric_the_core_emits_is_described() {
        // two robots, six cylinders, two reference segments: every family of names appears
        let nt = 50;
        let t: Vec<f64> = (0..nt).map(|k| k as f64 * 0.01).collect();
        let ramp = |w: usize, s: f64| -> Vec<f64> { (0..nt * w).map(|k| s * (k as f64).sin()).collect() };
        let (e, f, lift, u, p) = (ramp(3, 1e-3), ramp(3, 10.0), ramp(2, 400.0), ramp(6, 5.0), ramp(6, 1e6));
        let (f_fc, f_fc_hat) = (ramp(6, 200.0), ramp(6, 150.0));
        let ch = Channels { t: &t, error: &e, f_int: &f, lift: &lift, u: &u, p_in: &p, p_out: &p, f_fc: &f_fc, f_fc_hat: &f_fc_hat };
        let segments = [(0.0, 0.2, "up".to_string()), (0.2, 0.49, "hold".to_string())];
        let names: Vec<String> = run_metrics(&ch, 10.0, &segments, (40, 2), 0.1).unwrap().into_iter().map(|(n, _)| n).collect();
        assert!(names.len() > 40 && names.iter().any(|n| n.starts_with("segments.hold.")));
        assert!(names.iter().any(|n| n == "friction_estimate.correlation.5"));
        for n in &names {
            assert!(describe(n).is_some(), "the metric {n:?} has no label: add it to describe()");
        }
    }

    #[test]
    fn families_and_components() {
        assert_eq!(describe("error.max_position_error_mm"), info("max position error", "mm"));
        assert_eq!(describe("segments.step 2.rms_angle_error_mrad"), info("rms angle error (segment step 2)", "mrad"));
        assert_eq!(describe("steady_internal_force.tau"), info("steady M_int", "N m"));
        assert_eq!(describe("max_abs_error.psi"), info("max |e_ψ|", "rad"));
        assert_eq!(describe("steady_lift.1"), info("steady lifting force, robot 1", "N"));
        assert_eq!(describe("peak_abs_u"), info("peak |u|", "V"));
        assert_eq!(describe("friction_estimate.rms_error_N.3"), info("rms F̂_fc − F_fc, cylinder 3", "N"));
        for unknown in ["friction_estimate.rms_error_N", "friction_estimate.nope.1", "error.nope", "steady_lift.x", "max_abs_error.q", "segments.nodot", "status", "plant.object.mass"] {
            assert_eq!(describe(unknown), None, "{unknown}");
        }
    }
}
