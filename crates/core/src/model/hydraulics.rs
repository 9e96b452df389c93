//! Hydraulic actuators: triangle mount, servovalve flows and chamber pressures
//! (thesis (2.17)–(2.29), (2.45)–(2.46); SPEC §2–3).
//!
//! **Mount** (SPEC §2): γ = γ_lo + (s q − q_lo), L(γ) = √(a² + b² − 2ab cos γ),
//! x = L(γ) − L(γ_lo), J̄ = dx/dq = s a b sin γ / L(γ).
//!
//! **Valve** (2.17)–(2.24) with the regularized signed orifice law: with
//! x_sp = K_sp sat(u) and φ(Δp) = Δp / (Δp² + Δp_lam²)^{1/4} (≈ sgn(Δp)√|Δp|),
//! for x_sp ≥ 0: q_I = K x_sp φ(P_s − P_I), q_O = K x_sp φ(P_O − P_e);
//! for x_sp < 0: q_I = K x_sp φ(P_I − P_e), q_O = K x_sp φ(P_s − P_O).
//! (q_I flows into the blind chamber, q_O out of the rod chamber.)
//!
//! **Spool dynamics** (optional, SPEC §5): with `valve_tau` τ > 0 the spool
//! is a first-order lag, τ ẋ_sp = sat(u) − x_sp, with x_sp in volts of
//! equivalent input (the spool displacement is K_sp x_sp, and at steady state
//! x_sp = sat(u)); the flows above then use K_sp x_sp instead of K_sp sat(u).
//! With τ = 0 (the default) the valve is ideal, x_sp ≡ sat(u).
//!
//! **Chambers** (2.25)–(2.26), with C = β / (V̄ + A x) (SPEC §3: (2.45)–(2.46)
//! as printed count the volume twice):
//! Ṗ_I = β_I/(V̄_I + A_I x) (q_I − A_I ẋ − q_rI), Ṗ_O = β_O/(V̄_O − A_O x) (A_O ẋ − q_O − q_rO),
//! where q_r = k_r max(0, P − p_relief) is the optional relief flow.
//!
//! **Cavitation floor**: while a chamber empties (net inflow < 0) its effective
//! bulk modulus is β·h(s), s = (P − p_cav)/band, h the quintic smoothstep
//! (h = 0 for s ≤ 0, 1 for s ≥ 1, C² in between), so the pressure cannot pass
//! p_cav; refilling uses the full β. In the normal region (P ≥ p_cav + band,
//! P below relief) the equations are exactly (2.25)–(2.26).

use nalgebra::RealField;

use crate::c;

/// One cylinder with its mount and valve (SI, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Triangle side a (m).
    pub mount_a: f64,
    /// Triangle side b (m).
    pub mount_b: f64,
    /// Mount angle at the lower end of the joint range (rad).
    pub gamma_lo: f64,
    /// Lower end of the range of s·q (rad).
    pub q_lo: f64,
    /// Mirror sign s.
    pub sign: f64,
    /// Stroke (m).
    pub stroke: f64,
    /// Blind-side area A_I (m²).
    pub area_in: f64,
    /// Rod-side area A_O (m²).
    pub area_out: f64,
    /// Blind-side volume at x = 0 (m³).
    pub dead_in: f64,
    /// Rod-side volume at x = 0 (m³).
    pub dead_out: f64,
    /// Valve flow gain K (√(m⁵/kg)).
    pub k_valve: f64,
    /// Spool gain K_sp (m/V).
    pub k_sp: f64,
    /// Bulk modulus β (Pa).
    pub beta: f64,
    /// L(γ_lo), the mount length at x = 0 (m); see [`Actuator::mount_length`].
    pub len_lo: f64,
    /// (sin κ, cos κ) of κ = γ_lo − q_lo (derived; see [`Actuator::with_derived`]),
    /// so that γ = κ + s q needs no trigonometry given that of q.
    pub kappa_sc: (f64, f64),
}

/// Supply and valve settings shared by all cylinders.
#[derive(Debug, Clone, PartialEq)]
pub struct Hydraulics {
    /// Supply pressure P_s (Pa).
    pub p_s: f64,
    /// Return pressure P_e (Pa).
    pub p_e: f64,
    /// Input saturation (V).
    pub u_max: f64,
    /// Laminar region width of the orifice law (Pa).
    pub dp_lam: f64,
    /// Cavitation floor (Pa).
    pub p_cav: f64,
    /// Softening band above the floor (Pa).
    pub cav_band: f64,
    /// Relief on/off.
    pub relief: bool,
    /// Relief pressure (Pa).
    pub p_relief: f64,
    /// Relief flow gain (m³/(s Pa)).
    pub relief_gain: f64,
    /// Spool time constant τ (s) of the first-order lag
    /// τ ẋ_sp = sat(u) − x_sp, x_sp in volts of equivalent input (so that
    /// x_sp = sat(u) at steady state). 0 = ideal valve: x_sp = sat(u) at every
    /// instant and the plant state has no spool block.
    pub valve_tau: f64,
}

/// Smallest chamber volume used, as a fraction of the dead volume, so that a
/// piston driven past its end stop cannot make a volume vanish.
pub const MIN_VOLUME_FRACTION: f64 = 0.05;

#[inline]
fn maxf<T: RealField + Copy>(a: T, b: T) -> T {
    if a > b {
        a
    } else {
        b
    }
}

impl Actuator {
    /// Fill the derived fields (`len_lo`, `kappa_sc`) from the others.
    pub fn with_derived(mut self) -> Self {
        self.len_lo = self.mount_length(self.gamma_lo);
        self.kappa_sc = (self.gamma_lo - self.q_lo).sin_cos();
        self
    }

    /// [`Actuator::piston`] from (sin q, cos q): cos γ = cos κ cos q − s sin κ sin q,
    /// sin γ = sin κ cos q + s cos κ sin q (no trigonometric calls).
    #[inline]
    pub fn piston_from_trig<T: RealField + Copy>(&self, sq: T, cq: T) -> (T, T) {
        let (sk, ck) = (c::<T>(self.kappa_sc.0), c::<T>(self.kappa_sc.1));
        let s = c::<T>(self.sign);
        let cg = ck * cq - s * sk * sq;
        let sg = sk * cq + s * ck * sq;
        let (a, b) = (c::<T>(self.mount_a), c::<T>(self.mount_b));
        let len = (a * a + b * b - c::<T>(2.0) * a * b * cg).sqrt();
        (len - c::<T>(self.len_lo), c::<T>(self.sign * self.mount_a * self.mount_b) * sg / len)
    }

    /// L(γ) of the triangle mount (m).
    pub fn mount_length(&self, gamma: f64) -> f64 {
        self.length(gamma)
    }

    #[inline]
    fn length<T: RealField + Copy>(&self, gamma: T) -> T {
        let (a, b) = (c::<T>(self.mount_a), c::<T>(self.mount_b));
        (a * a + b * b - c::<T>(2.0) * a * b * gamma.cos()).sqrt()
    }

    /// Piston position x (m) and J̄ = dx/dq (m/rad) for joint angle q.
    #[inline]
    pub fn piston<T: RealField + Copy>(&self, q: T) -> (T, T) {
        let gamma = c::<T>(self.gamma_lo) + c::<T>(self.sign) * q - c::<T>(self.q_lo);
        let len = self.length(gamma);
        let x = len - c::<T>(self.len_lo);
        let jbar = c::<T>(self.sign * self.mount_a * self.mount_b) * gamma.sin() / len;
        (x, jbar)
    }

    /// Chamber volumes (V_I, V_O) at piston position x (m³), floored.
    #[inline]
    pub fn volumes<T: RealField + Copy>(&self, x: T) -> (T, T) {
        let vi = c::<T>(self.dead_in) + c::<T>(self.area_in) * x;
        let vo = c::<T>(self.dead_out) - c::<T>(self.area_out) * x;
        (maxf(vi, c(MIN_VOLUME_FRACTION * self.dead_in)), maxf(vo, c(MIN_VOLUME_FRACTION * self.dead_out)))
    }

    /// Actuator force F = A_I P_I − A_O P_O (2.35) (N).
    #[inline]
    pub fn force<T: RealField + Copy>(&self, p_in: T, p_out: T) -> T {
        c::<T>(self.area_in) * p_in - c::<T>(self.area_out) * p_out
    }
}

impl Hydraulics {
    /// Saturated valve input (V).
    #[inline]
    pub fn saturate<T: RealField + Copy>(&self, u: T) -> T {
        let m = c::<T>(self.u_max);
        if u > m {
            m
        } else if u < -m {
            -m
        } else {
            u
        }
    }

    /// Regularized signed square root φ(Δp) = Δp / (Δp² + Δp_lam²)^{1/4}.
    #[inline]
    pub fn orifice<T: RealField + Copy>(&self, dp: T) -> T {
        let l = c::<T>(self.dp_lam);
        dp / (dp * dp + l * l).sqrt().sqrt()
    }

    /// Whether the spool has dynamics (τ > 0), i.e. the state has a spool block.
    #[inline]
    pub fn has_spool_dynamics(&self) -> bool {
        self.valve_tau > 0.0
    }

    /// Spool rate ẋ_sp = (sat(u) − x_sp)/τ (V/s) of the first-order lag; only
    /// meaningful with τ > 0.
    #[inline]
    pub fn spool_rate<T: RealField + Copy>(&self, u: T, x_sp: T) -> T {
        (self.saturate(u) - x_sp) / c::<T>(self.valve_tau)
    }

    /// Valve flows (q_I into the blind side, q_O out of the rod side) (m³/s)
    /// for input u (V), which is saturated: an ideal valve, x_sp = sat(u).
    #[inline]
    pub fn valve_flows<T: RealField + Copy>(&self, act: &Actuator, u: T, p_in: T, p_out: T) -> (T, T) {
        self.valve_flows_at_spool(act, self.saturate(u), p_in, p_out)
    }

    /// Valve flows (m³/s) at spool position `x_sp` (V of equivalent input,
    /// spool displacement K_sp x_sp); `x_sp` is used as given (not saturated).
    #[inline]
    pub fn valve_flows_at_spool<T: RealField + Copy>(&self, act: &Actuator, x_sp: T, p_in: T, p_out: T) -> (T, T) {
        self.valve_flows_with_supply(act, x_sp, p_in, p_out, c::<T>(self.p_s))
    }

    /// [`Hydraulics::valve_flows_at_spool`] with the supply at `p_s` instead of the nominal
    /// (a supply that varies in time, as on the rig).
    #[inline]
    pub fn valve_flows_with_supply<T: RealField + Copy>(&self, act: &Actuator, x_sp: T, p_in: T, p_out: T, p_s: T) -> (T, T) {
        let xsp = c::<T>(act.k_sp) * x_sp;
        let k = c::<T>(act.k_valve) * xsp;
        let (ps, pe) = (p_s, c::<T>(self.p_e));
        if xsp >= T::zero() {
            (k * self.orifice(ps - p_in), k * self.orifice(p_out - pe))
        } else {
            (k * self.orifice(p_in - pe), k * self.orifice(ps - p_out))
        }
    }

    /// Relief flow out of a chamber at pressure p (m³/s).
    #[inline]
    pub fn relief_flow<T: RealField + Copy>(&self, p: T) -> T {
        if !self.relief {
            return T::zero();
        }
        let over = p - c::<T>(self.p_relief);
        if over > T::zero() {
            c::<T>(self.relief_gain) * over
        } else {
            T::zero()
        }
    }

    /// Effective-modulus factor h ∈ [0, 1] for a chamber at pressure p with net inflow `q_net`.
    #[inline]
    pub fn cavitation_factor<T: RealField + Copy>(&self, p: T, q_net: T) -> T {
        if q_net >= T::zero() {
            return T::one();
        }
        let s = (p - c::<T>(self.p_cav)) / c::<T>(self.cav_band);
        if s <= T::zero() {
            T::zero()
        } else if s >= T::one() {
            T::one()
        } else {
            s * s * s * (c::<T>(10.0) + s * (c::<T>(-15.0) + s * c::<T>(6.0)))
        }
    }

    /// Chamber pressure rates (Ṗ_I, Ṗ_O) (Pa/s) for piston position x and
    /// speed ẋ, with an ideal valve at input u (saturated: x_sp = sat(u)).
    #[inline]
    pub fn pressure_rates<T: RealField + Copy>(&self, act: &Actuator, x: T, xd: T, p_in: T, p_out: T, u: T) -> (T, T) {
        self.pressure_rates_at_spool(act, x, xd, p_in, p_out, self.saturate(u))
    }

    /// Chamber pressure rates (Pa/s) at spool position `x_sp` (V of
    /// equivalent input, used as given): what the plant uses when the spool
    /// has dynamics, with `x_sp` its state.
    #[inline]
    pub fn pressure_rates_at_spool<T: RealField + Copy>(&self, act: &Actuator, x: T, xd: T, p_in: T, p_out: T, x_sp: T) -> (T, T) {
        let (qi, qo) = self.valve_flows_at_spool(act, x_sp, p_in, p_out);
        self.chamber_rates(act, x, xd, p_in, p_out, qi, qo)
    }

    /// Chamber pressure rates (Pa/s) for the valve flows (q_I into the blind side, q_O out of
    /// the rod side): (2.25)–(2.26) with relief and the cavitation floor.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn chamber_rates<T: RealField + Copy>(&self, act: &Actuator, x: T, xd: T, p_in: T, p_out: T, qi: T, qo: T) -> (T, T) {
        let (vi, vo) = act.volumes(x);
        let beta = c::<T>(act.beta);
        let net_in = qi - c::<T>(act.area_in) * xd - self.relief_flow(p_in);
        let net_out = c::<T>(act.area_out) * xd - qo - self.relief_flow(p_out);
        let dpi = beta * self.cavitation_factor(p_in, net_in) / vi * net_in;
        let dpo = beta * self.cavitation_factor(p_out, net_out) / vo * net_out;
        (dpi, dpo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act() -> Actuator {
        let mut a = Actuator {
            mount_a: 0.69,
            mount_b: 0.1868,
            gamma_lo: 34f64.to_radians(),
            q_lo: (-80f64).to_radians(),
            sign: 1.0,
            stroke: 0.26416,
            area_in: 3.167e-3,
            area_out: 2.6603e-3,
            dead_in: 2.14e-5,
            dead_out: 72.4144e-5,
            k_valve: 2.94415e-4,
            k_sp: 4.064e-5,
            beta: 689e6,
            len_lo: 0.0,
            kappa_sc: (0.0, 1.0),
        };
        a = a.with_derived();
        a
    }

    #[test]
    fn piston_from_trig_equals_piston() {
        for sign in [1.0, -1.0] {
            let mut a = act();
            a.sign = sign;
            a.q_lo *= sign;
            let a = a.with_derived();
            for k in 0..7 {
                let q = sign * (-1.3 + 0.2 * k as f64);
                let (x0, j0) = a.piston(q);
                let (x1, j1) = a.piston_from_trig(q.sin(), q.cos());
                assert!((x0 - x1).abs() < 1e-14 && (j0 - j1).abs() < 1e-14, "sign {sign} q {q}: {x0} {j0} vs {x1} {j1}");
            }
        }
    }

    fn hyd() -> Hydraulics {
        Hydraulics {
            p_s: 6.895e6,
            p_e: 0.0,
            u_max: 10.0,
            dp_lam: 6.895e3,
            p_cav: -1e5,
            cav_band: 2e5,
            relief: true,
            p_relief: 1.2 * 6.895e6,
            relief_gain: 1e-10,
            valve_tau: 0.0,
        }
    }

    #[test]
    fn mount_reproduces_the_table_strokes_and_jbar_range() {
        let a = act();
        let (x_hi, j_hi) = a.piston((10f64).to_radians());
        let (x_lo, j_lo) = a.piston((-80f64).to_radians());
        assert!(x_lo.abs() < 1e-15);
        assert!((x_hi - 0.26416).abs() < 6e-5, "{x_hi}");
        assert!((j_lo - 0.132).abs() < 1e-3 && (j_hi - 0.155).abs() < 0.04);
        // J̄ is dx/dq
        let q = (-30f64).to_radians();
        let h = 1e-6;
        let fd = (a.piston(q + h).0 - a.piston(q - h).0) / (2.0 * h);
        assert!((fd - a.piston(q).1).abs() < 1e-8);
    }

    #[test]
    fn normal_region_equals_the_thesis_equations() {
        // (2.45)-(2.46) with Q of (2.22)-(2.23), away from the laminar region
        let (a, h) = (act(), hyd());
        let (x, xd) = (0.1, 0.05);
        for &(pi, po, u) in &[(3e6, 2e6, 4.0), (4e6, 1e6, -7.0), (1.5e6, 5e6, 10.0)] {
            let (dpi, dpo) = h.pressure_rates(&a, x, xd, pi, po, u);
            let sg = if u > 0.0 { 1.0 } else { -1.0 };
            let qi = ((h.p_s - h.p_e) / 2.0 + sg * ((h.p_s + h.p_e) / 2.0 - pi)).sqrt();
            let qo = ((h.p_s - h.p_e) / 2.0 + sg * (po - (h.p_s + h.p_e) / 2.0)).sqrt();
            let ci = a.beta / (a.dead_in + a.area_in * x);
            let co = a.beta / (a.dead_out - a.area_out * x);
            let kk = a.k_valve * a.k_sp;
            let ei = ci * (kk * qi * u - a.area_in * xd);
            let eo = co * (-kk * qo * u + a.area_out * xd);
            // the regularization changes the flow by (1 + (Δp_lam/Δp)²)^(-1/4) − 1 < 1e-5 here
            assert!((dpi - ei).abs() < 1e-5 * ei.abs().max(1.0), "{dpi} vs {ei}");
            assert!((dpo - eo).abs() < 1e-5 * eo.abs().max(1.0), "{dpo} vs {eo}");
        }
    }

    #[test]
    fn orifice_law_is_odd_and_smooth_through_zero() {
        let h = hyd();
        for dp in [1.0f64, 1e3, 6.895e3, 1e5, 5e6] {
            assert!((h.orifice(dp) + h.orifice(-dp)).abs() < 1e-12);
        }
        assert_eq!(h.orifice(0.0), 0.0);
        // far from zero it is the square root
        assert!((h.orifice(5e6) / 5e6f64.sqrt() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn cavitation_factor_stops_an_emptying_chamber_at_the_floor() {
        let h = hyd();
        assert_eq!(h.cavitation_factor(-1e5, -1.0), 0.0);
        assert_eq!(h.cavitation_factor(-2e5, -1.0), 0.0);
        assert_eq!(h.cavitation_factor(1e5 + 1.0, -1.0), 1.0);
        assert_eq!(h.cavitation_factor(-2e5, 1.0), 1.0);
        let mid: f64 = h.cavitation_factor(0.0, -1.0);
        assert!((mid - 0.5).abs() < 1e-12);
    }
}
