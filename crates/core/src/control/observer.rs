//! The acceleration observer's signals shared by the observer-based tracking
//! controllers (Ch. 4 (4.1)–(4.7), 6.2 (6.31)–(6.38)): with e = X − X^d,
//! X̃ = X − X̂, Ẋ_r = Ẋ^d − λ1(X̂ − X^d), Ẍ_r = Ẍ^d − λ1(Ẋ̂ − Ẋ^d),
//! Ẋ_o = Ẋ̂ − λ2X̃, s1 = Ẋ − Ẋ_r and s2 = Ẋ − Ẋ_o. The controller state
//! starts with the observer (X̂ (3), Ẋ̂ (3)).

use nalgebra::{RealField, Vector3};

use crate::c;
use crate::control::reference::Reference;
use crate::signal::Measurement;

/// (Ẋ_r, Ẍ_r, Ẋ_o) from the pose X, the observer (X̂, Ẋ̂), the reference
/// `rf` = (X^d, Ẋ^d, Ẍ^d, …) and the gains λ1, λ2 (any scalar).
#[inline]
pub fn observer_velocities<T: RealField + Copy>(l1: &Vector3<f64>, l2: &Vector3<f64>, x: &Vector3<T>, xh: &Vector3<T>, xdh: &Vector3<T>, rf: &[Vector3<T>]) -> [Vector3<T>; 3] {
    let cv = |v: &Vector3<f64>| v.map(c::<T>);
    let (l1, l2) = (cv(l1), cv(l2));
    let xdr = rf[1] - l1.component_mul(&(xh - rf[0]));
    let xddr = rf[2] - l1.component_mul(&(xdh - rf[1]));
    let xdo = xdh - l2.component_mul(&(x - xh));
    [xdr, xddr, xdo]
}

/// The observer and sliding signals at one measurement.
#[derive(Debug, Clone, Copy)]
pub struct ObserverSignals<T: RealField + Copy> {
    /// The reference (X^d, Ẋ^d, Ẍ^d, X^d‴) at the measurement's time.
    pub r: [Vector3<T>; 4],
    /// X̂.
    pub xh: Vector3<T>,
    /// Ẋ̂.
    pub xdh: Vector3<T>,
    /// X̃ = X − X̂.
    pub xt: Vector3<T>,
    /// Ẋ_r.
    pub xdr: Vector3<T>,
    /// Ẍ_r.
    pub xddr: Vector3<T>,
    /// Ẋ_o.
    pub xdo: Vector3<T>,
    /// s1 = Ẋ − Ẋ_r.
    pub s1: Vector3<T>,
    /// s2 = Ẋ − Ẋ_o.
    pub s2: Vector3<T>,
}

impl<T: RealField + Copy> ObserverSignals<T> {
    /// The signals at measurement `m` with the observer state `xc[..6]` = (X̂, Ẋ̂).
    pub fn at(reference: &Reference, l1: &Vector3<f64>, l2: &Vector3<f64>, m: &Measurement<T>, xc: &[T]) -> Self {
        let cv = |v: &Vector3<f64>| v.map(c::<T>);
        let xh = Vector3::new(xc[0], xc[1], xc[2]);
        let xdh = Vector3::new(xc[3], xc[4], xc[5]);
        let s = reference.eval(m.t);
        let r = [cv(&s.x), cv(&s.v), cv(&s.a), cv(&s.j)];
        let (x, xd) = (m.pose, m.vel);
        let xt = x - xh;
        let [xdr, xddr, xdo] = observer_velocities(l1, l2, &x, &xh, &xdh, &r);
        ObserverSignals { r, xh, xdh, xt, xdr, xddr, xdo, s1: xd - xdr, s2: xd - xdo }
    }
}
