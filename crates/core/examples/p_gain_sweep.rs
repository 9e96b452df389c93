//! Sweep the proportional baseline gain on the canonical lift and print the
//! final error, peak internal force and whether the run stayed bounded.
//! `cargo run --release --example p_gain_sweep`

use cohydra_core::config::magnum;
use cohydra_core::control::Proportional;
use cohydra_core::sim::{simulate, IntegratorKind, SimOptions};
use cohydra_core::Plant;
use nalgebra::Vector3;

fn main() {
    let plant = Plant::new(&magnum()).unwrap();
    let x0 = plant.initial_state().unwrap();
    let target = Vector3::new(1.15, -0.35, 0.0);
    for gain in [50.0, 100.0, 200.0, 400.0, 800.0, 1000.0, 1500.0, 2000.0] {
        let ctrl = Proportional::new(&plant, gain, target).unwrap();
        let opts = SimOptions { duration: 4.0, period: 1e-3, integrator: IntegratorKind::Rk4 { dt: 1e-4 }, record_every: 10, mode: Default::default(), xc_method: Default::default(), limits: Default::default() };
        let t0 = std::time::Instant::now();
        match simulate(&plant, &ctrl, &x0, &opts, &mut |_| true) {
            Ok(tr) => {
                let nt = tr.len();
                let ns = tr.n_states;
                let last = &tr.state[(nt - 1) * ns..nt * ns];
                let e = ((target[0] - last[0]).powi(2) + (target[1] - last[1]).powi(2)).sqrt();
                let fint_max = (0..nt).map(|r| tr.f_int[3 * r].abs()).fold(0.0, f64::max);
                let fint_end = &tr.f_int[3 * (nt - 1)..3 * nt];
                let v_end = (last[3].powi(2) + last[4].powi(2)).sqrt();
                println!("gain {gain:6}: |e|_end {e:.5} m, |v|_end {v_end:.2e}, F_int_end ({:.0}, {:.0}, {:.0}), max|F_int,x| {fint_max:.0} N, wall {:.2}s",
                    fint_end[0], fint_end[1], fint_end[2], t0.elapsed().as_secs_f64());
            }
            Err(e) => println!("gain {gain}: {e}"),
        }
    }
}
