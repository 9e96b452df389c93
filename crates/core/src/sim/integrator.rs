//! The ODE interface ([`System`]) and the fixed-step classical RK4 (the adaptive explicit 5(4)
//! pairs dopri5 and tsit5 are in `sim::erk`, the linearly implicit Rodas4 for stiff loops in
//! `sim::rosenbrock`). Each integrator keeps its stage buffers from construction on, so a step
//! allocates nothing. The adaptive methods share their step-size state and guards ([`crate::sim::StepControl`]).

use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::error::{Error, Result};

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
    /// `k[0]` holds f(t0, y0) of the next [`Rk4::integrate`] (set by [`Rk4::first_rate_given`]).
    k1_given: bool,
}

impl Rk4 {
    /// Buffers for systems of dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk4 { k: std::array::from_fn(|_| vec![0.0; n]), tmp: vec![0.0; n], k1_given: false }
    }

    /// The buffer of the first stage f(t0, y0) of the next [`Rk4::integrate`], for a caller that has
    /// the rate already; mark it with [`Rk4::first_rate_given`] once written.
    pub fn first_rate(&mut self) -> &mut [f64] {
        &mut self.k[0]
    }

    /// The buffer of [`Rk4::first_rate`] holds f(t0, y0) of the next [`Rk4::integrate`] (its first
    /// step then skips that evaluation; [`Rk4::step`] always evaluates).
    pub fn first_rate_given(&mut self) {
        self.k1_given = true;
    }

    /// One step of size `h` from (t, y), in place.
    pub fn step<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &mut [f64], h: f64) -> Result<()> {
        self.k1_given = false;
        self.step_inner(sys, t, y, h)
    }

    fn step_inner<S: System + ?Sized>(&mut self, sys: &S, t: f64, y: &mut [f64], h: f64) -> Result<()> {
        let n = y.len();
        let [k1, k2, k3, k4] = &mut self.k;
        let tmp = &mut self.tmp;
        if !std::mem::take(&mut self.k1_given) {
            sys.rhs(t, y, k1)?;
        }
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
            self.step_inner(sys, t0 + i as f64 * h, y, h)?;
        }
        self.k1_given = false;
        Ok(())
    }
}

/// ODEs with known solutions for the integrators' tests.
#[cfg(test)]
pub(crate) mod test_systems {
    use super::*;

    /// Harmonic oscillator ẍ = −ω² x.
    pub(crate) struct Osc(pub(crate) f64);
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

    /// y0' = −y0 (mild), y1' = −λ y1 (stiff): the stiff component limits an explicit method.
    pub(crate) struct Stiff(pub(crate) f64);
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
}

#[cfg(test)]
mod tests {
    use super::test_systems::Osc;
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
}
