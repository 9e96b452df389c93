//! Linearize R1t/R1 at the lifted static equilibrium (development aid).
use cohydra_core::config::magnum;
use cohydra_core::control::regulating::{Regulating, RegulatingConfig, RegulatingVariant};
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::linearize;
use cohydra_core::Plant;
use nalgebra::Vector3;

fn main() {
    let cfg = magnum();
    let plant = Plant::new(&cfg).unwrap();
    for (kp, gamma, kf, ki) in [(8.0, 0.01, 40.0, 5.0), (50.0, 1e-4, 10.0, 1.0)] {
        let mut rc = RegulatingConfig::new(RegulatingVariant::Payload, kp, gamma, kf, ki, [1.15, -0.35, 0.0]);
        rc.g_hat0 = [0.0, 784.8, 0.0];
        let ctrl = Regulating::new(&cfg, rc).unwrap();
        let x = plant.static_state(&Vector3::new(1.15, -0.35, 0.0), &Vector3::zeros(), false).unwrap();
        let m = Measurement::from_plant(&plant, 0.0, &x, false).unwrap();
        let mut y = x.clone();
        let mut xc = vec![0.0; ctrl.n_states()];
        ctrl.init_state(&m, &mut xc).unwrap();
        y.extend(xc);
        let lin = linearize(&plant, &ctrl, 1.0, &y).unwrap();
        println!("Kp {kp} Γ {gamma} KF {kf} KI {ki}: {:?}", lin.eigenvalues.iter().take(6).map(|c| format!("{:.3}{:+.3}j", c.re, c.im)).collect::<Vec<_>>());
    }
}
