//! The client side of the service: one Zenoh session connected to the service's endpoint
//! (with the service key when it has one), requests as `get` on the keys of
//! [`crate::service::api`], and the CLI's `plunge submit|runs|watch|cancel` on top.
use crate::service::api::{request_key, Job, Reply, Submit};
use crate::service::store::{unix_now, RunRecord, State};
use plunge_proto::auth::RunKey;
use plunge_proto::transport::{authenticate, link_runtime, session_config, Endpoints};
use std::path::Path;
use std::time::{Duration, Instant};

/// A connection to one service.
pub struct Client {
    rt: tokio::runtime::Runtime,
    session: zenoh::Session,
    name: String,
    endpoint: String,
}

impl Client {
    /// Connect to service `name` at `endpoint`, presenting `key` when given.
    pub fn connect(endpoint: &str, name: &str, key: Option<&RunKey>) -> Result<Client, String> {
        let endpoints = Endpoints {
            listen: vec![],
            connect: vec![endpoint.to_string()],
        };
        let mut cfg = session_config(&endpoints, 2000).map_err(|e| e.to_string())?;
        let dictionary = match key {
            Some(k) => Some(authenticate(&mut cfg, k).map_err(|e| e.to_string())?),
            None => None,
        };
        let rt = link_runtime().map_err(|e| e.to_string())?;
        let session = rt
            .block_on(async { zenoh::open(cfg).await })
            .map_err(|e| format!("cannot open a Zenoh session to {endpoint}: {e}"))?;
        drop(dictionary);
        Ok(Client {
            rt,
            session,
            name: name.to_string(),
            endpoint: endpoint.to_string(),
        })
    }

    /// Ask `what` with `body`; the service's reply, or an error when no link to the
    /// service opens, or none answers, within 10 s (a service that is not there, or that
    /// refused our link for want of its key).
    pub fn request(&self, what: &str, body: Vec<u8>) -> Result<Reply, String> {
        let key = request_key(&self.name, what);
        let deadline = Instant::now() + Duration::from_secs(10);
        self.rt.block_on(async {
            // First a link: the session retries its connect in the background.
            while self.session.info().peers_zid().await.next().is_none() {
                if Instant::now() > deadline {
                    return Err(format!(
                        "no link to {} within 10 s (is `plunge serve` running there? a \
                         service started with a key refuses clients without --key-file)",
                        self.endpoint
                    ));
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            // Then the service's queryable, whose declaration follows the link: a query
            // that no queryable matches ends at once with no reply, so ask again until the
            // deadline. One that reaches the service waits for its answer (a submission's
            // scene check takes a second or two; the time-out only guards a frozen service).
            while Instant::now() < deadline {
                let replies = self
                    .session
                    .get(&key)
                    .payload(body.clone())
                    .timeout(Duration::from_secs(60))
                    .await
                    .map_err(|e| format!("asking {key}: {e}"))?;
                if let Ok(reply) = replies.recv_async().await {
                    let sample = reply.result().map_err(|e| {
                        format!(
                            "{key}: no answer: {}",
                            e.payload()
                                .try_to_string()
                                .map_or_else(|_| "(not text)".into(), |s| s.into_owned())
                        )
                    })?;
                    return serde_json::from_slice::<Reply>(&sample.payload().to_bytes())
                        .map_err(|e| format!("{key}: a reply that is not the service's: {e}"));
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            Err(format!(
                "no Plunge service `{}` answered at {} within 10 s (is this its --name?)",
                self.name, self.endpoint
            ))
        })
    }

    /// Submit a scene file.
    pub fn submit(
        &self,
        scene: &Path,
        external: Option<&str>,
        wait: Option<f64>,
        checkpoint_every: Option<f64>,
        lease_ms: Option<u64>,
    ) -> Result<Reply, String> {
        let text =
            std::fs::read_to_string(scene).map_err(|e| format!("{}: {e}", scene.display()))?;
        self.submit_request(&Submit {
            scene_name: scene
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            scene_toml: text,
            external: external.map(str::to_string),
            wait,
            checkpoint_every,
            lease_ms,
            agent: None,
        })
    }

    /// Submit a submission as it is (every field, e.g. the agent).
    pub fn submit_request(&self, s: &Submit) -> Result<Reply, String> {
        let body = serde_json::to_vec(s).map_err(|e| e.to_string())?;
        refused(self.request("submit", body)?)
    }

    /// As agent `agent`, ask for a role to take; none when no run has one for it now.
    pub fn take(&self, agent: &str) -> Result<Option<Job>, String> {
        match refused(self.request(&format!("agent/{agent}/take"), Vec::new())?)? {
            Reply::Job { job } => Ok(job.map(|j| *j)),
            r => Err(format!("unexpected reply {r:?}")),
        }
    }

    /// Every run on record.
    pub fn runs(&self) -> Result<Vec<RunRecord>, String> {
        match refused(self.request("runs", Vec::new())?)? {
            Reply::Runs { runs } => Ok(runs),
            r => Err(format!("unexpected reply {r:?}")),
        }
    }

    /// One run and its ledger's last row.
    pub fn run(&self, id: &str) -> Result<(RunRecord, Vec<(String, String)>), String> {
        match refused(self.request(&format!("run/{id}"), Vec::new())?)? {
            Reply::Run { run, ledger } => Ok((*run, ledger)),
            r => Err(format!("unexpected reply {r:?}")),
        }
    }

    /// Ask the service to cancel a run.
    pub fn cancel(&self, id: &str) -> Result<String, String> {
        match refused(self.request(&format!("cancel/{id}"), Vec::new())?)? {
            Reply::Cancelled { was, .. } => Ok(was),
            r => Err(format!("unexpected reply {r:?}")),
        }
    }

    /// Queue a failed or cancelled run again from its last complete checkpoint; the
    /// coupling step it resumes at.
    pub fn resume(&self, id: &str) -> Result<u64, String> {
        match refused(self.request(&format!("resume/{id}"), Vec::new())?)? {
            Reply::Resumed { step, .. } => Ok(step),
            r => Err(format!("unexpected reply {r:?}")),
        }
    }

    /// Follow a run until it ends, printing a line each time what is shown changes
    /// (`every` apart at most); its final record.
    pub fn watch(&self, id: &str, every: Duration) -> Result<RunRecord, String> {
        let mut last = String::new();
        loop {
            let (run, ledger) = self.run(id)?;
            let line = watch_line(&run, &ledger);
            if line != last {
                println!("{line}");
                last = line;
            }
            if run.state.is_final() {
                return Ok(run);
            }
            std::thread::sleep(every);
        }
    }

    /// Close the session.
    pub fn close(self) {
        let _ = self.rt.block_on(async { self.session.close().await });
    }
}

/// An error reply as an error.
fn refused(r: Reply) -> Result<Reply, String> {
    match r {
        Reply::Error { message } => Err(message),
        r => Ok(r),
    }
}

/// One line of `plunge watch`: state, step, simulated time, the nodes, the ledger's
/// conservation columns, and the reason once it has ended.
pub fn watch_line(run: &RunRecord, ledger: &[(String, String)]) -> String {
    let mut s = format!("{} {}", run.id, run.state.name());
    let l = &run.live;
    if l.steps > 0 {
        s += &format!(
            " step {}/{} ({:.0}%) t = {:.4} s",
            l.step,
            l.steps,
            100.0 * l.step as f64 / l.steps as f64,
            l.time
        );
    }
    if !l.nodes.is_empty() {
        let nodes: Vec<String> = l
            .nodes
            .iter()
            .map(|n| format!("{} {}", n.label, n.state))
            .collect();
        s += &format!(" [{}]", nodes.join(", "));
    }
    if !ledger.is_empty() {
        // Integers as they are, other numbers to four digits.
        let short = |v: &str| match v.parse::<f64>() {
            Ok(x) if x.fract() != 0.0 || v.contains('e') => format!("{x:.3e}"),
            _ => v.to_string(),
        };
        let cells: Vec<String> = ledger
            .iter()
            .map(|(k, v)| format!("{k}={}", short(v)))
            .collect();
        s += &format!(" ledger: {}", cells.join(" "));
    }
    if !run.reason.is_empty() {
        s += &format!(" — {}", run.reason);
    }
    s
}

/// The `plunge runs` table.
pub fn runs_table(runs: &[RunRecord]) -> String {
    let now = unix_now();
    let mut s = format!(
        "{:<16} {:<10} {:<28} {:>9} {:>8}  {}\n",
        "RUN", "STATE", "SCENE", "PROGRESS", "WALL", "REASON / OUTPUTS"
    );
    for r in runs {
        let progress = if r.live.steps > 0 {
            format!("{:.0}%", 100.0 * r.live.step as f64 / r.live.steps as f64)
        } else if r.state == State::Done {
            "100%".into()
        } else {
            "-".into()
        };
        let wall = r.wall(now).map_or("-".into(), |w| format!("{w:.1} s"));
        let tail = if r.reason.is_empty() {
            r.out.display().to_string()
        } else {
            r.reason.clone()
        };
        s += &format!(
            "{:<16} {:<10} {:<28} {:>9} {:>8}  {}\n",
            r.id,
            r.state.name(),
            r.scene,
            progress,
            wall,
            tail
        );
    }
    s
}
