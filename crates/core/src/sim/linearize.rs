//! Exact linearization of the continuous closed loop (plant + controller
//! states) by forward-mode dual numbers: column k of A = ∂f/∂y is the ε part
//! of f(y + ε e_k). The controllers' own Ḟ^d then needs a second, independent
//! dual direction (see `control::lift`).

use nalgebra::{Complex, DMatrix};
use num_dual::Dual64;

use crate::control::{Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::Plant;
use crate::sim::integrator::DualScratch;
use crate::MAX_CYL;

/// The state matrix of the closed loop at one point, with its spectrum.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// A = ∂f/∂y, y = [plant state, controller state], in SI units.
    pub a: DMatrix<f64>,
    /// Names of y's entries.
    pub names: Vec<String>,
    /// Eigenvalues of A (1/s), largest real part first.
    pub eigenvalues: Vec<Complex<f64>>,
}

/// The closed-loop right-hand side on dual numbers.
fn closed_loop_dual(plant: &Plant, controller: &dyn Controller, t: f64, y: &[Dual64], dy: &mut [Dual64]) -> Result<()> {
    let ns = plant.n_states();
    let nc = plant.n_cyl();
    let m = Measurement::for_controller(plant, t, &y[..ns], controller)?;
    let mut u = [Dual64::from(0.0); MAX_CYL];
    let (dplant, dxc) = dy.split_at_mut(ns);
    controller.update_dual(&m, &y[ns..], &mut u[..nc], dxc)?;
    for v in u[..nc].iter_mut() {
        *v = plant.hydraulics.saturate(*v);
    }
    plant.derivative_t(&y[..ns], &u[..nc], dplant)
}

/// Forward-mode Jacobian of `f` at `y` into `a` (n × n, n = `y.len()`): column k is the ε part of
/// f(y + ε e_k), one pass per column, in the buffers of `s` (nothing allocated).
pub fn forward_jacobian(y: &[f64], a: &mut DMatrix<f64>, s: &mut DualScratch, mut f: impl FnMut(&[Dual64], &mut [Dual64]) -> Result<()>) -> Result<()> {
    let n = y.len();
    for k in 0..n {
        for (i, v) in s.y.iter_mut().enumerate() {
            *v = Dual64::new(y[i], if i == k { 1.0 } else { 0.0 });
        }
        f(&s.y, &mut s.dy)?;
        for i in 0..n {
            a[(i, k)] = s.dy[i].eps;
        }
    }
    Ok(())
}

/// The plant's Jacobian ∂f/∂x at state `x` with the input `u` held (the sampled loop between two
/// samples) into `a`, unchecked.
pub fn plant_jacobian(plant: &Plant, x: &[f64], u: &[f64], a: &mut DMatrix<f64>, s: &mut DualScratch) -> Result<()> {
    let mut ud = [Dual64::from(0.0); MAX_CYL];
    for (d, v) in ud.iter_mut().zip(u) {
        *d = Dual64::from(*v);
    }
    forward_jacobian(x, a, s, |xd, dx| plant.derivative_t(xd, &ud[..u.len()], dx))
}

/// The closed-loop Jacobian A = ∂f/∂y (y = [plant state, controller state]) at (t, y) into `a`,
/// unchecked (what [`linearize`] and the rodas4 integrator in continuous mode use).
pub fn closed_loop_jacobian(plant: &Plant, controller: &dyn Controller, t: f64, y: &[f64], a: &mut DMatrix<f64>, s: &mut DualScratch) -> Result<()> {
    forward_jacobian(y, a, s, |yd, dy| closed_loop_dual(plant, controller, t, yd, dy))
}

/// Linearize the continuous closed loop at time `t` and point `y` (eigenvalues by
/// [`balanced_eigenvalues`]).
pub fn linearize(plant: &Plant, controller: &dyn Controller, t: f64, y: &[f64]) -> Result<Linearization> {
    let ns = plant.n_states();
    let n = ns + controller.n_states();
    if y.len() != n {
        return Err(Error::Shape { what: "closed-loop state".into(), got: y.len(), expected: n });
    }
    if let Some(k) = y.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "closed-loop state".into(), index: k, name: String::new(), value: y[k] });
    }
    let mut a = DMatrix::zeros(n, n);
    closed_loop_jacobian(plant, controller, t, y, &mut a, &mut DualScratch::new(n))?;
    let names = || {
        let mut names = plant.layout.names();
        names.extend(controller.state_names());
        names
    };
    if let Some(idx) = a.iter().position(|v| !v.is_finite()) {
        let (i, k) = (idx % n, idx / n);
        let nm = names();
        return Err(Error::Simulation { t, message: format!("the closed-loop Jacobian is not finite at ∂{}/∂{}", nm[i], nm[k]) });
    }
    let eigenvalues = balanced_eigenvalues(&a, y, t)?;
    Ok(Linearization { a, names: names(), eigenvalues })
}

/// Eigenvalues of A (largest real part first), computed on the balanced matrix S⁻¹AS with
/// S = diag(max(1, |y_i|)) at the point y (pressures in Pa next to positions in m otherwise cost the
/// eigen-solver its accuracy; the spectrum is the same). The Schur iteration has an iteration cap
/// (nalgebra's default has none and can cycle on these badly scaled, highly non-normal matrices);
/// it falls back to the unbalanced matrix, then reports failure instead of hanging.
pub fn balanced_eigenvalues(a: &DMatrix<f64>, y: &[f64], t: f64) -> Result<Vec<Complex<f64>>> {
    let n = a.nrows();
    let s: Vec<f64> = y.iter().map(|v| v.abs().max(1.0)).collect();
    let balanced = DMatrix::from_fn(n, n, |i, k| a[(i, k)] * s[k] / s[i]);
    let schur = |m: &DMatrix<f64>| nalgebra::linalg::Schur::try_new(m.clone(), 1e-14, 100 * n.max(10));
    let schur = schur(&balanced).or_else(|| schur(a)).ok_or_else(|| Error::Simulation {
        t,
        message: "the eigenvalue iteration did not converge for the state matrix".into(),
    })?;
    let mut eigenvalues: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    eigenvalues.sort_by(|p, q| q.re.partial_cmp(&p.re).unwrap_or(std::cmp::Ordering::Equal));
    Ok(eigenvalues)
}
