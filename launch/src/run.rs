//! `plunge run`: start the nodes a scene needs as child processes (a dry scene: the DEM
//! node alone; a coupled one: both, over Zenoh on loopback with a unique run id and a free
//! port), watch them, and say how each ended.
use crate::check::{check, CheckReport};
use crate::nodes::NodeBinaries;
use crate::restart::{checkpoint_dir, write_manifest, RestartPoint};
use crate::supervise::{supervise, Live, NodeSpec, Supervision};
use std::io::IsTerminal;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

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
    /// The run key (hex); default PLUNGE_RUN_KEY or a fresh one.
    pub key: Option<String>,
    /// A role (`dem` or `fluid`) taken by an outside participant: that node is not
    /// started, and ours listens on the run's endpoint for it to join with the run key.
    pub external: Option<String>,
    /// Seconds our node waits for its peer's handshake (the node's `--peer-timeout`;
    /// default its own 30 s).
    pub peer_timeout: Option<f64>,
    /// Kept current while the run goes (the service's `plunge watch`).
    pub live: Option<Arc<Mutex<Live>>>,
    /// The nodes stop (SIGINT) if the process that started them dies.
    pub stop_with_parent: bool,
    /// The address the run's endpoint binds to (default 127.0.0.1); any other than a
    /// loopback one lets a participant on another host join, and gives the nodes
    /// `--allow-remote`.
    pub host: Option<String>,
    /// The DEM node's `--threads` (default: the scene's `run.threads`).
    pub dem_threads: Option<usize>,
    /// The fluid node's `--threads` (default: its automatic choice).
    pub fluid_threads: Option<usize>,
    /// Both nodes' Zenoh lease (ms; default their 2000): raise it on links with pauses.
    pub lease_ms: Option<u64>,
    /// Run a Zenoh router on the run's endpoint for the run ([`plunge_proto::router`]):
    /// both our nodes (and an outside participant) connect to it, none listens.
    pub router: bool,
}

/// A flag set by Ctrl-C (installed once per process; later calls share it).
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        // The first Ctrl-C or SIGTERM stops the run cleanly (the nodes finish their step
        // and keep their outputs); a second one quits at once, for work that does not look
        // at the flag (a long pour while a scene is checked).
        if let Err(e) = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::Relaxed) {
                eprintln!("plunge: stopped at once (second signal)");
                std::process::exit(130);
            }
        }) {
            eprintln!("warning: cannot catch Ctrl-C: {e}");
        }
        stop
    })
    .clone()
}

/// A free loopback TCP port.
pub fn free_port() -> Result<u16, String> {
    free_port_on("127.0.0.1")
}

/// The Zenoh TCP locator of `host:port` (an IPv6 address bracketed: tcp/[::1]:7447).
pub fn tcp_locator(host: &str, port: u16) -> String {
    if host.contains(':') {
        format!("tcp/[{host}]:{port}")
    } else {
        format!("tcp/{host}:{port}")
    }
}

/// A free TCP port on the address `host` (one of this machine's).
pub fn free_port_on(host: &str) -> Result<u16, String> {
    let ip: std::net::IpAddr = host
        .parse()
        .map_err(|e| format!("{host}: not an IP address of this host: {e}"))?;
    std::net::TcpListener::bind((ip, 0))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("no free port on {host}: {e}"))
}

/// The fills the check poured, written to `OUT/poured.toml` and given to the DEM node
/// (`--fill`), which then does not pour again (decision 61); a stale file is removed.
fn hand_on_fill(dem: &mut Command, report: &CheckReport, out: &Path) -> Result<(), String> {
    let fill_file = out.join("poured.toml");
    match &report.poured {
        Some(f) => {
            f.save(&fill_file)?;
            dem.arg("--fill").arg(&fill_file);
        }
        None => {
            let _ = std::fs::remove_file(&fill_file);
        }
    }
    Ok(())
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
    // The run's router, if it has one: kept until the nodes have ended.
    let mut router = None;
    if report.coupled {
        let id = opts.run_id.clone().unwrap_or_else(|| {
            let ms = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_millis())
                .unwrap_or(0);
            format!("run-{}-{ms}", std::process::id())
        });
        let host = opts.host.as_deref().unwrap_or("127.0.0.1");
        let port = match opts.port {
            Some(p) => p,
            None => free_port_on(host)?,
        };
        let endpoint = tcp_locator(host, port);
        let remote = !plunge_proto::cli::is_local(&endpoint);
        // A fresh secret per run (or the one in PLUNGE_RUN_KEY, to share it with an
        // observer), given to the nodes in their environment (not on the command line,
        // where `ps` shows it): no other process can join (docs/protocol.md §7).
        let key = match &opts.key {
            Some(k) => k.clone(),
            None => match plunge_proto::auth::RunKey::from_env()? {
                Some(k) => k,
                None => plunge_proto::auth::RunKey::generate()?,
            }
            .to_hex(),
        };
        let external = opts.external.as_deref();
        if opts.router && !opts.observers.is_empty() {
            return Err(
                "--observer with --router: an observer joins the run's router as a client instead (its endpoint is printed)"
                    .into(),
            );
        }
        if let Some(role) = external {
            if role != "dem" && role != "fluid" {
                return Err(format!("external role `{role}`: dem or fluid"));
            }
        }
        match (external, opts.router) {
            (Some(role), false) => {
                eprintln!("plunge: run {id} waits for an outside {role} participant on {endpoint}")
            }
            (Some(role), true) => eprintln!(
                "plunge: run {id} waits for an outside {role} participant: it joins the run's router with --router {endpoint}"
            ),
            (None, false) => eprintln!("plunge: run {id}, fluid node on {endpoint}"),
            (None, true) => {}
        }
        router = match opts.router {
            true => {
                let k = plunge_proto::auth::RunKey::from_hex(&key)?;
                let r = plunge_proto::router::RunRouter::open(
                    &endpoint,
                    Some(&k),
                    opts.lease_ms.unwrap_or(2000),
                )
                .map_err(|e| e.to_string())?;
                eprintln!("plunge: run {id} routed through a Zenoh router on {endpoint}");
                Some(r)
            }
            false => None,
        };
        let fluid_link = if router.is_some() {
            "--router"
        } else {
            "--listen"
        };
        let mut fluid = Command::new(&bins.fluid);
        fluid
            .arg("couple")
            .arg(scene)
            .arg("--out")
            .arg(out.join("fluid"))
            .args(["--run-id", &id, fluid_link, &endpoint])
            .env(plunge_proto::auth::KEY_ENV, &key);
        checkpoint_args(&mut fluid, restart.and_then(|r| r.fluid.as_deref()));
        let mut dem = Command::new(&bins.dem);
        // With an outside fluid participant the DEM node listens where it will connect;
        // through a router both connect to it.
        let dem_link = match (router.is_some(), external == Some("fluid")) {
            (true, _) => "--router",
            (false, true) => "--listen",
            (false, false) => "--connect",
        };
        dem.arg("couple")
            .arg(scene)
            .arg("--out")
            .arg(out.join("dem"))
            .args(["--run-id", &id, dem_link, &endpoint, "--progress-lines"]);
        for c in [&mut fluid, &mut dem] {
            if let Some(t) = opts.peer_timeout {
                c.arg("--peer-timeout").arg(format!("{t}"));
            }
            if remote {
                c.arg("--allow-remote");
            }
            if let Some(ms) = opts.lease_ms {
                c.arg("--lease-ms").arg(ms.to_string());
            }
        }
        if let Some(n) = opts.fluid_threads {
            fluid.arg("--threads").arg(n.to_string());
        }
        if let Some(n) = opts.dem_threads {
            dem.arg("--threads").arg(n.to_string());
        }
        dem.env(plunge_proto::auth::KEY_ENV, &key);
        hand_on_fill(&mut dem, &report, out)?;
        checkpoint_args(&mut dem, restart.map(|r| r.dem.as_path()));
        if opts.record {
            dem.arg("--record").arg(out.join("protocol.mcap"));
        }
        for o in &opts.observers {
            fluid.args(["--connect", o]);
            dem.args(["--connect", o]);
        }
        if external != Some("fluid") {
            nodes.push(NodeSpec {
                label: "fluid",
                command: fluid,
                progress: false,
            });
        }
        if external != Some("dem") {
            nodes.push(NodeSpec {
                label: "dem",
                command: dem,
                progress: true,
            });
        }
    } else {
        if let Some(role) = &opts.external {
            return Err(format!(
                "external role `{role}`: a dry scene has no fluid and no exchange to join"
            ));
        }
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
        if let Some(n) = opts.dem_threads {
            dem.arg("--threads").arg(n.to_string());
        }
        hand_on_fill(&mut dem, &report, out)?;
        checkpoint_args(&mut dem, restart.map(|r| r.dem.as_path()));
        nodes.push(NodeSpec {
            label: "dem",
            command: dem,
            progress: false,
        });
    }
    let how = Supervision {
        show_bar: bar,
        live: opts.live.clone(),
        stop_with_parent: opts.stop_with_parent,
    };
    let outcomes = supervise(nodes, &out.join("launch.log"), stop.clone(), &how)?;
    drop(router);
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
