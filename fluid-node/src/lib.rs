#![warn(missing_docs)]
//! Plunge fluid node: volume-averaged incompressible flow with void fraction ε on a
//! staggered (MAC) grid (paper eqs. 32–33, MODEL.md §2; the paper's DEMAC method is MAC-type).
//!
//! Contents: the grid, boundary conditions, a projection step with explicit
//! advection/diffusion and a multigrid-preconditioned CG pressure solve for the ε-weighted
//! Poisson equation, fluid-only scenes and ParaView output; the `fluid-node` binary runs
//! and benchmarks them (`docs/fluid-model.md`). The fields the coupling fills are public on
//! [`FluidSolver`]: `eps` (via `set_void_fraction`), `deps_dt`, `source`, `drag`;
//! [`coupled`] is the fluid side of a coupling step, which the binary's `couple` command
//! runs over Zenoh.

pub mod bc;
pub mod checkpoint;
pub mod coupled;
pub mod grid;
pub mod output;
pub mod poisson;
pub mod scene;
pub mod solver;

pub use bc::{Bc, Boundaries};
pub use grid::Grid;
pub use poisson::{PoissonError, PoissonInfo, PoissonSolver};
pub use solver::{FluidConfig, FluidError, FluidSolver};
