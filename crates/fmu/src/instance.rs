//! One FMU instance of the plant, in safe Rust: parameters, held inputs, the state, the FMI 2.0
//! phase machine and the step. The C API (`api`) only converts pointers and statuses around it.
//!
//! Between two communication points the valve voltages and the external wrench are held (zero-order
//! hold, as the host's step defines them) and the plant ẋ = f(x, u, F_ext) (2.39), (2.19)–(2.20) is
//! integrated by the core's RK4 at the solver step, or by its adaptive tsit5 at the solver tolerance.

use cohydra_core::config::FrictionModel;
use cohydra_core::model::Outputs;
use cohydra_core::sim::{Erk54, Rk4, System, TSIT5};
use cohydra_core::{Plant, PlantConfig};
use nalgebra::Vector3;

use crate::variables::{default_params, plant_variables, Out, Param, Slot, Variable};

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

/// One instance: its own configuration, parameters, inputs and state (instances share nothing).
pub struct Instance {
    base: PlantConfig,
    variables: Vec<Variable>,
    params: [f64; 5],
    u: Vec<f64>,
    f_ext: Vector3<f64>,
    plant: Option<Plant>,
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
        let plant = Plant::new(&base).map_err(|e| FmuError(format!("the FMU's plant configuration: {e}")))?;
        let n = plant.n_robots();
        let params = default_params(&base);
        Ok(Instance {
            variables: plant_variables(n, params),
            params,
            u: vec![0.0; plant.n_cyl()],
            f_ext: Vector3::zeros(),
            plant: None,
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

    /// `fmi2SetupExperiment`: the start time.
    pub fn setup(&mut self, start: f64) -> Result<(), FmuError> {
        if self.phase != Phase::Instantiated {
            return err(format!("fmi2SetupExperiment in phase {:?} (only after instantiation)", self.phase));
        }
        if !start.is_finite() {
            return err(format!("fmi2SetupExperiment: start time {start} is not finite"));
        }
        self.t = start;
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
        self.out = Some(plant.outputs_with_wrench(&self.x, &self.u, &self.f_ext).map_err(|e| FmuError(e.to_string()))?);
        self.plant = Some(plant);
        self.phase = Phase::StepMode;
        Ok(())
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
        let base = self.base.clone();
        *self = Instance::new(base).expect("the configuration was valid at instantiation");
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
            Slot::Out(_) => return err(format!("{} is an output: it cannot be set", var.name)),
        }
        if matches!(self.phase, Phase::StepMode) && matches!(var.slot, Slot::Valve(_) | Slot::Wrench(_)) {
            self.refresh_outputs()?; // outputs with direct feedthrough of the wrench (contact forces)
        }
        Ok(())
    }

    fn refresh_outputs(&mut self) -> Result<(), FmuError> {
        let plant = self.plant.as_ref().expect("stepping has a plant");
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
}
