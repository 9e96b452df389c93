//! Energy and power (SPEC §7).
//!
//! 1. Valves closed, no friction, no damping, no ground: E_kin + E_pot + E_oil
//!    is conserved, where each closed chamber is an oil spring
//!    (P = P0 − β ln(V/V0)); E_kin + E_pot alone is not.
//! 2. Everything on (LuGre, ground, valves driven):
//!    d(E_kin + E_pot)/dt = Σ ẋ (F − F_fr) + ẏ_o F_g, checked pointwise with
//!    the exact time derivative (dual numbers along the state derivative).

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::sim::{Dopri5, System};
use cohydra_core::{Plant, Result};
use nalgebra::Vector3;
use num_dual::Dual64;

struct Closed<'a>(&'a Plant);

impl System for Closed<'_> {
    fn dim(&self) -> usize {
        self.0.n_states()
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.0.derivative(y, &vec![0.0; self.0.n_cyl()], dy)
    }
}

fn total_energy(p: &Plant, x: &[f64], x0: &[f64]) -> (f64, f64) {
    let (k, u) = p.mechanical_energy_t(x).unwrap();
    (k + u, k + u + p.oil_energy(x, x0).unwrap())
}

fn conservation_run(p: &Plant, pose: Vector3<f64>, vel: Vector3<f64>) {
    let mut x = p.static_state(&pose, &Vector3::zeros(), false).unwrap();
    x[3..6].copy_from_slice(vel.as_slice());
    let x0 = x.clone();
    let (mech0, tot0) = total_energy(p, &x, &x0);
    let mut dp = Dopri5::dopri5(x.len(), 1e-11, 1e-9, 1e-3);
    let (mut max_drift, mut max_mech_change) = (0.0f64, 0.0f64);
    let nc = p.n_cyl();
    let band = p.hydraulics.p_cav + p.hydraulics.cav_band;
    for k in 0..500 {
        dp.integrate(&Closed(p), k as f64 * 1e-3, (k + 1) as f64 * 1e-3, &mut x).unwrap();
        // the oil-spring energy needs a constant β: stay in the normal pressure region
        for c in 0..(2 * nc) {
            assert!(x[6 + c] > band && x[6 + c] < p.hydraulics.p_relief, "left the normal region: {}", x[6 + c]);
        }
        let (mech, tot) = total_energy(p, &x, &x0);
        max_drift = max_drift.max((tot - tot0).abs());
        max_mech_change = max_mech_change.max((mech - mech0).abs());
    }
    let kin0 = p.mechanical_energy_t(&x0).unwrap().0;
    // Drift bound: the integrator tolerance (rtol 1e-11) over 500 ms; 1e-6 of the initial
    // kinetic energy is far above it and far below the energy exchanged with the oil.
    assert!(max_drift < 1e-6 * kin0, "drift {max_drift} J of E_kin0 = {kin0} J");
    // and the exchange with the oil is real: mechanical energy alone changes by far more
    assert!(max_mech_change > 1e3 * max_drift, "mechanical change {max_mech_change} J");
}

#[test]
fn closed_valves_conserve_kinetic_potential_and_oil_energy() {
    let p = common::free_benchmark(FrictionModel::None);
    conservation_run(&p, Vector3::new(1.15, -0.45, 0.0), Vector3::new(0.05, 0.08, -0.1));
    conservation_run(&p, Vector3::new(1.1, -0.35, 0.06), Vector3::new(-0.03, -0.05, 0.2));
}

#[test]
fn three_robots_conserve_energy_too() {
    let p = Plant::new(&cohydra_core::config::PlantConfig::from_toml_str(include_str!("../../../python/cohydra/data/magnum3.toml")).unwrap())
        .unwrap();
    let p = {
        let mut cfg = p.config.clone();
        cfg.ground.enabled = false;
        cfg.friction.model = FrictionModel::None;
        Plant::new(&cfg).unwrap()
    };
    conservation_run(&p, Vector3::new(1.15, -0.45, 0.0), Vector3::new(0.04, 0.06, -0.05));
}

/// d(E_kin + E_pot)/dt along the state derivative, exactly (dual numbers).
fn energy_rate(p: &Plant, x: &[f64], u: &[f64]) -> f64 {
    let mut dx = vec![0.0; x.len()];
    p.derivative(x, u, &mut dx).unwrap();
    let xd: Vec<Dual64> = x.iter().zip(&dx).map(|(a, b)| Dual64::new(*a, *b)).collect();
    let (k, v) = p.mechanical_energy_t(&xd).unwrap();
    (k + v).eps
}

#[test]
fn power_balance_with_everything_on() {
    let p = common::benchmark_with(|c| c.friction.model = FrictionModel::Lugre);
    let nc = p.n_cyl();
    let x_rest = p.initial_state().unwrap();
    let mut worst = 0.0f64;
    for k in 0..40 {
        let s = k as f64;
        let mut x = x_rest.clone();
        // pushed into the ground for half the cases, lifted off for the other half
        x[1] += if k % 2 == 0 { -1e-3 * (s / 40.0) } else { 0.02 };
        x[0] += 0.01 * (s * 0.37).sin();
        x[2] += 0.02 * (s * 0.91).cos();
        x[3] = 0.1 * (s * 1.3).sin();
        x[4] = 0.1 * (s * 0.7).cos();
        x[5] = 0.3 * (s * 2.1).sin();
        for c in 0..nc {
            x[6 + c] += 2e5 * ((s + c as f64) * 0.61).sin();
            x[6 + nc + c] += 2e5 * ((s + c as f64) * 0.43).cos();
            x[6 + 2 * nc + c] = 4e-3 * ((s + 2.0 * c as f64) * 0.29).sin();
        }
        let u: Vec<f64> = (0..nc).map(|c| 8.0 * ((s + c as f64) * 0.77).sin()).collect();
        let (p_act, p_ground) = p.power(&x, &u).unwrap();
        let rate = energy_rate(&p, &x, &u);
        let err = (rate - p_act - p_ground).abs() / (p_act.abs() + p_ground.abs() + 1.0);
        worst = worst.max(err);
    }
    assert!(worst < 1e-9, "relative power-balance error {worst}");
}
