//! Standalone run of a dry scene: builds the world, steps it with a progress bar, writes
//! the ParaView series, the energy/metrics CSVs, the resolved scene, a log and the stage
//! counters into the output directory. A run that stops on an error keeps everything
//! written so far and says why in `run.log`.

use crate::energy::Energies;
use crate::error::DemError;
use crate::metrics::CloudMetrics;
use crate::output::csv::CsvSeries;
use crate::output::vtu::VtuSeries;
use crate::parallel::with_threads;
use crate::scene::{LoadedScene, SceneError};
use crate::world::DemWorld;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Show a progress bar on stderr (only drawn on a terminal).
    pub progress: bool,
    /// Threads (overrides the scene's `run.threads` when set).
    pub threads: Option<usize>,
    /// Print the log to stderr too.
    pub verbose: bool,
}

/// What a finished (or stopped) run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub steps: u64,
    pub simulated: f64,
    pub wall_seconds: f64,
    pub particles: usize,
    pub final_energies: Energies,
    pub final_metrics: CloudMetrics,
}

impl RunSummary {
    /// Particle-steps per wall-clock second.
    pub fn particle_steps_per_second(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.wall_seconds.max(1e-12)
    }
}

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Scene(#[from] SceneError),
    #[error("{0} (outputs up to this point are in the run directory)")]
    Solver(#[from] DemError),
}

struct Log {
    file: Option<std::fs::File>,
    echo: bool,
}

impl Log {
    fn line(&mut self, s: &str) {
        if let Some(f) = &mut self.file {
            let _ = writeln!(f, "{s}");
        }
        if self.echo {
            eprintln!("{s}");
        }
    }
}

/// Run `scene` into `opts.out`.
///
/// Threads: `opts.threads`, else the scene's `run.threads`; 0 means all cores, except for
/// scenes of fewer than [`SMALL_SCENE`] particles, which run on one thread (below that,
/// parallel overhead costs more than it gains; the results are the same bits either way).
pub fn run_scene(scene: &LoadedScene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let mut threads = opts.threads.unwrap_or(scene.scene.run.threads);
    if threads == 0 && scene.particle_estimate() < SMALL_SCENE {
        threads = 1;
    }
    with_threads(threads, || run_in_pool(scene, opts))
}

/// Particle count below which "all cores" means one thread.
pub const SMALL_SCENE: usize = 4000;

fn run_in_pool(scene: &LoadedScene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| DemError::io(out, e))?;
    let mut log = Log {
        file: std::fs::File::create(out.join("run.log")).ok(),
        echo: opts.verbose,
    };
    let resolved = toml::to_string_pretty(&scene.scene).unwrap_or_default();
    let resolved_path = out.join("scene.resolved.toml");
    std::fs::write(&resolved_path, resolved).map_err(|e| DemError::io(&resolved_path, e))?;

    let (mut world, info) = scene.build()?;
    log.line(&format!("scene: {}", scene.path.display()));
    for (name, n) in info.set_names.iter().zip(&info.set_counts) {
        log.line(&format!("particle set {name}: {n} particles"));
    }
    log.line(&format!("contact model: {}", scene.describe_model()));
    log.line(&format!("time step: {}", info.step));
    log.line(&format!(
        "steps: {} ({} s simulated), neighbour skin {:.3e} m, threads: {}",
        info.steps,
        scene.scene.run.duration,
        info.skin,
        rayon::current_num_threads()
    ));

    let every = ((info.output_interval / world.dt).round() as u64).max(1);
    let mut outputs = Outputs::create(out, scene.scene.output.vtu, scene.scene.output.trajectory)?;
    outputs.write(&world, info.reference_z, true)?;

    let bar = if opts.progress {
        let b = ProgressBar::with_draw_target(Some(info.steps), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps ({per_sec}, eta {eta}) {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };

    let start = Instant::now();
    let mut result = Ok(());
    while world.step < info.steps {
        if let Err(e) = world.step() {
            result = Err(e);
            break;
        }
        let frame = world.step % every == 0 || world.step == info.steps;
        if outputs.trajectory.is_some() || frame {
            outputs.write(&world, info.reference_z, frame)?;
        }
        if world.step % 256 == 0 {
            bar.set_position(world.step);
            bar.set_message(format!("t = {:.4} s", world.time));
        }
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    outputs.flush()?;

    let summary = RunSummary {
        steps: world.step,
        simulated: world.time,
        wall_seconds: wall,
        particles: world.particles.len(),
        final_energies: Energies::of(&world),
        final_metrics: CloudMetrics::of(&world.particles, info.reference_z),
    };
    let counters = counters_report(&world, &summary);
    let counters_path = out.join("counters.txt");
    std::fs::write(&counters_path, &counters).map_err(|e| DemError::io(&counters_path, e))?;
    for l in counters.lines() {
        log.line(l);
    }
    match result {
        Ok(()) => {
            log.line("finished");
            Ok(summary)
        }
        Err(e) => {
            log.line(&format!("stopped: {e}"));
            Err(RunError::Solver(e))
        }
    }
}

/// Stage timings and throughput, as printed at the end of a run.
pub fn counters_report(world: &DemWorld, s: &RunSummary) -> String {
    let c = &world.counters;
    let total = (c.neighbor + c.contacts + c.integrate + c.checks)
        .as_secs_f64()
        .max(1e-12);
    let pct = |d: std::time::Duration| 100.0 * d.as_secs_f64() / total;
    format!(
        "steps: {}\nsimulated time: {:.6} s\nwall time: {:.3} s\nparticle-steps/s: {:.4e}\n\
         neighbour builds: {}\nstage neighbour search: {:.3} s ({:.1} %)\n\
         stage contacts: {:.3} s ({:.1} %)\nstage integration: {:.3} s ({:.1} %)\n\
         stage checks: {:.3} s ({:.1} %)\n",
        s.steps,
        s.simulated,
        s.wall_seconds,
        s.particle_steps_per_second(),
        world.neighbors.builds,
        c.neighbor.as_secs_f64(),
        pct(c.neighbor),
        c.contacts.as_secs_f64(),
        pct(c.contacts),
        c.integrate.as_secs_f64(),
        pct(c.integrate),
        c.checks.as_secs_f64(),
        pct(c.checks),
    )
}

/// The files of a run.
struct Outputs {
    vtu: Option<VtuSeries>,
    energy: CsvSeries,
    metrics: CsvSeries,
    trajectory: Option<CsvSeries>,
}

impl Outputs {
    fn create(dir: &Path, vtu: bool, trajectory: bool) -> Result<Self, DemError> {
        Ok(Outputs {
            vtu: vtu.then(|| VtuSeries::new(dir)),
            energy: CsvSeries::create(
                dir.join("energy.csv"),
                "t,kinetic_translation,kinetic_rotation,potential,elastic,dissipated,total,contacts",
            )?,
            metrics: CsvSeries::create(dir.join("metrics.csv"), CloudMetrics::CSV_HEADER)?,
            trajectory: if trajectory {
                Some(CsvSeries::create(
                    dir.join("trajectory.csv"),
                    "t,id,x,y,z,vx,vy,vz,wx,wy,wz",
                )?)
            } else {
                None
            },
        })
    }

    fn write(&mut self, w: &DemWorld, z_ref: f64, frame: bool) -> Result<(), DemError> {
        let t = w.time;
        if let Some(traj) = &mut self.trajectory {
            let p = &w.particles;
            for i in 0..p.len() {
                let (x, v, o) = (p.x[i], p.v[i], p.omega[i]);
                traj.row(&format!(
                    "{t:.9e},{i},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
                    x.x, x.y, x.z, v.x, v.y, v.z, o.x, o.y, o.z
                ))?;
            }
        }
        if !frame {
            return Ok(());
        }
        let e = Energies::of(w);
        self.energy.row(&format!(
            "{t:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{}",
            e.kinetic_translation,
            e.kinetic_rotation,
            e.potential,
            e.elastic,
            e.dissipated,
            e.total(),
            w.contact_count()
        ))?;
        self.metrics
            .row(&CloudMetrics::of(&w.particles, z_ref).csv_row(t))?;
        if let Some(v) = &mut self.vtu {
            v.write(&w.particles, t)?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), DemError> {
        self.energy.flush()?;
        self.metrics.flush()?;
        if let Some(t) = &mut self.trajectory {
            t.flush()?;
        }
        Ok(())
    }
}
