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
use crate::poisson::{PoissonError, PoissonInfo, PoissonParams, PoissonSolver};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod skew;

/// Advection discretisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Advection {
    /// Second-order central differences in the skew-symmetric form of the mass flux
    /// `ε u` (`solver/skew.rs`): advection conserves the kinetic energy `½ Σ ε u²` exactly,
    /// whatever ε(x, t) does.
    #[default]
    Central,
    /// The round-1 form: central differences of `(u·∇)u` with four-face averages. Where ε
    /// varies it has no energy identity and can grow the flow on its own (issue 11); kept
    /// to compare against.
    CentralAdvective,
    /// First-order upwind: bounded at any cell Reynolds number, diffusive.
    Upwind,
}

/// Everything that defines a fluid run.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidConfig {
    /// The staggered (MAC) grid.
    pub grid: Grid,
    /// Boundary condition per face.
    pub boundaries: Boundaries,
    /// Kinematic viscosity ν (m²/s).
    pub viscosity: f64,
    /// Uniform body force per unit mass (m/s²), e.g. a driving pressure gradient.
    pub body_force: [f64; 3],
    /// Target Courant number for the adaptive step.
    pub cfl: f64,
    /// Fixed step (s); must satisfy the stability limits.
    pub dt: Option<f64>,
    /// Advection scheme.
    pub advection: Advection,
    /// Pressure solver settings.
    pub poisson: PoissonParams,
}

impl FluidConfig {
    /// Water-like defaults on `grid` with `boundaries` and viscosity `nu`: no body force,
    /// CFL 0.5, adaptive step, the default (skew-symmetric central) advection and the
    /// default pressure solver. Change fields with struct update syntax.
    pub fn new(grid: Grid, boundaries: Boundaries, viscosity: f64) -> Self {
        FluidConfig {
            grid,
            boundaries,
            viscosity,
            body_force: [0.0; 3],
            cfl: 0.5,
            dt: None,
            advection: Advection::default(),
            poisson: PoissonParams::default(),
        }
    }

    /// The same with the pressure solved to `tolerance` (the tests' usual change).
    pub fn with_tolerance(mut self, tolerance: f64) -> Self {
        self.poisson.tolerance = tolerance;
        self
    }
}

impl Default for FluidConfig {
    /// Still water (ν = 1e-6 m²/s) in a closed 10 cm box of 10³ cells with no-slip walls.
    fn default() -> Self {
        FluidConfig::new(
            Grid::new([10; 3], [0.1; 3], [0.0; 3]),
            Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] }),
            1.0e-6,
        )
    }
}

/// Bad input or a failed step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FluidError {
    #[error("invalid fluid input: {0}")]
    /// A bad configuration or field.
    Input(String),
    #[error("fixed time step {dt:e} s exceeds the stability limit {limit:e} s ({reason})")]
    /// A fixed step above the stability limit.
    StepTooLarge {
        /// The fixed step (s).
        dt: f64,
        /// The stability limit (s).
        limit: f64,
        /// Which limit (advective Courant number or diffusion).
        reason: &'static str,
    },
    #[error(transparent)]
    /// The pressure solve did not converge.
    Pressure(#[from] PoissonError),
    #[error(
        "the flow diverged: velocity {component} became non-finite at step {step}, t = {time:.6} s, \
         on the face at ({:.4}, {:.4}, {:.4}) m (it was {speed_before:.3e} m/s one step before)",
        position[0], position[1], position[2]
    )]
    /// A velocity became NaN or infinite.
    NonFinite {
        /// Fluid step.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// Which component (`u_x`, `u_y`, `u_z`).
        component: &'static str,
        /// Position of the face (m).
        position: [f64; 3],
        /// Its speed one step before (m/s).
        speed_before: f64,
    },
    #[error(
        "the flow diverged: the water reached {speed:.3e} m/s at ({:.4}, {:.4}, {:.4}) m, t = {time:.6} s, \
         which needs more than {max_substeps} fluid steps per coupling interval of {interval:e} s",
        position[0], position[1], position[2]
    )]
    /// The flow runs away: the adaptive step would need too many sub-steps per interval.
    Runaway {
        /// Largest speed (m/s).
        speed: f64,
        /// Where (m).
        position: [f64; 3],
        /// Simulated time (s).
        time: f64,
        /// Sub-step limit per interval.
        max_substeps: u32,
        /// Coupling interval (s).
        interval: f64,
    },
}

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
    adv_prev: Option<[Vec<f64>; 3]>,
    /// The step that `adv_prev` was taken with (for the variable-step AB2 weights).
    dt_prev: f64,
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
            adv_prev: None,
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
        self.rebuild_pressure_operator(None);
        Ok(())
    }

    /// Build the pressure operator `∇·(ε r ∇φ)` with r = 1/(1 + Δt D) on every face when a
    /// drag step `dt` is given (r = 1 without), so the correction `u −= Δt r ∇φ` matches
    /// the implicit drag of the predictor: the steady state then satisfies
    /// `D u = … − ∇φ` exactly (the consistent projection of drag-dominated flows, as the
    /// `rAU` of OpenFOAM/CFDEMcoupling's pressure equation).
    fn rebuild_pressure_operator(&mut self, dt: Option<f64>) {
        let g = self.cfg.grid;
        let periodic = [0, 1, 2].map(|a| self.cfg.boundaries.periodic(a));
        let (eps_face, mut beta) = face_coefficients(&g, &self.cfg.boundaries, &self.eps);
        if let Some(dt) = dt {
            for (b, d) in beta.iter_mut().zip(&self.drag) {
                for (b, d) in b.iter_mut().zip(d) {
                    *b /= 1.0 + dt * d;
                }
            }
        }
        self.eps_face = eps_face;
        self.poisson = PoissonSolver::new(
            &g,
            periodic,
            self.cfg.boundaries.dirichlet(),
            beta,
            self.cfg.poisson,
        );
        self.poisson_drag_dt = dt;
    }

    /// Cells on the low and high side of face `idx` normal to `a` (wrapping when periodic).
    fn face_cells(&self, a: usize, idx: [usize; 3]) -> (Option<usize>, Option<usize>) {
        face_cells(&self.cfg.grid, &self.cfg.boundaries, a, idx)
    }

    /// Explicit-diffusion limit `1 / (2ν Σ 1/h²)` (axes of one cell excluded).
    pub fn diffusion_limit(&self) -> f64 {
        let g = self.cfg.grid;
        let inv_h2: f64 = (0..3)
            .filter(|&a| g.n[a] > 1)
            .map(|a| 1.0 / (g.h[a] * g.h[a]))
            .sum();
        1.0 / (2.0 * self.cfg.viscosity * inv_h2.max(1e-300))
    }

    /// Step at which the Courant number `max |u| Δt / h` equals `courant` (∞ at rest;
    /// moving walls count).
    pub fn advective_limit(&self, courant: f64) -> f64 {
        let g = self.cfg.grid;
        let mut adv = f64::INFINITY;
        for a in 0..3 {
            let umax = self.u[a].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let lid = self
                .cfg
                .boundaries
                .0
                .iter()
                .flatten()
                .map(|bc| match bc {
                    Bc::NoSlip { velocity } | Bc::Inflow { velocity } => velocity[a].abs(),
                    _ => 0.0,
                })
                .fold(0.0f64, f64::max);
            let umax = umax.max(lid);
            if umax > 0.0 {
                adv = adv.min(courant * g.h[a] / umax);
            }
        }
        adv
    }

    /// Gradient of the pressure departure p′ = ρφ on every face (Pa/m), one array per axis:
    /// centred differences between the two cells of a face; zero on walls and inflow faces,
    /// the half-cell difference to φ = 0 on outflow faces.
    pub fn pressure_gradient(&self, density: f64) -> [Vec<f64>; 3] {
        let g = self.cfg.grid;
        [0, 1, 2].map(|a| {
            let d = g.face_dims(a);
            let inv_h = 1.0 / g.h[a];
            let mut out = vec![0.0; g.faces(a)];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let f = g.f(a, i, j, k);
                        out[f] = density
                            * match self.face_cells(a, [i, j, k]) {
                                (Some(lo), Some(hi)) => (self.phi[hi] - self.phi[lo]) * inv_h,
                                (Some(lo), None)
                                    if matches!(self.cfg.boundaries.0[a][1], Bc::Outflow) =>
                                {
                                    -self.phi[lo] * 2.0 * inv_h
                                }
                                (None, Some(hi))
                                    if matches!(self.cfg.boundaries.0[a][0], Bc::Outflow) =>
                                {
                                    self.phi[hi] * 2.0 * inv_h
                                }
                                _ => 0.0,
                            };
                    }
                }
            }
            out
        })
    }

    /// Void fraction on the faces normal to axis `a` (the mean of the two cells).
    pub fn face_void_fraction(&self, a: usize) -> &[f64] {
        &self.eps_face[a]
    }

    /// The largest step the CFL and diffusion limits allow now (the adaptive step).
    pub fn stable_dt(&self) -> f64 {
        self.diffusion_limit()
            .min(self.advective_limit(self.cfg.cfl))
    }

    /// Position of face `f` normal to axis `a` (m): on the face plane, at the cell centre
    /// across it.
    fn face_position(&self, a: usize, f: usize) -> [f64; 3] {
        let g = self.cfg.grid;
        let d = g.face_dims(a);
        let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
        [0, 1, 2].map(|b| g.origin[b] + g.h[b] * (idx[b] as f64 + if b == a { 0.0 } else { 0.5 }))
    }

    /// The largest face speed and the position of its face.
    pub fn fastest_face(&self) -> (f64, [f64; 3]) {
        let mut best = (0.0, [0.0; 3]);
        for (a, comp) in self.u.iter().enumerate() {
            for (f, v) in comp.iter().enumerate() {
                if v.abs() > best.0 {
                    best = (v.abs(), self.face_position(a, f));
                }
            }
        }
        best
    }

    /// Where a step went non-finite: the first such face, its position and the time.
    fn non_finite(&self, u: &[Vec<f64>; 3], dt: f64) -> FluidError {
        for (a, comp) in u.iter().enumerate() {
            if let Some(f) = comp.iter().position(|v| !v.is_finite()) {
                return FluidError::NonFinite {
                    step: self.steps + 1,
                    time: self.time + dt,
                    component: ["x", "y", "z"][a],
                    position: self.face_position(a, f),
                    speed_before: self.u[a][f].abs(),
                };
            }
        }
        FluidError::NonFinite {
            step: self.steps + 1,
            time: self.time + dt,
            component: "?",
            position: [f64::NAN; 3],
            speed_before: f64::NAN,
        }
    }

    /// The step the next `step()` takes: the fixed one (checked against the limits) or the
    /// smaller of the CFL and diffusion limits.
    pub fn next_dt(&self) -> Result<f64, FluidError> {
        let diff = self.diffusion_limit();
        match self.cfg.dt {
            Some(dt) => {
                if dt > diff {
                    return Err(FluidError::StepTooLarge {
                        dt,
                        limit: diff,
                        reason: "explicit diffusion",
                    });
                }
                let adv = self.advective_limit(1.0);
                if dt > adv {
                    return Err(FluidError::StepTooLarge {
                        dt,
                        limit: adv,
                        reason: "advective Courant number 1",
                    });
                }
                Ok(dt)
            }
            None => Ok(diff.min(self.advective_limit(self.cfg.cfl))),
        }
    }

    /// Advance one step; returns the step taken.
    pub fn step(&mut self) -> Result<f64, FluidError> {
        let dt = self.next_dt()?;
        self.step_by(dt)
    }

    /// Advance one step of `dt` (the caller keeps it within [`Self::stable_dt`]).
    pub fn step_by(&mut self, dt: f64) -> Result<f64, FluidError> {
        let has_drag = self.drag.iter().any(|d| d.iter().any(|&x| x != 0.0));
        match (has_drag, self.poisson_drag_dt) {
            (true, Some(built)) if built == dt => {}
            (true, _) => self.rebuild_pressure_operator(Some(dt)),
            (false, Some(_)) => self.rebuild_pressure_operator(None),
            (false, None) => {}
        }
        let t0 = std::time::Instant::now();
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
            comp.par_chunks_mut(plane).enumerate().for_each(|(k, out)| {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let ia = [i, j, k][a];
                        if (!periodic_a && ia == 0) || ia == g.n[a] {
                            continue;
                        }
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
            finite &= comp
                .par_iter_mut()
                .enumerate()
                .with_min_len(256)
                .map(|(f, u)| {
                    let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
                    // Δt r with r = 1/(1 + Δt D): the correction the operator was built for.
                    let dtr = if has_drag {
                        dt / (1.0 + dt * this.drag[a][f])
                    } else {
                        dt
                    };
                    if idx[a] > 0 && idx[a] < n[a] {
                        // Interior face: the cells on both sides are one stride apart.
                        let hi = g.c(
                            idx[0].min(n[0] - 1),
                            idx[1].min(n[1] - 1),
                            idx[2].min(n[2] - 1),
                        );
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
                    u.is_finite()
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
        div.par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(c, out)| {
                let (i, j, k) = (c % g.n[0], (c / g.n[0]) % g.n[1], c / (g.n[0] * g.n[1]));
                let mut s = 0.0;
                for a in 0..3 {
                    let mut hi = [i, j, k];
                    hi[a] += 1;
                    let (fl, fh) = (g.f(a, i, j, k), g.f(a, hi[0], hi[1], hi[2]));
                    s += (self.eps_face[a][fh] * u[a][fh] - self.eps_face[a][fl] * u[a][fl])
                        / g.h[a];
                }
                *out = s;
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

    /// Value of component `a` at the face next to `idx` along `b` (`dir` = ±1), with the
    /// ghost value of the boundary condition when it lies outside.
    #[inline(always)]
    fn neighbour(&self, a: usize, idx: [usize; 3], b: usize, dir: isize) -> f64 {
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
        match self.cfg.boundaries.0[b][if dir < 0 { 0 } else { 1 }] {
            Bc::Periodic => {
                j[b] = t.rem_euclid(n) as usize;
                self.u[a][g.f(a, j[0], j[1], j[2])]
            }
            Bc::NoSlip { velocity } | Bc::Inflow { velocity } => 2.0 * velocity[a] - here,
            Bc::Slip | Bc::Outflow => here,
        }
    }

    /// ∇²u_a at face `idx` (ghost values at walls).
    fn laplacian(&self, a: usize, idx: [usize; 3]) -> f64 {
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
    fn velocity_at_face(&self, a: usize, idx: [usize; 3], b: usize) -> f64 {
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
    fn momentum_terms(&self, a: usize, with_advection: bool) -> (Vec<f64>, Vec<f64>) {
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
        adv.par_chunks_mut(plane)
            .zip(lap.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(k, (adv_p, lap_p))| {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let idx = [i, j, k];
                        if (!periodic_a && idx[a] == 0) || idx[a] == g.n[a] {
                            continue;
                        }
                        let f = i + d[0] * (j + d[1] * k);
                        let o = i + d[0] * j;
                        let fast = (0..3).all(|b| {
                            if b == a {
                                idx[a] >= 1
                            } else {
                                g.n[b] == 1 || (idx[b] >= 1 && idx[b] + 2 <= g.n[b])
                            }
                        });
                        if !fast {
                            if with_advection {
                                adv_p[o] = self.advection_at(a, idx);
                            }
                            lap_p[o] = self.laplacian(a, idx);
                            continue;
                        }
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
                                let mut c = idx;
                                c[a] -= 1;
                                let f0 = c[0] * sb[0] + c[1] * sb[1] + c[2] * sb[2];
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

    /// Advection `(u·∇)u_a` at one face (general path, ghost values at the boundary).
    fn advection_at(&self, a: usize, idx: [usize; 3]) -> f64 {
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
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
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
