//! The Plunge coupling link behind a C ABI (issue 15), for a CFD or DEM code in C, C++ or
//! Fortran (`iso_c_binding`) that takes one role of a coupled run: open the link, shake
//! hands, exchange one frame of named fields per coupling step, read the ledger, and end
//! with STOP or ERROR. It is [`plunge_proto::transport::Link`], the same lock-step link
//! our own nodes use, so every check of docs/protocol.md (version, run id, MAC, grid id,
//! lengths, checksum, finite values in range, liveliness, the lease, the WAITING
//! heartbeat) holds for the caller too.
//!
//! Conventions: every call returns a [`PlungeStatus`] (0 = OK); after any other status,
//! [`plunge_last_error`] gives the message (this thread's last one). Handles come from
//! `plunge_*_new`/`open` and are given back with the matching `free`/`close`; a NULL handle
//! is an argument error, never a crash. Arrays are `double` in the layout of
//! docs/protocol.md (cells `i + nx (j + ny k)`, faces of axis a with one more point along
//! a), copied in and out, so the caller's buffers are never kept. A panic inside the
//! library is caught and returned as an error.
//!
//! The C header `include/plunge_link.h` is generated from this file by cbindgen.
#![allow(clippy::missing_safety_doc)]

use plunge_proto::auth::RunKey;
use plunge_proto::fields::names;
use plunge_proto::msg::{ControlKind, FluidProperties, GridDescription, Handshake, Role};
use plunge_proto::transport::{Endpoints, Link, LinkConfig, LinkError};
use plunge_proto::{FluidFields, GridDims, LedgerValues, ParticleFields};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::ffi::{c_char, CStr, CString};
use std::time::Duration;

pub mod observer;
pub use observer::*;

/// What a call did.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlungeStatus {
    /// It worked.
    Ok = 0,
    /// A bad argument (NULL handle, unknown field name, wrong length, wrong state).
    Argument = 1,
    /// The transport failed (Zenoh, a bad setting).
    Transport = 2,
    /// The handshake was refused (by either side); the peer was told why.
    Refused = 3,
    /// The peer ended the run normally (STOP "finished").
    PeerStopped = 4,
    /// The peer stopped on an error (ERROR, or STOP with another reason).
    PeerError = 5,
    /// The peer is gone (its liveliness token went: exited, crashed, frozen past the lease).
    PeerGone = 6,
    /// The peer is alive but did not answer in time.
    Timeout = 7,
    /// A frame from the peer failed a check; the peer was told why.
    BadFrame = 8,
}

/// The two roles of a coupled run (the values of the protocol's `Role`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlungeRole {
    /// The particle side.
    Dem = 1,
    /// The fluid side.
    Fluid = 2,
}

/// How to open a link. Strings are NUL-terminated UTF-8; NULL or 0 takes the default.
#[repr(C)]
pub struct PlungeOptions {
    /// The role this code takes.
    pub role: PlungeRole,
    /// Run id shared by both participants (1–64 of A-Z a-z 0-9 _ -).
    pub run_id: *const c_char,
    /// Zenoh locator to listen on, e.g. "tcp/127.0.0.1:7447" (NULL: none).
    pub listen: *const c_char,
    /// Zenoh locator of the peer to connect to (NULL: none). With neither, the fluid role
    /// listens on tcp/127.0.0.1:7447 and the DEM role connects there.
    pub connect: *const c_char,
    /// The run key as 64 hex digits (NULL: the PLUNGE_RUN_KEY environment variable, or
    /// none; without a key anyone who reaches the endpoint can join).
    pub key_hex: *const c_char,
    /// Seconds to wait for the peer to appear and shake hands (0: 30).
    pub peer_timeout_s: f64,
    /// Seconds to wait for one frame of a live peer (0: 600).
    pub step_timeout_s: f64,
    /// Zenoh lease in ms: a frozen peer is gone after about this long (0: 2000).
    pub lease_ms: u64,
    /// Zenoh locator of the run's router (`plunge run --router`, `plunge serve --router`;
    /// NULL: none): join it as a Zenoh client instead of listening or connecting to the peer
    /// (`listen` and `connect` must then be NULL).
    pub router: *const c_char,
}

/// A uniform cell-centred grid as the fluid role announces it.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PlungeGrid {
    /// Cells along x, y, z.
    pub cells: [u32; 3],
    /// Lower corner (m).
    pub origin: [f64; 3],
    /// Cell size along x, y, z (m).
    pub spacing: [f64; 3],
}

/// What the DEM role's handshake asked for (read by the fluid role).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct PlungeRunInfo {
    /// Coupling interval (s).
    pub interval: f64,
    /// Coupling steps of the whole run.
    pub steps: u64,
    /// The step the run starts at (0, or a checkpoint's).
    pub first_step: u64,
    /// 1: parallel scheme (the fluid sends frame k before it receives the DEM's frame k);
    /// 0: serial.
    pub parallel: i32,
    /// DEM steps per coupling step (informative).
    pub substeps: u32,
}

/// What the fluid role's handshake announced (read by the DEM role).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PlungeFluidInfo {
    /// The grid.
    pub grid: PlungeGrid,
    /// Fluid density (kg/m³).
    pub density: f64,
    /// Kinematic viscosity (m²/s).
    pub kinematic_viscosity: f64,
}

/// The conservation ledger of a DEM frame (docs/protocol.md, "Ledger").
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct PlungeLedger {
    /// Total fluid force on the particles (N).
    pub drag_on_particles: [f64; 3],
    /// Sum over the faces of source × face volume (N).
    pub source_to_fluid: [f64; 3],
    /// Sum of the particle volumes (m³).
    pub particle_volume: f64,
    /// ∫(1 − ε) dV over the grid (m³).
    pub solid_volume_from_eps: f64,
}

/// An open link (opaque).
pub struct PlungeLink {
    link: Link,
    role: Role,
    run_id: String,
    /// After the handshake: the grid's id and sizes.
    grid: Option<(u64, GridDims)>,
    /// After the handshake: the coupling interval.
    interval: f64,
    /// After the handshake: the coupling steps of the run.
    steps: u64,
}

/// One frame: step, time, interval, named arrays and (DEM frames) the ledger (opaque).
#[derive(Debug, Clone, Default)]
pub struct PlungeFrame {
    step: u64,
    time: f64,
    dt: f64,
    fields: BTreeMap<String, Vec<f64>>,
    ledger: Option<LedgerValues>,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

pub(crate) fn set_error(msg: &str) {
    let c = CString::new(msg.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

pub(crate) fn fail(status: PlungeStatus, msg: &str) -> PlungeStatus {
    set_error(msg);
    status
}

/// Run `f`, turning a panic into an error status.
pub(crate) fn guarded(name: &str, f: impl FnOnce() -> PlungeStatus) -> PlungeStatus {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(s) => s,
        Err(_) => fail(
            PlungeStatus::Transport,
            &format!("{name}: internal error (a panic was caught)"),
        ),
    }
}

pub(crate) fn link_status(e: &LinkError) -> PlungeStatus {
    match e {
        LinkError::PeerGone { .. } => PlungeStatus::PeerGone,
        LinkError::PeerStopped { reason, .. } if reason == "finished" => PlungeStatus::PeerStopped,
        LinkError::PeerStopped { .. } => PlungeStatus::PeerError,
        LinkError::Timeout { .. } | LinkError::NoPeer { .. } => PlungeStatus::Timeout,
        LinkError::Refused(_) | LinkError::Twice(_) => PlungeStatus::Refused,
        LinkError::BadFrame { .. } | LinkError::Lost(_) => PlungeStatus::BadFrame,
        _ => PlungeStatus::Transport,
    }
}

/// A C string argument, or `None` for NULL.
pub(crate) unsafe fn opt_str(p: *const c_char, what: &str) -> Result<Option<String>, String> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller passes a NUL-terminated string (documented).
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map(|s| Some(s.to_string()))
        .map_err(|_| format!("{what} is not UTF-8"))
}

/// The library's version and the protocol it speaks, e.g. "plunge-link 0.1.0, protocol 0.7".
#[no_mangle]
pub extern "C" fn plunge_version() -> *const c_char {
    static VERSION: std::sync::OnceLock<CString> = std::sync::OnceLock::new();
    VERSION
        .get_or_init(|| {
            let (a, b) = plunge_proto::PROTOCOL_VERSION;
            CString::new(format!(
                "plunge-link {}, protocol {a}.{b}",
                env!("CARGO_PKG_VERSION")
            ))
            .unwrap_or_default()
        })
        .as_ptr()
}

/// The message of this thread's last failed call ("" if none); valid until the next call.
#[no_mangle]
pub extern "C" fn plunge_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Open a link: the Zenoh session on loopback or the given endpoints, waiting (event
/// driven, up to the peer timeout) for the peer to appear. `*out` receives the handle.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_open(
    options: *const PlungeOptions,
    out: *mut *mut PlungeLink,
) -> PlungeStatus {
    guarded("plunge_link_open", || {
        // SAFETY: the caller's options (NULL checked).
        let Some(o) = (unsafe { options.as_ref() }) else {
            return fail(PlungeStatus::Argument, "options is NULL");
        };
        if out.is_null() {
            return fail(PlungeStatus::Argument, "out is NULL");
        }
        let parsed = (|| -> Result<LinkConfig, String> {
            // SAFETY: documented NUL-terminated strings or NULL.
            let run_id = unsafe { opt_str(o.run_id, "run_id") }?.ok_or("run_id is NULL")?;
            let listen = unsafe { opt_str(o.listen, "listen") }?;
            let connect = unsafe { opt_str(o.connect, "connect") }?;
            let router = unsafe { opt_str(o.router, "router") }?;
            let key = unsafe { opt_str(o.key_hex, "key_hex") }?;
            if router.is_some() && (listen.is_some() || connect.is_some()) {
                return Err("router: a client of the run's router neither listens nor connects to the peer (leave listen and connect NULL)".into());
            }
            let (role, peer) = match o.role {
                PlungeRole::Dem => (Role::Dem, Role::Fluid),
                PlungeRole::Fluid => (Role::Fluid, Role::Dem),
            };
            let client = router.is_some();
            let mut ep = Endpoints {
                listen: listen.into_iter().collect(),
                connect: connect.into_iter().chain(router).collect(),
            };
            if ep.listen.is_empty() && ep.connect.is_empty() {
                let d = plunge_proto::cli::DEFAULT_ENDPOINT.to_string();
                match role {
                    Role::Fluid => ep.listen.push(d),
                    _ => ep.connect.push(d),
                }
            }
            let mut cfg = LinkConfig::new(&run_id, role, peer, ep);
            cfg.client = client;
            let secs = |v: f64, default: f64, name: &str| -> Result<Duration, String> {
                match v {
                    0.0 => Ok(Duration::from_secs_f64(default)),
                    v if v.is_finite() && v > 0.0 => Ok(Duration::from_secs_f64(v)),
                    v => Err(format!("{name} is {v}; must be 0 (default) or seconds > 0")),
                }
            };
            cfg.peer_timeout = secs(o.peer_timeout_s, 30.0, "peer_timeout_s")?;
            cfg.step_timeout = secs(o.step_timeout_s, 600.0, "step_timeout_s")?;
            if o.lease_ms > 0 {
                cfg.lease_ms = o.lease_ms;
            }
            cfg.key = match key {
                Some(hex) => Some(RunKey::from_hex(&hex)?),
                None => RunKey::from_env()?,
            };
            Ok(cfg)
        })();
        let cfg = match parsed {
            Ok(c) => c,
            Err(e) => return fail(PlungeStatus::Argument, &e),
        };
        let (role, run_id) = (cfg.role, cfg.run_id.clone());
        match Link::open(cfg) {
            Ok(link) => {
                let l = Box::new(PlungeLink {
                    link,
                    role,
                    run_id,
                    grid: None,
                    interval: 0.0,
                    steps: 0,
                });
                // SAFETY: checked non-NULL above.
                unsafe { *out = Box::into_raw(l) };
                PlungeStatus::Ok
            }
            Err(e) => fail(link_status(&e), &e.to_string()),
        }
    })
}

unsafe fn link_mut<'a>(l: *mut PlungeLink) -> Result<&'a mut PlungeLink, PlungeStatus> {
    // SAFETY: a handle from plunge_link_open (documented), NULL checked.
    unsafe { l.as_mut() }.ok_or_else(|| fail(PlungeStatus::Argument, "link is NULL"))
}

/// Refuse the handshake: the peer gets an ERROR with the reason.
fn refuse(l: &PlungeLink, why: String) -> PlungeStatus {
    let _ = l.link.send_control(ControlKind::ControlError, 0, &why);
    fail(PlungeStatus::Refused, &format!("handshake refused: {why}"))
}

/// Fluid role: announce the grid (`boundaries`: 6 NUL-terminated names, x−, x+, y−, y+,
/// z−, z+, each no_slip, slip, periodic, inflow or outflow) and the fluid, starting at
/// `first_step` (0, or the checkpoint step this code resumes from); receive the DEM's
/// handshake into `*run` (interval, steps, scheme). A DEM handshake asking for no step, a
/// non-positive interval, an unknown scheme or another first step is refused.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_handshake_fluid(
    link: *mut PlungeLink,
    grid: *const PlungeGrid,
    boundaries: *const *const c_char,
    density: f64,
    kinematic_viscosity: f64,
    first_step: u64,
    run: *mut PlungeRunInfo,
) -> PlungeStatus {
    guarded("plunge_link_handshake_fluid", || {
        let l = match unsafe { link_mut(link) } {
            Ok(l) => l,
            Err(s) => return s,
        };
        if l.role != Role::Fluid {
            return fail(
                PlungeStatus::Argument,
                "this link has the DEM role: use plunge_link_handshake_dem",
            );
        }
        // SAFETY: the caller's grid (NULL checked).
        let Some(g) = (unsafe { grid.as_ref() }) else {
            return fail(PlungeStatus::Argument, "grid is NULL");
        };
        if boundaries.is_null() || run.is_null() {
            return fail(PlungeStatus::Argument, "boundaries or run is NULL");
        }
        let mut kinds = Vec::with_capacity(6);
        for k in 0..6 {
            // SAFETY: the caller passes 6 string pointers (documented).
            let p = unsafe { *boundaries.add(k) };
            match unsafe { opt_str(p, "a boundary name") } {
                Ok(Some(s)) => kinds.push(s),
                Ok(None) => {
                    return fail(PlungeStatus::Argument, &format!("boundaries[{k}] is NULL"))
                }
                Err(e) => return fail(PlungeStatus::Argument, &e),
            }
        }
        let cells = g.cells.map(u64::from);
        let desc = GridDescription {
            grid_id: plunge_proto::grid_hash(cells, g.origin, g.spacing),
            origin: g.origin.to_vec(),
            spacing: g.spacing.to_vec(),
            cells: g.cells.to_vec(),
            boundaries: kinds,
        };
        let dims = match GridDims::checked(&desc) {
            Ok(d) => d,
            Err(e) => return fail(PlungeStatus::Argument, &format!("grid: {e}")),
        };
        if !(density.is_finite()
            && density > 0.0
            && kinematic_viscosity.is_finite()
            && kinematic_viscosity > 0.0)
        {
            return fail(
                PlungeStatus::Argument,
                &format!(
                    "density {density} and kinematic_viscosity {kinematic_viscosity} must be > 0"
                ),
            );
        }
        let grid_id = desc.grid_id;
        let theirs = match l.link.handshake(Handshake {
            software: format!("plunge-link {} (C)", env!("CARGO_PKG_VERSION")),
            grid: Some(desc),
            fluid: Some(FluidProperties {
                density,
                kinematic_viscosity,
                gravity: vec![],
            }),
            first_step,
            ..Default::default()
        }) {
            Ok(h) => h,
            Err(e) => return fail(link_status(&e), &e.to_string()),
        };
        if !(theirs.dt.is_finite() && theirs.dt > 0.0) || theirs.steps == 0 {
            return refuse(
                l,
                format!(
                    "the DEM node asks for {} steps of {} s; need >= 1 step of > 0 s",
                    theirs.steps, theirs.dt
                ),
            );
        }
        let parallel = match theirs.scheme.as_str() {
            "serial" | "" => 0,
            "parallel" => 1,
            other => {
                return refuse(
                    l,
                    format!("unknown scheme {other:?}; allowed: \"serial\", \"parallel\""),
                )
            }
        };
        l.grid = Some((grid_id, dims));
        l.interval = theirs.dt;
        l.steps = theirs.steps;
        // SAFETY: checked non-NULL above.
        unsafe {
            *run = PlungeRunInfo {
                interval: theirs.dt,
                steps: theirs.steps,
                first_step: theirs.first_step,
                parallel,
                substeps: theirs.substeps,
            }
        };
        PlungeStatus::Ok
    })
}

/// DEM role: ask for `steps` coupling steps of `interval` s in `scheme` ("serial" or
/// "parallel"), starting at `first_step`; receive the fluid's grid and properties into
/// `*fluid`. A fluid handshake without a valid grid (whose id is its hash), with
/// non-positive properties, or (when `expected` is not NULL) with a grid other than
/// `*expected` (cells equal, origin and spacing within 1e-9 of the spacing) is refused.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_handshake_dem(
    link: *mut PlungeLink,
    interval: f64,
    steps: u64,
    scheme: *const c_char,
    substeps: u32,
    first_step: u64,
    expected: *const PlungeGrid,
    fluid: *mut PlungeFluidInfo,
) -> PlungeStatus {
    guarded("plunge_link_handshake_dem", || {
        let l = match unsafe { link_mut(link) } {
            Ok(l) => l,
            Err(s) => return s,
        };
        if l.role != Role::Dem {
            return fail(
                PlungeStatus::Argument,
                "this link has the fluid role: use plunge_link_handshake_fluid",
            );
        }
        if fluid.is_null() {
            return fail(PlungeStatus::Argument, "fluid is NULL");
        }
        let scheme = match unsafe { opt_str(scheme, "scheme") } {
            Ok(Some(s)) if s == "serial" || s == "parallel" => s,
            Ok(other) => {
                return fail(
                    PlungeStatus::Argument,
                    &format!("scheme {other:?}: allowed \"serial\", \"parallel\""),
                )
            }
            Err(e) => return fail(PlungeStatus::Argument, &e),
        };
        if !(interval.is_finite() && interval > 0.0) || steps == 0 {
            return fail(
                PlungeStatus::Argument,
                &format!("{steps} steps of {interval} s: need >= 1 step of > 0 s"),
            );
        }
        let theirs = match l.link.handshake(Handshake {
            software: format!("plunge-link {} (C)", env!("CARGO_PKG_VERSION")),
            dt: interval,
            steps,
            scheme,
            substeps,
            first_step,
            ..Default::default()
        }) {
            Ok(h) => h,
            Err(e) => return fail(link_status(&e), &e.to_string()),
        };
        let Some(g) = theirs.grid.as_ref() else {
            return refuse(l, "the fluid node sent no grid".into());
        };
        let dims = match GridDims::checked(g) {
            Ok(d) => d,
            Err(e) => return refuse(l, e),
        };
        // SAFETY: the caller's grid or NULL.
        if let Some(e) = unsafe { expected.as_ref() } {
            let scale = e
                .spacing
                .iter()
                .fold(0.0f64, |a, h| a.max(h.abs()))
                .max(1e-30);
            let near = |a: &[f64], b: &[f64; 3]| {
                a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9 * scale)
            };
            if g.cells[..] != e.cells[..]
                || !near(&g.origin, &e.origin)
                || !near(&g.spacing, &e.spacing)
            {
                return refuse(l, format!(
                    "the fluid node's grid ({:?} cells of {:?} m from {:?} m) is not the one expected ({:?} cells of {:?} m from {:?} m)",
                    g.cells, g.spacing, g.origin, e.cells, e.spacing, e.origin
                ));
            }
        }
        let Some(p) = theirs.fluid.as_ref() else {
            return refuse(l, "the fluid node sent no fluid properties".into());
        };
        if !(p.density.is_finite()
            && p.density > 0.0
            && p.kinematic_viscosity.is_finite()
            && p.kinematic_viscosity > 0.0)
        {
            return refuse(
                l,
                format!(
                    "fluid density {} and viscosity {} must be > 0",
                    p.density, p.kinematic_viscosity
                ),
            );
        }
        l.grid = Some((g.grid_id, dims));
        l.interval = interval;
        l.steps = steps;
        let three = |v: &[f64]| [v[0], v[1], v[2]];
        // SAFETY: checked non-NULL above.
        unsafe {
            *fluid = PlungeFluidInfo {
                grid: PlungeGrid {
                    cells: [g.cells[0], g.cells[1], g.cells[2]],
                    origin: three(&g.origin),
                    spacing: three(&g.spacing),
                },
                density: p.density,
                kinematic_viscosity: p.kinematic_viscosity,
            }
        };
        PlungeStatus::Ok
    })
}

/// A new, empty frame for coupling step `step` at simulated time `time` (s), with the
/// coupling interval `dt` (s). Give it back with [`plunge_frame_free`].
#[no_mangle]
pub extern "C" fn plunge_frame_new(step: u64, time: f64, dt: f64) -> *mut PlungeFrame {
    Box::into_raw(Box::new(PlungeFrame {
        step,
        time,
        dt,
        ..Default::default()
    }))
}

/// Give a frame back (NULL is ignored).
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_free(frame: *mut PlungeFrame) {
    if !frame.is_null() {
        // SAFETY: a frame from plunge_frame_new or plunge_link_recv (documented).
        drop(unsafe { Box::from_raw(frame) });
    }
}

/// Set the named field of a frame to `n` values (copied). The names are docs/protocol.md's:
/// a fluid frame has velocity_x|y|z and optionally pressure_gradient_x|y|z (faces); a DEM
/// frame has void_fraction and void_fraction_rate (cells), momentum_source_x|y|z and
/// optionally drag_coefficient_x|y|z (faces). Lengths are checked when the frame is sent.
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_set(
    frame: *mut PlungeFrame,
    name: *const c_char,
    data: *const f64,
    n: usize,
) -> PlungeStatus {
    guarded("plunge_frame_set", || {
        // SAFETY: a frame handle, NULL checked.
        let Some(f) = (unsafe { frame.as_mut() }) else {
            return fail(PlungeStatus::Argument, "frame is NULL");
        };
        let name = match unsafe { opt_str(name, "name") } {
            Ok(Some(s)) => s,
            Ok(None) => return fail(PlungeStatus::Argument, "name is NULL"),
            Err(e) => return fail(PlungeStatus::Argument, &e),
        };
        if !KNOWN.contains(&name.as_str()) {
            return fail(
                PlungeStatus::Argument,
                &format!("unknown field {name:?}; known: {}", KNOWN.join(", ")),
            );
        }
        if data.is_null() && n > 0 {
            return fail(PlungeStatus::Argument, "data is NULL");
        }
        let values = if n == 0 {
            Vec::new()
        } else {
            // SAFETY: the caller's n doubles (documented), non-NULL.
            unsafe { std::slice::from_raw_parts(data, n) }.to_vec()
        };
        f.fields.insert(name, values);
        PlungeStatus::Ok
    })
}

/// Set a DEM frame's ledger.
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_set_ledger(
    frame: *mut PlungeFrame,
    ledger: *const PlungeLedger,
) -> PlungeStatus {
    // SAFETY: handles NULL checked.
    match (unsafe { frame.as_mut() }, unsafe { ledger.as_ref() }) {
        (Some(f), Some(g)) => {
            f.ledger = Some(LedgerValues {
                drag_on_particles: g.drag_on_particles,
                source_to_fluid: g.source_to_fluid,
                particle_volume: g.particle_volume,
                solid_volume_from_eps: g.solid_volume_from_eps,
                // Not in the C ABI: a frame without it is checked against |drag| (the
                // protocol's fallback), so PlungeLedger keeps its layout.
                drag_magnitude: [0.0; 3],
            });
            PlungeStatus::Ok
        }
        _ => fail(PlungeStatus::Argument, "frame or ledger is NULL"),
    }
}

/// The frame's coupling step.
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_step(frame: *const PlungeFrame) -> u64 {
    // SAFETY: a frame handle or NULL.
    unsafe { frame.as_ref() }.map_or(0, |f| f.step)
}

/// The frame's simulated time (s).
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_time(frame: *const PlungeFrame) -> f64 {
    // SAFETY: a frame handle or NULL.
    unsafe { frame.as_ref() }.map_or(f64::NAN, |f| f.time)
}

/// The frame's coupling interval (s).
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_dt(frame: *const PlungeFrame) -> f64 {
    // SAFETY: a frame handle or NULL.
    unsafe { frame.as_ref() }.map_or(f64::NAN, |f| f.dt)
}

/// The named field's values (`*n` of them), valid until the frame is freed or set again;
/// NULL (and `*n` = 0) when the frame has no such field.
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_get(
    frame: *const PlungeFrame,
    name: *const c_char,
    n: *mut usize,
) -> *const f64 {
    // SAFETY: handles NULL checked; a NUL-terminated name.
    let (Some(f), Ok(Some(name))) = (unsafe { frame.as_ref() }, unsafe { opt_str(name, "name") })
    else {
        set_error("frame or name is NULL");
        return std::ptr::null();
    };
    let found = f.fields.get(&name);
    if !n.is_null() {
        // SAFETY: the caller's output.
        unsafe { *n = found.map_or(0, Vec::len) };
    }
    found.map_or(std::ptr::null(), |v| v.as_ptr())
}

/// The ledger of a received DEM frame into `*out` (Argument when the frame has none).
#[no_mangle]
pub unsafe extern "C" fn plunge_frame_ledger(
    frame: *const PlungeFrame,
    out: *mut PlungeLedger,
) -> PlungeStatus {
    // SAFETY: handles NULL checked.
    match (unsafe { frame.as_ref() }, unsafe { out.as_mut() }) {
        (
            Some(PlungeFrame {
                ledger: Some(g), ..
            }),
            Some(o),
        ) => {
            *o = PlungeLedger {
                drag_on_particles: g.drag_on_particles,
                source_to_fluid: g.source_to_fluid,
                particle_volume: g.particle_volume,
                solid_volume_from_eps: g.solid_volume_from_eps,
            };
            PlungeStatus::Ok
        }
        (Some(_), Some(_)) => fail(PlungeStatus::Argument, "the frame has no ledger"),
        _ => fail(PlungeStatus::Argument, "frame or out is NULL"),
    }
}

/// Every field name a frame may carry.
const KNOWN: [&str; 14] = [
    names::VOID_FRACTION,
    names::VOID_FRACTION_RATE,
    names::MOMENTUM_SOURCE[0],
    names::MOMENTUM_SOURCE[1],
    names::MOMENTUM_SOURCE[2],
    names::DRAG_COEFFICIENT[0],
    names::DRAG_COEFFICIENT[1],
    names::DRAG_COEFFICIENT[2],
    names::VELOCITY[0],
    names::VELOCITY[1],
    names::VELOCITY[2],
    names::PRESSURE_GRADIENT[0],
    names::PRESSURE_GRADIENT[1],
    names::PRESSURE_GRADIENT[2],
];

impl PlungeFrame {
    /// The field `name` with exactly `len` values.
    fn take(&mut self, name: &str, len: usize) -> Result<Vec<f64>, String> {
        match self.fields.remove(name) {
            Some(v) if v.len() == len => Ok(v),
            Some(v) => Err(format!(
                "{name} has {} values; the grid needs {len}",
                v.len()
            )),
            None => Err(format!("the frame has no {name}")),
        }
    }

    fn axes(&mut self, names: [&str; 3], dims: GridDims) -> Result<[Vec<f64>; 3], String> {
        Ok([
            self.take(names[0], dims.faces(0))?,
            self.take(names[1], dims.faces(1))?,
            self.take(names[2], dims.faces(2))?,
        ])
    }

    fn optional_axes(
        &mut self,
        names: [&str; 3],
        dims: GridDims,
    ) -> Result<Option<[Vec<f64>; 3]>, String> {
        if names.iter().all(|n| !self.fields.contains_key(*n)) {
            return Ok(None);
        }
        self.axes(names, dims).map(Some)
    }

    /// Encode for the link's role (lengths checked against the grid).
    fn encode(mut self, l: &PlungeLink) -> Result<Vec<u8>, String> {
        let (grid_id, dims) = l.grid.ok_or("no handshake yet")?;
        let f = &mut self;
        let bytes = match l.role {
            Role::Fluid => FluidFields {
                step: f.step,
                time: f.time,
                dt: f.dt,
                velocity: f.axes(names::VELOCITY, dims)?,
                pressure_gradient: f.optional_axes(names::PRESSURE_GRADIENT, dims)?,
            }
            .encode(&l.run_id, grid_id),
            _ => ParticleFields {
                step: f.step,
                time: f.time,
                dt: f.dt,
                void_fraction: f.take(names::VOID_FRACTION, dims.cells())?,
                void_fraction_rate: f.take(names::VOID_FRACTION_RATE, dims.cells())?,
                momentum_source: f.axes(names::MOMENTUM_SOURCE, dims)?,
                drag_coefficient: f.optional_axes(names::DRAG_COEFFICIENT, dims)?,
                ledger: f.ledger.unwrap_or_default(),
            }
            .encode(&l.run_id, grid_id),
        };
        if let Some(extra) = self.fields.keys().next() {
            return Err(format!("{extra} does not belong in a frame of this role"));
        }
        Ok(bytes)
    }
}

/// Send a frame (copied; the caller keeps and frees it). Its fields must be the role's,
/// with the grid's lengths.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_send(
    link: *mut PlungeLink,
    frame: *const PlungeFrame,
) -> PlungeStatus {
    guarded("plunge_link_send", || {
        let l = match unsafe { link_mut(link) } {
            Ok(l) => l,
            Err(s) => return s,
        };
        // SAFETY: a frame handle, NULL checked.
        let Some(f) = (unsafe { frame.as_ref() }) else {
            return fail(PlungeStatus::Argument, "frame is NULL");
        };
        let bytes = match f.clone().encode(l) {
            Ok(b) => b,
            Err(e) => return fail(PlungeStatus::Argument, &format!("frame {}: {e}", f.step)),
        };
        match l.link.send_frame(bytes) {
            Ok(()) => PlungeStatus::Ok,
            Err(e) => fail(link_status(&e), &e.to_string()),
        }
    })
}

/// Receive the peer's next frame into `*out` (a new frame: free it). Every check of
/// docs/protocol.md is made; a frame that fails one is refused (the peer gets an ERROR
/// naming it) and BadFrame returned. PeerStopped: the peer finished normally.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_recv(
    link: *mut PlungeLink,
    out: *mut *mut PlungeFrame,
) -> PlungeStatus {
    guarded("plunge_link_recv", || {
        let l = match unsafe { link_mut(link) } {
            Ok(l) => l,
            Err(s) => return s,
        };
        if out.is_null() {
            return fail(PlungeStatus::Argument, "out is NULL");
        }
        let Some((grid_id, dims)) = l.grid else {
            return fail(PlungeStatus::Argument, "no handshake yet");
        };
        let due = l.link.stats.frames_received;
        let bytes = match l.link.recv_frame() {
            Ok(b) => b,
            Err(e) => return fail(link_status(&e), &e.to_string()),
        };
        let peer = if l.role == Role::Fluid {
            "DEM"
        } else {
            "fluid"
        };
        let frame = match l.role {
            Role::Fluid => ParticleFields::decode(bytes, &l.run_id, grid_id, dims).map(|p| {
                let mut fields = BTreeMap::new();
                fields.insert(names::VOID_FRACTION.to_string(), p.void_fraction);
                fields.insert(names::VOID_FRACTION_RATE.to_string(), p.void_fraction_rate);
                for (n, v) in names::MOMENTUM_SOURCE.iter().zip(p.momentum_source) {
                    fields.insert(n.to_string(), v);
                }
                if let Some(k) = p.drag_coefficient {
                    for (n, v) in names::DRAG_COEFFICIENT.iter().zip(k) {
                        fields.insert(n.to_string(), v);
                    }
                }
                PlungeFrame {
                    step: p.step,
                    time: p.time,
                    dt: p.dt,
                    fields,
                    ledger: Some(p.ledger),
                }
            }),
            _ => FluidFields::decode(bytes, &l.run_id, grid_id, dims).map(|f| {
                let mut fields = BTreeMap::new();
                for (n, v) in names::VELOCITY.iter().zip(f.velocity) {
                    fields.insert(n.to_string(), v);
                }
                if let Some(g) = f.pressure_gradient {
                    for (n, v) in names::PRESSURE_GRADIENT.iter().zip(g) {
                        fields.insert(n.to_string(), v);
                    }
                }
                PlungeFrame {
                    step: f.step,
                    time: f.time,
                    dt: f.dt,
                    fields,
                    ledger: None,
                }
            }),
        };
        let why = match &frame {
            Err(e) => Some(e.to_string()),
            Ok(f) if f.step != due => Some(format!("step {} where step {due} was due", f.step)),
            Ok(f) if f.dt != l.interval => Some(format!(
                "step {} has dt {} s, the handshake's interval is {} s",
                f.step, f.dt, l.interval
            )),
            // The time of a frame's state lies within the run and one interval
            // (docs/protocol.md, "Fields").
            Ok(f)
                if !(f.time >= 0.0
                    && f.time <= l.interval * (l.steps as f64 + 1.0) * (1.0 + 1e-9)) =>
            {
                Some(format!(
                    "step {} has time {} s, outside [0, {} s] (the run and one interval)",
                    f.step,
                    f.time,
                    l.interval * (l.steps as f64 + 1.0)
                ))
            }
            Ok(_) => None,
        };
        if let Some(why) = why {
            let why = format!("bad frame from the {peer} node: {why}");
            let _ = l.link.send_control(ControlKind::ControlError, due, &why);
            return fail(PlungeStatus::BadFrame, &why);
        }
        match frame {
            Ok(f) => {
                // SAFETY: checked non-NULL above.
                unsafe { *out = Box::into_raw(Box::new(f)) };
                PlungeStatus::Ok
            }
            Err(e) => fail(PlungeStatus::BadFrame, &e.to_string()),
        }
    })
}

/// End a run normally after `steps` coupling steps: STOP "finished" to the peer, up to 2 s
/// for it to read our last frame, close. The handle is given back (even on an error).
#[no_mangle]
pub unsafe extern "C" fn plunge_link_finish(link: *mut PlungeLink, steps: u64) -> PlungeStatus {
    guarded("plunge_link_finish", || {
        if link.is_null() {
            return fail(PlungeStatus::Argument, "link is NULL");
        }
        // SAFETY: a handle from plunge_link_open (documented); taken back here.
        let l = unsafe { Box::from_raw(link) };
        match l.link.finish(steps, Duration::from_secs(2)) {
            Ok(()) => PlungeStatus::Ok,
            Err(e) => fail(link_status(&e), &e.to_string()),
        }
    })
}

/// End a run on an error of this code: ERROR with `reason` to the peer, close. The handle
/// is given back.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_abort(
    link: *mut PlungeLink,
    reason: *const c_char,
) -> PlungeStatus {
    guarded("plunge_link_abort", || {
        if link.is_null() {
            return fail(PlungeStatus::Argument, "link is NULL");
        }
        // SAFETY: a handle from plunge_link_open; taken back here.
        let l = unsafe { Box::from_raw(link) };
        let why = unsafe { opt_str(reason, "reason") }
            .ok()
            .flatten()
            .unwrap_or_else(|| "the participant stopped".into());
        let _ = l.link.send_control(
            ControlKind::ControlError,
            l.link.stats.frames_received,
            &why,
        );
        match l.link.close() {
            Ok(()) => PlungeStatus::Ok,
            Err(e) => fail(link_status(&e), &e.to_string()),
        }
    })
}

/// Close a link without telling the peer anything (its lease will show it gone). The
/// handle is given back; NULL is ignored.
#[no_mangle]
pub unsafe extern "C" fn plunge_link_close(link: *mut PlungeLink) {
    if !link.is_null() {
        // SAFETY: a handle from plunge_link_open; taken back here.
        let l = unsafe { Box::from_raw(link) };
        let _ = l.link.close();
    }
}
