//! Internal-force coordinates shared by the cooperative controllers: the
//! basis F_int is expressed in, the desired F_int^d, the command
//! F_int^d + K_int(F_int^d − F_int) and its wrench at each grasp.

use nalgebra::{RealField, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::c;
use crate::control::gains::all_finite;
use crate::error::{Error, Result};
use crate::model::grasp;
use crate::MAX_ROBOTS;

/// Largest internal-force command (full basis, 3(n − 1)).
pub const MAX_INT: usize = 3 * (MAX_ROBOTS - 1);

/// Internal-force coordinates used for F_int^d and feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InternalBasis {
    /// The thesis's V of (2.15) (3 components; spans null(W) only for n = 2).
    #[default]
    Thesis,
    /// Wrenches between consecutive grasps (3(n − 1) components), see `grasp::internal_wrenches_full`.
    Full,
}

/// The internal-force command F_int^d + K_int(F_int^d − F_int) into a fixed
/// array; `measured` gives F_int when there is feedback (K_int > 0) and is
/// asked for only then.
#[inline]
pub fn internal_command_from<T: RealField + Copy>(k_int: f64, f_int_d: &[f64], measured: impl FnOnce(&mut [T; MAX_INT]) -> Result<()>) -> Result<[T; MAX_INT]> {
    let mut cmd = [T::zero(); MAX_INT];
    for (k, v) in f_int_d.iter().enumerate() {
        cmd[k] = c::<T>(*v);
    }
    if k_int > 0.0 {
        let mut meas = [T::zero(); MAX_INT];
        measured(&mut meas)?;
        for (k, cm) in cmd.iter_mut().enumerate().take(f_int_d.len()) {
            *cm += c::<T>(k_int) * (c::<T>(f_int_d[k]) - meas[k]);
        }
    }
    Ok(cmd)
}

/// The internal-force command of robot i as a wrench at its grasp (world
/// axes): V_i·cmd for the thesis's basis, (W_i)⁻¹(cmd_{i−1} − cmd_i) for the
/// full basis of consecutive-grasp wrenches (`grasp::internal_wrenches_full`).
#[inline]
pub fn internal_wrench<T: RealField + Copy>(full: bool, b: f64, r: &Vector2<T>, cmd: &[T], i: usize, n: usize) -> Vector3<T> {
    if !full {
        return grasp::v_block(c::<T>(b), r) * Vector3::new(cmd[0], cmd[1], cmd[2]);
    }
    let y = |k: isize| -> Vector3<T> {
        if k < 0 || k as usize >= n - 1 {
            Vector3::zeros()
        } else {
            let k = k as usize;
            Vector3::new(cmd[3 * k], cmd[3 * k + 1], cmd[3 * k + 2])
        }
    };
    grasp::w_inverse_block(r) * (y(i as isize - 1) - y(i as isize))
}

/// The desired internal force F_int^d for a basis (thesis: 3 values, full:
/// 3(n − 1)); empty means zero. Errors name `controller.f_int_d`.
pub fn internal_target(full: bool, f_int_d: &[f64], n: usize) -> Result<Vec<f64>> {
    internal_target_n(if full { 3 * (n - 1) } else { 3 }, f_int_d)
}

/// [`internal_target`] for `n_int` internal-force components.
pub fn internal_target_n(n_int: usize, f_int_d: &[f64]) -> Result<Vec<f64>> {
    let v = if f_int_d.is_empty() { vec![0.0; n_int] } else { f_int_d.to_vec() };
    if v.len() != n_int {
        return Err(Error::config("controller.f_int_d", format!("needs {n_int} values for this internal-force basis")));
    }
    all_finite("controller.f_int_d", &v)?;
    Ok(v)
}
