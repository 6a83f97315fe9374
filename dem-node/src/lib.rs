#![warn(missing_docs)]
//! Plunge DEM node: the particle solver of the Plunge CFD-DEM toolkit.
//!
//! The contact law follows Shigematsu, Oda, Tano & Hirose (the seed paper, eqs. 1–31):
//! Hertz normal spring with a δ^¼ dashpot, Mindlin incremental tangential spring with a
//! Coulomb slider, a twisting spring/dashpot about the normal, and an optional rolling
//! resistance slot. See `docs/dem-model.md` for the conventions (mass, signs, units).
//!
//! The solver core knows nothing about transport: the fluid coupling enters through the
//! per-particle hooks in [`particles::Particles`] (external force, drag coefficient and
//! fluid velocity), which the coupling port of a later layer fills.

pub mod bench;
pub mod checkpoint;
pub mod contact;
pub mod container;
pub mod coupling;
pub mod drag;
pub mod effects;
pub mod energy;
pub mod error;
pub mod fill_cache;
pub mod forces;
pub mod integrate;
pub(crate) mod load_balance;
pub mod material;
pub mod metrics;
pub mod neighbor;
pub mod output;
pub mod parallel;
pub mod particles;
pub mod pour;
pub mod release;
pub mod run;
pub mod scene;
pub mod timestep;
pub mod walls;
pub mod world;
#[cfg(feature = "zenoh")]
pub mod zenoh_port;

/// 3-vector of `f64` used throughout the solver.
pub type Vec3 = nalgebra::Vector3<f64>;

pub use error::DemError;
pub use world::DemWorld;
