//! The service's commands: `plunge serve`, `plunge submit`, `plunge runs`, `plunge watch`,
//! `plunge cancel`, `plunge agent` (their clap arguments and what each prints).
use crate::nodes::locate;
use crate::run::ctrl_c_flag;
use crate::service::api::{Reply, DEFAULT_ENDPOINT, DEFAULT_NAME};
use crate::service::client::{runs_table, Client};
use crate::service::server::{serve, ServeOptions};
use crate::service::store::State;
use plunge_proto::auth::RunKey;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Where the service is (every client command).
#[derive(clap::Args, Debug, Clone)]
pub struct ServiceAddr {
    /// The service's Zenoh endpoint (default: PLUNGE_SERVICE, else tcp/127.0.0.1:7450).
    #[arg(long, value_name = "ENDPOINT")]
    pub service: Option<String>,
    /// The service's name.
    #[arg(long, default_value = DEFAULT_NAME)]
    pub name: String,
    /// File holding the service key, when the service was started with one.
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
}

/// `plunge serve`.
#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Service name: its keys are plunge/service/NAME/…, its run ids NAME-0001, ….
    #[arg(long, default_value = DEFAULT_NAME)]
    pub name: String,
    /// Data folder: one folder per run under DATA/runs (outputs and manifest.json).
    #[arg(long, default_value = "runs/service")]
    pub data: PathBuf,
    /// Zenoh endpoint to listen on for clients (repeatable).
    #[arg(long, value_name = "ENDPOINT", default_value = DEFAULT_ENDPOINT)]
    pub listen: Vec<String>,
    /// Cores the runs may hold at once, one per node started (default: this machine's).
    #[arg(long)]
    pub cores: Option<usize>,
    /// Clients must present the key in this file (64 hex digits; `plunge serve --new-key
    /// FILE` writes one).
    #[arg(long, value_name = "FILE", conflicts_with = "new_key")]
    pub key_file: Option<PathBuf>,
    /// Write a fresh service key to FILE (owner-only) and require it.
    #[arg(long, value_name = "FILE")]
    pub new_key: Option<PathBuf>,
    /// The address of this host the runs' endpoints bind to: 127.0.0.1, or one that
    /// participants on other hosts reach (with --allow-remote).
    #[arg(long, value_name = "ADDRESS", default_value = "127.0.0.1")]
    pub run_host: String,
    /// Allow --listen and --run-host off this machine (default: loopback only). Give the
    /// service a key (--new-key) when its network is not yours alone.
    #[arg(long)]
    pub allow_remote: bool,
    /// Run a Zenoh router for each coupled run on its endpoint: every participant (ours and
    /// an outside one) joins it as a client with --router, so none has to accept
    /// connections (docs/service.md, Across hosts).
    #[arg(long)]
    pub router: bool,
    /// DEM node program (default: dem-node next to plunge).
    #[arg(long)]
    pub dem_bin: Option<PathBuf>,
    /// Fluid node program (default: fluid-node next to plunge).
    #[arg(long)]
    pub fluid_bin: Option<PathBuf>,
}

/// `plunge submit`.
#[derive(clap::Args, Debug, Clone)]
pub struct SubmitArgs {
    /// Scene file (its text is sent; the service checks it before queueing).
    pub scene: PathBuf,
    /// Where the service is.
    #[command(flatten)]
    pub addr: ServiceAddr,
    /// Leave this role to an outside participant (dem or fluid): the service starts only
    /// the other node, which waits for the participant to join with the run key.
    #[arg(long, value_parser = ["dem", "fluid"])]
    pub external: Option<String>,
    /// With --external: where to write the run key for the participant (owner-only;
    /// default RUN.key in this folder).
    #[arg(long, value_name = "FILE")]
    pub key_out: Option<PathBuf>,
    /// Seconds our node waits for its peer to join (default 30).
    #[arg(long, value_name = "SECONDS")]
    pub wait: Option<f64>,
    /// Both nodes write checkpoints every T seconds of simulated time.
    #[arg(long, value_name = "T")]
    pub checkpoint_every: Option<f64>,
    /// Our node's Zenoh lease in ms (default 2000; the outside participant must use the
    /// same `--lease-ms`): raise it across a network with pauses.
    #[arg(long, value_name = "MS")]
    pub lease_ms: Option<u64>,
    /// With --external: the agent (`plunge agent NAME`) that takes the role: it starts our
    /// node for it on its host when the run starts.
    #[arg(long, value_name = "NAME", requires = "external")]
    pub agent: Option<String>,
    /// Follow the run until it ends (as `plunge watch`).
    #[arg(long)]
    pub watch: bool,
}

/// `plunge agent`.
#[derive(clap::Args, Debug, Clone)]
pub struct AgentArgs {
    /// This agent's name: runs are placed on it with `plunge submit --external ROLE
    /// --agent NAME` (1–64 of A-Z a-z 0-9 _ -).
    pub agent: String,
    /// Where the service is.
    #[command(flatten)]
    pub addr: ServiceAddr,
    /// Data folder: DATA/<run>/<role>/ holds the outputs of our node for each run.
    #[arg(long, default_value = "runs/agent")]
    pub data: PathBuf,
    /// Let our nodes use endpoints off this machine (a service on another host).
    #[arg(long)]
    pub allow_remote: bool,
    /// DEM node program (default: dem-node next to plunge).
    #[arg(long)]
    pub dem_bin: Option<PathBuf>,
    /// Fluid node program (default: fluid-node next to plunge).
    #[arg(long)]
    pub fluid_bin: Option<PathBuf>,
}

/// `plunge agent`.
pub fn agent_cmd(a: AgentArgs) -> ExitCode {
    exit((|| {
        let bins = locate(a.dem_bin.clone(), a.fluid_bin.clone())?;
        let c = connect(&a.addr)?;
        let opts = crate::service::agent::AgentOptions {
            name: a.agent.clone(),
            data: a.data.clone(),
            bins,
            allow_remote: a.allow_remote,
        };
        crate::service::agent::run_agent(&c, &opts, &ctrl_c_flag())?;
        c.close();
        Ok(ExitCode::SUCCESS)
    })())
}

fn key_of(file: &Option<PathBuf>) -> Result<Option<RunKey>, String> {
    file.as_deref().map(RunKey::from_file).transpose()
}

fn connect(addr: &ServiceAddr) -> Result<Client, String> {
    let endpoint = addr
        .service
        .clone()
        .or_else(|| std::env::var("PLUNGE_SERVICE").ok())
        .unwrap_or_else(|| DEFAULT_ENDPOINT.to_string());
    Client::connect(&endpoint, &addr.name, key_of(&addr.key_file)?.as_ref())
}

fn exit(r: Result<ExitCode, String>) -> ExitCode {
    r.unwrap_or_else(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// Exit status of a watched run: 0 done, 1 failed or cancelled.
fn ended(state: State) -> ExitCode {
    if state == State::Done {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// `plunge serve`.
pub fn serve_cmd(a: ServeArgs) -> ExitCode {
    exit((|| {
        if !a.allow_remote {
            let run_ep = crate::run::tcp_locator(&a.run_host, 1);
            let off = |ep: &str| !plunge_proto::cli::is_local(ep);
            if let Some(ep) = a.listen.iter().find(|ep| off(ep)) {
                return Err(format!(
                    "--listen {ep} is off this machine: pass --allow-remote to serve beyond it"
                ));
            }
            if off(&run_ep) {
                return Err(format!(
                    "--run-host {} is off this machine: pass --allow-remote",
                    a.run_host
                ));
            }
        }
        let bins = locate(a.dem_bin.clone(), a.fluid_bin.clone())?;
        let key = match (&a.key_file, &a.new_key) {
            (Some(f), _) => Some(RunKey::from_file(f)?),
            (None, Some(f)) => {
                let k = RunKey::generate()?;
                crate::service::server::write_private(f, &k.to_hex())?;
                eprintln!("serve: clients need --key-file {}", f.display());
                Some(k)
            }
            (None, None) => None,
        };
        let cores = a.cores.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        });
        serve(
            ServeOptions {
                name: a.name.clone(),
                data: a.data.clone(),
                listen: a.listen.clone(),
                cores,
                key,
                bins,
                run_host: a.run_host.clone(),
                router: a.router,
            },
            ctrl_c_flag(),
        )?;
        Ok(ExitCode::SUCCESS)
    })())
}

/// `plunge submit`.
pub fn submit_cmd(a: SubmitArgs) -> ExitCode {
    exit((|| {
        let c = connect(&a.addr)?;
        let text =
            std::fs::read_to_string(&a.scene).map_err(|e| format!("{}: {e}", a.scene.display()))?;
        let reply = c.submit_request(&crate::service::api::Submit {
            scene_name: a
                .scene
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            scene_toml: text,
            external: a.external.clone(),
            wait: a.wait,
            checkpoint_every: a.checkpoint_every,
            lease_ms: a.lease_ms,
            agent: a.agent.clone(),
        })?;
        let Reply::Submitted {
            id,
            endpoint,
            routed,
            key,
            warnings,
        } = reply
        else {
            return Err(format!("unexpected reply {reply:?}"));
        };
        for w in warnings {
            eprintln!("warning: {w}");
        }
        println!("{id}");
        if let (Some(role), Some(agent)) = (&a.external, &a.agent) {
            eprintln!("plunge: agent {agent} takes the {role} role when the run starts");
        } else if let (Some(role), Some(ep), Some(k)) = (&a.external, endpoint, key) {
            let file = a
                .key_out
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("{id}.key")));
            crate::service::server::write_private(&file, &k)?;
            let how = if routed { "--router" } else { "--connect" };
            eprintln!(
                "plunge: the {role} participant joins with --run-id {id} {how} {ep} \
                 --key-file {}",
                file.display()
            );
        }
        let code = if a.watch {
            ended(c.watch(&id, Duration::from_millis(500))?.state)
        } else {
            ExitCode::SUCCESS
        };
        c.close();
        Ok(code)
    })())
}

/// `plunge runs`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunsArgs {
    /// Where the service is.
    #[command(flatten)]
    pub addr: ServiceAddr,
    /// The records as JSON (one array of manifest.json objects) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `plunge runs`.
pub fn runs_cmd(a: RunsArgs) -> ExitCode {
    exit((|| {
        let c = connect(&a.addr)?;
        let runs = c.runs()?;
        if a.json {
            println!(
                "{}",
                serde_json::to_string_pretty(&runs).map_err(|e| e.to_string())?
            );
        } else {
            print!("{}", runs_table(&runs));
        }
        c.close();
        Ok(ExitCode::SUCCESS)
    })())
}

/// `plunge watch RUN`.
pub fn watch_cmd(id: &str, addr: ServiceAddr) -> ExitCode {
    exit((|| {
        let c = connect(&addr)?;
        let r = c.watch(id, Duration::from_millis(500))?;
        c.close();
        Ok(ended(r.state))
    })())
}

/// `plunge cancel RUN`.
pub fn cancel_cmd(id: &str, addr: ServiceAddr) -> ExitCode {
    exit((|| {
        let c = connect(&addr)?;
        let was = c.cancel(id)?;
        println!("{id}: cancel taken (it was {was})");
        c.close();
        Ok(ExitCode::SUCCESS)
    })())
}

/// `plunge resume RUN`.
pub fn resume_cmd(id: &str, addr: ServiceAddr) -> ExitCode {
    exit((|| {
        let c = connect(&addr)?;
        let step = c.resume(id)?;
        println!("{id}: queued to resume from its checkpoint at coupling step {step}");
        c.close();
        Ok(ExitCode::SUCCESS)
    })())
}
