//! `plunge run`: start the nodes a scene needs as child processes (a dry scene: the DEM
//! node alone; a coupled one: both, over Zenoh on loopback with a unique run id and a free
//! port), watch them, and say how each ended.
use crate::check::check;
use crate::nodes::NodeBinaries;
use crate::restart::{checkpoint_dir, write_manifest, RestartPoint};
use crate::supervise::{supervise, NodeSpec};
use std::io::IsTerminal;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// How to run one scene.
#[derive(Debug, Clone, Default)]
pub struct RunScene {
    /// Run id (default: made from the process id and the time; two runs never mix).
    pub run_id: Option<String>,
    /// Loopback TCP port the fluid node listens on (default: a free one).
    pub port: Option<u16>,
    /// No progress bar and no "done" line.
    pub quiet: bool,
    /// Record the exchange to `out/protocol.mcap` (the DEM node's `--record`).
    pub record: bool,
    /// Observers' endpoints: both nodes also connect to each (`--connect`), so a passive
    /// observer listening there sees both sides (`plunge_proto::observe`).
    pub observers: Vec<String>,
    /// Have both nodes write checkpoints every this many seconds of simulated time.
    pub checkpoint_every: Option<f64>,
    /// Resume the run in `out` from this checkpoint ([`crate::restart::plan_restart`]).
    pub restart: Option<RestartPoint>,
}

/// A flag set by Ctrl-C (installed once per process; later calls share it).
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
            eprintln!("warning: cannot catch Ctrl-C: {e}");
        }
        stop
    })
    .clone()
}

/// A free loopback TCP port.
pub fn free_port() -> Result<u16, String> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("no free loopback port: {e}"))
}

/// Run `scene` with the nodes it needs, outputs in `out`; `Ok(false)` when a node failed
/// (its outputs so far and launch.log are kept). `stop` (Ctrl-C) is passed on to the nodes.
pub fn run_scene(
    scene: &Path,
    out: &Path,
    bins: &NodeBinaries,
    opts: &RunScene,
    stop: &Arc<AtomicBool>,
) -> Result<bool, String> {
    let report = check(scene)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let every = match &opts.restart {
        Some(r) => {
            eprintln!(
                "plunge: resuming {} at step {} from {}",
                out.display(),
                r.step,
                r.dem.parent().unwrap_or(out).display()
            );
            Some(r.every)
        }
        None => {
            // A fresh run: the log and checkpoints of an earlier run here are not its own.
            let _ = std::fs::remove_file(out.join("launch.log"));
            let _ = std::fs::remove_dir_all(checkpoint_dir(out));
            if let Some(t) = opts.checkpoint_every {
                if !(t.is_finite() && t > 0.0) {
                    return Err(format!(
                        "--checkpoint-every {t}: a simulated time in seconds, finite and > 0"
                    ));
                }
                write_manifest(out, scene, t, report.coupled)?;
            }
            opts.checkpoint_every
        }
    };
    // The nodes' checkpoint flags: the period and folder, and the file to resume from.
    let checkpoint_args = |cmd: &mut Command, resume: Option<&Path>| {
        if let Some(t) = every {
            cmd.arg("--checkpoint-every")
                .arg(format!("{t:e}"))
                .arg("--checkpoint-dir")
                .arg(checkpoint_dir(out));
        }
        if let Some(r) = resume {
            cmd.arg("--restart").arg(r);
        }
    };
    let restart = opts.restart.as_ref();
    std::fs::copy(scene, out.join("scene.toml")).map_err(|e| {
        format!(
            "cannot copy {} into {}: {e}",
            scene.display(),
            out.display()
        )
    })?;
    let bar = !opts.quiet && std::io::stderr().is_terminal();
    let mut nodes = Vec::new();
    if report.coupled {
        let id = opts.run_id.clone().unwrap_or_else(|| {
            let ms = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_millis())
                .unwrap_or(0);
            format!("run-{}-{ms}", std::process::id())
        });
        let endpoint = format!("tcp/127.0.0.1:{}", opts.port.map_or_else(free_port, Ok)?);
        // A fresh secret per run (or the one in PLUNGE_RUN_KEY, to share it with an
        // observer), given to the nodes in their environment (not on the command line,
        // where `ps` shows it): no other process can join (docs/protocol.md §7).
        let key = match plunge_proto::auth::RunKey::from_env()? {
            Some(k) => k,
            None => plunge_proto::auth::RunKey::generate()?,
        }
        .to_hex();
        eprintln!("plunge: run {id}, fluid node on {endpoint}");
        let mut fluid = Command::new(&bins.fluid);
        fluid
            .arg("couple")
            .arg(scene)
            .arg("--out")
            .arg(out.join("fluid"))
            .args(["--run-id", &id, "--listen", &endpoint])
            .env(plunge_proto::auth::KEY_ENV, &key);
        checkpoint_args(&mut fluid, restart.and_then(|r| r.fluid.as_deref()));
        let mut dem = Command::new(&bins.dem);
        dem.arg("couple")
            .arg(scene)
            .arg("--out")
            .arg(out.join("dem"))
            .args(["--run-id", &id, "--connect", &endpoint, "--progress-lines"]);
        dem.env(plunge_proto::auth::KEY_ENV, &key);
        checkpoint_args(&mut dem, restart.map(|r| r.dem.as_path()));
        if opts.record {
            dem.arg("--record").arg(out.join("protocol.mcap"));
        }
        for o in &opts.observers {
            fluid.args(["--connect", o]);
            dem.args(["--connect", o]);
        }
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
        if opts.record {
            eprintln!("warning: --record: a dry scene exchanges nothing; no recording is made");
        }
        if !opts.observers.is_empty() {
            eprintln!("warning: --observer: a dry scene exchanges nothing to observe");
        }
        let mut dem = Command::new(&bins.dem);
        dem.arg("run")
            .arg(scene)
            .arg("--out")
            .arg(out.join("dem"))
            .arg("--quiet");
        checkpoint_args(&mut dem, restart.map(|r| r.dem.as_path()));
        nodes.push(NodeSpec {
            label: "dem",
            command: dem,
            progress: false,
        });
    }
    let outcomes = supervise(nodes, &out.join("launch.log"), stop.clone(), bar)?;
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
        if !opts.quiet {
            eprintln!("plunge: done; outputs in {}", out.display());
        }
    } else if stop.load(Ordering::Relaxed) {
        eprintln!(
            "plunge: interrupted; outputs so far and launch.log are kept in {}",
            out.display()
        );
    } else {
        eprintln!(
            "plunge: run failed; outputs so far and launch.log are in {}",
            out.display()
        );
    }
    Ok(ok)
}
