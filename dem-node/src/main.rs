//! `dem-node`: run a dry DEM scene, run the particle side of a coupled scene over Zenoh,
//! check a scene, or benchmark the solver.
use clap::{Parser, Subcommand, ValueEnum};
use dem_node::bench::{self, BenchCase, BenchOptions};
use dem_node::run::{run_coupled, run_scene, CheckpointPlan, RunError, RunOptions, RunSummary};
use dem_node::scene::LoadedScene;
use dem_node::zenoh_port::{close_after, DemAnnouncement, ZenohFluidPort};
use plunge_proto::cli::CheckpointArgs;
use plunge_proto::msg::Role;
use std::io::IsTerminal;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "dem-node",
    version,
    about = "Plunge DEM node: Hertz–Mindlin spheres, walls and container release"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene without fluid and write ParaView + CSV outputs into --out.
    Run {
        /// Scene file (TOML, see docs/scene.md).
        scene: PathBuf,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (default: the scene's run.threads, 0 = all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// The scene's poured fills, as `plunge run` poured them (see `couple --fill`).
        #[arg(long)]
        fill: Option<PathBuf>,
        #[command(flatten)]
        checkpoints: CheckpointArgs,
    },
    /// Run the particle side of a coupled scene, exchanging fields with a fluid node over
    /// Zenoh (the fluid node listens on tcp/127.0.0.1:7447 unless told otherwise).
    Couple {
        /// Scene file with [coupling] and [fluid] tables.
        scene: PathBuf,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (default: the scene's run.threads, 0 = all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print `progress STEP STEPS TIME` lines on stdout (for a launcher).
        #[arg(long)]
        progress_lines: bool,
        /// The scene's poured fills, as `plunge run` poured them when it checked the scene
        /// (refused when poured for other scene text): the node does not pour again.
        #[arg(long)]
        fill: Option<PathBuf>,
        #[command(flatten)]
        checkpoints: CheckpointArgs,
        #[command(flatten)]
        link: plunge_proto::cli::LinkArgs,
    },
    /// Validate a scene and print the effective model, particle counts and time step.
    Check { scene: PathBuf },
    /// Time the LIGGGHTS-identical dumped block; last line `particle-steps/s: N`.
    Bench {
        /// Worker threads (0 = all cores).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// dump: fall, impact and settling; bed: the settled bed after 20 000 steps.
        #[arg(long, value_enum, default_value_t = Case::Dump)]
        case: Case,
        /// Real glass (E = 6.3e10 Pa, dt = 7.7544e-7 s).
        #[arg(long)]
        stiff: bool,
        /// Timed steps.
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
    },
}

/// The checkpoint plan of the CLI options.
fn checkpoint_plan(args: &CheckpointArgs, out: &Path) -> Result<Option<CheckpointPlan>, String> {
    Ok(args
        .plan(out)?
        .map(|(dir, every)| CheckpointPlan { dir, every }))
}

#[derive(Clone, Copy, ValueEnum)]
enum Case {
    Dump,
    Bed,
}

fn main() -> ExitCode {
    plunge_proto::transport::keep_large_buffers();
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scene,
            out,
            threads,
            quiet,
            fill,
            checkpoints,
        } => {
            let loaded = match LoadedScene::load(&scene) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let built = match fill.as_deref().map(|f| build_with_fill(&loaded, f)) {
                None => None,
                Some(Ok(b)) => Some(Box::new(b)),
                Some(Err(e)) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let checkpoint = match checkpoint_plan(&checkpoints, &out) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let opts = RunOptions {
                progress: !quiet && std::io::stderr().is_terminal(),
                threads,
                verbose: true,
                stop: Some(stop_flag()),
                checkpoint,
                restart: checkpoints.restart.clone(),
                built,
                ..RunOptions::new(&out)
            };
            report(run_scene(&loaded, &opts), &out)
        }
        Command::Couple {
            scene,
            out,
            threads,
            progress_lines,
            fill,
            checkpoints,
            link,
        } => couple(
            &scene,
            &out,
            threads,
            progress_lines,
            fill.as_deref(),
            &checkpoints,
            &link,
        ),
        Command::Check { scene } => match LoadedScene::load(&scene).and_then(|s| {
            let (world, info) = s.build()?;
            println!("scene: {}", scene.display());
            for line in info.set_lines() {
                println!("{line}");
            }
            println!("contact model: {}", s.describe_model());
            println!("time step: {}", info.step);
            println!(
                "steps: {}, neighbour skin {:.3e} m, walls: {}",
                info.steps,
                info.skin,
                world
                    .walls
                    .walls
                    .iter()
                    .map(|w| w.name)
                    .collect::<Vec<_>>()
                    .join(" ")
            );
            Ok(())
        }) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Command::Bench {
            threads,
            case,
            stiff,
            steps,
        } => {
            let case = match case {
                Case::Dump => BenchCase::Dump,
                Case::Bed => BenchCase::Bed,
            };
            eprintln!(
                "dem-node bench: 10 000 spheres, {} {}, {} steps, {} thread(s)",
                if stiff {
                    "stiff (E = 6.3e10)"
                } else {
                    "soft (E = 1e7)"
                },
                if case == BenchCase::Dump {
                    "dumped block"
                } else {
                    "settled bed"
                },
                steps,
                threads
            );
            match bench::run(BenchOptions {
                threads,
                case,
                stiff,
                steps,
            }) {
                Ok(r) => {
                    println!("wall: {:.3} s", r.seconds);
                    println!("contacts at end: {}", r.contacts_at_end);
                    println!("kinetic energy at end: {:.4e} J", r.kinetic_energy_at_end);
                    println!("top at end: {:.4} m", r.top_at_end);
                    println!("{}", r.stages);
                    println!("particle-steps/s: {:.0}", r.rate());
                    // The timed steps' trace (`--features region-trace`, decision 85).
                    if let Some(path) = std::env::var_os("PLUNGE_REGION_TRACE") {
                        if let Err(e) = dem_node::parallel::trace::write(path.as_ref()) {
                            eprintln!("error: region trace: {e}");
                            return ExitCode::from(1);
                        }
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(1)
                }
            }
        }
    }
}

/// The scene's world with the poured fills of `fill` (checked against the scene text).
fn build_with_fill(
    loaded: &LoadedScene,
    fill: &Path,
) -> Result<(dem_node::world::DemWorld, dem_node::scene::SceneInfo), String> {
    let saved = dem_node::pour::SavedFills::load(
        fill,
        plunge_proto::checkpoint::scene_hash(&loaded.source),
    )?;
    loaded
        .build_with_fills(Some(&saved))
        .map_err(|e| e.to_string())
}

/// A flag set by Ctrl-C or SIGTERM: the run stops at the next step and keeps its outputs.
fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    if let Err(e) = ctrlc::set_handler(move || f.store(true, Ordering::Relaxed)) {
        eprintln!("warning: cannot catch Ctrl-C ({e}); an interrupt will lose buffered output");
    }
    flag
}

fn couple(
    scene: &Path,
    out: &Path,
    threads: Option<usize>,
    progress_lines: bool,
    fill: Option<&Path>,
    checkpoints: &CheckpointArgs,
    link: &plunge_proto::cli::LinkArgs,
) -> ExitCode {
    let loaded = match LoadedScene::load(scene) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let Some(spec) = loaded.scene.coupling.clone() else {
        eprintln!(
            "error: {}: no [coupling] table; a dry scene runs with `dem-node run`",
            scene.display()
        );
        return ExitCode::from(2);
    };
    let built = match fill {
        Some(f) => build_with_fill(&loaded, f),
        None => loaded.build().map_err(|e| e.to_string()),
    };
    let built = match built {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let info = built.1.clone();
    let cfg = match link.config(Role::Dem, Role::Fluid) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let checkpoint = match checkpoint_plan(checkpoints, out) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // A restart says in its handshake which step it resumes at; the checkpoint is
    // checked against the scene here, before anything connects.
    let first_step = match &checkpoints.restart {
        None => 0,
        Some(path) => match dem_node::checkpoint::DemCheckpoint::load(
            path,
            plunge_proto::checkpoint::scene_hash(&loaded.source),
        ) {
            Ok((info, _)) => info.step,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        },
    };
    let plan = dem_node::coupling::CouplingPlan::new(info.step.dt, spec.substeps, info.steps);
    let me = DemAnnouncement {
        interval: plan.interval(),
        steps: plan.steps,
        first_step,
        spec,
        expected_grid: loaded.expected_fluid_grid(),
    };
    eprintln!(
        "dem-node: run {:?}, waiting for the fluid node ({} exchanges of {:.4e} s)",
        cfg.run_id, me.steps, me.interval
    );
    let (mut port, setup) = match ZenohFluidPort::connect(cfg, &me) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(3);
        }
    };
    let opts = RunOptions {
        threads,
        verbose: true,
        progress_lines,
        stop: Some(stop_flag()),
        checkpoint,
        restart: checkpoints.restart.clone(),
        built: Some(Box::new(built)),
        ..RunOptions::new(out)
    };
    let result = run_coupled(&loaded, &opts, &mut port, setup);
    let grace = if result.is_ok() { 2.0 } else { 0.0 };
    close_after(port, Duration::from_secs_f64(grace));
    report(result, out)
}

/// The last line of a run on stderr and the exit status (1 when it stopped on an error).
fn report(result: Result<RunSummary, RunError>, out: &Path) -> ExitCode {
    match result {
        Ok(s) => {
            eprintln!(
                "done: {} steps, {:.4} s simulated in {:.2} s wall; outputs in {}",
                s.steps,
                s.simulated,
                s.wall_seconds,
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
