//! The passive observer in the C ABI (`plunge_proto::observe`): it listens (or connects),
//! sees both participants' messages when both nodes have a link to it (`plunge run
//! --observer ENDPOINT`), publishes nothing, and can record the run to MCAP.
use super::{fail, guarded, link_status, opt_str, PlungeRole, PlungeStatus};
use plunge_proto::auth::RunKey;
use plunge_proto::keys::Topic;
use plunge_proto::observe::Observer;
use plunge_proto::transport::Endpoints;
use std::ffi::{c_char, CString};
use std::path::PathBuf;
use std::time::Duration;

/// How to open an observer. Strings are NUL-terminated UTF-8; NULL takes the default.
#[repr(C)]
pub struct PlungeObserverOptions {
    /// The run id to watch.
    pub run_id: *const c_char,
    /// Zenoh locator to listen on, e.g. "tcp/127.0.0.1:7450" (give it to `plunge run
    /// --observer`, or to each node's `--connect`).
    pub listen: *const c_char,
    /// Zenoh locator of a node to connect to (NULL: none); a node's own endpoint shows
    /// only that node's messages.
    pub connect: *const c_char,
    /// The run key as 64 hex digits (NULL: PLUNGE_RUN_KEY, or none).
    pub key_hex: *const c_char,
    /// Write every message to this MCAP file (NULL: no recording).
    pub record_path: *const c_char,
}

/// What an observed message was.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlungeTopic {
    /// A handshake.
    Handshake = 0,
    /// A field frame.
    Frame = 1,
    /// A control message (STOP, ERROR, WAITING, …).
    Control = 2,
}

/// One observed message. `control` and `reason` belong to the observer and stay valid
/// until its next call.
#[repr(C)]
pub struct PlungeObserved {
    /// Who sent it.
    pub sender: PlungeRole,
    /// What it was.
    pub topic: PlungeTopic,
    /// A frame's or control message's step.
    pub step: u64,
    /// A frame's time (s).
    pub time: f64,
    /// Its size on the wire (bytes).
    pub bytes: u64,
    /// A control message's kind ("CONTROL_STOP", …), else "".
    pub control: *const c_char,
    /// A control message's reason, else "".
    pub reason: *const c_char,
}

/// An open observer (opaque).
pub struct PlungeObserver {
    observer: Option<Observer>,
    control: CString,
    reason: CString,
}

/// Open an observer of run `run_id`; `*out` receives the handle.
///
/// # Safety
/// `options` and `out` must be valid pointers; the strings NUL-terminated or NULL.
#[no_mangle]
pub unsafe extern "C" fn plunge_observer_open(
    options: *const PlungeObserverOptions,
    out: *mut *mut PlungeObserver,
) -> PlungeStatus {
    guarded("plunge_observer_open", || {
        // SAFETY: the caller's options (NULL checked).
        let Some(o) = (unsafe { options.as_ref() }) else {
            return fail(PlungeStatus::Argument, "options is NULL");
        };
        if out.is_null() {
            return fail(PlungeStatus::Argument, "out is NULL");
        }
        let parsed = (|| -> Result<_, String> {
            // SAFETY: documented NUL-terminated strings or NULL.
            let run_id = unsafe { opt_str(o.run_id, "run_id") }?.ok_or("run_id is NULL")?;
            let listen = unsafe { opt_str(o.listen, "listen") }?;
            let connect = unsafe { opt_str(o.connect, "connect") }?;
            let key = unsafe { opt_str(o.key_hex, "key_hex") }?;
            let record = unsafe { opt_str(o.record_path, "record_path") }?;
            if listen.is_none() && connect.is_none() {
                return Err("give listen or connect (or both)".to_string());
            }
            let key = match key {
                Some(hex) => Some(RunKey::from_hex(&hex)?),
                None => RunKey::from_env()?,
            };
            let ep = Endpoints {
                listen: listen.into_iter().collect(),
                connect: connect.into_iter().collect(),
            };
            Ok((run_id, ep, key, record.map(PathBuf::from)))
        })();
        let (run_id, ep, key, record) = match parsed {
            Ok(p) => p,
            Err(e) => return fail(PlungeStatus::Argument, &e),
        };
        match Observer::open(&run_id, &ep, key.as_ref(), record.as_deref()) {
            Ok(observer) => {
                let h = Box::new(PlungeObserver {
                    observer: Some(observer),
                    control: CString::default(),
                    reason: CString::default(),
                });
                // SAFETY: checked non-NULL above.
                unsafe { *out = Box::into_raw(h) };
                PlungeStatus::Ok
            }
            Err(e) => fail(link_status(&e), &e.to_string()),
        }
    })
}

/// The next message into `*out`, waiting up to `timeout_s` seconds: OK, or TIMEOUT when
/// none came.
///
/// # Safety
/// `observer` from `plunge_observer_open`, `out` a valid pointer.
#[no_mangle]
pub unsafe extern "C" fn plunge_observer_next(
    observer: *mut PlungeObserver,
    timeout_s: f64,
    out: *mut PlungeObserved,
) -> PlungeStatus {
    guarded("plunge_observer_next", || {
        // SAFETY: a handle from plunge_observer_open (NULL checked).
        let Some(h) = (unsafe { observer.as_mut() }) else {
            return fail(PlungeStatus::Argument, "observer is NULL");
        };
        if out.is_null() {
            return fail(PlungeStatus::Argument, "out is NULL");
        }
        if !(timeout_s.is_finite() && timeout_s >= 0.0) {
            return fail(
                PlungeStatus::Argument,
                &format!("timeout_s is {timeout_s}; must be seconds ≥ 0"),
            );
        }
        let Some(o) = h.observer.as_mut() else {
            return fail(PlungeStatus::Argument, "the observer is closed");
        };
        match o.next(Duration::from_secs_f64(timeout_s)) {
            Ok(Some(m)) => {
                h.control = CString::new(m.control).unwrap_or_default();
                h.reason = CString::new(m.reason.replace('\0', " ")).unwrap_or_default();
                let msg = PlungeObserved {
                    sender: if m.sender == "dem" {
                        PlungeRole::Dem
                    } else {
                        PlungeRole::Fluid
                    },
                    topic: match m.topic {
                        Topic::Handshake => PlungeTopic::Handshake,
                        Topic::Frame => PlungeTopic::Frame,
                        _ => PlungeTopic::Control,
                    },
                    step: m.step,
                    time: m.time,
                    bytes: m.bytes as u64,
                    control: h.control.as_ptr(),
                    reason: h.reason.as_ptr(),
                };
                // SAFETY: checked non-NULL above.
                unsafe { *out = msg };
                PlungeStatus::Ok
            }
            Ok(None) => fail(
                PlungeStatus::Timeout,
                &format!("no message within {timeout_s} s"),
            ),
            Err(e) => fail(link_status(&e), &e.to_string()),
        }
    })
}

/// How many STOP or ERROR messages the observer has seen (a finished run: 2).
///
/// # Safety
/// `observer` from `plunge_observer_open` or NULL (0).
#[no_mangle]
pub unsafe extern "C" fn plunge_observer_ends(observer: *const PlungeObserver) -> u32 {
    // SAFETY: a handle from plunge_observer_open or NULL.
    unsafe { observer.as_ref() }
        .and_then(|h| h.observer.as_ref())
        .map_or(0, |o| o.ends() as u32)
}

/// Close the observer and finish its recording; frees the handle.
///
/// # Safety
/// `observer` from `plunge_observer_open` (or NULL), not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn plunge_observer_close(observer: *mut PlungeObserver) -> PlungeStatus {
    guarded("plunge_observer_close", || {
        if observer.is_null() {
            return PlungeStatus::Ok;
        }
        // SAFETY: a handle from plunge_observer_open, given back once.
        let mut h = unsafe { Box::from_raw(observer) };
        match h.observer.take().map(|o| o.close()) {
            Some(Err(e)) => fail(PlungeStatus::Transport, &e.to_string()),
            _ => PlungeStatus::Ok,
        }
    })
}
