//! Errors of the DEM solver. Every variant names what went wrong and where.
use crate::Vec3;

/// A run-time failure of the solver (bad input is reported by [`crate::scene::SceneError`]).
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A state variable became NaN or infinite: the step is too large for the stiffness,
    /// or the input was inconsistent.
    #[error("non-finite {quantity} of particle {particle} at step {step} (t = {time:.6e} s)")]
    NonFinite {
        /// DEM step.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// Index of the particle.
        particle: usize,
        /// Which quantity became non-finite.
        quantity: &'static str,
    },
    /// A particle crossed the domain box (an open face, or a wall it tunnelled through).
    #[error(
        "particle {particle} left the domain at step {step} (t = {time:.6e} s): position \
         ({:.6}, {:.6}, {:.6}) m outside [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}] m",
        position.x, position.y, position.z, lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
    )]
    LeftDomain {
        /// DEM step.
        step: u64,
        /// Simulated time (s).
        time: f64,
        /// Index of the particle.
        particle: usize,
        /// Where it was (m).
        position: Vec3,
        /// Domain lower corner (m).
        lo: Vec3,
        /// Domain upper corner (m).
        hi: Vec3,
    },
    /// The initial state is not usable (overlaps beyond the allowed amount, outside the box).
    #[error("invalid initial state: {0}")]
    InitialState(String),
    /// Writing an output file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        #[source]
        /// The I/O error.
        source: std::io::Error,
    },
}

impl DemError {
    /// Wrap an I/O error with the path it concerns.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        DemError::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}
