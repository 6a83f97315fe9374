//! The solver's configuration and its errors.

use crate::bc::{Bc, Boundaries};
use crate::grid::Grid;
use crate::poisson::{PoissonError, PoissonParams};
use serde::{Deserialize, Serialize};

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
