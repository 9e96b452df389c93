//! The range checks every configuration shares; errors name the field.

use crate::error::{Error, Result};

/// `v` is finite and > 0, else [`Error::Config`] naming `field`.
pub fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be positive and finite, got {v}")))
    }
}

/// `v` is finite and ≥ 0, else [`Error::Config`] naming `field`.
pub fn nonneg(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be non-negative and finite, got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
