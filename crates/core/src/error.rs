//! Error type of the core: every failure names what went wrong and where.

use thiserror::Error;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// All errors the numerical core can report.
///
/// The variants carry structured fields so that the Python bindings can map
/// them onto `cohydra.ConfigError`, `cohydra.StateError` and
/// `cohydra.SimulationError` without parsing messages.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A configuration value is missing, malformed or physically meaningless.
    #[error("invalid configuration field `{field}`: {message}")]
    Config {
        /// Dotted path of the offending field, e.g. `robots[1].link_masses[2]`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A pose cannot be reached by a robot (inverse kinematics has no solution
    /// on the configured elbow branch, or leaves the joint range).
    #[error("robot {robot}: {message}")]
    Unreachable {
        /// Index of the robot (0-based).
        robot: usize,
        /// Why the pose is not reachable.
        message: String,
    },
    /// The static initial load needs a chamber pressure outside `[P_e, P_s]`.
    #[error("infeasible initial load: cylinder {cylinder} needs p_in = {p_in:.4e} Pa, outside [P_e, P_s] = [{p_min:.4e}, {p_max:.4e}] Pa (hydraulics.return_pressure, hydraulics.supply_pressure)")]
    InfeasibleInitialState {
        /// Flat cylinder index (robot-major, 0-based).
        cylinder: usize,
        /// Blind-side pressure the load would need (Pa).
        p_in: f64,
        /// Lower admissible bound (Pa).
        p_min: f64,
        /// Upper admissible bound (Pa).
        p_max: f64,
    },
    /// A state, input or parameter array has the wrong length.
    #[error("`{what}` has length {got}, expected {expected}")]
    Shape {
        /// Name of the array.
        what: String,
        /// Length received.
        got: usize,
        /// Length expected.
        expected: usize,
    },
    /// A state or input entry is NaN or infinite.
    #[error("`{what}` entry {index} ({name}) is not finite: {value}")]
    NonFinite {
        /// Name of the array (`state`, `u`, …).
        what: String,
        /// Index of the entry.
        index: usize,
        /// Human-readable name of the entry.
        name: String,
        /// The value found.
        value: f64,
    },
    /// The run was stopped from outside (the progress callback asked for it: Ctrl-C, a cancelled
    /// batch) at simulated time `t`; nothing is wrong with the model.
    #[error("interrupted at t = {t:.6} s")]
    Interrupted {
        /// Simulated time when the loop noticed the request (s).
        t: f64,
    },
    /// The adaptive integrator hit one of its step limits (`StepLimits`: the smallest step, the step
    /// budget of the run or of a period) at simulated time `t`: the closed loop is too stiff for the
    /// method, or unstable.
    #[error("{message} at t = {t:.6} s")]
    StepLimit {
        /// Simulated time reached (s).
        t: f64,
        /// The step size when the limit was hit (s).
        h: f64,
        /// Index of the state with the largest scaled error estimate in the last step (the stiffest).
        state: usize,
        /// Which limit, with its value; the loops add the state's name.
        message: String,
    },
    /// A simulation could not continue.
    #[error("simulation failed at t = {t:.6} s: {message}")]
    Simulation {
        /// Time at which it failed (s).
        t: f64,
        /// What happened.
        message: String,
    },
}

impl Error {
    /// Shorthand for a configuration error.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Config { field: field.into(), message: message.into() }
    }
}
