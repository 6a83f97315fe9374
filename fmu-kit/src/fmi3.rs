//! The FMI 3.0 C API, generic over the [`FmuModel`]. Every entry point on an instance goes
//! through [`entry`]: the null check, the panic guard (no panic crosses the C boundary; a
//! panic becomes `fmi3Fatal`) and the check of the call against the FMI state machine in
//! one table ([`allowed`]). [`crate::export_fmi3!`] exports these under their C names; the
//! functions of interface types no Plunge FMU implements (Model Exchange, Scheduled
//! Execution, clocks, derivatives, …) are exported as FMI 3.0.1 requires and return
//! `fmi3Error` with a log message.
#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use crate::variables::{self as v, Kind, Role, Var};
use crate::FmuModel;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// An FMI status.
pub type Status = c_int;
/// fmi3OK.
pub const OK: Status = 0;
/// fmi3Error.
pub const ERROR: Status = 3;
/// fmi3Fatal.
pub const FATAL: Status = 4;

/// The importer's logger.
pub type LogMessage = unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char);

/// The FMI states a Plunge FMU goes through.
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
    /// Setting a parameter.
    SetParameter,
    /// Setting an input.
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
    /// Structural parameters: before initialization only (no configuration mode).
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
pub struct Instance<M> {
    name: String,
    state: State,
    model: M,
    /// Parameters changed since the simulation was built.
    dirty: bool,
    log: Option<LogMessage>,
    env: *mut c_void,
    logging_on: bool,
    strings: Vec<CString>,
}

impl<M: FmuModel> Instance<M> {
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
        if !self.model.is_built() || self.dirty {
            if let Err(e) = self.model.build() {
                return Err(self.fail(&e));
            }
            self.dirty = false;
        }
        Ok(())
    }

    fn var(&self, vr: u32) -> Option<&'static Var> {
        v::find(M::variables(), vr)
    }

    /// The number of values of each of `vrs`, checked against their kind and the total.
    fn sizes(&self, vrs: &[u32], kind: Kind, n_values: usize) -> Result<Vec<usize>, String> {
        let mut out = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            let var = self
                .var(vr)
                .ok_or_else(|| format!("no variable has value reference {vr}"))?;
            if var.kind != kind {
                return Err(format!("{} is {:?}, not {kind:?}", var.name, var.kind));
            }
            out.push(v::size(var, |s| self.model.structural(s)));
        }
        let total: usize = out.iter().sum();
        if total != n_values {
            return Err(format!(
                "{n_values} values given for {:?}, which hold {total}",
                vrs.iter()
                    .filter_map(|&vr| self.var(vr).map(|x| x.name))
                    .collect::<Vec<_>>()
            ));
        }
        Ok(out)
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
fn entry<M: FmuModel>(
    inst: *mut c_void,
    op: Op,
    name: &str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Status {
    guard(|| {
        // SAFETY: the importer passes back the pointer fmi3InstantiateCoSimulation returned.
        let Some(i) = (unsafe { (inst as *mut Instance<M>).as_mut() }) else {
            return ERROR;
        };
        if let Err(s) = i.check(op, name) {
            return s;
        }
        f(i)
    })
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

/// FMI 3.0 §2.2.5: switch logging of non-error messages on or off.
pub unsafe fn set_debug_logging<M: FmuModel>(inst: *mut c_void, logging_on: bool) -> Status {
    entry::<M>(inst, Op::Any, "fmi3SetDebugLogging", |i| {
        i.logging_on = logging_on;
        OK
    })
}

/// FMI 3.0 §4.3.1: create a co-simulation instance (null on a wrong token or on event mode).
pub unsafe fn instantiate_co_simulation<M: FmuModel>(
    name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    logging_on: bool,
    event_mode_used: bool,
    env: *mut c_void,
    log: Option<LogMessage>,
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
        if token != M::TOKEN {
            say(&format!(
                "instantiation token {token:?} does not match this FMU's {:?}",
                M::TOKEN
            ));
            return std::ptr::null_mut();
        }
        if event_mode_used {
            say("event mode was requested; this FMU has none (hasEventMode=false)");
            return std::ptr::null_mut();
        }
        let resources = PathBuf::from(unsafe { text(resource_path) });
        let inst = Box::new(Instance {
            name,
            state: State::Instantiated,
            model: M::new(resources),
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

/// FMI 3.0 §2.2.4: free an instance made by fmi3InstantiateCoSimulation.
pub unsafe fn free_instance<M: FmuModel>(inst: *mut c_void) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if !inst.is_null() {
            // SAFETY: the pointer came from Box::into_raw in instantiate_co_simulation.
            drop(unsafe { Box::from_raw(inst as *mut Instance<M>) });
        }
    }));
}

/// FMI 3.0 §2.2.6: build the simulation from the scene and enter initialization (start
/// time 0 only).
pub unsafe fn enter_initialization_mode<M: FmuModel>(inst: *mut c_void, start_time: f64) -> Status {
    entry::<M>(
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

/// FMI 3.0 §2.2.6: leave initialization and enter step mode.
pub unsafe fn exit_initialization_mode<M: FmuModel>(inst: *mut c_void) -> Status {
    entry::<M>(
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

/// FMI 3.0 §2.2.6: end stepping; outputs stay readable.
pub unsafe fn terminate<M: FmuModel>(inst: *mut c_void) -> Status {
    entry::<M>(inst, Op::Terminate, "fmi3Terminate", |i| {
        i.state = State::Terminated;
        OK
    })
}

/// FMI 3.0 §2.2.6: back to the instantiated state with the default parameters.
pub unsafe fn reset<M: FmuModel>(inst: *mut c_void) -> Status {
    entry::<M>(inst, Op::Any, "fmi3Reset", |i| {
        i.model = i.model.reset();
        i.dirty = true;
        i.state = State::Instantiated;
        OK
    })
}

/// FMI 3.0 §4.2.1: advance by `h` against the inputs last set (one coupling step).
pub unsafe fn do_step<M: FmuModel>(
    inst: *mut c_void,
    t: f64,
    h: f64,
    event_handling_needed: *mut bool,
    terminate: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    entry::<M>(inst, Op::DoStep, "fmi3DoStep", |i| {
        for p in [event_handling_needed, terminate, early_return] {
            if !p.is_null() {
                // SAFETY: output flags provided by the importer.
                unsafe { *p = false };
            }
        }
        let r = i.model.do_step(t, h);
        if !last_successful_time.is_null() {
            let now = i.model.time().unwrap_or(t);
            // SAFETY: output provided by the importer.
            unsafe { *last_successful_time = now };
        }
        match r {
            Ok(()) => OK,
            Err(e) => i.fail(&e),
        }
    })
}

/// FMI 3.0 §2.2.7: read Float64 variables (scalars and arrays).
pub unsafe fn get_float64<M: FmuModel>(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    entry::<M>(inst, Op::Get, "fmi3GetFloat64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let out = unsafe { slice_mut(values, n_values) };
        let sz = match i.sizes(vrs, Kind::Float64, n_values) {
            Ok(s) => s,
            Err(e) => return i.fail(&e),
        };
        if !i.model.is_built() {
            return i.fail("not initialized");
        }
        let mut at = 0;
        for (&vr, n) in vrs.iter().zip(sz) {
            if let Err(e) = i.model.get_f64(vr, &mut out[at..at + n]) {
                return i.fail(&e);
            }
            at += n;
        }
        OK
    })
}

/// FMI 3.0 §2.2.7: set Float64 inputs and parameters.
pub unsafe fn set_float64<M: FmuModel>(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    entry::<M>(inst, Op::SetInput, "fmi3SetFloat64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let vals = unsafe { slice(values, n_values) };
        let sz = match i.sizes(vrs, Kind::Float64, n_values) {
            Ok(s) => s,
            Err(e) => return i.fail(&e),
        };
        let mut at = 0;
        for (&vr, n) in vrs.iter().zip(sz) {
            let src = &vals[at..at + n];
            at += n;
            let Some(var) = i.var(vr) else {
                return i.fail(&format!("no variable has value reference {vr}"));
            };
            let op = match var.role {
                Role::Input => Op::SetInput,
                Role::Parameter => Op::SetParameter,
                _ => return i.fail(&format!("{} cannot be set", var.name)),
            };
            if let Err(s) = i.check(op, "setting a Float64") {
                return s;
            }
            if let Some(bad) = src.iter().find(|x| !x.is_finite()) {
                return i.fail(&format!("{} holds {bad}", var.name));
            }
            match i.model.set_f64(vr, src) {
                Ok(changed) => i.dirty |= changed,
                Err(e) => return i.fail(&e),
            }
        }
        OK
    })
}

/// FMI 3.0 §2.2.7: read UInt64 variables (structural parameters in any state, the rest
/// once initialized).
pub unsafe fn get_uint64<M: FmuModel>(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut u64,
    n_values: usize,
) -> Status {
    entry::<M>(inst, Op::Any, "fmi3GetUInt64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let out = unsafe { slice_mut(values, n_values) };
        if let Err(e) = i.sizes(vrs, Kind::UInt64, n_values) {
            return i.fail(&e);
        }
        for (k, &vr) in vrs.iter().enumerate() {
            out[k] = match i.model.structural(vr) {
                Some(x) => x,
                None => {
                    if let Err(s) = i.check(Op::Get, "getting a UInt64 output") {
                        return s;
                    }
                    match i.model.get_u64(vr) {
                        Ok(x) => x,
                        Err(e) => return i.fail(&e),
                    }
                }
            };
        }
        OK
    })
}

/// FMI 3.0 §2.2.7: set structural parameters (before initialization).
pub unsafe fn set_uint64<M: FmuModel>(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const u64,
    n_values: usize,
) -> Status {
    entry::<M>(inst, Op::SetStructural, "fmi3SetUInt64", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let vals = unsafe { slice(values, n_values) };
        if let Err(e) = i.sizes(vrs, Kind::UInt64, n_values) {
            return i.fail(&e);
        }
        for (&vr, &x) in vrs.iter().zip(vals) {
            if i.model.structural(vr).is_none() {
                return i.fail(&format!("value reference {vr} cannot be set"));
            }
            if let Err(e) = i.model.set_structural(vr, x) {
                return i.fail(&e);
            }
        }
        i.dirty = true;
        OK
    })
}

/// FMI 3.0 §2.2.7: read String parameters.
pub unsafe fn get_string<M: FmuModel>(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut *const c_char,
    n_values: usize,
) -> Status {
    entry::<M>(inst, Op::Any, "fmi3GetString", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let out = unsafe { slice_mut(values, n_values) };
        if let Err(e) = i.sizes(vrs, Kind::String, n_values) {
            return i.fail(&e);
        }
        let mut strings = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            match i.model.get_string(vr) {
                Ok(s) => strings.push(cstring(&s)),
                Err(e) => return i.fail(&e),
            }
        }
        i.strings = strings;
        for (k, s) in i.strings.iter().enumerate() {
            out[k] = s.as_ptr();
        }
        OK
    })
}

/// FMI 3.0 §2.2.7: set String parameters.
pub unsafe fn set_string<M: FmuModel>(
    inst: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const *const c_char,
    n_values: usize,
) -> Status {
    entry::<M>(inst, Op::SetParameter, "fmi3SetString", |i| {
        let vrs = unsafe { slice(vr, nvr) };
        let vals = unsafe { slice(values, n_values) };
        if let Err(e) = i.sizes(vrs, Kind::String, n_values) {
            return i.fail(&e);
        }
        for (&vr, &p) in vrs.iter().zip(vals) {
            if let Err(e) = i.model.set_string(vr, &unsafe { text(p) }) {
                return i.fail(&e);
            }
            i.dirty = true;
        }
        OK
    })
}

/// FMI 3.0 §2.2.10: copy the instance state into a new FMU state.
pub unsafe fn get_fmu_state<M: FmuModel>(inst: *mut c_void, state: *mut *mut c_void) -> Status {
    entry::<M>(inst, Op::FmuState, "fmi3GetFMUState", |i| {
        if state.is_null() {
            return i.fail("null state pointer");
        }
        // SAFETY: `state` points to the importer's slot; a non-null one holds a Box we
        // made earlier, which FMI lets us overwrite in place.
        unsafe {
            if !(*state).is_null() {
                drop(Box::from_raw(*state as *mut M));
            }
            *state = Box::into_raw(Box::new(i.model.clone())) as *mut c_void;
        }
        OK
    })
}

/// FMI 3.0 §2.2.10: restore an FMU state taken with fmi3GetFMUState.
pub unsafe fn set_fmu_state<M: FmuModel>(inst: *mut c_void, state: *mut c_void) -> Status {
    entry::<M>(inst, Op::FmuState, "fmi3SetFMUState", |i| {
        // SAFETY: a state this FMU made with fmi3GetFMUState or fmi3DeserializeFMUState.
        match unsafe { (state as *const M).as_ref() } {
            Some(m) => {
                i.model = m.clone();
                i.dirty = false;
                OK
            }
            None => i.fail("null FMU state"),
        }
    })
}

/// FMI 3.0 §2.2.10: free an FMU state.
pub unsafe fn free_fmu_state<M: FmuModel>(inst: *mut c_void, state: *mut *mut c_void) -> Status {
    entry::<M>(inst, Op::Any, "fmi3FreeFMUState", |_| {
        if !state.is_null() {
            // SAFETY: as in get_fmu_state.
            unsafe {
                if !(*state).is_null() {
                    drop(Box::from_raw(*state as *mut M));
                }
                *state = std::ptr::null_mut();
            }
        }
        OK
    })
}

/// FMI 3.0 §2.2.10: size in bytes of a serialized FMU state.
pub unsafe fn serialized_fmu_state_size<M: FmuModel>(
    inst: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    entry::<M>(inst, Op::Any, "fmi3SerializedFMUStateSize", |i| {
        // SAFETY: a state this FMU made.
        let Some(m) = (unsafe { (state as *const M).as_ref() }) else {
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

/// FMI 3.0 §2.2.10: serialize an FMU state into the importer's buffer.
pub unsafe fn serialize_fmu_state<M: FmuModel>(
    inst: *mut c_void,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Status {
    entry::<M>(inst, Op::Any, "fmi3SerializeFMUState", |i| {
        // SAFETY: a state this FMU made.
        let Some(m) = (unsafe { (state as *const M).as_ref() }) else {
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

/// FMI 3.0 §2.2.10: rebuild an FMU state from serialized bytes.
pub unsafe fn deserialize_fmu_state<M: FmuModel>(
    inst: *mut c_void,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    entry::<M>(inst, Op::Any, "fmi3DeserializeFMUState", |i| {
        let data = unsafe { slice(bytes, size) };
        match M::deserialize(data, i.model.resources().to_path_buf()) {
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

/// A call this FMU does not support: logs and returns `fmi3Error`.
pub unsafe fn unsupported<M: FmuModel>(inst: *mut c_void, name: &str) -> Status {
    entry::<M>(inst, Op::Any, name, |i| {
        i.fail(&format!(
            "{name} is not supported by this co-simulation FMU"
        ))
    })
}

/// Export the 75 functions of FMI 3.0 (FMI 3.0.1 §2.5) for model type `$m`, which
/// implements [`crate::FmuModel`]. Use once, in the FMU's `cdylib` crate.
#[macro_export]
macro_rules! export_fmi3 {
    ($m:ty) => {
        mod fmi3_exports {
            #![allow(clippy::missing_safety_doc, clippy::too_many_arguments, missing_docs)]
            use super::*;
            use std::ffi::{c_char, c_void};
            use $crate::fmi3 as k;
            use $crate::fmi3::{LogMessage, Status};
            type M = $m;

            /// FMI 3.0 §2.2.4: the FMI version this binary implements.
            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                c"3.0".as_ptr()
            }
            /// FMI 3.0 §2.2.5: switch logging of non-error messages on or off.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                inst: *mut c_void,
                logging_on: bool,
                _n: usize,
                _categories: *const *const c_char,
            ) -> Status {
                k::set_debug_logging::<M>(inst, logging_on)
            }
            /// FMI 3.0 §4.3.1: create a co-simulation instance.
            #[no_mangle]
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
                k::instantiate_co_simulation::<M>(
                    name,
                    token,
                    resource_path,
                    logging_on,
                    event_mode_used,
                    env,
                    log,
                )
            }
            /// Model Exchange is not offered: returns null.
            #[no_mangle]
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
            /// Scheduled Execution is not offered: returns null.
            #[no_mangle]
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
            /// FMI 3.0 §2.2.4: free an instance.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeInstance(inst: *mut c_void) {
                k::free_instance::<M>(inst)
            }
            /// FMI 3.0 §2.2.6: enter initialization (start time 0 only).
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                inst: *mut c_void,
                _tolerance_defined: bool,
                _tolerance: f64,
                start_time: f64,
                _stop_time_defined: bool,
                _stop_time: f64,
            ) -> Status {
                k::enter_initialization_mode::<M>(inst, start_time)
            }
            /// FMI 3.0 §2.2.6: leave initialization and enter step mode.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(inst: *mut c_void) -> Status {
                k::exit_initialization_mode::<M>(inst)
            }
            /// FMI 3.0 §2.2.6: end stepping; outputs stay readable.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Terminate(inst: *mut c_void) -> Status {
                k::terminate::<M>(inst)
            }
            /// FMI 3.0 §2.2.6: back to the instantiated state with the default parameters.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Reset(inst: *mut c_void) -> Status {
                k::reset::<M>(inst)
            }
            /// FMI 3.0 §4.2.1: one communication step.
            #[no_mangle]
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
                k::do_step::<M>(
                    inst,
                    t,
                    h,
                    event_handling_needed,
                    terminate,
                    early_return,
                    last_successful_time,
                )
            }
            /// FMI 3.0 §2.2.7: read Float64 variables.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat64(
                inst: *mut c_void,
                vr: *const u32,
                nvr: usize,
                values: *mut f64,
                n_values: usize,
            ) -> Status {
                k::get_float64::<M>(inst, vr, nvr, values, n_values)
            }
            /// FMI 3.0 §2.2.7: set Float64 inputs and parameters.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(
                inst: *mut c_void,
                vr: *const u32,
                nvr: usize,
                values: *const f64,
                n_values: usize,
            ) -> Status {
                k::set_float64::<M>(inst, vr, nvr, values, n_values)
            }
            /// FMI 3.0 §2.2.7: read UInt64 variables.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt64(
                inst: *mut c_void,
                vr: *const u32,
                nvr: usize,
                values: *mut u64,
                n_values: usize,
            ) -> Status {
                k::get_uint64::<M>(inst, vr, nvr, values, n_values)
            }
            /// FMI 3.0 §2.2.7: set structural parameters (before initialization).
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt64(
                inst: *mut c_void,
                vr: *const u32,
                nvr: usize,
                values: *const u64,
                n_values: usize,
            ) -> Status {
                k::set_uint64::<M>(inst, vr, nvr, values, n_values)
            }
            /// FMI 3.0 §2.2.7: read String parameters.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetString(
                inst: *mut c_void,
                vr: *const u32,
                nvr: usize,
                values: *mut *const c_char,
                n_values: usize,
            ) -> Status {
                k::get_string::<M>(inst, vr, nvr, values, n_values)
            }
            /// FMI 3.0 §2.2.7: set String parameters.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetString(
                inst: *mut c_void,
                vr: *const u32,
                nvr: usize,
                values: *const *const c_char,
                n_values: usize,
            ) -> Status {
                k::set_string::<M>(inst, vr, nvr, values, n_values)
            }
            /// FMI 3.0 §2.2.10: copy the instance state into a new FMU state.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFMUState(
                inst: *mut c_void,
                state: *mut *mut c_void,
            ) -> Status {
                k::get_fmu_state::<M>(inst, state)
            }
            /// FMI 3.0 §2.2.10: restore an FMU state.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFMUState(
                inst: *mut c_void,
                state: *mut c_void,
            ) -> Status {
                k::set_fmu_state::<M>(inst, state)
            }
            /// FMI 3.0 §2.2.10: free an FMU state.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeFMUState(
                inst: *mut c_void,
                state: *mut *mut c_void,
            ) -> Status {
                k::free_fmu_state::<M>(inst, state)
            }
            /// FMI 3.0 §2.2.10: size in bytes of a serialized FMU state.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                inst: *mut c_void,
                state: *mut c_void,
                size: *mut usize,
            ) -> Status {
                k::serialized_fmu_state_size::<M>(inst, state, size)
            }
            /// FMI 3.0 §2.2.10: serialize an FMU state into the importer's buffer.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                inst: *mut c_void,
                state: *mut c_void,
                bytes: *mut u8,
                size: usize,
            ) -> Status {
                k::serialize_fmu_state::<M>(inst, state, bytes, size)
            }
            /// FMI 3.0 §2.2.10: rebuild an FMU state from serialized bytes.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                inst: *mut c_void,
                bytes: *const u8,
                size: usize,
                state: *mut *mut c_void,
            ) -> Status {
                k::deserialize_fmu_state::<M>(inst, bytes, size, state)
            }
            $crate::fmi3_unsupported!(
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
        }
    };
}

/// The unsupported calls of [`crate::export_fmi3!`] (each logs and returns `fmi3Error`).
#[macro_export]
#[doc(hidden)]
macro_rules! fmi3_unsupported {
    ($($name:ident),* $(,)?) => {$(
        /// Not supported by this co-simulation FMU: logs and returns `fmi3Error`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(inst: *mut c_void) -> Status {
            k::unsupported::<M>(inst, stringify!($name))
        }
    )*};
}
