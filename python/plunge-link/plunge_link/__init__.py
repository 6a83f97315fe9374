"""Python binding of the Plunge coupling link (issue 15; docs/external-codes.md).

It wraps ``libplunge_link`` (the ``link-c`` crate) with ctypes, as pyprecice wraps
preCICE's library: the link is the same one the Plunge nodes use, so every check of
docs/protocol.md (version, run id, MAC with a run key, grid id, lengths, checksum, finite
values in range, the due step, liveliness, the lease, the WAITING heartbeat) holds here
too, and nothing of the protocol is implemented twice. Fields are numpy float64 arrays in
the layout of docs/protocol.md; the checksum and the copies run in the library.

The library is found at ``$PLUNGE_LINK_LIBRARY``, else next to the repository's
``target/release`` (``cargo build --release -p plunge-link-c``).

Example (the fluid role)::

    from plunge_link import Link, Grid
    with Link.open("fluid", run_id="r1", listen="tcp/127.0.0.1:7447") as link:
        run = link.handshake_fluid(Grid((8, 8, 40), (0, 0, 0), (0.01,) * 3),
                                   ["slip"] * 4 + ["inflow", "outflow"], 998.2, 1.0034e-6)
        for k in range(run.first_step, run.steps):
            frame = link.recv()                      # the DEM's frame k (serial scheme)
            eps = frame["void_fraction"]
            link.send(k, k * run.interval, run.interval, velocity_x=ux, velocity_y=uy, velocity_z=uz)
        link.finish(run.steps)
"""
import ctypes
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Link", "Frame", "Grid", "RunInfo", "FluidInfo", "Ledger", "LinkError", "Observer",
           "Observed", "version"]

_STATUS = {
    0: "OK",
    1: "ARGUMENT",
    2: "TRANSPORT",
    3: "REFUSED",
    4: "PEER_STOPPED",
    5: "PEER_ERROR",
    6: "PEER_GONE",
    7: "TIMEOUT",
    8: "BAD_FRAME",
}


class LinkError(RuntimeError):
    """A call failed: ``status`` is one of the names of PlungeStatus (e.g. "PEER_GONE"),
    the message the library's."""

    def __init__(self, status, message):
        super().__init__(f"{_STATUS.get(status, status)}: {message}")
        self.status = _STATUS.get(status, str(status))
        self.message = message


def _find_library():
    env = os.environ.get("PLUNGE_LINK_LIBRARY")
    if env:
        return env
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "target" / "release" / "libplunge_link.so"
        if cand.exists():
            return str(cand)
    raise OSError("libplunge_link.so not found: set PLUNGE_LINK_LIBRARY, or build it with "
                  "`cargo build --release -p plunge-link-c` in the Plunge repository")


class _Options(ctypes.Structure):
    _fields_ = [("role", ctypes.c_int), ("run_id", ctypes.c_char_p), ("listen", ctypes.c_char_p),
                ("connect", ctypes.c_char_p), ("key_hex", ctypes.c_char_p),
                ("peer_timeout_s", ctypes.c_double), ("step_timeout_s", ctypes.c_double),
                ("lease_ms", ctypes.c_uint64), ("router", ctypes.c_char_p)]


class _Grid(ctypes.Structure):
    _fields_ = [("cells", ctypes.c_uint32 * 3), ("origin", ctypes.c_double * 3),
                ("spacing", ctypes.c_double * 3)]


class _RunInfo(ctypes.Structure):
    _fields_ = [("interval", ctypes.c_double), ("steps", ctypes.c_uint64),
                ("first_step", ctypes.c_uint64), ("parallel", ctypes.c_int32),
                ("substeps", ctypes.c_uint32)]


class _FluidInfo(ctypes.Structure):
    _fields_ = [("grid", _Grid), ("density", ctypes.c_double),
                ("kinematic_viscosity", ctypes.c_double)]


class _Ledger(ctypes.Structure):
    _fields_ = [("drag_on_particles", ctypes.c_double * 3), ("source_to_fluid", ctypes.c_double * 3),
                ("particle_volume", ctypes.c_double), ("solid_volume_from_eps", ctypes.c_double)]


class _ObserverOptions(ctypes.Structure):
    _fields_ = [("run_id", ctypes.c_char_p), ("listen", ctypes.c_char_p), ("connect", ctypes.c_char_p),
                ("key_hex", ctypes.c_char_p), ("record_path", ctypes.c_char_p)]


class _Observed(ctypes.Structure):
    _fields_ = [("sender", ctypes.c_int), ("topic", ctypes.c_int), ("step", ctypes.c_uint64),
                ("time", ctypes.c_double), ("bytes", ctypes.c_uint64),
                ("control", ctypes.c_char_p), ("reason", ctypes.c_char_p)]


_lib = ctypes.CDLL(_find_library())
_P = ctypes.c_void_p
_D = ctypes.POINTER(ctypes.c_double)
for name, args, res in [
    ("plunge_version", [], ctypes.c_char_p),
    ("plunge_last_error", [], ctypes.c_char_p),
    ("plunge_link_open", [ctypes.POINTER(_Options), ctypes.POINTER(_P)], ctypes.c_int),
    ("plunge_link_handshake_fluid", [_P, ctypes.POINTER(_Grid), ctypes.POINTER(ctypes.c_char_p),
                                     ctypes.c_double, ctypes.c_double, ctypes.c_uint64,
                                     ctypes.POINTER(_RunInfo)], ctypes.c_int),
    ("plunge_link_handshake_dem", [_P, ctypes.c_double, ctypes.c_uint64, ctypes.c_char_p,
                                   ctypes.c_uint32, ctypes.c_uint64, ctypes.POINTER(_Grid),
                                   ctypes.POINTER(_FluidInfo)], ctypes.c_int),
    ("plunge_frame_new", [ctypes.c_uint64, ctypes.c_double, ctypes.c_double], _P),
    ("plunge_frame_free", [_P], None),
    ("plunge_frame_set", [_P, ctypes.c_char_p, _D, ctypes.c_size_t], ctypes.c_int),
    ("plunge_frame_set_ledger", [_P, ctypes.POINTER(_Ledger)], ctypes.c_int),
    ("plunge_frame_step", [_P], ctypes.c_uint64),
    ("plunge_frame_time", [_P], ctypes.c_double),
    ("plunge_frame_dt", [_P], ctypes.c_double),
    ("plunge_frame_get", [_P, ctypes.c_char_p, ctypes.POINTER(ctypes.c_size_t)], _D),
    ("plunge_frame_ledger", [_P, ctypes.POINTER(_Ledger)], ctypes.c_int),
    ("plunge_link_send", [_P, _P], ctypes.c_int),
    ("plunge_link_recv", [_P, ctypes.POINTER(_P)], ctypes.c_int),
    ("plunge_link_finish", [_P, ctypes.c_uint64], ctypes.c_int),
    ("plunge_link_abort", [_P, ctypes.c_char_p], ctypes.c_int),
    ("plunge_link_close", [_P], None),
    ("plunge_observer_open", [ctypes.POINTER(_ObserverOptions), ctypes.POINTER(_P)], ctypes.c_int),
    ("plunge_observer_next", [_P, ctypes.c_double, ctypes.POINTER(_Observed)], ctypes.c_int),
    ("plunge_observer_ends", [_P], ctypes.c_uint32),
    ("plunge_observer_close", [_P], ctypes.c_int),
]:
    f = getattr(_lib, name)
    f.argtypes, f.restype = args, res


def _check(status):
    if status != 0:
        raise LinkError(status, (_lib.plunge_last_error() or b"").decode())


def version():
    """The library's version and protocol, e.g. "plunge-link 0.1.0, protocol 0.7"."""
    return _lib.plunge_version().decode()


def _enc(s):
    return None if s is None else s.encode()


@dataclass(frozen=True)
class Grid:
    """A uniform cell-centred grid: cells (nx, ny, nz), origin and spacing (m)."""
    cells: tuple
    origin: tuple
    spacing: tuple

    def faces(self, axis):
        """Number of faces normal to ``axis``."""
        n = list(self.cells)
        n[axis] += 1
        return n[0] * n[1] * n[2]

    @property
    def n_cells(self):
        return self.cells[0] * self.cells[1] * self.cells[2]


@dataclass(frozen=True)
class RunInfo:
    """What the DEM role's handshake asked for."""
    interval: float
    steps: int
    first_step: int
    parallel: bool
    substeps: int


@dataclass(frozen=True)
class FluidInfo:
    """What the fluid role's handshake announced."""
    grid: Grid
    density: float
    kinematic_viscosity: float


@dataclass(frozen=True)
class Ledger:
    """The conservation ledger of a DEM frame (docs/protocol.md)."""
    drag_on_particles: tuple
    source_to_fluid: tuple
    particle_volume: float
    solid_volume_from_eps: float


class Frame:
    """A received frame: ``step``, ``time``, ``dt``, fields by name as numpy arrays (copies),
    and ``ledger`` (DEM frames)."""

    def __init__(self, handle):
        self.step = int(_lib.plunge_frame_step(handle))
        self.time = float(_lib.plunge_frame_time(handle))
        self.dt = float(_lib.plunge_frame_dt(handle))
        self.fields = {}
        for name in _NAMES:
            n = ctypes.c_size_t(0)
            p = _lib.plunge_frame_get(handle, name.encode(), ctypes.byref(n))
            if p:
                self.fields[name] = np.ctypeslib.as_array(p, shape=(n.value,)).copy()
        g = _Ledger()
        self.ledger = None
        if _lib.plunge_frame_ledger(handle, ctypes.byref(g)) == 0:
            self.ledger = Ledger(tuple(g.drag_on_particles), tuple(g.source_to_fluid),
                                 g.particle_volume, g.solid_volume_from_eps)

    def __getitem__(self, name):
        return self.fields[name]

    def __contains__(self, name):
        return name in self.fields


_NAMES = ["void_fraction", "void_fraction_rate", "momentum_source_x", "momentum_source_y",
          "momentum_source_z", "drag_coefficient_x", "drag_coefficient_y", "drag_coefficient_z",
          "velocity_x", "velocity_y", "velocity_z", "pressure_gradient_x", "pressure_gradient_y",
          "pressure_gradient_z"]


class Link:
    """One participant's end of a coupled run (a context manager: leaving the block without
    finish() sends ERROR with the exception, or closes)."""

    def __init__(self, handle):
        self._h = handle

    @classmethod
    def open(cls, role, run_id, listen=None, connect=None, key_hex=None, peer_timeout=0.0,
             step_timeout=0.0, lease_ms=0, router=None):
        """Open the link as ``role`` ("dem" or "fluid"), waiting for the peer to appear.
        With neither ``listen`` nor ``connect`` the fluid listens on tcp/127.0.0.1:7447 and
        the DEM connects there. ``key_hex`` (or PLUNGE_RUN_KEY) is the run key. ``router``
        (a run routed with `plunge run --router` or `plunge serve --router`): the run's
        router, joined as a Zenoh client instead of ``listen``/``connect``."""
        roles = {"dem": 1, "fluid": 2}
        if role not in roles:
            raise ValueError(f"role {role!r}: allowed 'dem', 'fluid'")
        o = _Options(roles[role], _enc(run_id), _enc(listen), _enc(connect), _enc(key_hex),
                     peer_timeout, step_timeout, lease_ms, _enc(router))
        h = _P()
        _check(_lib.plunge_link_open(ctypes.byref(o), ctypes.byref(h)))
        return cls(h)

    def _handle(self):
        if not self._h:
            raise LinkError(1, "the link is closed")
        return self._h

    def handshake_fluid(self, grid, boundaries, density, kinematic_viscosity, first_step=0):
        """Fluid role: announce ``grid`` and its 6 ``boundaries`` (x-, x+, y-, y+, z-, z+) and
        the fluid; returns the DEM's RunInfo."""
        if len(boundaries) != 6:
            raise ValueError("6 boundary kinds: x-, x+, y-, y+, z-, z+")
        g = _Grid((ctypes.c_uint32 * 3)(*grid.cells), (ctypes.c_double * 3)(*grid.origin),
                  (ctypes.c_double * 3)(*grid.spacing))
        b = (ctypes.c_char_p * 6)(*[s.encode() for s in boundaries])
        r = _RunInfo()
        _check(_lib.plunge_link_handshake_fluid(self._handle(), ctypes.byref(g), b, density,
                                                kinematic_viscosity, first_step, ctypes.byref(r)))
        self.grid = grid
        return RunInfo(r.interval, r.steps, r.first_step, bool(r.parallel), r.substeps)

    def handshake_dem(self, interval, steps, scheme="serial", substeps=1, first_step=0,
                      expected=None):
        """DEM role: ask for ``steps`` coupling steps of ``interval`` s; returns FluidInfo. With
        ``expected`` (a Grid), a fluid grid other than it is refused."""
        f = _FluidInfo()
        e = None
        if expected is not None:
            e = ctypes.byref(_Grid((ctypes.c_uint32 * 3)(*expected.cells),
                                   (ctypes.c_double * 3)(*expected.origin),
                                   (ctypes.c_double * 3)(*expected.spacing)))
        _check(_lib.plunge_link_handshake_dem(self._handle(), interval, steps, scheme.encode(),
                                              substeps, first_step, e, ctypes.byref(f)))
        self.grid = Grid(tuple(f.grid.cells), tuple(f.grid.origin), tuple(f.grid.spacing))
        return FluidInfo(self.grid, f.density, f.kinematic_viscosity)

    def send(self, step, time, dt, ledger=None, **fields):
        """Send the frame of ``step``: named fields as arrays (float64, the grid's lengths),
        and a DEM frame's ``ledger`` (a Ledger)."""
        fr = _lib.plunge_frame_new(step, time, dt)
        try:
            keep = []
            for name, values in fields.items():
                a = np.ascontiguousarray(values, dtype=np.float64)
                keep.append(a)
                _check(_lib.plunge_frame_set(fr, name.encode(), a.ctypes.data_as(_D), a.size))
            if ledger is not None:
                g = _Ledger((ctypes.c_double * 3)(*ledger.drag_on_particles),
                            (ctypes.c_double * 3)(*ledger.source_to_fluid),
                            ledger.particle_volume, ledger.solid_volume_from_eps)
                _check(_lib.plunge_frame_set_ledger(fr, ctypes.byref(g)))
            _check(_lib.plunge_link_send(self._handle(), fr))
        finally:
            _lib.plunge_frame_free(fr)

    def recv(self):
        """The peer's next frame (every check made; LinkError on a bad one, or when the peer
        stopped: status PEER_STOPPED, PEER_ERROR, PEER_GONE)."""
        h = _P()
        _check(_lib.plunge_link_recv(self._handle(), ctypes.byref(h)))
        try:
            return Frame(h)
        finally:
            _lib.plunge_frame_free(h)

    def finish(self, steps):
        """End normally after ``steps`` coupling steps (STOP "finished") and close."""
        h, self._h = self._handle(), None
        _check(_lib.plunge_link_finish(h, steps))

    def abort(self, reason):
        """End on an error of this code: ERROR with ``reason`` to the peer, and close."""
        h, self._h = self._handle(), None
        _check(_lib.plunge_link_abort(h, reason.encode()))

    def close(self):
        """Close without telling the peer (its lease shows it gone)."""
        if self._h:
            _lib.plunge_link_close(self._h)
            self._h = None

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        if self._h and kind is not None:
            self.abort(f"the participant stopped: {value}")
        self.close()
        return False


@dataclass
class Observed:
    """One message a passive observer saw: ``sender`` "dem" or "fluid", ``topic``
    "handshake", "frame" or "control", a frame's step and time, a control message's kind
    ("CONTROL_STOP", …) and reason, its size on the wire."""
    sender: str
    topic: str
    step: int
    time: float
    bytes: int
    control: str = ""
    reason: str = ""


class Observer:
    """A passive observer of one run (``plunge_proto::observe``): it publishes nothing and
    declares no liveliness token, so the run goes as it would without it. Zenoh peers do
    not forward each other's messages, so to see both sides it listens and both nodes
    connect to it: start it first, then ``plunge run SCENE --observer ENDPOINT``. With
    ``record``, every message goes to that MCAP file (``plunge protocol show|check``)."""

    def __init__(self, handle):
        self._h = handle

    @classmethod
    def open(cls, run_id, listen=None, connect=None, key_hex=None, record=None):
        o = _ObserverOptions(_enc(run_id), _enc(listen), _enc(connect), _enc(key_hex),
                             _enc(str(record) if record is not None else None))
        h = _P()
        _check(_lib.plunge_observer_open(ctypes.byref(o), ctypes.byref(h)))
        return cls(h)

    def next(self, timeout=1.0):
        """The next message, or None when none came within ``timeout`` seconds."""
        m = _Observed()
        status = _lib.plunge_observer_next(self._handle(), timeout, ctypes.byref(m))
        if status == 7:
            return None
        _check(status)
        return Observed("dem" if m.sender == 1 else "fluid",
                        ("handshake", "frame", "control")[m.topic], int(m.step), float(m.time),
                        int(m.bytes), (m.control or b"").decode(), (m.reason or b"").decode())

    @property
    def ends(self):
        """STOP and ERROR messages seen so far (a finished run: 2)."""
        return int(_lib.plunge_observer_ends(self._handle()))

    def _handle(self):
        if not self._h:
            raise LinkError(1, "the observer is closed")
        return self._h

    def close(self):
        """Close the session and finish the recording."""
        if self._h:
            h, self._h = self._h, None
            _check(_lib.plunge_observer_close(h))

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        self.close()
        return False
