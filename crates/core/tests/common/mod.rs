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
