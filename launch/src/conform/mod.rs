//! `plunge protocol conform`: a conformance suite for a participant of the exchange
//! protocol, ours or anyone's. For each rule of docs/protocol.md it can judge from outside
//! ([`cases::RULES`]: handshake order, version, run id, role and capability refusals, grid
//! id and description, field lengths and counts, checksum, finite values and ranges, step
//! sequence, dt and time, MACs, STOP and ERROR, reserved control, liveliness loss, a frozen
//! peer), the suite plays the other role against a fresh run of the participant: it sends
//! what a conforming peer sends, breaks one thing, and watches what comes back (the
//! ERROR, further frames, the token, the exit status). The result is a table with one row
//! per rule, its section, and pass or fail with what was seen.
//!
//! The participant is either started by the suite for each case (`--command`, or our
//! nodes with `--ours`; placeholders `{endpoint}`, `{run_id}` and `{out}`, the run key in
//! `PLUNGE_RUN_KEY`), or reached at an endpoint where it listens, restarted by its owner
//! between cases (then rules that only the exit status shows are not judged).
//!
//! Every case runs through a loopback relay ([`crate::relay::Relay`]), which the frozen-peer case
//! stalls.
pub mod cases;
pub mod driver;

use cases::{Rule, Verdict, RULES};
use driver::{Ctx, Plan};
use plunge_proto::auth::RunKey;
use plunge_proto::msg::{FluidProperties, GridDescription, Role};
use plunge_proto::peer::{PeerSpec, RawPeer};
use plunge_proto::transport::{role_name, Endpoints};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// The participant under test.
#[derive(Debug, Clone)]
pub enum Target {
    /// Start it for every case: program and arguments, with `{endpoint}` (where it
    /// connects: the suite listens), `{run_id}` and `{out}` replaced.
    Command(Vec<String>),
    /// It listens at `endpoint` (a `tcp/HOST:PORT` locator) in run `run_id`, and is
    /// restarted by its owner after every case.
    Endpoint {
        /// Its locator.
        endpoint: String,
        /// Its run id.
        run_id: String,
    },
}

/// How to run the suite.
#[derive(Debug, Clone)]
pub struct Options {
    /// The participant's role (the suite takes the other).
    pub role: Role,
    /// The participant.
    pub target: Target,
    /// A coupled scene: its `[fluid]` table is the grid the suite announces as the fluid.
    pub scene: PathBuf,
    /// Folder for the participant's outputs and logs, one subfolder per case.
    pub out: PathBuf,
    /// Only these rules (ids; empty: all).
    pub only: Vec<String>,
    /// How long the participant may take to react to a fault (s).
    pub limit: Duration,
    /// How long it may take to appear.
    pub startup: Duration,
    /// The Zenoh lease of the suite's session (ms).
    pub lease_ms: u64,
    /// The run key (a started participant gets it in PLUNGE_RUN_KEY); `None`: an unkeyed
    /// run, and the rules of §7 are not judged.
    pub key: Option<RunKey>,
    /// As the DEM side: coupling steps of the run.
    pub dem_steps: u64,
    /// As the DEM side: coupling interval (s).
    pub dem_dt: f64,
}

/// One row of the table.
#[derive(Debug, Clone)]
pub struct Row {
    /// The rule.
    pub rule: Rule,
    /// What the participant did.
    pub verdict: Verdict,
}

/// The table.
#[derive(Debug, Clone)]
pub struct Report {
    /// The participant's role.
    pub role: Role,
    /// One row per rule.
    pub rows: Vec<Row>,
}

impl Report {
    /// Rows that failed.
    pub fn failed(&self) -> Vec<&Row> {
        self.rows
            .iter()
            .filter(|r| matches!(r.verdict, Verdict::Fail(_)))
            .collect()
    }

    /// The table as Markdown (docs/protocol-kit.md holds one of our nodes').
    pub fn markdown(&self) -> String {
        let mut s =
            String::from("| rule | section | the participant … | result |\n|---|---|---|---|\n");
        for r in &self.rows {
            s.push_str(&format!(
                "| `{}` | {} | {} | {} |\n",
                r.rule.id,
                r.rule.section,
                r.rule.text.replace('|', "\\|"),
                verdict_text(&r.verdict).replace('|', "\\|")
            ));
        }
        let (pass, fail, other) = self.counts();
        s.push_str(&format!(
            "\n{pass} passed, {fail} failed, {other} not judged ({} participant).\n",
            role_name(self.role)
        ));
        s
    }

    fn counts(&self) -> (usize, usize, usize) {
        let n = |f: fn(&Verdict) -> bool| self.rows.iter().filter(|r| f(&r.verdict)).count();
        (
            n(|v| matches!(v, Verdict::Pass(_))),
            n(|v| matches!(v, Verdict::Fail(_))),
            n(|v| matches!(v, Verdict::NotJudged(_))),
        )
    }

    /// The closing line of the plain table.
    pub fn summary(&self) -> String {
        let (pass, fail, other) = self.counts();
        format!(
            "{pass} passed, {fail} failed, {other} not judged ({} participant)",
            role_name(self.role)
        )
    }
}

/// `PASS: …`, `FAIL: …` or `not judged: …`.
pub fn verdict_text(v: &Verdict) -> String {
    match v {
        Verdict::Pass(s) => format!("PASS: {s}"),
        Verdict::Fail(s) => format!("FAIL: {s}"),
        Verdict::NotJudged(s) => format!("not judged: {s}"),
    }
}

/// One plain-text line of a row.
pub fn row_line(r: &Row) -> String {
    format!(
        "{:<22} {:<20} {}",
        r.rule.id,
        r.rule.section,
        verdict_text(&r.verdict)
    )
}

/// The rules that apply to a participant of `role`, `only` honoured.
pub fn rules_for(role: Role, only: &[String]) -> Result<Vec<Rule>, String> {
    for id in only {
        if !RULES.iter().any(|r| r.id == id) {
            return Err(format!(
                "--only {id:?}: no such rule; rules: {}",
                RULES.iter().map(|r| r.id).collect::<Vec<_>>().join(", ")
            ));
        }
    }
    Ok(RULES
        .iter()
        .filter(|r| r.roles.contains(&role))
        .filter(|r| only.is_empty() || only.iter().any(|o| o == r.id))
        .copied()
        .collect())
}

/// The grid and fluid properties a fluid side announces for `scene`.
fn scene_plan(scene: &Path, dt: f64, steps: u64) -> Result<Plan, String> {
    use fluid_node::scene::CoupledFluidScene;
    let file = scene.display().to_string();
    let text = std::fs::read_to_string(scene).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let sc = CoupledFluidScene::parse(&text, &file)?;
    let mut cfg = sc.config();
    cfg.dt = None;
    let s = fluid_node::solver::FluidSolver::new(cfg).map_err(|e| format!("{file}: {e}"))?;
    let grid = GridDescription::from(&fluid_node::coupled::grid_spec(&s));
    let dims = plunge_proto::GridDims::checked(&grid)?;
    Ok(Plan {
        grid,
        dims,
        fluid: FluidProperties {
            density: sc.fluid.density,
            kinematic_viscosity: s.cfg.viscosity,
            gravity: vec![],
        },
        dt,
        steps,
        scheme: "serial".into(),
    })
}

/// The last `error:` line of a participant's log, if any.
fn last_error(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines()
        .rev()
        .find(|l| l.contains("error"))
        .map(|l| l.trim().to_string())
}

/// Run every applicable rule against the participant; `progress` sees each row as it is
/// judged.
pub fn run(opts: &Options, mut progress: impl FnMut(&Row)) -> Result<Report, String> {
    let rules = rules_for(opts.role, &opts.only)?;
    let base = scene_plan(&opts.scene, opts.dem_dt, opts.dem_steps)?;
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("{}: {e}", opts.out.display()))?;
    let me = if opts.role == Role::Dem {
        Role::Fluid
    } else {
        Role::Dem
    };
    let mut rows = Vec::new();
    let mut done: Vec<&str> = Vec::new();
    for rule in &rules {
        if rule.keyed && opts.key.is_none() {
            let row = Row {
                rule: *rule,
                verdict: Verdict::NotJudged("the run has no key".into()),
            };
            progress(&row);
            rows.push(row);
            continue;
        }
        let case = cases::case_of(rule.id);
        if done.contains(&case) {
            continue;
        }
        done.push(case);
        let results = run_case(opts, case, me, base.clone())?;
        for (id, verdict) in results {
            let Some(rule) = rules.iter().find(|r| r.id == id) else {
                continue;
            };
            let row = Row {
                rule: *rule,
                verdict,
            };
            progress(&row);
            rows.push(row);
        }
    }
    // The table in the order of the rules.
    rows.sort_by_key(|r| RULES.iter().position(|x| x.id == r.rule.id));
    Ok(Report {
        role: opts.role,
        rows,
    })
}

fn run_case(
    opts: &Options,
    case: &str,
    me: Role,
    plan: Plan,
) -> Result<Vec<(&'static str, Verdict)>, String> {
    let dir = opts.out.join(case);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let tag: [u8; 4] = plunge_proto::auth::random_bytes()?;
    let (run_id, endpoints, relay) = match &opts.target {
        Target::Command(_) => {
            let port = crate::relay::free_port()?;
            let relay = crate::relay::Relay::start(([127, 0, 0, 1], port).into())
                .map_err(|e| format!("relay: {e}"))?;
            let run_id = format!(
                "conform-{}-{}",
                case.replace('.', "-"),
                tag.iter().map(|b| format!("{b:02x}")).collect::<String>()
            );
            let ep = Endpoints {
                listen: vec![format!("tcp/127.0.0.1:{port}")],
                connect: vec![],
            };
            (run_id, ep, relay)
        }
        Target::Endpoint { endpoint, run_id } => {
            let relay = crate::relay::Relay::start(crate::relay::tcp_addr("--endpoint", endpoint)?)
                .map_err(|e| format!("relay: {e}"))?;
            let ep = Endpoints {
                listen: vec![],
                connect: vec![format!("tcp/127.0.0.1:{}", relay.port)],
            };
            (run_id.clone(), ep, relay)
        }
    };
    let peer = RawPeer::open(&PeerSpec {
        run_id: &run_id,
        role: me,
        peer: opts.role,
        endpoints: &endpoints,
        lease_ms: opts.lease_ms,
        key: opts.key.as_ref(),
    })
    .map_err(|e| e.to_string())?;
    let participant_endpoint = format!("tcp/127.0.0.1:{}", relay.port);
    let mut ctx = Ctx::new(peer, relay, run_id.clone(), me, plan, opts)?;
    let log = dir.join("participant.log");
    if let Target::Command(argv) = &opts.target {
        let out = dir.join("out");
        let fill = |a: &str| {
            a.replace("{endpoint}", &participant_endpoint)
                .replace("{run_id}", &run_id)
                .replace("{out}", &out.display().to_string())
        };
        let (program, args) = argv.split_first().ok_or("--command is empty")?;
        let mut cmd = Command::new(fill(program));
        cmd.args(args.iter().map(|a| fill(a)))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?);
        match &opts.key {
            Some(k) => cmd.env(plunge_proto::auth::KEY_ENV, k.to_hex()),
            None => cmd.env_remove(plunge_proto::auth::KEY_ENV),
        };
        ctx.child = Some(
            cmd.spawn()
                .map_err(|e| format!("cannot start {program}: {e}"))?,
        );
    }
    let appeared = ctx
        .peer
        .as_ref()
        .map(|p| p.wait_for_peer(opts.startup))
        .transpose()
        .map_err(|e| e.to_string())?
        .unwrap_or(false);
    let mut results = if appeared {
        cases::run(case, &mut ctx)
    } else {
        let why = format!(
            "the participant did not appear within {:.0} s",
            opts.startup.as_secs_f64()
        );
        RULES
            .iter()
            .filter(|r| cases::case_of(r.id) == case)
            .map(|r| (r.id, Verdict::Fail(why.clone())))
            .collect()
    };
    ctx.close();
    if let Some(mut c) = ctx.child.take() {
        // A participant that failed a rule may still be waiting: it has had its chance.
        if !matches!(c.try_wait(), Ok(Some(_))) {
            std::thread::sleep(Duration::from_millis(200));
            if !matches!(c.try_wait(), Ok(Some(_))) {
                let _ = c.kill();
            }
        }
        let _ = c.wait();
        if let Some(line) = last_error(&log) {
            for (_, v) in &mut results {
                if let Verdict::Fail(s) = v {
                    s.push_str(&format!(" (its log: {line})"));
                }
            }
        }
    }
    Ok(results)
}
