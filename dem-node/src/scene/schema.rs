//! The scene file's schema: the TOML tables as serde types, with their defaults.
//! The keys are documented in `docs/scene.md`.

use crate::contact::ContactModels;
use crate::material::Material;
use crate::release::Release;
use crate::walls::Face;
use serde::{Deserialize, Serialize};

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
    /// `[run]`: duration, seed and limits.
    pub run: RunSpec,
    /// `[domain]`: the box and gravity.
    pub domain: DomainSpec,
    #[serde(default)]
    /// `[timestep]`: the DEM step rule (eq. 27).
    pub timestep: TimestepSpec,
    /// `[[materials]]`.
    pub materials: Vec<Material>,
    #[serde(default)]
    /// `[contact]`: a model per slot.
    pub contact: ContactModels,
    #[serde(default)]
    /// `[neighbor]`: the neighbour search.
    pub neighbor: NeighborSpec,
    /// `[[particles]]`: the particle sets.
    pub particles: Vec<ParticleSet>,
    #[serde(default)]
    /// `[output]`: what is written.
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
    /// Lower corner (m).
    pub lo: [f64; 3],
    /// Upper corner (m).
    pub hi: [f64; 3],
    #[serde(default = "default_gravity")]
    /// Gravity (m/s²).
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
    /// Name for reports (default `set<k>`).
    pub name: Option<String>,
    /// Name of a material in `[[materials]]`.
    pub material: String,
    /// Diameter (m).
    pub diameter: f64,
    /// Relative half-width of a uniform diameter distribution (0 = monodisperse).
    #[serde(default)]
    pub diameter_spread: f64,
    /// Coarse graining: each simulated sphere is a parcel of `coarse_grain` beads across
    /// (diameter `coarse_grain × diameter`, the beads' density, standing for
    /// `coarse_grain³` beads), whose drag is that many times the drag of one bead of
    /// `diameter` at the parcel's slip (Sakai & Koshizuka 2009; Radl et al. 2011). 1 = the
    /// beads themselves.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub coarse_grain: f64,
    /// Where and how the particles start.
    pub release: Release,
    /// Initial velocity of the whole set (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Initial angular velocity of the whole set (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

impl ParticleSet {
    /// Diameter of the simulated spheres: the beads', or their parcels' when coarse
    /// grained (m).
    pub fn simulated_diameter(&self) -> f64 {
        self.diameter * self.coarse_grain
    }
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

fn one() -> f64 {
    1.0
}

fn is_one(v: &f64) -> bool {
    *v == 1.0
}

fn yes() -> bool {
    true
}

impl Scene {
    pub(crate) fn scene_material(&self, idx: u16) -> &Material {
        &self.materials[idx as usize]
    }
}
