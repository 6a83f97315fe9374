//! The DEM node's checkpoint (issue 14): everything a run carries from one step to the
//! next that the scene does not give again, so a run resumed from it ends in the same bits
//! as the run that never stopped. The file layout (header, checksum, atomic write) is
//! [`plunge_proto::checkpoint`]'s; the body is this struct in postcard (f64 stored bit for
//! bit).
//!
//! What is saved: the particle store (positions, velocities, forces of the last evaluation,
//! drag impulses…), the neighbour list with its pair order, contact histories and build
//! positions, the wall contacts and loads, time, step and dissipated energy, the frozen
//! fluid; the coupling side (steps completed, ε of the last frame for ∂ε/∂t, the last
//! velocities, the ledger maxima); and where every output file stood. What is rebuilt from
//! the scene: materials, contact models, pair coefficients, walls, the coupling plan and
//! kernel. There is no random number generator in a running world (the release and pour
//! draw theirs while the scene is built, the same every time).
use crate::contact::ContactHistory;
use crate::coupling::fluid_forces::FluidForces;
use crate::coupling::participant::ParticipantState;
use crate::neighbor::NeighborList;
use crate::particles::Particles;
use crate::world::DemWorld;
use crate::Vec3;
use plunge_proto::checkpoint::{self as ck, Info, Kind};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The dynamic state of a [`DemWorld`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WorldState {
    particles: Particles,
    neighbors: NeighborList,
    wall_history: Vec<ContactHistory>,
    wall_load_sum: Vec<Vec3>,
    wall_load_evaluations: u64,
    time: f64,
    step: u64,
    dissipated: f64,
    particle_dissipated: Vec<f64>,
    fluid: Option<FluidForces>,
}

impl WorldState {
    /// The state of `w` now.
    pub fn of(w: &DemWorld) -> Self {
        WorldState {
            particles: w.particles.clone(),
            neighbors: w.neighbors.clone(),
            wall_history: w.walls.history.clone(),
            wall_load_sum: w.walls.load_sum.clone(),
            wall_load_evaluations: w.walls.load_evaluations,
            time: w.time,
            step: w.step,
            dissipated: w.dissipated,
            particle_dissipated: w.particle_dissipated.clone(),
            fluid: w.fluid.clone(),
        }
    }

    /// Put this state into `w`, a world built from the same scene; refused (naming the
    /// numbers) when the particle or wall counts differ.
    pub fn restore(self, w: &mut DemWorld) -> Result<(), String> {
        if self.particles.len() != w.particles.len() {
            return Err(format!(
                "holds {} particles, the scene builds {}",
                self.particles.len(),
                w.particles.len()
            ));
        }
        if self.wall_load_sum.len() != w.walls.load_sum.len() {
            return Err(format!(
                "holds {} walls, the scene has {}",
                self.wall_load_sum.len(),
                w.walls.load_sum.len()
            ));
        }
        w.particles = self.particles;
        w.neighbors = self.neighbors;
        // The domains and cross pairs were found for the list replaced here.
        w.forget_domains();
        w.walls.set_history(self.wall_history);
        w.walls.load_sum = self.wall_load_sum;
        w.walls.load_evaluations = self.wall_load_evaluations;
        w.time = self.time;
        w.walls.place(w.time);
        w.step = self.step;
        w.dissipated = self.dissipated;
        w.particle_dissipated = self.particle_dissipated;
        w.fluid = self.fluid;
        Ok(())
    }
}

/// Where the run's output files stood at the checkpoint.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct OutputsState {
    /// Each CSV series of the run folder and its length in bytes.
    pub csv_lengths: Vec<(String, u64)>,
    /// The frames the particle PVD listed (time, file), when the run writes VTU.
    pub vtu: Option<Vec<(f64, String)>>,
    /// The summed wall loads at the last `walls.csv` row (for the next row's mean).
    pub wall_previous: Vec<Vec3>,
    /// The number of load evaluations at the last `walls.csv` row.
    pub wall_previous_evaluations: u64,
}

/// A DEM node's checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DemCheckpoint {
    /// The world.
    pub world: WorldState,
    /// The coupling side (a coupled run).
    pub participant: Option<ParticipantState>,
    /// The output files.
    pub outputs: OutputsState,
}

impl DemCheckpoint {
    /// Write to `path` (atomically) as the state at `step` of the scene with hash
    /// `scene_hash`.
    pub fn save(&self, path: &Path, step: u64, scene_hash: u64) -> Result<(), String> {
        ck::save(path, Kind::Dem, step, scene_hash, self)
    }

    /// Read `path`, refusing a file of another kind, protocol or scene (the message names
    /// the file and what differs).
    pub fn load(path: &Path, scene_hash: u64) -> Result<(Info, DemCheckpoint), String> {
        ck::load(path, Kind::Dem, scene_hash)
    }
}

#[cfg(test)]
mod tests {
    use super::WorldState;
    use crate::parallel::with_threads;
    use crate::scene::LoadedScene;

    /// A state put into a world that has run elsewhere continues as the world it came from,
    /// bit for bit, on two threads: the force pass's domains and cross pairs, kept from the
    /// list's last build, are found again for the list put in, even when the build counts
    /// happen to agree (forced here).
    #[test]
    fn a_restored_state_continues_as_its_own_world_on_two_threads() {
        let scene = LoadedScene::from_str(crate::bench::BENCH_SCENE, "bench_dump.toml")
            .expect("bench scene");
        let bits = |w: &crate::world::DemWorld| -> Vec<u64> {
            w.particles
                .x
                .iter()
                .chain(&w.particles.v)
                .flat_map(|v| [v.x, v.y, v.z])
                .map(f64::to_bits)
                .collect()
        };
        with_threads(2, || {
            // The state after the block has met the floor (contacts across the domains).
            let (mut a, _) = scene.build().expect("world");
            a.run_steps(12_000).expect("steps");
            let state = WorldState::of(&a);
            a.run_steps(30).expect("steps");
            let want = bits(&a);
            // Another world, still falling: other domains, other cross pairs.
            let (mut b, _) = scene.build().expect("world");
            b.run_steps(200).expect("steps");
            assert_ne!(b.domains.1, a.domains.1, "the two worlds' domains differ");
            b.domains.0 .0 = state.neighbors.builds;
            state.restore(&mut b).expect("restore");
            b.run_steps(30).expect("steps");
            assert!(bits(&b) == want, "the restored world left its own path");
        });
    }
}
