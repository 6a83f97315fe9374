//! `plunge serve`: the service loop. One Zenoh session (peer mode, listening on the
//! service's endpoints; with a service key, only clients presenting it get a link)
//! declares the queryable; one task answers requests, starts queued runs as cores free
//! up, and collects ended runs. Each run is [`crate::run::run_scene`] on a thread of its
//! own, with the run's own key and a free loopback port; its nodes get SIGINT if the
//! service dies (PR_SET_PDEATHSIG), so they stop at their next step and keep their outputs
//! instead of running on as orphans.
use crate::check::check;
use crate::nodes::NodeBinaries;
use crate::restart::plan_restart;
use crate::run::{free_port_on, run_scene, tcp_locator, RunScene};
use crate::service::api::{service_wildcard, Job, Reply, Submit, MAX_SCENE_BYTES};
use crate::service::queue::{fits_at_all, to_start};
use crate::service::store::{host_name, last_csv_row, unix_now, RunRecord, State, Store};
use crate::supervise::Live;
use plunge_proto::auth::RunKey;
use plunge_proto::keys::validate_run_id;
use plunge_proto::transport::{authenticate, link_runtime, session_config, Endpoints};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The service's log: `DATA/service.log`, appended, one line per event with its Unix time
/// (also on stderr). Set once by [`serve`].
static LOG: std::sync::OnceLock<Mutex<std::fs::File>> = std::sync::OnceLock::new();

fn log_line(line: &str) {
    use std::io::Write;
    if let Some(f) = LOG.get() {
        if let Ok(mut f) = f.lock() {
            let _ = writeln!(f, "{:.3} {line}", unix_now());
        }
    }
}

/// `eprintln!` that also goes to the service's log.
macro_rules! say {
    ($($t:tt)*) => {{
        let line = format!($($t)*);
        eprintln!("{line}");
        log_line(&line);
    }};
}

/// How to serve.
pub struct ServeOptions {
    /// Service name (its keys are `plunge/service/<name>/…`).
    pub name: String,
    /// Data folder: `runs/<id>/` per run.
    pub data: PathBuf,
    /// Zenoh endpoints to listen on.
    pub listen: Vec<String>,
    /// Cores the runs may hold at once (one per node started).
    pub cores: usize,
    /// Clients must present this key (Zenoh user-password), when given.
    pub key: Option<RunKey>,
    /// Our node programs.
    pub bins: NodeBinaries,
    /// The address the runs' endpoints bind to (127.0.0.1 unless participants on other
    /// hosts must reach them).
    pub run_host: String,
    /// Route every coupled run through a Zenoh router of its own on its endpoint, which
    /// every participant joins as a client (no participant listens).
    pub router: bool,
}

struct Entry {
    rec: RunRecord,
    live: Arc<Mutex<Live>>,
    stop: Arc<AtomicBool>,
    cancelled_by: Option<String>,
    key: String,
    worker: Option<JoinHandle<Result<bool, String>>>,
    /// Its external role was handed to its agent (once per start).
    handed: bool,
}

struct Service {
    opts: ServeOptions,
    store: Store,
    runs: BTreeMap<String, Entry>,
    next: u64,
}

fn error(message: impl Into<String>) -> Reply {
    Reply::Error {
        message: message.into(),
    }
}

impl Service {
    /// Load the store: queued runs stay queued; runs that were starting or running when the
    /// service ended are marked failed (their nodes were stopped with it; outputs kept).
    fn open(opts: ServeOptions) -> Result<Service, String> {
        let store = Store::open(&opts.data)?;
        let mut runs = BTreeMap::new();
        let mut next = 1;
        let prefix = format!("{}-", opts.name);
        for mut rec in store.load_all()? {
            if let Some(n) = rec
                .id
                .strip_prefix(&prefix)
                .and_then(|n| n.parse::<u64>().ok())
            {
                next = next.max(n + 1);
            }
            if matches!(rec.state, State::Starting | State::Running) {
                rec.state = State::Failed;
                rec.reason = "the service ended while this run was running (its nodes were \
                              stopped with it; outputs so far are kept)"
                    .into();
                rec.ended = Some(unix_now());
                store.save(&rec)?;
            }
            let key =
                std::fs::read_to_string(store.run_dir(&rec.id).join("run.key")).unwrap_or_default();
            runs.insert(
                rec.id.clone(),
                Entry {
                    live: Arc::new(Mutex::new(rec.live.clone())),
                    rec,
                    stop: Arc::new(AtomicBool::new(false)),
                    cancelled_by: None,
                    key: key.trim().to_string(),
                    worker: None,
                    handed: false,
                },
            );
        }
        Ok(Service {
            opts,
            store,
            runs,
            next,
        })
    }

    fn answer(&mut self, what: &str, body: &[u8]) -> Reply {
        let mut parts = what.splitn(2, '/');
        match (parts.next(), parts.next()) {
            (Some("submit"), None) => match serde_json::from_slice::<Submit>(body) {
                Ok(s) => self.submit(s),
                Err(e) => error(format!("submit: the body is not a submission: {e}")),
            },
            (Some("runs"), None) => Reply::Runs {
                runs: self.runs.values().map(|e| self.current(e)).collect(),
            },
            (Some("run"), Some(id)) => match self.runs.get(id) {
                Some(e) => Reply::Run {
                    run: Box::new(self.current(e)),
                    ledger: last_csv_row(&e.rec.out.join("dem").join("ledger.csv")),
                },
                None => error(format!("no run `{id}` (see `plunge runs`)")),
            },
            (Some("cancel"), Some(id)) => self.cancel(id),
            (Some("resume"), Some(id)) => self.resume(id),
            (Some("agent"), Some(rest)) => match rest.split_once('/') {
                Some((agent, "take")) => self.take(agent),
                _ => error(format!("unknown agent request `{what}`: agent/<name>/take")),
            },
            _ => error(format!(
                "unknown request `{what}`: submit, runs, run/<id>, cancel/<id>, resume/<id>, agent/<name>/take"
            )),
        }
    }

    /// Agent `agent` asks for a role: the oldest run placed on it whose node of ours has
    /// started (so it waits for the agent's) and whose role was not handed out yet.
    fn take(&mut self, agent: &str) -> Reply {
        let job = self.runs.values_mut().find(|e| {
            e.rec.agent.as_deref() == Some(agent) && e.rec.state == State::Starting && !e.handed
        });
        let Some(e) = job else {
            return Reply::Job { job: None };
        };
        let (Some(role), Some(endpoint)) = (e.rec.external.clone(), e.rec.endpoint.clone()) else {
            return error(format!("run {} has no external role or endpoint", e.rec.id));
        };
        let scene_toml = match std::fs::read_to_string(e.rec.out.join("submitted.toml")) {
            Ok(t) => t,
            Err(err) => return error(format!("run {}: its scene: {err}", e.rec.id)),
        };
        e.handed = true;
        say!("serve: {} hands the {role} role to agent {agent}", e.rec.id);
        Reply::Job {
            job: Some(Box::new(Job {
                id: e.rec.id.clone(),
                role,
                scene_name: e.rec.scene.clone(),
                scene_toml,
                endpoint,
                routed: e.rec.routed,
                key: e.key.clone(),
                wait: e.rec.wait,
                lease_ms: e.rec.lease_ms,
            })),
        }
    }

    /// A record with its live part as of now.
    fn current(&self, e: &Entry) -> RunRecord {
        let mut r = e.rec.clone();
        if let Ok(l) = e.live.lock() {
            r.live = l.clone();
        }
        // A step taken since the loop last looked: running already.
        if r.state == State::Starting && r.live.step > 0 {
            r.state = State::Running;
        }
        r
    }

    fn submit(&mut self, s: Submit) -> Reply {
        if s.scene_toml.len() > MAX_SCENE_BYTES {
            return error(format!(
                "submit: the scene is {} bytes; at most {MAX_SCENE_BYTES}",
                s.scene_toml.len()
            ));
        }
        if let Some(role) = &s.external {
            if role != "dem" && role != "fluid" {
                return error(format!("submit: external role `{role}`: dem or fluid"));
            }
        }
        if let Some(a) = &s.agent {
            if s.external.is_none() {
                return error("submit: agent: name the role it takes with external (dem or fluid)");
            }
            if let Err(e) = validate_run_id(a) {
                return error(format!("submit: agent name `{a}`: {e}"));
            }
        }
        if s.lease_ms.is_some_and(|ms| !(200..=600_000).contains(&ms)) {
            return error("submit: lease_ms must be 200 … 600000 (ms)");
        }
        for (what, v) in [("wait", s.wait), ("checkpoint_every", s.checkpoint_every)] {
            if v.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
                return error(format!("submit: {what} must be finite and > 0 (seconds)"));
            }
        }
        let id = format!("{}-{:04}", self.opts.name, self.next);
        if let Err(e) = validate_run_id(&id) {
            return error(format!("run id {id}: {e}"));
        }
        let dir = self.store.run_dir(&id);
        let scene = dir.join("submitted.toml");
        // Messages name the file as the user knows it, not the service's copy.
        let shown = scene.display().to_string();
        let refuse = |e: String| {
            let _ = std::fs::remove_dir_all(&dir);
            let e = e.replace(&shown, &s.scene_name);
            if e.contains(&s.scene_name) {
                error(e)
            } else {
                error(format!("{}: {e}", s.scene_name))
            }
        };
        if let Err(e) =
            std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&scene, &s.scene_toml))
        {
            return refuse(e.to_string());
        }
        // The scene is checked whole before it is queued: a bad one is refused now, with
        // the checker's message (file, key, allowed values), not when its turn comes.
        let report = match check(&scene) {
            Ok(r) => r,
            Err(e) => return refuse(e),
        };
        let cost = match (report.coupled, &s.external) {
            (false, Some(_)) => {
                return refuse("a dry scene has no fluid and no exchange to join".into())
            }
            (false, None) => 1,
            (true, None) => 2,
            (true, Some(_)) => 1,
        };
        if let Err(e) = fits_at_all(cost, self.opts.cores) {
            return refuse(e);
        }
        let run_key = match RunKey::generate() {
            Ok(k) => k.to_hex(),
            Err(e) => return refuse(e),
        };
        if let Err(e) = write_private(&dir.join("run.key"), &run_key) {
            return refuse(e);
        }
        let endpoint = if report.coupled {
            match free_port_on(&self.opts.run_host) {
                Ok(p) => Some(tcp_locator(&self.opts.run_host, p)),
                Err(e) => return refuse(e),
            }
        } else {
            None
        };
        let rec = RunRecord {
            id: id.clone(),
            scene: s.scene_name.clone(),
            state: State::Queued,
            reason: String::new(),
            submitted: unix_now(),
            started: None,
            ended: None,
            cost,
            external: s.external.clone(),
            endpoint: endpoint.clone(),
            routed: self.opts.router && endpoint.is_some(),
            agent: s.agent.clone(),
            wait: s.wait,
            checkpoint_every: s.checkpoint_every,
            lease_ms: s.lease_ms,
            host: host_name(),
            version: env!("CARGO_PKG_VERSION").into(),
            out: dir.clone(),
            live: Live::default(),
            resumes: 0,
            resume_from: None,
        };
        if let Err(e) = self.store.save(&rec) {
            return refuse(e);
        }
        self.next += 1;
        say!("serve: {id} queued ({}, {cost} core(s))", s.scene_name);
        let external = s.external.is_some();
        self.runs.insert(
            id.clone(),
            Entry {
                rec,
                live: Arc::new(Mutex::new(Live::default())),
                stop: Arc::new(AtomicBool::new(false)),
                cancelled_by: None,
                key: run_key.clone(),
                worker: None,
                handed: false,
            },
        );
        Reply::Submitted {
            id,
            routed: self.opts.router && endpoint.is_some(),
            endpoint: if external { endpoint } else { None },
            key: external.then_some(run_key),
            warnings: report.warnings,
        }
    }

    fn cancel(&mut self, id: &str) -> Reply {
        let Some(e) = self.runs.get_mut(id) else {
            return error(format!("no run `{id}` (see `plunge runs`)"));
        };
        let was = e.rec.state.name().to_string();
        match e.rec.state {
            State::Queued => {
                e.rec.state = State::Cancelled;
                e.rec.reason = "cancelled by a client before it started".into();
                e.rec.ended = Some(unix_now());
                if let Err(err) = self.store.save(&e.rec) {
                    say!("warning: {err}");
                }
            }
            State::Starting | State::Running => {
                e.cancelled_by = Some("cancelled by a client".into());
                e.stop.store(true, Ordering::Relaxed);
            }
            _ => return error(format!("run `{id}` has already ended ({was})")),
        }
        say!("serve: {id} cancel asked ({was})");
        Reply::Cancelled { id: id.into(), was }
    }

    /// Queue a failed or cancelled run again from its last complete checkpoint (the
    /// scene it was submitted with; its outputs continue where the checkpoint left them).
    fn resume(&mut self, id: &str) -> Reply {
        let Some(e) = self.runs.get_mut(id) else {
            return error(format!("no run `{id}` (see `plunge runs`)"));
        };
        if !matches!(e.rec.state, State::Failed | State::Cancelled) {
            return error(format!(
                "run `{id}` is {}: only a failed or cancelled run resumes",
                e.rec.state.name()
            ));
        }
        if e.rec.external.is_some() {
            return error(format!(
                "run `{id}` has an outside participant: it resumes with `plunge run --restart` \
                 and the participant's own restart (docs/reliability.md)"
            ));
        }
        let point = match plan_restart(&e.rec.out, Some(&e.rec.out.join("submitted.toml"))) {
            Ok(p) => p,
            Err(err) => {
                return error(format!(
                    "run `{id}` cannot resume: {err} (submit it with --checkpoint-every)"
                ))
            }
        };
        e.rec.state = State::Queued;
        e.rec.reason = String::new();
        e.rec.ended = None;
        e.rec.resumes += 1;
        e.rec.resume_from = Some(point.step);
        e.cancelled_by = None;
        e.stop.store(false, Ordering::Relaxed);
        if let Err(err) = self.store.save(&e.rec) {
            say!("warning: {err}");
        }
        say!("serve: {id} queued to resume at step {}", point.step);
        Reply::Resumed {
            id: id.into(),
            step: point.step,
        }
    }

    fn in_use(&self) -> usize {
        self.runs
            .values()
            .filter(|e| matches!(e.rec.state, State::Starting | State::Running))
            .map(|e| e.rec.cost)
            .sum()
    }

    /// Start what fits; note runs that took their first step.
    fn schedule(&mut self) {
        let queued: Vec<(String, usize)> = self
            .runs
            .values()
            .filter(|e| e.rec.state == State::Queued)
            .map(|e| (e.rec.id.clone(), e.rec.cost))
            .collect();
        for id in to_start(&queued, self.in_use(), self.opts.cores) {
            self.start(&id);
        }
        for e in self.runs.values_mut() {
            let stepped = e.live.lock().map(|l| l.step > 0).unwrap_or(false);
            if e.rec.state == State::Starting && stepped {
                e.rec.state = State::Running;
                if let Err(err) = self.store.save(&e.rec) {
                    say!("warning: {err}");
                }
            }
        }
    }

    fn start(&mut self, id: &str) {
        let bins = self.opts.bins.clone();
        let Some(e) = self.runs.get_mut(id) else {
            return;
        };
        // A run our own nodes take whole gets its port now, not at submission: a queued
        // run's port may have been taken meanwhile. An outside participant was given its
        // endpoint at submission, so that one stays.
        if e.rec.external.is_none() && e.rec.endpoint.is_some() {
            match free_port_on(&self.opts.run_host) {
                Ok(p) => e.rec.endpoint = Some(tcp_locator(&self.opts.run_host, p)),
                Err(err) => say!("warning: {err}; keeping {:?}", e.rec.endpoint),
            }
        }
        let opts = RunScene {
            run_id: Some(e.rec.id.clone()),
            port: e
                .rec
                .endpoint
                .as_deref()
                .and_then(|ep| ep.rsplit(':').next())
                .and_then(|p| p.parse().ok()),
            quiet: true,
            key: Some(e.key.clone()),
            external: e.rec.external.clone(),
            peer_timeout: e.rec.wait,
            checkpoint_every: e.rec.checkpoint_every,
            live: Some(e.live.clone()),
            stop_with_parent: true,
            host: Some(self.opts.run_host.clone()),
            lease_ms: e.rec.lease_ms,
            router: e.rec.routed,
            ..RunScene::default()
        };
        let (scene, out, stop) = (
            e.rec.out.join("submitted.toml"),
            e.rec.out.clone(),
            e.stop.clone(),
        );
        let mut opts = opts;
        if e.rec.resume_from.take().is_some() {
            // The latest complete checkpoint now (a later one may have been completed
            // since the resume was asked for, never an earlier one).
            match plan_restart(&out, Some(&scene)) {
                Ok(point) => {
                    opts.restart = Some(point);
                    opts.checkpoint_every = None;
                }
                Err(err) => {
                    e.rec.state = State::Failed;
                    e.rec.reason = format!("cannot resume: {err}");
                    e.rec.ended = Some(unix_now());
                    if let Err(err) = self.store.save(&e.rec) {
                        say!("warning: {err}");
                    }
                    return;
                }
            }
            e.live = Arc::new(Mutex::new(Live::default()));
            opts.live = Some(e.live.clone());
        }
        e.rec.state = State::Starting;
        e.rec.started = Some(unix_now());
        if let Err(err) = self.store.save(&e.rec) {
            say!("warning: {err}");
        }
        say!("serve: {id} starting");
        e.handed = false;
        e.worker = Some(std::thread::spawn(move || {
            run_scene(&scene, &out, &bins, &opts, &stop)
        }));
    }

    /// Collect ended runs: state, reason, end time, saved.
    fn reap(&mut self) {
        for e in self.runs.values_mut() {
            if !e.worker.as_ref().is_some_and(|w| w.is_finished()) {
                continue;
            }
            let Some(w) = e.worker.take() else { continue };
            let result = w
                .join()
                .unwrap_or_else(|_| Err("the run's thread panicked".into()));
            let live = e.live.lock().map(|l| l.clone()).unwrap_or_default();
            let (state, reason) = match result {
                Ok(true) => (State::Done, String::new()),
                Ok(false) => match &e.cancelled_by {
                    Some(why) => (State::Cancelled, why.clone()),
                    None => (State::Failed, failure_reason(&live)),
                },
                Err(err) => (State::Failed, err),
            };
            e.rec.state = state;
            e.rec.reason = reason;
            e.rec.ended = Some(unix_now());
            e.rec.live = live;
            if let Err(err) = self.store.save(&e.rec) {
                say!("warning: {err}");
            }
            match e.rec.reason.as_str() {
                "" => say!("serve: {} {}", e.rec.id, state.name()),
                why => say!("serve: {} {}: {why}", e.rec.id, state.name()),
            }
        }
    }

    /// Stop every running run (its nodes stop at their next step and keep their outputs)
    /// and wait for them; queued runs stay queued for the next start.
    fn shut_down(&mut self) {
        for e in self.runs.values_mut() {
            if e.worker.is_some() {
                e.cancelled_by = Some("the service was stopped".into());
                e.stop.store(true, Ordering::Relaxed);
            }
        }
        while self.runs.values().any(|e| e.worker.is_some()) {
            self.reap();
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// Why a run failed, from how its nodes ended and the last reason a node gave.
fn failure_reason(live: &Live) -> String {
    let mut parts: Vec<String> = live
        .nodes
        .iter()
        .filter(|n| n.state != "exit status: 0")
        .map(|n| format!("the {} node: {}", n.label, n.state))
        .collect();
    if !live.last_reason.is_empty() {
        parts.push(live.last_reason.clone());
    }
    if parts.is_empty() {
        "a node failed (see launch.log)".into()
    } else {
        parts.join("; ")
    }
}

/// Write a secret readable by its owner only.
pub fn write_private(path: &std::path::Path, text: &str) -> Result<(), String> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Run the service until `stop` (Ctrl-C, SIGTERM) is set.
pub fn serve(opts: ServeOptions, stop: Arc<AtomicBool>) -> Result<(), String> {
    validate_run_id(&opts.name).map_err(|e| format!("--name {}: {e}", opts.name))?;
    if opts.cores == 0 {
        return Err("--cores 0: at least 1".into());
    }
    let endpoints = Endpoints {
        listen: opts.listen.clone(),
        connect: vec![],
    };
    let mut cfg = session_config(&endpoints, 2000).map_err(|e| e.to_string())?;
    let _dictionary = match &opts.key {
        Some(k) => Some(authenticate(&mut cfg, k).map_err(|e| e.to_string())?),
        None => None,
    };
    let (name, listen, cores) = (opts.name.clone(), opts.listen.join(", "), opts.cores);
    let data = opts.data.clone();
    std::fs::create_dir_all(&data).map_err(|e| format!("{}: {e}", data.display()))?;
    let log_path = data.join("service.log");
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let _ = LOG.set(Mutex::new(log));
    let mut service = Service::open(opts)?;
    let rt = link_runtime().map_err(|e| e.to_string())?;
    rt.block_on(async {
        let session = zenoh::open(cfg)
            .await
            .map_err(|e| format!("cannot listen on {listen}: {e}"))?;
        let queryable = session
            .declare_queryable(service_wildcard(&name))
            .await
            .map_err(|e| format!("cannot declare the service's queryable: {e}"))?;
        say!(
            "serve: service `{name}` on {listen}, {cores} core(s), data in {}; {} run(s) on record",
            data.display(),
            service.runs.len()
        );
        let prefix = format!("plunge/service/{name}/");
        while !stop.load(Ordering::Relaxed) {
            if let Ok(Ok(q)) =
                tokio::time::timeout(Duration::from_millis(100), queryable.recv_async()).await
            {
                let what = q
                    .key_expr()
                    .as_str()
                    .strip_prefix(&prefix)
                    .unwrap_or_default()
                    .to_string();
                let body = q
                    .payload()
                    .map(|p| p.to_bytes().to_vec())
                    .unwrap_or_default();
                let reply = service.answer(&what, &body);
                let text = serde_json::to_vec(&reply).map_err(|e| e.to_string())?;
                if let Err(e) = q.reply(q.key_expr().clone(), text).await {
                    say!("warning: reply to {what}: {e}");
                }
            }
            service.reap();
            service.schedule();
        }
        say!("serve: stopping; running runs are told to stop and keep their outputs");
        service.shut_down();
        drop(queryable);
        session
            .close()
            .await
            .map_err(|e| format!("closing the session: {e}"))
    })
}
