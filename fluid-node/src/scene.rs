//! Fluid-only scene files (TOML): the `[fluid]` table of a Plunge scene. Unknown keys are
//! refused; errors name the file, the line and the key.
use crate::bc::{Bc, Boundaries};
use crate::grid::Grid;
use crate::poisson::PoissonParams;
use crate::solver::{Advection, FluidConfig};
use serde::{Deserialize, Serialize};

/// A fluid-only scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidScene {
    #[serde(default)]
    /// Free-form title.
    pub title: Option<String>,
    /// `[fluid]`: grid, properties, step and boundaries.
    pub fluid: FluidSpec,
    #[serde(default)]
    /// `[output]`: what is written.
    pub output: FluidOutput,
}

/// Memory per fluid cell (bytes): 364 B/cell measured (max RSS of a 64³ cavity run, the
/// binary included), rounded up.
pub const BYTES_PER_CELL: f64 = 400.0;

fn default_max_memory() -> f64 {
    8.0
}

/// `[fluid]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Cells per axis.
    pub cells: [usize; 3],
    /// Largest memory the fluid grid may take (GiB, by [`BYTES_PER_CELL`]); a larger grid is
    /// refused before anything is allocated (issue 14).
    #[serde(default = "default_max_memory")]
    pub max_memory_gib: f64,
    /// Box size (m).
    pub size: [f64; 3],
    #[serde(default)]
    /// Lower corner of the box (m).
    pub origin: [f64; 3],
    /// Kinematic viscosity (m²/s); water at 20 °C: 1.0034e-6.
    pub viscosity: f64,
    /// Simulated time (s); in a coupled scene the DEM node's `run.duration` rules instead.
    #[serde(default)]
    pub duration: Option<f64>,
    /// Density (kg/m³), for the particle forces in coupled scenes; water at 20 °C: 998.2.
    #[serde(default = "water_density")]
    pub density: f64,
    /// Time between ParaView snapshots in coupled runs (s); default: 20 per run.
    #[serde(default)]
    pub snapshot_interval: Option<f64>,
    #[serde(default = "default_cfl")]
    /// Target Courant number of the adaptive step.
    pub cfl: f64,
    #[serde(default)]
    /// Fixed fluid step (s); must satisfy the stability limits.
    pub dt: Option<f64>,
    #[serde(default)]
    /// Advection scheme.
    pub advection: Advection,
    /// Relative tolerance of the pressure solve: MG-PCG stops when ‖b − Aφ‖₂ ≤ this · ‖b‖₂
    /// (decision 68: 1e-6 by default; round 1's 1e-9 takes 1.5 times the iterations and moves
    /// a settling bead by 3e-10 of its speed).
    #[serde(default = "default_pressure_tolerance")]
    pub pressure_tolerance: f64,
    /// The pressure solve's first guess (decision 69).
    #[serde(default)]
    pub pressure_guess: PressureGuess,
    #[serde(default)]
    /// Uniform body force per unit mass (m/s²).
    pub body_force: [f64; 3],
    /// Uniform void fraction (a prescribed porous medium; 1 = clear fluid).
    #[serde(default = "one")]
    pub void_fraction: f64,
    /// Uniform linear drag coefficient (1/s) on every face.
    #[serde(default)]
    pub drag: f64,
    /// A prescribed porous layer at the bottom (cells whose centre is below `top`).
    #[serde(default)]
    pub porous_layer: Option<PorousLayer>,
    /// An inflow face whose velocity changes linearly in time (fluidisation ramps).
    #[serde(default)]
    pub inflow_ramp: Option<InflowRamp>,
    /// Boundary condition per face.
    pub boundaries: FaceBcs,
}

/// `[fluid.inflow_ramp]`: the inflow velocity of `face` goes linearly from `from` at time
/// `start` to `to` at time `end` (m/s), constant outside.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InflowRamp {
    /// The inflow face, `x-` … `z+`.
    pub face: String,
    /// Start of the ramp (s).
    pub start: f64,
    /// End of the ramp (s).
    pub end: f64,
    /// Inflow velocity before `start` (m/s).
    pub from: [f64; 3],
    /// Inflow velocity after `end` (m/s).
    pub to: [f64; 3],
}

/// Axis and side (0 low, 1 high) of a face name `x-` … `z+`.
pub fn face_index(name: &str) -> Option<(usize, usize)> {
    let names = ["x-", "x+", "y-", "y+", "z-", "z+"];
    names
        .iter()
        .position(|n| *n == name)
        .map(|k| (k / 2, k % 2))
}

impl InflowRamp {
    /// The inflow velocity at time `t`.
    pub fn velocity(&self, t: f64) -> [f64; 3] {
        let w = ((t - self.start) / (self.end - self.start)).clamp(0.0, 1.0);
        [0, 1, 2].map(|a| self.from[a] + w * (self.to[a] - self.from[a]))
    }

    /// Set the ramped face of `s` to its velocity at the solver's time.
    pub fn apply(&self, s: &mut crate::solver::FluidSolver) {
        if let Some((a, side)) = face_index(&self.face) {
            s.cfg.boundaries.0[a][side] = Bc::Inflow {
                velocity: self.velocity(s.time),
            };
        }
    }
}

/// `[fluid.porous_layer]`: void fraction `void_fraction` below height `top` (m).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PorousLayer {
    /// Top of the layer (m).
    pub top: f64,
    /// Void fraction below it.
    pub void_fraction: f64,
}

/// Conditions per face, spelled as the DEM walls are: `x-`, `x+`, …
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaceBcs {
    #[serde(rename = "x-")]
    /// The x = lo face.
    pub x_lo: Bc,
    #[serde(rename = "x+")]
    /// The x = hi face.
    pub x_hi: Bc,
    #[serde(rename = "y-")]
    /// The y = lo face.
    pub y_lo: Bc,
    #[serde(rename = "y+")]
    /// The y = hi face.
    pub y_hi: Bc,
    #[serde(rename = "z-")]
    /// The z = lo face.
    pub z_lo: Bc,
    #[serde(rename = "z+")]
    /// The z = hi face.
    pub z_hi: Bc,
}

/// `[output]`
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidOutput {
    /// Time between ParaView snapshots (s); default duration/20.
    #[serde(default)]
    pub interval: Option<f64>,
}

/// `fluid.pressure_guess`: where each pressure solve starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureGuess {
    /// The last step's φ (round 1's warm start).
    Previous,
    /// φ extrapolated linearly in time from the last two steps (decision 69; the default).
    Extrapolated,
}

impl Default for PressureGuess {
    /// The solver's own default (`PoissonParams::default`), so the two cannot disagree.
    fn default() -> Self {
        if PoissonParams::default().extrapolated_guess {
            PressureGuess::Extrapolated
        } else {
            PressureGuess::Previous
        }
    }
}

fn default_pressure_tolerance() -> f64 {
    PoissonParams::default().tolerance
}
/// The range `fluid.pressure_tolerance` may take.
pub const PRESSURE_TOLERANCE_RANGE: std::ops::RangeInclusive<f64> = 1e-12..=1e-3;
fn default_cfl() -> f64 {
    0.5
}
fn one() -> f64 {
    1.0
}
fn water_density() -> f64 {
    998.2
}

/// The fluid node's view of a coupled scene: only `[fluid]` (other tables belong to the
/// DEM node; `[fluid]` itself still refuses unknown keys).
#[derive(Debug, Clone, Deserialize)]
pub struct CoupledFluidScene {
    /// The `[fluid]` table.
    pub fluid: FluidSpec,
}

fn toml_error(text: &str, file: &str, e: toml::de::Error) -> String {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        .unwrap_or(0);
    format!("{file}:{line}: {}", e.message().trim())
}

impl CoupledFluidScene {
    /// Parse the `[fluid]` table of a coupled scene; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<FluidScene, String> {
        let c: CoupledFluidScene = toml::from_str(text).map_err(|e| toml_error(text, file, e))?;
        let scene = FluidScene {
            title: None,
            fluid: c.fluid,
            output: FluidOutput::default(),
        };
        scene.check(file, false)?;
        Ok(scene)
    }
}

impl FluidScene {
    /// Parse scene text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, String> {
        let scene: FluidScene = toml::from_str(text).map_err(|e| toml_error(text, file, e))?;
        scene.check(file, true)?;
        Ok(scene)
    }

    /// The simulated time of a fluid-only scene.
    pub fn duration(&self) -> f64 {
        self.fluid.duration.unwrap_or(0.0)
    }

    /// Check every value; `alone` = a fluid-only scene (needs its own duration).
    fn check(&self, file: &str, alone: bool) -> Result<(), String> {
        let f = &self.fluid;
        let bad = |key: &str, msg: String| Err(format!("{file}: `fluid.{key}`: {msg}"));
        if f.cells.contains(&0) {
            return bad(
                "cells",
                format!("is {:?}; every count must be ≥ 1", f.cells),
            );
        }
        // Before anything is allocated: the grid's memory by estimate (f64: no overflow).
        let gib =
            f.cells.iter().map(|&n| n as f64).product::<f64>() * BYTES_PER_CELL / 2f64.powi(30);
        if !(f.max_memory_gib.is_finite() && f.max_memory_gib > 0.0) {
            return bad(
                "max_memory_gib",
                format!("is {}; must be a number > 0 (GiB)", f.max_memory_gib),
            );
        }
        if gib > f.max_memory_gib {
            return bad(
                "cells",
                format!(
                    "{:?} is {:.3e} cells, about {gib:.3e} GiB at {BYTES_PER_CELL} bytes each, over `fluid.max_memory_gib` = {} GiB; use fewer cells or raise that limit",
                    f.cells,
                    f.cells.iter().map(|&n| n as f64).product::<f64>(),
                    f.max_memory_gib
                ),
            );
        }
        if !f.size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return bad("size", format!("is {:?}; every length must be > 0", f.size));
        }
        // Issue 14: NaN and infinities here used to pass and fail later inside the node.
        if !f.origin.iter().all(|x| x.is_finite()) {
            return bad(
                "origin",
                format!(
                    "is {:?}; every coordinate must be a finite number (m)",
                    f.origin
                ),
            );
        }
        if !f.body_force.iter().all(|x| x.is_finite()) {
            return bad(
                "body_force",
                format!(
                    "is {:?}; every component must be a finite number (m/s²)",
                    f.body_force
                ),
            );
        }
        if let Some(dt) = f.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return bad(
                    "dt",
                    format!(
                        "is {dt}; must be a finite number > 0 (s), or left out for the CFL step"
                    ),
                );
            }
        }
        if !(f.viscosity.is_finite() && f.viscosity > 0.0) {
            return bad(
                "viscosity",
                format!("is {}; must be a finite number > 0", f.viscosity),
            );
        }
        match f.duration {
            Some(d) if !(d.is_finite() && d > 0.0) => {
                return bad("duration", format!("is {d}; must be > 0"));
            }
            None if alone => {
                return bad(
                    "duration",
                    "is missing; a fluid-only scene needs it (s)".into(),
                );
            }
            _ => {}
        }
        if !(f.density.is_finite() && f.density > 0.0) {
            return bad("density", format!("is {}; must be > 0 (kg/m³)", f.density));
        }
        if !(f.void_fraction > 0.0 && f.void_fraction <= 1.0) {
            return bad(
                "void_fraction",
                format!("is {}; must be in (0, 1]", f.void_fraction),
            );
        }
        if !(f.cfl > 0.0 && f.cfl <= 1.0) {
            return bad("cfl", format!("is {}; must be in (0, 1]", f.cfl));
        }
        if !PRESSURE_TOLERANCE_RANGE.contains(&f.pressure_tolerance) {
            return bad(
                "pressure_tolerance",
                format!(
                    "is {}; must be in [{:e}, {:e}] (relative residual of the pressure solve)",
                    f.pressure_tolerance,
                    PRESSURE_TOLERANCE_RANGE.start(),
                    PRESSURE_TOLERANCE_RANGE.end()
                ),
            );
        }
        if f.drag.is_nan() || f.drag < 0.0 {
            return bad("drag", format!("is {}; must be ≥ 0", f.drag));
        }
        if let Some(layer) = f.porous_layer {
            if !(layer.void_fraction > 0.0 && layer.void_fraction <= 1.0) {
                return bad(
                    "porous_layer.void_fraction",
                    format!("is {}; must be in (0, 1]", layer.void_fraction),
                );
            }
        }
        if let Some(r) = &f.inflow_ramp {
            let Some((a, side)) = face_index(&r.face) else {
                return bad(
                    "inflow_ramp.face",
                    format!(
                        "is {:?}; allowed: \"x-\", \"x+\", \"y-\", \"y+\", \"z-\", \"z+\"",
                        r.face
                    ),
                );
            };
            let b = &f.boundaries;
            let bcs = [[b.x_lo, b.x_hi], [b.y_lo, b.y_hi], [b.z_lo, b.z_hi]];
            if !matches!(bcs[a][side], Bc::Inflow { .. }) {
                return bad(
                    "inflow_ramp.face",
                    format!(
                        "face {:?} must have kind = \"inflow\" in [fluid.boundaries]",
                        r.face
                    ),
                );
            }
            if r.end.partial_cmp(&r.start) != Some(std::cmp::Ordering::Greater) {
                return bad(
                    "inflow_ramp.end",
                    format!("is {}; must be after start {}", r.end, r.start),
                );
            }
        }
        Ok(())
    }

    /// Void fraction per cell: `void_fraction`, and the porous layer's value below its top.
    pub fn void_fraction_field(&self) -> Vec<f64> {
        let g = self.config().grid;
        let f = &self.fluid;
        let mut eps = vec![f.void_fraction; g.cells()];
        if let Some(layer) = f.porous_layer {
            for k in 0..g.n[2] {
                let z = g.origin[2] + (k as f64 + 0.5) * g.h[2];
                if z < layer.top {
                    for j in 0..g.n[1] {
                        for i in 0..g.n[0] {
                            eps[g.c(i, j, k)] = layer.void_fraction;
                        }
                    }
                }
            }
        }
        eps
    }

    /// Solver configuration of the scene.
    pub fn config(&self) -> FluidConfig {
        let f = &self.fluid;
        let b = &f.boundaries;
        FluidConfig {
            grid: Grid::new(f.cells, f.size, f.origin),
            boundaries: Boundaries([[b.x_lo, b.x_hi], [b.y_lo, b.y_hi], [b.z_lo, b.z_hi]]),
            viscosity: f.viscosity,
            body_force: f.body_force,
            cfl: f.cfl,
            dt: f.dt,
            advection: f.advection,
            poisson: PoissonParams {
                tolerance: f.pressure_tolerance,
                extrapolated_guess: f.pressure_guess == PressureGuess::Extrapolated,
                ..PoissonParams::default()
            },
        }
    }
}
