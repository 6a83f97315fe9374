//! Uniform staggered (MAC) grid: pressure and ε at cell centres, each velocity component on
//! the faces normal to its axis (Harlow & Welch 1965).
use serde::{Deserialize, Serialize};

/// Cell counts and spacings of the box `[origin, origin + n·h]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Cells per axis.
    pub n: [usize; 3],
    /// Cell size per axis (m).
    pub h: [f64; 3],
    /// Lower corner (m).
    pub origin: [f64; 3],
}

impl Grid {
    /// Grid of `n` cells over a box of size `len` from `origin`.
    pub fn new(n: [usize; 3], len: [f64; 3], origin: [f64; 3]) -> Self {
        let h = [0, 1, 2].map(|a| len[a] / n[a] as f64);
        Grid { n, h, origin }
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Linear index of cell (i, j, k).
    #[inline(always)]
    pub fn c(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }

    /// Face counts of component `a`: one more than the cells along `a`.
    pub fn face_dims(&self, a: usize) -> [usize; 3] {
        let mut d = self.n;
        d[a] += 1;
        d
    }

    /// Number of faces normal to axis `a`.
    pub fn faces(&self, a: usize) -> usize {
        let d = self.face_dims(a);
        d[0] * d[1] * d[2]
    }

    /// Linear index of face (i, j, k) normal to axis `a` (face i sits at `origin + i·h`
    /// along `a`).
    #[inline(always)]
    pub fn f(&self, a: usize, i: usize, j: usize, k: usize) -> usize {
        let d = self.face_dims(a);
        i + d[0] * (j + d[1] * k)
    }

    /// Cell volume.
    pub fn cell_volume(&self) -> f64 {
        self.h[0] * self.h[1] * self.h[2]
    }
}
