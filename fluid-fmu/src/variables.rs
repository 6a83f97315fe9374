//! The fluid FMU's value-reference table: one row per FMI variable. The getters and setters
//! dispatch on it and `modelDescription.xml` is generated from it. The array shapes and
//! names of the face fields are the DEM FMU's (`exchange = "faces"`), so a master connects
//! each output to the input of the same name.
pub use fmu_kit::grid::{
    structural, CELLS, CELLS3, FACES, NX, NX_FACES, NY, NY_FACES, NZ, NZ_FACES,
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
/// Value reference of `void_fraction`.
pub const VOID_FRACTION: u32 = 30;
/// Value reference of `void_fraction_rate`.
pub const VOID_FRACTION_RATE: u32 = 32;
/// Value references of `face_momentum_source_x`, `_y`, `_z`.
pub const FACE_MOMENTUM_SOURCE: [u32; 3] = [33, 34, 35];
/// Value references of `drag_coefficient_x`, `_y`, `_z`.
pub const DRAG_COEFFICIENT: [u32; 3] = [36, 37, 38];
/// Value references of `face_velocity_x`, `_y`, `_z`.
pub const FACE_VELOCITY: [u32; 3] = [21, 22, 23];
/// Value references of `pressure_gradient_x`, `_y`, `_z`.
pub const PRESSURE_GRADIENT: [u32; 3] = [24, 25, 26];
/// Value reference of `fluid_substeps`.
pub const FLUID_SUBSTEPS: u32 = 60;
/// Value reference of `kinetic_energy`.
pub const KINETIC_ENERGY: u32 = 61;
/// Value reference of `max_speed`.
pub const MAX_SPEED: u32 = 62;
/// Value reference of `max_continuity_error`.
pub const MAX_CONTINUITY_ERROR: u32 = 63;

/// Every variable.
#[rustfmt::skip]
pub const VARIABLES: &[Var] = &[
    Var { vr: TIME, name: "time", kind: Kind::Float64, role: Role::Independent, dims: &[], description: "simulation time", unit: Some("s") },
    Var { vr: SCENE, name: "scene", kind: Kind::String, role: Role::Parameter, dims: &[], description: "scene file whose [fluid] table is the fluid (TOML, docs/scene.md); empty: the packaged resources/scene.toml; relative paths are taken from the resources folder", unit: None },
    Var { vr: FLUID_DENSITY, name: "fluid_density", kind: Kind::Float64, role: Role::Output, dims: &[], description: "the scene's fluid density (set the particle side's to it)", unit: Some("kg/m3") },
    Var { vr: FLUID_VISCOSITY, name: "fluid_viscosity", kind: Kind::Float64, role: Role::Output, dims: &[], description: "the scene's dynamic viscosity (kinematic × density)", unit: Some("Pa.s") },
    Var { vr: NX, name: "nx", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "fluid cells along x", unit: None },
    Var { vr: NY, name: "ny", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "fluid cells along y", unit: None },
    Var { vr: NZ, name: "nz", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "fluid cells along z", unit: None },
    Var { vr: NX_FACES, name: "nx_faces", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "faces along x: nx + 1", unit: None },
    Var { vr: NY_FACES, name: "ny_faces", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "faces along y: ny + 1", unit: None },
    Var { vr: NZ_FACES, name: "nz_faces", kind: Kind::UInt64, role: Role::Structural, dims: &[], description: "faces along z: nz + 1", unit: None },
    Var { vr: FACE_VELOCITY[0], name: "face_velocity_x", kind: Kind::Float64, role: Role::Output, dims: FACES[0], description: "interstitial velocity normal to the x faces", unit: Some("m/s") },
    Var { vr: FACE_VELOCITY[1], name: "face_velocity_y", kind: Kind::Float64, role: Role::Output, dims: FACES[1], description: "interstitial velocity normal to the y faces", unit: Some("m/s") },
    Var { vr: FACE_VELOCITY[2], name: "face_velocity_z", kind: Kind::Float64, role: Role::Output, dims: FACES[2], description: "interstitial velocity normal to the z faces", unit: Some("m/s") },
    Var { vr: PRESSURE_GRADIENT[0], name: "pressure_gradient_x", kind: Kind::Float64, role: Role::Output, dims: FACES[0], description: "gradient of the pressure departure from hydrostatic on the x faces", unit: Some("Pa/m") },
    Var { vr: PRESSURE_GRADIENT[1], name: "pressure_gradient_y", kind: Kind::Float64, role: Role::Output, dims: FACES[1], description: "gradient of the pressure departure from hydrostatic on the y faces", unit: Some("Pa/m") },
    Var { vr: PRESSURE_GRADIENT[2], name: "pressure_gradient_z", kind: Kind::Float64, role: Role::Output, dims: FACES[2], description: "gradient of the pressure departure from hydrostatic on the z faces", unit: Some("Pa/m") },
    Var { vr: VOID_FRACTION, name: "void_fraction", kind: Kind::Float64, role: Role::Input, dims: CELLS, description: "void fraction per cell [nz][ny][nx] (start 0 is replaced by 1: clear water until set)", unit: None },
    Var { vr: VOID_FRACTION_RATE, name: "void_fraction_rate", kind: Kind::Float64, role: Role::Input, dims: CELLS, description: "rate of change of the void fraction [nz][ny][nx]", unit: Some("1/s") },
    Var { vr: FACE_MOMENTUM_SOURCE[0], name: "face_momentum_source_x", kind: Kind::Float64, role: Role::Input, dims: FACES[0], description: "force on the fluid per unit volume on the x faces (with drag_coefficient: its explicit part)", unit: Some("N/m3") },
    Var { vr: FACE_MOMENTUM_SOURCE[1], name: "face_momentum_source_y", kind: Kind::Float64, role: Role::Input, dims: FACES[1], description: "force on the fluid per unit volume on the y faces", unit: Some("N/m3") },
    Var { vr: FACE_MOMENTUM_SOURCE[2], name: "face_momentum_source_z", kind: Kind::Float64, role: Role::Input, dims: FACES[2], description: "force on the fluid per unit volume on the z faces", unit: Some("N/m3") },
    Var { vr: DRAG_COEFFICIENT[0], name: "drag_coefficient_x", kind: Kind::Float64, role: Role::Input, dims: FACES[0], description: "semi-implicit exchange: drag coefficient per unit volume K on the x faces (the fluid applies source − K u, u implicit; 0: explicit)", unit: Some("kg/(m3.s)") },
    Var { vr: DRAG_COEFFICIENT[1], name: "drag_coefficient_y", kind: Kind::Float64, role: Role::Input, dims: FACES[1], description: "drag coefficient per unit volume on the y faces", unit: Some("kg/(m3.s)") },
    Var { vr: DRAG_COEFFICIENT[2], name: "drag_coefficient_z", kind: Kind::Float64, role: Role::Input, dims: FACES[2], description: "drag coefficient per unit volume on the z faces", unit: Some("kg/(m3.s)") },
    Var { vr: FLUID_SUBSTEPS, name: "fluid_substeps", kind: Kind::UInt64, role: Role::DiscreteOutput, dims: &[], description: "fluid steps the last communication step took (CFL and diffusion limits)", unit: None },
    Var { vr: KINETIC_ENERGY, name: "kinetic_energy", kind: Kind::Float64, role: Role::Output, dims: &[], description: "kinetic energy of the water", unit: Some("J") },
    Var { vr: MAX_SPEED, name: "max_speed", kind: Kind::Float64, role: Role::Output, dims: &[], description: "largest face velocity magnitude", unit: Some("m/s") },
    Var { vr: MAX_CONTINUITY_ERROR, name: "max_continuity_error", kind: Kind::Float64, role: Role::Output, dims: &[], description: "largest residual of the volume-averaged continuity equation", unit: Some("1/s") },
];

/// The variable with value reference `vr`.
pub fn var(vr: u32) -> Option<&'static Var> {
    fmu_kit::variables::find(VARIABLES, vr)
}

/// Number of values of `v` for grid `dims` = [nx, ny, nz].
pub fn size(v: &Var, dims: [u64; 3]) -> usize {
    fmu_kit::grid::size(v, dims)
}
