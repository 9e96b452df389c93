//! Rigid-body dynamics of one planar 3R arm, H(q) q̈ + C(q, q̇) q̇ + G(q) = T − Jᵀ F_c
//! (thesis (2.10), Appendix D (D.1)–(D.22)).
//!
//! H and C are those of Appendix D (C is the Christoffel form, so Ḣ − 2C is
//! skew and C(q, x) y = C(q, y) x). G uses absolute link angles: (D.20)–(D.22)
//! as printed assume a base angle of 0 (SPEC §3). Independent checks: the
//! Jacobian/Christoffel computation in this module's tests, Pinocchio in the
//! Python tests, and energy conservation in `tests/`.

use nalgebra::{Matrix3, RealField, Vector3};

use crate::c;

/// Number of combined inertial parameters per arm (see [`ArmParams::theta`]).
pub const N_THETA_ARM: usize = 8;

/// Trigonometry of an arm configuration shared by H, C and G.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmTrig<T> {
    /// cos q2.
    pub c2: T,
    /// sin q2.
    pub s2: T,
    /// cos q3.
    pub c3: T,
    /// sin q3.
    pub s3: T,
    /// cos(q2 + q3).
    pub c23: T,
    /// sin(q2 + q3).
    pub s23: T,
    /// cos of the absolute link angles θ_b + q1, … (for gravity).
    pub cabs: [T; 3],
}

impl<T: RealField + Copy> ArmTrig<T> {
    /// Trigonometry at joint angles q for base angle θ_b.
    #[inline]
    pub fn new(base_angle: f64, q: &Vector3<T>) -> Self {
        let (s2, c2) = q[1].sin_cos();
        let (s3, c3) = q[2].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let t1 = c::<T>(base_angle) + q[0];
        let t2 = t1 + q[1];
        let t3 = t2 + q[2];
        ArmTrig { c2, s2, c3, s3, c23, s23, cabs: [t1.cos(), t2.cos(), t3.cos()] }
    }
}

/// Inertial parameters of one arm (Table 3.1).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParams {
    /// Link lengths l_j (m).
    pub l: [f64; 3],
    /// Link masses m_j (kg).
    pub m: [f64; 3],
    /// Link inertias about the centre of mass I_j (kg m²).
    pub inertia: [f64; 3],
    /// Centre-of-mass distances a_j from joint j (m).
    pub a: [f64; 3],
    /// Base angle θ_b (rad), for gravity.
    pub base_angle: f64,
    /// Base height (m), for the potential energy.
    pub base_y: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl ArmParams {
    /// The combined, linearly appearing parameters θ of this arm (SPEC §4 order):
    /// (I1+m1a1², I2+m2a2², I3+m3a3², m2, m3, m1a1, m2a2, m3a3).
    pub fn theta(&self) -> [f64; N_THETA_ARM] {
        let [m1, m2, m3] = self.m;
        let [i1, i2, i3] = self.inertia;
        let [a1, a2, a3] = self.a;
        [i1 + m1 * a1 * a1, i2 + m2 * a2 * a2, i3 + m3 * a3 * a3, m2, m3, m1 * a1, m2 * a2, m3 * a3]
    }

    /// Inertia matrix H(q) of (D.2)–(D.10).
    #[inline]
    pub fn inertia_matrix<T: RealField + Copy>(&self, q: &Vector3<T>) -> Matrix3<T> {
        self.inertia_matrix_theta(&self.theta().map(c::<T>), &ArmTrig::new(self.base_angle, q))
    }

    /// Coriolis/centrifugal matrix C(q, q̇) of (D.11)–(D.19).
    #[inline]
    pub fn coriolis_matrix<T: RealField + Copy>(&self, q: &Vector3<T>, qd: &Vector3<T>) -> Matrix3<T> {
        self.coriolis_matrix_theta(&self.theta().map(c::<T>), &ArmTrig::new(self.base_angle, q), qd)
    }

    /// Gravity vector G(q) = ∂U/∂q with absolute link angles (corrected (D.20)–(D.22)).
    #[inline]
    pub fn gravity<T: RealField + Copy>(&self, q: &Vector3<T>) -> Vector3<T> {
        self.gravity_theta(&self.theta().map(c::<T>), &ArmTrig::new(self.base_angle, q))
    }

    /// H(θ, q), linear in θ (Appendix D written in the combined parameters).
    #[inline]
    pub fn inertia_matrix_theta<T: RealField + Copy>(&self, th: &[T; N_THETA_ARM], tr: &ArmTrig<T>) -> Matrix3<T> {
        let [l1, l2, _] = self.l.map(c::<T>);
        let two = c::<T>(2.0);
        let [t1, t2, t3, t4, t5, _, t7, t8] = *th;
        let h33 = t3;
        let h23 = t3 + t8 * l2 * tr.c3;
        let h22 = t2 + t3 + t5 * l2 * l2 + t8 * two * l2 * tr.c3;
        let h13 = t3 + t8 * (l2 * tr.c3 + l1 * tr.c23);
        let h12 = t2 + t3 + t7 * l1 * tr.c2 + t5 * (l2 * l2 + l1 * l2 * tr.c2) + t8 * (two * l2 * tr.c3 + l1 * tr.c23);
        let h11 = t1 + t2 + t3 + t4 * l1 * l1 + t5 * (l1 * l1 + l2 * l2) + (t7 * l1 + t5 * l1 * l2) * two * tr.c2
            + t8 * two * (l2 * tr.c3 + l1 * tr.c23);
        Matrix3::new(h11, h12, h13, h12, h22, h23, h13, h23, h33)
    }

    /// C(θ, q, q̇), linear in θ.
    #[inline]
    pub fn coriolis_matrix_theta<T: RealField + Copy>(&self, th: &[T; N_THETA_ARM], tr: &ArmTrig<T>, qd: &Vector3<T>) -> Matrix3<T> {
        let [l1, l2, _] = self.l.map(c::<T>);
        let (t5, t7, t8) = (th[4], th[6], th[7]);
        let (s2, s3, s23) = (tr.s2, tr.s3, tr.s23);
        let (d1, d2, d3) = (qd[0], qd[1], qd[2]);
        let p = l1 * t7 + l1 * l2 * t5; // m2 l1 a2 + m3 l1 l2: coefficient of sin q2
        let r = l1 * t8; // m3 l1 a3: coefficient of sin(q2 + q3)
        let s = l2 * t8; // m3 l2 a3: coefficient of sin q3
        let c11 = -p * d2 * s2 - r * (d2 + d3) * s23 - s * d3 * s3;
        let c12 = -p * (d1 + d2) * s2 - r * (d1 + d2 + d3) * s23 - s * d3 * s3;
        let c13 = -(r * s23 + s * s3) * (d1 + d2 + d3);
        let c21 = p * d1 * s2 - s * d3 * s3 + r * d1 * s23;
        let c22 = -s * d3 * s3;
        let c23 = -s * (d1 + d2 + d3) * s3;
        let c31 = s * (d1 + d2) * s3 + r * d1 * s23;
        let c32 = s * (d1 + d2) * s3;
        Matrix3::new(c11, c12, c13, c21, c22, c23, c31, c32, T::zero())
    }

    /// The Coriolis/centrifugal torque C(θ, q, q̇) q̇ as a vector, without forming C: with
    /// D = q̇1 + q̇2 + q̇3, e = q̇1 + q̇2 and E = e + D, the rows of [`ArmParams::coriolis_matrix_theta`]
    /// times q̇ collect to
    /// (−p s2 q̇2 (q̇1 + e) − r s23 (q̇2 + q̇3)(q̇1 + D) − s s3 q̇3 E, (p s2 + r s23) q̇1² − s s3 q̇3 E,
    /// s s3 e² + r s23 q̇1²), where p, r, s are the coefficients of sin q2, sin(q2 + q3), sin q3.
    /// About a third of the arithmetic of the matrix and its product (the plant's per-step path needs
    /// only this; the test compares it with the matrix product).
    #[inline]
    pub fn coriolis_vector_theta<T: RealField + Copy>(&self, th: &[T; N_THETA_ARM], tr: &ArmTrig<T>, qd: &Vector3<T>) -> Vector3<T> {
        let [l1, l2, _] = self.l.map(c::<T>);
        let (t5, t7, t8) = (th[4], th[6], th[7]);
        let (d1, d2, d3) = (qd[0], qd[1], qd[2]);
        let p = (l1 * t7 + l1 * l2 * t5) * tr.s2;
        let r = l1 * t8 * tr.s23;
        let s = l2 * t8 * tr.s3;
        let e = d1 + d2;
        let dd = e + d3;
        let s_e = s * d3 * (e + dd);
        let d11 = d1 * d1;
        Vector3::new(-p * d2 * (d1 + e) - r * (d2 + d3) * (d1 + dd) - s_e, (p + r) * d11 - s_e, s * e * e + r * d11)
    }

    /// G(θ, q), linear in θ (absolute link angles).
    #[inline]
    pub fn gravity_theta<T: RealField + Copy>(&self, th: &[T; N_THETA_ARM], tr: &ArmTrig<T>) -> Vector3<T> {
        let [l1, l2, _] = self.l.map(c::<T>);
        let g = c::<T>(self.g);
        let [_, _, _, t4, t5, t6, t7, t8] = *th;
        let g3 = g * t8 * tr.cabs[2];
        let g2 = g * (t7 + t5 * l2) * tr.cabs[1] + g3;
        let g1 = g * (t6 + (t4 + t5) * l1) * tr.cabs[0] + g2;
        Vector3::new(g1, g2, g3)
    }

    /// The eight θ-columns y_k = H_k b + C_k(q̇) c + G_k, where H(θ) = Σ θ_k H_k,
    /// C(θ) = Σ θ_k C_k, G(θ) = Σ θ_k G_k: the arm's part of the regressor
    /// Θ, computed in one pass (equal to evaluating H, C, G at θ = e_k).
    ///
    /// Written out entry by entry: H_k and C_k are mostly zeros and ones, and a product with a
    /// zero is not free in floating point. Each nonzero entry is summed in the order of the dense
    /// products H_k b, C_k c (the test compares with those to the last bit).
    #[inline]
    pub fn theta_columns<T: RealField + Copy>(&self, tr: &ArmTrig<T>, qd: &Vector3<T>, b: &Vector3<T>, cv: &Vector3<T>) -> [Vector3<T>; N_THETA_ARM] {
        let [l1, l2, _] = self.l.map(c::<T>);
        let two = c::<T>(2.0);
        let g = c::<T>(self.g);
        let z = T::zero();
        let (c2, c3, c23) = (tr.c2, tr.c3, tr.c23);
        let (d1, d2, d3) = (qd[0], qd[1], qd[2]);
        let (s2, s3, s23) = (tr.s2, tr.s3, tr.s23);
        let (b0, b1, b2) = (b[0], b[1], b[2]);
        let (v0, v1, v2) = (cv[0], cv[1], cv[2]);
        let [ca1, ca2, ca3] = tr.cabs;
        let d123 = d1 + d2 + d3;
        // C for unit p (sin q2 coefficient) times c, cf. coriolis_matrix_theta
        let cp_v = Vector3::new(-d2 * s2 * v0 + -(d1 + d2) * s2 * v1, d1 * s2 * v0, z);
        // (C_r l1 + C_s l2) c, for unit r (sin(q2+q3)) and s (sin q3)
        let (m00, m01, m02) = (-(d2 + d3) * s23 * l1 + -d3 * s3 * l2, -d123 * s23 * l1 + -d3 * s3 * l2, -d123 * s23 * l1 + -d123 * s3 * l2);
        let (m10, m11, m12) = (d1 * s23 * l1 + -d3 * s3 * l2, -d3 * s3 * l2, -d123 * s3 * l2);
        let (m20, m21) = (d1 * s23 * l1 + (d1 + d2) * s3 * l2, (d1 + d2) * s3 * l2);
        let crs_v = Vector3::new(m00 * v0 + m01 * v1 + m02 * v2, m10 * v0 + m11 * v1 + m12 * v2, m20 * v0 + m21 * v1);
        let b01 = b0 + b1;
        let b012 = b01 + b2;
        // H_5, H_7, H_8 (symmetric; H_5 and H_7 have zeros in the last row and column)
        let (h5_11, h5_12, h5_22) = (l1 * l1 + l2 * l2 + two * l1 * l2 * c2, l2 * l2 + l1 * l2 * c2, l2 * l2);
        let (h7_11, h7_12) = (two * l1 * c2, l1 * c2);
        let e3 = l2 * c3 + l1 * c23;
        let (h8_11, h8_12, h8_13, h8_22, h8_23) = (two * e3, two * l2 * c3 + l1 * c23, e3, two * l2 * c3, l2 * c3);
        let h5b = Vector3::new(h5_11 * b0 + h5_12 * b1, h5_12 * b0 + h5_22 * b1, z);
        let h7b = Vector3::new(h7_11 * b0 + h7_12 * b1, h7_12 * b0, z);
        let h8b = Vector3::new(h8_11 * b0 + h8_12 * b1 + h8_13 * b2, h8_12 * b0 + h8_22 * b1 + h8_23 * b2, h8_13 * b0 + h8_23 * b1);
        [
            Vector3::new(b0, z, z),
            Vector3::new(b01, b01, z),
            Vector3::new(b012, b012, b012),
            Vector3::new(l1 * l1 * b0 + g * l1 * ca1, z, z),
            h5b + cp_v * (l1 * l2) + Vector3::new(g * (l1 * ca1 + l2 * ca2), g * l2 * ca2, z),
            Vector3::new(g * ca1, z, z),
            h7b + cp_v * l1 + Vector3::new(g * ca2, g * ca2, z),
            h8b + crs_v + Vector3::new(g * ca3, g * ca3, g * ca3),
        ]
    }

    /// G from the cosines of the absolute link angles θ_1, θ_2, θ_3.
    #[inline]
    pub fn gravity_from_cos<T: RealField + Copy>(&self, cos_abs: &[T; 3]) -> Vector3<T> {
        let th = self.theta().map(c::<T>);
        let tr = ArmTrig { c2: T::zero(), s2: T::zero(), c3: T::zero(), s3: T::zero(), c23: T::zero(), s23: T::zero(), cabs: *cos_abs };
        self.gravity_theta(&th, &tr)
    }

    /// Heights of the three link centres of mass (m).
    #[inline]
    pub fn com_heights<T: RealField + Copy>(&self, q: &Vector3<T>) -> [T; 3] {
        let t1 = c::<T>(self.base_angle) + q[0];
        let t2 = t1 + q[1];
        let t3 = t2 + q[2];
        let [l1, l2, _] = self.l.map(c::<T>);
        let [a1, a2, a3] = self.a.map(c::<T>);
        let y0 = c::<T>(self.base_y);
        let y1 = y0 + a1 * t1.sin();
        let y2 = y0 + l1 * t1.sin() + a2 * t2.sin();
        let y3 = y0 + l1 * t1.sin() + l2 * t2.sin() + a3 * t3.sin();
        [y1, y2, y3]
    }

    /// Gravitational potential energy Σ m_j g y_j (J).
    #[inline]
    pub fn potential_energy<T: RealField + Copy>(&self, q: &Vector3<T>) -> T {
        let y = self.com_heights(q);
        let g = c::<T>(self.g);
        (0..3).fold(T::zero(), |acc, j| acc + c::<T>(self.m[j]) * g * y[j])
    }

    /// Kinetic energy ½ q̇ᵀ H q̇ (J).
    #[inline]
    pub fn kinetic_energy<T: RealField + Copy>(&self, q: &Vector3<T>, qd: &Vector3<T>) -> T {
        (qd.transpose() * self.inertia_matrix(q) * qd)[(0, 0)] * c::<T>(0.5)
    }
}

#[cfg(test)]
mod tests {
    //! An independent computation: H from the link Jacobians
    //! H = Σ m_j J_vjᵀ J_vj + I_j J_ωjᵀ J_ωj, C from the Christoffel symbols of
    //! that H (∂H/∂q by dual numbers), G = ∂U/∂q by dual numbers.
    use super::*;
    use num_dual::Dual64;

    fn params(base_angle: f64) -> ArmParams {
        ArmParams {
            l: [0.537, 0.336, 0.606],
            m: [22.5, 15.7, 22.5],
            inertia: [0.5407, 0.1477, 0.6886],
            a: [0.2685, 0.168, 0.303],
            base_angle,
            base_y: 0.0,
            g: 9.81,
        }
    }

    /// H from link Jacobians (generic, so that ∂H/∂q comes from dual numbers).
    fn h_jacobian<T: RealField + Copy>(p: &ArmParams, q: &Vector3<T>) -> Matrix3<T> {
        let th = [c::<T>(p.base_angle) + q[0], c::<T>(p.base_angle) + q[0] + q[1], c::<T>(p.base_angle) + q[0] + q[1] + q[2]];
        let mut h = Matrix3::zeros();
        for j in 0..3 {
            // velocity Jacobian of the centre of mass of link j
            let mut jv = nalgebra::Matrix2x3::<T>::zeros();
            for k in 0..=j {
                let len = if k == j { p.a[j] } else { p.l[k] };
                let (s, co) = th[k].sin_cos();
                for col in 0..=k {
                    jv[(0, col)] -= c::<T>(len) * s;
                    jv[(1, col)] += c::<T>(len) * co;
                }
            }
            let jw = Vector3::from_fn(|col, _| if col <= j { T::one() } else { T::zero() });
            h += jv.transpose() * jv * c::<T>(p.m[j]) + jw * jw.transpose() * c::<T>(p.inertia[j]);
        }
        h
    }

    fn dh_dq(p: &ArmParams, q: &Vector3<f64>, k: usize) -> Matrix3<f64> {
        let qd = Vector3::from_fn(|j, _| Dual64::new(q[j], if j == k { 1.0 } else { 0.0 }));
        h_jacobian(p, &qd).map(|x| x.eps)
    }

    fn christoffel_c(p: &ArmParams, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
        let dh: Vec<Matrix3<f64>> = (0..3).map(|k| dh_dq(p, q, k)).collect();
        Matrix3::from_fn(|k, j| {
            (0..3).map(|i| 0.5 * (dh[i][(k, j)] + dh[j][(k, i)] - dh[k][(i, j)]) * qd[i]).sum()
        })
    }

    fn qs() -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let mut v = Vec::new();
        for i in 0..6 {
            let x = i as f64;
            v.push((
                Vector3::new(-1.2 + 0.3 * x, 0.7 + 0.41 * x, -2.9 + 0.37 * x),
                Vector3::new(0.5 - 0.2 * x, -0.3 + 0.15 * x, 1.1 - 0.3 * x),
            ));
        }
        v
    }

    #[test]
    fn appendix_d_inertia_matches_link_jacobians() {
        let p = params(0.0);
        for (q, _) in qs() {
            let d = p.inertia_matrix(&q) - h_jacobian(&p, &q);
            assert!(d.norm() < 1e-12, "{d}");
        }
    }

    #[test]
    fn appendix_d_coriolis_is_the_christoffel_form() {
        let p = params(0.0);
        for (q, qd) in qs() {
            let d = p.coriolis_matrix(&q, &qd) - christoffel_c(&p, &q, &qd);
            assert!(d.norm() < 1e-11, "{d}");
        }
    }

    #[test]
    fn coriolis_vector_is_the_matrix_times_the_rates() {
        for base in [0.0, 0.7] {
            let p = params(base);
            let th = p.theta();
            for (q, qd) in qs() {
                let tr = ArmTrig::new(base, &q);
                let m = p.coriolis_matrix_theta(&th, &tr, &qd) * qd;
                let v = p.coriolis_vector_theta(&th, &tr, &qd);
                assert!((m - v).norm() <= 1e-13 * (1.0 + m.norm()), "{m} vs {v}");
            }
        }
    }

    #[test]
    fn gravity_is_the_gradient_of_the_potential_for_any_base_angle() {
        for base in [0.0, 0.7, std::f64::consts::PI] {
            let p = params(base);
            for (q, _) in qs() {
                let g = p.gravity(&q);
                for k in 0..3 {
                    let qd = Vector3::from_fn(|j, _| Dual64::new(q[j], if j == k { 1.0 } else { 0.0 }));
                    assert!((p.potential_energy(&qd).eps - g[k]).abs() < 1e-10);
                }
            }
        }
    }

    #[test]
    fn printed_gravity_is_minus_g_for_base_angle_pi() {
        // SPEC §3: (D.20)–(D.22) as printed assume θ_b = 0; for θ_b = π they give −G.
        let p0 = params(0.0);
        let pp = params(std::f64::consts::PI);
        for (q, _) in qs() {
            assert!((p0.gravity(&q) + pp.gravity(&q)).norm() < 1e-10);
        }
    }

    #[test]
    fn theta_columns_are_the_unit_theta_evaluations() {
        let p = params(0.4);
        for (q, qd) in qs() {
            let tr = ArmTrig::new(p.base_angle, &q);
            let b = Vector3::new(0.3, -1.2, 0.7);
            let cv = Vector3::new(-0.5, 0.9, 0.2);
            let cols = p.theta_columns(&tr, &qd, &b, &cv);
            for k in 0..N_THETA_ARM {
                let mut e = [0.0; N_THETA_ARM];
                e[k] = 1.0;
                let y = p.inertia_matrix_theta(&e, &tr) * b + p.coriolis_matrix_theta(&e, &tr, &qd) * cv + p.gravity_theta(&e, &tr);
                assert!((cols[k] - y).norm() < 1e-12 * (1.0 + y.norm()), "column {k}: {} vs {y}", cols[k]);
            }
        }
    }

    /// The θ-columns as dense products H_k b + C_k c + G_k (the form written out in `theta_columns`).
    fn dense_theta_columns(p: &ArmParams, tr: &ArmTrig<f64>, qd: &Vector3<f64>, b: &Vector3<f64>, cv: &Vector3<f64>) -> [Vector3<f64>; N_THETA_ARM] {
        let [l1, l2, _] = p.l;
        let (g, z) = (p.g, 0.0);
        let (c2, c3, c23) = (tr.c2, tr.c3, tr.c23);
        let sym = |h11: f64, h12: f64, h13: f64, h22: f64, h23: f64, h33: f64| Matrix3::new(h11, h12, h13, h12, h22, h23, h13, h23, h33);
        let (d1, d2, d3) = (qd[0], qd[1], qd[2]);
        let (s2, s3, s23) = (tr.s2, tr.s3, tr.s23);
        let cp = Matrix3::new(-d2 * s2, -(d1 + d2) * s2, z, d1 * s2, z, z, z, z, z);
        let cr = Matrix3::new(-(d2 + d3) * s23, -(d1 + d2 + d3) * s23, -(d1 + d2 + d3) * s23, d1 * s23, z, z, d1 * s23, z, z);
        let cs = Matrix3::new(-d3 * s3, -d3 * s3, -(d1 + d2 + d3) * s3, -d3 * s3, -d3 * s3, -(d1 + d2 + d3) * s3, (d1 + d2) * s3, (d1 + d2) * s3, z);
        let [ca1, ca2, ca3] = tr.cabs;
        let e3 = l2 * c3 + l1 * c23;
        [
            sym(1.0, z, z, z, z, z) * b,
            sym(1.0, 1.0, z, 1.0, z, z) * b,
            sym(1.0, 1.0, 1.0, 1.0, 1.0, 1.0) * b,
            sym(l1 * l1, z, z, z, z, z) * b + Vector3::new(g * l1 * ca1, z, z),
            sym(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2, l2 * l2 + l1 * l2 * c2, z, l2 * l2, z, z) * b + cp * cv * (l1 * l2) + Vector3::new(g * (l1 * ca1 + l2 * ca2), g * l2 * ca2, z),
            Vector3::new(g * ca1, z, z),
            sym(2.0 * l1 * c2, l1 * c2, z, z, z, z) * b + cp * cv * l1 + Vector3::new(g * ca2, g * ca2, z),
            sym(2.0 * e3, 2.0 * l2 * c3 + l1 * c23, e3, 2.0 * l2 * c3, l2 * c3, z) * b + (cr * l1 + cs * l2) * cv + Vector3::new(g * ca3, g * ca3, g * ca3),
        ]
    }

    #[test]
    fn theta_columns_written_out_are_the_dense_products_to_the_last_bit() {
        let p = params(0.4);
        for (q, qd) in qs() {
            let tr = ArmTrig::new(p.base_angle, &q);
            for (b, cv) in [(Vector3::new(0.3, -1.2, 0.7), Vector3::new(-0.5, 0.9, 0.2)), (Vector3::new(-2.1, 0.05, 1e-3), Vector3::new(3.0, -0.7, -1.4))] {
                let (fast, dense) = (p.theta_columns(&tr, &qd, &b, &cv), dense_theta_columns(&p, &tr, &qd, &b, &cv));
                assert_eq!(fast, dense);
            }
        }
    }

    #[test]
    fn hdot_minus_2c_is_skew() {
        let p = params(0.0);
        for (q, qd) in qs() {
            let qdual = Vector3::from_fn(|j, _| Dual64::new(q[j], qd[j]));
            let hdot = p.inertia_matrix(&qdual).map(|x| x.eps);
            let s = hdot - p.coriolis_matrix(&q, &qd) * 2.0;
            assert!((s + s.transpose()).norm() < 1e-11);
        }
    }
}
