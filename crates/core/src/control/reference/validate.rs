//! Checks of the reference fields; every error names its field under
//! `reference.` (e.g. `reference.v_max`, `reference.poses[2][1]`).

use nalgebra::Vector3;

use crate::error::{Error, Result};

/// `Error::config` for a field of the reference.
pub(super) fn err(field: &str, message: impl Into<String>) -> Error {
    Error::config(format!("reference.{field}"), message)
}

/// A finite 3-vector.
pub(super) fn check_vec3(field: &str, v: &[f64; 3]) -> Result<Vector3<f64>> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(err(&format!("{field}[{i}]"), format!("must be finite, got {}", v[i])));
    }
    Ok(Vector3::from(*v))
}

/// A positive finite number.
pub(super) fn check_positive(field: &str, x: f64) -> Result<f64> {
    if !(x.is_finite() && x > 0.0) {
        return Err(err(field, format!("must be positive and finite, got {x}")));
    }
    Ok(x)
}

/// A positive whole number of periods.
pub(super) fn check_whole_periods(field: &str, x: f64) -> Result<f64> {
    let per = check_positive(field, x)?;
    if per.fract() != 0.0 {
        return Err(err(field, format!("must be a whole number of periods, got {per}")));
    }
    Ok(per)
}

/// A finite, non-zero direction in (x, y, ψ) space, normalized.
pub(super) fn check_axis(field: &str, axis: &[f64; 3]) -> Result<Vector3<f64>> {
    let axis = check_vec3(field, axis)?;
    let norm = axis.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(err(field, "must be a non-zero vector"));
    }
    Ok(axis / norm)
}
