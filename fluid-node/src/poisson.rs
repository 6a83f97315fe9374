//! The ε-weighted pressure Poisson equation `∇·(β ∇φ) = s` on cell centres (β = ε on
//! faces, zero on wall faces: Neumann), solved by conjugate gradients preconditioned with
//! one geometric multigrid V-cycle (MG-PCG, Tatebe 1993): iteration counts that do not grow
//! with the grid.
//!
//! Multigrid: cell-centred, coarsening by 2 along every axis with an even count ≥ 4
//! (an axis of one cell, the quasi-2D mode, is never coarsened), coarse face coefficients
//! the mean of the fine faces they cover, restriction by averaging the children, piecewise
//! constant prolongation, red–black Gauss–Seidel smoothing (red→black before, black→red
//! after, so the V-cycle is symmetric as CG needs), and the coarsest level solved exactly by
//! a banded Cholesky factorisation where it has no periodic axis and a small band
//! ([`coarse`], decision 76; 40 double sweeps otherwise). Pure-Neumann problems are solved
//! in the space orthogonal to constants (the mean of the right-hand side and of φ is
//! removed).

use crate::grid::Grid;
use coarse::BandCholesky;
use level::Level;

mod coarse;
mod level;

/// Solver settings (faer-style parameter struct).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoissonParams {
    /// Stop when ‖r‖₂ ≤ tolerance · ‖b‖₂.
    pub tolerance: f64,
    /// Most CG iterations before the solve is called failed.
    pub max_iterations: usize,
    /// Smoothing sweeps before and after the coarse correction.
    pub sweeps: usize,
    /// Start each solve from φ extrapolated linearly in time from the last two steps
    /// (decision 69) instead of the last φ.
    pub extrapolated_guess: bool,
}

impl Default for PoissonParams {
    fn default() -> Self {
        PoissonParams {
            // Decision 68: 1e-6 (OpenFOAM's usual final tolerance for p, and the fluid
            // bench's since round 1). On the paper box it takes 4.0 iterations per step
            // against 6.0 at 1e-9, keeps continuity to 1e-7 1/s, and moves the cloud less
            // than the last bits of a reordered sum do.
            tolerance: 1e-6,
            max_iterations: 200,
            // V(2,2): measured on the 64³ cavity, 3.5 CG iterations per step against 8.3
            // with V(1,1), and 30 % less time in the pressure solve.
            sweeps: 2,
            // Decision 69: 3.1 iterations per step on the paper box at 1e-6, against 4.0.
            extrapolated_guess: true,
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
    /// The coarsest level's exact solve, where it has one ([`BandCholesky::factor`]).
    coarse_solve: Option<BandCholesky>,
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
        let mut solver = PoissonSolver {
            levels: Vec::new(),
            ratios: Vec::new(),
            params,
            singular: !dirichlet.iter().flatten().any(|&d| d),
            coarse_solve: None,
            work: Vec::new(),
            coarse_b: Vec::new(),
            coarse_x: Vec::new(),
            pre_rhs: Vec::new(),
        };
        let (levels, ratios) = Self::hierarchy(grid, periodic, dirichlet, beta);
        solver.install(levels, ratios);
        solver
    }

    /// The solver of [`PoissonSolver::new`] for a new β on the same grid and boundaries,
    /// built in place: the levels and the coarsest factorisation anew, the scratch vectors
    /// of every level kept (each solve overwrites or zeroes them before it reads them), so
    /// that an operator rebuilt at every coupling step allocates and zeroes only what it
    /// must (decision 88).
    pub fn rebuild(&mut self, grid: &Grid, beta: [Vec<f64>; 3]) {
        let (periodic, dirichlet) = (self.levels[0].periodic, self.levels[0].dirichlet);
        let (levels, ratios) = Self::hierarchy(grid, periodic, dirichlet, beta);
        self.install(levels, ratios);
    }

    /// Take `levels` (finest first) and their `ratios`: factor the coarsest, and size the
    /// scratch vectors to the levels unless they already are.
    fn install(&mut self, levels: Vec<Level>, ratios: Vec<[usize; 3]>) {
        let sized = self.work.len() == levels.len()
            && self
                .work
                .iter()
                .zip(&levels)
                .all(|(w, l)| w.len() == l.cells());
        if !sized {
            self.work = levels.iter().map(|l| vec![0.0; l.cells()]).collect();
            self.coarse_b = self.work.clone();
            self.coarse_x = self.work.clone();
            self.pre_rhs = vec![0.0; levels[0].cells()];
        }
        self.coarse_solve = levels
            .last()
            .and_then(|coarsest| BandCholesky::factor(coarsest, self.singular));
        self.levels = levels;
        self.ratios = ratios;
    }

    /// The multigrid levels for β, finest first, and the coarsening ratio between each
    /// level and the next.
    fn hierarchy(
        grid: &Grid,
        periodic: [bool; 3],
        dirichlet: [[bool; 2]; 3],
        beta: [Vec<f64>; 3],
    ) -> (Vec<Level>, Vec<[usize; 3]>) {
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
        (levels, ratios)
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
            if let Some(direct) = &self.coarse_solve {
                // Exact, symmetric, and cheaper than the sweeps below (decision 76).
                direct.solve(b, x);
                return;
            }
            // Without the factorisation (a periodic axis, or too wide a band), a small
            // coarsest level is solved well by many sweeps; a large one (a grid whose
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

    /// A solver rebuilt in place for a new β is the solver built anew for it: the same
    /// levels (diagonals, face coefficients, uniform rows) and the same solve to the bit,
    /// closed (singular), with fixed-pressure faces on three axes, and periodic along y with
    /// a fixed-pressure top; and the
    /// finest level's face coefficients are β/h² inside and zero on the boundary faces of
    /// a non-periodic axis (the layers zeroed row by row).
    #[test]
    fn a_solver_rebuilt_in_place_is_the_solver_built_anew() {
        let grid = Grid::new([12, 10, 9], [0.12, 0.1, 0.09], [0.0; 3]);
        // A fixed-pressure face carries its ε (here a weight), a wall none.
        let beta_of = |periodic: [bool; 3], dirichlet: [[bool; 2]; 3], seed: f64| {
            let mut b = unit_beta(&grid, periodic);
            for (a, b) in b.iter_mut().enumerate() {
                let d = grid.face_dims(a);
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            // A periodic axis' last face is its first: the same β.
                            let mut at = [i, j, k];
                            if periodic[a] && at[a] == grid.n[a] {
                                at[a] = 0;
                            }
                            let g = grid.f(a, at[0], at[1], at[2]) as f64;
                            let w = 0.4 + 0.6 * (0.37 * g + seed * (a + 1) as f64).sin().abs();
                            let f = grid.f(a, i, j, k);
                            let side = [at[a] == 0, at[a] == grid.n[a]];
                            let fixed = (0..2).any(|s| side[s] && dirichlet[a][s]);
                            b[f] = if fixed { w } else { b[f] * w };
                        }
                    }
                }
            }
            b
        };
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // Mean-free, so that the closed box's singular system has a solution.
        let mut rhs: Vec<f64> = (0..grid.cells()).map(|c| (0.11 * c as f64).cos()).collect();
        remove_mean(&mut rhs);
        for (periodic, dirichlet) in [
            ([false; 3], [[false; 2]; 3]),
            ([false; 3], [[false, true], [true, false], [false, true]]),
            (
                [false, true, false],
                [[false; 2], [false; 2], [false, true]],
            ),
        ] {
            let params = PoissonParams::default();
            let built = |seed| {
                let beta = beta_of(periodic, dirichlet, seed);
                PoissonSolver::new(&grid, periodic, dirichlet, beta, params)
            };
            let mut rebuilt = built(0.3);
            let mut phi = vec![0.0; grid.cells()];
            rebuilt.solve(&rhs, &mut phi).expect("converges");
            rebuilt.rebuild(&grid, beta_of(periodic, dirichlet, 1.7));
            let mut anew = built(1.7);
            let what = format!("periodic {periodic:?}, dirichlet {dirichlet:?}");
            assert_eq!(rebuilt.depth(), anew.depth(), "{what}");
            assert!(rebuilt.depth() > 2, "{what}");
            for (l, (a, b)) in rebuilt.levels.iter().zip(&anew.levels).enumerate() {
                assert_eq!(bits(&a.diag), bits(&b.diag), "{what}, level {l}");
                assert_eq!(bits(&a.inv_diag), bits(&b.inv_diag), "{what}, level {l}");
                for ax in 0..3 {
                    assert_eq!(bits(&a.coef[ax]), bits(&b.coef[ax]), "{what}, level {l}");
                }
                assert_eq!(a.uniform_row, b.uniform_row, "{what}, level {l}");
            }
            assert_eq!(
                rebuilt.coarse_solve.is_some(),
                anew.coarse_solve.is_some(),
                "{what}"
            );
            let (mut x, mut y) = (vec![0.0; grid.cells()], vec![0.0; grid.cells()]);
            let (ia, ib) = (rebuilt.solve(&rhs, &mut x), anew.solve(&rhs, &mut y));
            let (ia, ib) = (ia.expect("converges"), ib.expect("converges"));
            assert!(
                ia.iterations > 2 && ia.iterations == ib.iterations,
                "{what}"
            );
            assert_eq!(bits(&x), bits(&y), "{what}");
            // The finest level's face coefficients, face by face, from their definition.
            let fine = &anew.levels[0];
            for ax in 0..3 {
                let d = grid.face_dims(ax);
                let h2 = grid.h[ax] * grid.h[ax];
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            let f = grid.f(ax, i, j, k);
                            let ia = [i, j, k][ax];
                            let boundary = !periodic[ax] && (ia == 0 || ia == grid.n[ax]);
                            let want = if boundary { 0.0 } else { fine.beta[ax][f] / h2 };
                            assert_eq!(
                                fine.coef[ax][f].to_bits(),
                                want.to_bits(),
                                "{what}, axis {ax}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// The solver of β = 1 in a closed box (walls on every side, no fixed pressure).
    fn closed_unit_solver(grid: &Grid) -> PoissonSolver {
        PoissonSolver::new(
            grid,
            [false; 3],
            [[false; 2]; 3],
            unit_beta(grid, [false; 3]),
            PoissonParams::default(),
        )
    }

    fn manufactured(n: usize) -> (usize, f64) {
        let (it, err, _) = manufactured_on([n, n, n]);
        (it, err)
    }

    /// A φ = b with φ = cos(πx)cos(πy)cos(πz) on the unit box of `dims` cells, Neumann
    /// walls: (iterations, largest error against the discrete solution, levels).
    fn manufactured_on(dims: [usize; 3]) -> (usize, f64, usize) {
        let grid = Grid::new(dims, [1.0; 3], [0.0; 3]);
        let mut s = closed_unit_solver(&grid);
        let pi = std::f64::consts::PI;
        let mut exact = vec![0.0; grid.cells()];
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let x = [
                        (i as f64 + 0.5) / dims[0] as f64,
                        (j as f64 + 0.5) / dims[1] as f64,
                        (k as f64 + 0.5) / dims[2] as f64,
                    ];
                    // A one-cell axis carries no variation (its cos would vanish there).
                    let wave = |b: usize| if dims[b] == 1 { 1.0 } else { (pi * x[b]).cos() };
                    exact[grid.c(i, j, k)] = wave(0) * wave(1) * wave(2);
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
        (info.iterations, err, s.depth())
    }

    /// Odd axes coarsen too (⌈n/2⌉, the last coarse cell one fine cell) on levels above
    /// `ODD_COARSEN_CELLS`: the quasi-2D paper grid 41 × 1 × 41 and the 15 × 15 × 25 of the
    /// 6 mm scenes' second level had one level before (41 × 1 × 41: 7 CG iterations of 80
    /// sweeps each). The discrete solution is still reached to the tolerance, in about the
    /// iterations a halvable grid takes (32³: `mg_pcg_…`, at most 25).
    #[test]
    fn odd_grids_coarsen_and_converge_as_even_ones_do() {
        for dims in [[41, 1, 41], [15, 15, 25], [25, 21, 33]] {
            let (it, err, depth) = manufactured_on(dims);
            eprintln!("{dims:?}: {it} iterations, {depth} levels, error {err:e}");
            assert!(depth >= 2, "{dims:?}: {depth} levels");
            assert!(err < 1e-6, "{dims:?}: error {err:e}");
            assert!(it <= 15, "{dims:?}: {it} iterations");
        }
        // A periodic odd axis and a fixed-pressure face at an odd axis' end: the coarse
        // end faces map onto the fine end faces (equal at both ends when periodic), and
        // CG around the V-cycle still converges on a variable β (a preconditioner that
        // was not symmetric positive definite would stall it).
        let grid = Grid::new([25, 9, 21], [1.0, 0.4, 0.9], [0.0; 3]);
        let periodic = [true, false, false];
        let mut beta = unit_beta(&grid, periodic);
        for (a, b) in beta.iter_mut().enumerate() {
            for (f, v) in b.iter_mut().enumerate() {
                if *v != 0.0 {
                    *v = 0.4 + 0.6 * (((f * 7919 + a * 31) % 97) as f64 / 97.0);
                }
            }
        }
        // Periodic faces equal at both ends of x: face n copies face 0 along each row.
        let d = grid.face_dims(0);
        for row in 0..d[1] * d[2] {
            beta[0][row * d[0] + d[0] - 1] = beta[0][row * d[0]];
        }
        let mut dirichlet = [[false; 2]; 3];
        dirichlet[2][1] = true;
        // The top faces hold φ = 0: they carry a β (the face's ε), where a wall has none.
        let top = grid.face_dims(2)[0] * grid.face_dims(2)[1] * grid.n[2];
        beta[2][top..].iter_mut().for_each(|v| *v = 0.7);
        let mut s = PoissonSolver::new(&grid, periodic, dirichlet, beta, PoissonParams::default());
        assert!(s.depth() >= 3, "{} levels", s.depth());
        let exact: Vec<f64> = (0..grid.cells())
            .map(|c| ((c * 4409) % 113) as f64 / 113.0 - 0.5)
            .collect();
        let mut b = vec![0.0; grid.cells()];
        s.levels[0].apply(&exact, &mut b);
        let mut phi = vec![0.0; grid.cells()];
        let info = s.solve(&b, &mut phi).expect("converges");
        // The residual recomputed from φ, not the solver's own account of it.
        let mut aphi = vec![0.0; grid.cells()];
        s.levels[0].apply(&phi, &mut aphi);
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let r: Vec<f64> = b.iter().zip(&aphi).map(|(b, a)| b - a).collect();
        let rel = norm(&r) / norm(&b);
        assert!(
            info.iterations <= 20 && rel <= PoissonParams::default().tolerance,
            "{} iterations, relative residual {rel:e}",
            info.iterations
        );
        // Levels at or below the threshold keep their hierarchy: the paper box's ends at
        // 3 x 3 x 5, the wet dump's at 5 x 5 x 17.
        for (dims, levels) in [([24, 24, 40], 4), ([10, 10, 34], 2)] {
            let grid = Grid::new(dims, [1.0; 3], [0.0; 3]);
            assert_eq!(closed_unit_solver(&grid).depth(), levels, "{dims:?}");
        }
    }

    #[test]
    fn the_constant_coefficient_rows_compute_the_same_operator() {
        let grid = Grid::new([12, 10, 8], [1.0, 0.8, 0.7], [0.0; 3]);
        let s = closed_unit_solver(&grid);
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
