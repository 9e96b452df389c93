//! The closed loop in two modes (SPEC §4):
//! - **sampled**: the controller is called at a fixed period with zero-order
//!   hold on the valve inputs; the plant is integrated between samples and the
//!   controller states advance over each period from the held sample, by
//!   forward Euler (the simplest digital controller) or by RK4 sub-stepping of
//!   the controller's own ODE with the measurement held ([`XcMethod`]);
//! - **continuous**: the controller states are integrated together with the
//!   plant and the valve inputs are evaluated at every right-hand-side call
//!   (the thesis's simulations, and the Lyapunov tests).
//!
//! Every `record_every` periods the loop records the state, the controller
//! state, the (saturated) input, the reference and the plant outputs.

use nalgebra::{DMatrix, Vector3};

use crate::config::{IntegratorKind, OnStepLimit, SimOptions};
use crate::control::{Controller, Measurement};
use crate::error::{Error, Result};
use crate::model::{Plant, PlantModel};
use crate::sim::erk::{Erk54, DOPRI5, TSIT5};
use crate::sim::integrator::{DualScratch, Rk4, System};
use crate::sim::linearize::plant_jacobian;
use crate::sim::rosenbrock::Rodas4;
use crate::MAX_CYL;

/// Recorded channels, row-major (one row per recorded sample).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Number of robots.
    pub n_robots: usize,
    /// Number of cylinders.
    pub n_cyl: usize,
    /// Number of plant states.
    pub n_states: usize,
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Plant states (n_t × n_states).
    pub state: Vec<f64>,
    /// Number of controller states.
    pub n_xc: usize,
    /// Names of the controller states.
    pub xc_names: Vec<String>,
    /// Controller states (n_t × n_xc).
    pub xc: Vec<f64>,
    /// Held valve inputs after saturation (n_t × n_cyl) (V).
    pub u: Vec<f64>,
    /// Reference pose X_d (n_t × 3).
    pub x_d: Vec<f64>,
    /// Object pose X (n_t × 3) ([`Outputs::pose`](crate::signal::Outputs::pose)).
    pub pose: Vec<f64>,
    /// Object velocity Ẋ (n_t × 3).
    pub pose_rate: Vec<f64>,
    /// Tracking error e = X − X^d (n_t × 3), the thesis's sign (7.1).
    pub error: Vec<f64>,
    /// Blind-side chamber pressures (n_t × n_cyl) (Pa).
    pub p_in: Vec<f64>,
    /// Rod-side chamber pressures (n_t × n_cyl) (Pa).
    pub p_out: Vec<f64>,
    /// LuGre bristle states (n_t × n_cyl) (m).
    pub z: Vec<f64>,
    /// Piston speeds ẋ (n_t × n_cyl) (m/s).
    pub xdot_piston: Vec<f64>,
    /// Dry-friction part of LuGre F_fc (n_t × n_cyl) (N); empty unless the plant has LuGre friction.
    pub f_fc: Vec<f64>,
    /// The controller's estimate of it, F̂_fc (6.11) ([`Controller::friction_estimate`]) (n_t × n_cyl)
    /// (N); empty unless the plant has LuGre friction and the controller estimates it.
    pub f_fc_hat: Vec<f64>,
    /// Vertical contact force of each robot on the object, the y entry of F_c (n_t × n_robots) (N).
    pub lift: Vec<f64>,
    /// Piston positions (n_t × n_cyl) (m).
    pub x_piston: Vec<f64>,
    /// Actuator forces (n_t × n_cyl) (N).
    pub force: Vec<f64>,
    /// Friction forces (n_t × n_cyl) (N).
    pub f_fr: Vec<f64>,
    /// Contact wrenches (n_t × n_robots × 3).
    pub f_c: Vec<f64>,
    /// Internal force (n_t × 3).
    pub f_int: Vec<f64>,
    /// External wrench (n_t × 3).
    pub f_ext: Vec<f64>,
    /// Ground reaction (n_t).
    pub f_ground: Vec<f64>,
    /// Accepted / rejected adaptive steps, or fixed steps taken.
    pub steps: (usize, usize),
    /// Names of extra channels a loop records (e.g. the rig's measured
    /// signals); empty for the plain loop.
    pub extra_names: Vec<String>,
    /// Extra channels (n_t × extra_names.len()).
    pub extra: Vec<f64>,
    /// Why the run ended before `duration`, if it did (time, reason): the
    /// trajectory up to that point is kept (e.g. an adaptive controller whose
    /// estimates drift until its model is singular).
    pub stopped: Option<(f64, String)>,
}

impl Trajectory {
    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// An empty trajectory for a run of `controller` on `plant`, with room for every record; a run whose
    /// records would exceed [`crate::config::simulation::MAX_TRAJECTORY_BYTES`] is refused
    /// ([`SimOptions::check_trajectory_memory`], an error naming `record_every`).
    pub fn for_run(plant: &dyn PlantModel, controller: &dyn Controller, opts: &SimOptions) -> Result<Self> {
        let (nc, ns, n, nxc) = (plant.n_cyl(), plant.n_states(), plant.n_robots(), controller.n_states());
        let mut tr = Trajectory { n_robots: n, n_cyl: nc, n_states: ns, n_xc: nxc, xc_names: controller.state_names(), ..Default::default() };
        let columns = [
            (&mut tr.state, ns),
            (&mut tr.xc, nxc),
            (&mut tr.u, nc),
            (&mut tr.x_d, 3),
            (&mut tr.pose, 3),
            (&mut tr.pose_rate, 3),
            (&mut tr.error, 3),
            (&mut tr.p_in, nc),
            (&mut tr.p_out, nc),
            (&mut tr.z, nc),
            (&mut tr.xdot_piston, nc),
            (&mut tr.f_fc, nc),
            (&mut tr.f_fc_hat, nc),
            (&mut tr.lift, n),
            (&mut tr.x_piston, nc),
            (&mut tr.force, nc),
            (&mut tr.f_fr, nc),
            (&mut tr.f_c, 3 * n),
            (&mut tr.f_int, 3),
            (&mut tr.f_ext, 3),
            (&mut tr.f_ground, 1),
            (&mut tr.t, 1),
        ];
        opts.check_trajectory_memory(columns.iter().map(|(_, w)| w).sum())?;
        let n_rec = opts.n_periods() / opts.record_every.max(1) + 1;
        for (v, w) in columns {
            v.reserve(w * n_rec);
        }
        Ok(tr)
    }
}

/// One sample the loop hands a [`Recorder`].
#[derive(Clone, Copy)]
pub struct RecordSample<'a> {
    /// Time (s).
    pub t: f64,
    /// The reference the controller follows (with the host's shift).
    pub x_d: &'a Vector3<f64>,
    /// [plant state, controller state].
    pub y: &'a [f64],
    /// The held (saturated) input (V).
    pub u: &'a [f64],
    /// The controller, whose own estimates are recorded with the plant's values
    /// ([`Controller::friction_estimate`] beside F_fc).
    pub controller: &'a dyn Controller,
    /// The piston speeds the controller's estimate is formed with where the controller does not see
    /// the plant's (the rig's workstation 1 uses its own measured ones); `None`: the plant's.
    pub speeds: Option<&'a [f64]>,
}

impl RecordSample<'_> {
    /// The controller's F̂_fc at this sample into `out` (n_cyl), with the plant's piston speeds
    /// `plant_speeds` unless [`RecordSample::speeds`] says otherwise; false when it has none.
    pub fn friction_estimate(&self, ns: usize, plant_speeds: &[f64], out: &mut [f64]) -> bool {
        self.controller.friction_estimate(self.speeds.unwrap_or(plant_speeds), &self.y[ns..], out)
    }
}

/// Where the loop sends each recorded sample (every `record_every` periods):
/// a [`Trajectory`] keeps them all; a streaming sink (e.g. the batch metrics of
/// [`crate::sim::batch`]) folds them into a few numbers.
pub trait Recorder {
    /// Record the sample `s`.
    fn record(&mut self, plant: &dyn PlantModel, s: &RecordSample<'_>) -> Result<()>;
    /// Whether nothing has been recorded (a failure before the first record is an error, not an early stop).
    fn is_empty(&self) -> bool;
    /// The run ended early at `t` for `reason`; what was recorded is kept.
    fn stop(&mut self, t: f64, reason: String);
    /// The run is over; `steps` as in [`Trajectory::steps`].
    fn finish(&mut self, _steps: (usize, usize)) {}
    /// Names of the extra channels a loop records with each sample (called once, before the first record).
    fn extra_names(&mut self, _names: &[&str]) {}
    /// The extra channels of the sample just recorded.
    fn record_extra(&mut self, _values: &[f64]) {}
}

impl Recorder for Trajectory {
    fn record(&mut self, plant: &dyn PlantModel, s: &RecordSample<'_>) -> Result<()> {
        record(plant, self, s)
    }
    fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    fn stop(&mut self, t: f64, reason: String) {
        self.stopped = Some((t, reason));
    }
    fn finish(&mut self, steps: (usize, usize)) {
        self.steps = steps;
    }
    fn extra_names(&mut self, names: &[&str]) {
        self.extra_names = names.iter().map(|s| s.to_string()).collect();
        self.extra.reserve(names.len() * (self.t.capacity() + 1));
    }
    fn record_extra(&mut self, values: &[f64]) {
        self.extra.extend_from_slice(values);
    }
}

pub(crate) fn sim_err(t: f64, e: Error) -> Error {
    match e {
        Error::Simulation { message, .. } => Error::Simulation { t, message },
        other => Error::Simulation { t, message: other.to_string() },
    }
}

/// The plant with a held input, as an ODE.
pub(crate) struct Held<'a> {
    pub(crate) plant: &'a dyn PlantModel,
    pub(crate) u: &'a [f64],
}

impl System for Held<'_> {
    fn dim(&self) -> usize {
        self.plant.n_states()
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.plant.derivative_at(t, y, self.u, dy).map_err(|e| sim_err(t, e))
    }
    /// ∂f/∂x of the planar plant with the input held, by dual numbers.
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DMatrix<f64>, scratch: &mut DualScratch) -> Result<()> {
        plant_jacobian(planar(self.plant)?, y, self.u, jac, scratch).map_err(|e| jacobian_err(t, e))
    }
}

/// Why `simulation.integrator = "rodas4"` is refused for the rig.
pub(crate) const RODAS4_NOT_FOR_RIG: &str = "integrator rodas4 is not available for the rig (its model is not generic over the scalar, so it has no exact Jacobian): use dopri5 or rk4";

/// The planar plant of a Jacobian-needing integrator, or the [`Error::Config`] that says why not.
pub(crate) fn planar(plant: &dyn PlantModel) -> Result<&Plant> {
    plant.as_planar().ok_or_else(|| Error::config("simulation.integrator", RODAS4_NOT_FOR_RIG))
}

/// A failed Jacobian: a configuration error as it is (e.g. a controller without a dual-number
/// law), anything else a failure at `t`.
pub(crate) fn jacobian_err(t: f64, e: Error) -> Error {
    match e {
        Error::Config { field, message } => Error::Config { field, message: format!("integrator rodas4 needs the exact Jacobian: {message}") },
        other => sim_err(t, other),
    }
}

pub(crate) enum Stepper {
    Rk4(Rk4, f64),
    /// An adaptive explicit pair, dopri5 or tsit5 (boxed: the variants stay small), the names of the
    /// states it integrates (for a step-limit message; what a limit does is in its `control.limits`),
    /// and whether it steps on its own with dense output (continuous mode) instead of ending a step
    /// at every sample.
    Explicit(Box<Erk54>, Vec<String>, bool),
    /// The stiff method (boxed: it holds its Jacobian and LU matrices), as [`Stepper::Explicit`].
    Rodas4(Box<Rodas4>, Vec<String>),
}

impl Stepper {
    /// The integrator of `opts` for the states named `names`; `dense`: an explicit pair steps on its
    /// own with dense output (continuous mode) instead of ending a step at each sample.
    pub(crate) fn new(opts: &SimOptions, names: Vec<String>, dense: bool) -> Self {
        match opts.integrator {
            IntegratorKind::Rk4 { dt } => Stepper::Rk4(Rk4::new(names.len()), dt.min(opts.period)),
            IntegratorKind::Dopri5 { rtol, atol, h_max } | IntegratorKind::Tsit5 { rtol, atol, h_max } => {
                let tableau = if matches!(opts.integrator, IntegratorKind::Tsit5 { .. }) { &TSIT5 } else { &DOPRI5 };
                let mut m = Erk54::new(tableau, names.len(), rtol, atol, if dense { h_max } else { h_max.min(opts.period) });
                m.control.limits = opts.limits;
                Stepper::Explicit(Box::new(m), names, dense)
            }
            IntegratorKind::Rodas4 { rtol, atol, h_max } => {
                let mut ro = Rodas4::new(names.len(), rtol, atol, h_max.min(opts.period));
                ro.control.limits = opts.limits;
                Stepper::Rodas4(Box::new(ro), names)
            }
        }
    }

    /// Advance from t0 to t1. A step limit names the stiffest state and, with
    /// [`OnStepLimit::Stop`], becomes an [`Error::Simulation`] (the loop ends the run early).
    pub(crate) fn advance<S: System + ?Sized>(&mut self, sys: &S, t0: f64, t1: f64, y: &mut [f64], fresh_rhs: bool) -> Result<()> {
        match self {
            Stepper::Rk4(rk, dt) => rk.integrate(sys, t0, t1, y, *dt),
            Stepper::Explicit(dp, names, _) => {
                if fresh_rhs {
                    dp.invalidate();
                }
                dp.integrate(sys, t0, t1, y).map_err(|e| named_limit(e, names, dp.control.limits.on_step_limit))
            }
            // every call starts from a fresh Jacobian: nothing is carried but the step size
            Stepper::Rodas4(ro, names) => ro.integrate(sys, t0, t1, y).map_err(|e| named_limit(e, names, ro.control.limits.on_step_limit)),
        }
    }

    /// The buffer of the first stage f(t0, y0) of the next [`Stepper::advance`] (rk4, dopri5, tsit5;
    /// rodas4 evaluates its own).
    pub(crate) fn first_rate(&mut self) -> Option<&mut [f64]> {
        match self {
            Stepper::Rk4(rk, _) => Some(rk.first_rate()),
            Stepper::Explicit(m, _, false) => Some(m.first_rate()),
            _ => None,
        }
    }

    /// The buffer of [`Stepper::first_rate`] holds f(t0, y0): the next [`Stepper::advance`] (with
    /// `fresh_rhs` false) uses it instead of evaluating the first stage.
    pub(crate) fn first_rate_given(&mut self) {
        match self {
            Stepper::Rk4(rk, _) => rk.first_rate_given(),
            Stepper::Explicit(m, _, false) => m.first_rate_given(),
            _ => {}
        }
    }

    /// Continuous mode: start at (t0, y0); the run ends at `t_end` (a dense stepper never steps past it).
    /// Also a restart after the right-hand side jumped at t0 (a host changed the reference): an
    /// explicit pair forgets its first-same-as-last rate (the step size is kept).
    pub(crate) fn start(&mut self, t0: f64, y0: &[f64], t_end: f64) {
        match self {
            Stepper::Explicit(m, _, true) => m.dense_start(t0, y0, t_end),
            Stepper::Explicit(m, _, false) => m.invalidate(),
            _ => {}
        }
    }

    /// Continuous mode: the loop's state `y` from t0 to t1. A dense stepper steps on its own and
    /// interpolates `y` at t1, with `project` applied to its own point after each step (it returns
    /// whether it changed the point); the others integrate `y` over [t0, t1] in place. `project` is
    /// applied to `y` at t1 in every case.
    pub(crate) fn advance_continuous<S: System + ?Sized>(&mut self, sys: &S, t0: f64, t1: f64, y: &mut [f64], project: &mut dyn FnMut(&mut [f64]) -> bool) -> Result<()> {
        if let Stepper::Explicit(m, names, true) = self {
            m.dense_advance(sys, t1, y, project).map_err(|e| named_limit(e, names, m.control.limits.on_step_limit))?;
        } else {
            self.advance(sys, t0, t1, y, false)?;
        }
        project(y);
        Ok(())
    }

    pub(crate) fn steps(&self, n_periods: usize, period: f64) -> (usize, usize) {
        match self {
            Stepper::Rk4(_, dt) => (n_periods * (period / dt).ceil() as usize, 0),
            Stepper::Explicit(dp, ..) => dp.control.steps(),
            Stepper::Rodas4(ro, ..) => ro.control.steps(),
        }
    }
}

/// A step limit of an adaptive method with the stiffest state named (`names`); with
/// [`OnStepLimit::Stop`] an [`Error::Simulation`] (the loop ends the run early). Other errors pass.
fn named_limit(e: Error, names: &[String], on_limit: OnStepLimit) -> Error {
    match e {
        Error::StepLimit { t, h, state, message } => {
            let name = names.get(state).map_or("?", String::as_str);
            let message = format!("{message}; the largest error estimate is in state {name}");
            match on_limit {
                OnStepLimit::Stop => Error::Simulation { t, message: format!("{message} (at t = {t:.6} s)") },
                OnStepLimit::Raise => Error::StepLimit { t, h, state, message },
            }
        }
        other => other,
    }
}

/// The sample loop both closed loops share (the ideal one above and the rig's two-workstation
/// loop): samples k = 0 … `n_samples` at t = k·`period`. `sample(k, t, tr)` takes the sample
/// (measure, control, record when due, advance to the next sample unless k is the last); its outer
/// error ends the call, its inner [`Error::Simulation`] ends the run early at that time, keeping
/// what was recorded (before the first record it is an error). `progress(fraction)` is called
/// about a hundred times; `false` interrupts the run ([`Error::Interrupted`] at the time reached).
pub(crate) fn sample_loop<R: Recorder + ?Sized>(
    n_samples: usize,
    period: f64,
    tr: &mut R,
    progress: &mut dyn FnMut(f64) -> bool,
    mut sample: impl FnMut(usize, f64, &mut R) -> Result<Result<()>>,
) -> Result<()> {
    let report_every = (n_samples / 100).max(1);
    for k in 0..=n_samples {
        let t = k as f64 * period;
        match sample(k, t, tr)? {
            Ok(()) => {}
            Err(Error::Simulation { t, message }) if !tr.is_empty() => {
                tr.stop(t, message);
                break;
            }
            Err(other) => return Err(other),
        }
        if k == n_samples {
            break;
        }
        if k % report_every == 0 && !progress(k as f64 / n_samples as f64) {
            return Err(Error::Interrupted { t: t + period });
        }
    }
    Ok(())
}

/// One RK4 step of the controller states `xc` over `h` with the measurement
/// `m` (taken at `t`) held; `k1` is the rate at the sample; `st` holds four scratch vectors.
#[allow(clippy::too_many_arguments)]
pub(crate) fn rk4_xc(controller: &dyn Controller, m: &Measurement, nc: usize, t: f64, h: f64, xc_io: &mut [f64], k1: &[f64], st: &mut [Vec<f64>]) -> Result<()> {
    let mut u = [0.0; MAX_CYL];
    let [tmp, k2, k3, k4, ..] = st else { unreachable!("rk4_xc needs four scratch vectors") };
    let m = *m;
    let xc = &*xc_io;
    let mut stage = |c: f64, prev: &[f64], out: &mut [f64]| -> Result<()> {
        for i in 0..xc.len() {
            tmp[i] = xc[i] + c * h * prev[i];
        }
        controller.update(&m, tmp, &mut u[..nc], out).map_err(|e| sim_err(t, e))
    };
    stage(0.5, k1, k2)?;
    stage(0.5, k2, k3)?;
    stage(1.0, k3, k4)?;
    let xc = xc_io;
    for i in 0..xc.len() {
        xc[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(())
}

fn record(plant: &dyn PlantModel, tr: &mut Trajectory, s: &RecordSample<'_>) -> Result<()> {
    let (t, xd, y, u) = (s.t, s.x_d, s.y, s.u);
    let ns = plant.n_states();
    let x = &y[..ns];
    let o = plant.outputs_at(x, u).map_err(|e| sim_err(t, e))?;
    let (n, nc) = (plant.n_robots(), plant.n_cyl());
    tr.t.push(t);
    tr.state.extend_from_slice(x);
    tr.xc.extend_from_slice(&y[ns..]);
    tr.u.extend_from_slice(u);
    tr.x_d.extend_from_slice(xd.as_slice());
    tr.pose.extend_from_slice(o.pose.as_slice());
    tr.pose_rate.extend_from_slice(o.pose_rate.as_slice());
    tr.error.extend((o.pose - xd).iter());
    tr.p_in.extend_from_slice(&o.p_in[..nc]);
    tr.p_out.extend_from_slice(&o.p_out[..nc]);
    tr.z.extend_from_slice(&o.z[..nc]);
    tr.xdot_piston.extend_from_slice(&o.xd_piston[..nc]);
    if let Some(f_fc) = &o.f_fc {
        tr.f_fc.extend_from_slice(&f_fc[..nc]);
        let mut est = [0.0; MAX_CYL];
        if s.friction_estimate(ns, &o.xd_piston[..nc], &mut est[..nc]) {
            tr.f_fc_hat.extend_from_slice(&est[..nc]);
        }
    }
    tr.lift.extend(o.f_c[..n].iter().map(|f| f[1]));
    tr.x_piston.extend_from_slice(&o.x_piston[..nc]);
    tr.force.extend_from_slice(&o.force[..nc]);
    tr.f_fr.extend_from_slice(&o.f_fr[..nc]);
    for i in 0..n {
        tr.f_c.extend_from_slice(o.f_c[i].as_slice());
    }
    tr.f_int.extend_from_slice(o.f_int.as_slice());
    tr.f_ext.extend_from_slice(o.f_ext.as_slice());
    tr.f_ground.push(o.f_ground);
    Ok(())
}
