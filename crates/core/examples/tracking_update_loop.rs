//! Call the tracking controller's update in a loop (for profilers).
use cohydra_core::config::magnum;
use cohydra_core::control::tracking::{Tracking, TrackingConfig};
use cohydra_core::control::trajectory::ReferenceConfig;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::Plant;
use nalgebra::Vector3;
fn main() {
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    let p = Plant::new(&cfg).unwrap();
    let mut x = p.static_state(&Vector3::new(1.15, -0.45, 0.02), &Vector3::new(50.0, 0.0, 10.0), false).unwrap();
    x[4] = 0.1;
    let tc = TrackingConfig::chapter4(ReferenceConfig::Ptp { start: [1.15, -0.55, 0.0], delta: [0.0, 0.3, 0.0], v_max: 0.15, a_max: 0.6, t0: 0.0 });
    let ctrl = Tracking::new(&cfg, tc).unwrap();
    let m = Measurement::from_plant(&p, 0.3, &x, false).unwrap();
    let mut xc = vec![0.0; ctrl.n_states()];
    ctrl.init_state(&m, &mut xc).unwrap();
    let mut dxc = vec![0.0; xc.len()];
    let mut u = [0.0; 6];
    let mut acc = 0.0;
    for _ in 0..20000 {
        ctrl.update(std::hint::black_box(&m), &xc, &mut u, &mut dxc).unwrap();
        acc += u[0];
    }
    println!("{acc}");
}
