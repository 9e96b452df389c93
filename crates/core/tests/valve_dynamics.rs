//! Servovalve spool dynamics (SPEC §5): the optional first-order lag
//! τ ẋ_sp = sat(u) − x_sp of `hydraulics.valve_tau`.
//!
//! 1. τ = 0 (the default) is the ideal valve: same state length, names and
//!    derivative as a configuration without the field.
//! 2. With τ > 0 and a constant input the spool follows sat(u)(1 − e^{−t/τ}).
//! 3. A settled spool (x_sp = sat(u)) gives the ideal valve's pressure rates,
//!    and an unsettled one does not (the flows use x_sp, not u).
//! 4. As τ → 0 an open-loop step response converges to the ideal valve's, with
//!    an error ∝ τ.
//! 5. A negative or non-finite τ is a configuration error naming the field.

mod common;

use cohydra_core::config::{magnum, PlantConfig, MAGNUM_TOML};
use cohydra_core::sim::{Rk4, System};
use cohydra_core::{Error, Plant, Result};
use num_dual::Dual64;

const RELIEF_LINE: &str = "relief_gain = 4.0e-10     # m^3/(s Pa): full valve flow at ~10 % override";

fn with_tau(tau: f64) -> Plant {
    common::benchmark_with(|c| c.hydraulics.valve_tau = tau)
}

/// The open-loop plant with a constant input.
struct OpenLoop<'a> {
    plant: &'a Plant,
    u: Vec<f64>,
}

impl System for OpenLoop<'_> {
    fn dim(&self) -> usize {
        self.plant.n_states()
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.plant.derivative(y, &self.u, dy)
    }
}

/// A state away from rest: moving object, pressures off their static values, bristles deflected.
fn perturbed(plant: &Plant) -> Vec<f64> {
    let mut x = plant.initial_state().unwrap();
    let l = plant.layout;
    x[3] = 0.03;
    x[4] = -0.02;
    x[5] = 0.05;
    for k in 0..plant.n_cyl() {
        x[l.p_in() + k] += 1e5 * (k as f64 - 2.0);
        x[l.p_out() + k] -= 7e4 * (k as f64 - 3.0);
        x[l.z() + k] = 1e-5 * (k as f64 - 2.5);
    }
    x
}

/// Inputs inside and beyond the saturation, of both signs.
fn inputs(n: usize) -> Vec<f64> {
    (0..n).map(|k| [3.0, -4.5, 14.0, -0.7, -12.0, 6.0][k % 6]).collect()
}

#[test]
fn zero_tau_is_the_ideal_valve_of_a_config_without_the_field() {
    // the shipped benchmark has no `valve_tau`; write it explicitly as 0
    assert!(MAGNUM_TOML.contains(RELIEF_LINE));
    assert!(!MAGNUM_TOML.contains("valve_tau"));
    let explicit = PlantConfig::from_toml_str(&MAGNUM_TOML.replace(RELIEF_LINE, &format!("{RELIEF_LINE}\nvalve_tau = 0.0"))).unwrap();
    let default = magnum();
    assert_eq!(default.hydraulics.valve_tau, 0.0);
    assert_eq!(explicit, default);
    let (a, b) = (Plant::new(&default).unwrap(), Plant::new(&explicit).unwrap());
    let nc = a.n_cyl();
    for p in [&a, &b] {
        assert_eq!(p.n_states(), 6 + 3 * nc);
        assert_eq!(p.layout.spool(), None);
        assert!(p.layout.names().iter().all(|n| !n.starts_with("x_sp")));
        assert_eq!(p.initial_state().unwrap().len(), 6 + 3 * nc);
    }
    let x = perturbed(&a);
    let u = inputs(nc);
    let (mut da, mut db) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    a.derivative(&x, &u, &mut da).unwrap();
    b.derivative(&x, &u, &mut db).unwrap();
    assert_eq!(da, db);
    // and the pressure rates are the ideal valve's, x_sp = sat(u), bit for bit
    let o = a.outputs(&x, &u).unwrap();
    let l = a.layout;
    for (i, r) in a.robots.iter().enumerate() {
        for j in 0..3 {
            let k = 3 * i + j;
            let (dpi, dpo) = a.hydraulics.pressure_rates(&r.actuators[j], o.x_piston[k], o.xd_piston[k], x[l.p_in() + k], x[l.p_out() + k], u[k]);
            assert_eq!((da[l.p_in() + k], da[l.p_out() + k]), (dpi, dpo), "cylinder {k}");
        }
    }
    // a longer state is rejected
    let mut longer = x.clone();
    longer.extend(std::iter::repeat_n(0.0, nc));
    assert!(matches!(a.derivative(&longer, &u, &mut vec![0.0; longer.len()]), Err(Error::Shape { .. })));
}

#[test]
fn the_spool_block_follows_z_and_keeps_every_other_offset() {
    let ideal = common::benchmark();
    let p = with_tau(1e-3);
    let nc = p.n_cyl();
    let (li, l) = (ideal.layout, p.layout);
    assert_eq!((l.p_in(), l.p_out(), l.z()), (li.p_in(), li.p_out(), li.z()));
    assert_eq!(l.spool(), Some(6 + 3 * nc));
    assert_eq!(p.n_states(), 6 + 4 * nc);
    let names = l.names();
    assert_eq!(names.len(), p.n_states());
    assert_eq!(names[..li.len()], li.names()[..]);
    for k in 0..nc {
        assert_eq!(names[6 + 3 * nc + k], format!("x_sp[{k}]"));
    }
    // the static state puts the spools at the 0 V that holds it: an equilibrium with u = 0
    let x0 = p.initial_state().unwrap();
    let x0_ideal = ideal.initial_state().unwrap();
    assert_eq!(x0.len(), p.n_states());
    assert_eq!(x0[..li.len()], x0_ideal[..]);
    assert!(x0[6 + 3 * nc..].iter().all(|&v| v == 0.0));
    let mut dx = vec![0.0; x0.len()];
    p.derivative(&x0, &vec![0.0; nc], &mut dx).unwrap();
    let (mut dx_ideal, u0) = (vec![0.0; x0_ideal.len()], vec![0.0; nc]);
    ideal.derivative(&x0_ideal, &u0, &mut dx_ideal).unwrap();
    assert_eq!(dx[..li.len()], dx_ideal[..]);
    assert!(dx[6 + 3 * nc..].iter().all(|&v| v == 0.0));
    for k in 6 + nc..6 + 3 * nc {
        assert!(dx[k].abs() < 1e-6 * 6.895e6, "{}: {}", names[k], dx[k]);
    }
    // check_inputs takes the longer state and rejects the short one, naming spool entries
    assert!(matches!(p.derivative(&x0_ideal, &u0, &mut vec![0.0; x0_ideal.len()]), Err(Error::Shape { .. })));
    let mut bad = x0.clone();
    bad[6 + 3 * nc + 2] = f64::NAN;
    match p.derivative(&bad, &u0, &mut dx) {
        Err(Error::NonFinite { name, .. }) => assert_eq!(name, "x_sp[2]"),
        other => panic!("expected a non-finite state error, got {other:?}"),
    }
}

#[test]
fn the_spool_is_a_first_order_lag_of_the_saturated_input() {
    let tau = 1e-3;
    let p = with_tau(tau);
    let nc = p.n_cyl();
    let sp = p.layout.spool().unwrap();
    let sys = OpenLoop { plant: &p, u: inputs(nc) };
    let mut y = p.initial_state().unwrap();
    let mut rk = Rk4::new(y.len());
    let h = tau / 100.0;
    let mut t = 0.0;
    for target in [1.0, 2.0, 5.0] {
        rk.integrate(&sys, t, target * tau, &mut y, h).unwrap();
        t = target * tau;
        for k in 0..nc {
            let s = p.hydraulics.saturate(sys.u[k]);
            let expect = 1.0 - (-target).exp();
            let got = y[sp + k] / s;
            assert!((got - expect).abs() < 1e-6, "t = {target} τ, cylinder {k}: x_sp/sat(u) = {got}, expected {expect}");
        }
    }
    // the saturated inputs settle at ±u_max, not at u
    assert!((y[sp + 2] - 10.0 * (1.0 - (-5.0f64).exp())).abs() < 1e-5);
    assert!((y[sp + 4] + 10.0 * (1.0 - (-5.0f64).exp())).abs() < 1e-5);
}

#[test]
fn the_spool_rate_and_its_jacobian() {
    let tau = 2e-3;
    let p = with_tau(tau);
    let nc = p.n_cyl();
    let sp = p.layout.spool().unwrap();
    let mut x = perturbed(&p);
    for k in 0..nc {
        x[sp + k] = 0.8 * k as f64 - 2.0;
    }
    let u = inputs(nc);
    let mut dx = vec![0.0; x.len()];
    p.derivative(&x, &u, &mut dx).unwrap();
    for k in 0..nc {
        let expect = (p.hydraulics.saturate(u[k]) - x[sp + k]) / tau;
        assert!((dx[sp + k] - expect).abs() <= 1e-12 * expect.abs(), "cylinder {k}");
    }
    // generic scalar: ∂ẋ_sp,k/∂x_sp,k = −1/τ, and the chamber pressures of
    // cylinder k respond to its spool (the flows use the state)
    for k in 0..nc {
        let xd: Vec<Dual64> = x.iter().enumerate().map(|(i, v)| Dual64::new(*v, if i == sp + k { 1.0 } else { 0.0 })).collect();
        let ud: Vec<Dual64> = u.iter().map(|v| Dual64::from_re(*v)).collect();
        let mut dxd = vec![Dual64::from_re(0.0); x.len()];
        p.derivative_t(&xd, &ud, &mut dxd).unwrap();
        assert!((dxd[sp + k].eps + 1.0 / tau).abs() < 1e-9 / tau);
        assert!(dxd[p.layout.p_in() + k].eps.abs() > 0.0 && dxd[p.layout.p_out() + k].eps.abs() > 0.0);
        // and they do not depend on the input directly any more
        let xr: Vec<Dual64> = x.iter().map(|v| Dual64::from_re(*v)).collect();
        let ud: Vec<Dual64> = u.iter().enumerate().map(|(i, v)| Dual64::new(*v, if i == k { 1.0 } else { 0.0 })).collect();
        p.derivative_t(&xr, &ud, &mut dxd).unwrap();
        assert_eq!(dxd[p.layout.p_in() + k].eps, 0.0);
        assert_eq!(dxd[p.layout.p_out() + k].eps, 0.0);
    }
}

#[test]
fn a_settled_spool_gives_the_ideal_pressure_rates() {
    let ideal = common::benchmark();
    let p = with_tau(1e-3);
    let nc = p.n_cyl();
    let sp = p.layout.spool().unwrap();
    let base = perturbed(&ideal);
    let u = inputs(nc);
    let mut d_ideal = vec![0.0; base.len()];
    ideal.derivative(&base, &u, &mut d_ideal).unwrap();
    let mut x = base.clone();
    x.extend((0..nc).map(|k| p.hydraulics.saturate(u[k])));
    let mut d = vec![0.0; x.len()];
    p.derivative(&x, &u, &mut d).unwrap();
    for i in 0..base.len() {
        assert!((d[i] - d_ideal[i]).abs() <= 1e-12 * d_ideal[i].abs(), "{}: {} vs {}", p.layout.names()[i], d[i], d_ideal[i]);
    }
    assert!(d[sp..].iter().all(|&v| v == 0.0));
    // an unsettled spool changes them: the valve opening is x_sp, not sat(u)
    x[sp + 1] *= 0.5;
    p.derivative(&x, &u, &mut d).unwrap();
    let (a, b) = (d[p.layout.p_in() + 1], d_ideal[ideal.layout.p_in() + 1]);
    assert!((a - b).abs() > 1e-3 * b.abs(), "{a} vs {b}");
    // the outputs (and the power) follow the derivative with the spool state
    let o = p.outputs(&x, &u).unwrap();
    let o_ideal = ideal.outputs(&base, &u).unwrap();
    assert_eq!(o.force[..nc], o_ideal.force[..nc]);
    assert_eq!(o.u_sat[..nc], o_ideal.u_sat[..nc]);
    assert!((p.power(&x, &u).unwrap().0 - ideal.power(&base, &u).unwrap().0).abs() < 1e-9 * ideal.power(&base, &u).unwrap().0.abs().max(1.0));
}

/// Final state of a 10 ms open-loop step response from the static state (RK4, step h).
fn step_response(p: &Plant, h: f64) -> Vec<f64> {
    let u: Vec<f64> = (0..p.n_cyl()).map(|k| [0.5, -0.4, 0.3][k % 3]).collect();
    let sys = OpenLoop { plant: p, u };
    let mut y = p.initial_state().unwrap();
    let mut rk = Rk4::new(y.len());
    rk.integrate(&sys, 0.0, 0.01, &mut y, h).unwrap();
    y
}

/// Distance of the common entries of two states: pose (m, rad), velocities
/// ×0.01 s, pressures / P_s, bristles.
fn distance(a: &[f64], b: &[f64], n_cyl: usize) -> f64 {
    let mut d = 0.0f64;
    for i in 0..6 + 3 * n_cyl {
        let scale = if i < 3 {
            1.0
        } else if i < 6 {
            0.01
        } else if i < 6 + 2 * n_cyl {
            1.0 / 6.895e6
        } else {
            1.0
        };
        d = d.max(((a[i] - b[i]) * scale).abs());
    }
    d
}

#[test]
fn small_tau_converges_to_the_ideal_valve_like_tau() {
    let h = 1e-6;
    let ideal = common::benchmark();
    let nc = ideal.n_cyl();
    let y_ideal = step_response(&ideal, h);
    // the run moves: the comparison is not between two rest states
    assert!(distance(&y_ideal, &ideal.initial_state().unwrap(), nc) > 1e-3);
    let errs: Vec<f64> = [1e-3, 1e-4, 1e-5].iter().map(|&tau| distance(&step_response(&with_tau(tau), h), &y_ideal, nc)).collect();
    eprintln!("step-response error for τ = 1e-3, 1e-4, 1e-5: {errs:?}");
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((5.0..20.0).contains(&ratio), "errors {errs:?}: ratio {ratio} is not ≈ 10");
    }
    assert!(errs[2] > 0.0 && errs[2] < errs[0] / 25.0);
}

fn field_of(cfg: &PlantConfig) -> String {
    match cfg.validate() {
        Err(Error::Config { field, message }) => {
            assert!(!message.is_empty());
            field
        }
        other => panic!("expected a configuration error, got {other:?}"),
    }
}

#[test]
fn a_bad_tau_is_a_config_error_naming_the_field() {
    for bad in [-1e-3, -f64::MIN_POSITIVE, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut cfg = magnum();
        cfg.hydraulics.valve_tau = bad;
        assert_eq!(field_of(&cfg), "hydraulics.valve_tau", "valve_tau = {bad}");
        match Plant::new(&cfg) {
            Err(Error::Config { field, .. }) => assert_eq!(field, "hydraulics.valve_tau"),
            other => panic!("valve_tau = {bad}: expected a configuration error, got {other:?}"),
        }
    }
    for text in ["valve_tau = -0.002", "valve_tau = nan", "valve_tau = \"fast\""] {
        match PlantConfig::from_toml_str(&MAGNUM_TOML.replace(RELIEF_LINE, &format!("{RELIEF_LINE}\n{text}"))) {
            Err(Error::Config { field, .. }) => assert_eq!(field, "hydraulics.valve_tau", "{text}"),
            other => panic!("{text}: expected a configuration error, got {other:?}"),
        }
    }
    // the accepted edge and a JSON round trip that keeps the field
    let mut cfg = magnum();
    cfg.hydraulics.valve_tau = 9.1e-4;
    assert!(cfg.validate().is_ok());
    let back = PlantConfig::from_json_str(&cfg.to_json()).unwrap();
    assert_eq!(back.hydraulics.valve_tau, 9.1e-4);
    assert!(cfg.to_json().contains("\"valve_tau\":0.00091"));
}
