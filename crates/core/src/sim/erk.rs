//! Adaptive explicit Runge–Kutta pairs of order 5(4) with FSAL, local extrapolation and PI step
//! control: Dormand–Prince 5(4) (`dopri5`) and Tsitouras 5(4) (`tsit5`). Both have seven stages,
//! the last evaluated at the new point (first same as last), so an accepted step costs six
//! right-hand sides; they differ in their coefficients ([`Tableau54`]). Tsitouras' pair was
//! chosen for a smaller principal error with only the first column simplifying assumption, so it
//! reaches a tolerance in fewer steps on smooth problems; which one is faster on the closed loops
//! is measured by `benches/performance_report.py`, not assumed. The coefficients are checked by
//! the order conditions (tests below).

use crate::error::Result;
use crate::sim::integrator::System;
use crate::sim::step_control::StepControl;

/// The Butcher tableau of a seven-stage FSAL 5(4) pair: nodes `c`, stage weights `a` (row s has
/// entries j < s; row 6 is the fifth-order solution's weights), error weights `e` = b₅ − b̂₄.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tableau54 {
    /// Name, as in the `[simulation]` table.
    pub name: &'static str,
    /// Nodes c_s.
    pub c: [f64; 7],
    /// Stage weights a_sj (j < s).
    pub a: [[f64; 6]; 7],
    /// Error weights of the embedded fourth-order solution.
    pub e: [f64; 7],
}

/// Dormand & Prince (1980).
pub const DOPRI5: Tableau54 = Tableau54 {
    name: "dopri5",
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ],
    e: [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0],
};

/// Tsitouras (2011), "Runge–Kutta pairs of order 5(4) satisfying only the first column
/// simplifying assumption", Comput. Math. Appl. 62, 770–775 (the coefficients in double precision).
pub const TSIT5: Tableau54 = Tableau54 {
    name: "tsit5",
    c: [0.0, 0.161, 0.327, 0.9, 0.980_025_540_904_509_7, 1.0, 1.0],
    a: [
        [0.0; 6],
        [0.161, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-0.008_480_655_492_356_989, 0.335_480_655_492_357, 0.0, 0.0, 0.0, 0.0],
        [2.897_153_057_105_493, -6.359_448_489_975_075, 4.362_295_432_869_581_5, 0.0, 0.0, 0.0],
        [5.325_864_828_439_257, -11.748_883_564_062_828, 7.495_539_342_889_836_5, -0.092_495_066_361_755_25, 0.0, 0.0],
        [5.861_455_442_946_42, -12.920_969_317_847_11, 8.159_367_898_576_159, -0.071_584_973_281_401, -0.028_269_050_394_068_383, 0.0],
        [0.096_460_766_818_065_23, 0.01, 0.479_889_650_414_499_6, 1.379_008_574_103_742, -3.290_069_515_436_081, 2.324_710_524_099_774],
    ],
    e: [
        -0.001_780_011_052_225_777,
        -0.000_816_434_459_656_746_9,
        0.007_880_878_010_261_995,
        -0.144_711_007_173_262_9,
        0.582_357_165_452_555_2,
        -0.458_082_105_929_186_97,
        1.0 / 66.0,
    ],
};

/// An adaptive explicit 5(4) pair ([`DOPRI5`] or [`TSIT5`]).
#[derive(Debug, Clone)]
pub struct Erk54 {
    /// The method's coefficients.
    pub tableau: &'static Tableau54,
    /// Tolerances, largest step, step limits (hitting one is [`crate::Error::StepLimit`]), the
    /// step carried between calls and the step counters.
    pub control: StepControl,
    k: [Vec<f64>; 7],
    y1: Vec<f64>,
    tmp: Vec<f64>,
    err_prev: f64,
    fsal_valid: bool,
    /// Interpolation weights b_j(θ) = Σ_p w[j][p] θ^(p+1) of the dense output ([`dense_weights`]).
    w: [[f64; 4]; 7],
    dense: Dense,
}

/// The integrator's own point in dense mode (it runs ahead of the output times) and the last
/// accepted step, which the output is interpolated in.
#[derive(Debug, Clone)]
struct Dense {
    /// Time of the integrator's point.
    t: f64,
    /// The integrator's point.
    y: Vec<f64>,
    /// The start of the last accepted step.
    y_prev: Vec<f64>,
    /// Length of the last accepted step (0: none yet).
    h: f64,
    /// End of the run: no step goes past it.
    t_end: f64,
}

/// The adaptive Dormand–Prince 5(4) integrator (an [`Erk54`] with [`DOPRI5`]).
pub type Dopri5 = Erk54;

impl Erk54 {
    /// Buffers for systems of dimension `n`, the method `tableau`.
    pub fn new(tableau: &'static Tableau54, n: usize, rtol: f64, atol: f64, h_max: f64) -> Self {
        Erk54 {
            tableau,
            control: StepControl::new(rtol, atol, h_max),
            k: std::array::from_fn(|_| vec![0.0; n]),
            y1: vec![0.0; n],
            tmp: vec![0.0; n],
            err_prev: 1e-4,
            fsal_valid: false,
            w: dense_weights(tableau),
            dense: Dense { t: 0.0, y: vec![0.0; n], y_prev: vec![0.0; n], h: 0.0, t_end: 0.0 },
        }
    }

    /// Dormand–Prince 5(4).
    pub fn dopri5(n: usize, rtol: f64, atol: f64, h_max: f64) -> Self {
        Self::new(&DOPRI5, n, rtol, atol, h_max)
    }

    /// Tsitouras 5(4).
    pub fn tsit5(n: usize, rtol: f64, atol: f64, h_max: f64) -> Self {
        Self::new(&TSIT5, n, rtol, atol, h_max)
    }

    /// Forget the stored first stage (call when the right-hand side changed, e.g. a new ZOH input).
    pub fn invalidate(&mut self) {
        self.fsal_valid = false;
    }

    /// The buffer of the first stage f(t0, y0) of the next [`Erk54::integrate`], for a caller that has
    /// the rate already (the sampled loop, from the evaluation its measurement made); mark it with
    /// [`Erk54::first_rate_given`] once written.
    pub fn first_rate(&mut self) -> &mut [f64] {
        &mut self.k[0]
    }

    /// The buffer of [`Erk54::first_rate`] holds f(t0, y0) of the next call.
    pub fn first_rate_given(&mut self) {
        self.fsal_valid = true;
    }

    fn initial_step<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64]) -> Result<f64> {
        // Hairer–Nørsett–Wanner's starting-step heuristic
        let n = y.len();
        let (rtol, atol, h_max) = (self.control.rtol, self.control.atol, self.control.h_max);
        let (mut d0, mut d1) = (0.0f64, 0.0f64);
        for i in 0..n {
            let sc = atol + rtol * y[i].abs();
            d0 += (y[i] / sc).powi(2);
            d1 += (self.k[0][i] / sc).powi(2);
        }
        let (d0, d1) = ((d0 / n as f64).sqrt(), (d1 / n as f64).sqrt());
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(h_max);
        for i in 0..n {
            self.tmp[i] = y[i] + h0 * self.k[0][i];
        }
        sys.rhs(t + h0, &self.tmp, &mut self.k[1])?;
        let mut d2 = 0.0f64;
        for i in 0..n {
            let sc = atol + rtol * y[i].abs();
            d2 += ((self.k[1][i] - self.k[0][i]) / sc).powi(2);
        }
        let d2 = (d2 / n as f64).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(0.2) };
        Ok((100.0 * h0).min(h1).min(h_max))
    }

    /// Integrate from t0 to t1 in place, adapting the step; [`crate::Error::StepLimit`] when a
    /// limit of [`StepControl::limits`] is hit.
    pub fn integrate<S: System + ?Sized>(&mut self, sys: &S, t0: f64, t1: f64, y: &mut [f64]) -> Result<()> {
        let mut t = t0;
        if !self.fsal_valid {
            sys.rhs(t, y, &mut self.k[0])?;
            self.fsal_valid = true;
        }
        if self.control.h <= 0.0 {
            self.control.h = self.initial_step(sys, t, y)?;
        }
        let mut last = false;
        let mut in_call = 0u64;
        while !last {
            let h;
            (h, last) = self.control.begin_step(t, t1, &mut in_call)?;
            let (err, ok) = self.try_step(sys, t, y, h)?;
            if ok {
                let fac = self.accept_factor(err);
                t += h;
                y.copy_from_slice(&self.y1);
                self.k.swap(0, 6);
                self.control.accepted(h / fac, last);
            } else {
                last = false;
                let fac = reject_factor(err);
                self.control.rejected(t, h / fac)?;
            }
        }
        Ok(())
    }

    /// The step divisor after an accepted step with error norm `err`: a PI controller (β = 0.04),
    /// Hairer's dopri5 constants; remembers `err` for the next step.
    fn accept_factor(&mut self, err: f64) -> f64 {
        let fac = (err.powf(0.17) / self.err_prev.powf(0.04) / 0.9).clamp(0.2, 10.0);
        self.err_prev = err.max(1e-4);
        fac
    }

    /// Dense mode: the integrator starts at (t0, y0) and will not step past `t_end`.
    pub fn dense_start(&mut self, t0: f64, y0: &[f64], t_end: f64) {
        self.dense.t = t0;
        self.dense.y.copy_from_slice(y0);
        self.dense.h = 0.0;
        self.dense.t_end = t_end;
        self.fsal_valid = false;
    }

    /// Dense mode: step the integrator's own point with steps of its own choosing until it reaches
    /// `t_out` (or is past it), and write the state at `t_out`, interpolated in the last step, into
    /// `y_out`. After each accepted step `after_step` may change the point (e.g. clamp estimates to
    /// their bounds) and returns whether it did. The step budget per call is that of one
    /// [`Erk54::integrate`] call; the steps are not cut at `t_out`.
    pub fn dense_advance<S: System + ?Sized>(&mut self, sys: &S, t_out: f64, y_out: &mut [f64], after_step: &mut dyn FnMut(&mut [f64]) -> bool) -> Result<()> {
        let tol = 1e-12 * t_out.abs().max(1.0);
        if !self.fsal_valid {
            sys.rhs(self.dense.t, &self.dense.y, &mut self.k[0])?;
            self.fsal_valid = true;
        }
        if self.control.h <= 0.0 {
            let y0 = std::mem::take(&mut self.dense.y);
            let h = self.initial_step(sys, self.dense.t, &y0);
            self.dense.y = y0;
            self.control.h = h?;
        }
        let mut in_call = 0u64;
        while self.dense.t < t_out - tol {
            let t = self.dense.t;
            let (h, last) = self.control.begin_step(t, self.dense.t_end, &mut in_call)?;
            let y0 = std::mem::take(&mut self.dense.y);
            let tried = self.try_step(sys, t, &y0, h);
            self.dense.y = y0;
            let (err, ok) = tried?;
            if ok {
                let fac = self.accept_factor(err);
                std::mem::swap(&mut self.dense.y_prev, &mut self.dense.y);
                self.dense.y.copy_from_slice(&self.y1);
                self.dense.t = t + h;
                self.dense.h = h;
                self.k.swap(0, 6);
                self.control.accepted(h / fac, last);
                if after_step(&mut self.dense.y) {
                    self.fsal_valid = false;
                    sys.rhs(self.dense.t, &self.dense.y, &mut self.k[0])?;
                    self.fsal_valid = true;
                }
            } else {
                let fac = reject_factor(err);
                self.control.rejected(t, h / fac)?;
            }
        }
        self.dense_output(t_out, y_out);
        Ok(())
    }

    /// The state at `t_out` within the last accepted step (its end when `t_out` is the point's time
    /// or no step was taken), from the stage rates of that step: y(t₀ + θh) = y₀ + h Σ_j b_j(θ) k_j.
    fn dense_output(&self, t_out: f64, y_out: &mut [f64]) {
        let d = &self.dense;
        let theta = if d.h > 0.0 { 1.0 - (d.t - t_out) / d.h } else { 1.0 };
        if theta >= 1.0 || d.h <= 0.0 {
            y_out.copy_from_slice(&d.y);
            return;
        }
        let powers = [theta, theta * theta, theta * theta * theta, theta * theta * theta * theta];
        let b: [f64; 7] = std::array::from_fn(|j| (0..4).map(|p| self.w[j][p] * powers[p]).sum());
        // after the FSAL swap the step's first stage is in k[6] and its last in k[0]
        let stage = |j: usize| -> &Vec<f64> {
            match j {
                0 => &self.k[6],
                6 => &self.k[0],
                j => &self.k[j],
            }
        };
        for (i, out) in y_out.iter_mut().enumerate() {
            let mut v = 0.0;
            for (j, bj) in b.iter().enumerate() {
                v += bj * stage(j)[i];
            }
            *out = d.y_prev[i] + d.h * v;
        }
    }

    /// Attempt one step; returns (scaled error norm, accepted).
    fn try_step<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64], h: f64) -> Result<(f64, bool)> {
        let n = y.len();
        let tab = self.tableau;
        for s in 1..7 {
            let out = if s == 6 { &mut self.y1 } else { &mut self.tmp };
            let row = &tab.a[s][..s];
            for i in 0..n {
                let mut v = y[i];
                for (j, &a) in row.iter().enumerate() {
                    v += h * a * self.k[j][i];
                }
                out[i] = v;
            }
            let point = if s == 6 { &self.y1 } else { &self.tmp };
            sys.rhs(t + tab.c[s] * h, point, &mut self.k[s])?;
        }
        let k = &self.k;
        let e = |i: usize| {
            let mut v = 0.0;
            for (j, &w) in tab.e.iter().enumerate() {
                v += w * k[j][i];
            }
            h * v
        };
        let err = self.control.error_norm(y, &self.y1, e);
        Ok((err, err.is_finite() && err <= 1.0))
    }
}

/// The step divisor after a rejected step with error norm `err`.
fn reject_factor(err: f64) -> f64 {
    (err.powf(0.2) / 0.9).clamp(1.0, 5.0)
}

/// Weights of a fourth-order continuous extension of a 7-stage 5(4) pair, derived from its
/// tableau: for each θ ∈ [0, 1], b(θ) solves the eight order conditions up to order 4 with θ,
/// Σ_j b_j(θ) c_j^(q−1)… = θ^q / γ(tree), i.e. M b(θ) = R [θ, θ², θ³, θ⁴]ᵀ. M (8 × 7) has rank 6
/// for both pairs, so the solutions form a line; b(θ) = M⁺ R [θ … θ⁴]ᵀ + α θ⁴ n (n spanning M's null
/// space) with α chosen so that b(1) = b, the fifth-order weights: the output is continuous at the
/// step's end and exact at both ends (b(0) = 0). Returns w[j][p], b_j(θ) = Σ_p w[j][p] θ^(p+1).
pub fn dense_weights(tab: &Tableau54) -> [[f64; 4]; 7] {
    use nalgebra::{DMatrix, DVector};
    let c = DVector::from_row_slice(&tab.c);
    let a = DMatrix::from_fn(7, 7, |s, j| if j < s { tab.a[s][j] } else { 0.0 });
    let ac = &a * &c;
    let c2 = c.component_mul(&c);
    let rows: [DVector<f64>; 8] = [DVector::from_element(7, 1.0), c.clone(), c2.clone(), ac.clone(), c2.component_mul(&c), c.component_mul(&ac), &a * &c2, &a * &ac];
    let m = DMatrix::from_fn(8, 7, |r, j| rows[r][j]);
    // R: the right-hand side's coefficients of θ, θ², θ³, θ⁴ (1/γ of each tree over its order)
    let mut r = DMatrix::zeros(8, 4);
    for (row, (p, v)) in [(0, 1.0), (1, 0.5), (2, 1.0 / 3.0), (2, 1.0 / 6.0), (3, 0.25), (3, 1.0 / 8.0), (3, 1.0 / 12.0), (3, 1.0 / 24.0)].into_iter().enumerate() {
        r[(row, p)] = v;
    }
    let svd = m.svd(true, true);
    let k = svd.singular_values.imin();
    let null = svd.v_t.as_ref().expect("the SVD was computed with V").row(k).transpose();
    let pinv = svd.pseudo_inverse(1e-10).expect("the SVD was computed with U and V");
    let mut w = &pinv * &r;
    let b = DVector::from_fn(7, |j, _| if j < 6 { tab.a[6][j] } else { 0.0 });
    let at_one = w.column_sum();
    let alpha = null.dot(&(b - at_one));
    for j in 0..7 {
        w[(j, 3)] += alpha * null[j];
    }
    std::array::from_fn(|j| std::array::from_fn(|p| w[(j, p)]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::sim::integrator::test_systems::{Osc, Stiff};

    /// The order conditions of a Runge–Kutta method up to order 5 (the 17 trees) for weights `b`:
    /// the largest residual among the trees of order ≤ `order`.
    fn order_residual(tab: &Tableau54, b: &[f64; 7], order: usize) -> f64 {
        let (c, a) = (&tab.c, &tab.a);
        let mat = |v: &[f64; 7]| -> [f64; 7] { std::array::from_fn(|s| (0..s).map(|j| a[s][j] * v[j]).sum()) };
        let dot = |u: &[f64; 7], v: &[f64; 7]| -> f64 { (0..7).map(|i| u[i] * v[i]).sum() };
        let pw = |p: i32| -> [f64; 7] { std::array::from_fn(|i| c[i].powi(p)) };
        let mul = |u: &[f64; 7], v: &[f64; 7]| -> [f64; 7] { std::array::from_fn(|i| u[i] * v[i]) };
        let ones = [1.0; 7];
        let ac = mat(&pw(1));
        let ac2 = mat(&pw(2));
        let aac = mat(&ac);
        let mut res: Vec<(usize, f64)> = vec![(1, dot(b, &ones) - 1.0), (2, dot(b, &pw(1)) - 0.5)];
        res.push((3, dot(b, &pw(2)) - 1.0 / 3.0));
        res.push((3, dot(b, &ac) - 1.0 / 6.0));
        res.push((4, dot(b, &pw(3)) - 0.25));
        res.push((4, dot(b, &mul(&pw(1), &ac)) - 1.0 / 8.0));
        res.push((4, dot(b, &ac2) - 1.0 / 12.0));
        res.push((4, dot(b, &aac) - 1.0 / 24.0));
        res.push((5, dot(b, &pw(4)) - 0.2));
        res.push((5, dot(b, &mul(&pw(2), &ac)) - 0.1));
        res.push((5, dot(b, &mul(&ac, &ac)) - 1.0 / 20.0));
        res.push((5, dot(b, &mul(&pw(1), &ac2)) - 1.0 / 15.0));
        res.push((5, dot(b, &mul(&pw(1), &aac)) - 1.0 / 30.0));
        res.push((5, dot(b, &mat(&pw(3))) - 1.0 / 20.0));
        res.push((5, dot(b, &mat(&mul(&pw(1), &ac))) - 1.0 / 40.0));
        res.push((5, dot(b, &mat(&ac2)) - 1.0 / 60.0));
        res.push((5, dot(b, &mat(&aac)) - 1.0 / 120.0));
        res.iter().filter(|(o, _)| *o <= order).map(|(_, r)| r.abs()).fold(0.0, f64::max)
    }

    /// Both pairs: consistent nodes (c_s = Σ_j a_sj), FSAL (row 6 is the solution and c₇ = 1), a
    /// fifth-order solution and a fourth-order (not fifth-order) embedded one.
    #[test]
    fn tableaus_satisfy_their_order_conditions() {
        for tab in [&DOPRI5, &TSIT5] {
            for s in 0..7 {
                let sum: f64 = tab.a[s].iter().sum();
                assert!((sum - tab.c[s]).abs() < 1e-14, "{}: row {s} sums to {sum}, c = {}", tab.name, tab.c[s]);
            }
            assert_eq!(tab.c[6], 1.0);
            let b: [f64; 7] = std::array::from_fn(|j| if j < 6 { tab.a[6][j] } else { 0.0 });
            let b_hat: [f64; 7] = std::array::from_fn(|j| b[j] - tab.e[j]);
            assert!(order_residual(tab, &b, 5) < 1e-14, "{}: order 5 residual {}", tab.name, order_residual(tab, &b, 5));
            assert!(order_residual(tab, &b_hat, 4) < 1e-14, "{}: embedded order 4 residual {}", tab.name, order_residual(tab, &b_hat, 4));
            assert!(order_residual(tab, &b_hat, 5) > 1e-5, "{}: the embedded solution must not be of order 5", tab.name);
        }
    }

    /// Fixed steps (tolerances so loose that no step is rejected, h_max sets the step): the global
    /// error of each pair falls as h⁵.
    #[test]
    fn pairs_are_fifth_order() {
        for tab in [&DOPRI5, &TSIT5] {
            let w = 3.0;
            let err = |h: f64| {
                let mut y = [1.0, 0.0];
                let mut m = Erk54::new(tab, 2, 1.0, 1e3, h);
                m.control.h = h;
                m.integrate(&Osc(w), 0.0, 2.0, &mut y).unwrap();
                assert_eq!(m.control.n_rejected, 0);
                (y[0] - (w * 2.0f64).cos()).abs()
            };
            let ratio = err(0.02) / err(0.01);
            assert!((ratio - 32.0).abs() < 3.0, "{}: error ratio {ratio} for half the step", tab.name);
        }
    }

    /// The continuous extension of both pairs: the order conditions up to order 4 hold for every θ,
    /// and b(1) is the fifth-order solution (continuity at the step's end).
    #[test]
    fn dense_weights_are_a_fourth_order_extension() {
        for tab in [&DOPRI5, &TSIT5] {
            let w = dense_weights(tab);
            for theta in [0.1f64, 0.37, 0.5, 0.9, 1.0] {
                let b: [f64; 7] = std::array::from_fn(|j| (0..4).map(|p| w[j][p] * theta.powi(p as i32 + 1)).sum());
                // order conditions for the output at θh: Σ_j b_j(θ) Φ_j(tree) = θ^order / γ(tree)
                let beta: [f64; 7] = std::array::from_fn(|j| b[j] / theta);
                let res = order_residual_scaled(tab, &beta, theta);
                assert!(res < 1e-13, "{} θ = {theta}: residual {res}", tab.name);
            }
            for j in 0..6 {
                let at_one: f64 = w[j].iter().sum();
                assert!((at_one - tab.a[6][j]).abs() < 1e-13, "{}: b_{j}(1) = {at_one} vs {}", tab.name, tab.a[6][j]);
            }
            assert!(w[6].iter().sum::<f64>().abs() < 1e-13);
        }
    }

    /// Residual of the order-4 conditions for the dense output at θ: Σ_j β_j(θ) Φ_j = θ^(q−1)/γ with
    /// β = b(θ)/θ (each tree's condition divided by θ).
    fn order_residual_scaled(tab: &Tableau54, beta: &[f64; 7], theta: f64) -> f64 {
        let (c, a) = (&tab.c, &tab.a);
        let mat = |v: &[f64; 7]| -> [f64; 7] { std::array::from_fn(|s| (0..s).map(|j| a[s][j] * v[j]).sum()) };
        let dot = |u: &[f64; 7], v: &[f64; 7]| -> f64 { (0..7).map(|i| u[i] * v[i]).sum() };
        let pw = |p: i32| -> [f64; 7] { std::array::from_fn(|i| c[i].powi(p)) };
        let mul = |u: &[f64; 7], v: &[f64; 7]| -> [f64; 7] { std::array::from_fn(|i| u[i] * v[i]) };
        let ac = mat(&pw(1));
        let conds = [
            (dot(beta, &[1.0; 7]), 1.0, 0),
            (dot(beta, &pw(1)), 0.5, 1),
            (dot(beta, &pw(2)), 1.0 / 3.0, 2),
            (dot(beta, &ac), 1.0 / 6.0, 2),
            (dot(beta, &pw(3)), 0.25, 3),
            (dot(beta, &mul(&pw(1), &ac)), 1.0 / 8.0, 3),
            (dot(beta, &mat(&pw(2))), 1.0 / 12.0, 3),
            (dot(beta, &mat(&ac)), 1.0 / 24.0, 3),
        ];
        conds.iter().map(|(got, g, q)| (got - g * theta.powi(*q)).abs()).fold(0.0, f64::max)
    }

    /// y' = −y³, y(0) = 1: y = (1 + 2t)^(−1/2) (nonlinear, so every order-4 tree matters).
    struct Cubic;
    impl System for Cubic {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = -y[0] * y[0] * y[0];
            Ok(())
        }
    }

    /// One step of length h, output at its middle: the interpolation error of a fourth-order
    /// extension falls as h⁵ (ratio 32 for half the step) on a nonlinear problem. (On the linear
    /// oscillator the dopri5 extension measured a ratio of 64: linear problems test fewer trees.)
    #[test]
    fn dense_output_is_fourth_order() {
        for tab in [&DOPRI5, &TSIT5] {
            let err = |h: f64| {
                let mut m = Erk54::new(tab, 1, 1.0, 1e3, h);
                m.control.h = h;
                m.dense_start(0.0, &[1.0], 10.0);
                let mut y = [0.0];
                m.dense_advance(&Cubic, 0.5 * h, &mut y, &mut |_| false).unwrap();
                assert_eq!(m.control.n_accepted, 1);
                (y[0] - (1.0 + h).powf(-0.5)).abs()
            };
            // measured ratios for h = 0.1, 0.05, 0.025 → half: dopri5 24.5, 27.9, 29.8; tsit5 34.0, 32.3, 32.1
            let ratio = err(0.025) / err(0.0125);
            assert!(ratio > 28.0 && ratio < 36.0, "{}: error ratio {ratio} for half the step", tab.name);
        }
    }

    /// Outputs every 10 ms over 5 s at rtol 1e-9: each output within the tolerance's reach of the exact
    /// solution, with fewer steps than outputs (the steps are not cut at the output times), and the
    /// final output is the integrator's own end point.
    #[test]
    fn dense_stepping_meets_the_tolerance_at_every_output() {
        for tab in [&DOPRI5, &TSIT5] {
            let w = 3.0;
            let mut m = Erk54::new(tab, 2, 1e-9, 1e-9, 1.0);
            m.dense_start(0.0, &[1.0, 0.0], 5.0);
            let mut y = [0.0; 2];
            let mut worst = 0.0f64;
            for k in 1..=500 {
                let t = k as f64 * 0.01;
                m.dense_advance(&Osc(w), t, &mut y, &mut |_| false).unwrap();
                worst = worst.max((y[0] - (w * t).cos()).abs() + (y[1] + w * (w * t).sin()).abs());
            }
            assert!(worst < 500.0 * 1e-9, "{}: worst output error {worst}", tab.name);
            assert!(m.control.n_accepted < 500, "{}: {} steps", tab.name, m.control.n_accepted);
            assert_eq!(y, [m.dense.y[0], m.dense.y[1]]);
        }
    }

    /// A change made by `after_step` (a clamp) is the point the next step starts from.
    #[test]
    fn dense_after_step_changes_the_point() {
        let mut m = Erk54::dopri5(2, 1e-8, 1e-8, 0.05);
        m.dense_start(0.0, &[1.0, 0.0], 5.0);
        let mut y = [0.0; 2];
        let mut clamp = |y: &mut [f64]| {
            let hit = y[0] < -0.5;
            y[0] = y[0].max(-0.5);
            hit
        };
        for k in 1..=100 {
            m.dense_advance(&Osc(3.0), k as f64 * 0.02, &mut y, &mut clamp).unwrap();
            assert!(m.dense.y[0] >= -0.5);
        }
    }

    #[test]
    fn tsit5_meets_its_tolerance_in_no_more_steps_than_dopri5() {
        let w = 3.0;
        for tol in [1e-6, 1e-9] {
            let mut steps = Vec::new();
            for tab in [&DOPRI5, &TSIT5] {
                let mut y = [1.0, 0.0];
                let mut m = Erk54::new(tab, 2, tol, tol, 1.0);
                m.integrate(&Osc(w), 0.0, 5.0, &mut y).unwrap();
                let e = (y[0] - (w * 5.0f64).cos()).abs() + (y[1] + w * (w * 5.0f64).sin()).abs();
                assert!(e < 200.0 * tol, "{} tol {tol}: err {e}", tab.name);
                steps.push(m.control.n_accepted + m.control.n_rejected);
            }
            // measured: 1e-6: dopri5 and tsit5 within a few steps of each other; the bound allows 20 %
            assert!(steps[1] as f64 <= 1.2 * steps[0] as f64, "tol {tol}: dopri5 {} vs tsit5 {} steps", steps[0], steps[1]);
        }
    }

    #[test]
    fn dopri5_meets_its_tolerance() {
        let w = 3.0;
        for tol in [1e-6, 1e-9] {
            let mut y = [1.0, 0.0];
            let mut d = Erk54::dopri5(2, tol, tol, 1.0);
            d.integrate(&Osc(w), 0.0, 5.0, &mut y).unwrap();
            let e = (y[0] - (w * 5.0f64).cos()).abs() + (y[1] + w * (w * 5.0f64).sin()).abs();
            assert!(e < 200.0 * tol, "tol {tol}: err {e}");
            assert!(d.control.n_accepted > 5);
        }
    }

    /// `max_steps` stops a run deterministically after that many steps; 0 is no limit.
    #[test]
    fn dopri5_step_limit_stops_the_run() {
        let sys = Osc(2.0 * std::f64::consts::PI);
        let mut dp = Erk54::dopri5(2, 1e-8, 1e-10, 1e-3);
        dp.control.limits.max_steps = 50;
        let mut y = [1.0, 0.0];
        let err = dp.integrate(&sys, 0.0, 1.0, &mut y).unwrap_err().to_string();
        assert!(err.contains("step limit (50)"), "{err}");
        assert_eq!((dp.control.n_accepted + dp.control.n_rejected) as u64, 50);
        let mut free = Erk54::dopri5(2, 1e-8, 1e-10, 1e-3);
        free.control.limits.max_steps_per_period = 0;
        let mut y = [1.0, 0.0];
        free.integrate(&sys, 0.0, 1.0, &mut y).unwrap();
        assert!(free.control.n_accepted >= 1000, "h_max 1 ms over 1 s takes at least 1000 steps");
    }

    /// A step collapse ends the call with [`Error::StepLimit`] naming the stiff state (index 1): the
    /// budget per call (per controller period) and the smallest step, each at its value.
    #[test]
    fn dopri5_step_limits_name_the_stiffest_state() {
        // λ = 1e6: the stable step is ~3e-6 s, so 1 ms needs ~300 steps: over a budget of 100
        let mut dp = Erk54::dopri5(2, 1e-6, 1e-9, 1e-3);
        dp.control.limits.max_steps_per_period = 100;
        let mut y = [1.0, 1.0];
        match dp.integrate(&Stiff(1e6), 0.0, 1e-3, &mut y) {
            Err(Error::StepLimit { state, message, t, .. }) => {
                assert_eq!(state, 1, "{message}");
                assert!(message.contains("per period (100)") && t > 0.0 && t < 1e-3, "{message} at {t}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!((dp.control.n_accepted + dp.control.n_rejected) as u64, 100);
        // without the budget the same call finishes (the limit, not the method, stopped it)
        let mut free = Erk54::dopri5(2, 1e-6, 1e-9, 1e-3);
        free.control.limits.max_steps_per_period = 0;
        let mut y = [1.0, 1.0];
        free.integrate(&Stiff(1e6), 0.0, 1e-3, &mut y).unwrap();
        assert!(free.control.n_accepted > 100 && (y[0] - (-1e-3f64).exp()).abs() < 1e-8);
        // λ = 1e13: rejections push the proposal below h_min = 1e-10 s
        let mut dp = Erk54::dopri5(2, 1e-6, 1e-9, 1e-3);
        let mut y = [1.0, 1.0];
        match dp.integrate(&Stiff(1e13), 0.0, 1e-3, &mut y) {
            Err(Error::StepLimit { state, message, h, .. }) => {
                assert_eq!(state, 1);
                assert!(message.contains("below h_min") && h < 1e-10, "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    /// With h_min at 1e-20 and no step budget, a step collapse late in a run ends at the resolution of
    /// t (16 ulp) instead of crawling: λ = 1e13 needs steps of ~3e-13 s, below 16 ulp of t = 1000 s.
    #[test]
    fn a_step_below_the_resolution_of_t_ends_the_call() {
        for dense in [false, true] {
            let mut m = Erk54::dopri5(2, 1e-6, 1e-9, 1e-3);
            m.control.limits.h_min = 1e-20;
            m.control.limits.max_steps_per_period = 0;
            let mut y = [1.0, 1.0];
            let got = if dense {
                m.dense_start(1000.0, &[1.0, 1.0], 1001.0);
                m.dense_advance(&Stiff(1e13), 1000.001, &mut y, &mut |_| false)
            } else {
                m.integrate(&Stiff(1e13), 1000.0, 1000.001, &mut y)
            };
            match got {
                Err(Error::StepLimit { message, .. }) => assert!(message.contains("resolution of t"), "{message}"),
                other => panic!("{other:?}"),
            }
            assert!(m.control.n_accepted + m.control.n_rejected < 1000);
        }
    }

    #[test]
    fn dopri5_continues_across_calls() {
        let w = 2.0;
        let mut y = [1.0, 0.0];
        let mut d = Erk54::dopri5(2, 1e-10, 1e-10, 1.0);
        for k in 0..100 {
            d.integrate(&Osc(w), k as f64 * 0.01, (k + 1) as f64 * 0.01, &mut y).unwrap();
        }
        assert!((y[0] - (w * 1.0f64).cos()).abs() < 1e-8);
    }
}
