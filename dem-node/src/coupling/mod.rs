//! The particle side of the particle–fluid exchange (MODEL.md §3), independent of the
//! transport: the fluid grid as the DEM node sees it, the void fraction and momentum source
//! on it, and the fluid velocity interpolated to the particles.

pub mod fluid_forces;
pub mod fluid_view;
pub mod grid;
pub mod interpolate;
pub mod kernel;
pub mod momentum_source;
pub mod participant;
pub mod plan;
pub mod port;
pub mod spec;
pub mod void_fraction;

pub use grid::FluidGrid;
pub use plan::CouplingPlan;
