//! The closed loop one sample at a time: a [`Session`] holds everything of a run that evolves —
//! the state y = [plant state, controller state], the held input, the integrator and its buffers,
//! the sample count and the host's reference shift — and takes one sample per call
//! ([`Session::sample`]). [`simulate`] runs a session from the first sample to the last; an FMU
//! host ([`crate::sim`]'s users outside the crate) steps one from its communication points.
//!
//! A sample k at t = k T (T = `period`): measure, evaluate the controller, record when asked, and
//! advance to t + T — in sampled mode with the input held (zero-order hold) and the controller state
//! advanced from the held measurement ([`XcMethod`]); in continuous mode by integrating plant and
//! controller states together ([`crate::sim::sampled`] has the two modes' rules).

use nalgebra::{DMatrix, Vector3};

use crate::config::{Mode, SimOptions, XcMethod};
use crate::control::{Controller, Measurement, Needs};
use crate::error::{Error, Result};
use crate::model::PlantModel;
use crate::sim::integrator::{DualScratch, System};
use crate::sim::linearize::closed_loop_jacobian;
use crate::sim::sampled::{jacobian_err, planar, rk4_xc, sample_loop, sim_err, Held, RecordSample, Recorder, Stepper, Trajectory};
use crate::MAX_CYL;

/// Plant and controller states integrated together (continuous mode), the controllers following
/// the reference shifted by `offset` ([`Measurement::x_d_offset`]).
struct ClosedLoop<'a> {
    plant: &'a dyn PlantModel,
    controller: &'a dyn Controller,
    offset: Vector3<f64>,
}

impl ClosedLoop<'_> {
    /// Saturated input and controller rate at (t, y).
    fn input(&self, t: f64, y: &[f64], u: &mut [f64], dxc: &mut [f64]) -> Result<()> {
        let ns = self.plant.n_states();
        self.plant.check_inputs(&y[..ns], &[0.0; MAX_CYL][..self.plant.n_cyl()]).map_err(|e| sim_err(t, e))?;
        let mut m = Measurement::for_model(self.plant, t, &y[..ns], self.controller).map_err(|e| sim_err(t, e))?;
        m.x_d_offset = self.offset;
        self.law(t, &y[ns..], &m, u, dxc)
    }

    /// [`ClosedLoop::input`], and the plant's rate ẋ(x, u) for that input into `dx`, from the one
    /// evaluation of the plant the measurement makes ([`PlantModel::measured_derivative`]).
    fn input_and_rate(&self, t: f64, y: &[f64], u: &mut [f64], dxc: &mut [f64], dx: &mut [f64]) -> Result<()> {
        let ns = self.plant.n_states();
        self.plant.check_inputs(&y[..ns], &[0.0; MAX_CYL][..self.plant.n_cyl()]).map_err(|e| sim_err(t, e))?;
        self.rate(t, y, u, dxc, dx)
    }

    /// Plant and controller rates from one evaluation of the plant (unchecked state).
    #[inline]
    fn rate(&self, t: f64, y: &[f64], u: &mut [f64], dxc: &mut [f64], dx: &mut [f64]) -> Result<()> {
        let ns = self.plant.n_states();
        let needs = Needs::of(self.controller);
        let (x, xc) = y.split_at(ns);
        let shifted = self.offset != Vector3::zeros();
        let mut law = |m: &Measurement, u: &mut [f64]| {
            if shifted {
                // the sensors give no shift: a copy carries it (only when a host set one)
                let mut m = *m;
                m.x_d_offset = self.offset;
                self.law(t, xc, &m, u, dxc)
            } else {
                self.law(t, xc, m, u, dxc)
            }
        };
        self.plant.measured_derivative(t, x, needs, u, &mut law, dx).map_err(|e| sim_err(t, e))
    }

    /// The controller's saturated input and rate for the measurement `m` (a non-finite input is an error).
    #[inline]
    fn law(&self, t: f64, xc: &[f64], m: &Measurement, u: &mut [f64], dxc: &mut [f64]) -> Result<()> {
        self.controller.update(m, xc, u, dxc).map_err(|e| sim_err(t, e))?;
        for v in u.iter_mut() {
            if !v.is_finite() {
                return Err(Error::Simulation { t, message: "the controller returned a non-finite valve input".into() });
            }
            *v = self.plant.saturate(*v);
        }
        Ok(())
    }
}

impl System for ClosedLoop<'_> {
    fn dim(&self) -> usize {
        self.plant.n_states() + self.controller.n_states()
    }
    /// Plant and controller rates in one evaluation of the plant ([`PlantModel::measured_derivative`]).
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        let ns = self.plant.n_states();
        let nc = self.plant.n_cyl();
        self.plant.check_inputs(&y[..ns], &[0.0; MAX_CYL][..nc]).map_err(|e| sim_err(t, e))?;
        let mut u = [0.0; MAX_CYL];
        let (dplant, dxc) = dy.split_at_mut(ns);
        self.rate(t, y, &mut u[..nc], dxc, dplant)
    }
    /// ∂f/∂y of plant and controller states together: linearize's Jacobian.
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DMatrix<f64>, scratch: &mut DualScratch) -> Result<()> {
        if self.offset != Vector3::zeros() {
            return Err(Error::Simulation { t, message: "integrator rodas4 does not take a reference shift (its Jacobian is of the unshifted loop)".into() });
        }
        closed_loop_jacobian(planar(self.plant)?, self.controller, t, y, jac, scratch).map_err(|e| jacobian_err(t, e))
    }
}

/// A run of `controller` on `plant` that advances one sample per [`Session::sample`] call. The
/// plant and the controller are passed to each call (the session owns only what evolves).
pub struct Session {
    opts: SimOptions,
    /// The next sample's index k (t = k · period).
    k: usize,
    /// The end a dense stepper never steps past (s).
    t_end: f64,
    y: Vec<f64>,
    u: [f64; MAX_CYL],
    dxc: Vec<f64>,
    xc_stage: Vec<Vec<f64>>,
    xc_before: Vec<f64>,
    stepper: Stepper,
    offset: Vector3<f64>,
    /// The reference shift changed since the last sample: a continuous-mode stepper restarts.
    restart: bool,
}

impl Session {
    /// A session of `controller` on `plant` from the plant state `x0` at t = 0 with `opts`
    /// (validated); `t_end` (s): the run's planned end, past which a dense stepper does not step
    /// (`f64::INFINITY` for an open end). The controller state starts at its initial value.
    pub fn new(plant: &dyn PlantModel, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, t_end: f64) -> Result<Self> {
        opts.validate()?;
        let (nc, ns, nxc) = (plant.n_cyl(), plant.n_states(), controller.n_states());
        if x0.len() != ns {
            return Err(Error::Shape { what: "initial state".into(), got: x0.len(), expected: ns });
        }
        plant.check_inputs(x0, &[0.0; MAX_CYL][..nc])?;
        let mut y = vec![0.0; ns + nxc];
        y[..ns].copy_from_slice(x0);
        let m0 = Measurement::for_model(plant, 0.0, x0, controller)?;
        controller.init_state(&m0, &mut y[ns..])?;
        controller.project_state(&mut y[ns..]);
        let xc_stage = match (opts.mode, opts.xc_method) {
            (Mode::Sampled, XcMethod::Rk4) => vec![vec![0.0; nxc]; 4],
            _ => Vec::new(),
        };
        let mut stepper = match opts.mode {
            Mode::Sampled => Stepper::new(opts, plant.state_names(), false),
            Mode::Continuous => Stepper::new(opts, [plant.state_names(), controller.state_names()].concat(), !controller.clamps_state()),
        };
        stepper.start(0.0, &y, t_end);
        Ok(Session {
            opts: *opts,
            k: 0,
            t_end,
            y,
            u: [0.0; MAX_CYL],
            dxc: vec![0.0; nxc],
            xc_stage,
            xc_before: vec![0.0; nxc],
            stepper,
            offset: Vector3::zeros(),
            restart: false,
        })
    }

    /// The time of the next sample (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.opts.period
    }

    /// The number of samples taken.
    pub fn samples(&self) -> usize {
        self.k
    }

    /// y = [plant state, controller state] at [`Session::time`].
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// The options the session runs with.
    pub fn options(&self) -> &SimOptions {
        &self.opts
    }

    /// The host's shift δ of the reference pose (m, m, rad), held from the next sample on: every
    /// controller follows X^d(t) + δ ([`Measurement::x_d_offset`]). A change is a jump of the
    /// continuous loop's right-hand side, so a continuous-mode integrator restarts at the sample.
    pub fn set_reference_offset(&mut self, offset: Vector3<f64>) {
        if offset != self.offset {
            self.offset = offset;
            self.restart = true;
        }
    }

    /// The reference shift in force.
    pub fn reference_offset(&self) -> Vector3<f64> {
        self.offset
    }

    /// The reference the controller follows at `t`: X^d(t) + δ.
    pub fn reference(&self, controller: &dyn Controller, t: f64) -> Vector3<f64> {
        controller.reference(t) + self.offset
    }

    /// The saturated valve input the controller gives at the current state and time (what the next
    /// sample holds; the session does not change). Into `u` (length n_cyl).
    pub fn input(&mut self, plant: &dyn PlantModel, controller: &dyn Controller, u: &mut [f64]) -> Result<()> {
        let closed = ClosedLoop { plant, controller, offset: self.offset };
        // the controller rate is scratch between samples
        closed.input(self.time(), &self.y, u, &mut self.dxc)
    }

    /// Take sample k: measure and evaluate the controller, send the sample to `tr` when `record`,
    /// and — when `advance` — integrate to the next sample. The outer error ends the run (a
    /// recorder's failure); the inner [`Error::Simulation`] says where the loop failed (a singular
    /// model, a non-finite state), with the session left at the failed sample.
    pub fn sample<R: Recorder + ?Sized>(&mut self, plant: &dyn PlantModel, controller: &dyn Controller, tr: &mut R, record: bool, advance: bool) -> Result<Result<()>> {
        let (ns, nc) = (plant.n_states(), plant.n_cyl());
        let opts = &self.opts;
        let t = self.k as f64 * opts.period;
        let closed = ClosedLoop { plant, controller, offset: self.offset };
        // sampled mode: the evaluation of the plant the measurement makes also gives the integrator's
        // first stage ẋ(x_k, u_k) (one derivative a period less); if that fails (say, M(X) singular at
        // x_k), the measurement alone is made and the integrator meets the failure, as without it
        let mut rate_given = false;
        if opts.mode == Mode::Sampled && advance {
            if let Some(k1) = self.stepper.first_rate() {
                rate_given = closed.input_and_rate(t, &self.y, &mut self.u[..nc], &mut self.dxc, k1).is_ok();
            }
        }
        // continuous mode needs the input only for the record (the right-hand side computes its own)
        if !rate_given && (record || opts.mode == Mode::Sampled) {
            if let Err(e) = closed.input(t, &self.y, &mut self.u[..nc], &mut self.dxc) {
                return Ok(Err(e));
            }
        }
        if record {
            let x_d = controller.reference(t) + self.offset;
            tr.record(plant, &RecordSample { t, x_d: &x_d, y: &self.y, u: &self.u[..nc], controller, speeds: None })?;
        }
        if !advance {
            return Ok(Ok(()));
        }
        let t1 = t + opts.period;
        let y = &mut self.y;
        let advanced = match opts.mode {
            Mode::Sampled => {
                let xc_step = match opts.xc_method {
                    XcMethod::Euler => {
                        for (a, b) in y[ns..].iter_mut().zip(&self.dxc) {
                            *a += opts.period * b;
                        }
                        Ok(())
                    }
                    XcMethod::Rk4 => rk4_held(plant, controller, self.offset, t, opts.period, y, &self.dxc, &mut self.xc_stage),
                };
                let sys = Held { plant, u: &self.u[..nc] };
                if rate_given {
                    self.stepper.first_rate_given();
                }
                let res = xc_step.and_then(|_| self.stepper.advance(&sys, t, t1, &mut y[..ns], !rate_given));
                controller.project_state(&mut y[ns..]);
                res
            }
            Mode::Continuous => {
                if std::mem::take(&mut self.restart) {
                    self.stepper.start(t, y, self.t_end);
                }
                let xc_before = &mut self.xc_before;
                let mut project = |y: &mut [f64]| -> bool {
                    xc_before.copy_from_slice(&y[ns..]);
                    controller.project_state(&mut y[ns..]);
                    xc_before.iter().zip(&y[ns..]).any(|(a, b)| a.to_bits() != b.to_bits())
                };
                self.stepper.advance_continuous(&closed, t, t1, y, &mut project)
            }
        };
        self.restart = false;
        let checked = advanced.and_then(|_| match y.iter().position(|v| !v.is_finite()) {
            Some(i) => {
                let name = if i < ns { plant.state_names()[i].clone() } else { controller.state_names()[i - ns].clone() };
                Err(Error::Simulation { t: t1, message: format!("state {name} became non-finite") })
            }
            None => Ok(()),
        });
        if checked.is_ok() {
            self.k += 1;
        }
        Ok(checked)
    }

    /// Accepted and rejected steps of an adaptive integrator, or the fixed steps taken.
    pub fn steps(&self) -> (usize, usize) {
        self.stepper.steps(self.k, self.opts.period)
    }
}

/// One RK4 step of the controller states over `h` with the measurement of
/// the sample at `t` held (with the reference shift `offset`); `k1` is the rate already computed at
/// the sample. `st` holds four scratch vectors (stage point, k2, k3, k4).
#[allow(clippy::too_many_arguments)]
fn rk4_held(plant: &dyn PlantModel, controller: &dyn Controller, offset: Vector3<f64>, t: f64, h: f64, y: &mut [f64], k1: &[f64], st: &mut [Vec<f64>]) -> Result<()> {
    let ns = plant.n_states();
    let nc = plant.n_cyl();
    let mut m = Measurement::for_model(plant, t, &y[..ns], controller).map_err(|e| sim_err(t, e))?;
    m.x_d_offset = offset;
    rk4_xc(controller, &m, nc, t, h, &mut y[ns..], k1, st)
}

/// Run `controller` on `plant` from state `x0`. `progress(fraction)` is
/// called about a hundred times; returning `false` stops the run with
/// [`Error::Interrupted`].
pub fn simulate(plant: &dyn PlantModel, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, progress: &mut dyn FnMut(f64) -> bool) -> Result<Trajectory> {
    opts.validate()?;
    let mut tr = Trajectory::for_run(plant, controller, opts)?;
    simulate_into(plant, controller, x0, opts, progress, &mut tr)?;
    Ok(tr)
}

/// [`simulate`], sending every recorded sample to `tr` instead of keeping a
/// [`Trajectory`] (so a streaming [`Recorder`] runs in memory independent of the run length).
pub fn simulate_into<R: Recorder + ?Sized>(plant: &dyn PlantModel, controller: &dyn Controller, x0: &[f64], opts: &SimOptions, progress: &mut dyn FnMut(f64) -> bool, tr: &mut R) -> Result<()> {
    opts.validate()?;
    let n_samples = opts.n_periods();
    let mut session = Session::new(plant, controller, x0, opts, n_samples as f64 * opts.period)?;
    sample_loop(n_samples, opts.period, tr, progress, |k, _t, tr| session.sample(plant, controller, tr, k % opts.record_every == 0, k < n_samples))?;
    progress(1.0);
    tr.finish(session.steps());
    Ok(())
}
