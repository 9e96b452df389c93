//! The FMI 2.0 Co-Simulation C API. Each function checks its pointers, converts, calls the safe
//! [`Instance`] and maps a failure to `fmi2Error` with a message through the host's logger — a bad
//! call never crashes the host (panics are caught at this boundary too).
//!
//! The instance's resources folder holds `plant.json` (the plant configuration, the core's schema),
//! `fmu.json` (`{"guid": …}`) and, for a closed-loop FMU, `loop.json` (`{"controller": the
//! controller document, "simulation": the simulation table}`, the core's schemas);
//! `fmi2Instantiate` reads them and refuses a GUID that differs.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::fmi2::{Boolean, Byte, CallbackFunctions, CallbackLogger, Component, ComponentEnvironment, FmiString, FmuState, FmuType, Integer, Real, Status, StatusKind, ValueReference};

/// A status kind from the host (an out-of-range value is an error, not undefined behaviour).
fn status_kind(k: c_int) -> Option<StatusKind> {
    [StatusKind::DoStepStatus, StatusKind::PendingStatus, StatusKind::LastSuccessfulTime, StatusKind::Terminated].get(usize::try_from(k).ok()?).copied()
}
use crate::instance::{FmuError, Instance, Phase};

/// What the host's `fmi2Component` points to.
pub struct Slave {
    /// The model.
    pub inst: Instance,
    name: CString,
    logger: CallbackLogger,
    env: ComponentEnvironment,
    logging_on: bool,
    last_status: Status,
}

impl Slave {
    fn log(&self, status: Status, category: &str, message: &str) {
        if !self.logging_on && status == Status::Ok {
            return;
        }
        log_to(self.logger, self.env, &self.name, status, category, message);
    }
}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).expect("no interior NUL")
}

/// Log through the host's logger with the message as a `%s` argument (never as the format).
fn log_to(logger: CallbackLogger, env: ComponentEnvironment, name: &CStr, status: Status, category: &str, message: &str) {
    if let Some(f) = logger {
        let (cat, msg, fmt) = (c_string(category), c_string(message), c_string("%s"));
        // SAFETY: the host's logger is called with valid NUL-terminated strings and a "%s" format.
        unsafe { f(env, name.as_ptr(), status, cat.as_ptr(), fmt.as_ptr(), msg.as_ptr()) };
    }
}

/// The slave behind a component pointer, or None for a null pointer.
unsafe fn slave<'a>(c: Component) -> Option<&'a mut Slave> {
    (c as *mut Slave).as_mut()
}

/// Run `f` on the slave: an error is logged and returned as `fmi2Error` (the phase becomes Error for
/// failures that leave the instance unusable); a panic is caught and reported as `fmi2Fatal`.
unsafe fn call(c: Component, what: &str, f: impl FnOnce(&mut Slave) -> Result<(), FmuError>) -> Status {
    let Some(s) = slave(c) else { return Status::Error };
    let res = catch_unwind(AssertUnwindSafe(|| f(&mut *s)));
    let status = match res {
        Ok(Ok(())) => Status::Ok,
        Ok(Err(e)) => {
            s.log(Status::Error, "logStatusError", &format!("{what}: {e}"));
            Status::Error
        }
        Err(_) => {
            s.log(Status::Fatal, "logStatusFatal", &format!("{what}: internal error (panic)"));
            s.inst.phase = Phase::Error;
            Status::Fatal
        }
    };
    s.last_status = status;
    status
}

/// The path of a `file://` resource location (a plain path is accepted too).
fn resource_dir(location: &str) -> Result<PathBuf, FmuError> {
    let rest = location.strip_prefix("file://").unwrap_or(location);
    let rest = rest.strip_prefix("localhost").unwrap_or(rest);
    let mut bytes = Vec::new();
    let raw = rest.as_bytes();
    let mut i = 0;
    while i < raw.len() {
        if raw[i] == b'%' && i + 2 < raw.len() {
            let hex = std::str::from_utf8(&raw[i + 1..i + 3]).ok().and_then(|h| u8::from_str_radix(h, 16).ok());
            if let Some(b) = hex {
                bytes.push(b);
                i += 3;
                continue;
            }
        }
        bytes.push(raw[i]);
        i += 1;
    }
    let path = String::from_utf8(bytes).map_err(|_| FmuError(format!("resource location {location:?} is not UTF-8")))?;
    Ok(PathBuf::from(path))
}

/// Read the instance's resources: the plant configuration and the GUID.
fn load(location: &str, guid: &str) -> Result<Instance, FmuError> {
    let dir = resource_dir(location)?;
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).map_err(|e| FmuError(format!("cannot read {}: {e}", dir.join(name).display())));
    let meta: serde_json::Value = serde_json::from_str(&read("fmu.json")?).map_err(|e| FmuError(format!("fmu.json: {e}")))?;
    let want = meta.get("guid").and_then(|g| g.as_str()).unwrap_or_default();
    if want != guid {
        return Err(FmuError(format!("GUID {guid:?} does not match this FMU's {want:?} (modelDescription.xml and the binary differ)")));
    }
    let json = |name: &str| -> Result<serde_json::Value, FmuError> { serde_json::from_str(&read(name)?).map_err(|e| FmuError(format!("{name}: {e}"))) };
    let cfg = cohydra_core::config::from_json_value("plant", json("plant.json")?).map_err(|e| FmuError(e.to_string()))?;
    if !dir.join("loop.json").exists() {
        return Instance::new(cfg);
    }
    let (controller, options) = crate::instance::loop_document(&json("loop.json")?)?;
    Instance::new_loop(cfg, controller, options)
}


unsafe fn str_arg<'a>(p: FmiString) -> &'a str {
    if p.is_null() {
        ""
    } else {
        CStr::from_ptr(p).to_str().unwrap_or("")
    }
}

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> FmiString {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> FmiString {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: a co-simulation instance, or null (with a logged reason).
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(instance_name: FmiString, fmu_type: c_int, guid: FmiString, resource_location: FmiString, functions: *const CallbackFunctions, _visible: Boolean, logging_on: Boolean) -> Component {
    let (logger, env) = functions.as_ref().map_or((None, std::ptr::null_mut()), |f| (f.logger, f.component_environment));
    let name = c_string(str_arg(instance_name));
    let fail = |msg: &str| {
        log_to(logger, env, &name, Status::Error, "logStatusError", msg);
        std::ptr::null_mut()
    };
    if fmu_type != FmuType::CoSimulation as c_int {
        return fail("fmi2Instantiate: this FMU is for co-simulation only");
    }
    let (location, guid) = (str_arg(resource_location).to_string(), str_arg(guid).to_string());
    match catch_unwind(|| load(&location, &guid)) {
        Ok(Ok(inst)) => Box::into_raw(Box::new(Slave { inst, name, logger, env, logging_on: logging_on != 0, last_status: Status::Ok })) as Component,
        Ok(Err(e)) => fail(&format!("fmi2Instantiate: {e}")),
        Err(_) => fail("fmi2Instantiate: internal error (panic)"),
    }
}

/// `fmi2FreeInstance`.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if !c.is_null() {
        drop(Box::from_raw(c as *mut Slave));
    }
}

/// `fmi2SetDebugLogging`: on or off (categories are not distinguished).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(c: Component, logging_on: Boolean, _n: usize, _categories: *const FmiString) -> Status {
    call(c, "fmi2SetDebugLogging", |s| {
        s.logging_on = logging_on != 0;
        Ok(())
    })
}

/// `fmi2SetupExperiment` (the tolerance of the host is not used: the solver tolerance is a parameter).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(c: Component, _tol_defined: Boolean, _tol: Real, start: Real, stop_defined: Boolean, stop: Real) -> Status {
    call(c, "fmi2SetupExperiment", |s| s.inst.setup(start, (stop_defined != 0).then_some(stop)))
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    call(c, "fmi2EnterInitializationMode", |s| s.inst.enter_initialization())
}

/// `fmi2ExitInitializationMode`.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    call(c, "fmi2ExitInitializationMode", |s| s.inst.exit_initialization())
}

/// `fmi2Terminate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
    call(c, "fmi2Terminate", |s| s.inst.terminate())
}

/// `fmi2Reset`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
    call(c, "fmi2Reset", |s| {
        s.inst.reset();
        Ok(())
    })
}

/// `nvr` value references and their values as slices (null with `nvr` > 0 is an error).
unsafe fn slices<'a, T>(vr: *const ValueReference, nvr: usize, values: *const T) -> Result<(&'a [ValueReference], &'a [T]), FmuError> {
    if nvr == 0 {
        return Ok((&[], &[]));
    }
    if vr.is_null() || values.is_null() {
        return Err(FmuError("null value reference or value array".into()));
    }
    Ok((std::slice::from_raw_parts(vr, nvr), std::slice::from_raw_parts(values, nvr)))
}

/// `fmi2GetReal`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Real) -> Status {
    call(c, "fmi2GetReal", |s| {
        let (refs, _) = slices(vr, nvr, value as *const Real)?;
        for (k, &r) in refs.iter().enumerate() {
            *value.add(k) = s.inst.get_real(r)?;
        }
        Ok(())
    })
}

/// `fmi2SetReal`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: Component, vr: *const ValueReference, nvr: usize, value: *const Real) -> Status {
    call(c, "fmi2SetReal", |s| {
        let (refs, vals) = slices(vr, nvr, value)?;
        for (&r, &v) in refs.iter().zip(vals) {
            s.inst.set_real(r, v)?;
        }
        Ok(())
    })
}

fn no_such(kind: &str) -> Result<(), FmuError> {
    Err(FmuError(format!("this FMU has no {kind} variables (every variable is a real)")))
}

/// `fmi2GetInteger`: no integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: Component, _vr: *const ValueReference, nvr: usize, _value: *mut Integer) -> Status {
    call(c, "fmi2GetInteger", |_| if nvr == 0 { Ok(()) } else { no_such("integer") })
}

/// `fmi2SetInteger`: no integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: Component, _vr: *const ValueReference, nvr: usize, _value: *const Integer) -> Status {
    call(c, "fmi2SetInteger", |_| if nvr == 0 { Ok(()) } else { no_such("integer") })
}

/// `fmi2GetBoolean`: no boolean variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: Component, _vr: *const ValueReference, nvr: usize, _value: *mut Boolean) -> Status {
    call(c, "fmi2GetBoolean", |_| if nvr == 0 { Ok(()) } else { no_such("boolean") })
}

/// `fmi2SetBoolean`: no boolean variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(c: Component, _vr: *const ValueReference, nvr: usize, _value: *const Boolean) -> Status {
    call(c, "fmi2SetBoolean", |_| if nvr == 0 { Ok(()) } else { no_such("boolean") })
}

/// `fmi2GetString`: no string variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: Component, _vr: *const ValueReference, nvr: usize, _value: *mut FmiString) -> Status {
    call(c, "fmi2GetString", |_| if nvr == 0 { Ok(()) } else { no_such("string") })
}

/// `fmi2SetString`: no string variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: Component, _vr: *const ValueReference, nvr: usize, _value: *const FmiString) -> Status {
    call(c, "fmi2SetString", |_| if nvr == 0 { Ok(()) } else { no_such("string") })
}

fn unsupported(what: &str) -> Result<(), FmuError> {
    Err(FmuError(format!("{what} is not supported by this FMU (modelDescription.xml says so)")))
}

/// `fmi2GetFMUstate`: not supported (canGetAndSetFMUstate = false).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, _state: *mut FmuState) -> Status {
    call(c, "fmi2GetFMUstate", |_| unsupported("fmi2GetFMUstate"))
}

/// `fmi2SetFMUstate`: not supported.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, _state: FmuState) -> Status {
    call(c, "fmi2SetFMUstate", |_| unsupported("fmi2SetFMUstate"))
}

/// `fmi2FreeFMUstate`: not supported.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, _state: *mut FmuState) -> Status {
    call(c, "fmi2FreeFMUstate", |_| unsupported("fmi2FreeFMUstate"))
}

/// `fmi2SerializedFMUstateSize`: not supported.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Component, _state: FmuState, _size: *mut usize) -> Status {
    call(c, "fmi2SerializedFMUstateSize", |_| unsupported("fmi2SerializedFMUstateSize"))
}

/// `fmi2SerializeFMUstate`: not supported.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Component, _state: FmuState, _bytes: *mut Byte, _size: usize) -> Status {
    call(c, "fmi2SerializeFMUstate", |_| unsupported("fmi2SerializeFMUstate"))
}

/// `fmi2DeSerializeFMUstate`: not supported.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Component, _bytes: *const Byte, _size: usize, _state: *mut FmuState) -> Status {
    call(c, "fmi2DeSerializeFMUstate", |_| unsupported("fmi2DeSerializeFMUstate"))
}

/// `fmi2GetDirectionalDerivative`: not supported (providesDirectionalDerivative = false).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: Component, _u: *const ValueReference, _nu: usize, _z: *const ValueReference, _nz: usize, _dz: *const Real, _du: *mut Real) -> Status {
    call(c, "fmi2GetDirectionalDerivative", |_| unsupported("fmi2GetDirectionalDerivative"))
}

/// `fmi2SetRealInputDerivatives`: not supported (canInterpolateInputs = false).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: Component, _vr: *const ValueReference, _nvr: usize, _order: *const Integer, _value: *const Real) -> Status {
    call(c, "fmi2SetRealInputDerivatives", |_| unsupported("fmi2SetRealInputDerivatives"))
}

/// `fmi2GetRealOutputDerivatives`: not supported (maxOutputDerivativeOrder = 0).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: Component, _vr: *const ValueReference, _nvr: usize, _order: *const Integer, _value: *mut Real) -> Status {
    call(c, "fmi2GetRealOutputDerivatives", |_| unsupported("fmi2GetRealOutputDerivatives"))
}

/// `fmi2DoStep`: integrate over the communication step with the inputs held.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(c: Component, current: Real, step: Real, _no_set_prior: Boolean) -> Status {
    call(c, "fmi2DoStep", |s| s.inst.do_step(current, step))
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
    call(c, "fmi2CancelStep", |_| unsupported("fmi2CancelStep (steps are synchronous)"))
}

/// `fmi2GetStatus`: the status of the last call for `fmi2DoStepStatus`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, value: *mut Status) -> Status {
    let last = slave(c).map(|s| s.last_status);
    call(c, "fmi2GetStatus", |_| match (status_kind(kind), last) {
        (Some(StatusKind::DoStepStatus), Some(st)) if !value.is_null() => {
            *value = st;
            Ok(())
        }
        _ => Err(FmuError(format!("fmi2GetStatus: status kind {kind} is not available"))),
    })
}

/// `fmi2GetRealStatus`: the time of the last successful step for `fmi2LastSuccessfulTime`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut Real) -> Status {
    call(c, "fmi2GetRealStatus", |s| match status_kind(kind) {
        Some(StatusKind::LastSuccessfulTime) if !value.is_null() => {
            *value = s.inst.time();
            Ok(())
        }
        _ => Err(FmuError(format!("fmi2GetRealStatus: status kind {kind} is not available"))),
    })
}

/// `fmi2GetIntegerStatus`: none.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, _value: *mut Integer) -> Status {
    call(c, "fmi2GetIntegerStatus", |_| Err(FmuError(format!("fmi2GetIntegerStatus: status kind {kind} is not available"))))
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is false (the FMU never asks to stop).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, value: *mut Boolean) -> Status {
    call(c, "fmi2GetBooleanStatus", |_| match status_kind(kind) {
        Some(StatusKind::Terminated) if !value.is_null() => {
            *value = 0;
            Ok(())
        }
        _ => Err(FmuError(format!("fmi2GetBooleanStatus: status kind {kind} is not available"))),
    })
}

/// `fmi2GetStringStatus`: none.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, _value: *mut FmiString) -> Status {
    call(c, "fmi2GetStringStatus", |_| Err(FmuError(format!("fmi2GetStringStatus: status kind {kind} is not available"))))
}
