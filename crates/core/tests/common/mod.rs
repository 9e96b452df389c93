//! Shared helpers of the integration tests.
#![allow(dead_code)]

use cohydra_core::config::{magnum, FrictionModel, PlantConfig};
use cohydra_core::Plant;

/// The canonical benchmark.
pub fn benchmark() -> Plant {
    Plant::new(&magnum()).unwrap()
}

/// The benchmark with a modified configuration.
pub fn benchmark_with(f: impl FnOnce(&mut PlantConfig)) -> Plant {
    let mut cfg = magnum();
    f(&mut cfg);
    Plant::new(&cfg).unwrap()
}

/// Benchmark without ground, with the given friction model.
pub fn free_benchmark(model: FrictionModel) -> Plant {
    benchmark_with(|c| {
        c.ground.enabled = false;
        c.friction.model = model;
    })
}

/// The three-robot variant of the benchmark (`magnum3.toml`).
pub fn magnum3() -> PlantConfig {
    PlantConfig::from_toml_str(include_str!("../../../../python/cohydra/data/magnum3.toml")).unwrap()
}

/// Settings of a regulating controller with scalar gains and one target pose.
pub fn regulating_cfg(
    variant: cohydra_core::control::regulating::RegulatingVariant,
    k_p: f64,
    gamma: f64,
    k_f: f64,
    k_i: f64,
    target: [f64; 3],
) -> cohydra_core::control::regulating::RegulatingConfig {
    cohydra_core::control::regulating::RegulatingConfig::new(variant, k_p, gamma, k_f, k_i, target)
}

/// The Ch. 4 tracking controller settings of R5 (λ 50, K_p 1e4, L_p 3e3,
/// K_d = K'_d 700, Ch. 6 K_F / Γ_F / Γ_θ / Γ_φ, estimates ≥ 50 % off).
pub fn tracking_cfg(reference: cohydra_core::control::trajectory::ReferenceConfig) -> cohydra_core::control::tracking::TrackingConfig {
    cohydra_core::control::tracking::TrackingConfig::chapter4(reference)
}

/// The R5 point-to-point reference: 0.3 m up from (1.15, −0.55, 0) at 0.15 m/s, 0.6 m/s².
pub fn ptp_reference() -> cohydra_core::control::trajectory::ReferenceConfig {
    cohydra_core::control::trajectory::ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 }
}

/// Continuous-mode options: dopri5 with the given tolerances, 1 ms period, every sample recorded.
pub fn continuous(duration: f64, rtol: f64, atol: f64, record_every: usize) -> cohydra_core::sim::SimOptions {
    cohydra_core::sim::SimOptions {
        duration,
        period: 1e-3,
        integrator: cohydra_core::sim::IntegratorKind::Dopri5 { rtol, atol, h_max: 1e-3 },
        record_every,
        mode: cohydra_core::sim::Mode::Continuous,
        xc_method: Default::default(),
    }
}

/// Row `k` of a row-major array of width `w`.
pub fn row(v: &[f64], k: usize, w: usize) -> &[f64] {
    &v[k * w..(k + 1) * w]
}
