//! Standalone run of a dry scene: builds the world, steps it with a progress bar, writes
//! the ParaView series, the energy/metrics CSVs, the resolved scene, a log and the stage
//! counters into the output directory. A run that stops on an error keeps everything
//! written so far and says why in `run.log`.

use crate::checkpoint::{DemCheckpoint, OutputsState, WorldState};
use crate::coupling::participant::{DemParticipant, Failure, ParticipantError, StepObserver};
use crate::coupling::plan::CouplingPlan;
use crate::coupling::port::{FluidPort, FluidSetup};
use crate::coupling::spec::CouplingSpec;
use crate::energy::Energies;
use crate::error::DemError;
use crate::metrics::CloudMetrics;
use crate::output::csv::CsvSeries;
use crate::output::vtu::VtuSeries;
use crate::parallel::with_threads;
use crate::scene::{LoadedScene, SceneError, SceneInfo};
use crate::world::DemWorld;
use crate::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plunge_proto::ParticleFields;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Show a progress bar on stderr (only drawn on a terminal).
    pub progress: bool,
    /// Threads (overrides the scene's `run.threads` when set).
    pub threads: Option<usize>,
    /// Print the log to stderr too.
    pub verbose: bool,
    /// Print `progress STEP STEPS TIME` lines on stdout about twice a second (for the
    /// launcher's progress bar).
    pub progress_lines: bool,
    /// Set from outside (Ctrl-C) to stop the run cleanly; outputs are kept.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Write checkpoints as the run goes (issue 14).
    pub checkpoint: Option<CheckpointPlan>,
    /// Resume from this checkpoint file (`dem.ckpt`), continuing the outputs in `out`.
    pub restart: Option<PathBuf>,
    /// The scene's world as [`LoadedScene::build`] gave it, when the caller built it
    /// already (`dem-node couple` needs the step before it connects): the run takes it
    /// instead of building again, which with a poured fill is the pour again (1.6 s of the
    /// wet dump; the same bits, the pour being deterministic).
    pub built: Option<Box<(DemWorld, SceneInfo)>>,
}

/// Where and how often a run writes its checkpoints.
#[derive(Debug, Clone)]
pub struct CheckpointPlan {
    /// The folder of the step folders ([`plunge_proto::checkpoint::step_dir`]).
    pub dir: PathBuf,
    /// Simulated time between checkpoints (s), rounded to whole coupling steps (a dry run:
    /// DEM steps), at least one.
    pub every: f64,
}

impl CheckpointPlan {
    /// The checkpoint period in steps of `step` seconds.
    pub fn period(&self, step: f64) -> u64 {
        plunge_proto::checkpoint::period(self.every, step)
    }
}

impl RunOptions {
    /// Defaults: no progress, scene threads, log to file only.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        RunOptions {
            out: out.into(),
            progress: false,
            threads: None,
            verbose: false,
            progress_lines: false,
            stop: None,
            checkpoint: None,
            restart: None,
            built: None,
        }
    }
}

/// What a finished (or stopped) run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// DEM steps taken.
    pub steps: u64,
    /// Simulated time (s).
    pub simulated: f64,
    /// Wall time (s).
    pub wall_seconds: f64,
    /// Particles at the end.
    pub particles: usize,
    /// Energies at the end.
    pub final_energies: Energies,
    /// Cloud metrics at the end.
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
    /// The scene is invalid.
    Scene(#[from] SceneError),
    #[error("{0} (outputs up to this point are in the run directory)")]
    /// The DEM solver failed.
    Solver(#[from] DemError),
    #[error("coupling: {0} (outputs up to this point are in the run directory)")]
    /// The coupling failed (peer, frame or handshake).
    Coupling(String),
    #[error("interrupted (outputs up to this point are in the run directory)")]
    /// Stopped by a signal (Ctrl-C or SIGTERM).
    Interrupted,
    #[error("{0}")]
    /// A checkpoint could not be written, or the one to resume from is refused.
    Checkpoint(String),
}

impl From<ParticipantError> for RunError {
    fn from(e: ParticipantError) -> Self {
        match e {
            ParticipantError::Port(p) => RunError::Coupling(p.0),
            ParticipantError::Solver(s) => RunError::Solver(s),
        }
    }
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
            // A dead launcher's pipe must not panic the node (issue 14).
            let _ = writeln!(std::io::stderr(), "{s}");
        }
    }
}

/// Run `scene` into `opts.out`.
///
/// Threads: `opts.threads`, else the scene's `run.threads`; 0 means all cores, except for
/// scenes of fewer than [`SMALL_SCENE`] particles, which run on one thread (below that,
/// parallel overhead costs more than it gains; the results are the same bits either way).
pub fn run_scene(scene: &LoadedScene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    with_threads(scene_threads(scene, opts), || {
        run_in_pool(scene, opts, None)
    })
}

/// Run a coupled scene: every `coupling.substeps` DEM steps the particle fields go out
/// through `port` and the fluid's frame comes back (see [`crate::coupling::port`]).
pub fn run_coupled(
    scene: &LoadedScene,
    opts: &RunOptions,
    port: &mut (dyn FluidPort + Send),
    setup: FluidSetup,
) -> Result<RunSummary, RunError> {
    let Some(spec) = scene.scene.coupling.clone() else {
        return Err(RunError::Coupling(format!(
            "{} has no [coupling] table",
            scene.path.display()
        )));
    };
    if let Err(why) = check_particles_fit_the_grid(scene, &setup.grid) {
        port.abort(&why);
        return Err(RunError::Coupling(why));
    }
    with_threads(scene_threads(scene, opts), || {
        run_in_pool(scene, opts, Some(Coupled { port, spec, setup }))
    })
}

/// Unresolved coupling averages the fluid over cells that hold many particles: a particle
/// wider than the smallest cell is refused (its void fraction cannot be represented and its
/// pressure force turns unphysical). The message says which sizes to change.
pub fn check_particles_fit_the_grid(
    scene: &LoadedScene,
    grid: &crate::coupling::FluidGrid,
) -> Result<(), String> {
    let d = scene.largest_diameter();
    // With the exchange kernel the averaging volume is the kernel, not the cell: cells may
    // be as small as the particles (the kernel's own limits are checked with the scene).
    if scene
        .scene
        .coupling
        .as_ref()
        .is_some_and(|c| c.kernel.is_some())
    {
        return Ok(());
    }
    let h = grid.h.min();
    if d > h {
        return Err(format!(
            "{}: particles of up to {:.4e} m are wider than the fluid cells ({:.4e} m); unresolved CFD-DEM needs cells wider than the particles (3 diameters or more advised): use fewer `fluid.cells` or smaller particles",
            scene.path.display(),
            d,
            h
        ));
    }
    // Centre-in-cell counting moves a whole particle volume between cells when a centre
    // crosses a face; in a cell under 3 particle volumes that jump (ε by 1/3 or more in one
    // interval) drives the continuity source ∂ε/∂t so hard that the fluid outran its
    // Courant limit and stopped (tests/tests/hard_cases_coupled.rs): refused.
    let vp = std::f64::consts::PI / 6.0 * d.powi(3);
    let centre_in_cell = scene.scene.coupling.as_ref().is_some_and(|c| {
        c.void_fraction == crate::coupling::void_fraction::VoidFractionMethod::CentreInCell
    });
    if centre_in_cell && grid.cell_volume() < 3.0 * vp {
        return Err(format!(
            "{}: `coupling.void_fraction` = centre_in_cell with fluid cells of {:.4e} m³, under 3 particle volumes ({:.4e} m³): a particle crossing a face changes ε by a third or more in one exchange; use method = \"divided\" or fewer `fluid.cells`",
            scene.path.display(),
            grid.cell_volume(),
            3.0 * vp
        ));
    }
    Ok(())
}

fn scene_threads(scene: &LoadedScene, opts: &RunOptions) -> usize {
    let threads = opts.threads.unwrap_or(scene.scene.run.threads);
    if threads == 0 && scene.particle_estimate() < SMALL_SCENE {
        1
    } else {
        threads
    }
}

struct Coupled<'a> {
    port: &'a mut (dyn FluidPort + Send),
    spec: CouplingSpec,
    setup: FluidSetup,
}

/// Particle count below which "all cores" means one thread.
pub const SMALL_SCENE: usize = 4000;

fn run_in_pool(
    scene: &LoadedScene,
    opts: &RunOptions,
    mut coupled: Option<Coupled<'_>>,
) -> Result<RunSummary, RunError> {
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| DemError::io(out, e))?;
    // The scene's text as read (a scene built from text has no file to read again).
    let scene_hash = plunge_proto::checkpoint::scene_hash(&scene.source);
    let restart = match &opts.restart {
        Some(path) => Some((
            path,
            DemCheckpoint::load(path, scene_hash).map_err(RunError::Checkpoint)?,
        )),
        None => None,
    };
    let log_file = match restart {
        Some(_) => std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(out.join("run.log")),
        None => std::fs::File::create(out.join("run.log")),
    };
    let mut log = Log {
        file: log_file.ok(),
        echo: opts.verbose,
    };
    let resolved = toml::to_string_pretty(&scene.scene).unwrap_or_default();
    let resolved_path = out.join("scene.resolved.toml");
    std::fs::write(&resolved_path, resolved).map_err(|e| DemError::io(&resolved_path, e))?;

    let (mut world, info) = match &opts.built {
        Some(b) => (b.0.clone(), b.1.clone()),
        None => scene.build()?,
    };
    log.line(&format!("scene: {}", scene.path.display()));
    for line in info.set_lines() {
        log.line(&line);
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

    let mut participant = coupled.as_ref().map(|c| {
        let plan = CouplingPlan::new(world.dt, c.spec.substeps, info.steps);
        DemParticipant::initialize(c.spec.clone(), c.setup.clone(), plan)
    });
    let (restart_outputs, restarted_at) = match restart {
        Some((path, (ck_info, ck))) => {
            let refused =
                |why: String| RunError::Checkpoint(format!("checkpoint {}: {why}", path.display()));
            ck.world.restore(&mut world).map_err(refused)?;
            match (&mut participant, ck.participant) {
                (Some(p), Some(s)) => p.restore(s),
                (None, None) => {}
                (Some(_), None) => {
                    return Err(refused("holds a dry run; this run is coupled".into()))
                }
                (None, Some(_)) => {
                    return Err(refused("holds a coupled run; this run is dry".into()))
                }
            }
            log.line(&format!(
                "restarted from {} at step {} (DEM step {}, t = {:.6e} s)",
                path.display(),
                ck_info.step,
                world.step,
                world.time
            ));
            (Some(ck.outputs), Some(ck_info.step))
        }
        None => (None, None),
    };
    let mut steps = info.steps;
    if let Some(p) = &participant {
        let (s, plan) = (p.side(), p.plan());
        steps = plan.steps * u64::from(plan.substeps);
        log.line(&format!(
            "coupling: {} scheme, {} DEM steps per fluid step, interval {:.4e} s, {} exchanges; \
             drag {}, buoyancy {}, added mass {}, fluid forces {}; grid {:?} cells of {:.3e} x {:.3e} x {:.3e} m",
            s.spec.scheme.name(),
            plan.substeps,
            plan.interval(),
            plan.steps,
            s.spec.drag.map_or("none".to_string(), |d| format!("{d:?}")),
            if s.spec.buoyancy { "on" } else { "off" },
            s.spec.added_mass,
            s.spec.fluid_forces.describe(),
            s.setup.grid.n,
            s.setup.grid.h.x,
            s.setup.grid.h.y,
            s.setup.grid.h.z
        ));
    }
    let ledger = match &participant {
        Some(_) => Some(open_csv(
            out,
            "ledger.csv",
            "step,t,drag_x,drag_y,drag_z,source_x,source_y,source_z,particle_volume,solid_volume_from_eps,drag_magnitude_x,drag_magnitude_y,drag_magnitude_z",
            restart_outputs.as_ref(),
        )?),
        None => None,
    };
    let every = ((info.output_interval / world.dt).round() as u64).max(1);
    let mut outputs = Outputs::open(
        out,
        OutputKinds {
            vtu: scene.scene.output.vtu,
            trajectory: scene.scene.output.trajectory,
            coupled: participant.is_some(),
            walls: !world.walls.walls.is_empty(),
        },
        restart_outputs.as_ref(),
    )?;
    if restarted_at.is_none() {
        outputs.write(&world, &info, true)?;
    }
    let checkpoints = opts.checkpoint.as_ref().map(|c| {
        let step = participant
            .as_ref()
            .map_or(world.dt, |p| p.plan().interval());
        (c.dir.clone(), c.period(step))
    });

    let bar = if opts.progress {
        let b = ProgressBar::with_draw_target(Some(steps), ProgressDrawTarget::stderr());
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
    let mut observer = RunObserver {
        outputs,
        ledger,
        info: &info,
        bar: &bar,
        opts,
        every,
        steps,
        last_line: start,
    };
    // The stop flag is read before every DEM step (the observer reads it after each one).
    let result: Result<(), RunError> = if observer.interrupted() {
        Err(RunError::Interrupted)
    } else {
        match (&mut coupled, &mut participant) {
            (Some(c), Some(p)) => {
                let mut r = Ok(());
                while r.is_ok() && !p.done() {
                    r = p.advance(
                        &mut world,
                        c.port,
                        u64::from(p.plan().substeps),
                        &mut observer,
                    );
                    if let (Ok(()), Some((dir, n))) = (&r, &checkpoints) {
                        let k = p.completed();
                        if k % n == 0 && !p.done() {
                            r = observer
                                .checkpoint(dir, k, scene_hash, &world, Some(p.state()))
                                .map(|line| log.line(&line));
                        }
                    }
                }
                let failure = match &r {
                    Ok(()) => None,
                    Err(RunError::Coupling(_)) => Some(Failure::Transport),
                    Err(e) => Some(Failure::Here(e.to_string())),
                };
                for line in p.finalize(c.port, failure) {
                    log.line(&line);
                }
                r
            }
            _ => world
                .run_steps_with(steps.saturating_sub(world.step), |w| {
                    observer.stepped(w)?;
                    if let Some((dir, n)) = &checkpoints {
                        if w.step % n == 0 && w.step < steps {
                            let line = observer.checkpoint(dir, w.step, scene_hash, w, None)?;
                            log.line(&line);
                        }
                    }
                    Ok(())
                })
                .map_err(|stop| stop.into_error(RunError::from)),
        }
    };
    let RunObserver {
        mut outputs,
        ledger,
        ..
    } = observer;
    if let Some(mut l) = ledger {
        l.flush()?;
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
            Err(e)
        }
    }
}

/// What a run does around the solver's steps: the files, the progress, the stop flag.
struct RunObserver<'a> {
    outputs: Outputs,
    ledger: Option<CsvSeries>,
    info: &'a SceneInfo,
    bar: &'a ProgressBar,
    opts: &'a RunOptions,
    /// DEM steps between output frames.
    every: u64,
    /// DEM steps of the run.
    steps: u64,
    last_line: Instant,
}

impl RunObserver<'_> {
    /// Write the checkpoint of `step` (the coupling step a coupled run resumes at; a dry
    /// run's DEM step) with the outputs flushed; returns the run-log line.
    fn checkpoint(
        &mut self,
        dir: &Path,
        step: u64,
        scene_hash: u64,
        world: &DemWorld,
        participant: Option<crate::coupling::participant::ParticipantState>,
    ) -> Result<String, RunError> {
        let mut outputs = self.outputs.state()?;
        if let Some(l) = &mut self.ledger {
            outputs
                .csv_lengths
                .push(("ledger.csv".into(), l.checkpoint()?));
        }
        let ck = DemCheckpoint {
            world: WorldState::of(world),
            participant,
            outputs,
        };
        let path = plunge_proto::checkpoint::step_dir(dir, step)
            .join(plunge_proto::checkpoint::Kind::Dem.file_name());
        ck.save(&path, step, scene_hash)
            .map_err(RunError::Checkpoint)?;
        Ok(format!(
            "checkpoint: step {step} (t = {:.6e} s) in {}",
            world.time,
            path.display()
        ))
    }

    fn interrupted(&self) -> bool {
        self.opts
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }
}

impl StepObserver for RunObserver<'_> {
    type Error = RunError;

    fn sending(&mut self, world: &DemWorld, fields: &ParticleFields) -> Result<(), RunError> {
        if let Some(l) = &mut self.ledger {
            let g = &fields.ledger;
            l.row(&format!(
                "{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
                fields.step,
                world.time,
                g.drag_on_particles[0],
                g.drag_on_particles[1],
                g.drag_on_particles[2],
                g.source_to_fluid[0],
                g.source_to_fluid[1],
                g.source_to_fluid[2],
                g.particle_volume,
                g.solid_volume_from_eps,
                g.drag_magnitude[0],
                g.drag_magnitude[1],
                g.drag_magnitude[2]
            ))?;
        }
        Ok(())
    }

    fn stepped(&mut self, world: &DemWorld) -> Result<(), RunError> {
        let (steps, every) = (self.steps, self.every);
        let frame = world.step.is_multiple_of(every) || world.step == steps;
        if self.outputs.trajectory.is_some() || frame {
            self.outputs.write(world, self.info, frame)?;
        }
        let last = world.step == steps;
        if world.step.is_multiple_of(256) || last {
            self.bar.set_position(world.step);
            self.bar.set_message(format!("t = {:.4} s", world.time));
            // At most two lines a second, and always the last step's (a launcher or the
            // service then shows the run complete).
            if self.opts.progress_lines && (last || self.last_line.elapsed().as_secs_f64() > 0.5) {
                self.last_line = Instant::now();
                // A launcher that died closed this pipe: the line is lost, the run goes on
                // (println! would panic on the broken pipe and lose run.log's last lines;
                // issue 14).
                let _ = writeln!(
                    std::io::stdout(),
                    "progress {} {steps} {:.6e}",
                    world.step,
                    world.time
                );
            }
        }
        // Read before the next step, as the loop did: a finished run is not interrupted.
        if world.step < steps && self.interrupted() {
            return Err(RunError::Interrupted);
        }
        Ok(())
    }
}

/// Stage timings and throughput, as printed at the end of a run.
pub fn counters_report(world: &DemWorld, s: &RunSummary) -> String {
    let c = &world.counters;
    let total = (c.neighbor + c.fluid_forces + c.contacts + c.integrate + c.checks)
        .as_secs_f64()
        .max(1e-12);
    let pct = |d: std::time::Duration| 100.0 * d.as_secs_f64() / total;
    format!(
        "steps: {}\nsimulated time: {:.6} s\nwall time: {:.3} s\nparticle-steps/s: {:.4e}\n\
         neighbour builds: {}\nstage neighbour search: {:.3} s ({:.1} %)\n\
         stage fluid forces: {:.3} s ({:.1} %)\n\
         stage contacts and kicks: {:.3} s ({:.1} %)\nstage integration: {:.3} s ({:.1} %)\n\
         stage checks: {:.3} s ({:.1} %)\n",
        s.steps,
        s.simulated,
        s.wall_seconds,
        s.particle_steps_per_second(),
        world.neighbors.builds,
        c.neighbor.as_secs_f64(),
        pct(c.neighbor),
        c.fluid_forces.as_secs_f64(),
        pct(c.fluid_forces),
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
    /// Coupled runs: the fluid velocity on the horizontal plane at the cloud's lowest point.
    plan_flow: Option<CsvSeries>,
    /// Scenes with walls: the mean load on each wall per output interval.
    wall_loads: Option<WallLoadSeries>,
}

/// `walls.csv`: the mean force of the particles on each wall between two frames, from the
/// differences of the walls' summed loads ([`crate::walls::Walls::summed_loads`]).
struct WallLoadSeries {
    csv: CsvSeries,
    previous: Vec<Vec3>,
    previous_evaluations: u64,
}

impl WallLoadSeries {
    fn write(&mut self, w: &DemWorld) -> Result<(), DemError> {
        let (loads, evaluations) = w.walls.summed_loads();
        let n = evaluations.saturating_sub(self.previous_evaluations);
        if n == 0 {
            return Ok(());
        }
        let t = w.time;
        self.previous.resize(loads.len(), Vec3::zeros());
        for (l, prev) in loads.iter().zip(self.previous.iter_mut()) {
            let mean = (l.force - *prev) / n as f64;
            self.csv.row(&format!(
                "{t:.9e},{},{:.9e},{:.9e},{:.9e}",
                l.name, mean.x, mean.y, mean.z
            ))?;
            *prev = l.force;
        }
        self.previous_evaluations = evaluations;
        Ok(())
    }
}

/// Which files a run writes besides energy and metrics.
struct OutputKinds {
    vtu: bool,
    trajectory: bool,
    coupled: bool,
    walls: bool,
}

/// Create `dir/name` with `header`, or continue it where a checkpoint left it.
fn open_csv(
    dir: &Path,
    name: &str,
    header: &str,
    resume: Option<&OutputsState>,
) -> Result<CsvSeries, RunError> {
    let path = dir.join(name);
    let Some(r) = resume else {
        return Ok(CsvSeries::create(path, header)?);
    };
    match r.csv_lengths.iter().find(|(n, _)| n == name) {
        Some((_, len)) => Ok(CsvSeries::resume(path, *len)?),
        None => Err(RunError::Checkpoint(format!(
            "the checkpoint does not know the output {name} this run writes"
        ))),
    }
}

impl Outputs {
    /// The files of a new run, or (with `resume`) those of a run restarted from a
    /// checkpoint, cut back to where they stood then.
    fn open(
        dir: &Path,
        kinds: OutputKinds,
        resume: Option<&OutputsState>,
    ) -> Result<Self, RunError> {
        let csv = |name: &str, header: &str| open_csv(dir, name, header, resume);
        let vtu = match (kinds.vtu, resume) {
            (false, _) => None,
            (true, None) => Some(VtuSeries::new(dir)),
            (true, Some(r)) => Some(VtuSeries::resume(dir, r.vtu.clone().unwrap_or_default())?),
        };
        Ok(Outputs {
            vtu,
            energy: csv(
                "energy.csv",
                "t,kinetic_translation,kinetic_rotation,potential,elastic,dissipated,total,contacts",
            )?,
            metrics: csv("metrics.csv", CloudMetrics::CSV_HEADER)?,
            trajectory: match kinds.trajectory {
                true => Some(csv("trajectory.csv", "t,id,x,y,z,vx,vy,vz,wx,wy,wz")?),
                false => None,
            },
            plan_flow: match kinds.coupled {
                true => Some(csv("plan_flow.csv", "t,z_front,x,y,z,ux,uy,uz")?),
                false => None,
            },
            wall_loads: match kinds.walls {
                true => Some(WallLoadSeries {
                    csv: csv("walls.csv", "t,wall,fx,fy,fz")?,
                    previous: resume.map(|r| r.wall_previous.clone()).unwrap_or_default(),
                    previous_evaluations: resume.map_or(0, |r| r.wall_previous_evaluations),
                }),
                false => None,
            },
        })
    }

    /// Flush every file and say where each stands, for a checkpoint.
    fn state(&mut self) -> Result<OutputsState, RunError> {
        let mut s = OutputsState {
            vtu: self.vtu.as_ref().map(|v| v.entries().to_vec()),
            ..Default::default()
        };
        let mut csvs: Vec<&mut CsvSeries> = vec![&mut self.energy, &mut self.metrics];
        csvs.extend(self.trajectory.as_mut());
        csvs.extend(self.plan_flow.as_mut());
        if let Some(w) = &mut self.wall_loads {
            s.wall_previous = w.previous.clone();
            s.wall_previous_evaluations = w.previous_evaluations;
            csvs.push(&mut w.csv);
        }
        for c in csvs {
            let name = c
                .path()
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            s.csv_lengths.push((name, c.checkpoint()?));
        }
        Ok(s)
    }

    fn write(&mut self, w: &DemWorld, info: &SceneInfo, frame: bool) -> Result<(), DemError> {
        let z_ref = info.reference_z;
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
        let mut m = CloudMetrics::of(&w.particles, z_ref);
        if let Some(f) = &w.fluid {
            m.peak_fluid_speed = crate::coupling::fluid_view::peak_speed(&f.state);
            if let Some(plan) = &mut self.plan_flow {
                let z_front = z_ref - m.front_depth;
                for (x, u) in crate::coupling::fluid_view::plane_at(&f.state, z_front) {
                    plan.row(&format!(
                        "{t:.6e},{z_front:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
                        x.x, x.y, x.z, u.x, u.y, u.z
                    ))?;
                }
            }
        }
        self.metrics.row(&m.csv_row(t, &info.scales))?;
        if let Some(l) = &mut self.wall_loads {
            l.write(w)?;
        }
        if let Some(v) = &mut self.vtu {
            v.write(&w.particles, t)?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), DemError> {
        self.energy.flush()?;
        self.metrics.flush()?;
        if let Some(p) = &mut self.plan_flow {
            p.flush()?;
        }
        if let Some(l) = &mut self.wall_loads {
            l.csv.flush()?;
        }
        if let Some(t) = &mut self.trajectory {
            t.flush()?;
        }
        Ok(())
    }
}
