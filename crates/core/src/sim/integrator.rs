//! Integrators: fixed-step classical RK4 and adaptive Dormand–Prince 5(4)
//! with a PI step-size controller (the linearly implicit Rodas4 for stiff
//! loops is in `sim::rosenbrock`). Each keeps its stage buffers from
//! construction on, so a step allocates nothing. The adaptive methods share
//! their step-size state and guards ([`StepControl`]).

use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::error::{Error, Result};
use crate::sim::step_control::StepControl;

/// An ODE right-hand side ẏ = f(t, y).
pub trait System {
    /// Dimension of y.
    fn dim(&self) -> usize;
    /// Evaluate f(t, y) into `dy`.
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()>;
    /// The exact Jacobian ∂f/∂y at (t, y) into `jac` (dim × dim), with the dual-number buffers
    /// `scratch` (for the linearly implicit integrators). The default is a system without one: an
    /// [`Error::Config`] naming `simulation.integrator`.
    fn jacobian(&self, _t: f64, _y: &[f64], _jac: &mut DMatrix<f64>, _scratch: &mut DualScratch) -> Result<()> {
        Err(Error::config("simulation.integrator", "this system has no exact Jacobian, which the rodas4 integrator needs: use dopri5 or rk4"))
    }
    /// Whether f does not depend on t explicitly (then ∂f/∂t = 0 is not evaluated); default false.
    fn autonomous(&self) -> bool {
        false
    }
}

/// Buffers of a forward-mode (dual-number) Jacobian: the dual point and its rate, allocated once by
/// the integrator that asks for Jacobians (a Jacobian then allocates nothing).
#[derive(Debug, Clone)]
pub struct DualScratch {
    /// The point y + ε e_k.
    pub y: Vec<Dual64>,
    /// f at that point.
    pub dy: Vec<Dual64>,
}

impl DualScratch {
    /// Buffers for systems of dimension `n`.
    pub fn new(n: usize) -> Self {
        DualScratch { y: vec![Dual64::from(0.0); n], dy: vec![Dual64::from(0.0); n] }
    }
}

/// Classical fourth-order Runge–Kutta with a fixed step.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl Rk4 {
    /// Buffers for systems of dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk4 { k: std::array::from_fn(|_| vec![0.0; n]), tmp: vec![0.0; n] }
    }

    /// One step of size `h` from (t, y), in place.
    pub fn step<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &mut [f64], h: f64) -> Result<()> {
        let n = y.len();
        let [k1, k2, k3, k4] = &mut self.k;
        let tmp = &mut self.tmp;
        sys.rhs(t, y, k1)?;
        for i in 0..n {
            tmp[i] = y[i] + 0.5 * h * k1[i];
        }
        sys.rhs(t + 0.5 * h, tmp, k2)?;
        for i in 0..n {
            tmp[i] = y[i] + 0.5 * h * k2[i];
        }
        sys.rhs(t + 0.5 * h, tmp, k3)?;
        for i in 0..n {
            tmp[i] = y[i] + h * k3[i];
        }
        sys.rhs(t + h, tmp, k4)?;
        for i in 0..n {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }

    /// Integrate from t0 to t1 with at most step `h_max` (equal steps).
    pub fn integrate<S: System + ?Sized>(&mut self, sys: &S, t0: f64, t1: f64, y: &mut [f64], h_max: f64) -> Result<()> {
        // the relative slack keeps t1 − t0 = h_max (up to rounding) at one step
        let n = ((t1 - t0) / h_max * (1.0 - 1e-9)).ceil().max(1.0) as usize;
        let h = (t1 - t0) / n as f64;
        for i in 0..n {
            self.step(sys, t0 + i as f64 * h, y, h)?;
        }
        Ok(())
    }
}

/// Dormand–Prince 5(4) with local extrapolation, FSAL and PI step control.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    /// Tolerances, largest step, step limits (hitting one is [`Error::StepLimit`]), the step
    /// carried between calls and the step counters.
    pub control: StepControl,
    k: [Vec<f64>; 7],
    y1: Vec<f64>,
    tmp: Vec<f64>,
    err_prev: f64,
    fsal_valid: bool,
}

// Butcher tableau of Dormand & Prince (1980).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// error coefficients: b5 − b4
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

impl Dopri5 {
    /// Buffers for systems of dimension `n`.
    pub fn new(n: usize, rtol: f64, atol: f64, h_max: f64) -> Self {
        Dopri5 {
            control: StepControl::new(rtol, atol, h_max),
            k: std::array::from_fn(|_| vec![0.0; n]),
            y1: vec![0.0; n],
            tmp: vec![0.0; n],
            err_prev: 1e-4,
            fsal_valid: false,
        }
    }

    /// Forget the stored first stage (call when the right-hand side changed, e.g. a new ZOH input).
    pub fn invalidate(&mut self) {
        self.fsal_valid = false;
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

    /// Integrate from t0 to t1 in place, adapting the step; [`Error::StepLimit`] when a limit of
    /// [`StepControl::limits`] is hit.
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
                // PI controller (β = 0.04), Hairer's dopri5 constants
                let fac = (err.powf(0.17) / self.err_prev.powf(0.04) / 0.9).clamp(0.2, 10.0);
                self.err_prev = err.max(1e-4);
                t += h;
                y.copy_from_slice(&self.y1);
                self.k.swap(0, 6);
                self.control.accepted(h / fac, last);
            } else {
                last = false;
                let fac = (err.powf(0.2) / 0.9).clamp(1.0, 5.0);
                self.control.rejected(t, h / fac)?;
            }
        }
        Ok(())
    }

    /// Attempt one step; returns (scaled error norm, accepted).
    fn try_step<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &[f64], h: f64) -> Result<(f64, bool)> {
        let n = y.len();
        let stage = |k: &[Vec<f64>; 7], tmp: &mut [f64], coefs: &[(usize, f64)]| {
            for i in 0..n {
                let mut s = y[i];
                for &(j, a) in coefs {
                    s += h * a * k[j][i];
                }
                tmp[i] = s;
            }
        };
        stage(&self.k, &mut self.tmp, &[(0, A21)]);
        sys.rhs(t + C2 * h, &self.tmp, &mut self.k[1])?;
        stage(&self.k, &mut self.tmp, &[(0, A31), (1, A32)]);
        sys.rhs(t + C3 * h, &self.tmp, &mut self.k[2])?;
        stage(&self.k, &mut self.tmp, &[(0, A41), (1, A42), (2, A43)]);
        sys.rhs(t + C4 * h, &self.tmp, &mut self.k[3])?;
        stage(&self.k, &mut self.tmp, &[(0, A51), (1, A52), (2, A53), (3, A54)]);
        sys.rhs(t + C5 * h, &self.tmp, &mut self.k[4])?;
        stage(&self.k, &mut self.tmp, &[(0, A61), (1, A62), (2, A63), (3, A64), (4, A65)]);
        sys.rhs(t + h, &self.tmp, &mut self.k[5])?;
        stage(&self.k, &mut self.y1, &[(0, A71), (2, A73), (3, A74), (4, A75), (5, A76)]);
        sys.rhs(t + h, &self.y1, &mut self.k[6])?;
        let k = &self.k;
        let e = |i: usize| h * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i] + E6 * k[5][i] + E7 * k[6][i]);
        let err = self.control.error_norm(y, &self.y1, e);
        Ok((err, err.is_finite() && err <= 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Count(std::cell::Cell<usize>);
    impl System for Count {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, _y: &[f64], dy: &mut [f64]) -> Result<()> {
            self.0.set(self.0.get() + 1);
            dy[0] = 1.0;
            Ok(())
        }
    }

    /// A period equal to the step up to rounding (t1 = t0 + T with t0 = k T) is one step.
    #[test]
    fn rk4_takes_one_step_per_period_of_one_step() {
        let sys = Count(std::cell::Cell::new(0));
        let mut rk = Rk4::new(1);
        let mut y = [0.0];
        let period = 1e-3;
        for k in 0..1000 {
            let t = k as f64 * period;
            rk.integrate(&sys, t, t + period, &mut y, period).unwrap();
        }
        assert_eq!(sys.0.get(), 4 * 1000);
        assert!((y[0] - 1.0).abs() < 1e-12);
    }

    /// Harmonic oscillator ẍ = −ω² x.
    struct Osc(f64);
    impl System for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = y[1];
            dy[1] = -self.0 * self.0 * y[0];
            Ok(())
        }
    }

    #[test]
    fn rk4_is_fourth_order() {
        let w = 3.0;
        let err = |h: f64| {
            let mut y = [1.0, 0.0];
            Rk4::new(2).integrate(&Osc(w), 0.0, 2.0, &mut y, h).unwrap();
            (y[0] - (w * 2.0f64).cos()).abs()
        };
        let ratio = err(0.004) / err(0.002);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    #[test]
    fn dopri5_meets_its_tolerance() {
        let w = 3.0;
        for tol in [1e-6, 1e-9] {
            let mut y = [1.0, 0.0];
            let mut d = Dopri5::new(2, tol, tol, 1.0);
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
        let mut dp = Dopri5::new(2, 1e-8, 1e-10, 1e-3);
        dp.control.limits.max_steps = 50;
        let mut y = [1.0, 0.0];
        let err = dp.integrate(&sys, 0.0, 1.0, &mut y).unwrap_err().to_string();
        assert!(err.contains("step limit (50)"), "{err}");
        assert_eq!((dp.control.n_accepted + dp.control.n_rejected) as u64, 50);
        let mut free = Dopri5::new(2, 1e-8, 1e-10, 1e-3);
        free.control.limits.max_steps_per_period = 0;
        let mut y = [1.0, 0.0];
        free.integrate(&sys, 0.0, 1.0, &mut y).unwrap();
        assert!(free.control.n_accepted >= 1000, "h_max 1 ms over 1 s takes at least 1000 steps");
    }

    /// y0' = -y0 (mild), y1' = -λ y1 (stiff): the stiff component limits the explicit method.
    struct Stiff(f64);
    impl System for Stiff {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            dy[0] = -y[0];
            dy[1] = -self.0 * y[1];
            Ok(())
        }
    }

    /// A step collapse ends the call with [`Error::StepLimit`] naming the stiff state (index 1): the
    /// budget per call (per controller period) and the smallest step, each at its value.
    #[test]
    fn dopri5_step_limits_name_the_stiffest_state() {
        // λ = 1e6: the stable step is ~3e-6 s, so 1 ms needs ~300 steps: over a budget of 100
        let mut dp = Dopri5::new(2, 1e-6, 1e-9, 1e-3);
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
        let mut free = Dopri5::new(2, 1e-6, 1e-9, 1e-3);
        free.control.limits.max_steps_per_period = 0;
        let mut y = [1.0, 1.0];
        free.integrate(&Stiff(1e6), 0.0, 1e-3, &mut y).unwrap();
        assert!(free.control.n_accepted > 100 && (y[0] - (-1e-3f64).exp()).abs() < 1e-8);
        // λ = 1e13: rejections push the proposal below h_min = 1e-10 s
        let mut dp = Dopri5::new(2, 1e-6, 1e-9, 1e-3);
        let mut y = [1.0, 1.0];
        match dp.integrate(&Stiff(1e13), 0.0, 1e-3, &mut y) {
            Err(Error::StepLimit { state, message, h, .. }) => {
                assert_eq!(state, 1);
                assert!(message.contains("below h_min") && h < 1e-10, "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn dopri5_continues_across_calls() {
        let w = 2.0;
        let mut y = [1.0, 0.0];
        let mut d = Dopri5::new(2, 1e-10, 1e-10, 1.0);
        for k in 0..100 {
            d.integrate(&Osc(w), k as f64 * 0.01, (k + 1) as f64 * 0.01, &mut y).unwrap();
        }
        assert!((y[0] - (w * 1.0f64).cos()).abs() < 1e-8);
    }
}
