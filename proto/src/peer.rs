//! A participant at the message level, for tools that test the protocol (the conformance
//! suite of `plunge protocol conform`): it declares the same keys, token and subscribers as
//! a [`crate::transport::Link`], but publishes exactly the bytes it is given (no version,
//! run id or MAC filled in) and hands every message and every change of the peer's token
//! to its caller as an [`Event`], in arrival order, without checking anything. That is what
//! a test needs to send a wrong handshake or a corrupt frame and watch what the participant
//! under test does.
use crate::auth::RunKey;
use crate::keys::{key, validate_run_id, Topic};
use crate::msg::Role;
use crate::transport::{
    authenticate, link_runtime, role_name, session_config, z, Endpoints, LinkError,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Session;

/// What arrived from the peer.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Bytes on the peer's handshake key.
    Handshake(Vec<u8>),
    /// Bytes on the peer's frame key.
    Frame(Vec<u8>),
    /// Bytes on the peer's control key.
    Control(Vec<u8>),
    /// The peer's liveliness token appeared.
    PeerAlive,
    /// The peer's liveliness token was withdrawn (it closed, exited, or its lease expired).
    PeerGone,
}

/// Where a peer's events go.
type Sink = Arc<dyn Fn(Event) + Send + Sync>;

/// A raw participant of one run (see the module doc).
pub struct RawPeer {
    rt: tokio::runtime::Runtime,
    session: Option<Session>,
    publishers: Vec<(Topic, Publisher<'static>)>,
    _subscribers: Vec<Subscriber<()>>,
    token: Option<LivelinessToken>,
    alive: Arc<AtomicBool>,
    events: Receiver<Event>,
}

/// Who a raw peer is and how it reaches the other participant.
#[derive(Clone, Copy)]
pub struct PeerSpec<'a> {
    /// The run id.
    pub run_id: &'a str,
    /// The role this peer takes.
    pub role: Role,
    /// The role of the participant it talks to.
    pub peer: Role,
    /// Where it listens and connects.
    pub endpoints: &'a Endpoints,
    /// Zenoh lease (ms).
    pub lease_ms: u64,
    /// The run key, for Zenoh's authentication (messages are sealed or not by the caller).
    pub key: Option<&'a RunKey>,
}

impl RawPeer {
    /// Open a session as `spec` says, with the Zenoh settings of every participant and,
    /// with a key, its Zenoh authentication.
    pub fn open(spec: &PeerSpec) -> Result<RawPeer, LinkError> {
        let (tx, events) = channel();
        let sink: Sink = Arc::new(move |e| {
            let _ = tx.send(e);
        });
        RawPeer::open_with(spec, sink, events)
    }

    /// [`RawPeer::open`], its events sent tagged with `tag` to `sink` (so that one thread
    /// can serve several peers, as the fault proxy does); [`RawPeer::next`] then returns
    /// nothing.
    pub fn open_into(
        spec: &PeerSpec,
        tag: u8,
        sink: Sender<(u8, Event)>,
    ) -> Result<RawPeer, LinkError> {
        let f: Sink = Arc::new(move |e| {
            let _ = sink.send((tag, e));
        });
        let (_, events) = channel();
        RawPeer::open_with(spec, f, events)
    }

    fn open_with(spec: &PeerSpec, tx: Sink, events: Receiver<Event>) -> Result<RawPeer, LinkError> {
        let PeerSpec {
            run_id,
            role,
            peer,
            endpoints,
            lease_ms,
            key: key_for_zenoh,
        } = *spec;
        validate_run_id(run_id).map_err(LinkError::Config)?;
        let rt = link_runtime()?;
        let mut cfg = session_config(endpoints, lease_ms)?;
        let dictionary = match key_for_zenoh {
            Some(k) => Some(authenticate(&mut cfg, k)?),
            None => None,
        };
        let (me, them) = (role_name(role), role_name(peer));
        let alive = Arc::new(AtomicBool::new(false));
        let (session, publishers, subscribers, token) = rt.block_on(async {
            let session = zenoh::open(cfg).await.map_err(z)?;
            drop(dictionary);
            let mut subscribers = Vec::new();
            for topic in [Topic::Handshake, Topic::Frame, Topic::Control] {
                let tx = tx.clone();
                let wrap = match topic {
                    Topic::Handshake => Event::Handshake,
                    Topic::Frame => Event::Frame,
                    _ => Event::Control,
                };
                subscribers.push(
                    session
                        .declare_subscriber(key(run_id, them, topic))
                        .callback(move |s| tx(wrap(s.payload().to_bytes().into_owned())))
                        .await
                        .map_err(z)?,
                );
            }
            let flag = alive.clone();
            subscribers.push(
                session
                    .liveliness()
                    .declare_subscriber(key(run_id, them, Topic::Alive))
                    .history(true)
                    .callback(move |s| {
                        let up = s.kind() == SampleKind::Put;
                        flag.store(up, Ordering::SeqCst);
                        tx(if up {
                            Event::PeerAlive
                        } else {
                            Event::PeerGone
                        });
                    })
                    .await
                    .map_err(z)?,
            );
            let mut publishers = Vec::new();
            for topic in [Topic::Handshake, Topic::Frame, Topic::Control] {
                publishers.push((
                    topic,
                    session
                        .declare_publisher(key(run_id, me, topic))
                        .congestion_control(CongestionControl::Block)
                        .express(true)
                        .await
                        .map_err(z)?,
                ));
            }
            let token = session
                .liveliness()
                .declare_token(key(run_id, me, Topic::Alive))
                .await
                .map_err(z)?;
            Ok::<_, LinkError>((session, publishers, subscribers, token))
        })?;
        Ok(RawPeer {
            rt,
            session: Some(session),
            publishers,
            _subscribers: subscribers,
            token: Some(token),
            alive,
            events,
        })
    }

    /// Wait until the peer's token is up and each of our publishers matches one of its
    /// subscribers (before that a put is lost); false when `timeout` passes first.
    pub fn wait_for_peer(&self, timeout: Duration) -> Result<bool, LinkError> {
        let deadline = Instant::now() + timeout;
        self.rt.block_on(async {
            loop {
                let mut ready = self.alive.load(Ordering::SeqCst);
                for (_, p) in &self.publishers {
                    ready = ready && p.matching_status().await.map_err(z)?.matching();
                }
                if ready {
                    return Ok(true);
                }
                if Instant::now() >= deadline {
                    return Ok(false);
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        })
    }

    /// Whether the peer's token is up now.
    pub fn peer_alive(&self) -> bool {
        self.alive.load(Ordering::SeqCst)
    }

    /// Publish `bytes` on our key of `topic`, as they are.
    pub fn put(&self, topic: Topic, bytes: Vec<u8>) -> Result<(), LinkError> {
        let p = self
            .publishers
            .iter()
            .find(|(t, _)| *t == topic)
            .map(|(_, p)| p)
            .ok_or_else(|| LinkError::Config(format!("no publisher for {topic:?}")))?;
        self.rt.block_on(async { p.put(bytes).await.map_err(z) })
    }

    /// The next event, or `None` when `timeout` passes first.
    pub fn next(&self, timeout: Duration) -> Option<Event> {
        self.events.recv_timeout(timeout).ok()
    }

    /// Withdraw our liveliness token (the session stays open).
    pub fn withdraw_token(&mut self) -> Result<(), LinkError> {
        if let Some(t) = self.token.take() {
            self.rt.block_on(async { t.undeclare().await.map_err(z) })?;
        }
        Ok(())
    }

    /// Close the session (the token goes with it).
    pub fn close(mut self) -> Result<(), LinkError> {
        match self.session.take() {
            Some(s) => self.rt.block_on(async { s.close().await.map_err(z) }),
            None => Ok(()),
        }
    }
}
