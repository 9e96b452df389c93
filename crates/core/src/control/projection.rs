//! Discontinuous projection of adaptation laws (7.10):
//!
//! μ̂' = Proj(w Y) = 0 if μ̂ ≥ μ_U and w Y > 0, 0 if μ̂ ≤ μ_L and w Y < 0, w Y otherwise,
//!
//! element by element with per-parameter bounds. It keeps every estimate in
//! [μ_L, μ_U] (7.13) and, for any adaptation function Y, satisfies
//! μ̃ᵀ(μ̂' − w Y) ≤ 0 whenever the true μ lies inside the bounds (7.14) — each
//! element of μ̂' − wY is non-zero only at a bound, where it has the sign
//! that makes the product with μ̃ = μ̂ − μ non-positive. A finite integration
//! step can still overshoot a bound by one step; the loop removes that with
//! [`Bounds::clamp`] after every step (`Controller::project_state`).

use nalgebra::RealField;

use crate::config::check::num;
use crate::control::gains::positive_gains;
use crate::error::{Error, Result};

/// Per-parameter bounds [μ_L, μ_U].
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
}

impl Bounds {
    /// Bounds from explicit lists (empty: `scale_lo`/`scale_hi` times the
    /// nominal value), checked against the initial estimate; errors name `field`.
    pub fn new(field: &str, nominal: &[f64], lower: &[f64], upper: &[f64], scale_lo: f64, scale_hi: f64, initial: &[f64]) -> Result<Self> {
        let n = nominal.len();
        let pick = |v: &[f64], scale: f64, which: &str| -> Result<Vec<f64>> {
            match v.len() {
                0 => Ok(nominal.iter().map(|x| x * scale).collect()),
                1 => Ok(vec![v[0]; n]),
                l if l == n => Ok(v.to_vec()),
                l => Err(Error::config(format!("{field}_{which}"), format!("needs 0, 1 or {n} values, got {l}"))),
            }
        };
        let lo = pick(lower, scale_lo, "lower")?;
        let hi = pick(upper, scale_hi, "upper")?;
        for k in 0..n {
            if !(lo[k].is_finite() && hi[k].is_finite() && lo[k] < hi[k]) {
                return Err(Error::config(format!("{field}_lower[{k}]"), format!("needs finite bounds with lower < upper, got [{}, {}]", num(lo[k]), num(hi[k]))));
            }
            if !(initial[k] >= lo[k] && initial[k] <= hi[k]) {
                return Err(Error::config(format!("{field}_lower[{k}]"), format!("the initial estimate {} lies outside [{}, {}]", num(initial[k]), num(lo[k]), num(hi[k]))));
            }
        }
        Ok(Bounds { lo, hi })
    }

    /// Proj(w Y) for element k at estimate `value` (7.10).
    #[inline]
    pub fn proj<T: RealField + Copy>(&self, k: usize, value: T, rate: T) -> T {
        if (value >= crate::c::<T>(self.hi[k]) && rate > T::zero()) || (value <= crate::c::<T>(self.lo[k]) && rate < T::zero()) {
            T::zero()
        } else {
            rate
        }
    }

    /// Clamp estimates into their bounds.
    #[inline]
    pub fn clamp(&self, x: &mut [f64]) {
        for (k, v) in x.iter_mut().enumerate() {
            *v = v.clamp(self.lo[k], self.hi[k]);
        }
    }
}

/// One block of estimates for [`block_bounds`]: the field prefix for errors
/// (e.g. `controller.theta`), the nominal values, the initial estimates and
/// the explicit lower/upper lists of the config (empty: scale × nominal).
pub type BoundBlock<'a> = (&'a str, &'a [f64], &'a [f64], &'a [f64], &'a [f64]);

/// Bounds of consecutive estimate blocks (in state order), each from its
/// explicit lists or `scale_lo`/`scale_hi` × nominal; the scales are checked
/// positive (errors name `controller.bound_lower_scale` / `_upper_scale`).
pub fn block_bounds(blocks: &[BoundBlock<'_>], scale_lo: f64, scale_hi: f64) -> Result<Bounds> {
    positive_gains("controller.bound_lower_scale", &[scale_lo])?;
    positive_gains("controller.bound_upper_scale", &[scale_hi])?;
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    for (field, nominal, initial, lower, upper) in blocks {
        let b = Bounds::new(field, nominal, lower, upper, scale_lo, scale_hi, initial)?;
        lo.extend(b.lo);
        hi.extend(b.hi);
    }
    Ok(Bounds { lo, hi })
}

/// The rate of an estimate as the adaptation law gives it: zero with
/// adaptation off (`adapt = false`), Proj(rate) (7.10) with bounds, the
/// unprojected rate otherwise. `k` indexes `bounds`.
#[inline]
pub fn gated<T: RealField + Copy>(adapt: bool, bounds: Option<&Bounds>, k: usize, value: T, rate: T) -> T {
    if !adapt {
        T::zero()
    } else if let Some(b) = bounds {
        b.proj(k, value, rate)
    } else {
        rate
    }
}

/// Clamp the estimates that start at `xc[0]` into `bounds` (one per bound;
/// nothing without bounds), after an integration step.
#[inline]
pub fn clamp_block(bounds: Option<&Bounds>, xc: &mut [f64]) {
    if let Some(b) = bounds {
        let nb = b.lo.len();
        b.clamp(&mut xc[..nb]);
    }
}
