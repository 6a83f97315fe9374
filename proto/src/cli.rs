//! The command-line options every node shares for its link (`--run-id`, `--listen`,
//! `--connect`, timeouts), so both nodes spell them alike.
use crate::auth::RunKey;
use crate::msg::Role;
use crate::transport::{Endpoints, LinkConfig};
use std::time::Duration;

/// Default loopback endpoint: the fluid node listens, the DEM node connects.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Checkpoint options of a node binary (docs/reliability.md), spelt alike by both nodes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CheckpointArgs {
    /// Write a checkpoint every T seconds of simulated time (rounded to whole coupling
    /// steps; a dry run: DEM steps), as step-N/<node>.ckpt under --checkpoint-dir.
    #[arg(long, value_name = "T")]
    pub checkpoint_every: Option<f64>,
    /// Folder of the checkpoints (default: OUT/checkpoints).
    #[arg(long, value_name = "DIR")]
    pub checkpoint_dir: Option<std::path::PathBuf>,
    /// Resume from this checkpoint file of this node (with the same scene), continuing
    /// the outputs in --out; in a coupled run the peer resumes from the same step.
    #[arg(long, value_name = "FILE")]
    pub restart: Option<std::path::PathBuf>,
}

impl CheckpointArgs {
    /// The checkpoint folder and period (s), if checkpoints are asked for; a period that is
    /// not a finite time > 0 is refused, naming the flag.
    pub fn plan(&self, out: &std::path::Path) -> Result<Option<(std::path::PathBuf, f64)>, String> {
        match self.checkpoint_every {
            None => Ok(None),
            Some(t) if t.is_finite() && t > 0.0 => Ok(Some((
                self.checkpoint_dir
                    .clone()
                    .unwrap_or_else(|| out.join("checkpoints")),
                t,
            ))),
            Some(t) => Err(format!(
                "--checkpoint-every {t}: a simulated time in seconds, finite and > 0"
            )),
        }
    }
}

/// Link options of a node binary.
#[derive(Debug, Clone, clap::Args)]
pub struct LinkArgs {
    /// Run id shared by the two nodes of one run (1–64 of A-Z a-z 0-9 _ -).
    #[arg(long, default_value = "plunge")]
    pub run_id: String,
    /// Zenoh locator to listen on (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Zenoh locator of the peer to connect to (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Zenoh locator of the run's router (`plunge run --router`, `plunge serve --router`):
    /// join as its client instead of listening or connecting to the peer.
    #[arg(long, value_name = "ENDPOINT", conflicts_with_all = ["listen", "connect"])]
    pub router: Option<String>,
    /// Seconds to wait for the peer to appear and shake hands.
    #[arg(long, default_value_t = 30.0)]
    pub peer_timeout: f64,
    /// Seconds to wait for one frame from a live peer.
    #[arg(long, default_value_t = 600.0)]
    pub step_timeout: f64,
    /// Zenoh lease (ms): a frozen peer is declared gone after about this long.
    #[arg(long, default_value_t = 2000)]
    pub lease_ms: u64,
    /// Record every message this node sends and receives to this MCAP file (handshakes,
    /// frames, STOP/ERROR, with times; `plunge protocol show` and Foxglove read it).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<std::path::PathBuf>,
    /// File holding the run's secret key (64 hex digits; `plunge run` passes its nodes the
    /// key in PLUNGE_RUN_KEY instead). Without a key anyone who reaches the endpoint can
    /// join the run (docs/protocol.md §7).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<std::path::PathBuf>,
    /// Allow --listen/--connect endpoints off this machine (default: loopback and Unix
    /// sockets only).
    #[arg(long)]
    pub allow_remote: bool,
}

/// Whether a Zenoh locator stays on this machine (loopback address or a Unix socket).
pub fn is_local(locator: &str) -> bool {
    let Some((proto, addr)) = locator.split_once('/') else {
        return false;
    };
    if proto.starts_with("unixsock") {
        return true;
    }
    let host = match addr.rsplit_once(':') {
        Some((h, _)) => h.trim_start_matches('[').trim_end_matches(']'),
        None => addr,
    };
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

impl LinkArgs {
    /// The link configuration; with neither `--listen` nor `--connect`, the fluid node
    /// listens on and the DEM node connects to [`DEFAULT_ENDPOINT`].
    pub fn config(&self, role: Role, peer: Role) -> Result<LinkConfig, String> {
        let mut ep = Endpoints {
            listen: self.listen.clone(),
            connect: self.connect.clone(),
        };
        if let Some(r) = &self.router {
            ep.connect.push(r.clone());
        }
        if ep.listen.is_empty() && ep.connect.is_empty() {
            match role {
                Role::Fluid => ep.listen.push(DEFAULT_ENDPOINT.into()),
                _ => ep.connect.push(DEFAULT_ENDPOINT.into()),
            }
        }
        for (name, v) in [
            ("--peer-timeout", self.peer_timeout),
            ("--step-timeout", self.step_timeout),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} is {v}; must be a number of seconds > 0"));
            }
        }
        for e in ep.listen.iter().chain(&ep.connect) {
            if !is_local(e) {
                if !self.allow_remote {
                    return Err(format!(
                        "endpoint {e} is not on this machine; pass --allow-remote to use it \
                         (and a run key: docs/protocol.md §7)"
                    ));
                }
                eprintln!("warning: endpoint {e} is reachable from other machines");
            }
        }
        let key = match &self.key_file {
            Some(path) => Some(RunKey::from_file(path)?),
            None => RunKey::from_env()?,
        };
        if key.is_none() {
            eprintln!(
                "warning: no run key ({} or --key-file): any local process that reaches this \
                 node's endpoint can join the run",
                crate::auth::KEY_ENV
            );
        }
        let mut c = LinkConfig::new(&self.run_id, role, peer, ep);
        c.key = key;
        c.peer_timeout = Duration::from_secs_f64(self.peer_timeout);
        c.step_timeout = Duration::from_secs_f64(self.step_timeout);
        c.lease_ms = self.lease_ms.max(200);
        c.record.clone_from(&self.record);
        c.client = self.router.is_some();
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::is_local;

    #[test]
    fn loopback_and_unix_sockets_are_local_other_addresses_are_not() {
        for e in [
            "tcp/127.0.0.1:7447",
            "tcp/localhost:7447",
            "tcp/[::1]:7447",
            "unixsock-stream//tmp/p.sock",
        ] {
            assert!(is_local(e), "{e}");
        }
        for e in [
            "tcp/0.0.0.0:7447",
            "tcp/192.168.1.4:7447",
            "tcp/[::]:7447",
            "tcp",
        ] {
            assert!(!is_local(e), "{e}");
        }
    }
}
