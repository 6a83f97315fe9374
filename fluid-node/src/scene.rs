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
    pub title: Option<String>,
    pub fluid: FluidSpec,
    #[serde(default)]
    pub output: FluidOutput,
}

/// `[fluid]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Cells per axis.
    pub cells: [usize; 3],
    /// Box size (m).
    pub size: [f64; 3],
    #[serde(default)]
    pub origin: [f64; 3],
    /// Kinematic viscosity (m²/s); water at 20 °C: 1.0034e-6.
    pub viscosity: f64,
    /// Simulated time (s).
    pub duration: f64,
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    #[serde(default)]
    pub dt: Option<f64>,
    #[serde(default)]
    pub advection: Advection,
    #[serde(default)]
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
    pub boundaries: FaceBcs,
}

/// `[fluid.porous_layer]`: void fraction `void_fraction` below height `top` (m).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PorousLayer {
    pub top: f64,
    pub void_fraction: f64,
}

/// Conditions per face, spelled as the DEM walls are: `x-`, `x+`, …
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaceBcs {
    #[serde(rename = "x-")]
    pub x_lo: Bc,
    #[serde(rename = "x+")]
    pub x_hi: Bc,
    #[serde(rename = "y-")]
    pub y_lo: Bc,
    #[serde(rename = "y+")]
    pub y_hi: Bc,
    #[serde(rename = "z-")]
    pub z_lo: Bc,
    #[serde(rename = "z+")]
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

fn default_cfl() -> f64 {
    0.5
}
fn one() -> f64 {
    1.0
}

impl FluidScene {
    /// Parse scene text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, String> {
        let scene: FluidScene = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
                .unwrap_or(0);
            format!("{file}:{line}: {}", e.message().trim())
        })?;
        let f = &scene.fluid;
        let bad = |key: &str, msg: String| Err(format!("{file}: `fluid.{key}`: {msg}"));
        if f.cells.contains(&0) {
            return bad(
                "cells",
                format!("is {:?}; every count must be ≥ 1", f.cells),
            );
        }
        if !f.size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return bad("size", format!("is {:?}; every length must be > 0", f.size));
        }
        if !(f.viscosity.is_finite() && f.viscosity > 0.0) {
            return bad(
                "viscosity",
                format!("is {}; must be a finite number > 0", f.viscosity),
            );
        }
        if !(f.duration.is_finite() && f.duration > 0.0) {
            return bad("duration", format!("is {}; must be > 0", f.duration));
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
        Ok(scene)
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
            poisson: PoissonParams::default(),
        }
    }
}
