//! The fluid FMU's value-reference table: one row per FMI variable. The getters and setters
//! dispatch on it and `modelDescription.xml` is generated from it. The array shapes and
//! names of the face fields are the DEM FMU's (`exchange = "faces"`), so a master connects
//! each output to the input of the same name.
pub use fmu_kit::grid::{
    structural, DRAG_COEFFICIENT, FACE_MOMENTUM_SOURCE, FACE_VELOCITY, NX, NX_FACES, NY, NY_FACES,
    NZ, NZ_FACES, PRESSURE_GRADIENT, VOID_FRACTION, VOID_FRACTION_RATE,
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
/// Value reference of `fluid_substeps`.
pub const FLUID_SUBSTEPS: u32 = 60;
/// Value reference of `kinetic_energy`.
pub const KINETIC_ENERGY: u32 = 61;
/// Value reference of `max_speed`.
pub const MAX_SPEED: u32 = 62;
/// Value reference of `max_continuity_error`.
pub const MAX_CONTINUITY_ERROR: u32 = 63;

/// The fluid FMU's own variables (the grid and the exchanged fields come from `fmu_kit::grid`).
#[rustfmt::skip]
const OWN: &[Var] = &[
    Var { vr: TIME, name: "time", kind: Kind::Float64, role: Role::Independent, dims: &[], description: "simulation time", unit: Some("s") },
    Var { vr: SCENE, name: "scene", kind: Kind::String, role: Role::Parameter, dims: &[], description: "scene file whose [fluid] table is the fluid (TOML, docs/scene.md); empty: the packaged resources/scene.toml; relative paths are taken from the resources folder", unit: None },
    Var { vr: FLUID_DENSITY, name: "fluid_density", kind: Kind::Float64, role: Role::Output, dims: &[], description: "the scene's fluid density (set the particle side's to it)", unit: Some("kg/m3") },
    Var { vr: FLUID_VISCOSITY, name: "fluid_viscosity", kind: Kind::Float64, role: Role::Output, dims: &[], description: "the scene's dynamic viscosity (kinematic × density)", unit: Some("Pa.s") },
    Var { vr: FLUID_SUBSTEPS, name: "fluid_substeps", kind: Kind::UInt64, role: Role::DiscreteOutput, dims: &[], description: "fluid steps the last communication step took (CFL and diffusion limits)", unit: None },
    Var { vr: KINETIC_ENERGY, name: "kinetic_energy", kind: Kind::Float64, role: Role::Output, dims: &[], description: "kinetic energy of the water", unit: Some("J") },
    Var { vr: MAX_SPEED, name: "max_speed", kind: Kind::Float64, role: Role::Output, dims: &[], description: "largest face velocity magnitude", unit: Some("m/s") },
    Var { vr: MAX_CONTINUITY_ERROR, name: "max_continuity_error", kind: Kind::Float64, role: Role::Output, dims: &[], description: "largest residual of the volume-averaged continuity equation", unit: Some("1/s") },
];

/// Every variable: its own, the grid's, the particle fields it takes and the fluid fields
/// it gives.
pub static VARIABLES: std::sync::LazyLock<Vec<Var>> = std::sync::LazyLock::new(|| {
    let mut v = OWN.to_vec();
    v.extend(fmu_kit::grid::STRUCTURAL);
    v.extend(fmu_kit::grid::to_fluid(Role::Input));
    v.extend(fmu_kit::grid::to_particles(Role::Output));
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
