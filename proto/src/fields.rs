//! The two field sets of a coupling step, the ledger and the grid as plain Rust values.
//! Solver code uses these types and never touches prost messages; they build without the
//! `wire` feature (the FMU and the solver libraries use them so). The field names and array
//! lengths are fixed here, once, for every participant (`docs/protocol.md`, "Fields");
//! `codec.rs` turns them into frames.

/// The fluid grid as the handshake announces it: uniform cells, SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSpec {
    /// Cells per axis.
    pub cells: [usize; 3],
    /// Lower corner (m).
    pub origin: [f64; 3],
    /// Cell size per axis (m).
    pub spacing: [f64; 3],
    /// Boundary kind per face, `x-, x+, y-, y+, z-, z+` (e.g. `no_slip`, `slip`).
    pub boundaries: [&'static str; 6],
}

impl GridSpec {
    /// The grid id every frame repeats: FNV-1a 64 over, per axis, the cell count (u64 LE),
    /// the origin and the spacing (f64 LE), so both sides can tell two grids apart
    /// (`docs/protocol.md`, "Handshake").
    pub fn grid_id(&self) -> u64 {
        grid_hash(self.cells.map(|n| n as u64), self.origin, self.spacing)
    }
}

/// The grid id of a grid: FNV-1a 64 (offset basis 0xcbf29ce484222325, prime 0x100000001b3)
/// over 72 bytes, byte by byte: for x, then y, then z, the cell count as u64 little-endian,
/// the origin and the spacing as f64 little-endian (docs/protocol.md, "Grid id").
pub fn grid_hash(cells: [u64; 3], origin: [f64; 3], spacing: [f64; 3]) -> u64 {
    let mut h = crate::hash::Fnv1a::default();
    for a in 0..3 {
        h.eat(&cells[a].to_le_bytes());
        h.eat(&origin[a].to_le_bytes());
        h.eat(&spacing[a].to_le_bytes());
    }
    h.value()
}

/// The boundary kinds a grid description may name, per face (docs/protocol.md).
pub const BOUNDARY_KINDS: [&str; 5] = ["no_slip", "slip", "periodic", "inflow", "outflow"];

/// The capabilities a handshake may offer (docs/protocol.md); any other is refused, so a
/// misspelt one cannot silently switch a feature off.
pub const CAPABILITIES: [&str; 3] = ["implicit_drag", "drag_impulse_ledger", "void_fraction_rate"];

/// Cell counts of the fluid grid, from which every array length follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GridDims(pub [usize; 3]);

impl GridDims {
    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.0.iter().product()
    }

    /// Number of faces normal to `axis` on the MAC grid: n_axis + 1 along that axis.
    pub fn faces(&self, axis: usize) -> usize {
        let mut n = self.0;
        n[axis] += 1;
        n.iter().product()
    }
}

/// The conservation ledger of one frame (the `Ledger` message).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LedgerValues {
    /// Total fluid force on the particles (N) that the momentum source answers.
    pub drag_on_particles: [f64; 3],
    /// Sum over the faces of source × face volume (N).
    pub source_to_fluid: [f64; 3],
    /// Sum of the particle volumes (m³).
    pub particle_volume: f64,
    /// ∫(1 − ε) dV over the grid (m³).
    pub solid_volume_from_eps: f64,
    /// Σᵢ |fᵢ| per axis over the particles' fluid forces (N), the scale of the round-off in
    /// `drag_on_particles` and `source_to_fluid` (protocol 0.7; all zero = not sent). When a
    /// bed's forces cancel, the net drag is no scale for the round-off of its sum.
    pub drag_magnitude: [f64; 3],
}

impl LedgerValues {
    /// The force against which the momentum imbalance is measured: |Σᵢ |fᵢ|| when the
    /// sender gave `drag_magnitude`, else |drag| (a frame of an older sender or a C link).
    /// The round-off of an n-term sum is bounded by n·u·Σ|fᵢ| (Higham 2002, §4.2), not by
    /// the net sum, which cancels in a resting bed. A magnitude that is not finite would
    /// hide any imbalance, so it counts as not sent.
    pub fn momentum_scale(&self) -> f64 {
        let norm = |v: &[f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let magnitude = norm(&self.drag_magnitude);
        if magnitude.is_finite() && magnitude > 0.0 {
            magnitude
        } else {
            norm(&self.drag_on_particles)
        }
    }

    /// Largest relative imbalance of momentum (|drag + source| / max(scale, floor), the
    /// scale of [`Self::momentum_scale`]) and of volume (|V_p − ∫(1−ε)| / max(V_p, floor)).
    pub fn imbalance(&self) -> (f64, f64) {
        let d: f64 = (0..3)
            .map(|a| (self.drag_on_particles[a] + self.source_to_fluid[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        let scale = self.momentum_scale().max(1e-300);
        let v = (self.particle_volume - self.solid_volume_from_eps).abs()
            / self.particle_volume.max(1e-300);
        (d / scale, v)
    }
}

/// Particle side → fluid side, once per coupling step: the state at `time`.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParticleFields {
    /// Coupling step number.
    pub step: u64,
    /// Simulated time of the state (s).
    pub time: f64,
    /// Coupling interval (s).
    pub dt: f64,
    /// ε per cell.
    pub void_fraction: Vec<f64>,
    /// ∂ε/∂t per cell (1/s).
    pub void_fraction_rate: Vec<f64>,
    /// Force per unit volume on the fluid (N/m³), per face, one array per axis. With
    /// `drag_coefficient` it is the explicit part `K v_p` of the drag `K (v_p − u)`.
    pub momentum_source: [Vec<f64>; 3],
    /// Semi-implicit exchange: the drag coefficient per unit volume K (kg/(m³·s)) on the
    /// faces; the fluid then applies `momentum_source − K u` with u implicit.
    pub drag_coefficient: Option<[Vec<f64>; 3]>,
    /// The conservation ledger of the step.
    pub ledger: LedgerValues,
}

/// Fluid side → particle side, once per coupling step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FluidFields {
    /// Coupling step number.
    pub step: u64,
    /// Time of the velocity field.
    pub time: f64,
    /// Coupling interval (s).
    pub dt: f64,
    /// Interstitial fluid velocity on the faces (m/s), one array per axis.
    pub velocity: [Vec<f64>; 3],
    /// Gradient of the pressure departure from hydrostatic on the faces (Pa/m), for the
    /// pressure-gradient force −V ∇p′ on the particles (absent: not sent).
    pub pressure_gradient: Option<[Vec<f64>; 3]>,
}

/// Names of the fields on the wire.
pub mod names {
    /// ε per cell.
    pub const VOID_FRACTION: &str = "void_fraction";
    /// ∂ε/∂t per cell.
    pub const VOID_FRACTION_RATE: &str = "void_fraction_rate";
    /// Momentum source per face, per axis.
    pub const MOMENTUM_SOURCE: [&str; 3] = [
        "momentum_source_x",
        "momentum_source_y",
        "momentum_source_z",
    ];
    /// Semi-implicit drag coefficient per face, per axis.
    pub const DRAG_COEFFICIENT: [&str; 3] = [
        "drag_coefficient_x",
        "drag_coefficient_y",
        "drag_coefficient_z",
    ];
    /// Fluid face velocity, per axis.
    pub const VELOCITY: [&str; 3] = ["velocity_x", "velocity_y", "velocity_z"];
    /// Pressure gradient ∇p′ per face, per axis.
    pub const PRESSURE_GRADIENT: [&str; 3] = [
        "pressure_gradient_x",
        "pressure_gradient_y",
        "pressure_gradient_z",
    ];

    /// The range a receiver takes for each field (docs/protocol.md, Fields), or `None` for
    /// a name it does not know. The limits are far beyond any run that means anything
    /// (water's speed of sound is 1.5e3 m/s; a glass bed's weight is 2.4e4 N/m³), so a
    /// value outside them is a sender's blow-up or a forgery, refused at decode (issue 14)
    /// instead of wrecking the receiver's state steps later.
    pub fn bounds(name: &str) -> Option<(f64, f64)> {
        let is = |set: [&str; 3]| set.contains(&name);
        if name == VOID_FRACTION {
            Some((0.0, 1.0))
        } else if name == VOID_FRACTION_RATE {
            Some((-1e6, 1e6))
        } else if is(MOMENTUM_SOURCE) || is(PRESSURE_GRADIENT) {
            Some((-1e12, 1e12))
        } else if is(DRAG_COEFFICIENT) {
            Some((0.0, 1e15))
        } else if is(VELOCITY) {
            Some((-1e4, 1e4))
        } else {
            None
        }
    }

    /// The range of each ledger entry (`FieldFrame.ledger`): forces ±1e15 N, Σ|fᵢ| and the
    /// volumes in [0, 1e15] (N, m³), as far beyond any meaningful run as the fields' ranges
    /// are; `None` for a name that is no ledger entry.
    pub fn ledger_bounds(entry: &str) -> Option<(f64, f64)> {
        match entry {
            "drag_on_particles" | "source_to_fluid" => Some((-1e15, 1e15)),
            "drag_magnitude" | "particle_volume" | "solid_volume_from_eps" => Some((0.0, 1e15)),
            _ => None,
        }
    }
}
