//! Plunge fluid node: volume-averaged incompressible flow with void fraction ε on a
//! staggered (MAC) grid (paper eqs. 32–33, MODEL.md §2; the paper's DEMAC method is MAC-type).
//!
//! State of this crate: grid, boundary conditions, a projection step with explicit
//! advection/diffusion and a multigrid-preconditioned CG pressure solve for the
//! ε-weighted Poisson equation. The `fluid-node` binary, the ParaView output and the
//! coupling port come next (issue 3 continues).

pub mod bc;
pub mod grid;
pub mod output;
pub mod poisson;
pub mod scene;
pub mod solver;

pub use bc::{Bc, Boundaries};
pub use grid::Grid;
pub use poisson::{PoissonError, PoissonInfo, PoissonSolver};
pub use solver::{FluidConfig, FluidError, FluidSolver};
