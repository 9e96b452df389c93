//! The measurement's dynamics (Ẍ for 6.1, F_c for force feedback) come from
//! one evaluation of the robot terms; they must equal the plant's own
//! derivative and outputs at any state.

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::control::Measurement;
use nalgebra::Vector3;

#[test]
fn measured_acceleration_and_contact_forces_equal_the_plant_outputs() {
    let plant = common::benchmark_with(|c| {
        c.friction.model = FrictionModel::Lugre;
        c.ground.enabled = false;
    });
    let nc = plant.n_cyl();
    let l = plant.layout;
    for (k, (pose, vel)) in [
        (Vector3::new(1.15, -0.55, 0.0), Vector3::new(0.05, -0.1, 0.2)),
        (Vector3::new(1.15, -0.40, 0.0), Vector3::new(-0.02, 0.3, -0.1)),
    ]
    .into_iter()
    .enumerate()
    {
        let mut x = plant.static_state(&pose, &Vector3::zeros(), false).unwrap();
        x[3..6].copy_from_slice(vel.as_slice());
        for i in 0..nc {
            x[l.p_in() + i] += 1e5 * (i as f64 + k as f64).sin();
            x[l.z() + i] = 1e-3 * (i as f64 - 2.5);
        }
        let u = vec![0.0; nc];
        let o = plant.outputs(&x, &u).unwrap();
        let mut m = Measurement::from_plant(&plant, 0.0, &x, true).unwrap();
        m.acc = Some(plant.acceleration_t(&x).unwrap());
        let fc = m.f_c.unwrap();
        for i in 0..plant.n_robots() {
            assert!((fc[i] - o.f_c[i]).norm() <= 1e-9 * o.f_c[i].norm().max(1.0), "robot {i}: {} vs {}", fc[i], o.f_c[i]);
        }
        assert!((m.acc.unwrap() - o.xdd).norm() <= 1e-12 * o.xdd.norm().max(1.0));
    }
}
