//! Checking and expanding the gains of a controller configuration: a gain
//! given as one value or as a full list becomes the list the law uses, and
//! every error names the configuration field (e.g. `controller.k_f[2]`).

use nalgebra::Vector3;

use crate::config::check::num;
use crate::error::{Error, Result};
use crate::MAX_CYL;

/// Check that every entry of `v` is finite, naming `field[k]` otherwise.
pub fn all_finite(field: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(k) => Err(Error::config(format!("{field}[{k}]"), format!("must be finite, got {}", num(v[k])))),
        None => Ok(()),
    }
}

/// Validate a positive gain vector, naming the field.
pub fn positive_gains(field: &str, v: &[f64]) -> Result<()> {
    for (k, g) in v.iter().enumerate() {
        if !(g.is_finite() && *g > 0.0) {
            return Err(Error::config(format!("{field}[{k}]"), format!("must be positive and finite, got {}", num(*g))));
        }
    }
    Ok(())
}

/// Validate a non-negative gain vector, naming the field.
pub fn nonneg_gains(field: &str, v: &[f64]) -> Result<()> {
    for (k, g) in v.iter().enumerate() {
        if !(g.is_finite() && *g >= 0.0) {
            return Err(Error::config(format!("{field}[{k}]"), format!("must be non-negative and finite, got {}", num(*g))));
        }
    }
    Ok(())
}

/// The internal-force feedback gain K_int must be finite and non-negative (errors name `controller.k_int`).
pub fn check_k_int(k_int: f64) -> Result<()> {
    if !(k_int.is_finite() && k_int >= 0.0) {
        return Err(Error::config("controller.k_int", format!("must be non-negative, got {}", num(k_int))));
    }
    Ok(())
}

/// Expand a gain given as one value or as a full list to length `n`.
pub fn expand(field: &str, v: &[f64], n: usize) -> Result<Vec<f64>> {
    match v.len() {
        1 => Ok(vec![v[0]; n]),
        len if len == n => Ok(v.to_vec()),
        len => Err(Error::config(field, format!("needs 1 or {n} values, got {len}"))),
    }
}

/// Fixed-capacity copy of cylinder data.
pub fn cyl_array(v: &[f64]) -> [f64; MAX_CYL] {
    let mut a = [0.0; MAX_CYL];
    a[..v.len()].copy_from_slice(v);
    a
}

/// Expand a per-cylinder gain (1 or n_c values) into a fixed array, checking positivity.
pub fn cyl_gains(field: &str, v: &[f64], nc: usize) -> Result<[f64; MAX_CYL]> {
    let e = expand(field, v, nc)?;
    positive_gains(field, &e)?;
    Ok(cyl_array(&e))
}

/// Robot adaptation gains (Γ_θ or w_θ of the inertial parameters): `nr`
/// values (the same for every robot) or `nr · n` (robot by robot, robot 1
/// first), checked positive; returns the `nr · n` gains in θ order.
pub fn robot_gains(field: &str, v: &[f64], nr: usize, n: usize) -> Result<Vec<f64>> {
    positive_gains(field, v)?;
    match v.len() {
        l if l == nr => Ok((0..n).flat_map(|_| v.iter().copied()).collect()),
        l if l == nr * n => Ok(v.to_vec()),
        l => Err(Error::config(field, format!("needs {nr} values (every robot) or {} ({nr} per robot), got {l}", nr * n))),
    }
}

/// Expand an object-space gain (1 or 3 values), checking positivity.
pub fn obj_gains(field: &str, v: &[f64]) -> Result<Vector3<f64>> {
    let e = expand(field, v, 3)?;
    positive_gains(field, &e)?;
    Ok(Vector3::new(e[0], e[1], e[2]))
}

/// φ gains given for one cylinder's (βKK_sp, β) (2 values) or for all (2 n_c).
pub fn phi_gains(field: &str, v: &[f64], nc: usize) -> Result<Vec<f64>> {
    positive_gains(field, v)?;
    match v.len() {
        2 => Ok((0..nc).flat_map(|_| v.iter().copied()).collect()),
        l if l == 2 * nc => Ok(v.to_vec()),
        l => Err(Error::config(field, format!("needs 2 or {} values, got {l}", 2 * nc))),
    }
}
