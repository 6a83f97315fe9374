//! The value-reference table: one row per FMI variable. The getters and setters dispatch on
//! it and `modelDescription.xml` is generated from it, so the two cannot drift apart.

/// FMI 3 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A 64-bit float.
    Float64,
    /// A 64-bit unsigned integer.
    UInt64,
    /// A string.
    String,
}

/// Causality (with the variability and initial it implies here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `time`.
    Independent,
    /// A fixed parameter (settable before initialization ends).
    Parameter,
    /// A structural parameter fixing an array size (fixed: FMPy cannot enter
    /// Configuration Mode, so sizes stay at the packaged scene's grid).
    Structural,
    /// A continuous input (start 0).
    Input,
    /// A calculated output.
    Output,
    /// A discrete calculated output.
    DiscreteOutput,
}

/// One variable.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// Value reference.
    pub vr: u32,
    /// Name in modelDescription.xml.
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
    /// Its causality.
    pub role: Role,
    /// Array shape as value references of structural parameters (or 0 for a literal 3).
    pub dims: &'static [Dim],
    /// Description in modelDescription.xml.
    pub description: &'static str,
    /// Unit, if it has one.
    pub unit: Option<&'static str>,
}

/// One array dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// The value of a structural parameter.
    Of(u32),
    /// A literal size.
    Fixed(u64),
}

/// Value reference of `time`.
pub const TIME: u32 = 0;
/// Value reference of `scene`.
pub const SCENE: u32 = 1;
/// Value reference of `fluid_density`.
pub const FLUID_DENSITY: u32 = 2;
/// Value reference of `fluid_viscosity`.
pub const FLUID_VISCOSITY: u32 = 3;
/// Value reference of `nx`.
pub const NX: u32 = 10;
/// Value reference of `ny`.
pub const NY: u32 = 11;
/// Value reference of `nz`.
pub const NZ: u32 = 12;
/// Value reference of `fluid_velocity`.
pub const FLUID_VELOCITY: u32 = 20;
/// Value reference of `void_fraction`.
pub const VOID_FRACTION: u32 = 30;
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

const CELLS: &[Dim] = &[Dim::Of(NZ), Dim::Of(NY), Dim::Of(NX)];
const CELLS3: &[Dim] = &[Dim::Of(NZ), Dim::Of(NY), Dim::Of(NX), Dim::Fixed(3)];

/// Every variable, in value-reference order.
pub const VARIABLES: &[Var] = &[
    Var { vr: TIME, name: "time", kind: Kind::Float64, role: Role::Independent, dims: &[], description: "simulation time", unit: Some("s") },
    Var { vr: SCENE, name: "scene", kind: Kind::String, role: Role::Parameter, dims: &[], description: "scene file (TOML, docs/scene.md); empty: the packaged resources/scene.toml; relative paths are taken from the resources folder", unit: None },
    Var { vr: FLUID_DENSITY, name: "fluid_density", kind: Kind::Float64, role: Role::Parameter, dims: &[], description: "fluid density for the particle forces", unit: Some("kg/m3") },
    Var { vr: FLUID_VISCOSITY, name: "fluid_viscosity", kind: Kind::Float64, role: Role::Parameter, dims: &[], description: "fluid dynamic viscosity for the drag", unit: Some("Pa.s") },
    Var { vr: NX, name: "nx", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "fluid cells along x", unit: None },
    Var { vr: NY, name: "ny", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "fluid cells along y", unit: None },
    Var { vr: NZ, name: "nz", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "fluid cells along z", unit: None },
    Var { vr: FLUID_VELOCITY, name: "fluid_velocity", kind: Kind::Float64, role: Role::Input, dims: CELLS3, description: "fluid (interstitial) velocity at the cell centres [nz][ny][nx][x,y,z]", unit: Some("m/s") },
    Var { vr: VOID_FRACTION, name: "void_fraction", kind: Kind::Float64, role: Role::Output, dims: CELLS, description: "void fraction per cell [nz][ny][nx]", unit: None },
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
];

/// The variable with value reference `vr`.
pub fn var(vr: u32) -> Option<&'static Var> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// Number of values of `v` for grid `dims` = [nx, ny, nz].
pub fn size(v: &Var, dims: [u64; 3]) -> usize {
    v.dims
        .iter()
        .map(|d| match d {
            Dim::Of(NX) => dims[0],
            Dim::Of(NY) => dims[1],
            Dim::Of(NZ) => dims[2],
            Dim::Of(_) => 1,
            Dim::Fixed(n) => *n,
        })
        .product::<u64>() as usize
}
