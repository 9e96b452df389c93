//! LuGre friction on its own (`lugre_response`, `lugre_eval`), for property
//! tests and exploration of the bristle model outside a plant.
//!
//! `params` is a dict with exactly the keys `sigma0` (N/m), `sigma1` (N s/m),
//! `sigma2` (N s/m), `f_st` (N), `f_sl` (N) and `v_s` (m/s), validated like the
//! `friction` section of a configuration (σ0, F_st, F_sl, ẋ_s > 0; σ1, σ2 ≥ 0).
//! Violations raise `cohydra.errors.ConfigError` (a `ValueError`) naming the key.

use cohydra_core::model::friction::{integrate_lugre, lugre_substeps, Friction, LuGre};
use cohydra_core::Error;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::guard;
use crate::{config_err, py_err};

/// Keys of `params`, and whether each must be strictly positive (else ≥ 0).
const KEYS: [(&str, bool); 6] =
    [("sigma0", true), ("sigma1", false), ("sigma2", false), ("f_st", true), ("f_sl", true), ("v_s", true)];

/// Largest total number of RK4 sub-steps `lugre_response` accepts (≈ tens of seconds).
const MAX_SUBSTEPS: f64 = 2.0e9;

fn lugre_params(params: &Bound<'_, PyDict>) -> PyResult<LuGre> {
    for (k, _) in params.iter() {
        let name = k.str()?.to_string();
        if !KEYS.iter().any(|(key, _)| *key == name) {
            return Err(config_err(&name, "unknown LuGre parameter (expected sigma0, sigma1, sigma2, f_st, f_sl, v_s)"));
        }
    }
    let mut vals = [0.0; 6];
    for (slot, (key, positive)) in vals.iter_mut().zip(KEYS) {
        let item = params.get_item(key)?.ok_or_else(|| config_err(key, "is required"))?;
        let x: f64 = item.extract().map_err(|_| config_err(key, "must be a number"))?;
        if !x.is_finite() {
            return Err(config_err(key, format!("must be finite, got {x}")));
        }
        if positive && x <= 0.0 {
            return Err(config_err(key, format!("must be positive, got {x}")));
        }
        if !positive && x < 0.0 {
            return Err(config_err(key, format!("must be non-negative, got {x}")));
        }
        *slot = x;
    }
    let [sigma0, sigma1, sigma2, f_st, f_sl, v_s] = vals;
    Ok(LuGre { sigma0, sigma1, sigma2, f_st, f_sl, v_s })
}

fn finite(name: &str, x: f64) -> PyResult<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(config_err(name, format!("must be finite, got {x}")))
    }
}

/// `(z, F_fr)` as numpy arrays.
type Response<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Bristle state and friction force along a sampled piston-velocity profile.
///
/// `v[k]` is ẋ at t = k·dt (m/s), linearly interpolated in between; z is
/// integrated with RK4, sub-stepped so that each sub-step h has
/// h σ0 |ẋ| / min(F_sl, F_st) ≤ 0.25. Returns `(z, F_fr)` (m, N) at every
/// sample, with `z[0] = z0`.
#[pyfunction]
#[pyo3(signature = (params, z0, dt, v))]
fn lugre_response<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    z0: f64,
    dt: f64,
    v: PyReadonlyArray1<'py, f64>,
) -> PyResult<Response<'py>> {
    guard(|| {
        let p = lugre_params(params)?;
        finite("z0", z0)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(config_err("dt", format!("must be positive and finite, got {dt}")));
        }
        let v: Vec<f64> = match v.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => v.as_array().iter().copied().collect(),
        };
        if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(py_err(Error::NonFinite { what: "v".into(), index, name: format!("v[{index}]"), value }));
        }
        let work: f64 = v.windows(2).map(|w| lugre_substeps(&p, dt, w[0], w[1]) as f64).sum();
        if work > MAX_SUBSTEPS {
            return Err(config_err("dt", format!("profile needs {work:.3e} RK4 sub-steps (limit {MAX_SUBSTEPS:.0e}): reduce dt·|v|·sigma0/f_sl or the length")));
        }
        let (z, f) = py.detach(|| integrate_lugre(&p, z0, dt, &v));
        Ok((PyArray1::from_vec(py, z), PyArray1::from_vec(py, f)))
    })
}

/// LuGre friction force and bristle rate at piston speed `v` (m/s) and bristle state `z` (m).
///
/// Returns `(F_fr, zdot)` = (σ0 z + σ1 ż + σ2 ẋ, ẋ − σ0 |ẋ| z / s(ẋ)) in (N, m/s).
#[pyfunction]
#[pyo3(signature = (params, v, z))]
fn lugre_eval(params: &Bound<'_, PyDict>, v: f64, z: f64) -> PyResult<(f64, f64)> {
    guard(|| {
        let p = lugre_params(params)?;
        finite("v", v)?;
        finite("z", z)?;
        Ok(Friction::LuGre(p).eval(v, z))
    })
}

/// Add the friction functions to the extension module.
/// The Stribeck curve s(ẋ) = σ0 g(ẋ) = F_sl + (F_st − F_sl) e^{−(ẋ/ẋ_s)²} (N) (2.33a) at every
/// entry of `v` (`LuGre::stribeck`); `params` as above (a configuration's friction table may carry
/// more keys: only the six LuGre ones are read).
#[pyfunction]
fn lugre_stribeck<'py>(py: Python<'py>, params: &Bound<'py, PyDict>, v: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    guard(|| {
        let only = PyDict::new(py);
        for (key, _) in KEYS {
            if let Some(x) = params.get_item(key)? {
                only.set_item(key, x)?;
            }
        }
        let p = lugre_params(&only)?;
        let v = v.as_array();
        Ok(PyArray1::from_vec(py, v.iter().map(|x| p.stribeck(*x)).collect()))
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lugre_response, m)?)?;
    m.add_function(wrap_pyfunction!(lugre_eval, m)?)?;
    m.add_function(wrap_pyfunction!(lugre_stribeck, m)?)?;
    Ok(())
}
