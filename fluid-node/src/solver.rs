//! Projection method for the volume-averaged equations (MODEL.md §2, paper eqs. 32–33):
//!
//! ```text
//!   ∂ε/∂t + ∇·(ε u) = 0
//!   ∂u/∂t + (u·∇)u = −∇φ + ν ∇²u + g_b + S/ε − D u        (φ = p'/ρ)
//! ```
//!
//! with `u` the interstitial velocity on the MAC faces, `p'` the pressure departure from
//! hydrostatic (so gravity balances exactly and still water stays still), `S` the momentum
//! source per unit fluid mass from the particles, `D` an optional per-face linear drag
//! coefficient treated implicitly, and `g_b` a uniform body force (driven channels). The
//! pressure term is the common CFD-DEM form `ε ∇p` divided by ε (Anderson–Jackson "set II"),
//! see `docs/fluid-model.md`; the viscous term keeps ν∇²u (exact for uniform ε).
//!
//! One step (Chorin 1968 projection): `u* = uⁿ + Δt(−A + ν∇²uⁿ + g_b + S/ε)` with the
//! advection `A` by Adams–Bashforth 2, then `∇·(ε∇φ) = (∇·(ε u*) + ∂ε/∂t)/Δt` by MG-PCG,
//! then `uⁿ⁺¹ = u* − Δt ∇φ`. Discrete continuity `∇·(ε uⁿ⁺¹) + ∂ε/∂t = 0` holds to the
//! solver tolerance.

use crate::bc::{Bc, Boundaries};
use crate::grid::Grid;
use crate::poisson::{PoissonInfo, PoissonSolver};
use rayon::prelude::*;

mod config;
mod limits;
mod momentum;
mod skew;
mod state;

pub use config::{Advection, FluidConfig, FluidError};
pub use state::SolverState;

/// Fluid state and solver.
#[derive(Debug, Clone)]
pub struct FluidSolver {
    /// The configuration.
    pub cfg: FluidConfig,
    /// Face velocities, one array per component (grid face order).
    pub u: [Vec<f64>; 3],
    /// Kinematic pressure departure φ = p'/ρ at cell centres (m²/s²).
    pub phi: Vec<f64>,
    /// Void fraction ε per cell.
    pub eps: Vec<f64>,
    /// ∂ε/∂t per cell (1/s), from the particle side.
    pub deps_dt: Vec<f64>,
    /// Momentum source per unit fluid mass on the faces (m/s²).
    pub source: [Vec<f64>; 3],
    /// Linear drag coefficient per face (1/s), implicit.
    pub drag: [Vec<f64>; 3],
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    eps_face: [Vec<f64>; 3],
    poisson: PoissonSolver,
    /// The step the pressure operator's drag factors were built for (None: built without).
    poisson_drag_dt: Option<f64>,
    /// The face coefficients of a void fraction set since the operator was last built: the
    /// next step builds it from them (decision 84), once, with or without its drag.
    pending_beta: Option<[Vec<f64>; 3]>,
    /// Pressure operators built so far (tests count them).
    pressure_builds: u64,
    adv_prev: Option<[Vec<f64>; 3]>,
    /// The step that `adv_prev` was taken with (for the variable-step AB2 weights).
    dt_prev: f64,
    /// φ of the step before the last (None before the first step), for the pressure
    /// solve's extrapolated first guess.
    phi_prev: Option<Vec<f64>>,
    /// Pressure iterations of the last step.
    pub last_pressure: PoissonInfo,
    /// Wall time per stage, summed over the run.
    pub timings: StageTimes,
}

/// Wall time per stage of the fluid step.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageTimes {
    /// Advection, diffusion and sources (the predictor).
    pub momentum: std::time::Duration,
    /// The pressure solve.
    pub pressure: std::time::Duration,
    /// Divergence, correction and checks.
    pub projection: std::time::Duration,
}

impl StageTimes {
    /// The three stages together.
    pub fn total(&self) -> std::time::Duration {
        self.momentum + self.pressure + self.projection
    }

    /// "momentum 1.23 s, pressure 4.56 s, projection 0.78 s".
    pub fn summary(&self) -> String {
        format!(
            "momentum {:.2} s, pressure {:.2} s, projection {:.2} s",
            self.momentum.as_secs_f64(),
            self.pressure.as_secs_f64(),
            self.projection.as_secs_f64()
        )
    }
}

impl FluidSolver {
    /// A fluid at rest with uniform ε = 1.
    pub fn new(cfg: FluidConfig) -> Result<Self, FluidError> {
        let g = cfg.grid;
        if g.n.contains(&0) {
            return Err(FluidError::Input(format!(
                "grid has zero cells: n = {:?}",
                g.n
            )));
        }
        if !(g.h.iter().all(|h| h.is_finite() && *h > 0.0)) {
            return Err(FluidError::Input(format!(
                "cell sizes must be > 0: h = {:?}",
                g.h
            )));
        }
        if !(cfg.viscosity.is_finite() && cfg.viscosity > 0.0) {
            return Err(FluidError::Input(format!(
                "viscosity is {}; must be a finite number > 0",
                cfg.viscosity
            )));
        }
        if !(cfg.cfl > 0.0 && cfg.cfl <= 1.0) {
            return Err(FluidError::Input(format!(
                "cfl is {}; must be in (0, 1]",
                cfg.cfl
            )));
        }
        cfg.boundaries.validate().map_err(FluidError::Input)?;
        let n = g.cells();
        let periodic = [0, 1, 2].map(|a| cfg.boundaries.periodic(a));
        let (eps_face, beta) = face_coefficients(&g, &cfg.boundaries, &vec![1.0; n]);
        let s = FluidSolver {
            u: [0, 1, 2].map(|a| vec![0.0; g.faces(a)]),
            phi: vec![0.0; n],
            eps: vec![1.0; n],
            deps_dt: vec![0.0; n],
            source: [0, 1, 2].map(|a| vec![0.0; g.faces(a)]),
            drag: [0, 1, 2].map(|a| vec![0.0; g.faces(a)]),
            time: 0.0,
            steps: 0,
            eps_face,
            poisson: PoissonSolver::new(
                &g,
                periodic,
                cfg.boundaries.dirichlet(),
                beta,
                cfg.poisson,
            ),
            poisson_drag_dt: None,
            pending_beta: None,
            pressure_builds: 1,
            adv_prev: None,
            phi_prev: None,
            dt_prev: 0.0,
            last_pressure: PoissonInfo {
                iterations: 0,
                relative_residual: 0.0,
            },
            timings: StageTimes::default(),
            cfg,
        };
        let mut s = s;
        let mut u = std::mem::take(&mut s.u);
        s.set_open_boundary_faces(&mut u);
        s.u = u;
        Ok(s)
    }

    /// Set ε per cell (0 < ε ≤ 1) and rebuild the pressure operator.
    pub fn set_void_fraction(&mut self, eps: Vec<f64>) -> Result<(), FluidError> {
        let g = self.cfg.grid;
        if eps.len() != g.cells() {
            return Err(FluidError::Input(format!(
                "void fraction has {} values for {} cells",
                eps.len(),
                g.cells()
            )));
        }
        if let Some((c, e)) = eps
            .iter()
            .enumerate()
            .find(|(_, e)| !(**e > 0.0 && **e <= 1.0))
        {
            return Err(FluidError::Input(format!(
                "void fraction {e} in cell {c} is outside (0, 1]"
            )));
        }
        self.eps = eps;
        // The faces' ε now (the coupling scales the drag by it); the operator at the next
        // step, which builds it with its drag factors when the particles send drag: built
        // here as well, it was built twice per coupling step, the first time for nothing.
        let (eps_face, beta) = face_coefficients(&self.cfg.grid, &self.cfg.boundaries, &self.eps);
        self.eps_face = eps_face;
        self.pending_beta = Some(beta);
        self.poisson_drag_dt = None;
        Ok(())
    }

    /// Build the pressure operator `∇·(ε r ∇φ)` with r = 1/(1 + Δt D) on every face when a
    /// drag step `dt` is given (r = 1 without), so the correction `u −= Δt r ∇φ` matches
    /// the implicit drag of the predictor: the steady state then satisfies
    /// `D u = … − ∇φ` exactly (the consistent projection of drag-dominated flows, as the
    /// `rAU` of OpenFOAM/CFDEMcoupling's pressure equation).
    fn rebuild_pressure_operator(&mut self, dt: Option<f64>) {
        let g = self.cfg.grid;
        let (eps_face, mut beta) = match self.pending_beta.take() {
            Some(beta) => (std::mem::take(&mut self.eps_face), beta),
            None => face_coefficients(&g, &self.cfg.boundaries, &self.eps),
        };
        if let Some(dt) = dt {
            for (b, d) in beta.iter_mut().zip(&self.drag) {
                for (b, d) in b.iter_mut().zip(d) {
                    *b /= 1.0 + dt * d;
                }
            }
        }
        self.eps_face = eps_face;
        self.poisson.rebuild(&g, beta);
        self.poisson_drag_dt = dt;
        self.pressure_builds += 1;
    }

    /// Cells on the low and high side of face `idx` normal to `a` (wrapping when periodic).
    fn face_cells(&self, a: usize, idx: [usize; 3]) -> (Option<usize>, Option<usize>) {
        face_cells(&self.cfg.grid, &self.cfg.boundaries, a, idx)
    }

    /// Gradient of the pressure departure p′ = ρφ on every face (Pa/m), one array per axis:
    /// centred differences between the two cells of a face; zero on walls and inflow faces,
    /// the half-cell difference to φ = 0 on outflow faces.
    ///
    /// Row by row: a row's faces with both cells in the grid (every face of a row along
    /// `a` but its two ends; the whole row, or none, across it) take the difference of
    /// two cells one stride apart; the rest ask [`FluidSolver::boundary_gradient`].
    pub fn pressure_gradient(&self, density: f64) -> [Vec<f64>; 3] {
        let g = self.cfg.grid;
        [0, 1, 2].map(|a| {
            let d = g.face_dims(a);
            let inv_h = 1.0 / g.h[a];
            let mut out = vec![0.0; g.faces(a)];
            let cell_stride = [1, g.n[0], g.n[0] * g.n[1]][a];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    let row = g.f(a, 0, j, k);
                    let out = &mut out[row..row + d[0]];
                    let inner = match a {
                        0 => 1..g.n[0],
                        1 if 0 < j && j < g.n[1] => 0..d[0],
                        2 if 0 < k && k < g.n[2] => 0..d[0],
                        _ => 0..0,
                    };
                    if !inner.is_empty() {
                        let first = g.c(0, j, k);
                        for i in inner.clone() {
                            let hi = first + i;
                            out[i] =
                                density * ((self.phi[hi] - self.phi[hi - cell_stride]) * inv_h);
                        }
                    }
                    for (i, o) in out.iter_mut().enumerate() {
                        if !inner.contains(&i) {
                            *o = density * self.boundary_gradient(a, [i, j, k], inv_h);
                        }
                    }
                }
            }
            out
        })
    }

    /// ∂φ/∂x_a on a face at the boundary of the grid (`idx`, normal to `a`): across a
    /// periodic boundary the difference of its two cells, on an outflow face the
    /// half-cell difference to φ = 0, else (walls, inflow) zero.
    fn boundary_gradient(&self, a: usize, idx: [usize; 3], inv_h: f64) -> f64 {
        match self.face_cells(a, idx) {
            (Some(lo), Some(hi)) => (self.phi[hi] - self.phi[lo]) * inv_h,
            (Some(lo), None) if matches!(self.cfg.boundaries.0[a][1], Bc::Outflow) => {
                -self.phi[lo] * 2.0 * inv_h
            }
            (None, Some(hi)) if matches!(self.cfg.boundaries.0[a][0], Bc::Outflow) => {
                self.phi[hi] * 2.0 * inv_h
            }
            _ => 0.0,
        }
    }

    /// Void fraction on the faces normal to axis `a` (the mean of the two cells).
    pub fn face_void_fraction(&self, a: usize) -> &[f64] {
        &self.eps_face[a]
    }

    /// Advance one step; returns the step taken.
    pub fn step(&mut self) -> Result<f64, FluidError> {
        let dt = self.next_dt()?;
        self.step_by(dt)
    }

    /// Advance one step of `dt` (the caller keeps it within [`Self::stable_dt`]).
    pub fn step_by(&mut self, dt: f64) -> Result<f64, FluidError> {
        let has_drag = self.drag.iter().any(|d| d.iter().any(|&x| x != 0.0));
        // A new ε (pending) has left `poisson_drag_dt` at None.
        let pending = self.pending_beta.is_some();
        match (has_drag, self.poisson_drag_dt) {
            (true, Some(built)) if built == dt => {}
            (true, _) => self.rebuild_pressure_operator(Some(dt)),
            (false, Some(_)) => self.rebuild_pressure_operator(None),
            (false, None) if pending => self.rebuild_pressure_operator(None),
            (false, None) => {}
        }
        let t0 = std::time::Instant::now();
        let dt_last = self.dt_prev;
        let g = self.cfg.grid;
        // Advection terms now, Adams–Bashforth 2 with the previous ones.
        let skew = self.cfg.advection == Advection::Central;
        let (mut adv0, lap0) = self.momentum_terms(0, !skew);
        let (mut adv1, lap1) = self.momentum_terms(1, !skew);
        let (mut adv2, lap2) = self.momentum_terms(2, !skew);
        if skew {
            let m = self.mass_fluxes();
            adv0 = self.skew_advection(0, &m);
            adv1 = self.skew_advection(1, &m);
            adv2 = self.skew_advection(2, &m);
        }
        let adv: [Vec<f64>; 3] = [adv0, adv1, adv2];
        // Adams–Bashforth 2 for a step dt after one of dt_prev: the weights 1 + r/2 and
        // −r/2, r = dt/dt_prev (1.5 and −0.5 for equal steps).
        let r = if self.dt_prev > 0.0 {
            dt / self.dt_prev
        } else {
            1.0
        };
        let (w_now, w_prev) = (1.0 + 0.5 * r, -0.5 * r);
        let lap: [Vec<f64>; 3] = [lap0, lap1, lap2];
        let mut ustar = self.u.clone();
        for (a, comp) in ustar.iter_mut().enumerate() {
            if g.n[a] == 1 && !self.cfg.boundaries.periodic(a) {
                continue; // no interior faces normal to a one-cell axis
            }
            let this = &*self;
            let (adv_a, lap_a) = (&adv[a], &lap[a]);
            let prev = self.adv_prev.as_ref().map(|p| &p[a]);
            let (ua, src, ef, drag) = (
                &self.u[a],
                &self.source[a],
                &self.eps_face[a],
                &self.drag[a],
            );
            let nu = self.cfg.viscosity;
            let body = self.cfg.body_force[a];
            let d = g.face_dims(a);
            let periodic_a = this.cfg.boundaries.periodic(a);
            let plane = d[0] * d[1];
            let rows = momentum::RowRanges::new(g.n, periodic_a, [true; 3]);
            comp.par_chunks_mut(plane).enumerate().for_each(|(k, out)| {
                for j in 0..d[1] {
                    if !rows.row_updated(a, j, k) {
                        continue;
                    }
                    for i in rows.updated(a) {
                        let f = i + d[0] * (j + d[1] * k);
                        let a_now = adv_a[f];
                        let a_ab = match prev {
                            Some(p) => w_now * a_now + w_prev * p[f],
                            None => a_now,
                        };
                        let rhs = -a_ab + nu * lap_a[f] + body + src[f] / ef[f];
                        out[i + d[0] * j] = (ua[f] + dt * rhs) / (1.0 + dt * drag[f]);
                    }
                }
            });
            if self.cfg.boundaries.periodic(a) {
                self.sync_periodic(comp, a);
            }
        }
        self.adv_prev = Some(adv);
        self.dt_prev = dt;
        self.set_open_boundary_faces(&mut ustar);

        let t1 = std::time::Instant::now();
        // Projection: A φ = −(∇·(ε u*) + ∂ε/∂t)/Δt with A = −∇·ε∇.
        let mut rhs = self.divergence(&ustar);
        for (r, de) in rhs.iter_mut().zip(&self.deps_dt) {
            *r = -(*r + de) / dt;
        }
        let mut phi = std::mem::take(&mut self.phi);
        if self.cfg.poisson.extrapolated_guess {
            self.extrapolate_pressure(&mut phi, dt, dt_last);
        }
        let t2 = std::time::Instant::now();
        let info = self.poisson.solve(&rhs, &mut phi)?;
        self.last_pressure = info;
        let t3 = std::time::Instant::now();
        let mut finite = true;
        for (a, comp) in ustar.iter_mut().enumerate() {
            let d = g.face_dims(a);
            let n = g.n;
            let cell_stride = [1, n[0], n[0] * n[1]][a];
            let inv_h = 1.0 / g.h[a];
            let this = &*self;
            let phi = &phi;
            let plane = d[0] * d[1];
            finite &= comp
                .par_chunks_mut(plane)
                .enumerate()
                .map(|(k, out)| {
                    let mut ok = true;
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            let u = &mut out[i + d[0] * j];
                            let f = i + d[0] * (j + d[1] * k);
                            let idx = [i, j, k];
                            // Δt r with r = 1/(1 + Δt D): the correction the operator was built for.
                            let dtr = if has_drag {
                                dt / (1.0 + dt * this.drag[a][f])
                            } else {
                                dt
                            };
                            if idx[a] > 0 && idx[a] < n[a] {
                                // Interior face: the cells on both sides are one stride apart
                                // (every index is a cell index here).
                                let hi = g.c(i, j, k);
                                *u -= dtr * (phi[hi] - phi[hi - cell_stride]) * inv_h;
                            } else {
                                match this.face_cells(a, idx) {
                                    (Some(lo), Some(hi)) => *u -= dtr * (phi[hi] - phi[lo]) * inv_h,
                                    // Fixed-pressure face half a cell from the centre: φ = 0 there.
                                    (Some(lo), None)
                                        if matches!(this.cfg.boundaries.0[a][1], Bc::Outflow) =>
                                    {
                                        *u -= dtr * (0.0 - phi[lo]) * 2.0 * inv_h
                                    }
                                    (None, Some(hi))
                                        if matches!(this.cfg.boundaries.0[a][0], Bc::Outflow) =>
                                    {
                                        *u -= dtr * (phi[hi] - 0.0) * 2.0 * inv_h
                                    }
                                    _ => {}
                                }
                            }
                            ok &= u.is_finite();
                        }
                    }
                    ok
                })
                .reduce(|| true, |x, y| x & y);
        }
        self.phi = phi;
        if !finite {
            return Err(self.non_finite(&ustar, dt));
        }
        self.u = ustar;
        self.time += dt;
        self.steps += 1;
        self.timings.momentum += t1 - t0;
        self.timings.pressure += t3 - t2;
        self.timings.projection += (t2 - t1) + t3.elapsed();
        Ok(dt)
    }

    /// The pressure solve's first guess: φ extrapolated linearly in time from the last two
    /// steps, `φⁿ + (Δt/Δtⁿ⁻¹)(φⁿ − φⁿ⁻¹)`, the simplest of the guesses built from earlier
    /// solutions (Fischer 1998, Comput. Methods Appl. Mech. Engrg. 163:193). The solve still
    /// stops at the same relative residual; on the paper box it takes 3.1 iterations per step
    /// instead of 4.0 at 1e-6 (decision 69; `fluid.pressure_guess = "extrapolated"`). `phi`
    /// holds φⁿ on entry and the guess on return; φⁿ is kept as the next step's φⁿ⁻¹.
    fn extrapolate_pressure(&mut self, phi: &mut [f64], dt: f64, dt_last: f64) {
        match self.phi_prev.as_mut() {
            Some(prev) if prev.len() == phi.len() && dt_last > 0.0 => {
                let r = dt / dt_last;
                for (x, q) in phi.iter_mut().zip(prev.iter_mut()) {
                    let now = *x;
                    *x = now + r * (now - *q);
                    *q = now;
                }
            }
            _ => self.phi_prev = Some(phi.to_vec()),
        }
    }

    /// Normal velocity on inflow faces (the prescribed value) and outflow faces (that of the
    /// adjacent interior face: zero normal gradient, before the pressure correction).
    fn set_open_boundary_faces(&self, u: &mut [Vec<f64>; 3]) {
        let g = self.cfg.grid;
        for (a, comp) in u.iter_mut().enumerate() {
            let d = g.face_dims(a);
            for side in 0..2 {
                let bc = self.cfg.boundaries.0[a][side];
                if !matches!(bc, Bc::Inflow { .. } | Bc::Outflow) {
                    continue;
                }
                let (ia, inner) = if side == 0 {
                    (0, 1)
                } else {
                    (g.n[a], g.n[a] - 1)
                };
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            let mut idx = [i, j, k];
                            if idx[a] != ia {
                                continue;
                            }
                            let f = g.f(a, idx[0], idx[1], idx[2]);
                            comp[f] = match bc {
                                Bc::Inflow { velocity } => velocity[a],
                                _ => {
                                    idx[a] = inner;
                                    comp[g.f(a, idx[0], idx[1], idx[2])]
                                }
                            };
                        }
                    }
                }
            }
        }
    }

    fn sync_periodic(&self, comp: &mut [f64], a: usize) {
        let g = self.cfg.grid;
        let d = g.face_dims(a);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let idx = [i, j, k];
                    if idx[a] == g.n[a] {
                        let mut z = idx;
                        z[a] = 0;
                        comp[g.f(a, i, j, k)] = comp[g.f(a, z[0], z[1], z[2])];
                    }
                }
            }
        }
    }

    /// `∇·(ε u)` per cell for face velocities `u`.
    pub fn divergence(&self, u: &[Vec<f64>; 3]) -> Vec<f64> {
        let g = self.cfg.grid;
        let mut div = vec![0.0; g.cells()];
        let [n0, n1, _] = g.n;
        // Row by row: the faces of cell (i, j, k) along each axis at fixed offsets.
        div.par_chunks_mut(n0 * n1)
            .enumerate()
            .for_each(|(k, plane)| {
                for j in 0..n1 {
                    let rows = [0, 1, 2].map(|a| {
                        let d = g.face_dims(a);
                        let lo = d[0] * (j + d[1] * k);
                        let mut hi = [j, k];
                        if a > 0 {
                            hi[a - 1] += 1;
                        }
                        (lo, d[0] * (hi[0] + d[1] * hi[1]))
                    });
                    for (i, out) in plane[n0 * j..n0 * (j + 1)].iter_mut().enumerate() {
                        let mut s = 0.0;
                        for (a, &(lo, hi)) in rows.iter().enumerate() {
                            let (fl, fh) = (lo + i, hi + i + usize::from(a == 0));
                            let (e, ua) = (&self.eps_face[a], &u[a]);
                            s += (e[fh] * ua[fh] - e[fl] * ua[fl]) / g.h[a];
                        }
                        *out = s;
                    }
                }
            });
        div
    }

    /// Largest |∇·(ε u) + ∂ε/∂t| over the cells (1/s).
    pub fn max_continuity_error(&self) -> f64 {
        self.divergence(&self.u)
            .iter()
            .zip(&self.deps_dt)
            .map(|(d, e)| (d + e).abs())
            .fold(0.0, f64::max)
    }

    /// Velocity component `a` at the centre of cell (i, j, k) (mean of its two faces).
    pub fn centre_velocity(&self, a: usize, i: usize, j: usize, k: usize) -> f64 {
        let g = self.cfg.grid;
        let mut hi = [i, j, k];
        hi[a] += 1;
        0.5 * (self.u[a][g.f(a, i, j, k)] + self.u[a][g.f(a, hi[0], hi[1], hi[2])])
    }

    /// Kinetic energy per unit mass integrated over the domain, `½ Σ ε u² ΔV` on faces.
    pub fn kinetic_energy(&self) -> f64 {
        let g = self.cfg.grid;
        let mut e = 0.0;
        for a in 0..3 {
            for (f, v) in self.u[a].iter().enumerate() {
                e += 0.5 * self.eps_face[a][f] * v * v;
            }
            // Periodic duplicates counted once.
            if self.cfg.boundaries.periodic(a) {
                let d = g.face_dims(a);
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        for i in 0..d[0] {
                            if [i, j, k][a] == g.n[a] {
                                let f = g.f(a, i, j, k);
                                e -= 0.5 * self.eps_face[a][f] * self.u[a][f].powi(2);
                            }
                        }
                    }
                }
            }
        }
        e * g.cell_volume()
    }
}

/// Cells on the low and high side of face `idx` normal to `a` (wrapping when periodic).
fn face_cells(
    g: &Grid,
    bcs: &Boundaries,
    a: usize,
    idx: [usize; 3],
) -> (Option<usize>, Option<usize>) {
    let n = g.n[a];
    let periodic = bcs.periodic(a);
    let cell = |ia: usize| {
        let mut c = idx;
        c[a] = ia;
        g.c(c[0], c[1], c[2])
    };
    let lo = if idx[a] > 0 {
        Some(cell(idx[a] - 1))
    } else if periodic {
        Some(cell(n - 1))
    } else {
        None
    };
    let hi = if idx[a] < n {
        Some(cell(idx[a]))
    } else if periodic {
        Some(cell(0))
    } else {
        None
    };
    (lo, hi)
}

/// ε on every face (mean of the two cells; the inner cell at a wall) and the Poisson
/// coefficient β (ε on interior and periodic faces, 0 on walls).
fn face_coefficients(g: &Grid, bcs: &Boundaries, eps: &[f64]) -> ([Vec<f64>; 3], [Vec<f64>; 3]) {
    let mut eps_face: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut beta: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for a in 0..3 {
        let d = g.face_dims(a);
        let mut ef = vec![0.0; g.faces(a)];
        let mut bf = vec![0.0; g.faces(a)];
        let cell_stride = [1, g.n[0], g.n[0] * g.n[1]][a];
        for k in 0..d[2] {
            for j in 0..d[1] {
                // The interior faces of the row, whose two cells are one stride apart: all of
                // them across a (when the row is inside along a), faces 1..n₀−1 along x. Row
                // by row over contiguous cells; the rest face by face below.
                let ia_row = [0, j, k][a];
                let interior = if a == 0 {
                    1..g.n[0]
                } else if ia_row > 0 && ia_row < g.n[a] {
                    0..d[0]
                } else {
                    0..0
                };
                if !interior.is_empty() {
                    let (i0, len) = (interior.start, interior.len());
                    let (f0, h0) = (g.f(a, i0, j, k), g.c(i0, j, k));
                    let (lo, hi) = (&eps[h0 - cell_stride..][..len], &eps[h0..][..len]);
                    for ((e, b), (l, h)) in ef[f0..][..len]
                        .iter_mut()
                        .zip(&mut bf[f0..][..len])
                        .zip(lo.iter().zip(hi))
                    {
                        let m = 0.5 * (l + h);
                        *e = m;
                        *b = m;
                    }
                }
                for i in 0..d[0] {
                    if interior.contains(&i) {
                        continue;
                    }
                    let f = g.f(a, i, j, k);
                    let (lo, hi) = face_cells(g, bcs, a, [i, j, k]);
                    let e = match (lo, hi) {
                        (Some(l), Some(h)) => 0.5 * (eps[l] + eps[h]),
                        (Some(c), None) | (None, Some(c)) => eps[c],
                        (None, None) => 1.0,
                    };
                    ef[f] = e;
                    let side = usize::from(hi.is_none());
                    let outflow = matches!(bcs.0[a][side], Bc::Outflow);
                    bf[f] = if (lo.is_some() && hi.is_some()) || outflow {
                        e
                    } else {
                        0.0
                    };
                }
            }
        }
        eps_face[a] = ef;
        beta[a] = bf;
    }
    (eps_face, beta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bc::Boundaries;

    /// The row-by-row gradient is its definition, face by face and to the bit: the two
    /// cells' difference over h (across a periodic boundary too), the half-cell difference
    /// to φ = 0 on outflow faces, zero on walls and inflow faces. Every axis has a face of
    /// each kind that the rows treat apart (ends of a row along it, whole rows across it).
    #[test]
    fn the_pressure_gradient_is_its_definition_on_every_face() {
        let mut b = Boundaries::all(Bc::Slip);
        b.0[0] = [Bc::Periodic, Bc::Periodic];
        b.0[1] = [Bc::Outflow, Bc::NoSlip { velocity: [0.0; 3] }];
        b.0[2] = [
            Bc::Inflow {
                velocity: [0.0, 0.0, 0.1],
            },
            Bc::Outflow,
        ];
        let grid = Grid::new([5, 4, 6], [0.5, 0.3, 0.9], [0.0; 3]);
        let mut s = FluidSolver::new(FluidConfig::new(grid, b, 1e-6)).expect("valid");
        s.phi = (0..grid.cells())
            .map(|c| ((c * 7919) % 113) as f64 * 1e-3 - 0.05)
            .collect();
        let density = 998.2;
        let got = s.pressure_gradient(density);
        let mut kinds = [[0usize; 3]; 3];
        for a in 0..3 {
            let d = grid.face_dims(a);
            let inv_h = 1.0 / grid.h[a];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let (want, kind) = match s.face_cells(a, [i, j, k]) {
                            (Some(lo), Some(hi)) => {
                                (density * ((s.phi[hi] - s.phi[lo]) * inv_h), 0)
                            }
                            (Some(lo), None) if matches!(b.0[a][1], Bc::Outflow) => {
                                (density * (-s.phi[lo] * 2.0 * inv_h), 1)
                            }
                            (None, Some(hi)) if matches!(b.0[a][0], Bc::Outflow) => {
                                (density * (s.phi[hi] * 2.0 * inv_h), 1)
                            }
                            _ => (0.0, 2),
                        };
                        kinds[a][kind] += 1;
                        let f = grid.f(a, i, j, k);
                        assert_eq!(
                            got[a][f].to_bits(),
                            want.to_bits(),
                            "axis {a}, face {:?}: {} against {want}",
                            [i, j, k],
                            got[a][f]
                        );
                    }
                }
            }
        }
        // Axis 0 periodic (all two-cell faces), 1 and 2 with an outflow and a closed end.
        assert_eq!(kinds[0], [grid.faces(0), 0, 0]);
        for (a, k) in kinds.iter().enumerate().skip(1) {
            assert!(k.iter().all(|&n| n > 0), "axis {a}: {k:?}");
        }
    }
}
