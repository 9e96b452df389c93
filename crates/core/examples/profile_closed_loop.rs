//! One closed-loop right-hand side of R15 (2 robots, LuGre, DSC), repeated, for instruction counts
//! (the continuous-mode loop calls it at every stage):
//!
//! ```text
//! cargo build --release --example profile_closed_loop
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/profile_closed_loop one 20000
//! ```
//!
//! `WHAT` is `one` (the plant's one pass, `PlantModel::measured_derivative`, measuring what the DSC
//! reads: `Needs::of`), `one-angles` (the same with the joint angles measured too, the one factor
//! `needs_joint_angles` changes), `two` (measure, then `Plant::derivative_t`: the robot terms twice)
//! or `none` (the set-up alone, to subtract). It prints the wall time per repetition; under
//! callgrind, (total − `none`'s total) / N is the instruction count of one repetition. Unlike
//! `profile_rhs` it uses the current API only, so it does not build against a baseline checkout.

use std::hint::black_box;
use std::time::Instant;

use cohydra_core::config::{magnum, FrictionModel};
use cohydra_core::control::dsc::{Dsc, DscConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement, Needs};
use cohydra_core::model::PlantModel;
use cohydra_core::Plant;
use nalgebra::Vector3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("one", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);

    // the set-up of profile_rhs: magnum, ground off, a moving, loaded state; R15's DSC
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.friction.model = FrictionModel::Lugre;
    let p = Plant::new(&cfg).unwrap();
    let mut x = p.static_state(&Vector3::new(1.15, -0.45, 0.02), &Vector3::new(50.0, 0.0, 10.0), false).unwrap();
    x[3] = 0.05;
    x[4] = 0.1;
    x[5] = -0.05;
    let sine = ReferenceConfig::Sine { center: [1.15, -0.40, 0.0], axis: [0.0, 1.0, 0.0], amplitudes: vec![0.1, 0.02], frequencies: vec![0.2, 1.0], periods: vec![2.0, 5.0] };
    let ctrl = Dsc::new(&cfg, DscConfig::chapter7(sine)).unwrap();
    let needs = Needs::of(&ctrl);
    let with_angles = Needs { angles: true, ..needs };
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&Measurement::measure_plant(&p, 0.3, &x, with_angles).unwrap(), &mut xc).unwrap();
    let (mut u, mut dxc, mut dx) = ([0.0; 6], vec![0.0; xc.len()], vec![0.0; x.len()]);
    let mut law = |m: &Measurement, u: &mut [f64]| ctrl.update(m, &xc, u, &mut dxc);

    let start = Instant::now();
    for _ in 0..n {
        match what {
            "none" => break,
            "one" => p.measured_derivative(0.3, black_box(&x), needs, &mut u, &mut law, &mut dx).unwrap(),
            "one-angles" => p.measured_derivative(0.3, black_box(&x), with_angles, &mut u, &mut law, &mut dx).unwrap(),
            "two" => {
                let m = Measurement::measure_plant(&p, 0.3, black_box(&x), needs).unwrap();
                law(&m, &mut u).unwrap();
                p.derivative_t(&x, &u, &mut dx).unwrap();
            }
            other => panic!("unknown case {other:?}: one, one-angles, two or none"),
        }
    }
    black_box(&dx);
    println!("{what}: {n} repetitions, {:.3} µs each", start.elapsed().as_secs_f64() / n as f64 * 1e6);
}
