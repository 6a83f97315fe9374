//! Errors of the DEM solver. Every variant names what went wrong and where.
use crate::Vec3;

/// A run-time failure of the solver (bad input is reported by [`crate::scene::SceneError`]).
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A state variable became NaN or infinite: the step is too large for the stiffness,
    /// or the input was inconsistent.
    #[error("non-finite {quantity} of particle {particle} at step {step} (t = {time:.6e} s)")]
    NonFinite {
        step: u64,
        time: f64,
        particle: usize,
        quantity: &'static str,
    },
    /// A particle crossed the domain box (an open face, or a wall it tunnelled through).
    #[error(
        "particle {particle} left the domain at step {step} (t = {time:.6e} s): position \
         ({:.6}, {:.6}, {:.6}) m outside [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}] m",
        position.x, position.y, position.z, lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
    )]
    LeftDomain {
        step: u64,
        time: f64,
        particle: usize,
        position: Vec3,
        lo: Vec3,
        hi: Vec3,
    },
    /// The initial state is not usable (overlaps beyond the allowed amount, outside the box).
    #[error("invalid initial state: {0}")]
    InitialState(String),
    /// Writing an output file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        #[source]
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
