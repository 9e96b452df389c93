//! The acceleration observer's signals shared by the observer-based tracking
//! controllers (Ch. 4 (4.1)–(4.7), 6.2 (6.31)–(6.38)): with e = X − X^d,
//! X̃ = X − X̂, Ẋ_r = Ẋ^d − λ1(X̂ − X^d), Ẍ_r = Ẍ^d − λ1(Ẋ̂ − Ẋ^d),
//! Ẋ_o = Ẋ̂ − λ2X̃, s1 = Ẋ − Ẋ_r and s2 = Ẋ − Ẋ_o. The controller state
//! starts with the observer (X̂ (3), Ẋ̂ (3)).

use nalgebra::{RealField, Vector3};

use crate::c;
use crate::control::gains::obj_gains;
use crate::control::reference::Reference;
use crate::error::Result;
use crate::signal::Measurement;

/// The object-space gains λ1, λ2, K_p, L_p, K_d, K'_d of the observer-based
/// controllers, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverGains {
    /// λ1 (1/s).
    pub l1: Vector3<f64>,
    /// λ2 (1/s).
    pub l2: Vector3<f64>,
    /// K_p.
    pub kp: Vector3<f64>,
    /// L_p.
    pub lp: Vector3<f64>,
    /// K_d (with K_ds added, (6.87)).
    pub kd: Vector3<f64>,
    /// K'_d.
    pub kd2: Vector3<f64>,
}

impl ObserverGains {
    /// From the configuration lists (1 or 3 positive values each; errors name
    /// `controller.lambda1`, …); `k_ds` is added to every K_d (0 unless the
    /// tanh form of (6.87) asks for it).
    pub fn new(lambda1: &[f64], lambda2: &[f64], k_p: &[f64], l_p: &[f64], k_d: &[f64], k_d2: &[f64], k_ds: f64) -> Result<Self> {
        Ok(ObserverGains {
            l1: obj_gains("controller.lambda1", lambda1)?,
            l2: obj_gains("controller.lambda2", lambda2)?,
            kp: obj_gains("controller.k_p", k_p)?,
            lp: obj_gains("controller.l_p", l_p)?,
            kd: obj_gains("controller.k_d", k_d)?.add_scalar(k_ds),
            kd2: obj_gains("controller.k_d2", k_d2)?,
        })
    }
}

/// (Ẋ_r, Ẍ_r, Ẋ_o) from the pose X, the observer (X̂, Ẋ̂), the reference
/// `rf` = (X^d, Ẋ^d, Ẍ^d, …) and the gains λ1, λ2 (any scalar).
#[inline]
pub fn observer_velocities<T: RealField + Copy>(g: &ObserverGains, x: &Vector3<T>, xh: &Vector3<T>, xdh: &Vector3<T>, rf: &[Vector3<T>]) -> [Vector3<T>; 3] {
    let cv = |v: &Vector3<f64>| v.map(c::<T>);
    let (l1, l2) = (cv(&g.l1), cv(&g.l2));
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
    pub fn at(reference: &Reference, g: &ObserverGains, m: &Measurement<T>, xc: &[T]) -> Self {
        let xh = Vector3::new(xc[0], xc[1], xc[2]);
        let xdh = Vector3::new(xc[3], xc[4], xc[5]);
        let r = reference.desired(m);
        let (x, xd) = (m.pose, m.vel);
        let xt = x - xh;
        let [xdr, xddr, xdo] = observer_velocities(g, &x, &xh, &xdh, &r);
        ObserverSignals { r, xh, xdh, xt, xdr, xddr, xdo, s1: xd - xdr, s2: xd - xdo }
    }
}
