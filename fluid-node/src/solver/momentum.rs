//! The discrete momentum operators on the MAC faces: neighbours with the boundary
//! conditions, the viscous Laplacian, the velocity interpolated to a face, and the
//! predictor's advection and diffusion terms (MODEL.md §2).

use super::{Advection, FluidSolver};
use crate::bc::Bc;
use rayon::prelude::*;

impl FluidSolver {
    /// Value of component `a` at the face next to `idx` along `b` (`dir` = ±1), with the
    /// ghost value of the boundary condition when it lies outside.
    #[inline(always)]
    pub(super) fn neighbour(&self, a: usize, idx: [usize; 3], b: usize, dir: isize) -> f64 {
        let g = self.cfg.grid;
        let here = self.u[a][g.f(a, idx[0], idx[1], idx[2])];
        let mut j = idx;
        if b == a {
            let n = g.n[a];
            if self.cfg.boundaries.periodic(a) {
                j[a] = ((idx[a] as isize + dir).rem_euclid(n as isize)) as usize;
            } else {
                j[a] = (idx[a] as isize + dir) as usize;
            }
            return self.u[a][g.f(a, j[0], j[1], j[2])];
        }
        let n = g.n[b] as isize;
        let t = idx[b] as isize + dir;
        if (0..n).contains(&t) {
            j[b] = t as usize;
            return self.u[a][g.f(a, j[0], j[1], j[2])];
        }
        let side = self.cfg.boundaries.0[b][if dir < 0 { 0 } else { 1 }];
        match ghost_value(side, a, here) {
            Some(v) => v,
            None => {
                j[b] = t.rem_euclid(n) as usize;
                self.u[a][g.f(a, j[0], j[1], j[2])]
            }
        }
    }

    /// ∇²u_a at face `idx` (ghost values at walls).
    pub(super) fn laplacian(&self, a: usize, idx: [usize; 3]) -> f64 {
        let g = self.cfg.grid;
        let here = self.u[a][g.f(a, idx[0], idx[1], idx[2])];
        let mut s = 0.0;
        for b in 0..3 {
            if b == a && g.n[a] == 1 {
                continue;
            }
            let (m, p) = (self.neighbour(a, idx, b, -1), self.neighbour(a, idx, b, 1));
            s += (m - 2.0 * here + p) / (g.h[b] * g.h[b]);
        }
        s
    }

    /// Velocity component `b` interpolated to face `idx` of component `a` (mean of the four
    /// surrounding b-faces).
    pub(super) fn velocity_at_face(&self, a: usize, idx: [usize; 3], b: usize) -> f64 {
        let g = self.cfg.grid;
        let n = g.n[a];
        let lo_a = if idx[a] > 0 {
            idx[a] - 1
        } else if self.cfg.boundaries.periodic(a) {
            n - 1
        } else {
            0
        };
        let hi_a = if idx[a] < n {
            idx[a]
        } else if self.cfg.boundaries.periodic(a) {
            0
        } else {
            n - 1
        };
        let mut s = 0.0;
        for ca in [lo_a, hi_a] {
            for fb in [idx[b], idx[b] + 1] {
                let mut j = idx;
                j[a] = ca;
                j[b] = fb;
                s += self.u[b][g.f(b, j[0], j[1], j[2])];
            }
        }
        0.25 * s
    }

    /// Advection term `(u·∇)u_a` on every face of component `a` (zero on boundary faces).
    /// Advection `(u·∇)u_a` and Laplacian `∇²u_a` on every face of component `a` (zero on
    /// faces the momentum equation does not update). Faces away from the boundary take a
    /// fast path with fixed strides; the others the general one with ghost values. Both
    /// evaluate the same formulas.
    /// With `with_advection` false only the Laplacian is computed (the skew-symmetric
    /// advection has its own pass) and the advection array stays zero.
    pub(super) fn momentum_terms(&self, a: usize, with_advection: bool) -> (Vec<f64>, Vec<f64>) {
        let g = self.cfg.grid;
        let mut adv = vec![0.0; g.faces(a)];
        let mut lap = vec![0.0; g.faces(a)];
        if g.n[a] == 1 && !self.cfg.boundaries.periodic(a) {
            return (adv, lap);
        }
        let d = g.face_dims(a);
        let stride = [1, d[0], d[0] * d[1]];
        let ua = &self.u[a];
        let central = self.cfg.advection != Advection::Upwind;
        let periodic_a = self.cfg.boundaries.periodic(a);
        // Strides of the other components' face arrays, for the four-face averages.
        let strides_of = |b: usize| {
            let mut db = g.n;
            db[b] += 1;
            [1, db[0], db[0] * db[1]]
        };
        let sb_all = [strides_of(0), strides_of(1), strides_of(2)];
        let plane = d[0] * d[1];
        let inv_h = g.h.map(|h| 1.0 / h);
        let inv_h2 = g.h.map(|h| 1.0 / (h * h));
        let rows = RowRanges::new(g.n, periodic_a, [true; 3]);
        let closed = rows.whole_row_closed(&self.cfg.boundaries);
        adv.par_chunks_mut(plane)
            .zip(lap.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(k, (adv_p, lap_p))| {
                // Per plane: the row sums and the two rows of ghost neighbours.
                let (mut acc, mut ghosts) = (vec![0.0; d[0]], (vec![0.0; d[0]], vec![0.0; d[0]]));
                for j in 0..d[1] {
                    if !rows.row_updated(a, j, k) {
                        continue;
                    }
                    // Faces of this row away from the boundary take the fast path with fixed
                    // strides (face by face: 1 ≤ idx_b ≤ n_b − 2 across, idx_a ≥ 1 along a,
                    // or a one-cell axis: `RowRanges::fast`); the rest the general one with
                    // ghost values.
                    let fast = rows.fast(a, j, k);
                    if !with_advection {
                        self.laplacian_row(
                            a,
                            [j, k],
                            (rows, closed),
                            lap_p,
                            (&mut acc, &mut ghosts),
                        );
                        continue;
                    }
                    for i in rows.updated(a) {
                        let idx = [i, j, k];
                        let o = i + d[0] * j;
                        if !fast.contains(&i) {
                            if with_advection {
                                adv_p[o] = self.advection_at(a, idx);
                            }
                            lap_p[o] = self.laplacian(a, idx);
                        }
                    }
                    if fast.is_empty() {
                        continue;
                    }
                    let row = d[0] * (j + d[1] * k);
                    // Start of the four-face averages of component b: the b-face at the
                    // cell below this face along a, i.e. idx with idx_a − 1.
                    let f0_row = [0, 1, 2].map(|b| {
                        let mut c = [0, j, k];
                        if a != 0 {
                            c[a] -= 1;
                        }
                        c[1] * sb_all[b][1] + c[2] * sb_all[b][2]
                    });
                    let a_shift = usize::from(a == 0);
                    for i in fast {
                        let idx = [i, j, k];
                        let f = row + i;
                        let o = i + d[0] * j;
                        let here = ua[f];
                        let (mut sa, mut sl) = (0.0, 0.0);
                        for b in 0..3 {
                            if g.n[b] == 1 {
                                if b != a {
                                    // Ghost values of the one-cell axis (slip: no contribution).
                                    let m = self.neighbour(a, idx, b, -1);
                                    let p = self.neighbour(a, idx, b, 1);
                                    sl += (m - 2.0 * here + p) * inv_h2[b];
                                }
                                continue;
                            }
                            let (m, p) = (ua[f - stride[b]], ua[f + stride[b]]);
                            sl += (m - 2.0 * here + p) * inv_h2[b];
                            if !with_advection {
                                continue;
                            }
                            let vel = if b == a {
                                here
                            } else {
                                // Mean of the four b-faces around this a-face.
                                let ub = &self.u[b];
                                let sb = sb_all[b];
                                let f0 = f0_row[b] + i - a_shift;
                                0.25 * (ub[f0]
                                    + ub[f0 + sb[a]]
                                    + ub[f0 + sb[b]]
                                    + ub[f0 + sb[a] + sb[b]])
                            };
                            let grad = if central {
                                0.5 * (p - m) * inv_h[b]
                            } else if vel > 0.0 {
                                (here - m) * inv_h[b]
                            } else {
                                (p - here) * inv_h[b]
                            };
                            sa += vel * grad;
                        }
                        adv_p[o] = sa;
                        lap_p[o] = sl;
                    }
                }
            });
        (adv, lap)
    }

    /// ∇²u_a on the updated faces of row (j, k) into `out` (the row's plane), row by row:
    /// one pass per axis over contiguous slices, the walls' ghost values from
    /// [`neighbour_rows`]. In a closed box every updated face goes so, else the fast ones
    /// and the rest through [`Self::laplacian`]. The fast faces multiply by 1/h² and the
    /// others divide by h², as the face-by-face paths did, so the same bits.
    fn laplacian_row(
        &self,
        a: usize,
        [j, k]: [usize; 2],
        (rows, closed): (RowRanges, bool),
        out: &mut [f64],
        (acc, ghosts): (&mut [f64], &mut (Vec<f64>, Vec<f64>)),
    ) {
        let g = self.cfg.grid;
        let d = g.face_dims(a);
        let ua = &self.u[a];
        let fast = rows.fast(a, j, k);
        let span = if closed {
            rows.updated(a)
        } else {
            fast.clone()
        };
        if !span.is_empty() {
            let (i0, len) = (span.start, span.len());
            let f_lo = d[0] * (j + d[1] * k) + i0;
            let here = &ua[f_lo..][..len];
            let acc = &mut acc[..len];
            acc.fill(0.0);
            // The faces of the span inside `fast`, relative to its start (the rest divide).
            let f0 = fast.start.clamp(span.start, span.end) - i0;
            let f1 = fast.end.clamp(span.start, span.end) - i0;
            for b in 0..3 {
                if b == a && g.n[a] == 1 {
                    continue;
                }
                let stride = [1, d[0], d[0] * d[1]][b];
                let (m, p) = neighbour_rows(
                    ua,
                    here,
                    (f_lo, i0, [0, j, k], g.n),
                    (a, b, stride),
                    &self.cfg.boundaries,
                    ghosts,
                );
                let (inv_h2, h2) = (1.0 / (g.h[b] * g.h[b]), g.h[b] * g.h[b]);
                for i in 0..f0 {
                    acc[i] += (m[i] - 2.0 * here[i] + p[i]) / h2;
                }
                for i in f0..f1 {
                    acc[i] += (m[i] - 2.0 * here[i] + p[i]) * inv_h2;
                }
                for i in f1..len {
                    acc[i] += (m[i] - 2.0 * here[i] + p[i]) / h2;
                }
            }
            out[i0 + d[0] * j..][..len].copy_from_slice(acc);
        }
        for i in rows.updated(a) {
            if !span.contains(&i) {
                out[i + d[0] * j] = self.laplacian(a, [i, j, k]);
            }
        }
    }

    /// Advection `(u·∇)u_a` at one face (general path, ghost values at the boundary).
    pub(super) fn advection_at(&self, a: usize, idx: [usize; 3]) -> f64 {
        let g = self.cfg.grid;
        let here = self.u[a][g.f(a, idx[0], idx[1], idx[2])];
        let mut s = 0.0;
        for b in 0..3 {
            if g.n[b] == 1 {
                continue;
            }
            let vel = if b == a {
                here
            } else {
                self.velocity_at_face(a, idx, b)
            };
            let (m, p) = (self.neighbour(a, idx, b, -1), self.neighbour(a, idx, b, 1));
            let grad = match self.cfg.advection {
                Advection::Central | Advection::CentralAdvective => (p - m) / (2.0 * g.h[b]),
                Advection::Upwind => {
                    if vel > 0.0 {
                        (here - m) / g.h[b]
                    } else {
                        (p - here) / g.h[b]
                    }
                }
            };
            s += vel * grad;
        }
        s
    }
}

/// The ghost value of component `a` beyond a wall of kind `bc`, next to a face holding
/// `here`: a no-slip wall or an inflow moving with `velocity` mirrors u about it
/// (2 v_a − u), a slip wall or an outflow repeats u. `None` for a periodic side, whose
/// neighbour is a real face.
#[inline(always)]
pub(super) fn ghost_value(bc: Bc, a: usize, here: f64) -> Option<f64> {
    match bc {
        Bc::Periodic => None,
        Bc::NoSlip { velocity } | Bc::Inflow { velocity } => Some(2.0 * velocity[a] - here),
        Bc::Slip | Bc::Outflow => Some(here),
    }
}

/// The neighbours of a row of faces along axis `b`, at −b and +b: slices of `u` where they
/// are real faces, or rows in `bufs` with the walls' ghost values (`ghost_value`, the same
/// values the face-by-face path reads) where they lie beyond a wall. `at` is the first face
/// of the row, its i, its (·, j, k) and the grid's cell counts; `axes` is (a, b, the stride
/// of b in a's face array). Only for rows of a closed box (no periodic axis) or of faces
/// away from every boundary.
pub(super) fn neighbour_rows<'r>(
    u: &'r [f64],
    here: &[f64],
    at: (usize, usize, [usize; 3], [usize; 3]),
    axes: (usize, usize, usize),
    walls: &crate::bc::Boundaries,
    bufs: &'r mut (Vec<f64>, Vec<f64>),
) -> (&'r [f64], &'r [f64]) {
    let (f_lo, i0, idx, n) = at;
    let (a, b, stride) = axes;
    let len = here.len();
    // A periodic side is reached here only on a one-cell periodic axis (a fast row of an
    // open box), whose neighbour across it is the face itself: `h`, as `neighbour` reads.
    let ghost = |side: usize, h: f64| ghost_value(walls.0[b][side], a, h).unwrap_or(h);
    let (lo_buf, hi_buf) = (&mut bufs.0[..len], &mut bufs.1[..len]);
    if b == a {
        // Along a the neighbours of an updated face are always real faces.
        return (&u[f_lo - stride..][..len], &u[f_lo + stride..][..len]);
    }
    if b == 0 {
        // Along the row: a wall can lie before its first face or after its last.
        let (first, last) = (i0 == 0, i0 + len == n[0]);
        let um: &[f64] = if first {
            lo_buf[0] = ghost(0, here[0]);
            lo_buf[1..].copy_from_slice(&u[f_lo..][..len - 1]);
            lo_buf
        } else {
            &u[f_lo - 1..][..len]
        };
        let up: &[f64] = if last {
            hi_buf[..len - 1].copy_from_slice(&u[f_lo + 1..][..len - 1]);
            hi_buf[len - 1] = ghost(1, here[len - 1]);
            hi_buf
        } else {
            &u[f_lo + 1..][..len]
        };
        return (um, up);
    }
    // Across the row: the whole row is next to a wall or none of it is.
    let um: &[f64] = if idx[b] == 0 {
        for (g, &h) in lo_buf.iter_mut().zip(here) {
            *g = ghost(0, h);
        }
        lo_buf
    } else {
        &u[f_lo - stride..][..len]
    };
    let up: &[f64] = if idx[b] + 1 == n[b] {
        for (g, &h) in hi_buf.iter_mut().zip(here) {
            *g = ghost(1, h);
        }
        hi_buf
    } else {
        &u[f_lo + stride..][..len]
    };
    (um, up)
}

/// Which faces of a row (j, k) of component a's face array the momentum equation updates,
/// and which of them take the fast path (every neighbour at a fixed stride, no boundary
/// condition involved).
#[derive(Debug, Clone, Copy)]
pub(super) struct RowRanges {
    n: [usize; 3],
    periodic_a: bool,
    /// Per axis across a: whether a one-cell axis lets a face be fast (the Laplacian's
    /// ghost values handle it; the skew advection skips only a non-periodic one).
    one_cell_fast: [bool; 3],
    /// Tests: every face on the general path (to check the fast one against it).
    #[cfg(test)]
    general_only: bool,
}

#[cfg(test)]
thread_local! {
    /// Tests: build [`RowRanges`] with no fast faces on this thread.
    pub(super) static GENERAL_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

impl RowRanges {
    pub(super) fn new(n: [usize; 3], periodic_a: bool, one_cell_fast: [bool; 3]) -> Self {
        RowRanges {
            n,
            periodic_a,
            one_cell_fast,
            #[cfg(test)]
            general_only: GENERAL_ONLY.with(|g| g.get()),
        }
    }

    /// Face indices i of a row that are updated: along a the interior faces (face 0 too when
    /// periodic, never face n), across a every face.
    pub(super) fn updated(&self, a: usize) -> std::ops::Range<usize> {
        if a == 0 {
            usize::from(!self.periodic_a)..self.n[0]
        } else {
            0..self.n[0]
        }
    }

    /// Whether row (j, k) holds updated faces (for a = 1, 2 its index along a is j or k).
    pub(super) fn row_updated(&self, a: usize, j: usize, k: usize) -> bool {
        let ia = [0, j, k][a];
        a == 0 || ((self.periodic_a || ia != 0) && ia != self.n[a])
    }

    /// Whether every updated face of every row can be evaluated row-wise, with the ghost
    /// values of the walls in place of the neighbours beyond them: no axis is periodic, so
    /// every other index stays inside the arrays. Never on the tests' general-only thread.
    pub(super) fn whole_row_closed(&self, boundaries: &crate::bc::Boundaries) -> bool {
        #[cfg(test)]
        if self.general_only {
            return false;
        }
        !(0..3).any(|b| boundaries.periodic(b))
    }

    /// The fast faces of row (j, k): idx_a ≥ 1 (and < n_a), and 1 ≤ idx_b ≤ n_b − 2 across
    /// (a one-cell axis as `one_cell_fast` says). Empty when the row itself is not fast.
    pub(super) fn fast(&self, a: usize, j: usize, k: usize) -> std::ops::Range<usize> {
        let n = self.n;
        let one = self.one_cell_fast;
        let ok = |b: usize, ib: usize| {
            if b == a {
                ib >= 1 && ib < n[a]
            } else if n[b] == 1 {
                one[b]
            } else {
                ib >= 1 && ib + 2 <= n[b]
            }
        };
        #[cfg(test)]
        if self.general_only {
            return 0..0;
        }
        if !ok(1, j) || !ok(2, k) {
            return 0..0;
        }
        if a == 0 {
            1..n[0]
        } else if n[0] == 1 {
            if one[0] {
                0..1
            } else {
                0..0
            }
        } else {
            1..n[0] - 1
        }
    }
}
