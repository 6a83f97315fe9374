//! `dem-node bench`: the LIGGGHTS-identical dumped block (`scenes/bench_dump.toml`, same
//! scene as `../shared/bench/peers/in.liggghts_dump`), timed; prints particle-steps/s.

use crate::parallel::with_threads;
use crate::scene::LoadedScene;
use std::time::Instant;

/// The embedded benchmark scene.
pub const BENCH_SCENE: &str = include_str!("../scenes/bench_dump.toml");

/// Which benchmark to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchCase {
    /// Time the dump itself: fall, impact, settling.
    Dump,
    /// Run the dump untimed (20 000 steps, soft), then time the settled bed.
    Bed,
}

/// Benchmark settings.
#[derive(Debug, Clone, Copy)]
pub struct BenchOptions {
    /// Worker threads.
    pub threads: usize,
    /// Which synthetic scene.
    pub case: BenchCase,
    /// Real glass (E = 6.3e10 Pa, dt = 7.7544e-7 s) instead of the soft 1e7 Pa.
    pub stiff: bool,
    /// DEM steps to time.
    pub steps: u64,
}

/// Result of a benchmark.
#[derive(Debug, Clone)]
pub struct BenchResult {
    /// Particles in the scene.
    pub particles: usize,
    /// DEM steps timed.
    pub steps: u64,
    /// Wall time of those steps (s).
    pub seconds: f64,
    /// Contacts open at the end.
    pub contacts_at_end: usize,
    /// Kinetic energy at the end (J), a check that the runs agree.
    pub kinetic_energy_at_end: f64,
    /// Height of the highest particle at the end (m).
    pub top_at_end: f64,
    /// Time per stage and neighbour builds of the timed steps.
    pub stages: String,
}

impl BenchResult {
    /// Particle-steps per second.
    pub fn rate(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.seconds
    }
}

/// Run the benchmark.
pub fn run(opts: BenchOptions) -> Result<BenchResult, String> {
    let mut text = BENCH_SCENE.to_string();
    if opts.stiff {
        text = text
            .replace("youngs_modulus = 1e7", "youngs_modulus = 6.3e10")
            .replace("dt = 2.5662e-5", "dt = 7.7544e-7");
    }
    let scene = LoadedScene::from_str(&text, "bench_dump.toml").map_err(|e| e.to_string())?;
    with_threads(opts.threads, || {
        let (mut world, _) = scene.build().map_err(|e| e.to_string())?;
        if opts.case == BenchCase::Bed {
            world.run_steps(20_000).map_err(|e| e.to_string())?;
        }
        world.counters = Default::default();
        let builds_before = world.neighbors.builds;
        crate::parallel::trace::clear();
        let start = Instant::now();
        world.run_steps(opts.steps).map_err(|e| e.to_string())?;
        let seconds = start.elapsed().as_secs_f64();
        let p = &world.particles;
        let c = world.counters;
        let stages = format!(
            "stages: neighbour {:.2} s ({} builds), contacts and kicks {:.2} s ({} listed pairs at end), integration {:.2} s, checks {:.2} s",
            c.neighbor.as_secs_f64(),
            world.neighbors.builds - builds_before,
            c.contacts.as_secs_f64(),
            world.neighbors.len(),
            c.integrate.as_secs_f64(),
            c.checks.as_secs_f64()
        );
        Ok(BenchResult {
            stages,
            particles: p.len(),
            steps: opts.steps,
            seconds,
            contacts_at_end: world.contact_count(),
            kinetic_energy_at_end: crate::energy::Energies::of(&world).kinetic(),
            top_at_end: p.x.iter().map(|x| x.z).fold(f64::NEG_INFINITY, f64::max),
        })
    })
}
