//! The static initial state (SPEC §2) is an equilibrium, and the benchmark is mirror-symmetric.

mod common;

use cohydra_core::config::FrictionModel;
use nalgebra::Vector3;

#[test]
fn rest_pose_joint_angles_match_the_spec() {
    let p = common::benchmark();
    let q = p.joint_angles(&Vector3::new(1.15, -0.55, 0.0), 1e-9).unwrap();
    let deg = q[0].map(f64::to_degrees);
    for (got, want) in deg.iter().zip([-58.57, 120.95, -102.39]) {
        assert!((got - want).abs() < 0.01, "{deg}");
    }
    // robot 2 is the mirror image: q^2 = −q^1
    assert!((q[1] + q[0]).norm() < 1e-12);
}

#[test]
fn static_initial_state_has_zero_derivative() {
    for model in [FrictionModel::Viscous, FrictionModel::Lugre, FrictionModel::None] {
        for ground in [true, false] {
            let p = common::benchmark_with(|c| {
                c.friction.model = model;
                c.ground.enabled = ground;
            });
            let x0 = p.initial_state().unwrap();
            let mut dx = vec![0.0; x0.len()];
            p.derivative(&x0, &vec![0.0; p.n_cyl()], &mut dx).unwrap();
            let acc = Vector3::new(dx[3], dx[4], dx[5]).norm();
            let prate = dx[6..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(acc < 1e-9, "{model:?} ground {ground}: |Ẍ| = {acc}");
            assert!(prate < 1e-6, "{model:?} ground {ground}: max |Ṗ| = {prate}");
        }
    }
}

#[test]
fn static_state_with_internal_force_is_an_equilibrium_and_shows_it() {
    let p = common::free_benchmark(FrictionModel::Viscous);
    let f_int = Vector3::new(-300.0, 20.0, 45.0);
    let x0 = p.static_state(&Vector3::new(1.2, -0.45, 0.05), &f_int, false).unwrap();
    let u = vec![0.0; p.n_cyl()];
    let o = p.outputs(&x0, &u).unwrap();
    assert!(o.xdd.norm() < 1e-9);
    assert!((o.f_int - f_int).norm() < 1e-6, "{}", o.f_int);
    // F_ext = W F_c carries the weight
    assert!((o.f_ext - Vector3::new(0.0, 80.0 * 9.81, 0.0)).norm() < 1e-6);
}

#[test]
fn ground_carries_the_weight_at_the_settled_start() {
    let p = common::benchmark();
    let x0 = p.initial_state().unwrap();
    assert!((x0[1] - (-0.55 - 80.0 * 9.81 / 1e6)).abs() < 1e-12);
    let o = p.outputs(&x0, &[0.0; 6]).unwrap();
    assert!((o.f_ground - 80.0 * 9.81).abs() < 1e-9);
    for i in 0..2 {
        assert!(o.f_c[i].norm() < 1e-6);
    }
}

#[test]
fn mirror_symmetry_gives_equal_lifting_forces() {
    let p = common::free_benchmark(FrictionModel::Viscous);
    let x0 = p.static_state(&Vector3::new(1.15, -0.45, 0.0), &Vector3::zeros(), false).unwrap();
    let o = p.outputs(&x0, &[0.0; 6]).unwrap();
    assert!((o.f_c[0][1] - o.f_c[1][1]).abs() < 1e-9);
    assert!((o.f_c[0][1] - 0.5 * 80.0 * 9.81).abs() < 1e-9);
    // and mirror-symmetric pressures: cylinder j of robot 1 equals cylinder j of robot 2
    for j in 0..3 {
        assert!((x0[6 + j] - x0[6 + 3 + j]).abs() < 1e-6);
    }
}

#[test]
fn infeasible_initial_load_is_an_error() {
    let mut cfg = cohydra_core::config::magnum();
    cfg.ground.enabled = false;
    cfg.object.mass = 5000.0;
    let err = cohydra_core::Plant::new(&cfg).unwrap_err();
    assert!(matches!(err, cohydra_core::Error::InfeasibleInitialState { .. }), "{err}");
}
