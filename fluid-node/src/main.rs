//! `fluid-node`: run a fluid-only scene, run the fluid side of a coupled scene over Zenoh,
//! or benchmark the solver.
use clap::{Parser, Subcommand};
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::output::{centreline_csv, layer_rows, VtrSeries, LAYERS_HEADER};
use fluid_node::poisson::PoissonParams;
use fluid_node::scene::FluidScene;
use fluid_node::solver::{Advection, FluidConfig, FluidSolver};
use fluid_node::Grid;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

mod couple;

#[derive(Parser)]
#[command(
    name = "fluid-node",
    version,
    about = "Plunge fluid node: porous Navier–Stokes on a MAC grid"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once per process: the size of the largest variant costs nothing worth boxing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Run a fluid-only scene; ParaView snapshots (fluid.pvd) and a centreline CSV into --out.
    Run {
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the fluid side of a coupled scene over Zenoh (listens on tcp/127.0.0.1:7447
    /// unless told otherwise); the DEM node sets the interval, the step count and the scheme.
    Couple {
        /// Scene file with a [fluid] table.
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (0 = automatic: one below 32 768 cells, where a thread pool's
        /// hand-overs cost more than they save on a shared machine; else all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        #[command(flatten)]
        checkpoints: plunge_proto::cli::CheckpointArgs,
        #[command(flatten)]
        link: plunge_proto::cli::LinkArgs,
    },
    /// 3D lid-driven cavity at Re = 100 from rest; last line `cell-steps/s: N`.
    Bench {
        /// Cells per axis.
        #[arg(long, default_value_t = 64)]
        n: usize,
        /// Timed steps.
        #[arg(long, default_value_t = 20)]
        steps: u64,
        /// Worker threads (0 = all cores).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Advection scheme: central (skew-symmetric, the default), central_advective
        /// (round 1, for comparison) or upwind.
        #[arg(long, default_value = "central", value_parser = parse_advection)]
        advection: Advection,
    },
}

/// `--advection` by its scene name (`fluid.advection`).
fn parse_advection(s: &str) -> Result<Advection, String> {
    match s {
        "central" => Ok(Advection::Central),
        "central_advective" => Ok(Advection::CentralAdvective),
        "upwind" => Ok(Advection::Upwind),
        other => Err(format!(
            "unknown advection {other:?}; allowed: central, central_advective, upwind"
        )),
    }
}

fn main() -> ExitCode {
    plunge_proto::transport::keep_large_buffers();
    match Cli::parse().command {
        Command::Run { scene, out } => match run(&scene, &out) {
            Ok(()) => ExitCode::SUCCESS,
            Err((code, msg)) => {
                eprintln!("error: {msg}");
                ExitCode::from(code)
            }
        },
        Command::Couple {
            scene,
            out,
            threads,
            checkpoints,
            link,
        } => {
            let go = || match couple::run(&scene, &out, &link, &checkpoints) {
                Ok(()) => ExitCode::SUCCESS,
                Err((code, msg)) => {
                    eprintln!("error: {msg}");
                    ExitCode::from(code)
                }
            };
            let threads = if threads == 0 {
                couple::default_threads(&scene)
            } else {
                threads
            };
            on_threads(threads, go)
        }
        Command::Bench {
            n,
            steps,
            threads,
            advection,
        } => on_threads(threads, || bench(n, steps, advection)),
    }
}

fn run(scene: &PathBuf, out: &PathBuf) -> Result<(), (u8, String)> {
    let file = scene.display().to_string();
    let text =
        std::fs::read_to_string(scene).map_err(|e| (2, format!("{file}: cannot read: {e}")))?;
    let sc = FluidScene::parse(&text, &file).map_err(|e| (2, e))?;
    let mut s = FluidSolver::new(sc.config()).map_err(|e| (2, format!("{file}: {e}")))?;
    let g = s.cfg.grid;
    s.set_void_fraction(sc.void_fraction_field())
        .map_err(|e| (2, format!("{file}: {e}")))?;
    s.drag.iter_mut().flatten().for_each(|d| *d = sc.fluid.drag);
    std::fs::create_dir_all(out).map_err(|e| (1, format!("{}: {e}", out.display())))?;
    let io = |e: std::io::Error| (1, format!("{}: {e}", out.display()));
    let mut series = VtrSeries::new(out);
    series.write(&s).map_err(io)?;
    let density = sc.fluid.density;
    let mut layers = format!("{LAYERS_HEADER}\n{}", layer_rows(&s, density));
    let interval = sc.output.interval.unwrap_or(sc.duration() / 20.0);
    let mut next = interval;
    let start = Instant::now();
    let mut pressure_iters = 0usize;
    eprintln!(
        "grid {:?} cells, h = {:?} m, nu = {:e} m2/s, first dt = {:.4e} s",
        g.n,
        g.h,
        s.cfg.viscosity,
        s.next_dt().map_err(|e| (2, e.to_string()))?
    );
    let result = loop {
        if s.time >= sc.duration() - 1e-12 {
            break Ok(());
        }
        if let Some(r) = &sc.fluid.inflow_ramp {
            r.apply(&mut s);
        }
        // The last step is cut to end on the duration (issue 14: a 0.01 s run ended at
        // 26 s after one whole step of a fixed dt).
        let left = sc.duration() - s.time;
        let step = match s.next_dt() {
            Ok(dt) if dt > left => s.step_by(left),
            Ok(dt) => s.step_by(dt),
            Err(e) => Err(e),
        };
        if let Err(e) = step {
            break Err(e);
        }
        pressure_iters += s.last_pressure.iterations;
        if s.time >= next - 1e-12 {
            series.write(&s).map_err(io)?;
            layers.push_str(&layer_rows(&s, density));
            next += interval;
        }
    };
    std::fs::write(out.join("layers.csv"), &layers).map_err(io)?;
    std::fs::write(out.join("centreline.csv"), centreline_csv(&s)).map_err(io)?;
    let wall = start.elapsed().as_secs_f64();
    eprintln!(
        "{} steps to t = {:.4} s in {:.2} s wall ({:.3e} cell-steps/s), {:.1} pressure iterations per step, max continuity error {:.2e} 1/s",
        s.steps,
        s.time,
        wall,
        g.cells() as f64 * s.steps as f64 / wall.max(1e-12),
        pressure_iters as f64 / s.steps.max(1) as f64,
        s.max_continuity_error()
    );
    result.map_err(|e| {
        (
            1,
            format!("{e} (snapshots up to this point are in {})", out.display()),
        )
    })
}

fn bench(n: usize, steps: u64, advection: Advection) -> ExitCode {
    let mut b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    b.0[2][1] = Bc::NoSlip {
        velocity: [1.0, 0.0, 0.0],
    };
    let cfg = FluidConfig {
        grid: Grid::new([n, n, n], [1.0; 3], [0.0; 3]),
        boundaries: b,
        viscosity: 0.01,
        body_force: [0.0; 3],
        cfl: 0.5,
        dt: None,
        advection,
        poisson: PoissonParams {
            tolerance: 1e-6,
            ..PoissonParams::default()
        },
    };
    let mut s = match FluidSolver::new(cfg) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    eprintln!(
        "fluid-node bench: 3D lid-driven cavity Re = 100, {n}^3 cells, {steps} steps, {} thread(s), {advection:?} advection",
        rayon::current_num_threads()
    );
    // Two warm-up steps (the first pressure solves from rest are the hardest).
    for _ in 0..2 {
        if let Err(e) = s.step() {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    }
    let start = Instant::now();
    let mut iters = 0;
    for _ in 0..steps {
        if let Err(e) = s.step() {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
        iters += s.last_pressure.iterations;
    }
    let wall = start.elapsed().as_secs_f64();
    println!("wall: {wall:.3} s, {:.3} s/step", wall / steps as f64);
    println!(
        "pressure iterations per step: {:.1}",
        iters as f64 / steps as f64
    );
    println!("stages (incl. warm-up): {}", s.timings.summary());
    println!(
        "cell-steps/s: {:.0}",
        (n * n * n) as f64 * steps as f64 / wall
    );
    ExitCode::SUCCESS
}

/// Run `f` on a pool of `threads` workers (0 = all cores). More than the machine's cores are
/// clipped to them (issue 14: 100 000 workers hung); the results do not depend on the count.
fn on_threads(threads: usize, f: impl FnOnce() -> ExitCode + Send) -> ExitCode {
    if threads == 0 {
        return f();
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.min(cores);
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(f),
        Err(e) => {
            eprintln!("error: cannot start {threads} threads: {e}");
            ExitCode::from(1)
        }
    }
}
