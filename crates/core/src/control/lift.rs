//! One more level of forward-mode differentiation for the controllers.
//!
//! The backstepping controllers need Ḟ^d, the time derivative of their
//! desired force, which they obtain by evaluating F^d on dual numbers whose
//! ε part is the time direction. To linearize the closed loop, the whole
//! update runs on `Dual64` (ε = a state direction), and F^d then needs a
//! type with two independent ε's and their product: `HyperDual64`
//! (ε1 = time, ε2 = state direction, ε1ε2 = the state derivative of the time
//! derivative). [`TimeLift`] maps a scalar onto that "one level up" type.

use nalgebra::RealField;
use num_dual::{Dual64, HyperDual64};

/// A scalar whose values can carry one more, time-direction, derivative.
pub trait TimeLift: RealField + Copy {
    /// The lifted scalar.
    type L: RealField + Copy;
    /// A lifted value with time derivative `rate`.
    fn lift(value: Self, rate: Self) -> Self::L;
    /// The value part of a lifted scalar.
    fn value(l: Self::L) -> Self;
    /// The time-derivative part of a lifted scalar.
    fn rate(l: Self::L) -> Self;
    /// The plain number of a value that carries no derivative part, else `None` (a state direction
    /// that must not be dropped: comparisons of dual numbers look at their real parts only).
    fn constant(v: Self) -> Option<f64>;
}

impl TimeLift for f64 {
    type L = Dual64;
    #[inline]
    fn lift(value: f64, rate: f64) -> Dual64 {
        Dual64::new(value, rate)
    }
    #[inline]
    fn value(l: Dual64) -> f64 {
        l.re
    }
    #[inline]
    fn rate(l: Dual64) -> f64 {
        l.eps
    }
    #[inline]
    fn constant(v: f64) -> Option<f64> {
        Some(v)
    }
}

impl TimeLift for Dual64 {
    type L = HyperDual64;
    #[inline]
    fn lift(value: Dual64, rate: Dual64) -> HyperDual64 {
        HyperDual64::new(value.re, rate.re, value.eps, rate.eps)
    }
    #[inline]
    fn value(l: HyperDual64) -> Dual64 {
        Dual64::new(l.re, l.eps2)
    }
    #[inline]
    fn rate(l: HyperDual64) -> Dual64 {
        Dual64::new(l.eps1, l.eps1eps2)
    }
    #[inline]
    fn constant(v: Dual64) -> Option<f64> {
        (v.eps == 0.0).then_some(v.re)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x) = x³ sin x: the lifted rate of f along ẋ = g(x) = x², differentiated
    /// in x, must equal d/dx [f'(x) g(x)].
    #[test]
    fn lifted_rate_differentiates_the_time_derivative() {
        let x0 = 0.7;
        let f = |x: HyperDual64| x * x * x * nalgebra::ComplexField::sin(x);
        let x = Dual64::new(x0, 1.0); // state direction
        let g = x * x; // ẋ, with its state derivative
        let r = <Dual64 as TimeLift>::rate(f(<Dual64 as TimeLift>::lift(x, g)));
        let fp = |x: f64| 3.0 * x * x * x.sin() + x * x * x * x.cos();
        let fpp = |x: f64| 6.0 * x * x.sin() + 6.0 * x * x * x.cos() - x * x * x * x.sin();
        assert!((r.re - fp(x0) * x0 * x0).abs() < 1e-13);
        assert!((r.eps - (fpp(x0) * x0 * x0 + fp(x0) * 2.0 * x0)).abs() < 1e-12);
    }
}
