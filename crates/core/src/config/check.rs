//! The range checks every configuration shares; errors name the field and state the allowed range,
//! with numbers written readably ([`num`]: `6.895e6`, never a 300-digit decimal).

use crate::error::{Error, Result};

/// `v` written for a message: plain for moderate magnitudes (`0.25`, `-80`), in exponent form
/// otherwise (`1e300`, `4e-10`), `NaN`, `inf` or `-inf` when not finite.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        (if v > 0.0 { "inf" } else { "-inf" }).into()
    } else if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// ` unit` for a message, or nothing for a dimensionless quantity.
fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// `v` is finite and in the closed range [`lo`, `hi`] (in `unit`, e.g. `"m"`; `""` for a dimensionless
/// value), else [`Error::Config`] naming `field` with the range.
pub fn in_range(field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::config(field, format!("must lie in [{}, {}]{}, got {}", num(lo), num(hi), with_unit(unit), num(v))))
    }
}

/// `v` is finite, > 0 and ≤ `hi` (in `unit`), else [`Error::Config`] naming `field` with the range.
pub fn positive_upto(field: &str, v: f64, hi: f64, unit: &str) -> Result<()> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be positive and at most {}{}, got {}", num(hi), with_unit(unit), num(v))))
    }
}

/// `v` is finite and > 0, else [`Error::Config`] naming `field`.
pub fn positive(field: &str, v: f64) -> Result<()> {
    positive_upto(field, v, f64::MAX, "")
        .map_err(|_| Error::config(field, format!("must be positive and finite, got {}", num(v))))
}

/// `v` is finite and ≥ 0, else [`Error::Config`] naming `field`.
pub fn nonneg(field: &str, v: f64) -> Result<()> {
    in_range(field, v, 0.0, f64::MAX, "")
        .map_err(|_| Error::config(field, format!("must be non-negative and finite, got {}", num(v))))
}

/// `v` is exactly +1 or −1 (a sign or a branch), else [`Error::Config`] naming `field`.
pub fn sign(field: &str, v: f64) -> Result<()> {
    if v == 1.0 || v == -1.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be +1 or -1, got {}", num(v))))
    }
}

/// An integer count in [`lo`, `hi`], else [`Error::Config`] naming `field` with the range.
pub fn count_in(field: &str, v: u64, lo: u64, hi: u64) -> Result<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be an integer in [{lo}, {}], got {v}", num(hi as f64))))
    }
}

/// The domain of one numeric field, for tables of checks ([`check`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Domain {
    /// Finite and in the closed range [lo, hi], in the unit.
    Range(f64, f64, &'static str),
    /// Finite, > 0 and ≤ hi, in the unit.
    Positive(f64, &'static str),
}

/// `v` is in the domain `d`, else [`Error::Config`] naming `field` with the range.
pub fn check(field: &str, v: f64, d: Domain) -> Result<()> {
    match d {
        Domain::Range(lo, hi, unit) => in_range(field, v, lo, hi, unit),
        Domain::Positive(hi, unit) => positive_upto(field, v, hi, unit),
    }
}

/// Every `(field, value, domain)` of a table in order; the first violation is the error, its field
/// prefixed with `prefix` (`"robots[1]."`; may be empty).
pub fn check_all(prefix: &str, table: &[(&str, f64, Domain)]) -> Result<()> {
    for &(field, v, d) in table {
        check(&format!("{prefix}{field}"), v, d)?;
    }
    Ok(())
}

/// The LuGre parameters shared by the planar plant and the rig (`friction.*`): σ0 (N/m), σ1, σ2
/// (N s/m), F_st, F_sl (N), ẋ_s (m/s). Always finite, non-negative and bounded; with `active` (the model
/// is in use) σ0, F_st, F_sl and ẋ_s must be positive.
#[allow(clippy::too_many_arguments)]
pub fn lugre(sigma0: f64, sigma1: f64, sigma2: f64, f_st: f64, f_sl: f64, v_s: f64, active: bool) -> Result<()> {
    use limits::*;
    let pos = |hi, unit| if active { Domain::Positive(hi, unit) } else { Domain::Range(0.0, hi, unit) };
    check_all("friction.", &[
        ("sigma0", sigma0, pos(STIFFNESS, "N/m")),
        ("sigma1", sigma1, Domain::Range(0.0, DAMPING, "N s/m")),
        ("sigma2", sigma2, Domain::Range(0.0, DAMPING, "N s/m")),
        ("f_st", f_st, pos(FORCE, "N")),
        ("f_sl", f_sl, pos(FORCE, "N")),
        ("v_s", v_s, pos(VELOCITY, "m/s")),
    ])
}

/// Upper bounds shared by the plant and rig configurations: far above any real machine, far below the
/// magnitudes (1e300) at which the model's arithmetic overflows.
pub mod limits {
    /// Largest mass of a link, an object or a moving part (kg): a thousand tonnes.
    pub const MASS: f64 = 1e6;
    /// Largest moment of inertia (kg m²).
    pub const INERTIA: f64 = 1e7;
    /// Largest length, distance or coordinate magnitude (m).
    pub const LENGTH: f64 = 100.0;
    /// Largest piston area (m²): a bore of 3.6 m.
    pub const AREA: f64 = 10.0;
    /// Largest chamber volume (m³): the largest area over the longest stroke.
    pub const VOLUME: f64 = AREA * LENGTH;
    /// Largest gauge pressure (Pa): 1 GPa, over ten times the highest industrial hydraulic pressures.
    pub const PRESSURE: f64 = 1e9;
    /// Lowest gauge pressure (Pa): −1 MPa. Absolute vacuum is −0.101 MPa gauge; the cavitation floor
    /// and the return pressure are numerical model parameters, so some room is left below it.
    pub const PRESSURE_MIN: f64 = -1e6;
    /// Largest bulk modulus (Pa): steel is 1.6e11 Pa, oil 1.5e9 Pa.
    pub const BULK_MODULUS: f64 = 1e11;
    /// Largest force magnitude (N).
    pub const FORCE: f64 = 1e7;
    /// Largest stiffness (N/m) of a spring, a ground contact or LuGre bristles.
    pub const STIFFNESS: f64 = 1e13;
    /// Largest damping or viscous-friction coefficient (N s/m).
    pub const DAMPING: f64 = 1e9;
    /// Largest valve input saturation (V).
    pub const VOLTAGE: f64 = 1e3;
    /// Largest angle magnitude in degrees (one full turn either way).
    pub const ANGLE_DEG: f64 = 360.0;
    /// Largest time constant (s).
    pub const TIME_CONSTANT: f64 = 100.0;
    /// Largest velocity (m/s) (a Stribeck velocity).
    pub const VELOCITY: f64 = 10.0;
}

/// The field and the message of a configuration error (tests: anything else panics).
#[cfg(test)]
pub fn config_error<T: std::fmt::Debug>(r: Result<T>) -> (String, String) {
    match r {
        Err(Error::Config { field, message }) => (field, message),
        other => panic!("expected a configuration error, got {other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(r: Result<()>) -> (String, String) {
        config_error(r)
    }

    #[test]
    fn ranges_and_the_named_field() {
        assert!(positive("a", 1e-300).is_ok() && nonneg("a", 0.0).is_ok());
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(positive("x.y", v), Err(Error::Config { field, .. }) if field == "x.y"), "{v}");
        }
        for v in [-1e-300, f64::NAN, f64::NEG_INFINITY, f64::INFINITY] {
            assert!(nonneg("z", v).is_err(), "{v}");
        }
    }

    #[test]
    fn in_range_is_closed_and_finite() {
        assert!(in_range("a", 0.0, 0.0, 1.0, "m").is_ok() && in_range("a", 1.0, 0.0, 1.0, "m").is_ok());
        for v in [-100.5, 100.0 + 1e-12, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300] {
            let (field, msg) = message(in_range("robots[1].base[0]", v, -100.0, 100.0, "m"));
            assert_eq!(field, "robots[1].base[0]");
            assert!(msg.contains("[-100, 100] m"), "{msg}");
        }
        assert!(positive_upto("m", 1e6, 1e6, "kg").is_ok());
        for v in [0.0, -1.0, 1e6 * (1.0 + 1e-15), f64::NAN] {
            assert!(positive_upto("m", v, 1e6, "kg").is_err(), "{v}");
        }
        assert!(sign("e", -1.0).is_ok() && sign("e", 0.5).is_err() && sign("e", f64::NAN).is_err());
        assert!(count_in("n", 1, 1, 10).is_ok() && count_in("n", 0, 1, 10).is_err() && count_in("n", 11, 1, 10).is_err());
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(-4e-10), "-4e-10");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(6.895e6), "6.895e6");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        let (_, msg) = message(positive_upto("object.mass", 1e300, limits::MASS, "kg"));
        assert_eq!(msg, "must be positive and at most 1e6 kg, got 1e300");
        assert!(msg.len() < 60);
    }
}
