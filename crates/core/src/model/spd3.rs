//! The solve of a 3 × 3 symmetric positive-definite system `M x = b` by its Cholesky
//! factorization (square-root free, `M = L D Lᵀ`), written out entry by entry.
//!
//! Every object acceleration (2.39) and both observers' estimated accelerations (4.7) solve such a
//! system once per evaluation. nalgebra's generic factorization gives the same factor, but whether
//! the compiler inlines it depends on how the crate is split into codegen units; written out, the
//! solve is a few dozen flops that always inline (`benches/performance_report.py` counts the
//! instructions). Only the lower triangle of `M` is read, as nalgebra's `cholesky` does.

use nalgebra::{Matrix3, RealField, Vector3};

/// `x` with `M x = b`, or `None` if `M` is not positive definite (a pivot `≤ 0` or NaN).
///
/// The factorization is the square-root-free form of Cholesky's, `M = L D Lᵀ` with `L` unit lower
/// triangular and `D = diag(d₁, d₂, d₃)` (the Cholesky factor is `L √D`): `d₁ = m₁₁`,
/// `lᵢ₁ = mᵢ₁ / d₁`, `d₂ = m₂₂ − l₂₁² d₁`, `l₃₂ = (m₃₂ − l₃₁ l₂₁ d₁) / d₂`,
/// `d₃ = m₃₃ − l₃₁² d₁ − l₃₂² d₂`; `M` is positive definite exactly when every `dᵢ > 0`. Then
/// `L y = b` forward, `z = D⁻¹ y`, `Lᵀ x = z` backward. Each pivot's reciprocal is taken once (three
/// divisions, no square root: the dependent chain a solve waits on is short). Generic over the
/// scalar, so dual numbers carry exact derivatives through it.
#[inline(always)]
pub fn solve_spd3<T: RealField + Copy>(m: &Matrix3<T>, b: &Vector3<T>) -> Option<Vector3<T>> {
    let zero = T::zero();
    let d1 = m[(0, 0)];
    if !(d1 > zero) {
        return None;
    }
    let r1 = d1.recip();
    let (e21, e31) = (m[(1, 0)], m[(2, 0)]); // lᵢ₁ d₁
    let (l21, l31) = (e21 * r1, e31 * r1);
    let d2 = m[(1, 1)] - l21 * e21;
    if !(d2 > zero) {
        return None;
    }
    let r2 = d2.recip();
    let e32 = m[(2, 1)] - l31 * e21; // l₃₂ d₂
    let l32 = e32 * r2;
    let d3 = m[(2, 2)] - l31 * e31 - l32 * e32;
    if !(d3 > zero) {
        return None;
    }
    let r3 = d3.recip();
    let y2 = b[1] - l21 * b[0];
    let y3 = b[2] - l31 * b[0] - l32 * y2;
    let x3 = y3 * r3;
    let x2 = y2 * r2 - l32 * x3;
    let x1 = b[0] * r1 - l21 * x2 - l31 * x3;
    Some(Vector3::new(x1, x2, x3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;
    use proptest::prelude::*;

    /// `A Aᵀ + s I` from nine entries: symmetric positive definite for `s > 0`.
    fn spd(a: [f64; 9], s: f64) -> Matrix3<f64> {
        let a = Matrix3::from_row_slice(&a);
        a * a.transpose() + Matrix3::identity() * s
    }

    proptest! {
        /// The same solution as nalgebra's factorization, and a residual at rounding.
        #[test]
        fn agrees_with_nalgebra(a in prop::array::uniform9(-3.0f64..3.0), s in 0.05f64..5.0,
                                b in prop::array::uniform3(-10.0f64..10.0)) {
            let (m, b) = (spd(a, s), Vector3::from(b));
            let x = solve_spd3(&m, &b).unwrap();
            let reference = m.cholesky().unwrap().solve(&b);
            let scale = reference.norm().max(1.0);
            prop_assert!((x - reference).norm() <= 1e-10 * scale, "{x} vs {reference}");
            prop_assert!((m * x - b).norm() <= 1e-11 * (m.norm() * x.norm() + b.norm()));
        }
    }

    #[test]
    fn only_the_lower_triangle_is_read() {
        let m = spd([1.0, 0.2, -0.5, 0.3, 2.0, 0.1, -0.4, 0.7, 1.5], 0.5);
        let mut upper_changed = m;
        upper_changed[(0, 1)] = 99.0;
        upper_changed[(0, 2)] = -7.0;
        upper_changed[(1, 2)] = 3.0;
        let b = Vector3::new(1.0, -2.0, 0.5);
        assert_eq!(solve_spd3(&m, &b), solve_spd3(&upper_changed, &b));
    }

    #[test]
    fn refuses_what_is_not_positive_definite() {
        let b = Vector3::new(1.0, 2.0, 3.0);
        // each pivot in turn non-positive, and a NaN
        for m in [
            Matrix3::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0),
            Matrix3::new(f64::NAN, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        ] {
            assert!(solve_spd3(&m, &b).is_none(), "{m}");
            assert!(m.cholesky().is_none(), "nalgebra agrees: {m}");
        }
    }

    /// With `M(ε)` and `b(ε)` in dual numbers, the derivative is `x' = M⁻¹ (b' − M' x)`.
    #[test]
    fn dual_numbers_carry_the_derivative() {
        let m0 = spd([1.0, 0.2, -0.5, 0.3, 2.0, 0.1, -0.4, 0.7, 1.5], 0.5);
        let dm = spd([0.1, -0.3, 0.2, 0.0, 0.4, -0.1, 0.2, 0.1, -0.2], 0.0);
        let (b0, db) = (Vector3::new(1.0, -2.0, 0.5), Vector3::new(0.3, 0.1, -0.7));
        let m = Matrix3::from_fn(|i, j| Dual64::new(m0[(i, j)], dm[(i, j)]));
        let b = Vector3::from_fn(|i, _| Dual64::new(b0[i], db[i]));
        let x = solve_spd3(&m, &b).unwrap();
        let x0 = m0.cholesky().unwrap().solve(&b0);
        let expected = m0.cholesky().unwrap().solve(&(db - dm * x0));
        for i in 0..3 {
            assert!((x[i].re - x0[i]).abs() < 1e-12);
            assert!((x[i].eps - expected[i]).abs() < 1e-12, "{i}: {} vs {}", x[i].eps, expected[i]);
        }
    }
}
