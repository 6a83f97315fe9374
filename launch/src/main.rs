//! `plunge`: check a scene, or run it with the nodes it needs (a dry scene runs the DEM
//! node alone; a scene with `[fluid]` and `[coupling]` runs both, coupled over Zenoh on
//! loopback in peer mode, no router needed).
use clap::{Parser, Subcommand};
use plunge_launch::check::check;
use plunge_launch::nodes::locate;
use plunge_launch::run::{ctrl_c_flag, run_scene, RunScene};
use plunge_launch::study::paper::{self, PaperStudy};
use std::path::PathBuf;
use std::process::ExitCode;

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
        /// Scene file (with --restart: optional, and then it must be the run's scene).
        #[arg(required_unless_present = "restart")]
        scene: Option<PathBuf>,
        /// Output folder (created; an earlier run's files there are replaced).
        #[arg(long, required_unless_present = "restart")]
        out: Option<PathBuf>,
        /// Both nodes write a checkpoint every T seconds of simulated time (rounded to
        /// whole coupling steps) into OUT/checkpoints, to resume with --restart.
        #[arg(long, value_name = "T")]
        checkpoint_every: Option<f64>,
        /// Resume the run in folder DIR from its last complete checkpoint (the scene must
        /// be unchanged); outputs continue where the checkpoint left them.
        #[arg(long, value_name = "DIR", conflicts_with = "checkpoint_every")]
        restart: Option<PathBuf>,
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
        /// Record the exchange (both sides, as the DEM node sees it) to OUT/protocol.mcap
        /// (`plunge protocol show|check|replay` and Foxglove read it).
        #[arg(long)]
        record: bool,
        /// A passive observer's endpoint (repeatable): both nodes also connect to it, so an
        /// observer listening there (the link library's plunge_observer_open, the Python
        /// package's Observer) sees both sides from the first message (docs/protocol.md).
        #[arg(long, value_name = "ENDPOINT")]
        observer: Vec<String>,
        /// The DEM node's worker threads (default: the scene's run.threads; 0 = all cores).
        #[arg(long, value_name = "N")]
        dem_threads: Option<usize>,
        /// The fluid node's worker threads (default 0: automatic, one below 32 768 cells).
        #[arg(long, value_name = "N")]
        fluid_threads: Option<usize>,
        /// Both nodes' Zenoh lease in ms (default 2000): a peer silent this long is gone.
        #[arg(long, value_name = "MS")]
        lease_ms: Option<u64>,
        /// Route the exchange through a Zenoh router on the run's endpoint, run by this
        /// process for the run; both nodes connect to it (docs/service.md, Across hosts).
        #[arg(long)]
        router: bool,
    },
    /// The coupling service: a long-running process that takes runs over Zenoh, queues
    /// them within a core budget, runs and tracks them (docs/service.md).
    Serve(plunge_launch::service::cli::ServeArgs),
    /// Send a scene to a service; prints the run id.
    Submit(plunge_launch::service::cli::SubmitArgs),
    /// Take roles for a service on this host: starts our node for each run placed on this
    /// agent (`plunge submit --external ROLE --agent NAME`) and keeps its outputs here.
    Agent(plunge_launch::service::cli::AgentArgs),
    /// A service's runs: state, progress, wall time, reason or outputs.
    Runs(plunge_launch::service::cli::RunsArgs),
    /// Follow one run of a service until it ends (exit status 0 when it is done).
    Watch {
        /// Run id (from `plunge submit` or `plunge runs`).
        run: String,
        #[command(flatten)]
        addr: plunge_launch::service::cli::ServiceAddr,
    },
    /// Cancel a run: a queued one at once; a running one stops at its next step and keeps
    /// its outputs.
    Cancel {
        /// Run id.
        run: String,
        #[command(flatten)]
        addr: plunge_launch::service::cli::ServiceAddr,
    },
    /// Queue a failed or cancelled run of a service again, from its last complete
    /// checkpoint (it must have been submitted with --checkpoint-every).
    Resume {
        /// Run id.
        run: String,
        #[command(flatten)]
        addr: plunge_launch::service::cli::ServiceAddr,
    },
    /// Protocol recordings: show, check offline, or replay one side against a live node.
    Protocol {
        #[command(subcommand)]
        what: ProtocolCmd,
    },
    /// Validate a scene for both nodes and print the effects, steps and warnings.
    Check { scene: PathBuf },
    /// Write an OpenFOAM case for plungeFoam, the OpenFOAM fluid participant, from a
    /// coupled scene's [fluid] table (docs/openfoam.md); then `blockMesh -case OUT`.
    FoamCase {
        /// Coupled scene file.
        scene: PathBuf,
        /// Case folder (created).
        #[arg(long)]
        out: PathBuf,
    },
    /// Studies: runs of a scene set and a report (Markdown + PNG).
    Study {
        #[command(subcommand)]
        what: StudyCmd,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
}

#[derive(Subcommand)]
enum StudyCmd {
    /// The paper's scene set (launch/scenes/paper/): figures 5, 6, 7, 2 mm vs 3 mm, the
    /// Murota check, and the five trends of MODEL.md §4 as holds / does not hold
    /// (report.md, trends.csv, PNGs). Exit status 1 when a trend does not hold.
    Paper {
        #[arg(long, default_value = "runs/study-paper")]
        out: PathBuf,
        /// Folder of the scene set.
        #[arg(long, default_value_os_t = plunge_launch::scenes_dir().join("paper"))]
        scenes: PathBuf,
        /// Simulated time of each wet run (s); default the scenes' 0.8 s. CI uses 0.5.
        #[arg(long)]
        duration: Option<f64>,
        /// Only rebuild the report from the runs already in --out.
        #[arg(long)]
        report_only: bool,
    },
    /// Is a cloud of fine beads a turbulent thermal? The scene (default the shipped
    /// thermal_fine_beads.toml: 0.25 mm beads as 3 mm parcels) on its grid and on 0.8 and
    /// 1.2 times its cells per axis, and with its parcels made beads (the control):
    /// entrainment coefficient α, w (z − z0)/√B against the integral thermal model (report.md,
    /// thermal.csv, thermal.png; docs/cloud-physics.md §9), and the fall-out depth of 1 mm
    /// beads in a deeper tank against Bush et al. (2003). About 20 minutes here.
    Thermal {
        #[arg(long, default_value_os_t = plunge_launch::study::thermal::default_scene())]
        scene: PathBuf,
        /// The fall-out run: a deeper tank (default the shipped fallout_1mm.toml: 1 mm beads
        /// as parcels in 60 cm of water), against Bush et al.'s fall-out law.
        #[arg(long, default_value_os_t = plunge_launch::study::thermal::default_fallout_scene())]
        fallout_scene: PathBuf,
        #[arg(long, default_value = "runs/study-thermal")]
        out: PathBuf,
        /// Only rebuild the report from the runs already in --out.
        #[arg(long)]
        report_only: bool,
    },
    /// What accuracy costs in time: the scene's accuracy knobs varied one at a time (DEM
    /// step fraction, Young's modulus, coupling interval, cell size, void-fraction method,
    /// quasi-2D), each a real run; cost.md, cost.csv and cost.png (error vs wall time).
    Cost {
        scene: PathBuf,
        #[arg(long, default_value = "runs/study-cost")]
        out: PathBuf,
        /// Simulated time of each run (s); default the scene's.
        #[arg(long)]
        duration: Option<f64>,
        /// Two settings per knob and no real-glass (E = 6.3e10 Pa) run.
        #[arg(long)]
        quick: bool,
        /// Only rebuild the table, report and plot from the runs already in --out.
        #[arg(long)]
        report_only: bool,
    },
}

#[derive(Subcommand)]
enum ProtocolCmd {
    /// Channels, message counts and sizes, the run id, the span, STOP/ERROR messages.
    Show { recording: PathBuf },
    /// Every message through the decoders and the protocol's rules (handshakes, frame
    /// checks, step sequence, ledger, STOP); exit status 1 on any violation.
    Check {
        recording: PathBuf,
        /// File holding the run's key: every MAC is checked too (default: PLUNGE_RUN_KEY,
        /// if set).
        #[arg(long, value_name = "FILE")]
        key_file: Option<PathBuf>,
    },
    /// Play one side of a recording against a live node of the other side, started with
    /// the recording's run id; the live node's frames are compared with the recorded ones
    /// (exit status 1 when one differs).
    Replay {
        recording: PathBuf,
        /// The side the recording plays: fluid (a live DEM node connects) or dem.
        #[arg(long = "as", default_value = "fluid", value_parser = ["fluid", "dem"])]
        role: String,
        /// Zenoh locator to listen on (default for --as fluid: tcp/127.0.0.1:7447).
        #[arg(long)]
        listen: Vec<String>,
        /// Zenoh locator of the live node (default for --as dem: tcp/127.0.0.1:7447).
        #[arg(long)]
        connect: Vec<String>,
        /// Seconds to wait for the live node.
        #[arg(long, default_value_t = 30.0)]
        peer_timeout: f64,
        /// File holding the live run's key (default: PLUNGE_RUN_KEY, if set).
        #[arg(long, value_name = "FILE")]
        key_file: Option<PathBuf>,
    },
    /// Drive a participant through every rule of docs/protocol.md (the suite plays the
    /// other role, breaks one thing per case) and print a pass/fail table, one row per rule;
    /// exit status 1 when a rule fails.
    Conform(ConformArgs),
    /// A fault-injection proxy between the two nodes of a run: the DEM node connects to it,
    /// it connects to the fluid node, and it forwards every message except the ones a
    /// --fault picks (docs/protocol-kit.md, "Proxy").
    Proxy(ProxyArgs),
}

#[derive(clap::Args)]
struct ProxyArgs {
    /// The run id both nodes were started with.
    #[arg(long)]
    run_id: String,
    /// Where the proxy listens for the DEM node (give it --connect to this).
    #[arg(long, default_value = "tcp/127.0.0.1:7448")]
    dem_side: String,
    /// Where the fluid node listens.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    fluid_side: String,
    /// A fault, KIND[:SENDER-TOPIC][@STEP][,KEY=VALUE] (repeatable). KIND: delay (ms=300),
    /// drop, duplicate, reorder, corrupt (part=fields|header|ledger), truncate, stall,
    /// disconnect (:dem or :fluid); SENDER-TOPIC: dem-frame, fluid-frame, dem-handshake,
    /// fluid-handshake, dem-control, fluid-control (default: frames); STEP: a number or
    /// "last". E.g. drop:fluid-frame@3, corrupt:dem-frame@2,part=ledger, stall@4.
    #[arg(long = "fault", value_name = "FAULT")]
    faults: Vec<String>,
    /// Seal an altered frame again with the session key, so that the receiver's own checks
    /// (checksum, decoding) must find the fault, not its MAC check.
    #[arg(long)]
    reseal: bool,
    /// File holding the run key (default: PLUNGE_RUN_KEY, if set).
    #[arg(long, value_name = "FILE")]
    key_file: Option<PathBuf>,
    /// Zenoh lease of the proxy's sessions (ms).
    #[arg(long, default_value_t = 2000)]
    lease_ms: u64,
    /// Seconds to wait for both nodes.
    #[arg(long, default_value_t = 30.0)]
    peer_timeout: f64,
}

#[derive(clap::Args)]
struct ConformArgs {
    /// Our own node in the role: dem or fluid (started for each case).
    #[arg(long, value_parser = ["dem", "fluid"], conflicts_with_all = ["command", "endpoint"])]
    ours: Option<String>,
    /// The participant's role (with --command or --endpoint).
    #[arg(long, value_parser = ["dem", "fluid"])]
    role: Option<String>,
    /// Start the participant with this command for each case (split on spaces; {endpoint}
    /// is where it connects, {run_id} and {out} are filled in; the run key is in
    /// PLUNGE_RUN_KEY).
    #[arg(long, conflicts_with = "endpoint")]
    command: Option<String>,
    /// The participant listens here (tcp/HOST:PORT) and is restarted by its owner after
    /// each case; rules only its exit status can show are not judged.
    #[arg(long, requires = "run_id")]
    endpoint: Option<String>,
    /// The participant's run id (with --endpoint).
    #[arg(long)]
    run_id: Option<String>,
    /// A coupled scene: its [fluid] table is the grid the suite announces as the fluid side
    /// (and the scene our DEM node runs).
    #[arg(long, default_value_os_t = plunge_launch::scenes_dir().join("conform.toml"))]
    scene: PathBuf,
    /// Folder for the participant's outputs and logs, one per case.
    #[arg(long, default_value = "runs/conform")]
    out: PathBuf,
    /// Only these rules (repeatable; ids as in the table).
    #[arg(long)]
    only: Vec<String>,
    /// Seconds the participant may take to react to a fault.
    #[arg(long, default_value_t = 5.0)]
    limit: f64,
    /// Run without a key (the rules of §7 are not judged); default: a fresh key per suite,
    /// or the one in --key-file / PLUNGE_RUN_KEY.
    #[arg(long, conflicts_with = "key_file")]
    no_key: bool,
    /// File holding the run key.
    #[arg(long, value_name = "FILE")]
    key_file: Option<PathBuf>,
    /// Also write the table as Markdown to this file.
    #[arg(long, value_name = "FILE.md")]
    markdown: Option<PathBuf>,
}

#[derive(Subcommand)]
enum BenchCmd {
    /// What each effect costs, and that an effect switched off costs nothing: the scene as
    /// given, each effect left out of an `effects` list, and each turned off in its own table
    /// (one process, one thread; fastest of --repeat runs).
    Effects {
        #[arg(default_value_os_t = plunge_launch::scenes_dir().join("bench_effects.toml"))]
        scene: PathBuf,
        #[arg(long, default_value = "runs/bench-effects")]
        out: PathBuf,
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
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

/// The run key from `--key-file`, else from PLUNGE_RUN_KEY, else none.
fn run_key(file: Option<&std::path::Path>) -> Result<Option<plunge_proto::auth::RunKey>, String> {
    match file {
        Some(p) => plunge_proto::auth::RunKey::from_file(p).map(Some),
        None => plunge_proto::auth::RunKey::from_env(),
    }
}

/// Exit 0 when `ok`, else 1 (a check that ran and failed).
fn passed(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// Print `e` and exit 2 (the command could not run).
fn error(e: &str) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// `plunge protocol …`.
fn protocol(what: ProtocolCmd) -> ExitCode {
    use plunge_launch::protocol;
    match what {
        ProtocolCmd::Show { recording } => match protocol::show(&recording) {
            Ok(lines) => {
                for l in lines {
                    println!("{l}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        ProtocolCmd::Check {
            recording,
            key_file,
        } => match run_key(key_file.as_deref())
            .and_then(|key| protocol::check(&recording, key.as_ref()))
        {
            Ok(r) => {
                for l in &r.lines {
                    println!("ok: {l}");
                }
                for p in &r.problems {
                    println!("FAIL: {p}");
                }
                passed(r.problems.is_empty())
            }
            Err(e) => error(&e),
        },
        ProtocolCmd::Replay {
            recording,
            role,
            listen,
            connect,
            peer_timeout,
            key_file,
        } => {
            let key = match run_key(key_file.as_deref()) {
                Ok(k) => k,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let role = if role == "dem" {
                plunge_proto::msg::Role::Dem
            } else {
                plunge_proto::msg::Role::Fluid
            };
            let mut endpoints = plunge_proto::transport::Endpoints { listen, connect };
            if endpoints.listen.is_empty() && endpoints.connect.is_empty() {
                let d = plunge_proto::cli::DEFAULT_ENDPOINT.to_string();
                match role {
                    plunge_proto::msg::Role::Dem => endpoints.connect.push(d),
                    _ => endpoints.listen.push(d),
                }
            }
            if !(peer_timeout.is_finite() && peer_timeout > 0.0) {
                eprintln!("error: --peer-timeout is {peer_timeout}; must be seconds > 0");
                return ExitCode::from(2);
            }
            let opts = protocol::Replay {
                role,
                endpoints,
                peer_timeout: std::time::Duration::from_secs_f64(peer_timeout),
                key,
            };
            match protocol::replay(&recording, &opts) {
                Ok(r) => {
                    println!(
                        "replayed {} frames; {} live frames compared, {} differ{}",
                        r.sent,
                        r.compared,
                        r.differing.len(),
                        r.differing
                            .first()
                            .map_or(String::new(), |s| format!(" (first at step {s})"))
                    );
                    passed(r.differing.is_empty())
                }
                Err(e) => error(&e),
            }
        }
        ProtocolCmd::Conform(a) => conform(a),
        ProtocolCmd::Proxy(a) => proxy(a),
    }
}

/// `plunge protocol proxy`: exit 0 when every fault fired, 1 when one never matched a
/// message, 2 when it could not run.
fn proxy(a: ProxyArgs) -> ExitCode {
    use plunge_launch::proxy::{self, fault::Fault, Options};
    let faults: Result<Vec<Fault>, String> = a.faults.iter().map(|f| Fault::parse(f)).collect();
    let faults = match faults {
        Ok(f) => f,
        Err(e) => return error(&e),
    };
    use plunge_launch::relay::tcp_addr;
    let (dem_side, fluid_side) = match (
        tcp_addr("--dem-side", &a.dem_side),
        tcp_addr("--fluid-side", &a.fluid_side),
    ) {
        (Ok(d), Ok(f)) => (d, f),
        (Err(e), _) | (_, Err(e)) => return error(&e),
    };
    if !(a.peer_timeout.is_finite() && a.peer_timeout > 0.0) {
        return error(&format!(
            "--peer-timeout is {}; must be seconds > 0",
            a.peer_timeout
        ));
    }
    let key = match run_key(a.key_file.as_deref()) {
        Ok(k) => k,
        Err(e) => return error(&e),
    };
    let opts = Options {
        run_id: a.run_id,
        dem_side,
        fluid_side,
        faults,
        key,
        reseal: a.reseal,
        lease_ms: a.lease_ms,
        startup: std::time::Duration::from_secs_f64(a.peer_timeout),
    };
    match proxy::run(&opts, &mut |l| eprintln!("{l}")) {
        Ok(r) => {
            println!(
                "proxy: forwarded {} message(s) to the DEM node, {} to the fluid node; {} fault(s) fired",
                r.forwarded[0],
                r.forwarded[1],
                r.fired.len()
            );
            for f in &r.fired {
                println!("  {f}");
            }
            for f in &r.unfired {
                println!("  fault {f}: never matched a message");
            }
            passed(r.unfired.is_empty())
        }
        Err(e) => error(&e),
    }
}

/// `plunge protocol conform`.
fn conform(a: ConformArgs) -> ExitCode {
    use plunge_launch::conform::{self, Options, Target};
    use plunge_proto::msg::Role;
    let role_of = |r: &str| if r == "dem" { Role::Dem } else { Role::Fluid };
    let (role, target) =
        match (&a.ours, &a.command, &a.endpoint, &a.role) {
            (Some(which), _, _, _) => {
                let bins = match plunge_launch::nodes::locate(None, None) {
                    Ok(b) => b,
                    Err(e) => return error(&e),
                };
                let bin = if which == "dem" { bins.dem } else { bins.fluid };
                let scene = a.scene.display().to_string();
                let argv = [
                    bin.display().to_string(),
                    "couple".into(),
                    scene,
                    "--out".into(),
                    "{out}".into(),
                    "--run-id".into(),
                    "{run_id}".into(),
                    "--connect".into(),
                    "{endpoint}".into(),
                    "--peer-timeout".into(),
                    "20".into(),
                ];
                (role_of(which), Target::Command(argv.to_vec()))
            }
            (None, Some(cmd), None, Some(r)) => (
                role_of(r),
                Target::Command(cmd.split_whitespace().map(String::from).collect()),
            ),
            (None, None, Some(ep), Some(r)) => (
                role_of(r),
                Target::Endpoint {
                    endpoint: ep.clone(),
                    run_id: a.run_id.clone().unwrap_or_default(),
                },
            ),
            _ => return error(
                "say which participant: --ours dem|fluid, or --role dem|fluid with --command CMD \
                 or --endpoint tcp/HOST:PORT --run-id ID",
            ),
        };
    if !(a.limit.is_finite() && a.limit > 0.0) {
        return error(&format!("--limit is {}; must be seconds > 0", a.limit));
    }
    let key = if a.no_key {
        None
    } else {
        match run_key(a.key_file.as_deref()) {
            Ok(Some(k)) => Some(k),
            Ok(None) => match plunge_proto::auth::RunKey::generate() {
                Ok(k) => Some(k),
                Err(e) => return error(&e),
            },
            Err(e) => return error(&e),
        }
    };
    let opts = Options {
        role,
        target,
        scene: a.scene,
        out: a.out,
        only: a.only,
        limit: std::time::Duration::from_secs_f64(a.limit),
        startup: std::time::Duration::from_secs(30),
        lease_ms: 2000,
        key,
        dem_steps: 8,
        dem_dt: 2e-3,
    };
    println!("{:<22} {:<20} result", "rule", "section");
    let report = match conform::run(&opts, |row| println!("{}", conform::row_line(row))) {
        Ok(r) => r,
        Err(e) => return error(&e),
    };
    println!("{}", report.summary());
    if let Some(md) = &a.markdown {
        if let Err(e) = std::fs::write(md, report.markdown()) {
            return error(&format!("{}: {e}", md.display()));
        }
    }
    passed(report.failed().is_empty())
}

fn main() -> ExitCode {
    use plunge_launch::service::cli as service;
    match Cli::parse().command {
        Cmd::Serve(a) => service::serve_cmd(a),
        Cmd::Submit(a) => service::submit_cmd(a),
        Cmd::Agent(a) => service::agent_cmd(a),
        Cmd::Runs(a) => service::runs_cmd(a),
        Cmd::Watch { run, addr } => service::watch_cmd(&run, addr),
        Cmd::Cancel { run, addr } => service::cancel_cmd(&run, addr),
        Cmd::Resume { run, addr } => service::resume_cmd(&run, addr),
        Cmd::Protocol { what } => protocol(what),
        Cmd::FoamCase { scene, out } => match plunge_launch::foam_case::write_case(&scene, &out) {
            Ok(files) => {
                println!(
                    "plunge: OpenFOAM case in {} ({} files); next: blockMesh -case {}",
                    out.display(),
                    files.len(),
                    out.display()
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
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
        Cmd::Study {
            what:
                StudyCmd::Paper {
                    out,
                    scenes,
                    duration,
                    report_only,
                },
        } => {
            let study = PaperStudy {
                scenes_dir: scenes,
                out,
                duration,
            };
            let result = if report_only {
                paper::report(&study, &[], 0.0)
            } else {
                locate(None, None)
                    .and_then(|bins| paper::run_paper_study(&study, &bins, &ctrl_c_flag()))
            };
            match result {
                Ok(trends) => {
                    for t in &trends {
                        let verdict = if t.holds { "holds" } else { "does not hold" };
                        println!("trend {}: {verdict}: {} ({})", t.id, t.statement, t.numbers);
                    }
                    println!("report: {}", study.out.join("report.md").display());
                    if trends.iter().all(|t| t.holds) {
                        ExitCode::SUCCESS
                    } else {
                        ExitCode::from(1)
                    }
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::Study {
            what:
                StudyCmd::Thermal {
                    scene,
                    fallout_scene,
                    out,
                    report_only,
                },
        } => {
            use plunge_launch::study::thermal;
            let result = if report_only {
                thermal::run_thermal_study(&scene, &fallout_scene, &out, None)
            } else {
                locate(None, None).and_then(|bins| {
                    thermal::run_thermal_study(
                        &scene,
                        &fallout_scene,
                        &out,
                        Some((&bins, &ctrl_c_flag())),
                    )
                })
            };
            match result {
                Ok(runs) => {
                    for r in &runs {
                        println!("{}", thermal::table_line(r));
                    }
                    println!("report: {}", out.join("report.md").display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::Study {
            what:
                StudyCmd::Cost {
                    scene,
                    out,
                    duration,
                    quick,
                    report_only,
                },
        } => match if report_only {
            plunge_launch::study::cost::run_cost_study(&scene, &out, duration, quick, None)
        } else {
            locate(None, None).and_then(|bins| {
                plunge_launch::study::cost::run_cost_study(
                    &scene,
                    &out,
                    duration,
                    quick,
                    Some((&bins, &ctrl_c_flag())),
                )
            })
        } {
            Ok(rows) => {
                println!(
                    "{:<14} {:<28} {:>9} {:>12} {:>12}",
                    "knob", "setting", "wall (s)", "error", "restitution"
                );
                for m in &rows {
                    println!(
                        "{:<14} {:<28} {:>9.1} {:>11.2}% {:>12}",
                        m.knob,
                        format!("{}{}", m.label, if m.reference { " *" } else { "" }),
                        m.wall,
                        100.0 * m.error,
                        m.restitution_error
                            .map_or("-".into(), |e| format!("{:.2}%", 100.0 * e))
                    );
                }
                println!("report: {}", out.join("cost.md").display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Bench {
            what: BenchCmd::Effects { scene, out, repeat },
        } => match plunge_launch::bench_effects::effect_costs(&scene, &out, repeat) {
            Ok(rows) => {
                println!("scene: {}", scene.display());
                print!("{}", plunge_launch::bench_effects::report(&rows));
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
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
            checkpoint_every,
            restart,
            run_id,
            port,
            dem_bin,
            fluid_bin,
            quiet,
            record,
            observer,
            dem_threads,
            fluid_threads,
            lease_ms,
            router,
        } => match locate(dem_bin, fluid_bin).and_then(|bins| {
            let (scene, out, restart) = match restart {
                Some(dir) => {
                    if out.as_ref().is_some_and(|o| o != &dir) {
                        return Err(format!(
                            "--restart {} continues that folder; --out may only name the same",
                            dir.display()
                        ));
                    }
                    let point = plunge_launch::restart::plan_restart(&dir, scene.as_deref())?;
                    (point.scene.clone(), dir, Some(point))
                }
                None => match (scene, out) {
                    (Some(s), Some(o)) => (s, o, None),
                    _ => return Err("a scene and --out are needed (or --restart DIR)".into()),
                },
            };
            let opts = RunScene {
                run_id,
                port,
                quiet,
                record,
                observers: observer,
                checkpoint_every,
                restart,
                dem_threads,
                fluid_threads,
                lease_ms,
                router,
                ..RunScene::default()
            };
            run_scene(&scene, &out, &bins, &opts, &ctrl_c_flag())
        }) {
            Ok(true) => ExitCode::SUCCESS,
            // An interrupt is not a failure (issue 14): 128 + SIGINT, as shells report it.
            Ok(false) if ctrl_c_flag().load(std::sync::atomic::Ordering::Relaxed) => {
                ExitCode::from(130)
            }
            Ok(false) => ExitCode::from(1),
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
    }
}
