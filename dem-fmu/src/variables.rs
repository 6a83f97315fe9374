//! The DEM FMU's value-reference table: one row per FMI variable. The getters and setters
//! dispatch on it and `modelDescription.xml` is generated from it, so the two cannot drift
//! apart.
pub use fmu_kit::grid::{
    structural, CELLS, CELLS3, DRAG_COEFFICIENT, FACES, FACE_MOMENTUM_SOURCE, FACE_VELOCITY, NX,
    NX_FACES, NY, NY_FACES, NZ, NZ_FACES, PRESSURE_GRADIENT, VOID_FRACTION, VOID_FRACTION_RATE,
};
pub use fmu_kit::variables::{Dim, Kind, Role, Var};

/// Value reference of `time`.
pub const TIME: u32 = 0;
/// Value reference of `scene`.
pub const SCENE: u32 = 1;
/// Value reference of `fluid_density`.
pub const FLUID_DENSITY: u32 = 2;
/// Value reference of `fluid_viscosity`.
pub const FLUID_VISCOSITY: u32 = 3;
/// Value reference of `exchange`.
pub const EXCHANGE: u32 = 4;
/// Value reference of `fluid_velocity`.
pub const FLUID_VELOCITY: u32 = 20;
/// Value reference of `momentum_source`.
pub const MOMENTUM_SOURCE: u32 = 31;
/// Value reference of `particle_count`.
pub const PARTICLE_COUNT: u32 = 40;
/// Value reference of `front_depth`.
pub const FRONT_DEPTH: u32 = 41;
/// Value reference of `centroid_depth`.
pub const CENTROID_DEPTH: u32 = 42;
/// Value reference of `settling_speed`.
pub const SETTLING_SPEED: u32 = 43;
/// Value reference of `spread_x`.
pub const SPREAD_X: u32 = 44;
/// Value reference of `spread_y`.
pub const SPREAD_Y: u32 = 45;
/// Value reference of `roundness`.
pub const ROUNDNESS: u32 = 46;
/// Value reference of `anisotropy`.
pub const ANISOTROPY: u32 = 47;
/// Value reference of `kinetic_energy`.
pub const KINETIC_ENERGY: u32 = 48;
/// Value reference of `mean_velocity_z`.
pub const MEAN_VELOCITY_Z: u32 = 49;
/// Value reference of `coupling_interval`.
pub const COUPLING_INTERVAL: u32 = 50;

/// The DEM FMU's own variables (the grid and the exchanged fields come from `fmu_kit::grid`).
#[rustfmt::skip]
const OWN: &[Var] = &[
    Var { vr: TIME, name: "time", kind: Kind::Float64, role: Role::Independent, dims: &[], description: "simulation time", unit: Some("s") },
    Var { vr: SCENE, name: "scene", kind: Kind::String, role: Role::Parameter, dims: &[], description: "scene file (TOML, docs/scene.md); empty: the packaged resources/scene.toml; relative paths are taken from the resources folder", unit: None },
    Var { vr: FLUID_DENSITY, name: "fluid_density", kind: Kind::Float64, role: Role::Parameter, dims: &[], description: "fluid density for the particle forces", unit: Some("kg/m3") },
    Var { vr: FLUID_VISCOSITY, name: "fluid_viscosity", kind: Kind::Float64, role: Role::Parameter, dims: &[], description: "fluid dynamic viscosity for the drag", unit: Some("Pa.s") },
    Var { vr: EXCHANGE, name: "exchange", kind: Kind::String, role: Role::Parameter, dims: &[], description: "\"cells\": fluid_velocity in, momentum_source out, at the cell centres; \"faces\": the protocol's MAC-face fields (face_velocity_*, pressure_gradient_* in; void_fraction_rate, face_momentum_source_*, drag_coefficient_* out), as the fluid FMU takes them", unit: None },
    Var { vr: FLUID_VELOCITY, name: "fluid_velocity", kind: Kind::Float64, role: Role::Input, dims: CELLS3, description: "fluid (interstitial) velocity at the cell centres [nz][ny][nx][x,y,z]", unit: Some("m/s") },
    Var { vr: MOMENTUM_SOURCE, name: "momentum_source", kind: Kind::Float64, role: Role::Output, dims: CELLS3, description: "force on the fluid per unit volume, mean of the last step [nz][ny][nx][x,y,z]", unit: Some("N/m3") },
    Var { vr: PARTICLE_COUNT, name: "particle_count", kind: Kind::UInt64, role: Role::DiscreteOutput, dims: &[], description: "number of particles", unit: None },
    Var { vr: FRONT_DEPTH, name: "front_depth", kind: Kind::Float64, role: Role::Output, dims: &[], description: "depth of the cloud front below the reference height (docs/metrics.md)", unit: Some("m") },
    Var { vr: CENTROID_DEPTH, name: "centroid_depth", kind: Kind::Float64, role: Role::Output, dims: &[], description: "depth of the cloud centroid", unit: Some("m") },
    Var { vr: SETTLING_SPEED, name: "settling_speed", kind: Kind::Float64, role: Role::Output, dims: &[], description: "mean downward particle velocity", unit: Some("m/s") },
    Var { vr: SPREAD_X, name: "spread_x", kind: Kind::Float64, role: Role::Output, dims: &[], description: "horizontal extent along x (1st-99th percentile)", unit: Some("m") },
    Var { vr: SPREAD_Y, name: "spread_y", kind: Kind::Float64, role: Role::Output, dims: &[], description: "horizontal extent along y (1st-99th percentile)", unit: Some("m") },
    Var { vr: ROUNDNESS, name: "roundness_diagonal", kind: Kind::Float64, role: Role::Output, dims: &[], description: "plan-view diagonal/side extent ratio", unit: None },
    Var { vr: ANISOTROPY, name: "anisotropy", kind: Kind::Float64, role: Role::Output, dims: &[], description: "plan-view second-moment anisotropy", unit: None },
    Var { vr: KINETIC_ENERGY, name: "kinetic_energy", kind: Kind::Float64, role: Role::Output, dims: &[], description: "kinetic energy of the particles (translation and rotation)", unit: Some("J") },
    Var { vr: MEAN_VELOCITY_Z, name: "mean_velocity_z", kind: Kind::Float64, role: Role::Output, dims: &[], description: "mean vertical particle velocity", unit: Some("m/s") },
    Var { vr: COUPLING_INTERVAL, name: "coupling_interval", kind: Kind::Float64, role: Role::Output, dims: &[], description: "the scene's coupling interval: substeps × DEM step (the communication step that reproduces plunge run)", unit: Some("s") },
];

/// Every variable: its own, the grid's, the particle fields it gives the fluid and the
/// fluid fields it takes (`exchange = "faces"`).
pub static VARIABLES: std::sync::LazyLock<Vec<Var>> = std::sync::LazyLock::new(|| {
    let mut v = OWN.to_vec();
    v.extend(fmu_kit::grid::STRUCTURAL);
    v.extend(fmu_kit::grid::to_fluid(Role::Output));
    v.extend(fmu_kit::grid::to_particles(Role::Input));
    v
});

/// The variable with value reference `vr`.
pub fn var(vr: u32) -> Option<&'static Var> {
    fmu_kit::variables::find(&VARIABLES, vr)
}

/// Number of values of `v` for grid `dims` = [nx, ny, nz].
pub fn size(v: &Var, dims: [u64; 3]) -> usize {
    fmu_kit::grid::size(v, dims)
}
