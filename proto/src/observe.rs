//! A passive observer of one run: a Zenoh session that subscribes to every message of both
//! participants (`plunge/<run_id>/**`), publishes nothing and declares no liveliness token,
//! so the run goes exactly as it would without it. It can write what it sees to an MCAP
//! recording that `plunge protocol show|check|replay` read like a node's `--record`.
//!
//! Zenoh peers do not forward each other's samples (docs/protocol.md, Watching a run), so
//! an observer sees both sides only when both nodes have a link to it: it listens, and
//! both nodes are given its endpoint as an extra `--connect` (`plunge run --observer
//! ENDPOINT`). A node opens its links when its session opens, before it publishes its
//! handshake, so an observer that listens first sees the run from its first message. In a
//! keyed run the observer presents the run key (Zenoh user-password, as the nodes do);
//! messages are recorded as they were sent, MACs included, so `plunge protocol check
//! --key-file` checks them afterwards.
use crate::auth::RunKey;
use crate::keys::{run_wildcard, validate_run_id, Topic};
use crate::msg::{Control, ControlKind, FieldFrame};
use crate::record::Recorder;
use crate::transport::{authenticate, link_runtime, session_config, z, Endpoints, LinkError};
use prost::Message;
use std::path::Path;
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::Session;

/// One message seen, decoded as far as an observer needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// `dem` or `fluid` (the role in its key).
    pub sender: String,
    /// What it was.
    pub topic: Topic,
    /// A frame's or control message's step (0 for a handshake).
    pub step: u64,
    /// A frame's time (s; 0 otherwise).
    pub time: f64,
    /// A control message's kind (`CONTROL_STOP`, …; empty otherwise).
    pub control: String,
    /// A control message's reason (empty otherwise).
    pub reason: String,
    /// Its size on the wire (bytes).
    pub bytes: usize,
}

/// A passive observer (see the module doc).
pub struct Observer {
    rt: tokio::runtime::Runtime,
    session: Option<Session>,
    sub: Option<Subscriber<FifoChannelHandler<Sample>>>,
    recorder: Option<Recorder>,
    ends: usize,
}

impl Observer {
    /// Open a session on `endpoints` (listen, and/or connect to a node), subscribed to run
    /// `run_id`; with `key`, links present and require the run key; with `record`, every
    /// message goes to that MCAP file as it arrives.
    pub fn open(
        run_id: &str,
        endpoints: &Endpoints,
        key: Option<&RunKey>,
        record: Option<&Path>,
    ) -> Result<Observer, LinkError> {
        validate_run_id(run_id).map_err(LinkError::Config)?;
        let recorder = match record {
            Some(p) => Some(Recorder::create(p).map_err(|e| LinkError::Config(e.to_string()))?),
            None => None,
        };
        let rt = link_runtime()?;
        let mut cfg = session_config(endpoints, 2000)?;
        let dictionary = match key {
            Some(k) => Some(authenticate(&mut cfg, k)?),
            None => None,
        };
        let wildcard = run_wildcard(run_id);
        let (session, sub) = rt.block_on(async {
            let session = zenoh::open(cfg).await.map_err(z)?;
            drop(dictionary);
            let sub = session
                .declare_subscriber(wildcard)
                .with(zenoh::handlers::FifoChannel::new(1024))
                .await
                .map_err(z)?;
            Ok::<_, LinkError>((session, sub))
        })?;
        Ok(Observer {
            rt,
            session: Some(session),
            sub: Some(sub),
            recorder,
            ends: 0,
        })
    }

    /// The next message, or `None` when none came within `timeout`. Liveliness samples
    /// are not messages and are skipped.
    pub fn next(&mut self, timeout: Duration) -> Result<Option<Observed>, LinkError> {
        let Some(sub) = &self.sub else {
            return Ok(None);
        };
        loop {
            let got = self
                .rt
                .block_on(async { tokio::time::timeout(timeout, sub.recv_async()).await });
            let sample = match got {
                Err(_) => return Ok(None),
                Ok(s) => s.map_err(z)?,
            };
            let key = sample.key_expr().as_str().to_string();
            let mut parts = key.rsplit('/');
            let (topic, sender) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
            let topic = match topic {
                "handshake" => Topic::Handshake,
                "frame" => Topic::Frame,
                "control" => Topic::Control,
                _ => continue,
            };
            if sender != "dem" && sender != "fluid" {
                continue;
            }
            let bytes = sample.payload().to_bytes();
            if let Some(r) = &mut self.recorder {
                r.record(&key, topic, &bytes)
                    .map_err(|e| LinkError::Config(e.to_string()))?;
            }
            // A sealed message's MAC trailer is protobuf field 15: it decodes without the key.
            let mut seen = Observed {
                sender: sender.to_string(),
                topic,
                step: 0,
                time: 0.0,
                control: String::new(),
                reason: String::new(),
                bytes: bytes.len(),
            };
            match topic {
                Topic::Frame => {
                    if let Ok(f) = FieldFrame::decode(&*bytes) {
                        seen.step = f.step;
                        seen.time = f.time;
                    }
                }
                Topic::Control => {
                    if let Ok(c) = Control::decode(&*bytes) {
                        seen.step = c.step;
                        let kind = ControlKind::try_from(c.kind).ok();
                        seen.control = kind.map_or("?", |k| k.as_str_name()).to_string();
                        seen.reason = c.reason;
                        if matches!(
                            kind,
                            Some(ControlKind::ControlStop | ControlKind::ControlError)
                        ) {
                            self.ends += 1;
                        }
                    }
                }
                _ => {}
            }
            return Ok(Some(seen));
        }
    }

    /// How many STOP or ERROR messages have been seen (a finished run has two).
    pub fn ends(&self) -> usize {
        self.ends
    }

    /// Close the session and finish the recording.
    pub fn close(mut self) -> Result<(), LinkError> {
        drop(self.sub.take());
        if let Some(s) = self.session.take() {
            self.rt.block_on(async { s.close().await.map_err(z) })?;
        }
        if let Some(r) = self.recorder.take() {
            r.finish().map_err(|e| LinkError::Config(e.to_string()))?;
        }
        Ok(())
    }
}
