#![warn(missing_docs)]
//! The Plunge DEM node as an FMI 3.0 co-simulation FMU: any FMI master can load it, step
//! it, feed it a fluid velocity field and read back the void fraction, the momentum source
//! and the cloud metrics (`docs/fmu.md`).
//!
//! - [`variables`]: the value-reference table (the XML and the getters both come from it);
//! - [`model`]: the simulation behind the C API (the DEM world, one communication step,
//!   FMU state and its serialization);
//! - [`fmi3`]: the model behind the C API (`fmu_kit` exports the functions, with the state
//!   machine and no panic across the boundary);
//! - [`description`]: writes `modelDescription.xml`;
//! - [`zip`]: the stored-zip writer the packager (`package-fmu`) uses (`fmu_kit::zip`).

pub mod description;
pub mod fmi3;
pub mod model;
pub mod variables;
pub use fmu_kit::zip;

use std::path::Path;

/// The grid size the FMU was packaged for: the `[fluid]` cells of `resources/scene.toml`
/// (1, 1, 1 for a dry scene or when the file cannot be read; the error then comes at
/// initialization, naming the file).
pub fn packaged_dims(resources: &Path) -> [u64; 3] {
    dem_node::scene::LoadedScene::load(resources.join("scene.toml"))
        .ok()
        .and_then(|s| s.expected_fluid_grid())
        .map_or([1, 1, 1], |g| g.n.map(|n| n as u64))
}
