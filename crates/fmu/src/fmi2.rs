//! The C types of the FMI 2.0 standard (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`), platform
//! "default": reals are `double`, integers and booleans `int`, strings `const char*`.

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance pointer handed to the host.
pub type Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the host's pointer, passed back to its callbacks.
pub type ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`.
pub type FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type ValueReference = c_uint;
/// `fmi2Real`.
pub type Real = f64;
/// `fmi2Integer`.
pub type Integer = c_int;
/// `fmi2Boolean` (0 false, else true).
pub type Boolean = c_int;
/// `fmi2String`.
pub type FmiString = *const c_char;
/// `fmi2Byte`.
pub type Byte = c_char;

/// `fmi2Status`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// All well.
    Ok = 0,
    /// Something to look at, the results are usable.
    Warning = 1,
    /// The step was not done (the host may retry smaller).
    Discard = 2,
    /// The call failed; the instance can only be reset or freed.
    Error = 3,
    /// The instance is unusable.
    Fatal = 4,
    /// An asynchronous step is running (never returned here).
    Pending = 5,
}

/// `fmi2Type`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmuType {
    /// Model exchange (not offered).
    ModelExchange = 0,
    /// Co-simulation.
    CoSimulation = 1,
}

/// `fmi2StatusKind`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusKind {
    /// Status of the last `fmi2DoStep`.
    DoStepStatus = 0,
    /// The pending status string.
    PendingStatus = 1,
    /// Time of the last successful step.
    LastSuccessfulTime = 2,
    /// Whether the slave asks to terminate.
    Terminated = 3,
}

/// `fmi2CallbackLogger`: `logger(env, instanceName, status, category, message, ...)`, a printf-style format.
pub type CallbackLogger = Option<unsafe extern "C" fn(ComponentEnvironment, FmiString, Status, FmiString, FmiString, ...)>;
/// `fmi2CallbackAllocateMemory`.
pub type CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
/// `fmi2CallbackFreeMemory`.
pub type CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
/// `fmi2StepFinished`.
pub type StepFinished = Option<unsafe extern "C" fn(ComponentEnvironment, Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct CallbackFunctions {
    /// The host's logger (mandatory in the standard; a null one is tolerated here).
    pub logger: CallbackLogger,
    /// Memory allocation (unused: the instance allocates with Rust's allocator).
    pub allocate_memory: CallbackAllocateMemory,
    /// Memory release (unused).
    pub free_memory: CallbackFreeMemory,
    /// Asynchronous step completion (unused: steps are synchronous).
    pub step_finished: StepFinished,
    /// The host's environment pointer.
    pub component_environment: ComponentEnvironment,
}
