//! Checks of the reference fields against their domains; every error names its field under
//! `reference.` (e.g. `reference.v_max`, `reference.poses[2][1]`) and the admitted range.

use nalgebra::Vector3;

use crate::config::check::{check, num, Domain};
use crate::control::domain::{POSE_MAX, TIME_MAX};
use crate::error::{Error, Result};

/// A pose coordinate, a centre, a start, a displacement or an axis entry (m, m, rad): |x| ≤ 1e3.
pub(super) const POSE: Domain = Domain::Range(-POSE_MAX, POSE_MAX, "m, m, rad");
/// A switching time or a start time (s), [0, 1e7].
pub(super) const TIME: Domain = Domain::Range(0.0, TIME_MAX, "s");
/// An amplitude or a travel (m): [0, 1e3].
pub(super) const LENGTH: Domain = Domain::Range(0.0, POSE_MAX, "m");
/// The peak speed of a ptp (m/s): (0, 100], far above a hydraulic actuator's ≈ 1 m/s.
pub(super) const SPEED: Domain = Domain::Positive(100.0, "m/s");
/// The peak acceleration of a ptp (m/s²): (0, 1e4], a thousand g.
pub(super) const ACCELERATION: Domain = Domain::Positive(1e4, "m/s²");
/// A frequency (Hz): [1e-6, 1e3] — a period of at most 11.6 days, and at most a kilohertz, above
/// the bandwidth of any hydraulic servo valve (a sampled run is bounded by its Nyquist frequency too).
pub const FREQUENCY: Domain = Domain::Range(1e-6, 1e3, "Hz");
/// A number of periods: a whole number in (0, 1e6].
pub(super) const PERIODS: Domain = Domain::Positive(1e6, "periods");

/// `Error::config` for a field of the reference.
pub(super) fn err(field: &str, message: impl Into<String>) -> Error {
    Error::config(format!("reference.{field}"), message)
}

/// `x` in `domain`, naming `reference.<field>`.
pub(super) fn check_in(field: &str, x: f64, domain: Domain) -> Result<f64> {
    check(&format!("reference.{field}"), x, domain)?;
    Ok(x)
}

/// A 3-vector of pose coordinates in [`POSE`].
pub(super) fn check_vec3(field: &str, v: &[f64; 3]) -> Result<Vector3<f64>> {
    for (i, x) in v.iter().enumerate() {
        check_in(&format!("{field}[{i}]"), *x, POSE)?;
    }
    Ok(Vector3::from(*v))
}

/// A positive whole number of periods.
pub(super) fn check_whole_periods(field: &str, x: f64) -> Result<f64> {
    let per = check_in(field, x, PERIODS)?;
    if per.fract() != 0.0 {
        return Err(err(field, format!("must be a whole number of periods, got {}", num(per))));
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
