//! The FMI 3.0 C API. Every entry point on an instance goes through [`entry`]: the null
//! check, the panic guard (no panic crosses the C boundary; a panic becomes `fmi3Fatal`)
//! and the check of the call against the FMI state machine in one table ([`allowed`]). Functions of interface types this FMU does not
//! implement (Model Exchange, Scheduled Execution, clocks, derivatives, …) are exported
//! as FMI 3.0.1 requires and return `fmi3Error` with a log message.
#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use crate::description::INSTANTIATION_TOKEN;
use crate::model::Model;
use crate::variables::{self as v, Kind, Role};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const ERROR: Status = 3;
const FATAL: Status = 4;

type LogMessage = unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char);

/// The FMI states this FMU goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Created; parameters may be set.
    Instantiated,
    /// Between fmi3EnterInitializationMode and fmi3ExitInitializationMode.
    InitializationMode,
    /// Stepping with fmi3DoStep.
    StepMode,
    /// After fmi3Terminate: outputs may still be read.
    Terminated,
}

/// The calls whose allowed states differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// Setting a parameter (scene, fluid density or viscosity).
    SetParameter,
    /// Setting an input (the fluid velocity).
    SetInput,
    /// Reading a variable.
    Get,
    /// fmi3EnterInitializationMode.
    EnterInitializationMode,
    /// fmi3ExitInitializationMode.
    ExitInitializationMode,
    /// fmi3DoStep.
    DoStep,
    /// fmi3Terminate.
    Terminate,
    /// Getting or setting an FMU state.
    FmuState,
    /// Calls valid in every state of a live instance (logging, reset, structural reads,
    /// serializing a state already taken).
    Any,
    /// Structural parameters (nx, ny, nz): before initialization only (no configuration mode).
    SetStructural,
}

/// The FMI 3.0 co-simulation state machine (spec §4.2, without event and configuration
/// modes), for every call in one table.
pub fn allowed(op: Op, s: State) -> bool {
    use State::*;
    match op {
        Op::SetParameter => matches!(s, Instantiated | InitializationMode),
        Op::SetInput => matches!(s, Instantiated | InitializationMode | StepMode),
        Op::Get => matches!(s, InitializationMode | StepMode | Terminated),
        Op::EnterInitializationMode => s == Instantiated,
        Op::ExitInitializationMode => s == InitializationMode,
        Op::DoStep => s == StepMode,
        Op::Terminate => matches!(s, StepMode | InitializationMode),
        Op::FmuState => matches!(s, InitializationMode | StepMode | Terminated),
        Op::Any => true,
        Op::SetStructural => s == Instantiated,
    }
}

/// One instance.
pub struct Instance {
    name: String,
    state: State,
    model: Model,
    /// Parameters changed since the simulation was built.
    dirty: bool,
    log: Option<LogMessage>,
    env: *mut c_void,
    logging_on: bool,
    strings: Vec<CString>,
}

impl Instance {
    fn log(&self, status: Status, msg: &str) {
        if !(self.logging_on || status >= ERROR) {
            return;
        }
        if let Some(f) = self.log {
            let category = if status >= ERROR {
                "logStatusError"
            } else {
                "logEvents"
            };
            let (c, m) = (cstring(category), cstring(&format!("{}: {msg}", self.name)));
            // SAFETY: the importer gave this callback for this purpose; both strings live
            // until it returns.
            unsafe { f(self.env, status, c.as_ptr(), m.as_ptr()) };
        }
    }

    fn fail(&self, msg: &str) -> Status {
        self.log(ERROR, msg);
        ERROR
    }

    fn check(&self, op: Op, what: &str) -> Result<(), Status> {
        if allowed(op, self.state) {
            Ok(())
        } else {
            Err(self.fail(&format!("{what} is not allowed in state {:?}", self.state)))
        }
    }

    fn ensure_built(&mut self) -> Result<(), Status> {
        if self.model.sim.is_none() || self.dirty {
            if let Err(e) = self.model.build() {
                return Err(self.fail(&e));
            }
            self.dirty = false;
        }
        Ok(())
    }
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

/// Run `f` and turn a panic into `fmi3Fatal`.
fn guard<F: FnOnce() -> Status>(f: F) -> Status {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(FATAL)
}

/// The one entry of every call on an instance: the null check, the panic guard and the
/// state check of [`allowed`] for `op`, then `f`.
fn entry(inst: *mut c_void, op: Op, name: &str, f: impl FnOnce(&mut Instance) -> Status) -> Status {
    guard(|| {
        // SAFETY: the importer passes back the pointer fmi3InstantiateCoSimulation returned.
        let Some(i) = (unsafe { instance(inst) }) else {
            return ERROR;
        };
        if let Err(s) = i.check(op, name) {
            return s;
        }
        f(i)
    })
}

unsafe fn instance<'a>(p: *mut c_void) -> Option<&'a mut Instance> {
    // SAFETY: the importer passes back the pointer fmi3InstantiateCoSimulation returned.
    unsafe { (p as *mut Instance).as_mut() }
}

unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if n == 0 || p.is_null() {
        &[]
    } else {
        // SAFETY: the FMI API guarantees `n` valid elements at `p`.
        unsafe { std::slice::from_raw_parts(p, n) }
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> &'a mut [T] {
    if n == 0 || p.is_null() {
        &mut []
    } else {
        // SAFETY: the FMI API guarantees room for `n` elements at `p`.
        unsafe { std::slice::from_raw_parts_mut(p, n) }
    }
}

unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: FMI strings are NUL-terminated.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

#[no_mangle]
/// FMI 3.0 §2.2.4: the FMI version this binary implements.
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
/// FMI 3.0 §2.2.5: switch logging of non-error messages on or off.
pub unsafe extern "C" fn fmi3SetDebugLogging(
    inst: *mut c_void,
    logging_on: bool,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    entry(inst, Op::Any, "fmi3SetDebugLogging", |i| {
        i.logging_on = logging_on;
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §4.3.1: create a co-simulation instance (null on a wrong token or on event mode).
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required: *const u32,
    _n_required: usize,
    env: *mut c_void,
    log: Option<LogMessage>,
    _intermediate: *mut c_void,
) -> *mut c_void {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let name = unsafe { text(name) };
        let token = unsafe { text(token) };
        let say = |msg: &str| {
            if let Some(f) = log {
                let (c, m) = (
                    cstring("logStatusError"),
                    cstring(&format!("{name}: {msg}")),
                );
                // SAFETY: the importer's callback, with strings alive for the call.
                unsafe { f(env, ERROR, c.as_ptr(), m.as_ptr()) };
            }
        };
        if token != INSTANTIATION_TOKEN {
            say(&format!(
                "instantiation token {token:?} does not match this FMU's {INSTANTIATION_TOKEN:?}"
            ));
            return std::ptr::null_mut();
        }
        if event_mode_used {
            say("event mode was requested; this FMU has none (hasEventMode=false)");
            return std::ptr::null_mut();
        }
        let resources = PathBuf::from(unsafe { text(resource_path) });
        let dims = crate::packaged_dims(&resources);
        let inst = Box::new(Instance {
            name,
            state: State::Instantiated,
            model: Model::new(resources, dims),
            dirty: true,
            log,
            env,
            logging_on,
            strings: Vec::new(),
        });
        Box::into_raw(inst) as *mut c_void
    }));
    r.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
/// Model Exchange is not offered: returns null.
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _env: *mut c_void,
    _log: Option<LogMessage>,
) -> *mut c_void {
    std::ptr::null_mut()
}

#[no_mangle]
/// Scheduled Execution is not offered: returns null.
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _env: *mut c_void,
    _log: Option<LogMessage>,
    _clock_update: *mut c_void,
    _lock: *mut c_void,
    _unlock: *mut c_void,
) -> *mut c_void {
    std::ptr::null_mut()
}

#[no_mangle]
/// FMI 3.0 §2.2.4: free an instance made by fmi3InstantiateCoSimulation.
pub unsafe extern "C" fn fmi3FreeInstance(inst: *mut c_void) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if !inst.is_null() {
            // SAFETY: the pointer came from Box::into_raw in fmi3InstantiateCoSimulation.
            drop(unsafe { Box::from_raw(inst as *mut Instance) });
        }
    }));
}

#[no_mangle]
/// FMI 3.0 §2.2.6: build the DEM world from the scene and enter initialization (start time 0 only).
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    inst: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    entry(
        inst,
        Op::EnterInitializationMode,
        "fmi3EnterInitializationMode",
        |i| {
            if start_time != 0.0 {
                return i.fail(&format!("start time {start_time} s: this FMU starts at 0"));
            }
            if let Err(s) = i.ensure_built() {
                return s;
            }
            i.state = State::InitializationMode;
            OK
        },
    )
}

#[no_mangle]
/// FMI 3.0 §2.2.6: leave initialization and enter step mode.
pub unsafe extern "C" fn fmi3ExitInitializationMode(inst: *mut c_void) -> Status {
    entry(
        inst,
        Op::ExitInitializationMode,
        "fmi3ExitInitializationMode",
        |i| {
            if let Err(s) = i.ensure_built() {
                return s;
            }
            i.state = State::StepMode;
            OK
        },
    )
}

#[no_mangle]
/// FMI 3.0 §2.2.6: end stepping; outputs stay readable.
pub unsafe extern "C" fn fmi3Terminate(inst: *mut c_void) -> Status {
    entry(inst, Op::Terminate, "fmi3Terminate", |i| {
        i.state = State::Terminated;
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.6: back to the instantiated state with the default parameters.
pub unsafe extern "C" fn fmi3Reset(inst: *mut c_void) -> Status {
    entry(inst, Op::Any, "fmi3Reset", |i| {
        let dims = i.model.params.dims;
        i.model = Model::new(i.model.resources.clone(), dims);
        i.dirty = true;
        i.state = State::Instantiated;
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §4.2.1: advance the DEM by `h` against the fluid velocity last set (one coupling step).
pub unsafe extern "C" fn fmi3DoStep(
    inst: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior: bool,
    event_handling_needed: *mut bool,
    terminate: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    entry(inst, Op::DoStep, "fmi3DoStep", |i| {
        for p in [event_handling_needed, terminate, early_return] {
            if !p.is_null() {
                // SAFETY: output flags provided by the importer.
                unsafe { *p = false };
            }
        }
        let r = i.model.do_step(t, h);
        if !last_successful_time.is_null() {
            let now = i.model.sim.as_ref().map_or(t, |s| s.world.time);
            // SAFETY: output provided by the importer.
            unsafe { *last_successful_time = now };
        }
        match r {
            Ok(()) => OK,
            Err(e) => i.fail(&e),
        }
    })
}

/// Values per value reference, checked against the table and `n_values`.
fn sizes(i: &Instance, vrs: &[u32], kind: Kind, n_values: usize) -> Result<Vec<usize>, String> {
    let mut out = Vec::with_capacity(vrs.len());
    for &vr in vrs {
        let var = v::var(vr).ok_or_else(|| format!("no variable has value reference {vr}"))?;
        if var.kind != kind {
            return Err(format!("{} is {:?}, not {kind:?}", var.name, var.kind));
        }
        out.push(if var.dims.is_empty() {
            1
        } else {
            v::size(var, i.model.params.dims)
        });
    }
    let total: usize = out.iter().sum();
    if total != n_values {
        return Err(format!(
            "{n_values} values given for {:?}, which hold {total}",
            vrs.iter()
                .filter_map(|&vr| v::var(vr).map(|x| x.name))
                .collect::<Vec<_>>()
        ));
    }
    Ok(out)
}

#[no_mangle]
/// FMI 3.0 §2.2.7: read Float64 variables (scalars and the ε and momentum-source arrays).
pub unsafe extern "C" fn fmi3GetFloat64(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    entry(inst, Op::Get, "fmi3GetFloat64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let out = unsafe { slice_mut(values, n_values) };
        let sz = match sizes(i, vrs, Kind::Float64, n_values) {
            Ok(s) => s,
            Err(e) => return i.fail(&e),
        };
        let mut at = 0;
        for (&vr, n) in vrs.iter().zip(sz) {
            let dst = &mut out[at..at + n];
            at += n;
            let Some(sim) = i.model.sim.as_ref() else {
                return i.fail("not initialized");
            };
            match vr {
                v::VOID_FRACTION => dst.copy_from_slice(&sim.void_fraction),
                v::MOMENTUM_SOURCE => dst.copy_from_slice(&sim.momentum_source),
                v::FLUID_VELOCITY => dst.copy_from_slice(&i.model.fluid_velocity),
                _ => match i.model.scalar(vr) {
                    Ok(x) => dst[0] = x,
                    Err(e) => return i.fail(&e),
                },
            }
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.7: set Float64 inputs and parameters.
pub unsafe extern "C" fn fmi3SetFloat64(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    entry(inst, Op::SetInput, "fmi3SetFloat64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let vals = unsafe { slice(values, n_values) };
        let sz = match sizes(i, vrs, Kind::Float64, n_values) {
            Ok(s) => s,
            Err(e) => return i.fail(&e),
        };
        let mut at = 0;
        for (&vr, n) in vrs.iter().zip(sz) {
            let src = &vals[at..at + n];
            at += n;
            let role = v::var(vr).map(|x| x.role);
            let op = if role == Some(Role::Input) {
                Op::SetInput
            } else {
                Op::SetParameter
            };
            if let Err(s) = i.check(op, "setting a Float64") {
                return s;
            }
            match vr {
                v::FLUID_VELOCITY => {
                    if let Some(bad) = src.iter().find(|x| !x.is_finite()) {
                        return i.fail(&format!("fluid_velocity holds {bad}"));
                    }
                    i.model.fluid_velocity.copy_from_slice(src);
                }
                v::FLUID_DENSITY => {
                    i.model.params.fluid_density = src[0];
                    i.dirty = true;
                }
                v::FLUID_VISCOSITY => {
                    i.model.params.fluid_viscosity = src[0];
                    i.dirty = true;
                }
                _ => {
                    let name = v::var(vr).map_or("?", |x| x.name);
                    return i.fail(&format!("{name} cannot be set"));
                }
            }
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.7: read UInt64 variables (grid dimensions, particle count).
pub unsafe extern "C" fn fmi3GetUInt64(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut u64,
    n_values: usize,
) -> Status {
    entry(inst, Op::Any, "fmi3GetUInt64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let out = unsafe { slice_mut(values, n_values) };
        if let Err(e) = sizes(i, vrs, Kind::UInt64, n_values) {
            return i.fail(&e);
        }
        for (k, &vr) in vrs.iter().enumerate() {
            out[k] = match vr {
                v::NX => i.model.params.dims[0],
                v::NY => i.model.params.dims[1],
                v::NZ => i.model.params.dims[2],
                v::PARTICLE_COUNT => {
                    if let Err(s) = i.check(Op::Get, "getting particle_count") {
                        return s;
                    }
                    i.model
                        .sim
                        .as_ref()
                        .map_or(0, |s| s.world.particles.len() as u64)
                }
                _ => return i.fail(&format!("value reference {vr} is not a UInt64")),
            };
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.7: set the structural parameters nx, ny, nz (before initialization).
pub unsafe extern "C" fn fmi3SetUInt64(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const u64,
    n_values: usize,
) -> Status {
    entry(inst, Op::SetStructural, "fmi3SetUInt64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let vals = unsafe { slice(values, n_values) };
        if let Err(e) = sizes(i, vrs, Kind::UInt64, n_values) {
            return i.fail(&e);
        }
        for (&vr, &x) in vrs.iter().zip(vals) {
            let a = match vr {
                v::NX => 0,
                v::NY => 1,
                v::NZ => 2,
                _ => return i.fail(&format!("value reference {vr} cannot be set")),
            };
            if x == 0 {
                return i.fail("nx, ny, nz must be ≥ 1");
            }
            i.model.params.dims[a] = x;
        }
        let n = v::size(
            v::var(v::FLUID_VELOCITY).expect("in table"),
            i.model.params.dims,
        );
        i.model.fluid_velocity = vec![0.0; n];
        i.dirty = true;
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.7: read the scene path.
pub unsafe extern "C" fn fmi3GetString(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut *const c_char,
    n_values: usize,
) -> Status {
    entry(inst, Op::Any, "fmi3GetString", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let out = unsafe { slice_mut(values, n_values) };
        if let Err(e) = sizes(i, vrs, Kind::String, n_values) {
            return i.fail(&e);
        }
        i.strings = vrs.iter().map(|_| cstring(&i.model.params.scene)).collect();
        for (k, s) in i.strings.iter().enumerate() {
            out[k] = s.as_ptr();
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.7: set the scene path.
pub unsafe extern "C" fn fmi3SetString(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const *const c_char,
    n_values: usize,
) -> Status {
    entry(inst, Op::SetParameter, "fmi3SetString", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let vals = unsafe { slice(values, n_values) };
        if let Err(e) = sizes(i, vrs, Kind::String, n_values) {
            return i.fail(&e);
        }
        if let Some(&p) = vals.first() {
            i.model.params.scene = unsafe { text(p) };
            i.dirty = true;
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.10: copy the instance state (the whole DEM world) into a new FMU state.
pub unsafe extern "C" fn fmi3GetFMUState(inst: *mut c_void, state: *mut *mut c_void) -> Status {
    entry(inst, Op::FmuState, "fmi3GetFMUState", |i| {
        if state.is_null() {
            return i.fail("null state pointer");
        }
        // SAFETY: `state` points to the importer's slot; a non-null one holds a Box we
        // made earlier, which FMI lets us overwrite in place.
        unsafe {
            if !(*state).is_null() {
                drop(Box::from_raw(*state as *mut Model));
            }
            *state = Box::into_raw(Box::new(i.model.clone())) as *mut c_void;
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.10: restore an FMU state taken with fmi3GetFMUState.
pub unsafe extern "C" fn fmi3SetFMUState(inst: *mut c_void, state: *mut c_void) -> Status {
    entry(inst, Op::FmuState, "fmi3SetFMUState", |i| {
        // SAFETY: a state this FMU made with fmi3GetFMUState or fmi3DeserializeFMUState.
        match unsafe { (state as *const Model).as_ref() } {
            Some(m) => {
                i.model = m.clone();
                i.dirty = false;
                OK
            }
            None => i.fail("null FMU state"),
        }
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.10: free an FMU state.
pub unsafe extern "C" fn fmi3FreeFMUState(inst: *mut c_void, state: *mut *mut c_void) -> Status {
    entry(inst, Op::Any, "fmi3FreeFMUState", |_| {
        if !state.is_null() {
            // SAFETY: as in fmi3GetFMUState.
            unsafe {
                if !(*state).is_null() {
                    drop(Box::from_raw(*state as *mut Model));
                }
                *state = std::ptr::null_mut();
            }
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.10: size in bytes of a serialized FMU state.
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    inst: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    entry(inst, Op::Any, "fmi3SerializedFMUStateSize", |i| {
        // SAFETY: a state this FMU made.
        let Some(m) = (unsafe { (state as *const Model).as_ref() }) else {
            return i.fail("null FMU state");
        };
        if size.is_null() {
            return i.fail("null size pointer");
        }
        match m.serialize() {
            // SAFETY: output provided by the importer.
            Ok(data) => unsafe { *size = data.len() },
            Err(e) => return i.fail(&e),
        }
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.10: serialize an FMU state into the importer's buffer.
pub unsafe extern "C" fn fmi3SerializeFMUState(
    inst: *mut c_void,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Status {
    entry(inst, Op::Any, "fmi3SerializeFMUState", |i| {
        // SAFETY: a state this FMU made.
        let Some(m) = (unsafe { (state as *const Model).as_ref() }) else {
            return i.fail("null FMU state");
        };
        let data = match m.serialize() {
            Ok(d) => d,
            Err(e) => return i.fail(&e),
        };
        if data.len() != size {
            return i.fail(&format!(
                "buffer of {size} bytes for a state of {}",
                data.len()
            ));
        }
        unsafe { slice_mut(bytes, size) }.copy_from_slice(&data);
        OK
    })
}

#[no_mangle]
/// FMI 3.0 §2.2.10: rebuild an FMU state from serialized bytes.
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    inst: *mut c_void,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    entry(inst, Op::Any, "fmi3DeserializeFMUState", |i| {
        let data = unsafe { slice(bytes, size) };
        match Model::deserialize(data, i.model.resources.clone()) {
            Ok(m) => {
                if state.is_null() {
                    return i.fail("null state pointer");
                }
                // SAFETY: the importer's slot.
                unsafe { *state = Box::into_raw(Box::new(m)) as *mut c_void };
                OK
            }
            Err(e) => i.fail(&e),
        }
    })
}

/// Exported names of the functions this FMU does not implement: each logs and returns
/// `fmi3Error` (the arguments are not read, so one signature serves all).
macro_rules! unsupported {
    ($($name:ident),* $(,)?) => {$(
        #[no_mangle]
        /// Not supported by this co-simulation FMU: logs and returns fmi3Error.
        pub unsafe extern "C" fn $name(inst: *mut c_void) -> Status {
            entry(inst, Op::Any, stringify!($name), |i| {
                i.fail(concat!(stringify!($name), " is not supported by this co-simulation FMU"))
            })
        }
    )*};
}

unsupported!(
    fmi3EnterEventMode,
    fmi3GetFloat32,
    fmi3GetInt8,
    fmi3GetUInt8,
    fmi3GetInt16,
    fmi3GetUInt16,
    fmi3GetInt32,
    fmi3GetUInt32,
    fmi3GetInt64,
    fmi3GetBoolean,
    fmi3GetBinary,
    fmi3GetClock,
    fmi3SetFloat32,
    fmi3SetInt8,
    fmi3SetUInt8,
    fmi3SetInt16,
    fmi3SetUInt16,
    fmi3SetInt32,
    fmi3SetUInt32,
    fmi3SetInt64,
    fmi3SetBoolean,
    fmi3SetBinary,
    fmi3SetClock,
    fmi3GetNumberOfVariableDependencies,
    fmi3GetVariableDependencies,
    fmi3GetDirectionalDerivative,
    fmi3GetAdjointDerivative,
    fmi3EnterConfigurationMode,
    fmi3ExitConfigurationMode,
    fmi3GetIntervalDecimal,
    fmi3GetIntervalFraction,
    fmi3GetShiftDecimal,
    fmi3GetShiftFraction,
    fmi3SetIntervalDecimal,
    fmi3SetIntervalFraction,
    fmi3SetShiftDecimal,
    fmi3SetShiftFraction,
    fmi3EvaluateDiscreteStates,
    fmi3UpdateDiscreteStates,
    fmi3EnterContinuousTimeMode,
    fmi3CompletedIntegratorStep,
    fmi3SetTime,
    fmi3SetContinuousStates,
    fmi3GetContinuousStateDerivatives,
    fmi3GetEventIndicators,
    fmi3GetContinuousStates,
    fmi3GetNominalsOfContinuousStates,
    fmi3GetNumberOfEventIndicators,
    fmi3GetNumberOfContinuousStates,
    fmi3EnterStepMode,
    fmi3GetOutputDerivatives,
    fmi3ActivateModelPartition,
);

/// Silence an unused-constant lint for the warning status (kept for completeness).
pub const _WARNING: Status = WARNING;
