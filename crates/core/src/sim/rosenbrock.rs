//! Rodas4: a linearly implicit (Rosenbrock) method of order 4 with an embedded order-3 error
//! estimate, L-stable and stiffly accurate (Hairer & Wanner, *Solving ODEs II*, §IV.7, the
//! coefficients of their code `rodas`), for closed loops whose explicit step collapses (a stiff
//! feedback gain, a stiff hydraulic mode).
//!
//! A step solves six linear systems with the one matrix E = I/(hγ) − J, J = ∂f/∂y the exact
//! Jacobian at the start of the step ([`System::jacobian`], forward-mode dual numbers), in the
//! transformed form of the method (no matrix–vector product with J):
//!
//! E U_i = f(t + c_i h, y + Σ_j a_ij U_j) + Σ_j (g_ij / h) U_j + h d_i ∂f/∂t,
//! y₁ = y + Σ_j a_6j U_j + U_6, error estimate U_6.
//!
//! ∂f/∂t (the reference of a continuous closed loop) is a forward difference in t, skipped for an
//! autonomous system. The step size follows the standard controller with Gustafsson's predictive
//! correction; the step budgets and `h_min` of [`StepControl`] apply as for dopri5. E and J are
//! allocated at construction, the LU factorization is in place: a step allocates nothing.

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::sim::integrator::{DualScratch, System};
use crate::sim::step_control::StepControl;

/// γ, the diagonal of the method.
pub const GAMMA: f64 = 0.25;
/// Stage nodes c_i (the time of stage i is t + c_i h).
pub const NODES: [f64; 6] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];
/// Weights d_i of ∂f/∂t in stage i (d_i = Σ_j γ_ij of the untransformed method).
pub const D: [f64; 6] = [0.25, -0.1043, 0.1035, -0.03620000000000023, 0.0, 0.0];
/// Stage-point weights a_ij (j < i) of the transformed method; row 6 (a_5j, 1) is both the last
/// stage's point and, with U_6 added, the solution (stiff accuracy).
pub const A: [[f64; 5]; 6] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0],
    [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0],
];
/// Couplings g_ij (j < i) of the transformed method (the matrix diag(1/γ) − Γ⁻¹).
pub const G: [[f64; 5]; 6] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
    [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616, 0.0],
    [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054],
];

const SAFETY: f64 = 0.9;
/// Largest shrink (h_new ≥ h / 5) and growth (h_new ≤ 6 h) of one step-size update.
const FAC_SHRINK: f64 = 5.0;
const FAC_GROW: f64 = 6.0;
/// First step when none is carried (s): the start of a stiff transient is resolved from there.
const H_START: f64 = 1e-6;

/// Rodas4 with step control and step limits.
#[derive(Debug, Clone)]
pub struct Rodas4 {
    /// Tolerances, largest step, step limits (hitting one is [`Error::StepLimit`]), the step
    /// carried between calls (0: start from 1 µs) and the step counters (a singular E counts as a
    /// rejected step).
    pub control: StepControl,
    /// Jacobians evaluated so far (one per accepted point).
    pub n_jacobians: usize,
    jac: DMatrix<f64>,
    lu: DMatrix<f64>,
    piv: Vec<usize>,
    u: [Vec<f64>; 6],
    f0: Vec<f64>,
    dfdt: Vec<f64>,
    fs: Vec<f64>,
    ys: Vec<f64>,
    y1: Vec<f64>,
    dual: DualScratch,
    /// Step and error of the last accepted step (Gustafsson's predictive controller), if any.
    last_accepted: Option<(f64, f64)>,
}

impl Rodas4 {
    /// Buffers (the Jacobian, E and the stages) for systems of dimension `n`.
    pub fn new(n: usize, rtol: f64, atol: f64, h_max: f64) -> Self {
        let v = || vec![0.0; n];
        Rodas4 {
            control: StepControl::new(rtol, atol, h_max),
            n_jacobians: 0,
            jac: DMatrix::zeros(n, n),
            lu: DMatrix::zeros(n, n),
            piv: vec![0; n],
            u: std::array::from_fn(|_| v()),
            f0: v(),
            dfdt: v(),
            fs: v(),
            ys: v(),
            y1: v(),
            dual: DualScratch::new(n),
            last_accepted: None,
        }
    }

    /// f, ∂f/∂t and J at the start (t, y) of a step.
    fn prepare<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64]) -> Result<()> {
        sys.rhs(t, y, &mut self.f0)?;
        if sys.autonomous() {
            self.dfdt.fill(0.0);
        } else {
            // the forward difference of the reference code: δ = √(u_round max(1e-5, |t|))
            let delta = (f64::EPSILON * t.abs().max(1e-5)).sqrt();
            sys.rhs(t + delta, y, &mut self.dfdt)?;
            for (d, f) in self.dfdt.iter_mut().zip(&self.f0) {
                *d = (*d - f) / delta;
            }
        }
        sys.jacobian(t, y, &mut self.jac, &mut self.dual)?;
        self.n_jacobians += 1;
        if let Some(idx) = self.jac.iter().position(|v| !v.is_finite()) {
            let n = y.len();
            return Err(Error::Simulation { t, message: format!("the Jacobian ∂f/∂y is not finite (row {}, column {})", idx % n, idx / n) });
        }
        Ok(())
    }

    /// Integrate from t0 to t1 in place, adapting the step; [`Error::StepLimit`] when a limit of
    /// [`StepControl::limits`] is hit.
    pub fn integrate<S: System + ?Sized>(&mut self, sys: &S, t0: f64, t1: f64, y: &mut [f64]) -> Result<()> {
        let mut t = t0;
        if self.control.h <= 0.0 {
            self.control.h = H_START.min(self.control.h_max).min(t1 - t0);
        }
        let (mut last, mut fresh, mut rejected_before) = (false, true, false);
        let mut in_call = 0u64;
        while !last {
            let h;
            (h, last) = self.control.begin_step(t, t1, &mut in_call)?;
            if fresh {
                self.prepare(sys, t, y)?;
                fresh = false;
            }
            match self.try_step(sys, t, y, h)? {
                Some(err) if err <= 1.0 => {
                    let mut fac = (err.powf(0.25) / SAFETY).clamp(1.0 / FAC_GROW, FAC_SHRINK);
                    if let Some((h_acc, err_acc)) = self.last_accepted {
                        let predictive = (h_acc / h) * (err * err / err_acc).powf(0.25) / SAFETY;
                        fac = fac.max(predictive.clamp(1.0 / FAC_GROW, FAC_SHRINK));
                    }
                    let h_new = if rejected_before { (h / fac).min(h) } else { h / fac };
                    self.last_accepted = Some((h, err.max(1e-2)));
                    t += h;
                    y.copy_from_slice(&self.y1);
                    (fresh, rejected_before) = (true, false);
                    self.control.accepted(h_new, last);
                }
                outcome => {
                    last = false;
                    rejected_before = true;
                    let h_new = match outcome {
                        // a rejected first step: the starting guess was far off
                        Some(_) if self.control.n_accepted == 0 => h / 10.0,
                        Some(err) => h / (err.powf(0.25) / SAFETY).clamp(1.0, FAC_SHRINK),
                        // a non-finite error estimate or a singular E
                        None => h / FAC_SHRINK,
                    };
                    self.control.rejected(t, h_new)?;
                }
            }
        }
        Ok(())
    }

    /// One step of size `h` from (t, y) with f, ∂f/∂t and J of [`Rodas4::prepare`]; the solution
    /// in `y1` and its scaled error norm, `None` when E is singular or the estimate not finite.
    fn try_step<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64], h: f64) -> Result<Option<f64>> {
        let n = y.len();
        let fac = 1.0 / (h * GAMMA);
        for (e, j) in self.lu.iter_mut().zip(self.jac.iter()) {
            *e = -j;
        }
        for i in 0..n {
            self.lu[(i, i)] += fac;
        }
        if !lu_factor(&mut self.lu, &mut self.piv) {
            return Ok(None);
        }
        for s in 0..6 {
            let (done, rest) = self.u.split_at_mut(s);
            let us = &mut rest[0];
            if s == 0 {
                us.copy_from_slice(&self.f0);
            } else {
                for i in 0..n {
                    self.ys[i] = y[i] + (0..s).map(|j| A[s][j] * done[j][i]).sum::<f64>();
                }
                sys.rhs(t + NODES[s] * h, &self.ys, &mut self.fs)?;
                us.copy_from_slice(&self.fs);
            }
            for i in 0..n {
                us[i] += (0..s).map(|j| G[s][j] / h * done[j][i]).sum::<f64>() + h * D[s] * self.dfdt[i];
            }
            lu_solve(&self.lu, &self.piv, us);
        }
        let u6 = &self.u[5];
        for i in 0..n {
            self.y1[i] = self.ys[i] + u6[i];
        }
        let err = self.control.error_norm(y, &self.y1, |i| u6[i]);
        Ok(err.is_finite().then_some(err))
    }
}

/// LU factorization with partial pivoting of `a` in place (unit lower L below the diagonal, U on
/// and above it; row k was swapped with row `piv[k]`); false when a pivot is zero or not finite.
fn lu_factor(a: &mut DMatrix<f64>, piv: &mut [usize]) -> bool {
    let n = a.nrows();
    for k in 0..n {
        let (mut p, mut best) = (k, a[(k, k)].abs());
        for i in k + 1..n {
            if a[(i, k)].abs() > best {
                (p, best) = (i, a[(i, k)].abs());
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        piv[k] = p;
        if p != k {
            a.swap_rows(k, p);
        }
        let d = a[(k, k)];
        for i in k + 1..n {
            a[(i, k)] /= d;
        }
        for j in k + 1..n {
            let akj = a[(k, j)];
            if akj != 0.0 {
                for i in k + 1..n {
                    a[(i, j)] -= a[(i, k)] * akj;
                }
            }
        }
    }
    true
}

/// Solve A x = b in place with the factors of [`lu_factor`].
fn lu_solve(lu: &DMatrix<f64>, piv: &[usize], b: &mut [f64]) {
    let n = b.len();
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for j in 0..n {
        let bj = b[j];
        if bj != 0.0 {
            for i in j + 1..n {
                b[i] -= lu[(i, j)] * bj;
            }
        }
    }
    for j in (0..n).rev() {
        b[j] /= lu[(j, j)];
        let bj = b[j];
        for i in 0..j {
            b[i] -= lu[(i, j)] * bj;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Dopri5;

    /// The untransformed method (α, Γ, b, b̂) from the transformed coefficients: Γ⁻¹ = diag(1/γ) − G,
    /// α = A Γ, b = mᵀ Γ with m = (a_6j, 1, 1) and m̂ = (a_6j, 1, 0).
    fn untransformed() -> (DMatrix<f64>, DMatrix<f64>, [f64; 6], [f64; 6]) {
        let s = 6;
        let ginv = DMatrix::from_fn(s, s, |i, j| if i == j { 1.0 / GAMMA } else if j < i { -G[i][j] } else { 0.0 });
        let gamma = ginv.try_inverse().unwrap();
        let a = DMatrix::from_fn(s, s, |i, j| if j < i { A[i][j] } else { 0.0 });
        let alpha = &a * &gamma;
        let mut m = [0.0; 6];
        m[..5].copy_from_slice(&A[5]);
        m[5] = 1.0;
        let mut m_hat = m;
        m_hat[5] = 0.0;
        let weights = |m: [f64; 6]| std::array::from_fn(|j| (0..s).map(|i| m[i] * gamma[(i, j)]).sum::<f64>());
        let (b, b_hat) = (weights(m), weights(m_hat));
        (alpha, gamma, b, b_hat)
    }

    /// The order conditions of a Rosenbrock method (Hairer & Wanner IV, Table 7.1) up to `order`,
    /// as (value, required) pairs; β = α + Γ below the diagonal.
    fn order_conditions(alpha: &DMatrix<f64>, gamma: &DMatrix<f64>, b: &[f64; 6], order: usize) -> Vec<(f64, f64, &'static str)> {
        let s = 6;
        let g = GAMMA;
        let beta = DMatrix::from_fn(s, s, |i, j| if j < i { alpha[(i, j)] + gamma[(i, j)] } else { 0.0 });
        let one = nalgebra::DVector::from_element(s, 1.0);
        let a = alpha * &one;
        let bp = &beta * &one;
        let a2 = a.component_mul(&a);
        let dot = |v: &nalgebra::DVector<f64>| (0..s).map(|i| b[i] * v[i]).sum::<f64>();
        let mut c = vec![(b.iter().sum(), 1.0, "Σb = 1"), (dot(&bp), 0.5 - g, "Σbβ' = 1/2 − γ")];
        if order >= 3 {
            c.push((dot(&a2), 1.0 / 3.0, "Σbα² = 1/3"));
            c.push((dot(&(&beta * &bp)), 1.0 / 6.0 - g + g * g, "Σbββ' = 1/6 − γ + γ²"));
        }
        if order >= 4 {
            c.push((dot(&a2.component_mul(&a)), 0.25, "Σbα³ = 1/4"));
            c.push((dot(&a.component_mul(&(alpha * &bp))), 0.125 - g / 3.0, "Σbα αβ' = 1/8 − γ/3"));
            c.push((dot(&(&beta * &a2)), 1.0 / 12.0 - g / 3.0, "Σbβα² = 1/12 − γ/3"));
            c.push((dot(&(&beta * (&beta * &bp))), 1.0 / 24.0 - g / 2.0 + 1.5 * g * g - g * g * g, "Σbβββ' = 1/24 − γ/2 + 3γ²/2 − γ³"));
        }
        c
    }

    /// The transcribed coefficients satisfy the order conditions: order 4 for the solution, 3 for
    /// the embedded one; the nodes are the row sums of α and the d_i those of Γ.
    #[test]
    fn coefficients_satisfy_the_order_conditions() {
        let (alpha, gamma, b, b_hat) = untransformed();
        for (b, order) in [(&b, 4), (&b_hat, 3)] {
            for (value, required, what) in order_conditions(&alpha, &gamma, b, order) {
                assert!((value - required).abs() < 1e-12, "order {order}: {what}: {value} vs {required}");
            }
        }
        // the embedded method is not of order 4 (else the estimate would vanish)
        let gap = order_conditions(&alpha, &gamma, &b_hat, 4).iter().map(|(v, r, _)| (v - r).abs()).fold(0.0, f64::max);
        assert!(gap > 1e-3, "{gap}");
        for i in 0..6 {
            let (c, d) = ((0..6).map(|j| alpha[(i, j)]).sum::<f64>(), (0..6).map(|j| gamma[(i, j)]).sum::<f64>());
            assert!((c - NODES[i]).abs() < 1e-12, "c_{}: {c} vs {}", i + 1, NODES[i]);
            assert!((d - D[i]).abs() < 1e-12, "d_{}: {d} vs {}", i + 1, D[i]);
        }
        // stiffly accurate: b is the last row of β (with γ on the diagonal)
        for j in 0..6 {
            let last = if j < 5 { alpha[(5, j)] + gamma[(5, j)] } else { GAMMA };
            assert!((b[j] - last).abs() < 1e-12, "b_{} = {} vs β_6{} = {last}", j + 1, b[j], j + 1);
        }
    }

    #[test]
    fn lu_solves_a_pivoting_system() {
        // a zero leading entry needs a row swap
        let a0 = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 4.0, -1.0, 3.0]);
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3).map(|i| (0..3).map(|j| a0[(i, j)] * x[j]).sum()).collect();
        let (mut lu, mut piv) = (a0.clone(), vec![0; 3]);
        assert!(lu_factor(&mut lu, &mut piv));
        lu_solve(&lu, &piv, &mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
        let mut singular = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(!lu_factor(&mut singular, &mut [0; 2]));
    }

    /// y' = M y + sin(ω t) e₁ with the exact Jacobian M: linear, non-autonomous (∂f/∂t is used).
    struct Forced;
    const M: [[f64; 2]; 2] = [[-1.0, 2.0], [-3.0, -0.5]];
    impl System for Forced {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = M[0][0] * y[0] + M[0][1] * y[1] + (3.0 * t).sin();
            dy[1] = M[1][0] * y[0] + M[1][1] * y[1];
            Ok(())
        }
        fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>, _s: &mut DualScratch) -> Result<()> {
            for i in 0..2 {
                for j in 0..2 {
                    jac[(i, j)] = M[i][j];
                }
            }
            Ok(())
        }
    }

    /// Fixed steps (h_max = h, loose tolerances never reject): the global error falls as h⁴
    /// (measured: 1.9e-7, 1.1e-8, 7.0e-10 at h = 0.05, 0.025, 0.0125; observed orders 4.04, 4.03).
    #[test]
    fn converges_with_order_four_on_a_linear_problem() {
        let reference = {
            let mut y = [1.0, 0.0];
            let mut d = Dopri5::dopri5(2, 1e-13, 1e-15, 1e-3);
            d.control.limits.max_steps_per_period = 0;
            d.integrate(&Forced, 0.0, 2.0, &mut y).unwrap();
            y
        };
        let err = |n: usize| {
            let h = 2.0 / n as f64;
            let mut r = Rodas4::new(2, 1e3, 1e3, h);
            r.control.h = h;
            let mut y = [1.0, 0.0];
            r.integrate(&Forced, 0.0, 2.0, &mut y).unwrap();
            assert_eq!(r.control.steps(), (n, 0));
            ((y[0] - reference[0]).powi(2) + (y[1] - reference[1]).powi(2)).sqrt()
        };
        let (e1, e2, e3) = (err(40), err(80), err(160));
        for (ratio, what) in [(e1 / e2, "h 0.05 → 0.025"), (e2 / e3, "h 0.025 → 0.0125")] {
            let order = ratio.log2();
            assert!((order - 4.0).abs() < 0.3, "{what}: observed order {order:.3} (errors {e1:.3e} {e2:.3e} {e3:.3e})");
        }
    }

    /// Van der Pol in the stiff scaling y₁' = y₂, ε y₂' = (1 − y₁²) y₂ − y₁ (ε = 1e-5), with its
    /// exact Jacobian.
    struct VanDerPol(f64);
    impl System for VanDerPol {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = y[1];
            dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.0;
            Ok(())
        }
        fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DMatrix<f64>, _s: &mut DualScratch) -> Result<()> {
            jac[(0, 0)] = 0.0;
            jac[(0, 1)] = 1.0;
            jac[(1, 0)] = (-2.0 * y[0] * y[1] - 1.0) / self.0;
            jac[(1, 1)] = (1.0 - y[0] * y[0]) / self.0;
            Ok(())
        }
        fn autonomous(&self) -> bool {
            true
        }
    }

    /// On the slow branch of the stiff Van der Pol oscillator (t ≤ 0.5, before the first jump)
    /// dopri5 needs tens of thousands of steps (its stability region bounds h |λ|, λ ≈ −3e5),
    /// Rodas4 a few dozen, and both agree to their tolerance.
    #[test]
    fn stiff_van_der_pol_takes_few_steps() {
        let sys = VanDerPol(1e-5);
        let y0 = [2.0, -2.0 / 3.0];
        let (t1, tol) = (0.5, 1e-6);
        let mut yr = y0;
        let mut r = Rodas4::new(2, tol, tol, 1.0);
        r.integrate(&sys, 0.0, t1, &mut yr).unwrap();
        let mut yd = y0;
        let mut d = Dopri5::dopri5(2, tol, tol, 1.0);
        d.control.limits.max_steps_per_period = 0;
        d.integrate(&sys, 0.0, t1, &mut yd).unwrap();
        let total = |c: &StepControl| c.n_accepted + c.n_rejected;
        let (nr, nd) = (total(&r.control), total(&d.control));
        // measured: 22 steps against 34 774
        assert!(nr < 100, "rodas4 took {nr} steps");
        assert!(nd > 50 * nr, "dopri5 {nd} steps vs rodas4 {nr}");
        assert_eq!(r.n_jacobians, r.control.n_accepted, "one Jacobian per accepted point (the end point needs none)");
        assert!((yr[0] - yd[0]).abs() < 1e-4 && (yr[1] - yd[1]).abs() < 1e-3, "rodas4 {yr:?} vs dopri5 {yd:?}");
    }

    /// The step budgets and h_min stop Rodas4 as they stop dopri5.
    #[test]
    fn step_limits_apply() {
        let sys = VanDerPol(1e-5);
        let mut r = Rodas4::new(2, 1e-8, 1e-8, 1.0);
        r.control.limits.max_steps = 20;
        let mut y = [2.0, -0.666];
        let err = r.integrate(&sys, 0.0, 1.0, &mut y).unwrap_err().to_string();
        assert!(err.contains("step limit (20)"), "{err}");
        assert_eq!(r.control.n_accepted + r.control.n_rejected, 20);
        // a first step of 0.6 is rejected and cut to 0.06, below h_min = 0.5
        let mut r = Rodas4::new(2, 1e-8, 1e-8, 1.0);
        r.control.limits.h_min = 0.5;
        r.control.h = 0.6;
        let err = r.integrate(&sys, 0.0, 1.0, &mut [2.0, -0.666]).unwrap_err().to_string();
        assert!(err.contains("below h_min"), "{err}");
    }
}
