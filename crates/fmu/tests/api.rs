//! The FMI 2.0 C API called as a host calls it: instantiation from resources, the phases, stepping
//! against the core's own sampled loop, isolation of instances, and bad calls that must return
//! `fmi2Error` with a logged message (never a crash).

use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use cohydra_core::config::magnum;
use cohydra_core::control::{Controller, Measurement};
use cohydra_core::sim::{simulate, IntegratorKind, Mode, SimOptions, XcMethod};
use cohydra_core::Plant;
use cohydra_fmu::api::*;
use cohydra_fmu::fmi2::{CallbackFunctions, CallbackLogger, Component, ComponentEnvironment, FmuType, Status};
use cohydra_fmu::plant_variables;
use nalgebra::Vector3;

const GUID: &str = "{test-guid-0001}";

/// Messages logged by the FMU, per test (the environment pointer is the test's own vector).
type Log = Mutex<Vec<(Status, String)>>;

/// A logger with the fixed arguments and the one `%s` argument the FMU passes. The FMI logger type
/// is variadic, which stable Rust cannot define; on x86-64 and aarch64 a variadic call with one
/// pointer argument reaches this non-variadic function with the same registers.
unsafe extern "C" fn logger(env: ComponentEnvironment, _name: *const c_char, status: Status, _cat: *const c_char, fmt: *const c_char, msg: *const c_char) {
    let log = &*(env as *const Log);
    assert_eq!(CStr::from_ptr(fmt).to_str().unwrap(), "%s", "the message is an argument, never the format");
    log.lock().unwrap().push((status, CStr::from_ptr(msg).to_string_lossy().into_owned()));
}

fn callbacks(log: &Log) -> CallbackFunctions {
    type Fixed = unsafe extern "C" fn(ComponentEnvironment, *const c_char, Status, *const c_char, *const c_char, *const c_char);
    type Variadic = unsafe extern "C" fn(ComponentEnvironment, *const c_char, Status, *const c_char, *const c_char, ...);
    // SAFETY: see `logger`.
    let logger: CallbackLogger = Some(unsafe { std::mem::transmute::<Fixed, Variadic>(logger as Fixed) });
    CallbackFunctions { logger, allocate_memory: None, free_memory: None, step_finished: None, component_environment: log as *const Log as *mut c_void }
}

/// A resources folder with the benchmark (ground off: the pose is held by the pistons alone).
fn resources(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cohydra-fmu-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.initial.pose = [1.15, -0.35, 0.0];
    std::fs::write(dir.join("plant.json"), serde_json::to_string(&cfg).unwrap()).unwrap();
    std::fs::write(dir.join("fmu.json"), format!("{{\"guid\": \"{GUID}\"}}")).unwrap();
    dir
}

fn uri(dir: &Path) -> CString {
    CString::new(format!("file://{}", dir.display())).unwrap()
}

unsafe fn instantiate(dir: &Path, guid: &str, log: &Log) -> Component {
    let (name, guid, loc) = (CString::new("inst").unwrap(), CString::new(guid).unwrap(), uri(dir));
    let cb = callbacks(log);
    fmi2Instantiate(name.as_ptr(), FmuType::CoSimulation as i32, guid.as_ptr(), loc.as_ptr(), &cb, 0, 0)
}

unsafe fn initialized(dir: &Path, log: &Log) -> Component {
    let c = instantiate(dir, GUID, log);
    assert!(!c.is_null(), "{:?}", log.lock().unwrap());
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Status::Ok);
    assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
    assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
    c
}

fn vr(name: &str) -> u32 {
    plant_variables(2, [0.0; 5]).iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

unsafe fn get(c: Component, name: &str) -> f64 {
    let (r, mut v) = (vr(name), 0.0);
    assert_eq!(fmi2GetReal(c, &r, 1, &mut v), Status::Ok);
    v
}

unsafe fn set(c: Component, name: &str, v: f64) -> Status {
    let r = vr(name);
    fmi2SetReal(c, &r, 1, &v)
}

#[test]
fn version_and_platform() {
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
    }
}

#[test]
fn a_wrong_guid_or_missing_resources_give_no_instance_and_say_why() {
    let dir = resources("guid");
    let log = Log::default();
    unsafe {
        assert!(instantiate(&dir, "{another}", &log).is_null());
        assert!(instantiate(&dir.join("missing"), GUID, &log).is_null());
        let (name, guid, loc) = (CString::new("x").unwrap(), CString::new(GUID).unwrap(), uri(&dir));
        let cb = callbacks(&log);
        assert!(fmi2Instantiate(name.as_ptr(), FmuType::ModelExchange as i32, guid.as_ptr(), loc.as_ptr(), &cb, 0, 0).is_null());
    }
    let msgs = log.lock().unwrap();
    assert!(msgs[0].1.contains("GUID") && msgs[1].1.contains("fmu.json") && msgs[2].1.contains("co-simulation"), "{msgs:?}");
    assert!(msgs.iter().all(|(s, _)| *s == Status::Error));
}

#[test]
fn held_at_rest_by_closed_valves_it_stays() {
    let dir = resources("rest");
    let log = Log::default();
    unsafe {
        let c = initialized(&dir, &log);
        let y0 = get(c, "y_o");
        assert!((y0 + 0.35).abs() < 1e-12, "{y0}");
        for k in 0..50 {
            assert_eq!(fmi2DoStep(c, k as f64 * 1e-3, 1e-3, 1), Status::Ok);
        }
        assert!((get(c, "y_o") - y0).abs() < 1e-9 && get(c, "xdot_o").abs() < 1e-9);
        // the two arms carry the weight: the lifting forces sum to m g
        let lift = get(c, "lift[0]") + get(c, "lift[1]");
        let w = get(c, "payload_mass") * magnum().gravity;
        assert!((lift - w).abs() < 1e-6 * w, "{lift} vs {w}");
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(c, 2, &mut t), Status::Ok);
        assert!((t - 0.05).abs() < 1e-12);
        fmi2FreeInstance(c);
    }
}

/// A constant valve voltage, as a controller of the core's sampled loop.
struct Constant(Vec<f64>);
impl Controller for Constant {
    fn update(&self, _m: &Measurement, _xc: &[f64], u: &mut [f64], _dxc: &mut [f64]) -> cohydra_core::Result<()> {
        u.copy_from_slice(&self.0);
        Ok(())
    }
    fn reference(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
}

#[test]
fn steps_reproduce_the_cores_loop_with_held_inputs() {
    let dir = resources("step");
    let log = Log::default();
    let u = vec![0.02, -0.01, 0.015, -0.02, 0.01, 0.005];
    let (h, n, dt) = (1e-3, 40, 1e-4);
    let pose_fmu = unsafe {
        let c = initialized(&dir, &log);
        assert_eq!(set(c, "solver_step", dt), Status::Error, "a parameter is fixed after initialization");
        for (k, v) in u.iter().enumerate() {
            assert_eq!(set(c, &format!("u[{k}]"), *v), Status::Ok);
        }
        for k in 0..n {
            assert_eq!(fmi2DoStep(c, k as f64 * h, h, 1), Status::Ok);
        }
        let p = [get(c, "x_o"), get(c, "y_o"), get(c, "psi_o"), get(c, "p_in[3]")];
        fmi2FreeInstance(c);
        p
    };
    // the core's sampled loop: the same plant, the same input held, rk4 at the same step
    let mut cfg = magnum();
    cfg.ground.enabled = false;
    cfg.initial.pose = [1.15, -0.35, 0.0];
    let plant = Plant::new(&cfg).unwrap();
    let x0 = plant.initial_state().unwrap();
    let opts = SimOptions { duration: h * n as f64, period: h, integrator: IntegratorKind::Rk4 { dt }, record_every: 1, mode: Mode::Sampled, xc_method: XcMethod::Euler, limits: Default::default() };
    let tr = simulate(&plant, &Constant(u), &x0, &opts, &mut |_| true).unwrap();
    let last = tr.t.len() - 1;
    let x = &tr.state[last * plant.n_states()..(last + 1) * plant.n_states()];
    let moved = (x[1] - x0[1]).abs();
    assert!(moved > 1e-7, "the input moves the object ({moved} m)");
    for (a, b) in pose_fmu[..3].iter().zip(&x[..3]) {
        assert!((a - b).abs() < 1e-12, "FMU {a} vs core {b}");
    }
    assert!((pose_fmu[3] - x[6 + 3]).abs() < 1e-6 * x[9], "p_in[3]");
}

#[test]
fn instances_do_not_share_state() {
    let dir = resources("two");
    let log = Log::default();
    unsafe {
        let a = initialized(&dir, &log);
        let b = initialized(&dir, &log);
        assert_eq!(set(a, "u[0]", 0.05), Status::Ok);
        for k in 0..20 {
            assert_eq!(fmi2DoStep(a, k as f64 * 1e-3, 1e-3, 1), Status::Ok);
            assert_eq!(fmi2DoStep(b, k as f64 * 1e-3, 1e-3, 1), Status::Ok);
        }
        assert!((get(a, "x_piston[0]") - get(b, "x_piston[0]")).abs() > 1e-7);
        assert_eq!(get(b, "u[0]"), 0.0);
        assert!((get(b, "y_o") + 0.35).abs() < 1e-9, "b is still at rest");
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn bad_calls_are_errors_with_a_message() {
    let dir = resources("bad");
    let log = Log::default();
    unsafe {
        let c = initialized(&dir, &log);
        assert_eq!(set(c, "u[0]", f64::NAN), Status::Error);
        assert_eq!(fmi2DoStep(c, 0.0, -1e-3, 1), Status::Error);
        assert_eq!(fmi2DoStep(c, 0.5, 1e-3, 1), Status::Error, "not at the FMU's time");
        let (bad, mut v) = (10_000u32, 0.0);
        assert_eq!(fmi2GetReal(c, &bad, 1, &mut v), Status::Error);
        assert_eq!(set(c, "x_o", 1.0), Status::Error, "an output cannot be set");
        assert_eq!(fmi2GetReal(c, std::ptr::null(), 1, &mut v), Status::Error);
        assert_eq!(fmi2GetRealStatus(c, 99, &mut v), Status::Error, "an out-of-range status kind");
        assert_eq!(fmi2GetFMUstate(c, std::ptr::null_mut()), Status::Error);
        assert_eq!(fmi2SetupExperiment(std::ptr::null_mut(), 0, 0.0, 0.0, 0, 0.0), Status::Error);
        // after the errors the instance still steps
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), Status::Ok);
        // a negative payload before initialization is refused, naming the parameter
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(set(c, "payload_mass", -1.0), Status::Error);
        fmi2FreeInstance(c);
    }
    let msgs: Vec<String> = log.lock().unwrap().iter().map(|(_, m)| m.clone()).collect();
    let has = |s: &str| msgs.iter().any(|m| m.contains(s));
    assert!(has("u[0] = NaN"), "{msgs:?}");
    assert!(has("communication step -0.001"), "{msgs:?}");
    assert!(has("unknown value reference 10000"), "{msgs:?}");
    assert!(has("x_o is an output"), "{msgs:?}");
    assert!(has("payload_mass = -1"), "{msgs:?}");
}
