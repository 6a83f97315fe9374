//! The fluid grid as both Plunge FMUs declare it: the structural parameters of the cell
//! counts and of the face counts (n + 1 per axis), and the array shapes of cell and MAC-face
//! fields, so the two FMUs' arrays connect one to one.
use crate::variables::Dim;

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
