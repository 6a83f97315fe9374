#![warn(missing_docs)]
//! The Plunge fluid node as an FMI 3.0 co-simulation FMU: the porous (volume-averaged)
//! Navier–Stokes solver of `fluid-node`, with the particle fields of the wire contract as
//! array inputs (ε, ∂ε/∂t, the momentum source and drag coefficient on the MAC faces) and
//! the face velocities and pressure gradient as outputs, so that an FMI master can step it
//! against the DEM FMU (`exchange = "faces"`) or against a particle code of its own
//! (`docs/fmu.md`).
//!
//! - [`variables`]: the value-reference table;
//! - [`model`]: the fluid side of one coupling step behind the C API, and the FMU state;
//! - [`fmi3`]: the model as `fmu_kit::FmuModel`, and the exported C functions;
//! - [`description`]: writes `modelDescription.xml`.

pub mod description;
pub mod fmi3;
pub mod model;
pub mod variables;

use std::path::Path;

/// The grid size the FMU was packaged for: the `[fluid]` cells of `resources/scene.toml`
/// (1, 1, 1 when the file cannot be read; the error then comes at initialization, naming
/// the file).
pub fn packaged_dims(resources: &Path) -> [u64; 3] {
    std::fs::read_to_string(resources.join("scene.toml"))
        .ok()
        .and_then(|t| fluid_node::scene::CoupledFluidScene::parse(&t, "").ok())
        .map_or([1, 1, 1], |s| s.fluid.cells.map(|n| n as u64))
}
