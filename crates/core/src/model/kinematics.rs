//! Planar 3R kinematics: forward kinematics, closed-form inverse kinematics,
//! Jacobian J and its time derivative J̇ (thesis (2.1), (2.6); SPEC §1–2).
//!
//! Joint angles are relative and counter-clockwise; the absolute angle of
//! link j is θ_j = θ_b + q_1 + … + q_j. The end-effector "pose" is
//! (x_e, y_e, φ_e) with φ_e = θ_3. A mirrored arm (SPEC §2) uses −q_j where a
//! standard arm uses q_j for its joint ranges, elbow branch and actuators;
//! `sign` is that s = ±1.

use nalgebra::{Matrix3, RealField, Vector3};

use crate::c;
use crate::error::{Error, Result};

/// Joint angles of an inverse-kinematics solution with the (sin, cos) of each absolute link angle.
pub type IkSolution<T> = (Vector3<T>, [(T, T); 3]);

/// The wrist point of the IK in the base frame, cos q2, sin q2 and the link trigonometry.
#[derive(Debug, Clone, Copy)]
struct Wrist<T> {
    dx: T,
    dy: T,
    c2: T,
    s2: T,
    trig: [(T, T); 3],
}

/// Geometry of one planar 3R arm (SI units, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Arm3R {
    /// Base position (m).
    pub base: [f64; 2],
    /// Base angle θ_b (rad).
    pub base_angle: f64,
    /// Link lengths (m).
    pub l: [f64; 3],
    /// Mirror sign s (+1 standard, −1 mirrored).
    pub sign: f64,
    /// Elbow branch: s·q2 has the sign of `elbow`.
    pub elbow: f64,
    /// Ranges of s·q_j (rad).
    pub range: [[f64; 2]; 3],
    /// (sin θ_b, cos θ_b) (derived; see [`Arm3R::with_derived`]).
    pub base_sc: (f64, f64),
}

impl Arm3R {
    /// Fill the derived field `base_sc` from `base_angle`.
    pub fn with_derived(mut self) -> Self {
        self.base_sc = self.base_angle.sin_cos();
        self
    }

    /// Absolute link angles θ_1, θ_2, θ_3 for joint angles q.
    #[inline]
    pub fn link_angles<T: RealField + Copy>(&self, q: &Vector3<T>) -> [T; 3] {
        let t1 = c::<T>(self.base_angle) + q[0];
        let t2 = t1 + q[1];
        [t1, t2, t2 + q[2]]
    }

    /// Forward kinematics: end-effector (x, y, φ) for joint angles q.
    #[inline]
    pub fn fk<T: RealField + Copy>(&self, q: &Vector3<T>) -> Vector3<T> {
        let th = self.link_angles(q);
        let mut x = c::<T>(self.base[0]);
        let mut y = c::<T>(self.base[1]);
        for j in 0..3 {
            let (s, co) = th[j].sin_cos();
            x += c::<T>(self.l[j]) * co;
            y += c::<T>(self.l[j]) * s;
        }
        Vector3::new(x, y, th[2])
    }

    /// Closed-form inverse kinematics on the configured elbow branch.
    ///
    /// q1 and q3 are wrapped into the 2π window centred on their joint range
    /// (q3 can pass −180°). Errors if the wrist point is out of reach. The
    /// joint ranges themselves are not enforced here (see [`Arm3R::in_range`]).
    pub fn ik<T: RealField + Copy>(&self, pose: &Vector3<T>, robot: usize) -> Result<Vector3<T>> {
        Ok(self.ik_with_trig(pose, robot)?.0)
    }

    /// [`Arm3R::ik`] together with the link trigonometry (sin θ_j, cos θ_j),
    /// obtained algebraically instead of from the angles: with the wrist
    /// point w (world axes) and v = (l1 + l2 cos q2, l2 sin q2), |v| = |w| (law
    /// of cosines), so e^{iθ1} = w · conj(v) / |w|²; e^{iθ2} = (w − l1 e^{iθ1}) / l2;
    /// e^{iθ3} = e^{iφ_e}. Equal to `link_trig(ik(pose))` (unit test), without
    /// three sin/cos evaluations per arm.
    pub fn ik_with_trig<T: RealField + Copy>(&self, pose: &Vector3<T>, robot: usize) -> Result<IkSolution<T>> {
        self.ik_with_trig_sc(pose, pose[2].sin_cos(), robot)
    }

    /// [`Arm3R::ik_with_trig`] given (sin φ_e, cos φ_e) of the pose's angle.
    pub fn ik_with_trig_sc<T: RealField + Copy>(&self, pose: &Vector3<T>, sc_phi: (T, T), robot: usize) -> Result<IkSolution<T>> {
        let w = self.wrist(pose, sc_phi, robot)?;
        let (l1, l2) = (c::<T>(self.l[0]), c::<T>(self.l[1]));
        let sgn = c::<T>(self.sign * self.elbow);
        let q2 = w.c2.acos() * sgn;
        let q1 = w.dy.atan2(w.dx) - (l2 * w.s2).atan2(l1 + l2 * w.c2);
        let q3 = pose[2] - c::<T>(self.base_angle) - q1 - q2;
        Ok((Vector3::new(self.wrap(q1, 0), q2, self.wrap(q3, 2)), w.trig))
    }

    /// The link trigonometry of [`Arm3R::ik_with_trig_sc`] alone, without the joint angles (an
    /// acos and two atan2 an arm fewer: a plant derivative needs the trigonometry only).
    #[inline]
    pub fn ik_trig_sc<T: RealField + Copy>(&self, pose: &Vector3<T>, sc_phi: (T, T), robot: usize) -> Result<[(T, T); 3]> {
        Ok(self.wrist(pose, sc_phi, robot)?.trig)
    }

    /// The wrist point in the base frame, cos q2, sin q2 and the link trigonometry (see [`Arm3R::ik_with_trig`]).
    #[inline]
    fn wrist<T: RealField + Copy>(&self, pose: &Vector3<T>, sc_phi: (T, T), robot: usize) -> Result<Wrist<T>> {
        let l1 = c::<T>(self.l[0]);
        let l2 = c::<T>(self.l[1]);
        let l3 = c::<T>(self.l[2]);
        let (sp, cp) = sc_phi;
        let wx = pose[0] - l3 * cp - c::<T>(self.base[0]);
        let wy = pose[1] - l3 * sp - c::<T>(self.base[1]);
        let (sb, cb) = self.base_sc;
        let dx = c::<T>(cb) * wx + c::<T>(sb) * wy;
        let dy = -c::<T>(sb) * wx + c::<T>(cb) * wy;
        // the constant divisors as reciprocals (formed from the lengths, off the dependent chain): a
        // division on the path from the pose to the angles waits several times a multiplication
        let c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) * c::<T>(0.5 / (self.l[0] * self.l[1]));
        if !(c2 <= T::one() && c2 >= -T::one()) {
            return Err(Error::Unreachable {
                robot,
                message: format!(
                    "end-effector pose ({}, {}, {}°) is out of reach (cos q2 = {})",
                    short(pose[0].to_subset().unwrap_or(f64::NAN), 4),
                    short(pose[1].to_subset().unwrap_or(f64::NAN), 4),
                    short(pose[2].to_subset().unwrap_or(f64::NAN).to_degrees(), 2),
                    short(c2.to_subset().unwrap_or(f64::NAN), 4)
                ),
            });
        }
        let sgn = c::<T>(self.sign * self.elbow);
        // sin q2 and cos q2 without re-evaluating them: cos q2 = c2, sin q2 = ±√(1 − c2²)
        let s2 = (T::one() - c2 * c2).sqrt() * sgn;
        let (vx, vy) = (l1 + l2 * c2, l2 * s2);
        let inv_w2 = (wx * wx + wy * wy).recip();
        let (c1, s1) = ((wx * vx + wy * vy) * inv_w2, (wy * vx - wx * vy) * inv_w2);
        let inv_l2 = c::<T>(self.l[1].recip());
        let (c2a, s2a) = ((wx - l1 * c1) * inv_l2, (wy - l1 * s1) * inv_l2);
        Ok(Wrist { dx, dy, c2, s2, trig: [(s1, c1), (s2a, c2a), (sp, cp)] })
    }

    /// Wrap q_j into the 2π window centred on its joint range.
    #[inline]
    fn wrap<T: RealField + Copy>(&self, q: T, j: usize) -> T {
        let mid = c::<T>(self.sign * 0.5 * (self.range[j][0] + self.range[j][1]));
        // comparisons only (no floor), so that dual numbers pass through
        let two_pi = T::two_pi();
        let mut q = q;
        // atan2 differences lie within a few turns: a bounded loop, safe for non-finite input
        for _ in 0..4 {
            if q - mid >= T::pi() {
                q -= two_pi;
            } else if q - mid < -T::pi() {
                q += two_pi;
            }
        }
        q
    }

    /// Whether every joint lies inside its range (with a tolerance in rad).
    pub fn in_range(&self, q: &Vector3<f64>, tol: f64) -> bool {
        (0..3).all(|j| {
            let sq = self.sign * q[j];
            sq >= self.range[j][0] - tol && sq <= self.range[j][1] + tol
        })
    }

    /// (sin θ_j, cos θ_j) of the absolute link angles, shared by J, J̇ and G.
    #[inline]
    pub fn link_trig<T: RealField + Copy>(&self, q: &Vector3<T>) -> [(T, T); 3] {
        self.link_angles(q).map(|t| t.sin_cos())
    }

    /// Jacobian J = ∂(x, y, φ)/∂q (2.6).
    #[inline]
    pub fn jacobian<T: RealField + Copy>(&self, q: &Vector3<T>) -> Matrix3<T> {
        self.jacobian_from_trig(&self.link_trig(q))
    }

    /// Jacobian from precomputed link trigonometry.
    #[inline]
    pub fn jacobian_from_trig<T: RealField + Copy>(&self, trig: &[(T, T); 3]) -> Matrix3<T> {
        let mut jm = Matrix3::zeros();
        // contribution of link j to the columns k <= j
        for j in 0..3 {
            let (s, co) = trig[j];
            let lx = -c::<T>(self.l[j]) * s;
            let ly = c::<T>(self.l[j]) * co;
            for k in 0..=j {
                jm[(0, k)] += lx;
                jm[(1, k)] += ly;
            }
        }
        jm[(2, 0)] = T::one();
        jm[(2, 1)] = T::one();
        jm[(2, 2)] = T::one();
        jm
    }

    /// Time derivative of the Jacobian, J̇(q, q̇).
    #[inline]
    pub fn jacobian_dot<T: RealField + Copy>(&self, q: &Vector3<T>, qd: &Vector3<T>) -> Matrix3<T> {
        self.jacobian_dot_from_trig(&self.link_trig(q), qd)
    }

    /// The product J̇(q, q̇) q̇ from precomputed link trigonometry, without J̇: link j adds
    /// −l_j ω_j² (cos θ_j, sin θ_j) with ω_j = q̇_1 + … + q̇_j its absolute rate (the third row of J̇ is 0).
    #[inline]
    pub fn jacobian_dot_qd_from_trig<T: RealField + Copy>(&self, trig: &[(T, T); 3], qd: &Vector3<T>) -> Vector3<T> {
        self.jacobian_dot_times_from_trig(trig, qd, qd)
    }

    /// J̇(q̇) y from precomputed link trigonometry, without forming J̇: column k of J̇ is
    /// Σ_{j ≥ k} l_j θ̇_j (−cos θ_j, −sin θ_j, 0), so J̇ y = Σ_j l_j θ̇_j Y_j (−cos θ_j, −sin θ_j, 0)
    /// with Y_j = y_1 + … + y_j (a third of the matrix and its product; the test compares them).
    #[inline]
    pub fn jacobian_dot_times_from_trig<T: RealField + Copy>(&self, trig: &[(T, T); 3], qd: &Vector3<T>, y: &Vector3<T>) -> Vector3<T> {
        let (w, yy) = (link_rates(qd), link_rates(y));
        let mut v = Vector3::zeros();
        for j in 0..3 {
            let (s, co) = trig[j];
            let lwy = c::<T>(self.l[j]) * w[j] * yy[j];
            v[0] -= lwy * co;
            v[1] -= lwy * s;
        }
        v
    }

    /// J̇ from precomputed link trigonometry.
    #[inline]
    pub fn jacobian_dot_from_trig<T: RealField + Copy>(&self, trig: &[(T, T); 3], qd: &Vector3<T>) -> Matrix3<T> {
        let w = link_rates(qd);
        let mut jd = Matrix3::zeros();
        for j in 0..3 {
            let (s, co) = trig[j];
            let lx = -c::<T>(self.l[j]) * co * w[j];
            let ly = -c::<T>(self.l[j]) * s * w[j];
            for k in 0..=j {
                jd[(0, k)] += lx;
                jd[(1, k)] += ly;
            }
        }
        jd
    }
}

/// Absolute link rates θ̇_j = q̇_1 + … + q̇_j.
#[inline]
fn link_rates<T: RealField + Copy>(qd: &Vector3<T>) -> [T; 3] {
    [qd[0], qd[0] + qd[1], qd[0] + qd[1] + qd[2]]
}

/// `v` with `digits` decimals, or in exponent form when it is huge (a pose of 1e300 m must not print
/// 300 digits).
fn short(v: f64, digits: usize) -> String {
    if v.abs() < 1e6 || !v.is_finite() {
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn arm(sign: f64) -> Arm3R {
        let d = |x: f64| x.to_radians();
        Arm3R {
            base: [0.2, -0.1],
            base_angle: if sign > 0.0 { 0.3 } else { std::f64::consts::PI },
            l: [0.537, 0.336, 0.606],
            sign,
            elbow: 1.0,
            range: [[d(-80.0), d(10.0)], [d(40.0), d(170.0)], [d(-185.0), d(-70.0)]],
            base_sc: (0.0, 1.0),
        }
        .with_derived()
    }

    fn sample_q(a: &Arm3R, u: [f64; 3]) -> Vector3<f64> {
        Vector3::from_fn(|j, _| a.sign * (a.range[j][0] + u[j] * (a.range[j][1] - a.range[j][0])))
    }

    #[test]
    fn ik_inverts_fk_inside_the_ranges() {
        for sign in [1.0, -1.0] {
            let a = arm(sign);
            for i in 0..7 {
                for k in 0..7 {
                    for m in 0..7 {
                        let u = [0.02 + 0.16 * i as f64, 0.02 + 0.16 * k as f64, 0.02 + 0.16 * m as f64];
                        let q = sample_q(&a, u);
                        let q2 = a.ik(&a.fk(&q), 0).unwrap();
                        assert!((q - q2).norm() < 1e-9, "sign {sign}: {q} vs {q2}");
                    }
                }
            }
        }
    }

    /// The algebraic link trigonometry of `ik_with_trig` equals sin/cos of the
    /// link angles of the returned q, values and (dual) derivatives.
    #[test]
    fn ik_trigonometry_is_that_of_the_angles() {
        for sign in [1.0, -1.0] {
            let a = arm(sign);
            for i in 0..5 {
                let q = sample_q(&a, [0.1 + 0.2 * i as f64, 0.9 - 0.2 * i as f64, 0.5]);
                let pose = a.fk(&q);
                let pd = Vector3::new(Dual64::new(pose[0], 0.3), Dual64::new(pose[1], -0.7), Dual64::new(pose[2], 0.2));
                let (qd, trig) = a.ik_with_trig(&pd, 0).unwrap();
                let exact = a.link_trig(&qd);
                for j in 0..3 {
                    for (x, y) in [(trig[j].0, exact[j].0), (trig[j].1, exact[j].1)] {
                        assert!((x.re - y.re).abs() < 1e-12 && (x.eps - y.eps).abs() < 1e-10, "sign {sign} link {j}: {x} vs {y}");
                    }
                }
            }
        }
    }

    #[test]
    fn trigonometry_alone_is_that_of_the_full_ik_bit_for_bit() {
        // ik_trig_sc (a derivative's IK: no angles) and ik_with_trig_sc share the wrist computation
        for sign in [1.0, -1.0] {
            let a = arm(sign);
            for i in 0..5 {
                let q = sample_q(&a, [0.15 + 0.17 * i as f64, 0.8 - 0.15 * i as f64, 0.35]);
                let pose = a.fk(&q);
                let sc = pose[2].sin_cos();
                let (_, full) = a.ik_with_trig_sc(&pose, sc, 0).unwrap();
                assert_eq!(a.ik_trig_sc(&pose, sc, 0).unwrap(), full, "sign {sign}, sample {i}");
            }
            assert!(matches!(a.ik_trig_sc(&Vector3::new(5.0, 5.0, 0.0), (0.0, 1.0), 2), Err(Error::Unreachable { robot: 2, .. })));
        }
    }

    /// J̇ q̇ without J̇ is the product of the matrix form, for any rates (the matrix itself is
    /// checked against dual numbers below); the third component is exactly zero.
    #[test]
    fn jacobian_dot_times_rates_is_the_matrix_product() {
        for sign in [1.0, -1.0] {
            let a = arm(sign);
            for i in 0..5 {
                let q = sample_q(&a, [0.1 + 0.2 * i as f64, 0.7 - 0.1 * i as f64, 0.45]);
                let qd = Vector3::new(0.4 - 0.3 * i as f64, -1.1 + 0.5 * i as f64, 2.0 - 0.7 * i as f64);
                let trig = a.link_trig(&q);
                let full = a.jacobian_dot_from_trig(&trig, &qd) * qd;
                let fast = a.jacobian_dot_qd_from_trig(&trig, &qd);
                assert!((full - fast).norm() <= 1e-14 * (1.0 + full.norm()), "sign {sign}, sample {i}: {full} vs {fast}");
                assert_eq!(fast[2], 0.0);
                // J̇(q̇) y for y ≠ q̇
                let y = Vector3::new(1.3 - 0.2 * i as f64, 0.6, -0.9 + 0.4 * i as f64);
                let full_y = a.jacobian_dot_from_trig(&trig, &qd) * y;
                let fast_y = a.jacobian_dot_times_from_trig(&trig, &qd, &y);
                assert!((full_y - fast_y).norm() <= 1e-14 * (1.0 + full_y.norm()), "sign {sign}, sample {i}: {full_y} vs {fast_y}");
                assert_eq!(fast_y[2], 0.0);
            }
        }
    }

    #[test]
    fn jacobian_and_its_derivative_match_dual_numbers() {
        let a = arm(1.0);
        let q = sample_q(&a, [0.3, 0.6, 0.4]);
        let qd = Vector3::new(0.7, -0.4, 1.1);
        // d/dt fk(q + t qd) = J qd; d/dt J(q + t qd) = J̇(q, qd)
        let qdual = Vector3::from_fn(|j, _| Dual64::new(q[j], qd[j]));
        let pose = a.fk(&qdual);
        let jv = a.jacobian(&q) * qd;
        let jdual = a.jacobian(&qdual);
        let jdot = a.jacobian_dot(&q, &qd);
        for r in 0..3 {
            assert!((pose[r].eps - jv[r]).abs() < 1e-12);
            for k in 0..3 {
                assert!((jdual[(r, k)].eps - jdot[(r, k)]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn mirrored_arm_is_the_mirror_image() {
        let mut a = arm(1.0);
        a.base = [0.0, 0.0];
        a.base_angle = 0.0;
        let mut b = arm(-1.0);
        b.base = [2.3, 0.0];
        let q = sample_q(&a, [0.4, 0.5, 0.6]);
        let pa = a.fk(&q);
        let pb = b.fk(&(-q));
        assert!((pb[0] - (2.3 - pa[0])).abs() < 1e-12);
        assert!((pb[1] - pa[1]).abs() < 1e-12);
        let dphi = (pb[2] - (std::f64::consts::PI - pa[2])).rem_euclid(std::f64::consts::TAU);
        assert!(dphi.min(std::f64::consts::TAU - dphi) < 1e-12);
    }

    #[test]
    fn out_of_reach_is_an_error() {
        let a = arm(1.0);
        assert!(matches!(a.ik(&Vector3::new(5.0, 5.0, 0.0), 3), Err(Error::Unreachable { robot: 3, .. })));
    }
}
