//! The fluid grid as both Plunge FMUs declare it: the structural parameters of the cell
//! counts and of the face counts (n + 1 per axis), and the array shapes of cell and MAC-face
//! fields, so the two FMUs' arrays connect one to one.
use crate::variables::{Dim, Kind, Role, Var};

/// Value reference of `nx`.
pub const NX: u32 = 10;
/// Value reference of `ny`.
pub const NY: u32 = 11;
/// Value reference of `nz`.
pub const NZ: u32 = 12;
/// Value reference of `nx_faces` (nx + 1).
pub const NX_FACES: u32 = 13;
/// Value reference of `ny_faces` (ny + 1).
pub const NY_FACES: u32 = 14;
/// Value reference of `nz_faces` (nz + 1).
pub const NZ_FACES: u32 = 15;

/// A cell field: [nz][ny][nx].
pub const CELLS: &[Dim] = &[Dim::Of(NZ), Dim::Of(NY), Dim::Of(NX)];
/// A cell-centred vector field: [nz][ny][nx][3].
pub const CELLS3: &[Dim] = &[Dim::Of(NZ), Dim::Of(NY), Dim::Of(NX), Dim::Fixed(3)];
/// The MAC faces normal to x, y, z: [nz][ny][nx+1], [nz][ny+1][nx], [nz+1][ny][nx].
pub const FACES: [&[Dim]; 3] = [
    &[Dim::Of(NZ), Dim::Of(NY), Dim::Of(NX_FACES)],
    &[Dim::Of(NZ), Dim::Of(NY_FACES), Dim::Of(NX)],
    &[Dim::Of(NZ_FACES), Dim::Of(NY), Dim::Of(NX)],
];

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

const fn var(
    vr: u32,
    name: &'static str,
    kind: Kind,
    role: Role,
    dims: &'static [Dim],
    description: &'static str,
    unit: Option<&'static str>,
) -> Var {
    Var {
        vr,
        name,
        kind,
        role,
        dims,
        description,
        unit,
    }
}

/// The grid's structural parameters, as both FMUs declare them.
#[rustfmt::skip]
pub const STRUCTURAL: [Var; 6] = [
    var(NX, "nx", Kind::UInt64, Role::Structural, &[], "fluid cells along x", None),
    var(NY, "ny", Kind::UInt64, Role::Structural, &[], "fluid cells along y", None),
    var(NZ, "nz", Kind::UInt64, Role::Structural, &[], "fluid cells along z", None),
    var(NX_FACES, "nx_faces", Kind::UInt64, Role::Structural, &[], "faces along x: nx + 1", None),
    var(NY_FACES, "ny_faces", Kind::UInt64, Role::Structural, &[], "faces along y: ny + 1", None),
    var(NZ_FACES, "nz_faces", Kind::UInt64, Role::Structural, &[], "faces along z: nz + 1", None),
];

/// The particle side's fields for the fluid (the wire contract's `ParticleFields`), named,
/// numbered and shaped once for both FMUs: `role` is the DEM FMU's `Output` and the fluid
/// FMU's `Input`, so each output connects to the input of the same name.
#[rustfmt::skip]
pub const fn to_fluid(role: Role) -> [Var; 8] {
    [
        var(VOID_FRACTION, "void_fraction", Kind::Float64, role, CELLS, "void fraction per cell [nz][ny][nx]", None),
        var(VOID_FRACTION_RATE, "void_fraction_rate", Kind::Float64, role, CELLS, "rate of change of the void fraction over the last step [nz][ny][nx]", Some("1/s")),
        var(FACE_MOMENTUM_SOURCE[0], "face_momentum_source_x", Kind::Float64, role, FACES[0], "force on the fluid per unit volume on the x faces (with drag_coefficient: its explicit part)", Some("N/m3")),
        var(FACE_MOMENTUM_SOURCE[1], "face_momentum_source_y", Kind::Float64, role, FACES[1], "force on the fluid per unit volume on the y faces", Some("N/m3")),
        var(FACE_MOMENTUM_SOURCE[2], "face_momentum_source_z", Kind::Float64, role, FACES[2], "force on the fluid per unit volume on the z faces", Some("N/m3")),
        var(DRAG_COEFFICIENT[0], "drag_coefficient_x", Kind::Float64, role, FACES[0], "semi-implicit exchange: drag coefficient per unit volume K on the x faces (the fluid applies source − K u, u implicit; 0: explicit)", Some("kg/(m3.s)")),
        var(DRAG_COEFFICIENT[1], "drag_coefficient_y", Kind::Float64, role, FACES[1], "drag coefficient per unit volume on the y faces", Some("kg/(m3.s)")),
        var(DRAG_COEFFICIENT[2], "drag_coefficient_z", Kind::Float64, role, FACES[2], "drag coefficient per unit volume on the z faces", Some("kg/(m3.s)")),
    ]
}

/// The fluid side's fields for the particles (`FluidFields`): the fluid FMU's `Output`, the
/// DEM FMU's `Input` (with `exchange = "faces"`).
#[rustfmt::skip]
pub const fn to_particles(role: Role) -> [Var; 6] {
    [
        var(FACE_VELOCITY[0], "face_velocity_x", Kind::Float64, role, FACES[0], "interstitial velocity normal to the x faces", Some("m/s")),
        var(FACE_VELOCITY[1], "face_velocity_y", Kind::Float64, role, FACES[1], "interstitial velocity normal to the y faces", Some("m/s")),
        var(FACE_VELOCITY[2], "face_velocity_z", Kind::Float64, role, FACES[2], "interstitial velocity normal to the z faces", Some("m/s")),
        var(PRESSURE_GRADIENT[0], "pressure_gradient_x", Kind::Float64, role, FACES[0], "gradient of the pressure departure from hydrostatic on the x faces", Some("Pa/m")),
        var(PRESSURE_GRADIENT[1], "pressure_gradient_y", Kind::Float64, role, FACES[1], "gradient of the pressure departure from hydrostatic on the y faces", Some("Pa/m")),
        var(PRESSURE_GRADIENT[2], "pressure_gradient_z", Kind::Float64, role, FACES[2], "gradient of the pressure departure from hydrostatic on the z faces", Some("Pa/m")),
    ]
}

/// The structural parameters' values for grid `dims` = [nx, ny, nz] (None: `vr` is not one).
pub fn structural(vr: u32, dims: [u64; 3]) -> Option<u64> {
    match vr {
        NX => Some(dims[0]),
        NY => Some(dims[1]),
        NZ => Some(dims[2]),
        NX_FACES => Some(dims[0] + 1),
        NY_FACES => Some(dims[1] + 1),
        NZ_FACES => Some(dims[2] + 1),
        _ => None,
    }
}

/// Set structural parameter `vr` to `x` in `dims`: a cell count ≥ 1, or a face count that
/// must be the cell count + 1 (it follows the cell count).
pub fn set_structural(dims: &mut [u64; 3], vr: u32, x: u64) -> Result<(), String> {
    match vr {
        NX | NY | NZ => {
            if x == 0 {
                return Err("nx, ny, nz must be ≥ 1".into());
            }
            dims[(vr - NX) as usize] = x;
            Ok(())
        }
        NX_FACES | NY_FACES | NZ_FACES => {
            let a = (vr - NX_FACES) as usize;
            if x == dims[a] + 1 {
                Ok(())
            } else {
                Err(format!(
                    "{}_faces = {x}: it is {} + 1 = {} (set nx, ny, nz instead)",
                    ["nx", "ny", "nz"][a],
                    ["nx", "ny", "nz"][a],
                    dims[a] + 1
                ))
            }
        }
        _ => Err(format!(
            "value reference {vr} is not a structural parameter"
        )),
    }
}

/// Number of values of `v` for grid `dims` = [nx, ny, nz].
pub fn size(v: &crate::variables::Var, dims: [u64; 3]) -> usize {
    crate::variables::size(v, |vr| structural(vr, dims))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_counts_follow_the_cell_counts() {
        let mut d = [3, 4, 5];
        set_structural(&mut d, NY, 7).expect("a cell count");
        assert_eq!(structural(NY_FACES, d), Some(8));
        assert!(set_structural(&mut d, NY_FACES, 8).is_ok());
        assert!(set_structural(&mut d, NY_FACES, 9).is_err());
        assert!(set_structural(&mut d, NX, 0).is_err());
        assert_eq!(structural(99, d), None);
    }
}
