//! `plunge`: check a scene, or run it with the nodes it needs (a dry scene runs the DEM
//! node alone; a scene with `[fluid]` and `[coupling]` runs both, coupled over Zenoh on
//! loopback in peer mode, no router needed).
use clap::{Parser, Subcommand};
use plunge_launch::check::check;
use plunge_launch::nodes::locate;
use plunge_launch::supervise::{supervise, NodeSpec};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "plunge",
    version,
    about = "Plunge: granular material dumped into water, DEM and porous flow coupled over Zenoh"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene: the nodes it needs as child processes, outputs in --out (dem/, fluid/,
    /// launch.log, scene.toml).
    Run {
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Run id (default: made from the process id and the time; two runs never mix).
        #[arg(long)]
        run_id: Option<String>,
        /// Loopback TCP port the fluid node listens on (default: a free one).
        #[arg(long)]
        port: Option<u16>,
        /// DEM node program (default: dem-node next to plunge).
        #[arg(long)]
        dem_bin: Option<PathBuf>,
        /// Fluid node program (default: fluid-node next to plunge).
        #[arg(long)]
        fluid_bin: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scene for both nodes and print the effects, steps and warnings.
    Check { scene: PathBuf },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
    /// The share of a coupled step spent in the exchange: the scene in one process and over
    /// Zenoh (serial scheme, one thread per node); last line `exchange share ...: N %`.
    Coupling {
        scene: PathBuf,
        /// Scratch directory for the two runs' outputs.
        #[arg(long, default_value = "runs/bench-coupling")]
        out: PathBuf,
        /// Runs of each kind; the fastest of each counts.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
}

fn free_port() -> Result<u16, String> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("no free loopback port: {e}"))
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Cmd::Check { scene } => match check(&scene) {
            Ok(r) => {
                for l in &r.lines {
                    println!("{l}");
                }
                for w in &r.warnings {
                    println!("warning: {w}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Bench {
            what: BenchCmd::Coupling { scene, out, repeat },
        } => match locate(None, None)
            .and_then(|bins| plunge_launch::bench::coupling_cost(&scene, &out, &bins, repeat))
        {
            Ok(c) => {
                println!("scene: {}", scene.display());
                println!("{}", c.report());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
            }
        },
        Cmd::Run {
            scene,
            out,
            run_id,
            port,
            dem_bin,
            fluid_bin,
            quiet,
        } => match run(&scene, &out, run_id, port, dem_bin, fluid_bin, quiet) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
    }
}

fn run(
    scene: &Path,
    out: &Path,
    run_id: Option<String>,
    port: Option<u16>,
    dem_bin: Option<PathBuf>,
    fluid_bin: Option<PathBuf>,
    quiet: bool,
) -> Result<ExitCode, String> {
    let report = check(scene)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let bins = locate(dem_bin, fluid_bin)?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    std::fs::copy(scene, out.join("scene.toml")).map_err(|e| {
        format!(
            "cannot copy {} into {}: {e}",
            scene.display(),
            out.display()
        )
    })?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("warning: cannot catch Ctrl-C: {e}");
    }
    let bar = !quiet && std::io::stderr().is_terminal();
    let mut nodes = Vec::new();
    if report.coupled {
        let id = run_id.unwrap_or_else(|| {
            let ms = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_millis())
                .unwrap_or(0);
            format!("run-{}-{ms}", std::process::id())
        });
        let endpoint = format!("tcp/127.0.0.1:{}", port.map_or_else(free_port, Ok)?);
        eprintln!("plunge: run {id}, fluid node on {endpoint}");
        let mut fluid = Command::new(&bins.fluid);
        fluid
            .arg("couple")
            .arg(scene)
            .arg("--out")
            .arg(out.join("fluid"))
            .args(["--run-id", &id, "--listen", &endpoint]);
        let mut dem = Command::new(&bins.dem);
        dem.arg("couple")
            .arg(scene)
            .arg("--out")
            .arg(out.join("dem"))
            .args(["--run-id", &id, "--connect", &endpoint, "--progress-lines"]);
        nodes.push(NodeSpec {
            label: "fluid",
            command: fluid,
            progress: false,
        });
        nodes.push(NodeSpec {
            label: "dem",
            command: dem,
            progress: true,
        });
    } else {
        let mut dem = Command::new(&bins.dem);
        dem.arg("run")
            .arg(scene)
            .arg("--out")
            .arg(out.join("dem"))
            .arg("--quiet");
        nodes.push(NodeSpec {
            label: "dem",
            command: dem,
            progress: false,
        });
    }
    let outcomes = supervise(nodes, &out.join("launch.log"), stop, bar)?;
    let mut ok = true;
    for o in &outcomes {
        if !o.ok() {
            ok = false;
            let how = match (o.killed, o.status) {
                (true, _) => "was killed after its peer stopped".to_string(),
                (false, Some(s)) => format!("ended with {s}"),
                (false, None) => "ended in an unknown way".to_string(),
            };
            eprintln!("plunge: the {} node {how}", o.label);
        }
    }
    if ok {
        eprintln!("plunge: done; outputs in {}", out.display());
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "plunge: run failed; outputs so far and launch.log are in {}",
            out.display()
        );
        Ok(ExitCode::from(1))
    }
}
