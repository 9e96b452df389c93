//! Unilateral compliant ground under the object centre (SPEC §2):
//! F_g = max(0, k_g (y_g − y_o) − c_g ẏ_o) along +y when y_o < y_g, else 0.

use nalgebra::RealField;

use crate::c;

/// Ground support parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    /// Whether the ground is present.
    pub enabled: bool,
    /// Ground level y_g (m).
    pub y_g: f64,
    /// Stiffness k_g (N/m).
    pub k_g: f64,
    /// Damping c_g (N s/m).
    pub c_g: f64,
}

impl Ground {
    /// Vertical ground reaction on the object (N, ≥ 0).
    #[inline]
    pub fn force<T: RealField + Copy>(&self, y: T, yd: T) -> T {
        if !self.enabled || y >= c::<T>(self.y_g) {
            return T::zero();
        }
        let f = c::<T>(self.k_g) * (c::<T>(self.y_g) - y) - c::<T>(self.c_g) * yd;
        if f > T::zero() {
            f
        } else {
            T::zero()
        }
    }

    /// Resting height with the weight `w` (N) carried by the ground.
    pub fn settled_height(&self, w: f64) -> f64 {
        self.y_g - w / self.k_g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_only_pushes() {
        let g = Ground { enabled: true, y_g: -0.55, k_g: 1e6, c_g: 1e4 };
        assert_eq!(g.force(-0.5f64, 0.0), 0.0);
        assert!((g.force(-0.551f64, 0.0) - 1000.0).abs() < 1e-6);
        // fast separation: damping would pull, the ground does not
        assert_eq!(g.force(-0.551, 1.0), 0.0);
        assert!((g.force(g.settled_height(784.8), 0.0) - 784.8).abs() < 1e-6);
        let off = Ground { enabled: false, ..g };
        assert_eq!(off.force(-1.0, 0.0), 0.0);
    }
}
