//! The service's embedded store: one folder per run under `<data>/runs/<id>/` holding the
//! run's outputs (`dem/`, `fluid/`, `launch.log`, `scene.toml`) and its record,
//! `manifest.json` (scene, versions, host, timing, state and the reason). A record is
//! written to a temporary file, synced, and renamed over the old one, so a service killed
//! at any instant leaves each record whole: a restarted service lists the same runs.
use crate::supervise::Live;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where a run is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    /// Waiting for cores.
    Queued,
    /// Its nodes are started; no step has been taken yet (handshake, fill, or an
    /// outside participant still to join).
    Starting,
    /// Steps are being taken.
    Running,
    /// Ended with every node's exit status 0.
    Done,
    /// A node failed, or the service ended while it ran (the reason says which).
    Failed,
    /// Cancelled by a client, or stopped with the service.
    Cancelled,
}

impl State {
    /// Whether the run has ended.
    pub fn is_final(self) -> bool {
        matches!(self, State::Done | State::Failed | State::Cancelled)
    }

    /// Its name as listed.
    pub fn name(self) -> &'static str {
        match self {
            State::Queued => "queued",
            State::Starting => "starting",
            State::Running => "running",
            State::Done => "done",
            State::Failed => "failed",
            State::Cancelled => "cancelled",
        }
    }
}

/// One run's record (its `manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Run id (`<service name>-<number>`), also the Zenoh run id.
    pub id: String,
    /// The submitted scene file's name.
    pub scene: String,
    /// Where it is.
    pub state: State,
    /// Why it failed or was cancelled (empty otherwise).
    pub reason: String,
    /// Unix time of submission, start and end (s).
    pub submitted: f64,
    /// Unix time its nodes were started.
    pub started: Option<f64>,
    /// Unix time it ended.
    pub ended: Option<f64>,
    /// Cores it holds while it runs (one per node we start).
    pub cost: usize,
    /// A role left to an outside participant.
    pub external: Option<String>,
    /// The run's Zenoh endpoint (where the fluid node, or ours for an outside peer, listens;
    /// in a routed run, the run's router).
    pub endpoint: Option<String>,
    /// Routed through a Zenoh router the service runs on the endpoint (`plunge serve
    /// --router`): every participant joins it as a client (`--router ENDPOINT`).
    #[serde(default)]
    pub routed: bool,
    /// The agent that takes the external role (`plunge submit --agent`).
    #[serde(default)]
    pub agent: Option<String>,
    /// Seconds our node waits for its peer.
    pub wait: Option<f64>,
    /// Checkpoint period (s of simulated time).
    pub checkpoint_every: Option<f64>,
    /// Our nodes' Zenoh lease (ms), when not the default.
    #[serde(default)]
    pub lease_ms: Option<u64>,
    /// The host the service runs on.
    pub host: String,
    /// The plunge version that ran it.
    pub version: String,
    /// Its output folder.
    pub out: PathBuf,
    /// Progress and nodes as last seen.
    pub live: Live,
    /// Times it was resumed from a checkpoint (`plunge resume`).
    #[serde(default)]
    pub resumes: u32,
    /// While queued to resume: the coupling step of the checkpoint it goes on from.
    #[serde(default)]
    pub resume_from: Option<u64>,
}

impl RunRecord {
    /// Wall time from start to end, or to `now` while it runs (s).
    pub fn wall(&self, now: f64) -> Option<f64> {
        self.started.map(|s| self.ended.unwrap_or(now) - s)
    }
}

/// Unix time now (s).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// This machine's host name (`unknown` if it has none).
pub fn host_name() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname(2) writes at most buf.len() bytes into our buffer.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match (rc, std::str::from_utf8(&buf[..end])) {
        (0, Ok(s)) if !s.is_empty() => s.to_string(),
        _ => "unknown".into(),
    }
}

/// The run folders of one service.
pub struct Store {
    root: PathBuf,
}

impl Store {
    /// The store in `data` (created).
    pub fn open(data: &Path) -> Result<Store, String> {
        let root = data.join("runs");
        std::fs::create_dir_all(&root).map_err(|e| format!("{}: {e}", root.display()))?;
        Ok(Store { root })
    }

    /// The folder of run `id`.
    pub fn run_dir(&self, id: &str) -> PathBuf {
        self.root.join(id)
    }

    /// Write `r`'s record whole (temporary file, sync, rename).
    pub fn save(&self, r: &RunRecord) -> Result<(), String> {
        let dir = self.run_dir(&r.id);
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let text = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
        let tmp = dir.join("manifest.json.tmp");
        let done = dir.join("manifest.json");
        let write = || -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(text.as_bytes())?;
            f.sync_all()?;
            std::fs::rename(&tmp, &done)
        };
        write().map_err(|e| format!("{}: {e}", done.display()))
    }

    /// Every record in the store, in run-id order; a folder without a readable record is
    /// reported on stderr and left alone.
    pub fn load_all(&self) -> Result<Vec<RunRecord>, String> {
        let mut out = Vec::new();
        let entries =
            std::fs::read_dir(&self.root).map_err(|e| format!("{}: {e}", self.root.display()))?;
        for e in entries.flatten() {
            let path = e.path().join("manifest.json");
            match std::fs::read_to_string(&path)
                .map_err(|e| e.to_string())
                .and_then(|t| serde_json::from_str::<RunRecord>(&t).map_err(|e| e.to_string()))
            {
                Ok(r) => out.push(r),
                Err(err) => eprintln!("warning: {}: {err}; left alone", path.display()),
            }
        }
        out.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(out)
    }
}

/// The last row of a CSV file with a header, as (column, value) pairs; reads only the
/// file's head and tail (a ledger grows by one row per coupling step).
pub fn last_csv_row(path: &Path) -> Vec<(String, String)> {
    use std::io::{BufRead, Read, Seek, SeekFrom};
    let Ok(mut f) = std::fs::File::open(path) else {
        return Vec::new();
    };
    let mut header = String::new();
    if std::io::BufReader::new(&f).read_line(&mut header).is_err() {
        return Vec::new();
    }
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut tail = String::new();
    if f.seek(SeekFrom::Start(len.saturating_sub(8192))).is_err()
        || f.read_to_string(&mut tail).is_err()
    {
        return Vec::new();
    }
    // Only whole lines (the last one ends with a newline when the writer flushed it).
    let last = tail
        .rsplit_terminator('\n')
        .find(|l| !l.trim().is_empty() && l.trim() != header.trim());
    match last {
        Some(row) if tail.ends_with('\n') || tail.lines().count() > 1 => header
            .trim()
            .split(',')
            .zip(row.trim().split(','))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: &str, state: State) -> RunRecord {
        RunRecord {
            id: id.into(),
            scene: "s.toml".into(),
            state,
            reason: String::new(),
            submitted: 1.0,
            started: None,
            ended: None,
            cost: 2,
            external: None,
            endpoint: None,
            routed: false,
            agent: None,
            wait: None,
            checkpoint_every: None,
            lease_ms: None,
            host: host_name(),
            version: "0".into(),
            out: PathBuf::from("x"),
            live: Live::default(),
            resumes: 0,
            resume_from: None,
        }
    }

    /// Records come back as saved, in id order, and a second save replaces the first
    /// whole (no temporary file is left).
    #[test]
    fn records_round_trip_and_replace() {
        let dir = std::env::temp_dir().join(format!("plunge-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let store = Store::open(&dir).expect("store");
        let mut b = record("p-0002", State::Queued);
        store.save(&b).expect("save");
        store.save(&record("p-0001", State::Done)).expect("save");
        b.state = State::Failed;
        b.reason = "the fluid node ended with signal: 9 (SIGKILL)".into();
        store.save(&b).expect("save again");
        let all = store.load_all().expect("load");
        assert_eq!(all.len(), 2);
        assert_eq!(all[0].id, "p-0001");
        assert_eq!(all[1], b);
        assert!(!store.run_dir("p-0002").join("manifest.json.tmp").exists());
        // A folder without a record (a run being created, or a stray one) is left alone.
        std::fs::create_dir_all(store.run_dir("p-0003")).expect("stray folder");
        assert_eq!(store.load_all().expect("load").len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The ledger's last whole row is read against its header.
    #[test]
    fn last_row_of_a_csv() {
        let p = std::env::temp_dir().join(format!("plunge-ledger-{}.csv", std::process::id()));
        std::fs::write(&p, "step,t,mass\n1,0.1,2\n2,0.2,3\n").expect("write");
        assert_eq!(
            last_csv_row(&p),
            vec![
                ("step".to_string(), "2".to_string()),
                ("t".to_string(), "0.2".to_string()),
                ("mass".to_string(), "3".to_string())
            ]
        );
        std::fs::write(&p, "step,t\n").expect("write");
        assert!(last_csv_row(&p).is_empty());
        let _ = std::fs::remove_file(&p);
    }
}
