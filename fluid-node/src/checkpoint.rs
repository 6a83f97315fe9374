//! The fluid node's checkpoint (issue 14): the solver's state ([`SolverState`]) and where
//! the coupled run's outputs stood, in the file layout of [`plunge_proto::checkpoint`]
//! (header, checksum, atomic write; the body in postcard, f64 bit for bit).
use crate::solver::SolverState;
use plunge_proto::checkpoint::{self as ck, Info, Kind};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A fluid node's checkpoint at the start of a coupling step.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FluidCheckpoint {
    /// The solver.
    pub solver: SolverState,
    /// Simulated time of the next snapshot (s).
    pub next_snapshot: f64,
    /// Fluid steps taken so far.
    pub substeps_total: u64,
    /// Most fluid steps one interval took so far.
    pub most_substeps: u32,
    /// The snapshots the PVD listed (time, file).
    pub snapshots: Vec<(f64, String)>,
    /// Length of `layers.csv` (bytes).
    pub layers_len: u64,
    /// Length of `exchange.csv` (bytes).
    pub exchange_len: u64,
}

impl FluidCheckpoint {
    /// Write to `path` (atomically) as the state at coupling step `step` of the scene
    /// with hash `scene_hash`.
    pub fn save(&self, path: &Path, step: u64, scene_hash: u64) -> Result<(), String> {
        ck::save(path, Kind::Fluid, step, scene_hash, self)
    }

    /// Read `path`, refusing a file of another kind, protocol or scene.
    pub fn load(path: &Path, scene_hash: u64) -> Result<(Info, FluidCheckpoint), String> {
        ck::load(path, Kind::Fluid, scene_hash)
    }
}
