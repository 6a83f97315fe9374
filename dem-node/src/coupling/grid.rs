//! The fluid grid as announced in the handshake (`GridDescription`): uniform cells of size
//! `h` from `origin`, `n` per axis; cell (i, j, k) has linear index `i + n₀(j + n₁k)`.
use crate::Vec3;

/// A uniform cell-centred grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FluidGrid {
    /// Lower corner (m).
    pub origin: Vec3,
    /// Cell size per axis (m).
    pub h: Vec3,
    /// Cells per axis.
    pub n: [usize; 3],
}

impl FluidGrid {
    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Cell volume.
    pub fn cell_volume(&self) -> f64 {
        self.h.x * self.h.y * self.h.z
    }

    /// Index of the cell holding `x`; points outside are assigned to the nearest boundary
    /// cell (a particle touching the domain wall still loads the fluid next to it).
    #[inline]
    pub fn cell_of(&self, x: Vec3) -> usize {
        let c = [0, 1, 2].map(|a| {
            let t = ((x[a] - self.origin[a]) / self.h[a]).floor();
            (t.max(0.0) as usize).min(self.n[a] - 1)
        });
        c[0] + self.n[0] * (c[1] + self.n[1] * c[2])
    }
}
