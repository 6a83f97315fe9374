//! One multigrid level of the pressure operator: its face coefficients, the matrix-free
//! operator and residual, the red–black Gauss–Seidel smoother, and coarsening by 2.

use rayon::prelude::*;

/// A raw pointer that may be shared between the tasks of the parallel smoother.
struct SharedMut(*mut f64);
// SAFETY: used only by `Level::smooth`, whose tasks write disjoint cells and read only
// cells that no task writes in the same half-sweep.
unsafe impl Sync for SharedMut {}

/// One multigrid level: operator `(Aφ)_c = Σ β_f (φ_c − φ_nb) / h²` (A = −∇·β∇).
#[derive(Debug, Clone)]
pub(super) struct Level {
    pub(super) n: [usize; 3],
    pub(super) h2: [f64; 3],
    pub(super) periodic: [bool; 3],
    /// Faces with φ = 0 prescribed (fixed-pressure outflow), `[axis][low, high]`.
    pub(super) dirichlet: [[bool; 2]; 3],
    /// β on the faces normal to each axis, `(n_a + 1)` faces along `a`.
    pub(super) beta: [Vec<f64>; 3],
    pub(super) diag: Vec<f64>,
    /// β/h² per face (zero along an axis of one cell), for the row kernels.
    pub(super) coef: [Vec<f64>; 3],
    /// 1/diag (0 where diag is 0).
    pub(super) inv_diag: Vec<f64>,
    /// Constant coefficients `(c_x, c_y, c_z, 1/diag)` shared by the interior cells of every
    /// row flagged in `uniform_row` (clear water, or porous regions of constant ε).
    pub(super) uniform: [f64; 4],
    /// Rows (j, k) whose cells 1..n₀−1 all have exactly the `uniform` coefficients.
    pub(super) uniform_row: Vec<bool>,
}

/// Levels larger than this coarsen their odd axes too ([`Level::coarsen`]); smaller ones
/// are left to the coarsest level's solve (exact, [`super::coarse`]; or 40 double sweeps). The paper box's levels
/// (24 × 24 × 40 down to 3 × 3 × 5) and the wet dump's (10 × 10 × 34, 5 × 5 × 17) stay as
/// they were.
pub(super) const ODD_COARSEN_CELLS: usize = 512;

impl Level {
    pub(super) fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    #[inline(always)]
    pub(super) fn fidx(&self, a: usize, i: usize, j: usize, k: usize) -> usize {
        let mut d = self.n;
        d[a] += 1;
        i + d[0] * (j + d[1] * k)
    }

    pub(super) fn new(
        n: [usize; 3],
        h: [f64; 3],
        periodic: [bool; 3],
        dirichlet: [[bool; 2]; 3],
        beta: [Vec<f64>; 3],
    ) -> Self {
        let h2 = h.map(|x| x * x);
        // Off-diagonal coefficients: zero along an axis of one cell and on the boundary
        // faces of non-periodic axes (walls carry none; a Dirichlet face enters the diagonal).
        let coef = [0, 1, 2].map(|a| {
            let mut d = n;
            d[a] += 1;
            let mut c: Vec<f64> = beta[a].iter().map(|b| b / h2[a]).collect();
            if n[a] == 1 {
                c.iter_mut().for_each(|v| *v = 0.0);
            } else if !periodic[a] {
                // The two boundary layers of faces normal to a, row by row of faces: along
                // x the first and last face of every row, along y and z the whole rows at
                // j or k = 0 and n[a].
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        let row = &mut c[d[0] * (j + d[1] * k)..][..d[0]];
                        match a {
                            0 => (row[0], row[n[0]]) = (0.0, 0.0),
                            _ if [0, j, k][a] == 0 || [0, j, k][a] == n[a] => row.fill(0.0),
                            _ => {}
                        }
                    }
                }
            }
            c
        });
        let mut l = Level {
            n,
            h2,
            periodic,
            dirichlet,
            beta,
            diag: Vec::new(),
            coef,
            inv_diag: Vec::new(),
            uniform: [0.0; 4],
            uniform_row: Vec::new(),
        };
        l.diag = vec![0.0; l.cells()];
        // Face strides of each component, and whether a Dirichlet face doubles a boundary
        // face's weight (a Dirichlet face, φ = 0 on it, is half a cell away: 2β/h²).
        let fstride = [0, 1, 2].map(|a| {
            let mut d = n;
            d[a] += 1;
            [1, d[0], d[0] * d[1]]
        });
        let w = |a: usize, side: usize, at_boundary: bool| {
            if at_boundary && !periodic[a] && dirichlet[a][side] {
                2.0
            } else {
                1.0
            }
        };
        // Row by row, one pass per axis over contiguous faces (the same terms in the same
        // order per cell as cell by cell, so the same bits, in loops that vectorise).
        let n0 = n[0];
        for k in 0..n[2] {
            for j in 0..n[1] {
                let row = n0 * (j + n[1] * k);
                let diag = &mut l.diag[row..row + n0];
                for a in 0..3 {
                    if n[a] == 1 && periodic[a] {
                        continue;
                    }
                    let st = fstride[a];
                    let lo = j * st[1] + k * st[2];
                    let (b_lo, b_hi) = (&l.beta[a][lo..][..n0], &l.beta[a][lo + st[a]..][..n0]);
                    let h2 = l.h2[a];
                    // Along y and z the row is at the boundary or not as a whole; along x
                    // its first and last cells are.
                    let at = [0, j, k][a];
                    let (row_lo, row_hi) = (w(a, 0, at == 0), w(a, 1, at + 1 == n[a]));
                    let (x_lo, x_hi) = (w(0, 0, true), w(0, 1, true));
                    for (i, (d, (bl, bh))) in diag.iter_mut().zip(b_lo.iter().zip(b_hi)).enumerate()
                    {
                        let (wl, wh) = if a == 0 {
                            (
                                if i == 0 { x_lo } else { 1.0 },
                                if i + 1 == n0 { x_hi } else { 1.0 },
                            )
                        } else {
                            (row_lo, row_hi)
                        };
                        *d += (wl * bl + wh * bh) / h2;
                    }
                }
            }
        }
        l.inv_diag = l
            .diag
            .iter()
            .map(|d| if *d > 0.0 { 1.0 / d } else { 0.0 })
            .collect();
        l.find_uniform_rows();
        l
    }

    /// Flag the rows whose interior cells share one set of coefficients (those of the
    /// middle cell of the grid), so the smoother can skip the coefficient arrays there.
    pub(super) fn find_uniform_rows(&mut self) {
        let [n0, n1, n2] = self.n;
        self.uniform_row = vec![false; n1 * n2];
        if n0 < 3 {
            return;
        }
        let coefs = |l: &Level, i: usize, j: usize, k: usize| {
            let c = i + n0 * (j + n1 * k);
            let (fx, fy) = ((n0 + 1) * (j + n1 * k), n0 * (j + (n1 + 1) * k));
            [
                l.coef[0][fx + i],
                l.coef[0][fx + i + 1],
                l.coef[1][fy + i],
                l.coef[1][fy + n0 + i],
                l.coef[2][c],
                l.coef[2][c + n0 * n1],
                l.inv_diag[c],
            ]
        };
        let m = coefs(self, n0 / 2, n1 / 2, n2 / 2);
        if m[0] != m[1] || m[2] != m[3] || m[4] != m[5] {
            return;
        }
        self.uniform = [m[0], m[2], m[4], m[6]];
        for k in 0..n2 {
            for j in 0..n1 {
                self.uniform_row[j + n1 * k] = (1..n0 - 1).all(|i| coefs(self, i, j, k) == m);
            }
        }
    }

    /// Row starts of the y and z neighbours of row (j, k): the neighbour row, its periodic
    /// image, or the row itself where there is none (its coefficient is then 0).
    #[inline(always)]
    pub(super) fn neighbour_rows(&self, j: usize, k: usize) -> [usize; 4] {
        let [n0, n1, n2] = self.n;
        let row = |j: usize, k: usize| n0 * (j + n1 * k);
        let here = row(j, k);
        let ym = if j > 0 {
            row(j - 1, k)
        } else if self.periodic[1] && n1 > 1 {
            row(n1 - 1, k)
        } else {
            here
        };
        let yp = if j + 1 < n1 {
            row(j + 1, k)
        } else if self.periodic[1] && n1 > 1 {
            row(0, k)
        } else {
            here
        };
        let zm = if k > 0 {
            row(j, k - 1)
        } else if self.periodic[2] && n2 > 1 {
            row(j, n2 - 1)
        } else {
            here
        };
        let zp = if k + 1 < n2 {
            row(j, k + 1)
        } else if self.periodic[2] && n2 > 1 {
            row(j, 0)
        } else {
            here
        };
        [ym, yp, zm, zp]
    }

    /// `Σ coef · x_neighbour` for cell i of row (j, k) with row data precomputed.
    #[inline(always)]
    pub(super) fn off_diagonal(
        &self,
        x: &[f64],
        i: usize,
        base: usize,
        rows: [usize; 4],
        fx: usize,
        fy: usize,
    ) -> f64 {
        self.off_diagonal_with(|m| x[m], i, base, rows, fx, fy)
    }

    /// [`Level::off_diagonal`] with the values read by `at(index)`.
    #[inline(always)]
    pub(super) fn off_diagonal_with(
        &self,
        at: impl Fn(usize) -> f64,
        i: usize,
        base: usize,
        rows: [usize; 4],
        fx: usize,
        fy: usize,
    ) -> f64 {
        let n0 = self.n[0];
        let c = base + i;
        let xm = if i > 0 {
            c - 1
        } else if self.periodic[0] && n0 > 1 {
            base + n0 - 1
        } else {
            c
        };
        let xp = if i + 1 < n0 {
            c + 1
        } else if self.periodic[0] && n0 > 1 {
            base
        } else {
            c
        };
        let [cx, cy, cz] = &self.coef;
        let plane = n0 * self.n[1];
        cx[fx + i] * at(xm)
            + cx[fx + i + 1] * at(xp)
            + cy[fy + i] * at(rows[0] + i)
            + cy[fy + n0 + i] * at(rows[1] + i)
            + cz[c] * at(rows[2] + i)
            + cz[c + plane] * at(rows[3] + i)
    }

    /// `y = A x`.
    pub(super) fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.apply_with(x, y, |_, ax| ax);
    }

    /// `out = b − A x`.
    pub(super) fn residual(&self, x: &[f64], b: &[f64], out: &mut [f64]) {
        self.apply_with(x, out, |c, ax| b[c] - ax);
    }

    /// `out[c] = f(c, (A x)_c)`, parallel over planes.
    #[inline(always)]
    pub(super) fn apply_with(
        &self,
        x: &[f64],
        out: &mut [f64],
        f: impl Fn(usize, f64) -> f64 + Sync,
    ) {
        let [n0, n1, _] = self.n;
        out.par_chunks_mut(n0 * n1)
            .enumerate()
            .for_each(|(k, plane)| {
                for j in 0..n1 {
                    let base = n0 * (j + n1 * k);
                    let rows = self.neighbour_rows(j, k);
                    let (fx, fy) = ((n0 + 1) * (j + n1 * k), n0 * (j + (n1 + 1) * k));
                    let uniform = self.uniform_row[j + n1 * k];
                    for i in 0..n0 {
                        let c = base + i;
                        let ax = self.diag[c] * x[c]
                            - self.off_diagonal_row(x, i, base, rows, fx, fy, uniform);
                        plane[n0 * j + i] = f(c, ax);
                    }
                }
            });
    }

    /// `Σ coef · x_neighbour`, with the constant coefficients on uniform rows.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn off_diagonal_row(
        &self,
        x: &[f64],
        i: usize,
        base: usize,
        rows: [usize; 4],
        fx: usize,
        fy: usize,
        uniform: bool,
    ) -> f64 {
        let c = base + i;
        if uniform && i > 0 && i + 1 < self.n[0] {
            let [ux, uy, uz, _] = self.uniform;
            ux * (x[c - 1] + x[c + 1])
                + uy * (x[rows[0] + i] + x[rows[1] + i])
                + uz * (x[rows[2] + i] + x[rows[3] + i])
        } else {
            self.off_diagonal(x, i, base, rows, fx, fy)
        }
    }

    /// True when red–black is a proper two-colouring (every periodic axis has an even
    /// count or a single cell), so that a colour's updates read only the other colour.
    pub(super) fn two_colourable(&self) -> bool {
        (0..3).all(|a| !self.periodic[a] || self.n[a] == 1 || self.n[a].is_multiple_of(2))
    }

    /// One red–black Gauss–Seidel sweep; `order` = [first colour, second colour].
    ///
    /// Within one colour every update reads only cells of the other colour, so the planes
    /// can be updated in parallel and the result is the same, bit for bit, as the serial
    /// sweep (when the grid is not two-colourable the sweep runs serially).
    pub(super) fn smooth(&self, x: &mut [f64], b: &[f64], order: [usize; 2]) {
        let n2 = self.n[2];
        let parallel = self.two_colourable()
            && n2 > 1
            && self.cells() >= 4096
            && rayon::current_num_threads() > 1;
        let len = x.len();
        let ptr = SharedMut(x.as_mut_ptr());
        for colour in order {
            if parallel {
                (0..n2).into_par_iter().for_each(|k| {
                    // SAFETY: see `smooth_plane`; each task owns plane k's cells of `colour`.
                    unsafe { self.smooth_plane(&ptr, len, b, k, colour) }
                });
            } else {
                for k in 0..n2 {
                    // SAFETY: one thread; `ptr` comes from the `&mut` slice of length `len`.
                    unsafe { self.smooth_plane(&ptr, len, b, k, colour) }
                }
            }
        }
    }

    /// Update the cells of `colour` in plane k.
    ///
    /// # Safety
    /// `x` must point to `len` values; no other task may write the cells this call reads:
    /// every read is of the other colour (or of the updated cell itself with coefficient 0),
    /// so concurrent calls for different planes of one colour are race-free when the grid is
    /// two-colourable.
    unsafe fn smooth_plane(&self, x: &SharedMut, len: usize, b: &[f64], k: usize, colour: usize) {
        let [n0, n1, _] = self.n;
        let [ux, uy, uz, uinv] = self.uniform;
        for j in 0..n1 {
            let base = n0 * (j + n1 * k);
            let rows = self.neighbour_rows(j, k);
            let (fx, fy) = ((n0 + 1) * (j + n1 * k), n0 * (j + (n1 + 1) * k));
            let start = (colour + j + k) % 2;
            let uniform = self.uniform_row[j + n1 * k];
            for i in (start..n0).step_by(2) {
                let c = base + i;
                debug_assert!(c < len);
                let s = if uniform && i > 0 && i + 1 < n0 {
                    // Constant coefficients: only x and b are read.
                    let at = |m: usize| unsafe { *x.0.add(m) };
                    (b[c]
                        + ux * (at(c - 1) + at(c + 1))
                        + uy * (at(rows[0] + i) + at(rows[1] + i))
                        + uz * (at(rows[2] + i) + at(rows[3] + i)))
                        * uinv
                } else {
                    (b[c] + unsafe { self.off_diagonal_ptr(x.0, len, i, base, rows, fx, fy) })
                        * self.inv_diag[c]
                };
                unsafe { *x.0.add(c) = s };
            }
        }
    }

    /// [`Level::off_diagonal`] reading through a raw pointer (parallel smoother).
    ///
    /// # Safety
    /// `x` must point to `len` valid values, none of the neighbours read may be written
    /// concurrently.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn off_diagonal_ptr(
        &self,
        x: *const f64,
        len: usize,
        i: usize,
        base: usize,
        rows: [usize; 4],
        fx: usize,
        fy: usize,
    ) -> f64 {
        let at = |m: usize| {
            debug_assert!(m < len);
            // SAFETY: the caller guarantees m < len and no concurrent write to m.
            unsafe { *x.add(m) }
        };
        self.off_diagonal_with(at, i, base, rows, fx, fy)
    }

    /// The next coarser level, or `None` when no axis can be halved.
    ///
    /// An even axis (≥ 4 cells) is halved. On a level of more than [`ODD_COARSEN_CELLS`]
    /// cells an odd axis (≥ 3) is coarsened too, to ⌈n/2⌉ cells: pairs of fine cells, and
    /// the last coarse cell one fine cell (cell-centred aggregation; its operator is
    /// rediscretised as if it were 2h wide, which the CG around the V-cycle corrects, as
    /// it does every coarse-level error). Without it a grid such as 41 × 1 × 41 had one
    /// level, whose 40 double sweeps per iteration took 5.4 s of the fluid node's 5.6 s on
    /// the quasi-2D paper box.
    pub(super) fn coarsen(&self, h: [f64; 3]) -> Option<(Level, [usize; 3], [f64; 3])> {
        let odd_too = self.cells() > ODD_COARSEN_CELLS;
        let ratio = [0, 1, 2].map(|a| {
            let n = self.n[a];
            if (n.is_multiple_of(2) && n >= 4) || (odd_too && !n.is_multiple_of(2) && n >= 3) {
                2
            } else {
                1
            }
        });
        if ratio == [1, 1, 1] {
            return None;
        }
        let nc = [0, 1, 2].map(|a| self.n[a].div_ceil(ratio[a]));
        let hc = [0, 1, 2].map(|a| h[a] * ratio[a] as f64);
        let mut beta: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for a in 0..3 {
            let mut d = nc;
            d[a] += 1;
            let mut b = vec![0.0; d[0] * d[1] * d[2]];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        // Fine faces covering coarse face (i, j, k) normal to a.
                        let ci = [i, j, k];
                        let mut sum = 0.0;
                        let mut cnt = 0.0;
                        // Clamped at the fine grid: an odd axis' last coarse face is the
                        // fine boundary face, its last coarse cell one fine cell.
                        let ranges = [0, 1, 2].map(|b2| {
                            let nf = self.n[b2];
                            if b2 == a {
                                let f = (ci[b2] * ratio[b2]).min(nf);
                                (f, f + 1)
                            } else {
                                (ci[b2] * ratio[b2], ((ci[b2] + 1) * ratio[b2]).min(nf))
                            }
                        });
                        for fk in ranges[2].0..ranges[2].1 {
                            for fj in ranges[1].0..ranges[1].1 {
                                for fi in ranges[0].0..ranges[0].1 {
                                    sum += self.beta[a][self.fidx(a, fi, fj, fk)];
                                    cnt += 1.0;
                                }
                            }
                        }
                        b[i + d[0] * (j + d[1] * k)] = sum / cnt;
                    }
                }
            }
            beta[a] = b;
        }
        Some((
            Level::new(nc, hc, self.periodic, self.dirichlet, beta),
            ratio,
            hc,
        ))
    }
}
