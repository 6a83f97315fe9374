//! The service's wire contract: one Zenoh queryable under `plunge/service/<name>/**`, asked
//! with `get` on one of the keys below; requests and replies are JSON (serde), small and
//! readable with `z_get` or any Zenoh client.
//!
//! | key                               | request body | reply                    |
//! |-----------------------------------|--------------|--------------------------|
//! | `plunge/service/<name>/submit`    | [`Submit`]   | [`Reply::Submitted`]     |
//! | `plunge/service/<name>/runs`      | —            | [`Reply::Runs`]          |
//! | `plunge/service/<name>/run/<id>`  | —            | [`Reply::Run`]           |
//! | `plunge/service/<name>/cancel/<id>` | —          | [`Reply::Cancelled`]     |
//! | `plunge/service/<name>/resume/<id>` | —          | [`Reply::Resumed`]       |
//! | `plunge/service/<name>/agent/<agent>/take` | —   | [`Reply::Job`]           |
//!
//! Any request may be answered with [`Reply::Error`] (a message naming what was wrong).
use crate::service::store::RunRecord;
use serde::{Deserialize, Serialize};

/// Where `plunge serve` listens unless told otherwise (and where clients look for it).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7450";
/// The service name unless told otherwise.
pub const DEFAULT_NAME: &str = "plunge";
/// The largest scene text a submission may carry (bytes).
pub const MAX_SCENE_BYTES: usize = 1 << 20;

/// The key expression of request `what` (`submit`, `runs`, `run/<id>`, `cancel/<id>`).
pub fn request_key(name: &str, what: &str) -> String {
    format!("plunge/service/{name}/{what}")
}

/// The key expression the service answers on.
pub fn service_wildcard(name: &str) -> String {
    format!("plunge/service/{name}/**")
}

/// A run to queue.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Submit {
    /// The scene file's name (for listings; the text below is what runs).
    pub scene_name: String,
    /// The scene file's text (TOML).
    pub scene_toml: String,
    /// A role (`dem` or `fluid`) an outside participant takes: that node is not started,
    /// and ours waits for the participant to join with the run's key.
    pub external: Option<String>,
    /// Seconds our node waits for its peer to join (default 30; an outside participant
    /// may need longer).
    pub wait: Option<f64>,
    /// Both nodes write checkpoints every this many seconds of simulated time.
    pub checkpoint_every: Option<f64>,
    /// Our node's Zenoh lease (ms; default 2000), for a participant across a network with
    /// pauses; the participant must use the same.
    #[serde(default)]
    pub lease_ms: Option<u64>,
    /// The agent (`plunge agent --name`) that takes the external role: it starts our node
    /// for it on its own host when the run starts.
    #[serde(default)]
    pub agent: Option<String>,
}

/// A role handed to an agent: what it needs to start our node for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// The run id.
    pub id: String,
    /// The role to take (`dem` or `fluid`).
    pub role: String,
    /// The scene file's name.
    pub scene_name: String,
    /// The scene's text.
    pub scene_toml: String,
    /// The run's endpoint (our other node's, or the run's router).
    pub endpoint: String,
    /// Join the endpoint as a router's client (`--router`) rather than as a peer.
    pub routed: bool,
    /// The run key (hex).
    pub key: String,
    /// Seconds the node waits for its peer.
    pub wait: Option<f64>,
    /// The run's Zenoh lease (ms), when not the default.
    pub lease_ms: Option<u64>,
}

/// What the service answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case")]
pub enum Reply {
    /// The run is queued.
    Submitted {
        /// Its run id.
        id: String,
        /// Where an outside participant joins (a run with an external role only).
        endpoint: Option<String>,
        /// The endpoint is the run's router: join as its client (`--router`), not as a
        /// peer (`--connect`).
        #[serde(default)]
        routed: bool,
        /// The run key (hex) an outside participant presents (a run with an external
        /// role only; no other reply carries it).
        key: Option<String>,
        /// The scene check's warnings.
        warnings: Vec<String>,
    },
    /// Every run the service knows, oldest first.
    Runs {
        /// Their records.
        runs: Vec<RunRecord>,
    },
    /// One run, with the last row of its DEM ledger (column, value) when it has one.
    Run {
        /// Its record.
        run: Box<RunRecord>,
        /// The last row of `dem/ledger.csv`.
        ledger: Vec<(String, String)>,
    },
    /// A cancel request was taken.
    Cancelled {
        /// The run.
        id: String,
        /// Its state when asked (`queued`: cancelled at once; `running`: its nodes are
        /// told to stop at their next step and keep their outputs).
        was: String,
    },
    /// A failed or cancelled run with checkpoints is queued again, to go on from its
    /// last complete checkpoint.
    Resumed {
        /// The run.
        id: String,
        /// The coupling step of the checkpoint it will resume from.
        step: u64,
    },
    /// An agent's role to take (`agent/<name>/take`), or none yet.
    Job {
        /// The role and how to join, when a run has one for this agent now.
        job: Option<Box<Job>>,
    },
    /// The request was refused.
    Error {
        /// Why.
        message: String,
    },
}
