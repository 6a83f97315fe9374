#![warn(missing_docs)]
//! What Plunge's FMI 3.0 co-simulation FMUs share (the DEM node's `dem-fmu` and the fluid
//! node's `fluid-fmu`): an FMU is a [`FmuModel`] (its value-reference table and the
//! simulation behind it) and the [`export_fmi3!`] macro, which exports the 75 functions of
//! FMI 3.0 with one state machine, the panic guard and the argument checks for any model.
//!
//! - [`variables`]: the shape of a value-reference table;
//! - [`grid`]: the grid's structural parameters and the cell and face array shapes;
//! - [`fmi3`]: the C API, generic over the model, and the state machine;
//! - [`description`]: writes `modelDescription.xml` from a table;
//! - [`zip`]: the stored-zip writer the packagers use.

pub mod description;
pub mod fmi3;
pub mod grid;
pub mod variables;
pub mod zip;

use std::path::{Path, PathBuf};
use variables::Var;

/// What went wrong, for the FMI log and the status.
pub type ModelError = String;

/// The scene a `scene` parameter names: empty, the packaged `resources/scene.toml`; a
/// relative path, from the resources folder; an absolute one as it is.
pub fn scene_path(resources: &Path, scene: &str) -> PathBuf {
    if scene.is_empty() {
        return resources.join("scene.toml");
    }
    let p = Path::new(scene);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        resources.join(p)
    }
}

/// The simulation behind an FMU, free of the C API. The C layer checks every call against
/// the state machine and the table (kinds, array sizes, causality) before it reaches these.
pub trait FmuModel: Clone + Sized + 'static {
    /// The instantiation token; an instance made with another one is refused.
    const TOKEN: &'static str;
    /// The value-reference table.
    fn variables() -> &'static [Var];
    /// A model with the packaged defaults; `resources` is the FMU's resources folder.
    fn new(resources: PathBuf) -> Self;
    /// The resources folder.
    fn resources(&self) -> &Path;
    /// The same parameters' defaults with the structural parameters kept (`fmi3Reset`).
    fn reset(&self) -> Self;
    /// The value of a structural parameter (None: `vr` is not one).
    fn structural(&self, vr: u32) -> Option<u64>;
    /// Set a structural parameter (before initialization).
    fn set_structural(&mut self, vr: u32, value: u64) -> Result<(), ModelError>;
    /// Whether the simulation has been built.
    fn is_built(&self) -> bool;
    /// Build (or rebuild) the simulation from the scene and the parameters.
    fn build(&mut self) -> Result<(), ModelError>;
    /// One communication step from `t` to `t + h`.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError>;
    /// The simulation's time, once built.
    fn time(&self) -> Option<f64>;
    /// Read a Float64 variable (scalar or array) into `dst`, sized from the table.
    fn get_f64(&self, vr: u32, dst: &mut [f64]) -> Result<(), ModelError>;
    /// Set a Float64 input or parameter; returns true when a parameter changed (the
    /// simulation is rebuilt before it is used).
    fn set_f64(&mut self, vr: u32, src: &[f64]) -> Result<bool, ModelError>;
    /// Read a UInt64 variable that is not a structural parameter.
    fn get_u64(&self, vr: u32) -> Result<u64, ModelError>;
    /// Read a String parameter.
    fn get_string(&self, vr: u32) -> Result<String, ModelError>;
    /// Set a String parameter (the simulation is rebuilt before it is used).
    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), ModelError>;
    /// The state as self-contained bytes.
    fn serialize(&self) -> Result<Vec<u8>, ModelError>;
    /// Rebuild a model from [`FmuModel::serialize`]'s bytes.
    fn deserialize(bytes: &[u8], resources: PathBuf) -> Result<Self, ModelError>;
}
