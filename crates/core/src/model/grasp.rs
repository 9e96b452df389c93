//! Planar grasp algebra (thesis (2.3)–(2.5), (2.12)–(2.16); SPEC §1).
//!
//! With r = p_e − p_o in world axes:
//! W^i = [[1,0,0],[0,1,0],[−r_y, r_x, 1]] maps the wrench F_c^i that
//! end-effector i applies on the object to the object centre (2.12);
//! W†^i = α^i [[1,0,0],[0,1,0],[r_y, −r_x, 1]] (2.14) and
//! V^i = b^i [[1,0,0],[0,1,0],[r_y, −r_x, 1]] (2.15). Σα = 1 gives W W† = I,
//! Σb = 0 gives W V = 0. The internal force is F_int = V⁺ (I − W†W) F_c (2.13).
//!
//! For n ≥ 3 the thesis's V has 3 columns while null(W) has 3(n − 1); the
//! full basis of [`internal_wrenches_full`] (wrenches between consecutive
//! grasps) spans all of it.

use nalgebra::{Matrix3, RealField, Vector2, Vector3};

/// W^i for a grasp offset r (world axes).
#[inline]
pub fn w_block<T: RealField + Copy>(r: &Vector2<T>) -> Matrix3<T> {
    Matrix3::new(T::one(), T::zero(), T::zero(), T::zero(), T::one(), T::zero(), -r[1], r[0], T::one())
}

/// m Wᵀ for W = [`w_block`]`(r)`, from W's structure: the first two columns are m's, the third is
/// −r_y m₀ + r_x m₁ + m₂ (6 products instead of 27; the same sums in the same order, so the same bits).
#[inline]
pub fn times_w_transpose<T: RealField + Copy>(m: &Matrix3<T>, r: &Vector2<T>) -> Matrix3<T> {
    let mut out = *m;
    let (ry, rx) = (-r[1], r[0]);
    for row in 0..3 {
        out[(row, 2)] = m[(row, 0)] * ry + m[(row, 1)] * rx + m[(row, 2)];
    }
    out
}

/// The transport block [[1,0,0],[0,1,0],[r_y, −r_x, 1]] = (W^i)⁻¹ shared by W† and V.
#[inline]
pub fn w_inverse_block<T: RealField + Copy>(r: &Vector2<T>) -> Matrix3<T> {
    Matrix3::new(T::one(), T::zero(), T::zero(), T::zero(), T::one(), T::zero(), r[1], -r[0], T::one())
}

/// W†^i = α^i (W^i)⁻¹ (2.14).
#[inline]
pub fn w_dagger_block<T: RealField + Copy>(alpha: T, r: &Vector2<T>) -> Matrix3<T> {
    w_inverse_block(r) * alpha
}

/// V^i = b^i (W^i)⁻¹ (2.15).
#[inline]
pub fn v_block<T: RealField + Copy>(b: T, r: &Vector2<T>) -> Matrix3<T> {
    w_inverse_block(r) * b
}

/// The coefficients b^i of (2.16) (equal contribution to internal loading).
pub fn default_b(n: usize) -> Vec<f64> {
    let nf = n as f64;
    (1..=n)
        .map(|i| {
            let s = if i % 2 == 0 { 1.0 } else { -1.0 };
            let odd = if n % 2 == 1 { 1.0 } else { 0.0 };
            2.0 * s / (nf - s * odd)
        })
        .collect()
}

/// External wrench at the object centre F_ext = W F_c (2.12).
pub fn external_wrench<T: RealField + Copy>(r: &[Vector2<T>], fc: &[Vector3<T>]) -> Vector3<T> {
    r.iter().zip(fc).fold(Vector3::zeros(), |acc, (ri, fi)| acc + w_block(ri) * fi)
}

/// Internal force F_int = V⁺ (I − W†W) F_c (2.13) with the thesis's V.
pub fn internal_force<T: RealField + Copy>(r: &[Vector2<T>], alpha: &[f64], b: &[f64], fc: &[Vector3<T>]) -> Vector3<T> {
    let f_ext = external_wrench(r, fc);
    let mut vtv = Matrix3::zeros();
    let mut vtres = Vector3::zeros();
    for i in 0..r.len() {
        let vi = v_block(crate::c::<T>(b[i]), &r[i]);
        let res = fc[i] - w_dagger_block(crate::c::<T>(alpha[i]), &r[i]) * f_ext;
        vtv += vi.transpose() * vi;
        vtres += vi.transpose() * res;
    }
    vtv.try_inverse().map(|m| m * vtres).unwrap_or_else(Vector3::zeros)
}

/// Contact wrenches F_c = W† F_ext + V F_int (2.13).
pub fn contact_wrenches(r: &[Vector2<f64>], alpha: &[f64], b: &[f64], f_ext: &Vector3<f64>, f_int: &Vector3<f64>) -> Vec<Vector3<f64>> {
    (0..r.len()).map(|i| w_dagger_block(alpha[i], &r[i]) * f_ext + v_block(b[i], &r[i]) * f_int).collect()
}

/// Full internal-force coordinates for any n (3(n − 1) components).
///
/// Basis: for k = 0..n−2, a pair of equal and opposite wrenches (expressed
/// at the object centre) acting at grasps k and k + 1. The returned
/// coordinates y satisfy F_c^i = W†^i F_ext + (W^i)⁻¹ (y_{i−1} − y_i) with
/// y_{−1} = y_{n−1} = 0: y_k is the internal wrench that grasps k+1..n−1
/// together exert, seen at the object centre. For n = 2 and b = (−1, +1),
/// y_0 equals the thesis's F_int.
pub fn internal_wrenches_full<T: RealField + Copy>(r: &[Vector2<T>], alpha: &[f64], fc: &[Vector3<T>]) -> Vec<Vector3<T>> {
    let n = r.len();
    let f_ext = external_wrench(r, fc);
    // residual wrenches transported to the object centre: W_i (F_i − W†_i F_ext)
    let res: Vec<Vector3<T>> = (0..n).map(|i| w_block(&r[i]) * (fc[i] - w_dagger_block(crate::c::<T>(alpha[i]), &r[i]) * f_ext)).collect();
    // N y: grasp i gets y_i − y_{i+1} (y_0 = y_n = 0, 1-based pairs); invert by prefix sums
    let mut y = Vec::with_capacity(n.saturating_sub(1));
    let mut acc = Vector3::zeros();
    for i in (1..n).rev() {
        acc += res[i];
        y.push(acc);
    }
    y.reverse();
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offsets() -> Vec<Vector2<f64>> {
        vec![Vector2::new(-0.25, 0.03), Vector2::new(0.25, -0.02), Vector2::new(0.01, 0.15)]
    }

    #[test]
    fn w_w_dagger_is_identity_and_w_v_is_zero() {
        let r = offsets();
        let alpha = [0.2, 0.5, 0.3];
        let b = default_b(3);
        let mut wwd = Matrix3::zeros();
        let mut wv = Matrix3::zeros();
        for i in 0..3 {
            wwd += w_block(&r[i]) * w_dagger_block(alpha[i], &r[i]);
            wv += w_block(&r[i]) * v_block(b[i], &r[i]);
        }
        assert!((wwd - Matrix3::identity()).norm() < 1e-14);
        assert!(wv.norm() < 1e-14);
    }

    #[test]
    fn times_w_transpose_is_the_full_product() {
        let m = Matrix3::new(0.3, -1.2, 2.5, 4.0, 0.7, -0.1, 1.9, -3.3, 0.45);
        for r in offsets() {
            let full = m * w_block(&r).transpose();
            let fast = times_w_transpose(&m, &r);
            assert_eq!(full, fast, "the same sums in the same order");
        }
    }

    #[test]
    fn default_b_matches_the_thesis_examples() {
        assert_eq!(default_b(2), vec![-1.0, 1.0]);
        let b5 = default_b(5);
        let expect = [-1.0 / 3.0, 0.5, -1.0 / 3.0, 0.5, -1.0 / 3.0];
        for (x, y) in b5.iter().zip(expect) {
            assert!((x - y).abs() < 1e-15);
        }
        assert!(b5.iter().sum::<f64>().abs() < 1e-15);
    }

    #[test]
    fn decomposition_round_trips() {
        let r = &offsets()[..2];
        let alpha = [0.6, 0.4];
        let b = [-1.0, 1.0];
        let f_ext = Vector3::new(12.0, 700.0, -30.0);
        let f_int = Vector3::new(-40.0, 5.0, 120.0);
        let fc = contact_wrenches(r, &alpha, &b, &f_ext, &f_int);
        assert!((external_wrench(r, &fc) - f_ext).norm() < 1e-10);
        assert!((internal_force(r, &alpha, &b, &fc) - f_int).norm() < 1e-10);
        // for n = 2 the full coordinates are the thesis's F_int transported to the object centre
        let full = internal_wrenches_full(r, &alpha, &fc);
        assert_eq!(full.len(), 1);
        assert!((full[0] - w_block(&r[1]) * v_block(1.0, &r[1]) * f_int).norm() < 1e-10);
    }

    #[test]
    fn full_basis_spans_the_null_space_for_three_robots() {
        let r = offsets();
        let alpha = [0.2, 0.5, 0.3];
        // arbitrary contact wrenches: reconstruct them from F_ext and the 6 internal coordinates
        let fc = vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(-4.0, 5.0, 0.5), Vector3::new(2.0, -1.0, 7.0)];
        let f_ext = external_wrench(&r, &fc);
        let y = internal_wrenches_full(&r, &alpha, &fc);
        assert_eq!(y.len(), 2);
        for i in 0..3 {
            // y_{i-1} − y_i with y_{-1} = 0 and y_2 = 0; the sign makes res_0 = −y_0
            let yi = if i < 2 { y[i] } else { Vector3::zeros() };
            let yim1 = if i > 0 { y[i - 1] } else { Vector3::zeros() };
            let internal_i = w_inverse_block(&r[i]) * (yim1 - yi);
            let rebuilt = w_dagger_block(alpha[i], &r[i]) * f_ext + internal_i;
            assert!((rebuilt - fc[i]).norm() < 1e-12, "grasp {i}");
        }
    }
}
