//! Linear models with inputs and outputs at one point, for control design:
//!
//! δẏ = A δy + B δw,   δz = C δy + D δw,
//!
//! with y the state (the plant's, or the closed loop's [plant state, controller state]), w the
//! named inputs (valve voltages, an external wrench on the object, a closed loop's reference shift)
//! and z the named outputs (pose,
//! velocity, piston positions, chamber pressures, internal force (2.13), applied valve voltages).
//! All four matrices come from one forward-mode dual pass per column of [y; w] through the same
//! evaluation the simulation uses (exact, no finite differences).
//!
//! At u = 0 (a plant held by closed valves, a regulated closed loop at rest) the valve flow law has
//! a kink: which orifice opens depends on sgn u ((2.22)–(2.23)). [`ValveSide`] picks the one-sided
//! Jacobian, or their mean, which is what small oscillations through u = 0 see.

use nalgebra::{Complex, DMatrix, Vector3};
use num_dual::Dual64;
use serde::{Deserialize, Serialize};

use crate::control::{Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::{Plant, PlantEval};
use crate::sim::linearize::balanced_eigenvalues;
use crate::MAX_CYL;

/// An input channel of a linear model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinInput {
    /// Valve voltages u_k (V), one per cylinder; in a closed loop added to the controller's output
    /// before the saturation (an input disturbance).
    Valves,
    /// External wrench (F_x, F_y, M_z) on the object at its centre (N, N, N m, world axes).
    Wrench,
    /// A shift δ of the reference pose (m, m, rad) that every controller follows
    /// ([`Measurement::x_d_offset`]); closed loops only.
    Reference,
}

impl LinInput {
    /// Every input group, in the order of their columns.
    pub const ALL: [LinInput; 3] = [LinInput::Valves, LinInput::Wrench, LinInput::Reference];
}

/// An output channel of a linear model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinOutput {
    /// Object pose (x_o, y_o, ψ_o) (m, m, rad).
    Pose,
    /// Object velocity (m/s, m/s, rad/s).
    Velocity,
    /// Piston positions x_k (m).
    Pistons,
    /// Chamber pressures p_in[k] then p_out[k] (Pa).
    Pressures,
    /// Internal force F_int = V⁺ (I − W†W) F_c (2.13) (N, N, N m).
    InternalForce,
    /// Applied (saturated) valve voltages (V).
    Valves,
}

impl LinOutput {
    /// Every output group.
    pub const ALL: [LinOutput; 6] = [LinOutput::Pose, LinOutput::Velocity, LinOutput::Pistons, LinOutput::Pressures, LinOutput::InternalForce, LinOutput::Valves];
}

/// Which side of u = 0 the valve's flow law is differentiated on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ValveSide {
    /// The u ≥ 0 side (supply to the inlet chamber).
    Positive,
    /// The u < 0 side.
    Negative,
    /// The mean of the two one-sided Jacobians (a central difference through u = 0).
    #[default]
    Mean,
}

/// A linear model δẏ = A δy + B δw, δz = C δy + D δw with named signals (SI units).
#[derive(Debug, Clone)]
pub struct LinearModel {
    /// State matrix (n × n).
    pub a: DMatrix<f64>,
    /// Input matrix (n × m).
    pub b: DMatrix<f64>,
    /// Output matrix (p × n).
    pub c: DMatrix<f64>,
    /// Feedthrough matrix (p × m).
    pub d: DMatrix<f64>,
    /// Names of the states.
    pub states: Vec<String>,
    /// Names of the inputs.
    pub inputs: Vec<String>,
    /// Names of the outputs.
    pub outputs: Vec<String>,
    /// Eigenvalues of A (1/s), largest real part first ([`balanced_eigenvalues`]).
    pub eigenvalues: Vec<Complex<f64>>,
}

/// Number of scalar signals of an input channel.
fn input_len(plant: &Plant, w: LinInput) -> usize {
    match w {
        LinInput::Valves => plant.n_cyl(),
        LinInput::Wrench | LinInput::Reference => 3,
    }
}

/// Names of an input channel's signals.
fn input_names(plant: &Plant, w: LinInput) -> Vec<String> {
    match w {
        LinInput::Valves => (0..plant.n_cyl()).map(|k| format!("u[{k}]")).collect(),
        LinInput::Wrench => ["F_ext_x", "F_ext_y", "M_ext_z"].map(String::from).to_vec(),
        LinInput::Reference => ["dx_d", "dy_d", "dpsi_d"].map(String::from).to_vec(),
    }
}

/// Number of scalar signals of an output channel.
fn output_len(plant: &Plant, z: LinOutput) -> usize {
    match z {
        LinOutput::Pose | LinOutput::Velocity | LinOutput::InternalForce => 3,
        LinOutput::Pistons | LinOutput::Valves => plant.n_cyl(),
        LinOutput::Pressures => 2 * plant.n_cyl(),
    }
}

/// Names of an output channel's signals.
fn output_names(plant: &Plant, z: LinOutput) -> Vec<String> {
    let nc = plant.n_cyl();
    let per = |blk: &str| (0..nc).map(|k| format!("{blk}[{k}]")).collect::<Vec<_>>();
    match z {
        LinOutput::Pose => ["x_o", "y_o", "psi_o"].map(String::from).to_vec(),
        LinOutput::Velocity => ["xdot_o", "ydot_o", "psidot_o"].map(String::from).to_vec(),
        LinOutput::Pistons => per("x_piston"),
        LinOutput::Pressures => [per("p_in"), per("p_out")].concat(),
        LinOutput::InternalForce => ["F_int_x", "F_int_y", "M_int_z"].map(String::from).to_vec(),
        LinOutput::Valves => per("u_sat"),
    }
}

/// The inputs w split into the valve offset δu, the wrench and the reference shift.
fn split_inputs(plant: &Plant, inputs: &[LinInput], w: &[Dual64]) -> ([Dual64; MAX_CYL], Vector3<Dual64>, Vector3<Dual64>) {
    let mut du = [Dual64::from(0.0); MAX_CYL];
    let mut f_ext = Vector3::zeros();
    let mut shift = Vector3::zeros();
    let mut at = 0;
    for &inp in inputs {
        match inp {
            LinInput::Valves => {
                for (k, d) in du.iter_mut().enumerate().take(plant.n_cyl()) {
                    *d += w[at + k];
                }
            }
            LinInput::Wrench => {
                for i in 0..3 {
                    f_ext[i] += w[at + i];
                }
            }
            LinInput::Reference => {
                for i in 0..3 {
                    shift[i] += w[at + i];
                }
            }
        }
        at += input_len(plant, inp);
    }
    (du, f_ext, shift)
}

/// The outputs `z` from an evaluation `ev` at plant state `x` with applied valve voltages `u`.
fn write_outputs(plant: &Plant, outputs: &[LinOutput], x: &[Dual64], u: &[Dual64], ev: &PlantEval<Dual64>, z: &mut [Dual64]) {
    let (nc, l) = (plant.n_cyl(), plant.layout);
    let mut at = 0;
    for &out in outputs {
        match out {
            LinOutput::Pose => z[at..at + 3].copy_from_slice(&x[..3]),
            LinOutput::Velocity => z[at..at + 3].copy_from_slice(&x[3..6]),
            LinOutput::Pistons => {
                for k in 0..nc {
                    z[at + k] = ev.terms[k / 3].xp[k % 3];
                }
            }
            LinOutput::Pressures => {
                z[at..at + nc].copy_from_slice(&x[l.p_in()..l.p_in() + nc]);
                z[at + nc..at + 2 * nc].copy_from_slice(&x[l.p_out()..l.p_out() + nc]);
            }
            LinOutput::InternalForce => {
                let f = plant.internal_force_of(&ev.terms, &plant.contact_forces_from(ev));
                z[at..at + 3].copy_from_slice(f.as_slice());
            }
            LinOutput::Valves => z[at..at + nc].copy_from_slice(&u[..nc]),
        }
        at += output_len(plant, out);
    }
}

/// Where a linear model is taken: the plant alone with its input held, or a closed loop.
enum Point<'a> {
    Plant { u: &'a [f64] },
    Loop { controller: &'a dyn Controller, t: f64 },
}

/// What a linear model is asked of: the plant, the point's kind, the input and output groups.
struct Request<'a> {
    plant: &'a Plant,
    point: Point<'a>,
    inputs: &'a [LinInput],
    outputs: &'a [LinOutput],
}

/// One evaluation on dual numbers: ẏ into `dy`, the outputs into `z`. `offset` is the valve side's
/// input offset (−1e-300 V selects u < 0 at u = 0).
fn evaluate(req: &Request, y: &[Dual64], w: &[Dual64], offset: f64, dy: &mut [Dual64], z: &mut [Dual64]) -> Result<()> {
    let Request { plant, point, inputs, outputs } = req;
    let (ns, nc) = (plant.n_states(), plant.n_cyl());
    let (du, f_ext, shift) = split_inputs(plant, inputs, w);
    let x = &y[..ns];
    let mut ev = PlantEval::zeros();
    plant.evaluate_wrench_into(x, &f_ext, &mut ev)?;
    let mut u = [Dual64::from(0.0); MAX_CYL];
    let (dplant, dxc) = dy.split_at_mut(ns);
    match point {
        Point::Plant { u: u0 } => {
            for k in 0..nc {
                u[k] = Dual64::from(u0[k]);
            }
        }
        Point::Loop { controller, t } => {
            let mut m = Measurement::from_eval(plant, *t, x, &ev, controller.needs_contact_forces(), controller.needs_acceleration());
            m.x_d_offset = shift;
            controller.update_dual(&m, &y[ns..], &mut u[..nc], dxc)?;
        }
    }
    for k in 0..nc {
        u[k] = plant.hydraulics.saturate(u[k] + du[k] + offset);
    }
    plant.derivative_from(x, &u[..nc], &ev, dplant);
    write_outputs(plant, outputs, x, &u, &ev, z);
    Ok(())
}

/// The Jacobian of [ẏ; z] with respect to [y; w] at (y, w = 0) for one valve side (m inputs, p outputs).
fn jacobian(req: &Request, y: &[f64], (m, p): (usize, usize), offset: f64) -> Result<DMatrix<f64>> {
    let n = y.len();
    let mut jac = DMatrix::zeros(n + p, n + m);
    let mut yd = vec![Dual64::from(0.0); n];
    let mut wd = vec![Dual64::from(0.0); m];
    let (mut dy, mut z) = (vec![Dual64::from(0.0); n], vec![Dual64::from(0.0); p]);
    for col in 0..n + m {
        for (i, v) in yd.iter_mut().enumerate() {
            *v = Dual64::new(y[i], if i == col { 1.0 } else { 0.0 });
        }
        for (i, v) in wd.iter_mut().enumerate() {
            *v = Dual64::new(0.0, if n + i == col { 1.0 } else { 0.0 });
        }
        evaluate(req, &yd, &wd, offset, &mut dy, &mut z)?;
        for i in 0..n {
            jac[(i, col)] = dy[i].eps;
        }
        for i in 0..p {
            jac[(n + i, col)] = z[i].eps;
        }
    }
    Ok(jac)
}

/// The linear model at `y` (checked: length and finiteness), the valve side as asked.
fn linear_model(plant: &Plant, point: Point, states: Vec<String>, y: &[f64], inputs: &[LinInput], outputs: &[LinOutput], side: ValveSide) -> Result<LinearModel> {
    let n = states.len();
    if y.len() != n {
        return Err(Error::Shape { what: "linearization point".into(), got: y.len(), expected: n });
    }
    if let Some(k) = y.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "linearization point".into(), index: k, name: states[k].clone(), value: y[k] });
    }
    let in_names: Vec<String> = inputs.iter().flat_map(|&w| input_names(plant, w)).collect();
    let out_names: Vec<String> = outputs.iter().flat_map(|&z| output_names(plant, z)).collect();
    let (m, p) = (in_names.len(), out_names.len());
    let req = Request { plant, point, inputs, outputs };
    let jac = match side {
        ValveSide::Positive => jacobian(&req, y, (m, p), 0.0)?,
        ValveSide::Negative => jacobian(&req, y, (m, p), -1e-300)?,
        ValveSide::Mean => (jacobian(&req, y, (m, p), 0.0)? + jacobian(&req, y, (m, p), -1e-300)?) * 0.5,
    };
    if let Some(idx) = jac.iter().position(|v| !v.is_finite()) {
        let (i, k) = (idx % (n + p), idx / (n + p));
        let row = if i < n { format!("d{}/dt", states[i]) } else { out_names[i - n].clone() };
        let col = if k < n { states[k].clone() } else { in_names[k - n].clone() };
        return Err(Error::Simulation { t: f64::NAN, message: format!("the linear model is not finite at ∂{row}/∂{col}") });
    }
    let a = jac.view((0, 0), (n, n)).into_owned();
    let eigenvalues = balanced_eigenvalues(&a, y, f64::NAN)?;
    Ok(LinearModel {
        a,
        b: jac.view((0, n), (n, m)).into_owned(),
        c: jac.view((n, 0), (p, n)).into_owned(),
        d: jac.view((n, n), (p, m)).into_owned(),
        states,
        inputs: in_names,
        outputs: out_names,
        eigenvalues,
    })
}

/// The plant's linear model at state `x` with the valve voltages `u` held (checked lengths and
/// finiteness): A = ∂f/∂x, B = ∂f/∂w, C = ∂h/∂x, D = ∂h/∂w.
pub fn plant_linear_model(plant: &Plant, x: &[f64], u: &[f64], inputs: &[LinInput], outputs: &[LinOutput], side: ValveSide) -> Result<LinearModel> {
    plant.check_inputs(x, u)?;
    if inputs.contains(&LinInput::Reference) {
        return Err(Error::config("inputs", "the plant alone has no reference: the 'reference' input is a closed loop's (use linearize)"));
    }
    linear_model(plant, Point::Plant { u }, plant.layout.names(), x, inputs, outputs, side)
}

/// The continuous closed loop's linear model at time `t` and point `y` = [plant state, controller
/// state]: the valve input is an offset added to the controller's output, the wrench a disturbance.
pub fn closed_loop_linear_model(plant: &Plant, controller: &dyn Controller, t: f64, y: &[f64], inputs: &[LinInput], outputs: &[LinOutput], side: ValveSide) -> Result<LinearModel> {
    let mut states = plant.layout.names();
    states.extend(controller.state_names());
    linear_model(plant, Point::Loop { controller, t }, states, y, inputs, outputs, side)
}
