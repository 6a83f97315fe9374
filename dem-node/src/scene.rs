//! Scene files (TOML): format, validation with errors that name the file, key and line, and
//! construction of a [`DemWorld`]. The format is documented in `docs/scene.md`.

use crate::contact::{ContactModels, DampingModel, TangentialModel, TwistingModel};
use crate::material::Material;
use crate::particles::{NewParticle, Particles};
use crate::pour;
use crate::release::{self, Packing, Release};
use crate::timestep::{hertz_contact_time, StepChoice};
use crate::walls::Face;
use crate::world::{DemWorld, WorldConfig};
use crate::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A bad scene: which file, which key, on which line (when it can be found), and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: String,
    pub key: String,
    pub line: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: `{}`: {}", self.file, l, self.key, self.message),
            None => write!(f, "{}: `{}`: {}", self.file, self.key, self.message),
        }
    }
}

impl std::error::Error for SceneError {}

/// The whole scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free-form title.
    #[serde(default)]
    pub title: Option<String>,
    /// The effects in the loop (see [`crate::effects`]); absent = the tables decide.
    #[serde(default)]
    pub effects: Option<Vec<String>>,
    pub run: RunSpec,
    pub domain: DomainSpec,
    #[serde(default)]
    pub timestep: TimestepSpec,
    pub materials: Vec<Material>,
    #[serde(default)]
    pub contact: ContactModels,
    #[serde(default)]
    pub neighbor: NeighborSpec,
    pub particles: Vec<ParticleSet>,
    #[serde(default)]
    pub output: OutputSpec,
    /// How the particles meet the fluid; absent = a dry scene.
    #[serde(default)]
    pub coupling: Option<crate::coupling::spec::CouplingSpec>,
    /// The fluid node's table (validated by the fluid node; the DEM node only reads the
    /// grid it expects from it, to refuse a peer with another grid).
    #[serde(default)]
    pub fluid: Option<toml::Table>,
}

/// `[run]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Simulated time (s).
    pub duration: f64,
    /// Seed of every random choice (packing, jitter, polydispersity).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Worker threads (0 = all cores).
    #[serde(default)]
    pub threads: usize,
    /// Largest overlap allowed at t = 0, as a fraction of the smaller radius.
    #[serde(default = "default_overlap")]
    pub max_initial_overlap: f64,
    /// Largest memory the particles may take (GiB, by [`BYTES_PER_PARTICLE`]); a larger
    /// release is refused before anything is placed (issue 14).
    #[serde(default = "default_max_memory")]
    pub max_memory_gib: f64,
}

/// Memory per particle (bytes), an upper estimate: the store (~40 f64), the neighbour list
/// and contact history (~12 pairs of ~64 B), the cell list.
pub const BYTES_PER_PARTICLE: f64 = 1024.0;

fn default_max_memory() -> f64 {
    8.0
}

fn default_seed() -> u64 {
    1
}
fn default_overlap() -> f64 {
    0.05
}

/// `[domain]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Faces of the box that are walls: any of "x-", "x+", "y-", "y+", "z-", "z+".
    #[serde(default)]
    pub walls: Vec<Face>,
    /// Material of the walls (default: the first material).
    #[serde(default)]
    pub wall_material: Option<String>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

/// `[timestep]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimestepSpec {
    /// Fraction of the Hertz contact time (paper: 1/10).
    #[serde(default = "default_fraction")]
    pub fraction: f64,
    /// Largest expected impact speed (m/s); default: free fall from the highest particle
    /// to the bottom of the domain plus the largest initial speed.
    #[serde(default)]
    pub impact_speed: Option<f64>,
    /// Fixed step (s), overriding the rule.
    #[serde(default)]
    pub dt: Option<f64>,
}

impl Default for TimestepSpec {
    fn default() -> Self {
        TimestepSpec {
            fraction: default_fraction(),
            impact_speed: None,
            dt: None,
        }
    }
}

fn default_fraction() -> f64 {
    0.1
}

/// `[neighbor]`
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NeighborSpec {
    /// Skin distance (m); default a third of the largest diameter.
    #[serde(default)]
    pub skin: Option<f64>,
}

/// `[[particles]]`: one particle set.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSet {
    #[serde(default)]
    pub name: Option<String>,
    pub material: String,
    /// Diameter (m).
    pub diameter: f64,
    /// Relative half-width of a uniform diameter distribution (0 = monodisperse).
    #[serde(default)]
    pub diameter_spread: f64,
    pub release: Release,
    /// Initial velocity of the whole set (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Initial angular velocity of the whole set (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

/// `[output]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval between outputs (s); default duration/100.
    #[serde(default)]
    pub interval: Option<f64>,
    /// ParaView particle series (VTU + PVD).
    #[serde(default = "yes")]
    pub vtu: bool,
    /// Per-step trajectory CSV (only for ≤ 100 particles).
    #[serde(default)]
    pub trajectory: bool,
    /// Height that depths are measured from (default: the initial top of the particles).
    #[serde(default)]
    pub reference_z: Option<f64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            interval: None,
            vtu: true,
            trajectory: false,
            reference_z: None,
        }
    }
}

fn yes() -> bool {
    true
}

/// A loaded scene with the path and source it came from (for error lines).
#[derive(Debug, Clone)]
pub struct LoadedScene {
    pub scene: Scene,
    pub path: PathBuf,
    pub source: String,
}

/// What [`LoadedScene::build`] derived, for the start-of-run report.
#[derive(Debug, Clone)]
pub struct SceneInfo {
    pub step: StepChoice,
    pub set_counts: Vec<usize>,
    pub set_names: Vec<String>,
    pub skin: f64,
    pub reference_z: f64,
    pub output_interval: f64,
    pub steps: u64,
    /// Length scales of the cloud metrics' normalised columns (the paper's figure 5).
    pub scales: crate::metrics::CloudScales,
    /// The poured fills (`packing = "poured"`), one per such set.
    pub fills: Vec<Fill>,
}

impl SceneInfo {
    /// One line per particle set (and per poured fill), for logs and `check`.
    pub fn set_lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (k, (name, n)) in self.set_names.iter().zip(&self.set_counts).enumerate() {
            out.push(format!("particle set {name}: {n} particles"));
            for f in self.fills.iter().filter(|f| f.set == k) {
                out.push(f.describe(name));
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
    pub poured: usize,
    pub struck_off: usize,
    /// Pour time (s) and the largest bead speed at its end (m/s).
    pub time: f64,
    pub final_speed: f64,
}

impl Fill {
    /// One line for logs and `plunge check`.
    pub fn describe(&self, name: &str) -> String {
        format!(
            "poured fill of {name}: packing {:.3} after {:.3} s of pouring ({} poured, {} struck off at the bulk-volume line, largest speed at the end {:.1e} m/s)",
            self.packing, self.time, self.poured, self.struck_off, self.final_speed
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
                key: "(syntax)".into(),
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

    /// The world's configuration from the scene, with these walls, step and skin (the
    /// main world, and the poured fill's, which replaces domain and walls).
    fn world_config(&self, walls: Vec<(Face, u16)>, dt: f64, skin: f64) -> WorldConfig {
        let s = &self.scene;
        WorldConfig {
            materials: s.materials.clone(),
            models: s.contact,
            domain_lo: Vec3::from(s.domain.lo),
            domain_hi: Vec3::from(s.domain.hi),
            walls,
            gravity: Vec3::from(s.domain.gravity),
            dt,
            skin,
            max_initial_overlap: s.run.max_initial_overlap,
        }
    }

    /// Neighbour skin: `neighbor.skin`, else two thirds of the largest radius of `p`.
    fn skin(&self, p: &Particles) -> f64 {
        self.scene
            .neighbor
            .skin
            .unwrap_or(2.0 * p.max_radius() / 3.0)
    }

    /// The largest diameter any particle can have, spread included (m).
    pub fn largest_diameter(&self) -> f64 {
        self.scene
            .particles
            .iter()
            .map(|s| s.diameter * (1.0 + s.diameter_spread))
            .fold(0.0f64, f64::max)
    }

    /// The largest `diameter` of the particle sets (m).
    pub fn largest_nominal_diameter(&self) -> f64 {
        self.scene
            .particles
            .iter()
            .map(|s| s.diameter)
            .fold(0.0f64, f64::max)
    }

    /// Validate the `[coupling].kernel` table: exactly one width, positive, and wide enough
    /// for the largest particle (`kernel::MIN_SIGMA_DIAMETERS`).
    fn validate_kernel(&self, k: &crate::coupling::kernel::KernelSpec) -> Result<(), SceneError> {
        use crate::coupling::kernel::MIN_SIGMA_DIAMETERS;
        let key = match (k.sigma, k.sigma_diameters) {
            (Some(_), None) => "coupling.kernel.sigma",
            (None, Some(_)) => "coupling.kernel.sigma_diameters",
            _ => {
                return Err(self.err(
                    "coupling.kernel",
                    "give exactly one of `sigma` (m) or `sigma_diameters` (diameters of the largest particle set)",
                ))
            }
        };
        let d = self.largest_diameter();
        let sigma = k
            .sigma_for(self.largest_nominal_diameter())
            .unwrap_or(f64::NAN);
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(self.err(
                key,
                format!("gives σ = {sigma} m; must be a finite number > 0"),
            ));
        }
        if sigma < MIN_SIGMA_DIAMETERS * d {
            return Err(self.err(
                key,
                format!(
                    "gives σ = {sigma:.4e} m, under {MIN_SIGMA_DIAMETERS} × the largest particle diameter ({d:.4e} m): a lone particle would fill more than half the kernel's core; use σ ≥ {:.4e} m",
                    MIN_SIGMA_DIAMETERS * d
                ),
            ));
        }
        Ok(())
    }

    pub fn validate(&self) -> Result<(), SceneError> {
        let s = &self.scene;
        let positive = |key: &str, v: f64| -> Result<(), SceneError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(self.err(key, format!("is {v}; must be a finite number > 0")))
            }
        };
        positive("run.duration", s.run.duration)?;
        match (&s.coupling, &s.fluid) {
            (Some(_), None) => {
                return Err(self.err(
                    "coupling",
                    "a scene with [coupling] needs a [fluid] table for the fluid node",
                ))
            }
            (None, Some(_)) => {
                return Err(self.err(
                    "fluid",
                    "a scene with [fluid] needs [coupling] (substeps, drag, …) for the particles",
                ))
            }
            _ => {}
        }
        if let Some(c) = &s.coupling {
            if c.substeps == 0 {
                return Err(self.err(
                    "coupling.substeps",
                    "must be ≥ 1 (DEM steps per fluid step)",
                ));
            }
            if !(c.added_mass >= 0.0 && c.added_mass.is_finite()) {
                return Err(self.err(
                    "coupling.added_mass",
                    format!("is {}; must be ≥ 0 (0 turns the effect off)", c.added_mass),
                ));
            }
            if !(c.min_void_fraction > 0.0 && c.min_void_fraction < 1.0) {
                return Err(self.err("coupling.min_void_fraction", "must be in (0, 1)"));
            }
            if let Some(k) = &c.kernel {
                self.validate_kernel(k)?;
            }
            if let crate::coupling::void_fraction::VoidFractionMethod::Divided { divisions } =
                c.void_fraction
            {
                if !(2..=20).contains(&divisions) {
                    return Err(self.err(
                        "coupling.void_fraction.divisions",
                        format!("is {divisions}; must be in 2..=20"),
                    ));
                }
            }
        }
        // Before anything is placed: the particles' memory by estimate.
        if !(s.run.max_memory_gib.is_finite() && s.run.max_memory_gib > 0.0) {
            return Err(self.err(
                "run.max_memory_gib",
                format!("is {}; must be a number > 0 (GiB)", s.run.max_memory_gib),
            ));
        }
        let n = self.particle_estimate_f64();
        let gib = n * BYTES_PER_PARTICLE / 2f64.powi(30);
        if !n.is_finite() || gib > s.run.max_memory_gib {
            return Err(self.err(
                "particles",
                format!(
                    "about {n:.3e} particles, about {gib:.3e} GiB at {BYTES_PER_PARTICLE} bytes each, over `run.max_memory_gib` = {} GiB; release fewer or larger particles, or raise that limit",
                    s.run.max_memory_gib
                ),
            ));
        }
        if !(0.0..1.0).contains(&s.run.max_initial_overlap) {
            return Err(self.err("run.max_initial_overlap", "must be in [0, 1)"));
        }
        for a in 0..3 {
            if s.domain.hi[a].partial_cmp(&s.domain.lo[a]) != Some(std::cmp::Ordering::Greater) {
                return Err(self.err(
                    "domain.hi",
                    format!("must be above `domain.lo` on every axis (axis {a})"),
                ));
            }
        }
        if s.materials.is_empty() {
            return Err(self.err("materials", "at least one [[materials]] entry is needed"));
        }
        for (k, m) in s.materials.iter().enumerate() {
            let key = |f: &str| format!("materials[{k}].{f}");
            if !m.rigid {
                positive(&key("youngs_modulus"), m.youngs_modulus)?;
            }
            positive(&key("density"), m.density)?;
            if !(-1.0 < m.poisson_ratio && m.poisson_ratio < 0.5) {
                return Err(self.err(
                    &key("poisson_ratio"),
                    format!("is {}; must be in (-1, 0.5)", m.poisson_ratio),
                ));
            }
            if !(m.friction >= 0.0 && m.friction.is_finite()) {
                return Err(self.err(&key("friction"), "must be ≥ 0"));
            }
            if !(m.restitution > 0.0 && m.restitution <= 1.0) {
                return Err(self.err(
                    &key("restitution"),
                    format!("is {}; must be in (0, 1]", m.restitution),
                ));
            }
            if let Some(et) = m.tangential_restitution {
                if !(et > 0.0 && et <= 1.0) {
                    return Err(self.err(&key("tangential_restitution"), "must be in (0, 1]"));
                }
            }
            if m.rolling_friction.is_nan() || m.rolling_friction < 0.0 {
                return Err(self.err(&key("rolling_friction"), "must be ≥ 0"));
            }
            if s.materials[..k].iter().any(|o| o.name == m.name) {
                return Err(self.err(
                    &key("name"),
                    format!("material \"{}\" is defined twice", m.name),
                ));
            }
        }
        if let Some(w) = &s.domain.wall_material {
            self.material_index("domain.wall_material", w)?;
        }
        positive("timestep.fraction", s.timestep.fraction)?;
        if let Some(v) = s.timestep.impact_speed {
            positive("timestep.impact_speed", v)?;
        }
        if let Some(dt) = s.timestep.dt {
            positive("timestep.dt", dt)?;
        }
        if let Some(skin) = s.neighbor.skin {
            positive("neighbor.skin", skin)?;
        }
        if let TwistingModel::Linear {
            stiffness,
            damping,
            friction,
        } = s.contact.twisting
        {
            if !(stiffness >= 0.0 && damping >= 0.0 && friction >= 0.0) {
                return Err(self.err(
                    "contact.twisting",
                    "stiffness, damping and friction must be ≥ 0",
                ));
            }
        }
        if s.particles.is_empty() {
            return Err(self.err("particles", "at least one [[particles]] set is needed"));
        }
        for (k, set) in s.particles.iter().enumerate() {
            let key = |f: &str| format!("particles[{k}].{f}");
            self.material_index(&key("material"), &set.material)?;
            positive(&key("diameter"), set.diameter)?;
            if !(0.0..1.0).contains(&set.diameter_spread) {
                return Err(self.err(&key("diameter_spread"), "must be in [0, 1)"));
            }
            match &set.release {
                Release::Box {
                    size,
                    bulk_volume,
                    packing,
                    packing_fraction,
                    gap,
                    ..
                } => {
                    positive(&key("release.size"), size[0].min(size[1]))?;
                    positive(&key("release.bulk_volume"), *bulk_volume)?;
                    if !(0.0..1.0).contains(gap) {
                        return Err(self.err(&key("release.gap"), "must be in [0, 1)"));
                    }
                    if let Some(phi) = packing_fraction {
                        if *packing != Packing::Random {
                            return Err(self.err(
                                &key("release.packing_fraction"),
                                "applies only to packing = \"random\"",
                            ));
                        }
                        if !(*phi > 0.0 && *phi < 0.45) {
                            return Err(self.err(
                                &key("release.packing_fraction"),
                                format!(
                                    "is {phi}; must be in (0, 0.45) for random sequential addition"
                                ),
                            ));
                        }
                    }
                }
                Release::Lattice {
                    spacing,
                    counts,
                    jitter,
                    ..
                } => {
                    positive(&key("release.spacing"), *spacing)?;
                    if counts.contains(&0) {
                        return Err(self.err(&key("release.counts"), "every count must be ≥ 1"));
                    }
                    if jitter.is_nan() || *jitter < 0.0 {
                        return Err(self.err(&key("release.jitter"), "must be ≥ 0"));
                    }
                }
                Release::List { positions, .. } => {
                    if positions.is_empty() {
                        return Err(self.err(&key("release.positions"), "is empty"));
                    }
                }
            }
        }
        if let Some(i) = s.output.interval {
            positive("output.interval", i)?;
        }
        Ok(())
    }

    /// Build the world (particles placed, step chosen, walls set).
    pub fn build(&self) -> Result<(DemWorld, SceneInfo), SceneError> {
        let s = &self.scene;
        let mut sets: Vec<Vec<NewParticle>> = Vec::new();
        let mut set_names = Vec::new();
        let mut poured_sets = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(s.run.seed);
        for (k, set) in s.particles.iter().enumerate() {
            let mat = self.material_index(&format!("particles[{k}].material"), &set.material)?;
            let density = s.scene_material(mat).density;
            let r0 = set.diameter / 2.0;
            let spread = set.diameter_spread;
            let r_max = r0 * (1.0 + spread);
            let draw = |rng: &mut ChaCha8Rng| {
                if spread > 0.0 {
                    r0 * (1.0 + rng.gen_range(-spread..spread))
                } else {
                    r0
                }
            };
            let placed = release::place(&set.release, r_max, draw, &mut rng)
                .map_err(|m| self.err(&format!("particles[{k}].release"), m))?;
            let v0 = Vec3::from(set.velocity);
            let w0 = Vec3::from(set.angular_velocity);
            let mut members = Vec::with_capacity(placed.x.len());
            for (n, x) in placed.x.iter().enumerate() {
                members.push(NewParticle {
                    x: *x,
                    v: placed.v.get(n).copied().unwrap_or(v0),
                    omega: placed.omega.get(n).copied().unwrap_or(w0),
                    radius: placed.radius[n],
                    density,
                    material: mat,
                    set: k as u16,
                });
            }
            if let Some(c) = set.release.poured_container() {
                poured_sets.push((k, c));
            }
            sets.push(members);
            set_names.push(set.name.clone().unwrap_or_else(|| format!("set{k}")));
        }
        let wall_mat = match &s.domain.wall_material {
            Some(name) => self.material_index("domain.wall_material", name)?,
            None => 0,
        };
        let mut fills = Vec::new();
        if !poured_sets.is_empty() {
            // The pour runs with the step of the column (a higher fall than after it).
            let column = Particles::from_new(sets.iter().flatten().copied());
            let step = self.choose_step(&column)?;
            let template = self.world_config(Vec::new(), step.dt, self.skin(&column));
            for (k, container) in poured_sets {
                let set = &mut sets[k];
                let Some(first) = set.first().copied() else {
                    continue;
                };
                let x: Vec<Vec3> = set.iter().map(|p| p.x).collect();
                let r: Vec<f64> = set.iter().map(|p| p.radius).collect();
                let poured = pour::settle(
                    &template,
                    container,
                    wall_mat,
                    first.material,
                    first.density,
                    &x,
                    &r,
                )
                .map_err(|m| self.err(&format!("particles[{k}].release"), m))?;
                *set = poured
                    .x
                    .iter()
                    .zip(&poured.radius)
                    .map(|(x, r)| NewParticle {
                        x: *x,
                        radius: *r,
                        ..first
                    })
                    .collect();
                fills.push((k, poured));
            }
        }
        let set_counts: Vec<usize> = sets.iter().map(Vec::len).collect();
        let particles = Particles::from_new(sets.into_iter().flatten());
        if s.output.trajectory && particles.len() > 100 {
            return Err(self.err(
                "output.trajectory",
                format!(
                    "is only for scenes of ≤ 100 particles (this one has {})",
                    particles.len()
                ),
            ));
        }

        let step = self.choose_step(&particles)?;
        let mut walls: Vec<(Face, u16)> = Vec::new();
        for f in &s.domain.walls {
            if walls.iter().any(|(g, _)| g == f) {
                return Err(self.err(
                    "domain.walls",
                    format!("face \"{}\" is listed twice", f.name()),
                ));
            }
            walls.push((*f, wall_mat));
        }
        let skin = self.skin(&particles);
        let top = particles
            .x
            .iter()
            .map(|x| x.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let config = self.world_config(walls, step.dt, skin);
        let world =
            DemWorld::new(config, particles).map_err(|e| self.err("particles", e.to_string()))?;
        let output_interval = s.output.interval.unwrap_or(s.run.duration / 100.0);
        // Frames fall on whole steps; when the duration is a whole number of intervals the
        // run ends on a frame (the simulated time may differ from `duration` by < 1 step
        // per frame).
        let every = ((output_interval / step.dt).round() as u64).max(1);
        let frames = s.run.duration / output_interval;
        let steps = if (frames - frames.round()).abs() < 1e-9 {
            (frames.round() as u64).max(1) * every
        } else {
            (s.run.duration / step.dt).ceil() as u64
        };
        Ok((
            world,
            SceneInfo {
                step,
                set_counts,
                set_names,
                skin,
                reference_z: s.output.reference_z.unwrap_or(top),
                output_interval,
                steps,
                scales: self.cloud_scales(),
                fills: fills
                    .into_iter()
                    .map(|(k, p)| Fill {
                        set: k,
                        packing: p.packing,
                        poured: p.poured,
                        struck_off: p.struck_off,
                        time: p.time,
                        final_speed: p.final_speed,
                    })
                    .collect(),
            },
        ))
    }

    /// The DEM step: `fraction × t_c` (eq. 27) for the smallest radius of each set, at the
    /// scene's impact speed, or the fixed `dt`.
    fn choose_step(&self, p: &Particles) -> Result<StepChoice, SceneError> {
        let s = &self.scene;
        let g = Vec3::from(s.domain.gravity);
        let speed = match s.timestep.impact_speed {
            Some(v) => v,
            None => {
                let v0 = p.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
                let gn = g.norm();
                let fall = if gn > 0.0 {
                    let down = g / gn;
                    let lo = Vec3::from(s.domain.lo);
                    let hi = Vec3::from(s.domain.hi);
                    // Lowest point of the box along gravity, highest particle against it.
                    let floor = [lo.x, hi.x]
                        .iter()
                        .flat_map(|&x| [lo.y, hi.y].map(|y| (x, y)))
                        .flat_map(|(x, y)| [lo.z, hi.z].map(|z| Vec3::new(x, y, z)))
                        .map(|c| c.dot(&down))
                        .fold(f64::NEG_INFINITY, f64::max);
                    let h = p.x.iter().map(|x| floor - x.dot(&down)).fold(0.0, f64::max);
                    (2.0 * gn * h).sqrt()
                } else {
                    0.0
                };
                let v = (v0 * v0 + fall * fall).sqrt();
                if v <= 0.0 {
                    return Err(self.err(
                        "timestep.impact_speed",
                        "cannot be derived (no gravity and no initial speed): give it",
                    ));
                }
                v
            }
        };
        let mut tc = f64::INFINITY;
        for (k, set) in s.particles.iter().enumerate() {
            let Some(m) = s.materials.iter().find(|m| m.name == set.material) else {
                return Err(self.err(&format!("particles[{k}].material"), "unknown material"));
            };
            let r = set.diameter / 2.0 * (1.0 - set.diameter_spread);
            tc = tc.min(hertz_contact_time(
                r,
                m.density,
                m.youngs_modulus,
                m.poisson_ratio,
                speed,
            ));
        }
        let (dt, fixed) = match s.timestep.dt {
            Some(dt) => (dt, true),
            None => (s.timestep.fraction * tc, false),
        };
        Ok(StepChoice {
            contact_time: tc,
            impact_speed: speed,
            fraction: s.timestep.fraction,
            dt,
            fixed,
        })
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
                    let v = std::f64::consts::PI / 6.0 * set.diameter.powi(3);
                    0.74 * bulk_volume / v
                }
            })
            .sum()
    }

    /// One-paragraph description of the effective contact model.
    pub fn describe_model(&self) -> String {
        let c = &self.scene.contact;
        let damping = match c.damping {
            DampingModel::None => "none".to_string(),
            DampingModel::Tsuji { tension } => format!("tsuji (eq. 25, tension = {tension:?})"),
        };
        let tangential = match c.tangential {
            TangentialModel::None => "none",
            TangentialModel::Mindlin {
                coulomb: crate::contact::CoulombBasis::Total,
            } => "mindlin + coulomb on the total normal force (eqs. 14-19, 26)",
            TangentialModel::Mindlin {
                coulomb: crate::contact::CoulombBasis::Elastic,
            } => "mindlin + coulomb on the elastic normal force (eqs. 14-19 as printed, 26)",
        };
        let twisting = match c.twisting {
            TwistingModel::None => "none".to_string(),
            TwistingModel::Marshall => "marshall (eqs. 20-24, Marshall 2009 constants)".to_string(),
            TwistingModel::Linear {
                stiffness,
                damping,
                friction,
            } => {
                format!("linear (K_r = {stiffness}, eta_r = {damping}, limit {friction} e_n r*)")
            }
        };
        format!(
            "normal: {:?} (eqs. 6-7, 11); damping: {damping}; tangential: {tangential}; twisting: {twisting}; rolling: {:?}",
            c.normal, c.rolling
        )
    }
}

impl Scene {
    fn scene_material(&self, idx: u16) -> &Material {
        &self.materials[idx as usize]
    }
}

/// Best-effort line of a dotted key such as `particles[1].release.bulk_volume`:
/// the n-th `[[particles]]` (or `[particles]`) table, then the first line in it that assigns
/// the last key (or, for a table key, its header).
pub fn locate_key(source: &str, key: &str) -> Option<usize> {
    let mut parts: Vec<(&str, Option<usize>)> = Vec::new();
    for seg in key.split('.') {
        match seg.find('[') {
            Some(b) => {
                let idx = seg[b + 1..].trim_end_matches(']').parse().ok();
                parts.push((&seg[..b], idx));
            }
            None => parts.push((seg, None)),
        }
    }
    let (table, index) = *parts.first()?;
    let leaf = parts.last()?.0;
    let lines: Vec<&str> = source.lines().collect();
    let mut start = None;
    let mut seen = 0usize;
    for (n, l) in lines.iter().enumerate() {
        let t = l.trim();
        if t == format!("[[{table}]]") || t == format!("[{table}]") {
            if index.is_none_or(|i| i == seen) {
                start = Some(n);
                break;
            }
            seen += 1;
        }
    }
    let start = start?;
    if parts.len() == 1 {
        return Some(start + 1);
    }
    for (n, l) in lines.iter().enumerate().skip(start + 1) {
        let t = l.trim_start();
        if t.starts_with('[') && !t.starts_with("[ ") {
            break;
        }
        let is_assign = |s: &str| {
            s.find(leaf).is_some_and(|p| {
                let before_ok = p == 0
                    || !s.as_bytes()[p - 1].is_ascii_alphanumeric() && s.as_bytes()[p - 1] != b'_';
                let rest = s[p + leaf.len()..].trim_start();
                before_ok && rest.starts_with('=')
            })
        };
        if is_assign(t) {
            return Some(n + 1);
        }
    }
    Some(start + 1)
}
