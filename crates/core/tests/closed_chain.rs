//! Structural properties of the reduced dynamics M, D, G (Properties 2.9–2.11)
//! and of the contact forces, at random states inside the workspace.

mod common;

use cohydra_core::config::FrictionModel;
use cohydra_core::model::{ChainForce, RobotTerms, TermsNeed};
use cohydra_core::MAX_ROBOTS;
use cohydra_core::Plant;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn pose_strategy() -> impl Strategy<Value = (Vector3<f64>, Vector3<f64>)> {
    (1.0f64..1.3, -0.55f64..-0.2, -0.12f64..0.12, -0.5f64..0.5, -0.5f64..0.5, -1.0f64..1.0)
        .prop_map(|(x, y, p, vx, vy, w)| (Vector3::new(x, y, p), Vector3::new(vx, vy, w)))
}

fn reachable(plant: &Plant, pose: &Vector3<f64>) -> bool {
    plant.joint_angles(pose, 0.0).is_ok()
}

fn m_of(plant: &Plant, pose: &Vector3<f64>) -> Matrix3<f64> {
    plant.chain(pose, &Vector3::zeros()).unwrap().m
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn m_is_symmetric_positive_definite((pose, _v) in pose_strategy()) {
        let p = common::benchmark();
        prop_assume!(reachable(&p, &pose));
        let m = m_of(&p, &pose);
        prop_assert!((m - m.transpose()).norm() <= 1e-12 * m.norm());
        let eig = m.symmetric_eigenvalues();
        prop_assert!(eig.min() > 0.0, "eigenvalues {}", eig);
    }

    #[test]
    fn mdot_minus_2d_is_skew((pose, v) in pose_strategy()) {
        // Ṁ by a central finite difference along Ẋ (h = 1e-6 s, error O(h²) ≈ 1e-10 relative)
        let p = common::benchmark();
        prop_assume!(reachable(&p, &(pose + v * 1e-5)) && reachable(&p, &(pose - v * 1e-5)) && reachable(&p, &pose));
        let h = 1e-6;
        let mdot = (m_of(&p, &(pose + v * h)) - m_of(&p, &(pose - v * h))) / (2.0 * h);
        let d = p.d_matrix(&pose, &v).unwrap();
        let s = mdot - d * 2.0;
        let scale = mdot.norm() + d.norm();
        prop_assert!((s + s.transpose()).norm() <= 1e-6 * scale + 1e-9, "Ṁ−2D not skew: {}", s + s.transpose());
    }

    #[test]
    fn d_is_symmetric_in_its_velocity_arguments((pose, y) in pose_strategy(), zz in prop::array::uniform3(-1.0f64..1.0)) {
        // Property 2.11: D(X, y) z = D(X, z) y
        let p = common::benchmark();
        prop_assume!(reachable(&p, &pose));
        let z = Vector3::from(zz);
        let a = p.d_matrix(&pose, &y).unwrap() * z;
        let b = p.d_matrix(&pose, &z).unwrap() * y;
        prop_assert!((a - b).norm() <= 1e-9 * (a.norm() + b.norm()) + 1e-12);
    }

    #[test]
    fn d_matrix_times_velocity_is_the_fast_path((pose, v) in pose_strategy()) {
        let p = common::benchmark();
        prop_assume!(reachable(&p, &pose));
        let d = p.d_matrix(&pose, &v).unwrap();
        let fast = p.chain(&pose, &v).unwrap().d_xd;
        prop_assert!((d * v - fast).norm() <= 1e-10 * fast.norm() + 1e-12);
    }

    #[test]
    fn terms_need_computes_what_it_asks_and_nan_for_the_rest((pose, v) in pose_strategy()) {
        // the kinematic terms are the same bits whatever is asked; what is not asked for is NaN
        let p = common::benchmark();
        prop_assume!(reachable(&p, &pose));
        let all = p.robot_terms(&pose, &v).unwrap();
        for need in [TermsNeed::ALL, TermsNeed::RATES, TermsNeed::KINEMATICS] {
            let mut t = [RobotTerms::zeros(); MAX_ROBOTS];
            p.robot_terms_into(&pose, &v, need, &mut t).unwrap();
            for i in 0..p.n_robots() {
                let (a, b) = (&all[i], &t[i]);
                prop_assert!(a.j == b.j && a.j_inv == b.j_inv && a.a == b.a && a.qd == b.qd && a.r == b.r && a.trig == b.trig && a.link_trig == b.link_trig && a.xp == b.xp && a.jbar == b.jbar, "{need:?}: kinematics differ");
                prop_assert_eq!(need.angles, b.q == a.q);
                prop_assert!(need.angles || b.q.iter().all(|x| x.is_nan()));
                let dynamics = [b.h.as_slice(), b.c_qd.as_slice(), b.g.as_slice(), b.adot_xd.as_slice()].concat();
                let expected = [a.h.as_slice(), a.c_qd.as_slice(), a.g.as_slice(), a.adot_xd.as_slice()].concat();
                if need.dynamics {
                    prop_assert_eq!(dynamics, expected);
                } else {
                    prop_assert!(dynamics.iter().all(|x| x.is_nan()), "{need:?}: {dynamics:?}");
                }
            }
        }
    }

    #[test]
    fn a_dot_times_is_the_matrix_product((pose, w) in pose_strategy(), v in prop::array::uniform3(-1.0f64..1.0)) {
        // Ȧ(w) v without Ȧ, against the matrix (itself checked by Property 2.10 above)
        let p = common::benchmark();
        prop_assume!(reachable(&p, &pose));
        let v = Vector3::from(v);
        let terms = p.robot_terms(&pose, &w).unwrap();
        for (i, t) in terms[..p.n_robots()].iter().enumerate() {
            let arm = &p.robots[i].arm;
            let full = t.a_dot(arm, &w) * v;
            let fast = t.a_dot_times(arm, &(t.a * w), w[2], &v, &(t.a * v));
            prop_assert!((full - fast).norm() <= 1e-12 * (1.0 + full.norm()), "robot {i}: {full} vs {fast}");
        }
    }

    #[test]
    fn chain_force_is_the_chain_terms_with_the_torques((pose, v) in pose_strategy(), tau in prop::array::uniform6(-500.0f64..500.0), f_ext in prop::array::uniform3(-100.0f64..100.0)) {
        // ChainForce (the plant's one product with Aᵀ a robot) against ChainTerms' separate sums
        let p = common::benchmark();
        prop_assume!(reachable(&p, &pose));
        let terms = p.robot_terms(&pose, &v).unwrap();
        let f_ext = Vector3::from(f_ext);
        let mut force = ChainForce::object(p.object.mass_matrix(), p.object.gravity(), &f_ext);
        let mut gen = f_ext;
        for (i, t) in terms[..p.n_robots()].iter().enumerate() {
            let tau_i = Vector3::new(tau[3 * i], tau[3 * i + 1], tau[3 * i + 2]);
            force.add(t, &tau_i);
            gen += t.a.transpose() * tau_i;
        }
        let chain = p.chain(&pose, &v).unwrap();
        let f = gen - chain.d_xd - chain.g;
        prop_assert!((force.m - chain.m).norm() <= 1e-12 * chain.m.norm(), "{} vs {}", force.m, chain.m);
        prop_assert_eq!(force.m, force.m.transpose());
        prop_assert!((force.f - f).norm() <= 1e-12 * (1.0 + gen.norm() + chain.d_xd.norm() + chain.g.norm()), "{} vs {}", force.f, f);
    }

    #[test]
    fn contact_forces_satisfy_the_object_equation((pose, v) in pose_strategy(), pin in prop::array::uniform6(1.0e6f64..6.0e6), pout in prop::array::uniform6(1.0e6f64..6.0e6)) {
        // W F_c = M_o Ẍ + G_o − F_ground: the object's own Newton–Euler equation (2.11),
        // an independent check of F_c = J⁻ᵀ(T − H q̈ − C q̇ − G) and of Ẍ.
        let p = common::benchmark_with(|c| c.friction.model = FrictionModel::Lugre);
        prop_assume!(reachable(&p, &pose));
        let mut x = vec![0.0; p.n_states()];
        x[..3].copy_from_slice(pose.as_slice());
        x[3..6].copy_from_slice(v.as_slice());
        x[6..12].copy_from_slice(&pin);
        x[12..18].copy_from_slice(&pout);
        for k in 0..6 { x[18 + k] = 1e-3 * (k as f64 - 2.5); }
        let o = p.outputs(&x, &[0.0; 6]).unwrap();
        let rhs = Vector3::new(80.0 * o.xdd[0], 80.0 * o.xdd[1] + 80.0 * 9.81 - o.f_ground, p.object.inertia * o.xdd[2]);
        prop_assert!((o.f_ext - rhs).norm() <= 1e-8 * rhs.norm() + 1e-8, "{} vs {}", o.f_ext, rhs);
    }
}

#[test]
fn q_ddot_is_the_time_derivative_of_q_dot() {
    // the corrected (2.9): q̈ = A Ẍ + Ȧ Ẋ, checked against a finite difference of q̇ = A(X) Ẋ
    // along the actual motion X(t + h) ≈ X + h Ẋ + ½h² Ẍ.
    let p = common::free_benchmark(FrictionModel::Viscous);
    let mut x = p.static_state(&Vector3::new(1.12, -0.4, 0.05), &Vector3::new(100.0, 0.0, 20.0), false).unwrap();
    x[3] = 0.2;
    x[4] = -0.1;
    x[5] = 0.4;
    x[6] += 3e5; // unbalance so that Ẍ ≠ 0
    let u = [0.0; 6];
    let o = p.outputs(&x, &u).unwrap();
    let h = 1e-6;
    let qd_at = |s: f64| {
        let pose = Vector3::new(x[0], x[1], x[2]) + Vector3::new(x[3], x[4], x[5]) * s + o.xdd * (0.5 * s * s);
        let vel = Vector3::new(x[3], x[4], x[5]) + o.xdd * s;
        p.robot_terms(&pose, &vel).unwrap()
    };
    let (tp, tm) = (qd_at(h), qd_at(-h));
    for i in 0..2 {
        let fd = (tp[i].qd - tm[i].qd) / (2.0 * h);
        assert!((fd - o.qdd[i]).norm() < 1e-5 * o.qdd[i].norm().max(1.0), "robot {i}: {fd} vs {}", o.qdd[i]);
    }
}
