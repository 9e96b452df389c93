//! One FMU instance, in safe Rust: parameters, held inputs, the state, the FMI 2.0 phase machine
//! and the step. The C API (`api`) only converts pointers and statuses around it. Two kinds:
//!
//! - **the plant**: between two communication points the valve voltages and the external wrench are
//!   held (zero-order hold, as the host's step defines them) and the plant ẋ = f(x, u, F_ext) (2.39),
//!   (2.19)–(2.20) is integrated by the core's RK4 at the solver step, or by its adaptive tsit5 at
//!   the solver tolerance;
//! - **the closed loop** of a scenario's controller: the core's own loop ([`Session`]) advances by
//!   whole controller periods, so a host stepping at the period reproduces `cohydra.run` sample by
//!   sample; the host's input is a shift of the reference pose, held between communication points.
//!   The parameters change the plant; the controller keeps its model (the scenario's).

use cohydra_core::config::{FrictionModel, IntegratorKind, SimOptions};
use cohydra_core::control::spec::planar_controller;
use cohydra_core::control::Controller;
use cohydra_core::model::{Outputs, PlantModel};
use cohydra_core::sim::{Erk54, RecordSample, Recorder, Rk4, Session, System, TSIT5};
use cohydra_core::{Plant, PlantConfig};
use nalgebra::Vector3;
use serde_json::Value;

use crate::variables::{default_params, loop_variables, plant_variables, Out, Param, Slot, Variable};

/// An FMI call that failed, with the message logged to the host.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuError(pub String);

impl std::fmt::Display for FmuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

fn err<T>(msg: impl Into<String>) -> Result<T, FmuError> {
    Err(FmuError(msg.into()))
}

/// The FMI 2.0 co-simulation phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`: parameters and inputs may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Stepping.
    StepMode,
    /// After `fmi2Terminate`.
    Terminated,
    /// A call failed: only `fmi2Reset` and `fmi2FreeInstance` are allowed.
    Error,
}

/// The plant held between communication points.
struct Held<'a> {
    plant: &'a Plant,
    u: &'a [f64],
    f_ext: Vector3<f64>,
}

impl System for Held<'_> {
    fn dim(&self) -> usize {
        self.plant.n_states()
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> cohydra_core::Result<()> {
        self.plant.derivative_wrench_t(y, self.u, &self.f_ext, dy)
    }
    fn autonomous(&self) -> bool {
        true
    }
}

/// What an instance simulates.
#[derive(Debug, Clone)]
pub enum Kind {
    /// The plant alone, with valve-voltage and wrench inputs.
    Plant,
    /// The closed loop of a controller (its document in the core's schema, as `cohydra.run` passes
    /// it) run with the scenario's options, with reference-shift inputs.
    Loop {
        /// The controller document.
        controller: Value,
        /// The scenario's simulation options (mode, period, integrator).
        options: SimOptions,
    },
}

/// A recorder that keeps nothing: the host reads the outputs at its communication points.
struct NoRecord;

impl Recorder for NoRecord {
    fn record(&mut self, _: &dyn PlantModel, _: &RecordSample<'_>) -> cohydra_core::Result<()> {
        Ok(())
    }
    fn is_empty(&self) -> bool {
        false
    }
    fn stop(&mut self, _t: f64, _reason: String) {}
}

/// The closed loop while stepping: the controller and the core's loop.
struct LoopRun {
    controller: Box<dyn Controller>,
    session: Session,
}

/// The parameters' start values of a closed loop (payload mass, supply pressure, friction scale 1,
/// the scenario's step and tolerance), the adaptive method's name, and its atol/rtol ratio.
fn loop_defaults(cfg: &PlantConfig, opts: &SimOptions) -> ([f64; 5], &'static str, f64) {
    let [m, ps, f, ..] = default_params(cfg);
    match opts.integrator {
        IntegratorKind::Rk4 { dt } => ([m, ps, f, dt.min(opts.period), 0.0], "adaptive tsit5 (absolute tolerance 1 % of it)", 1e-2),
        IntegratorKind::Dopri5 { rtol, atol, h_max } => ([m, ps, f, h_max, rtol], "adaptive dopri5 (the scenario's atol/rtol ratio)", atol / rtol),
        IntegratorKind::Tsit5 { rtol, atol, h_max } => ([m, ps, f, h_max, rtol], "adaptive tsit5 (the scenario's atol/rtol ratio)", atol / rtol),
        IntegratorKind::Rodas4 { rtol, atol, h_max } => ([m, ps, f, h_max, rtol], "adaptive rodas4 (the scenario's atol/rtol ratio)", atol / rtol),
    }
}

/// The controller document and the simulation options of `loop.json`.
pub fn loop_document(doc: &serde_json::Value) -> Result<(serde_json::Value, cohydra_core::config::SimOptions), FmuError> {
    let controller = doc.get("controller").cloned().ok_or_else(|| FmuError("loop.json: no controller".into()))?;
    let table: cohydra_core::config::SimulationTable = cohydra_core::config::from_json_value("simulation", doc.get("simulation").cloned().unwrap_or_default()).map_err(|e| FmuError(format!("loop.json: {e}")))?;
    let options = table.to_options().map_err(|e| FmuError(format!("loop.json: {e}")))?;
    Ok((controller, options))
}

/// One instance: its own configuration, parameters, inputs and state (instances share nothing).
pub struct Instance {
    base: PlantConfig,
    kind: Kind,
    variables: Vec<Variable>,
    params: [f64; 5],
    /// The plant's valve inputs, or the closed loop's valve outputs.
    u: Vec<f64>,
    f_ext: Vector3<f64>,
    /// The closed loop's reference shift δ.
    shift: Vector3<f64>,
    /// The closed loop's reference X^d(t) + δ at the communication point.
    x_d: Vector3<f64>,
    /// The end a dense stepper does not step past (the host's stop time, if it gave one).
    stop: f64,
    plant: Option<Plant>,
    run: Option<LoopRun>,
    x: Vec<f64>,
    /// The step's work state (the state is replaced only by a step that succeeds).
    x_next: Vec<f64>,
    /// RK4's stage buffers, allocated once at initialization.
    rk4: Rk4,
    t: f64,
    out: Option<Outputs>,
    /// The current phase.
    pub phase: Phase,
}

impl Instance {
    /// A new instance of the plant configured by `base` (validated here: a bad configuration is an
    /// error naming the field).
    pub fn new(base: PlantConfig) -> Result<Self, FmuError> {
        Self::of_kind(base, Kind::Plant)
    }

    /// A new instance of the closed loop of `controller` (the core's controller document) on the
    /// plant `base` run with `options`; the controller is built here to check it.
    pub fn new_loop(base: PlantConfig, controller: Value, options: SimOptions) -> Result<Self, FmuError> {
        Self::of_kind(base, Kind::Loop { controller, options })
    }

    /// A new instance of `kind`.
    pub fn of_kind(base: PlantConfig, kind: Kind) -> Result<Self, FmuError> {
        let plant = Plant::new(&base).map_err(|e| FmuError(format!("the FMU's plant configuration: {e}")))?;
        let n = plant.n_robots();
        let (params, variables) = match &kind {
            Kind::Plant => {
                let params = default_params(&base);
                (params, plant_variables(n, params))
            }
            Kind::Loop { controller, options } => {
                options.validate().map_err(|e| FmuError(format!("the FMU's simulation options: {e}")))?;
                planar_controller(&plant, controller).map_err(|e| FmuError(format!("the FMU's controller: {e}")))?;
                let (params, adaptive, _) = loop_defaults(&base, options);
                (params, loop_variables(n, params, adaptive))
            }
        };
        Ok(Instance {
            variables,
            params,
            u: vec![0.0; plant.n_cyl()],
            f_ext: Vector3::zeros(),
            shift: Vector3::zeros(),
            x_d: Vector3::zeros(),
            stop: f64::INFINITY,
            plant: None,
            run: None,
            kind,
            x: Vec::new(),
            x_next: Vec::new(),
            rk4: Rk4::new(0),
            t: 0.0,
            out: None,
            phase: Phase::Instantiated,
            base,
        })
    }

    /// The variable table (value reference = index).
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn variable(&self, vr: u32) -> Result<&Variable, FmuError> {
        self.variables.get(vr as usize).ok_or_else(|| FmuError(format!("unknown value reference {vr} (this FMU has 0..{})", self.variables.len())))
    }

    /// Communication time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The state vector (empty before initialization).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// `fmi2SetupExperiment`: the start time and, if the host defines it, the stop time.
    pub fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), FmuError> {
        if self.phase != Phase::Instantiated {
            return err(format!("fmi2SetupExperiment in phase {:?} (only after instantiation)", self.phase));
        }
        if !start.is_finite() {
            return err(format!("fmi2SetupExperiment: start time {start} is not finite"));
        }
        if matches!(self.kind, Kind::Loop { .. }) && start != 0.0 {
            return err(format!("fmi2SetupExperiment: start time {start} s, but the closed loop starts at 0 s (the time of the scenario's reference)"));
        }
        if let Some(s) = stop {
            if !(s.is_finite() && s > start) {
                return err(format!("fmi2SetupExperiment: stop time {s} s must be finite and after the start time {start} s"));
            }
        }
        self.t = start;
        self.stop = stop.unwrap_or(f64::INFINITY);
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Result<(), FmuError> {
        if self.phase != Phase::Instantiated {
            return err(format!("fmi2EnterInitializationMode in phase {:?}", self.phase));
        }
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// The configuration with the parameters applied.
    fn configured(&self) -> PlantConfig {
        let mut cfg = self.base.clone();
        cfg.object.mass = self.params[0];
        cfg.hydraulics.supply_pressure = self.params[1];
        let s = self.params[2];
        match cfg.friction.model {
            FrictionModel::Viscous => cfg.friction.k_damp *= s,
            FrictionModel::Lugre => {
                cfg.friction.f_st *= s;
                cfg.friction.f_sl *= s;
                cfg.friction.sigma2 *= s;
            }
            FrictionModel::None => {}
        }
        cfg
    }

    /// `fmi2ExitInitializationMode`: the plant is built with the parameters and starts at the
    /// configuration's initial state (at rest, pressures in static equilibrium).
    pub fn exit_initialization(&mut self) -> Result<(), FmuError> {
        if self.phase != Phase::Initialization {
            return err(format!("fmi2ExitInitializationMode in phase {:?}", self.phase));
        }
        let plant = Plant::new(&self.configured()).map_err(|e| FmuError(format!("the parameters give an invalid plant: {e}")))?;
        self.x = plant.initial_state().map_err(|e| FmuError(format!("the initial state: {e}")))?;
        self.x_next = self.x.clone();
        self.rk4 = Rk4::new(self.x.len());
        if let Kind::Loop { controller, .. } = &self.kind {
            // the controller's model is the scenario's: the parameters change the plant only
            let nominal = Plant::new(&self.base).map_err(|e| FmuError(e.to_string()))?;
            let controller = planar_controller(&nominal, controller).map_err(|e| FmuError(format!("the controller: {e}")))?;
            let opts = self.loop_options()?;
            let mut session = Session::new(&plant, controller.as_ref(), &self.x, &opts, self.stop).map_err(|e| FmuError(format!("the closed loop cannot start: {e}")))?;
            session.set_reference_offset(self.shift);
            self.run = Some(LoopRun { controller, session });
        }
        self.plant = Some(plant);
        self.refresh_outputs()?;
        self.phase = Phase::StepMode;
        Ok(())
    }

    /// The closed loop's options with the solver parameters applied.
    fn loop_options(&self) -> Result<SimOptions, FmuError> {
        let Kind::Loop { options, .. } = &self.kind else { unreachable!("a closed loop's options") };
        let (_, _, ratio) = loop_defaults(&self.base, options);
        let (step, tol) = (self.params[Param::SolverStep as usize], self.params[Param::SolverTolerance as usize]);
        let mut opts = *options;
        opts.integrator = match options.integrator {
            _ if tol == 0.0 => IntegratorKind::Rk4 { dt: step },
            IntegratorKind::Dopri5 { .. } => IntegratorKind::Dopri5 { rtol: tol, atol: tol * ratio, h_max: step },
            IntegratorKind::Rodas4 { .. } => IntegratorKind::Rodas4 { rtol: tol, atol: tol * ratio, h_max: step },
            IntegratorKind::Tsit5 { .. } | IntegratorKind::Rk4 { .. } => IntegratorKind::Tsit5 { rtol: tol, atol: tol * ratio, h_max: step },
        };
        opts.validate().map_err(|e| FmuError(format!("the solver parameters (solver_step {step} s, solver_tolerance {tol}): {e}")))?;
        Ok(opts)
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<(), FmuError> {
        if self.phase != Phase::StepMode {
            return err(format!("fmi2Terminate in phase {:?}", self.phase));
        }
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the instantiated phase with the default parameters and zero inputs.
    pub fn reset(&mut self) {
        let (base, kind) = (self.base.clone(), self.kind.clone());
        *self = Instance::of_kind(base, kind).expect("the configuration was valid at instantiation");
    }

    /// `fmi2SetReal` of one variable.
    pub fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
        let var = self.variable(vr)?.clone();
        if !value.is_finite() {
            return err(format!("{} = {value}: not a finite number", var.name));
        }
        match var.slot {
            Slot::Param(p) => {
                if !matches!(self.phase, Phase::Instantiated | Phase::Initialization) {
                    return err(format!("parameter {} can only be set before fmi2ExitInitializationMode", var.name));
                }
                let positive = matches!(p, Param::PayloadMass | Param::SupplyPressure | Param::SolverStep);
                if (positive && value <= 0.0) || value < 0.0 {
                    return err(format!("{} = {value}: must be {}", var.name, if positive { "> 0" } else { ">= 0" }));
                }
                self.params[p as usize] = value;
            }
            Slot::Valve(k) => self.u[k] = value,
            Slot::Wrench(i) => self.f_ext[i] = value,
            Slot::Shift(i) => {
                self.shift[i] = value;
                if let Some(run) = &mut self.run {
                    run.session.set_reference_offset(self.shift);
                }
            }
            Slot::Out(_) => return err(format!("{} is an output: it cannot be set", var.name)),
        }
        if matches!(self.phase, Phase::StepMode) && matches!(var.slot, Slot::Valve(_) | Slot::Wrench(_) | Slot::Shift(_)) {
            // outputs with direct feedthrough: the contact forces of the wrench, the loop's reference and valves
            self.refresh_outputs()?;
        }
        Ok(())
    }

    fn refresh_outputs(&mut self) -> Result<(), FmuError> {
        let plant = self.plant.as_ref().expect("stepping has a plant");
        if let Some(run) = &mut self.run {
            self.x.copy_from_slice(&run.session.state()[..plant.n_states()]);
            run.session.input(plant, run.controller.as_ref(), &mut self.u).map_err(|e| FmuError(format!("the controller at t = {} s: {e}", self.t)))?;
            self.x_d = run.session.reference(run.controller.as_ref(), run.session.time());
        }
        self.out = Some(plant.outputs_with_wrench(&self.x, &self.u, &self.f_ext).map_err(|e| FmuError(e.to_string()))?);
        Ok(())
    }

    /// `fmi2GetReal` of one variable.
    pub fn get_real(&self, vr: u32) -> Result<f64, FmuError> {
        let var = self.variable(vr)?;
        Ok(match var.slot {
            Slot::Param(p) => self.params[p as usize],
            Slot::Valve(k) => self.u[k],
            Slot::Wrench(i) => self.f_ext[i],
            Slot::Shift(i) => self.shift[i],
            Slot::Out(o) => {
                let Some(out) = &self.out else {
                    return err(format!("{} is computed at fmi2ExitInitializationMode: not available in phase {:?}", var.name, self.phase));
                };
                match o {
                    Out::Pose(i) => out.pose[i],
                    Out::Velocity(i) => out.pose_rate[i],
                    Out::Piston(k) => out.x_piston[k],
                    Out::PIn(k) => out.p_in[k],
                    Out::POut(k) => out.p_out[k],
                    Out::Contact(i, j) => out.f_c[i][j],
                    Out::Internal(j) => out.f_int[j],
                    Out::Lift(i) => out.f_c[i][1],
                    Out::Reference(i) => self.x_d[i],
                    Out::Valve(k) => self.u[k],
                }
            }
        })
    }

    /// `fmi2DoStep` from `t` (the current communication point) over `h` seconds.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        if self.phase != Phase::StepMode {
            return err(format!("fmi2DoStep in phase {:?} (initialize first)", self.phase));
        }
        if !(h.is_finite() && h > 0.0) {
            return err(format!("fmi2DoStep: communication step {h} s must be positive and finite"));
        }
        if (t - self.t).abs() > 1e-9 * (1.0 + self.t.abs()) {
            return err(format!("fmi2DoStep at t = {t} s, but the FMU is at {} s (without fmi2SetFMUstate it cannot go back)", self.t));
        }
        if self.run.is_some() {
            return self.loop_step(h);
        }
        let plant = self.plant.as_ref().expect("stepping has a plant");
        let sys = Held { plant, u: &self.u, f_ext: self.f_ext };
        let (step, rtol) = (self.params[Param::SolverStep as usize], self.params[Param::SolverTolerance as usize]);
        self.x_next.copy_from_slice(&self.x);
        let x = &mut self.x_next;
        let res = if rtol > 0.0 {
            // a fresh tsit5 each step: its first-same-as-last rate would be stale once the host
            // changes an input at the communication point
            Erk54::new(&TSIT5, x.len(), rtol, rtol * 1e-2, step).integrate(&sys, t, t + h, x)
        } else {
            self.rk4.integrate(&sys, t, t + h, x, step)
        };
        let checked = res.and_then(|_| plant.check_inputs(x, &self.u));
        if let Err(e) = checked {
            self.phase = Phase::Error;
            return err(format!("the step from t = {t} s failed: {e}"));
        }
        std::mem::swap(&mut self.x, &mut self.x_next);
        self.t = t + h;
        self.refresh_outputs()
    }

    /// The closed loop's step over `h`: whole controller periods of the core's loop.
    fn loop_step(&mut self, h: f64) -> Result<(), FmuError> {
        let plant = self.plant.as_ref().expect("stepping has a plant");
        let run = self.run.as_mut().expect("a closed loop");
        let period = run.session.options().period;
        let n = (h / period).round();
        if n < 1.0 || (n * period - h).abs() > 1e-9 * h {
            return err(format!("fmi2DoStep: communication step {h} s is not a whole number of controller periods ({period} s): the controller samples at its own period"));
        }
        for _ in 0..n as usize {
            let t = run.session.time();
            let res = match run.session.sample(plant, run.controller.as_ref(), &mut NoRecord, false, true) {
                Ok(inner) => inner,
                Err(e) => Err(e),
            };
            if let Err(e) = res {
                self.phase = Phase::Error;
                return err(format!("the closed loop failed in the period from t = {t} s: {e}"));
            }
        }
        self.t = run.session.time();
        self.refresh_outputs()
    }
}
