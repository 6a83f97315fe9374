//! Scene files (TOML): format, validation with errors that name the file, key and line, and
//! construction of a [`DemWorld`]. The format is documented in `docs/scene.md`.
//!
//! Split along its seams: [`schema`] (the serde types), [`validate`](LoadedScene::validate),
//! `build` (the world) and [`error`] (the error and key locator).

mod build;
pub mod error;
pub mod schema;
mod validate;

pub use error::{locate_key, SceneError};
pub use schema::*;

use crate::release::Release;
use crate::timestep::StepChoice;
use crate::Vec3;
use std::path::{Path, PathBuf};

/// A loaded scene with the path and source it came from (for error lines).
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// The parsed scene (effects list applied, kernel width resolved).
    pub scene: Scene,
    /// The file it came from.
    pub path: PathBuf,
    /// Its text, for error lines.
    pub source: String,
}

/// What [`LoadedScene::build`] derived, for the start-of-run report.
#[derive(Debug, Clone)]
pub struct SceneInfo {
    /// The DEM step and where it came from.
    pub step: StepChoice,
    /// Particles per set.
    pub set_counts: Vec<usize>,
    /// Name of each set.
    pub set_names: Vec<String>,
    /// Per set: beads across one parcel and the bead diameter (m), for coarse-grained sets.
    pub parcels: Vec<Option<(f64, f64)>>,
    /// Neighbour skin (m).
    pub skin: f64,
    /// Height depths are measured from (m).
    pub reference_z: f64,
    /// Interval of the time-series outputs (s).
    pub output_interval: f64,
    /// DEM steps in the run.
    pub steps: u64,
    /// Length scales of the cloud metrics' normalised columns (the paper's figure 5).
    pub scales: crate::metrics::CloudScales,
    /// The poured fills (`packing = "poured"`), one per such set.
    pub fills: Vec<Fill>,
    /// Sets whose box opens as a gate, with a line saying how (`container.rs`).
    pub gates: Vec<(usize, String)>,
    /// The poured fills themselves (positions and radii), to hand on
    /// (`pour::SavedFills`, `dem-node couple --fill`).
    pub poured: Vec<crate::pour::SavedFill>,
}

impl SceneInfo {
    /// One line per particle set (and per poured fill), for logs and `check`.
    pub fn set_lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (k, (name, n)) in self.set_names.iter().zip(&self.set_counts).enumerate() {
            match self.parcels.get(k).copied().flatten() {
                Some((grain, bead)) => out.push(format!(
                    "particle set {name}: {n} parcels of {grain} beads across, each standing for {:.0} beads of {:.3} mm ({:.3e} beads in all)",
                    grain.powi(3),
                    bead * 1e3,
                    *n as f64 * grain.powi(3)
                )),
                None => out.push(format!("particle set {name}: {n} particles")),
            }
            for f in self.fills.iter().filter(|f| f.set == k) {
                out.push(f.describe(name));
            }
            for (_, line) in self.gates.iter().filter(|(s, _)| *s == k) {
                out.push(format!("container of {name}: {line}"));
            }
        }
        out
    }
}

/// How a poured set filled its container (`pour.rs`).
#[derive(Debug, Clone, PartialEq)]
pub struct Fill {
    /// Index of the particle set.
    pub set: usize,
    /// Solid fraction reached below the bulk-volume line.
    pub packing: f64,
    /// Beads poured before the strike-off.
    pub poured: usize,
    /// Beads removed above the fill line.
    pub struck_off: usize,
    /// Pour time (s) and the largest bead speed at its end (m/s).
    pub time: f64,
    /// Largest bead speed when the settling stopped (m/s).
    pub final_speed: f64,
    /// Served by the fill cache (`fill_cache`) instead of poured.
    pub cached: bool,
}

impl Fill {
    /// One line for logs and `plunge check`.
    pub fn describe(&self, name: &str) -> String {
        format!(
            "poured fill of {name}: packing {:.3} after {:.3} s of pouring ({} poured, {} struck off at the bulk-volume line, largest speed at the end {:.1e} m/s){}",
            self.packing,
            self.time,
            self.poured,
            self.struck_off,
            self.final_speed,
            if self.cached {
                "; from the fill cache (the same bits; PLUNGE_CACHE_DIR=off pours again)"
            } else {
                ""
            }
        )
    }
}

impl LoadedScene {
    /// Read and validate a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let source = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: file.clone(),
            key: "(file)".into(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::from_str(&source, path)
    }

    /// Parse and validate scene text; `path` names it in errors.
    pub fn from_str(source: &str, path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let mut scene: Scene = toml::from_str(source).map_err(|e| {
            let line = e
                .span()
                .map(|s| source[..s.start.min(source.len())].matches('\n').count() + 1);
            SceneError {
                file: file.clone(),
                key: line
                    .and_then(|l| error::key_at_line(source, l))
                    .unwrap_or_else(|| "(syntax)".into()),
                line,
                message: e.message().trim().to_string(),
            }
        })?;
        if let Err((key, message)) = crate::effects::apply(&mut scene) {
            return Err(SceneError {
                line: source
                    .lines()
                    .position(|l| l.trim_start().starts_with("effects"))
                    .map(|n| n + 1),
                file,
                key,
                message,
            });
        }
        let mut loaded = LoadedScene {
            scene,
            path: path.to_path_buf(),
            source: source.to_string(),
        };
        loaded.validate()?;
        loaded.resolve_kernel();
        loaded.resolve_coarse_grain();
        Ok(loaded)
    }

    fn err(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.path.display().to_string(),
            key: key.to_string(),
            line: locate_key(&self.source, key),
            message: message.into(),
        }
    }

    fn material_index(&self, key: &str, name: &str) -> Result<u16, SceneError> {
        self.scene
            .materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as u16)
            .ok_or_else(|| {
                let names: Vec<&str> = self
                    .scene
                    .materials
                    .iter()
                    .map(|m| m.name.as_str())
                    .collect();
                self.err(
                    key,
                    format!("unknown material \"{name}\"; defined: {}", names.join(", ")),
                )
            })
    }

    /// The grid the scene's `[fluid]` table describes (cells, size, origin), if it says.
    pub fn expected_fluid_grid(&self) -> Option<crate::coupling::FluidGrid> {
        let f = self.scene.fluid.as_ref()?;
        let nums = |k: &str| -> Option<Vec<f64>> {
            f.get(k)?
                .as_array()?
                .iter()
                .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .collect()
        };
        let cells = nums("cells")?;
        let size = nums("size")?;
        let origin = nums("origin").unwrap_or_else(|| vec![0.0; 3]);
        if cells.len() != 3 || size.len() != 3 || origin.len() != 3 || cells.contains(&0.0) {
            return None;
        }
        let n = [0, 1, 2].map(|a| cells[a] as usize);
        Some(crate::coupling::FluidGrid {
            origin: Vec3::new(origin[0], origin[1], origin[2]),
            h: Vec3::new(size[0] / cells[0], size[1] / cells[1], size[2] / cells[2]),
            n,
        })
    }

    /// Check every value against its allowed range.
    /// `kernel.sigma_diameters` becomes `kernel.sigma` in metres, in diameters of the
    /// largest nominal particle diameter (validated first).
    fn resolve_kernel(&mut self) {
        let d = self.largest_nominal_diameter();
        if let Some(k) = self.scene.coupling.as_mut().and_then(|c| c.kernel.as_mut()) {
            k.sigma = k.sigma_for(d);
            k.sigma_diameters = None;
        }
    }

    /// Hand each set's `coarse_grain` to the coupling (its drag needs the bead's size).
    fn resolve_coarse_grain(&mut self) {
        let factors: Vec<f64> = self
            .scene
            .particles
            .iter()
            .map(|s| s.coarse_grain)
            .collect();
        if let Some(c) = self.scene.coupling.as_mut() {
            c.coarse_grain = if factors.iter().all(|&l| l == 1.0) {
                Vec::new()
            } else {
                factors
            };
        }
    }

    /// The largest diameter any particle can have, spread included (m).
    pub fn largest_diameter(&self) -> f64 {
        self.scene
            .particles
            .iter()
            .map(|s| s.simulated_diameter() * (1.0 + s.diameter_spread))
            .fold(0.0f64, f64::max)
    }

    /// The largest `diameter` of the particle sets (m).
    pub fn largest_nominal_diameter(&self) -> f64 {
        self.scene
            .particles
            .iter()
            .map(|s| s.simulated_diameter())
            .fold(0.0f64, f64::max)
    }

    /// The bead diameter `D` (of the first set) and the container width `B₀` (x size of
    /// the first box release; else the first set's initial x extent is not known here and
    /// `B₀ = D`).
    pub fn cloud_scales(&self) -> crate::metrics::CloudScales {
        let first = self.scene.particles.first();
        let diameter = first.map_or(1.0, |p| p.diameter);
        let container_width = self
            .scene
            .particles
            .iter()
            .find_map(|p| match p.release {
                Release::Box { size, .. } => Some(size[0]),
                _ => None,
            })
            .unwrap_or(diameter);
        crate::metrics::CloudScales {
            diameter,
            container_width,
        }
    }

    /// Rough particle count (exact for lists and lattices, from the bulk volume for boxes),
    /// to size the thread pool before the world is built.
    pub fn particle_estimate(&self) -> usize {
        self.particle_estimate_f64().min(usize::MAX as f64) as usize
    }

    /// The estimate in f64 (a lattice of 1e6³ sites does not overflow).
    pub fn particle_estimate_f64(&self) -> f64 {
        self.scene
            .particles
            .iter()
            .map(|set| match &set.release {
                Release::List { positions, .. } => positions.len() as f64,
                Release::Lattice { counts, count, .. } => {
                    let all = counts.iter().map(|&n| n as f64).product::<f64>();
                    count.map_or(all, |c| (c as f64).min(all))
                }
                Release::Box { bulk_volume, .. } => {
                    let v = std::f64::consts::PI / 6.0 * set.simulated_diameter().powi(3);
                    0.74 * bulk_volume / v
                }
            })
            .sum()
    }

    /// One-paragraph description of the effective contact model.
    pub fn describe_model(&self) -> String {
        self.scene.contact.describe()
    }
}
