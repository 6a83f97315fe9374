//! The ε-weighted pressure Poisson equation `∇·(β ∇φ) = s` on cell centres (β = ε on
//! faces, zero on wall faces: Neumann), solved by conjugate gradients preconditioned with
//! one geometric multigrid V-cycle (MG-PCG, Tatebe 1993): iteration counts that do not grow
//! with the grid.
//!
//! Multigrid: cell-centred, coarsening by 2 along every axis with an even count ≥ 4
//! (an axis of one cell, the quasi-2D mode, is never coarsened), coarse face coefficients
//! the mean of the fine faces they cover, restriction by averaging the children, piecewise
//! constant prolongation, red–black Gauss–Seidel smoothing (red→black before, black→red
//! after, so the V-cycle is symmetric as CG needs). Pure-Neumann problems are solved in the
//! space orthogonal to constants (the mean of the right-hand side and of φ is removed).

use crate::grid::Grid;
use rayon::prelude::*;

/// A raw pointer that may be shared between the tasks of the parallel smoother.
struct SharedMut(*mut f64);
// SAFETY: used only by `Level::smooth`, whose tasks write disjoint cells and read only
// cells that no task writes in the same half-sweep.
unsafe impl Sync for SharedMut {}

/// Solver settings (faer-style parameter struct).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoissonParams {
    /// Stop when ‖r‖₂ ≤ tolerance · ‖b‖₂.
    pub tolerance: f64,
    /// Most CG iterations before the solve is called failed.
    pub max_iterations: usize,
    /// Smoothing sweeps before and after the coarse correction.
    pub sweeps: usize,
}

impl Default for PoissonParams {
    fn default() -> Self {
        PoissonParams {
            tolerance: 1e-9,
            max_iterations: 200,
            // V(2,2): measured on the 64³ cavity, 3.5 CG iterations per step against 8.3
            // with V(1,1), and 30 % less time in the pressure solve.
            sweeps: 2,
        }
    }
}

/// What a solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoissonInfo {
    /// CG iterations taken.
    pub iterations: usize,
    /// Final ‖r‖₂ / ‖b‖₂.
    pub relative_residual: f64,
}

/// The solve did not reach the tolerance.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("pressure solve did not converge: relative residual {relative_residual:.3e} after {iterations} iterations")]
pub struct PoissonError {
    /// CG iterations taken.
    pub iterations: usize,
    /// Final ‖r‖₂ / ‖b‖₂.
    pub relative_residual: f64,
}

/// One multigrid level: operator `(Aφ)_c = Σ β_f (φ_c − φ_nb) / h²` (A = −∇·β∇).
#[derive(Debug, Clone)]
struct Level {
    n: [usize; 3],
    h2: [f64; 3],
    periodic: [bool; 3],
    /// Faces with φ = 0 prescribed (fixed-pressure outflow), `[axis][low, high]`.
    dirichlet: [[bool; 2]; 3],
    /// β on the faces normal to each axis, `(n_a + 1)` faces along `a`.
    beta: [Vec<f64>; 3],
    diag: Vec<f64>,
    /// β/h² per face (zero along an axis of one cell), for the row kernels.
    coef: [Vec<f64>; 3],
    /// 1/diag (0 where diag is 0).
    inv_diag: Vec<f64>,
    /// Constant coefficients `(c_x, c_y, c_z, 1/diag)` shared by the interior cells of every
    /// row flagged in `uniform_row` (clear water, or porous regions of constant ε).
    uniform: [f64; 4],
    /// Rows (j, k) whose cells 1..n₀−1 all have exactly the `uniform` coefficients.
    uniform_row: Vec<bool>,
}

impl Level {
    fn cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    #[inline(always)]
    fn fidx(&self, a: usize, i: usize, j: usize, k: usize) -> usize {
        let mut d = self.n;
        d[a] += 1;
        i + d[0] * (j + d[1] * k)
    }

    fn new(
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
            for (f, v) in c.iter_mut().enumerate() {
                let ia = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])][a];
                if n[a] == 1 || (!periodic[a] && (ia == 0 || ia == n[a])) {
                    *v = 0.0;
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
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let c = i + n[0] * (j + n[1] * k);
                    let mut d = 0.0;
                    for a in 0..3 {
                        if n[a] == 1 && periodic[a] {
                            continue;
                        }
                        let lo = [i, j, k];
                        let mut hi = lo;
                        hi[a] += 1;
                        // A Dirichlet face (φ = 0 on it) is half a cell away: 2β/h².
                        let w = |side: usize, at_boundary: bool| {
                            if at_boundary && !periodic[a] && dirichlet[a][side] {
                                2.0
                            } else {
                                1.0
                            }
                        };
                        d += (w(0, lo[a] == 0) * l.beta[a][l.fidx(a, lo[0], lo[1], lo[2])]
                            + w(1, hi[a] == n[a]) * l.beta[a][l.fidx(a, hi[0], hi[1], hi[2])])
                            / l.h2[a];
                    }
                    l.diag[c] = d;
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
    fn find_uniform_rows(&mut self) {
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
    fn neighbour_rows(&self, j: usize, k: usize) -> [usize; 4] {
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
    fn off_diagonal(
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
    fn off_diagonal_with(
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
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.apply_with(x, y, |_, ax| ax);
    }

    /// `out = b − A x`.
    fn residual(&self, x: &[f64], b: &[f64], out: &mut [f64]) {
        self.apply_with(x, out, |c, ax| b[c] - ax);
    }

    /// `out[c] = f(c, (A x)_c)`, parallel over planes.
    #[inline(always)]
    fn apply_with(&self, x: &[f64], out: &mut [f64], f: impl Fn(usize, f64) -> f64 + Sync) {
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
    fn off_diagonal_row(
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
    fn two_colourable(&self) -> bool {
        (0..3).all(|a| !self.periodic[a] || self.n[a] == 1 || self.n[a].is_multiple_of(2))
    }

    /// One red–black Gauss–Seidel sweep; `order` = [first colour, second colour].
    ///
    /// Within one colour every update reads only cells of the other colour, so the planes
    /// can be updated in parallel and the result is the same, bit for bit, as the serial
    /// sweep (when the grid is not two-colourable the sweep runs serially).
    fn smooth(&self, x: &mut [f64], b: &[f64], order: [usize; 2]) {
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
    fn coarsen(&self, h: [f64; 3]) -> Option<(Level, [usize; 3], [f64; 3])> {
        let ratio = [0, 1, 2].map(|a| {
            if self.n[a].is_multiple_of(2) && self.n[a] >= 4 {
                2
            } else {
                1
            }
        });
        if ratio == [1, 1, 1] {
            return None;
        }
        let nc = [0, 1, 2].map(|a| self.n[a] / ratio[a]);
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
                        let ranges = [0, 1, 2].map(|b2| {
                            if b2 == a {
                                (ci[b2] * ratio[b2], ci[b2] * ratio[b2] + 1)
                            } else {
                                (ci[b2] * ratio[b2], (ci[b2] + 1) * ratio[b2])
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

/// MG-PCG solver for one grid and one β field (rebuild it when β changes).
#[derive(Debug, Clone)]
pub struct PoissonSolver {
    levels: Vec<Level>,
    ratios: Vec<[usize; 3]>,
    params: PoissonParams,
    /// True when no face carries a Dirichlet condition (φ is defined up to a constant).
    singular: bool,
    work: Vec<Vec<f64>>,
    /// Right-hand side and correction of each coarse level (reused every cycle).
    coarse_b: Vec<Vec<f64>>,
    coarse_x: Vec<Vec<f64>>,
    /// Mean-free copy of the residual handed to the V-cycle.
    pre_rhs: Vec<f64>,
}

impl PoissonSolver {
    /// Build the hierarchy. `beta[a]` holds β on the faces normal to `a` (grid face order);
    /// wall faces must be 0 and periodic faces equal at both ends; `dirichlet[a][side]`
    /// marks boundary faces where φ = 0 (their β is the face's ε).
    pub fn new(
        grid: &Grid,
        periodic: [bool; 3],
        dirichlet: [[bool; 2]; 3],
        beta: [Vec<f64>; 3],
        params: PoissonParams,
    ) -> Self {
        let mut levels = vec![Level::new(grid.n, grid.h, periodic, dirichlet, beta)];
        let mut ratios = Vec::new();
        let mut h = grid.h;
        while levels.last().map_or(0, |l| l.cells()) > 8 {
            let Some((coarse, ratio, hc)) = levels.last().and_then(|l| l.coarsen(h)) else {
                break;
            };
            h = hc;
            levels.push(coarse);
            ratios.push(ratio);
        }
        let work: Vec<Vec<f64>> = levels.iter().map(|l| vec![0.0; l.cells()]).collect();
        let coarse_b = work.clone();
        let coarse_x = work.clone();
        let pre_rhs = vec![0.0; levels[0].cells()];
        PoissonSolver {
            levels,
            ratios,
            params,
            singular: !dirichlet.iter().flatten().any(|&d| d),
            work,
            coarse_b,
            coarse_x,
            pre_rhs,
        }
    }

    /// Number of multigrid levels.
    pub fn depth(&self) -> usize {
        self.levels.len()
    }

    /// Solve `−∇·(β∇φ) = rhs` (A φ = rhs) for φ, starting from the φ given (a warm start
    /// from the previous step saves most iterations). For the pure-Neumann problem the mean
    /// of `rhs` is removed first (the compatible part is solved) and φ has zero mean.
    /// Converged when ‖rhs − Aφ‖₂ ≤ tolerance · ‖rhs‖₂.
    pub fn solve(&mut self, rhs: &[f64], phi: &mut [f64]) -> Result<PoissonInfo, PoissonError> {
        let n = rhs.len();
        let mut b = rhs.to_vec();
        if self.singular {
            remove_mean(&mut b);
            remove_mean(phi);
        }
        let bnorm = dot(&b, &b).sqrt();
        if bnorm == 0.0 {
            phi.iter_mut().for_each(|v| *v = 0.0);
            return Ok(PoissonInfo {
                iterations: 0,
                relative_residual: 0.0,
            });
        }
        let mut r = vec![0.0; n];
        self.levels[0].apply(phi, &mut r);
        for c in 0..n {
            r[c] = b[c] - r[c];
        }
        if dot(&r, &r).sqrt() <= self.params.tolerance * bnorm {
            return Ok(PoissonInfo {
                iterations: 0,
                relative_residual: dot(&r, &r).sqrt() / bnorm,
            });
        }
        let mut z = vec![0.0; n];
        self.precondition(&r, &mut z);
        let mut p = z.clone();
        let mut ap = vec![0.0; n];
        let mut rz = dot(&r, &z);
        let mut rel = 1.0;
        for it in 1..=self.params.max_iterations {
            self.levels[0].apply(&p, &mut ap);
            let pap = dot(&p, &ap);
            if pap <= 0.0 {
                break;
            }
            let alpha = rz / pap;
            for c in 0..n {
                phi[c] += alpha * p[c];
                r[c] -= alpha * ap[c];
            }
            rel = dot(&r, &r).sqrt() / bnorm;
            if rel <= self.params.tolerance {
                if self.singular {
                    remove_mean(phi);
                }
                return Ok(PoissonInfo {
                    iterations: it,
                    relative_residual: rel,
                });
            }
            self.precondition(&r, &mut z);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                p[c] = z[c] + beta * p[c];
            }
        }
        Err(PoissonError {
            iterations: self.params.max_iterations,
            relative_residual: rel,
        })
    }

    /// z = M⁻¹ r: one symmetric V-cycle from zero.
    fn precondition(&mut self, r: &[f64], z: &mut [f64]) {
        z.iter_mut().for_each(|v| *v = 0.0);
        let mut rhs = std::mem::take(&mut self.pre_rhs);
        rhs.copy_from_slice(r);
        if self.singular {
            remove_mean(&mut rhs);
        }
        self.vcycle(0, &rhs, z);
        self.pre_rhs = rhs;
        if self.singular {
            remove_mean(z);
        }
    }

    fn vcycle(&mut self, lev: usize, b: &[f64], x: &mut [f64]) {
        let sweeps = self.params.sweeps;
        if lev + 1 == self.levels.len() {
            // A small coarsest level is solved well by many sweeps; a large one (a grid whose
            // axes cannot be halved, e.g. 15 x 15 x 25) only smoothed: 40 double sweeps of
            // the whole grid per CG iteration cost 4x the cell-steps of a halvable grid
            // (docs/benchmarks.md), and CG makes up for the weaker preconditioner.
            let n = self.levels[lev].n;
            let coarse = if n[0] * n[1] * n[2] > COARSE_SOLVE_CELLS {
                sweeps
            } else {
                40
            };
            for _ in 0..coarse {
                self.levels[lev].smooth(x, b, [0, 1]);
                self.levels[lev].smooth(x, b, [1, 0]);
            }
            return;
        }
        for _ in 0..sweeps {
            self.levels[lev].smooth(x, b, [0, 1]);
        }
        // Residual, restricted by averaging the children (ratios are 1 or 2: shifts).
        let mut res = std::mem::take(&mut self.work[lev]);
        self.levels[lev].residual(x, b, &mut res);
        let shift = self.ratios[lev].map(|r| if r == 2 { 1u32 } else { 0 });
        let nc = self.levels[lev + 1].n;
        let nf = self.levels[lev].n;
        let mut bc = std::mem::take(&mut self.coarse_b[lev + 1]);
        let mut xc = std::mem::take(&mut self.coarse_x[lev + 1]);
        bc.iter_mut().for_each(|v| *v = 0.0);
        xc.iter_mut().for_each(|v| *v = 0.0);
        let inv = 1.0 / (1u32 << (shift[0] + shift[1] + shift[2])) as f64;
        for k in 0..nf[2] {
            for j in 0..nf[1] {
                let crow = nc[0] * ((j >> shift[1]) + nc[1] * (k >> shift[2]));
                let frow = nf[0] * (j + nf[1] * k);
                for i in 0..nf[0] {
                    bc[crow + (i >> shift[0])] += inv * res[frow + i];
                }
            }
        }
        self.work[lev] = res;
        self.vcycle(lev + 1, &bc, &mut xc);
        // Piecewise-constant prolongation.
        for k in 0..nf[2] {
            for j in 0..nf[1] {
                let crow = nc[0] * ((j >> shift[1]) + nc[1] * (k >> shift[2]));
                let frow = nf[0] * (j + nf[1] * k);
                for i in 0..nf[0] {
                    x[frow + i] += xc[crow + (i >> shift[0])];
                }
            }
        }
        self.coarse_b[lev + 1] = bc;
        self.coarse_x[lev + 1] = xc;
        for _ in 0..sweeps {
            self.levels[lev].smooth(x, b, [1, 0]);
        }
    }
}

/// Largest coarsest level that gets the 40-sweep "solve" (larger ones are only smoothed).
const COARSE_SOLVE_CELLS: usize = 4096;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn remove_mean(v: &mut [f64]) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    v.iter_mut().for_each(|x| *x -= m);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_beta(grid: &Grid, periodic: [bool; 3]) -> [Vec<f64>; 3] {
        [0, 1, 2].map(|a| {
            let d = grid.face_dims(a);
            let mut b = vec![1.0; grid.faces(a)];
            if !periodic[a] {
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            let idx = [i, j, k];
                            if idx[a] == 0 || idx[a] == d[a] - 1 {
                                b[grid.f(a, i, j, k)] = 0.0;
                            }
                        }
                    }
                }
            }
            b
        })
    }

    fn manufactured(n: usize) -> (usize, f64) {
        // A φ = b with φ = cos(πx)cos(πy)cos(πz) on the unit cube, Neumann walls.
        let grid = Grid::new([n, n, n], [1.0; 3], [0.0; 3]);
        let mut s = PoissonSolver::new(
            &grid,
            [false; 3],
            [[false; 2]; 3],
            unit_beta(&grid, [false; 3]),
            PoissonParams::default(),
        );
        let pi = std::f64::consts::PI;
        let mut exact = vec![0.0; grid.cells()];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let x = [
                        (i as f64 + 0.5) / n as f64,
                        (j as f64 + 0.5) / n as f64,
                        (k as f64 + 0.5) / n as f64,
                    ];
                    exact[grid.c(i, j, k)] =
                        (pi * x[0]).cos() * (pi * x[1]).cos() * (pi * x[2]).cos();
                }
            }
        }
        let mut b = vec![0.0; grid.cells()];
        s.levels[0].apply(&exact, &mut b);
        let mut phi = vec![0.0; grid.cells()];
        let info = s.solve(&b, &mut phi).expect("converges");
        // A warm start from the answer needs no iteration.
        let mut again = phi.clone();
        assert_eq!(s.solve(&b, &mut again).expect("converges").iterations, 0);
        remove_mean(&mut exact);
        let err = phi
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        (info.iterations, err)
    }

    #[test]
    fn the_constant_coefficient_rows_compute_the_same_operator() {
        let grid = Grid::new([12, 10, 8], [1.0, 0.8, 0.7], [0.0; 3]);
        let s = PoissonSolver::new(
            &grid,
            [false; 3],
            [[false; 2]; 3],
            unit_beta(&grid, [false; 3]),
            PoissonParams::default(),
        );
        let fast = &s.levels[0];
        assert!(
            fast.uniform_row.iter().filter(|&&u| u).count() > 40,
            "interior rows are uniform"
        );
        let mut general = fast.clone();
        general.uniform_row.iter_mut().for_each(|u| *u = false);
        let x: Vec<f64> = (0..grid.cells())
            .map(|c| ((c * 7919) % 101) as f64 / 101.0)
            .collect();
        let (mut y1, mut y2) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        fast.apply(&x, &mut y1);
        general.apply(&x, &mut y2);
        let scale = y2.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = y1
            .iter()
            .zip(&y2)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff <= 1e-13 * scale, "{diff:e} of {scale:e}");
    }

    #[test]
    fn mg_pcg_solves_the_discrete_problem_and_iterations_do_not_grow_with_the_grid() {
        let (it16, e16) = manufactured(16);
        let (it32, e32) = manufactured(32);
        let (it64, e64) = manufactured(64);
        // The discrete solution is recovered to the solver tolerance.
        assert!(
            e16 < 1e-7 && e32 < 1e-7 && e64 < 1e-7,
            "{e16:e} {e32:e} {e64:e}"
        );
        // Grid-independent convergence: 64³ needs at most 3 more iterations than 16³.
        assert!(it64 <= it16 + 3, "iterations {it16} {it32} {it64}");
        assert!(it64 <= 25, "iterations {it64}");
    }
}
