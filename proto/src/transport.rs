//! The Zenoh side of the contract: one session builder for every participant and a
//! lock-step [`Link`] between two peers of one run (handshake, frames, control, liveliness).
//!
//! Choices (measured in `../shared/notes/zenoh-measured.md`, reasons in `docs/decisions.md`):
//! peer mode, multicast scouting off, explicit endpoints (loopback by default), a 2 s lease
//! so a frozen peer is noticed within about 2–3 s, blocking congestion control on every
//! publisher (the default drops), bounded subscriber queues, and step 0 gated on the peer's
//! liveliness token and on our publishers matching its subscribers (a put before that is a
//! silent no-op).
use crate::auth::{self, RunKey, ZENOH_USER};
use crate::keys::{key, validate_run_id, Topic};
use crate::msg::{Control, ControlKind, Handshake, Role};
use crate::record::Recorder;
use crate::PROTOCOL_VERSION;
use prost::Message;
use std::time::{Duration, Instant};
use zenoh::handlers::{FifoChannel, FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Session;

mod arrival;
use arrival::{Armed, Arrival, FrameCheck, FrameOf};

/// Keep large freed buffers in the process (glibc only). By default glibc hands chunks
/// above 128 KiB back to the OS when they are freed, and every new frame buffer then
/// page-faults its memory in again; on the 2-core VM this more than doubled the cost of an
/// exchange (docs/benchmarks.md). Node binaries call this once at start.
pub fn keep_large_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes two allocator thresholds; it is called before any
    // other thread exists and touches no memory of ours.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

/// Where a node listens and which peers it connects to (Zenoh locators such as
/// `tcp/127.0.0.1:7447` or `unixsock-stream//tmp/plunge.sock`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Endpoints {
    /// Locators to listen on.
    pub listen: Vec<String>,
    /// Locators to connect to.
    pub connect: Vec<String>,
}

/// Why the link failed. Every variant says what to do or what differed.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("zenoh: {0}")]
    /// Zenoh failed.
    Zenoh(String),
    #[error("bad link setting: {0}")]
    /// A bad setting.
    Config(String),
    #[error("no {peer} node appeared within {secs:.1} s (run id {run_id:?}; is it started with the same run id and endpoints?)")]
    /// The peer never appeared.
    NoPeer {
        /// The peer's role.
        peer: &'static str,
        /// The run id.
        run_id: String,
        /// How long we waited (s).
        secs: f64,
    },
    #[error("the {peer} node is gone (its liveliness token was withdrawn: it exited, crashed or stopped answering for a lease of {lease_ms} ms)")]
    /// The peer's liveliness token went away.
    PeerGone {
        /// The peer's role.
        peer: &'static str,
        /// The lease (ms).
        lease_ms: u64,
    },
    #[error("the {peer} node stopped the run: {reason}")]
    /// The peer sent STOP or ERROR.
    PeerStopped {
        /// The peer's role.
        peer: &'static str,
        /// Its reason.
        reason: String,
    },
    #[error("waited {secs:.1} s for {what} from the {peer} node (it is alive but silent; raise --step-timeout for slow steps)")]
    /// The peer is alive but silent.
    Timeout {
        /// What we waited for.
        what: &'static str,
        /// The peer's role.
        peer: &'static str,
        /// How long we waited (s).
        secs: f64,
    },
    #[error("handshake refused: {0}")]
    /// The peer refused the handshake.
    Refused(String),
    #[error("{0}")]
    /// Frames of another session: a second pair uses this run id (docs/protocol.md,
    /// Sessions).
    Twice(String),
    #[error("a frame was lost: {0}")]
    /// Both peers alive and waiting, and a frame one of them sent never arrived (found by
    /// the WAITING heartbeat, docs/protocol.md "Failures"); the peer was told.
    Lost(String),
    #[error("bad frame from the {peer} node: {reason}")]
    /// A frame that cannot be taken (its MAC does not check); the peer was told.
    BadFrame {
        /// The peer's role.
        peer: &'static str,
        /// Why.
        reason: String,
    },
}

pub(crate) fn z<E: std::fmt::Display>(e: E) -> LinkError {
    LinkError::Zenoh(e.to_string())
}

/// The name of a role in keys and messages.
pub fn role_name(role: Role) -> &'static str {
    match role {
        Role::Dem => "dem",
        Role::Fluid => "fluid",
        Role::Launcher => "launcher",
        Role::Unspecified => "unspecified",
    }
}

/// Settings of a [`Link`].
#[derive(Debug, Clone)]
pub struct LinkConfig {
    /// Run id both peers must share.
    pub run_id: String,
    /// Our role.
    pub role: Role,
    /// The peer's role.
    pub peer: Role,
    /// Where to listen and connect.
    pub endpoints: Endpoints,
    /// How long to wait for the peer to appear and answer the handshake.
    pub peer_timeout: Duration,
    /// How long to wait for one frame from a live peer.
    pub step_timeout: Duration,
    /// Zenoh link lease (ms): a frozen peer is declared gone after about this long.
    pub lease_ms: u64,
    /// Record every message this link sends and receives to this MCAP file
    /// ([`crate::record`]).
    pub record: Option<std::path::PathBuf>,
    /// The run's secret key: Zenoh sessions without it are refused, and every message
    /// carries a MAC ([`crate::auth`]). `None`: anyone who reaches the endpoint can join.
    pub key: Option<RunKey>,
    /// Join as a Zenoh client of the router on the connect endpoints (a run routed through
    /// [`crate::router::RunRouter`]) instead of as a peer. A router forwards between its
    /// clients; it does not broker between peers (Zenoh 1.10 takes peers of one region to
    /// be connected to each other).
    pub client: bool,
}

impl LinkConfig {
    /// Defaults: 30 s for the peer to appear, 600 s per frame, 2 s lease.
    pub fn new(run_id: &str, role: Role, peer: Role, endpoints: Endpoints) -> Self {
        LinkConfig {
            run_id: run_id.to_string(),
            role,
            peer,
            endpoints,
            peer_timeout: Duration::from_secs(30),
            step_timeout: Duration::from_secs(600),
            lease_ms: 2000,
            record: None,
            key: None,
            client: false,
        }
    }
}

/// The Zenoh configuration every Plunge participant uses: peer mode, multicast scouting
/// off, the given endpoints (nothing else is listened on), a short lease, fast connect
/// retries (a peer that starts a little later is reached within ~0.1 s of listening) and
/// larger link buffers.
pub fn session_config(endpoints: &Endpoints, lease_ms: u64) -> Result<zenoh::Config, LinkError> {
    let mut c = zenoh::Config::default();
    let list = |v: &[String]| -> Result<String, LinkError> {
        for e in v {
            if e.contains('"') || !e.contains('/') {
                return Err(LinkError::Config(format!(
                    "endpoint {e:?} is not a Zenoh locator like tcp/127.0.0.1:7447"
                )));
            }
        }
        Ok(format!(
            "[{}]",
            v.iter()
                .map(|e| format!("\"{e}\""))
                .collect::<Vec<_>>()
                .join(",")
        ))
    };
    let set = |c: &mut zenoh::Config, k: &str, v: &str| {
        c.insert_json5(k, v)
            .map_err(|e| LinkError::Config(format!("{k} = {v}: {e}")))
    };
    set(&mut c, "mode", "\"peer\"")?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "listen/endpoints", &list(&endpoints.listen)?)?;
    set(&mut c, "connect/endpoints", &list(&endpoints.connect)?)?;
    set(
        &mut c,
        "connect/retry",
        "{period_init_ms: 50, period_max_ms: 500, period_increase_factor: 1.5}",
    )?;
    set(&mut c, "transport/link/tx/lease", &lease_ms.to_string())?;
    // Opening a link to a frozen peer: its kernel still accepts the TCP connection into the
    // listen backlog, so an open waits for the Zenoh handshake. Zenoh's default 10 s made a
    // frozen fluid node seen after 12 s (issue 14); a quarter of the lease keeps it within
    // ~2.5 s. Opens on loopback take 1–22 ms (../shared/notes/zenoh-measured.md §6).
    let open_ms = (lease_ms / 4).max(250).to_string();
    set(&mut c, "transport/unicast/open_timeout", &open_ms)?;
    set(&mut c, "transport/unicast/accept_timeout", &open_ms)?;
    // Link buffers as tuned in the Zenoh note (§2): 256 KiB frames 0.75 → 0.51 ms here.
    set(&mut c, "transport/link/rx/buffer_size", "16777216")?;
    set(&mut c, "transport/link/tx/queue/size/data", "16")?;
    set(&mut c, "transport/link/tcp/so_rcvbuf", "4194304")?;
    set(&mut c, "transport/link/tcp/so_sndbuf", "4194304")?;
    Ok(c)
}

/// The runtime a link's session runs on (a link, a raw peer, an observer): one worker, as
/// the link's waits are event driven. (Zenoh needs a multi-thread runtime.)
pub fn link_runtime() -> Result<tokio::runtime::Runtime, LinkError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| LinkError::Zenoh(format!("tokio runtime: {e}")))
}

/// A user-password dictionary for Zenoh, in a file only this user can read, removed when
/// dropped (Zenoh reads it while the session opens).
pub struct Dictionary(std::path::PathBuf);

impl Drop for Dictionary {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Add Zenoh's user-password authentication with the run key's password to `c`: this
/// session presents it when it opens a link, and accepts only links that present it.
pub fn authenticate(c: &mut zenoh::Config, k: &RunKey) -> Result<Dictionary, LinkError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let pwd = k.zenoh_password();
    let nonce: [u8; 8] = auth::random_bytes().map_err(LinkError::Config)?;
    let path = std::env::temp_dir().join(format!(
        "plunge-usrpwd-{}-{}",
        std::process::id(),
        nonce.iter().map(|b| format!("{b:02x}")).collect::<String>()
    ));
    let io = |e: std::io::Error| LinkError::Config(format!("{}: {e}", path.display()));
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(&path)
        .map_err(io)?;
    let dict = Dictionary(path.clone());
    writeln!(f, "{ZENOH_USER}:{pwd}").map_err(io)?;
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| LinkError::Config(format!("{k}: {e}")))
    };
    set(c, "transport/auth/usrpwd/user", format!("\"{ZENOH_USER}\""))?;
    set(c, "transport/auth/usrpwd/password", format!("\"{pwd}\""))?;
    let p = path
        .to_str()
        .ok_or_else(|| LinkError::Config("temp dir is not UTF-8".into()))?;
    set(c, "transport/auth/usrpwd/dictionary_file", format!("{p:?}"))?;
    Ok(dict)
}

/// Time spent in the link, for the run counters.
#[derive(Debug, Clone, Copy, Default)]
pub struct LinkStats {
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames received.
    pub frames_received: u64,
    /// Bytes sent.
    pub bytes_sent: u64,
    /// Bytes received.
    pub bytes_received: u64,
    /// Inside `put` (serialisation into Zenoh's queues).
    pub send: Duration,
    /// Waiting for a frame (the peer computing, plus transfer), its unpacking included.
    pub wait: Duration,
    /// The part of `wait` after the frame had arrived: its copy out of Zenoh, its MAC and
    /// session checks, and its decoding by [`Link::recv_decoded`], when they were not done
    /// on arrival (work of this node, not of the peer).
    pub unpack: Duration,
    /// Encoding, sealing and putting frames sent in the background, on the link's own
    /// thread ([`Link::send_behind`]; not on this node's critical path).
    pub behind: Duration,
    /// Checking (MAC, session) and decoding the peer's frames as they arrived, on Zenoh's
    /// receiving thread ([`Link::decode_on_arrival`]; not on this node's critical path).
    pub on_arrival: Duration,
    /// Frames [`Link::recv_decoded`] took as decoded on arrival (the rest it decoded in
    /// line: they came before the checks or the decoder were armed).
    pub decoded_on_arrival: u64,
}

type Fifo = Subscriber<FifoChannelHandler<Sample>>;
/// A subscriber that never blocks Zenoh's thread: when full it drops the oldest sample. A
/// FIFO that nobody empties (repeated handshakes after the first, WAITING heartbeats while
/// the node computes a long step) would block the session's whole receive path, frames and
/// lease keep-alives included.
type Ring = Subscriber<RingChannelHandler<Sample>>;

/// The frames' subscriber: each sample checked (and decoded) as it arrives, then queued
/// ([`arrival`]).
type Frames = Subscriber<flume::Receiver<Arrival>>;

/// A queue a wait in [`Link::next`] reads from.
trait Queue {
    type Item;
    async fn take(&self) -> Result<Self::Item, LinkError>;
    /// An item already queued, if any.
    fn try_take(&self) -> Result<Option<Self::Item>, LinkError>;
}

impl Queue for Ring {
    type Item = Sample;
    async fn take(&self) -> Result<Sample, LinkError> {
        self.recv_async().await.map_err(z)
    }
    fn try_take(&self) -> Result<Option<Sample>, LinkError> {
        self.try_recv().map_err(z)
    }
}

impl Queue for Frames {
    type Item = Arrival;
    async fn take(&self) -> Result<Arrival, LinkError> {
        self.recv_async().await.map_err(|_| closed())
    }
    fn try_take(&self) -> Result<Option<Arrival>, LinkError> {
        match self.try_recv() {
            Ok(a) => Ok(Some(a)),
            Err(flume::TryRecvError::Empty) => Ok(None),
            Err(flume::TryRecvError::Disconnected) => Err(closed()),
        }
    }
}

fn closed() -> LinkError {
    LinkError::Zenoh("the frame subscriber is closed".into())
}

/// A lock-step link to the one peer of a run.
pub struct Link {
    rt: tokio::runtime::Runtime,
    session: Session,
    cfg: LinkConfig,
    /// Shared with a frame put in the background ([`Link::send_behind`]).
    frame_pub: std::sync::Arc<Publisher<'static>>,
    control_pub: Publisher<'static>,
    handshake_pub: Publisher<'static>,
    frame_sub: Frames,
    /// What this session's frames are checked with now (key and id from the handshake, the
    /// node's decoder); an early check made with another is done again.
    check: std::sync::Arc<FrameCheck>,
    /// The checks the frame subscriber's callback uses on arrival (armed at the handshake).
    armed: std::sync::Arc<Armed>,
    control_sub: Ring,
    handshake_sub: Ring,
    alive_sub: Fifo,
    _token: LivelinessToken,
    recorder: Option<std::sync::Mutex<Recorder>>,
    /// The key of this session's frames and control (from the run key and both nonces).
    session_key: Option<RunKey>,
    /// This pairing's id (crate::session), from both nonces; 0 until the handshake.
    session_id: u64,
    /// Frames of another session (a second pair with this run id) ignored so far.
    foreign_frames: u64,
    /// When we last answered a repeated handshake of the peer's.
    last_answer: std::sync::Mutex<Option<Instant>>,
    /// Control messages dropped because their MAC did not check.
    pub refused_control: std::sync::atomic::AtomicU64,
    /// Counters of the link.
    pub stats: LinkStats,
    /// When our last frame went out, to judge a peer's WAITING: for a frame put in the
    /// background, when its put returned (set by the task, [`Link::send_behind`]).
    last_sent_at: std::sync::Arc<std::sync::Mutex<Option<Instant>>>,
    /// Our handshake as sent: repeated while we wait for the peer's, and again when the
    /// peer repeats its own (it lacks ours).
    my_handshake: Vec<u8>,
    /// A frame being sealed and put in the background, if one is ([`Link::send_behind`]).
    behind: std::sync::Mutex<Option<Behind>>,
}

/// A payload Zenoh holds in one piece, as the owner of a [`bytes::Bytes`] view of it.
struct OnePiece(zenoh::bytes::ZBytes);

impl AsRef<[u8]> for OnePiece {
    fn as_ref(&self) -> &[u8] {
        match self.0.to_bytes() {
            std::borrow::Cow::Borrowed(b) => b,
            // Not made for such a payload (see `payload_bytes`).
            std::borrow::Cow::Owned(_) => &[],
        }
    }
}

/// The bytes of a received payload: a view of Zenoh's buffer when it is one piece (no
/// copy), else one contiguous copy.
fn payload_bytes(p: &zenoh::bytes::ZBytes) -> bytes::Bytes {
    match p.to_bytes() {
        std::borrow::Cow::Borrowed(_) => bytes::Bytes::from_owner(OnePiece(p.clone())),
        std::borrow::Cow::Owned(v) => bytes::Bytes::from(v),
    }
}

fn poisoned() -> LinkError {
    LinkError::Config(
        "a lock of the link (the frame put in the background, or when it went) is poisoned".into(),
    )
}

/// A frame put in the background: its task returns how long the encoding, seal and put
/// took, and the bytes that went out.
type Behind = tokio::task::JoinHandle<Result<(Duration, u64), LinkError>>;

/// What a wait in [`Link::next`] is for, and so what it does while it waits.
#[derive(Clone, Copy)]
enum Wait {
    /// The peer's handshake: ours is published again every half lease (a lost one is
    /// repaired; a receiver takes the first and ignores repeats).
    Handshake,
    /// The peer's next frame: after a lease, a WAITING heartbeat every half lease, and a
    /// peer's WAITING judged against what we sent.
    Frame,
}

impl Link {
    /// Open the session, declare everything, and wait (event-driven, no sleeping) until the
    /// peer's liveliness token is seen and our publishers match its subscribers.
    pub fn open(cfg: LinkConfig) -> Result<Link, LinkError> {
        validate_run_id(&cfg.run_id).map_err(LinkError::Config)?;
        let recorder = match &cfg.record {
            Some(path) => Some(std::sync::Mutex::new(
                Recorder::create(path).map_err(|e| LinkError::Config(e.to_string()))?,
            )),
            None => None,
        };
        let rt = link_runtime()?;
        let mut zcfg = session_config(&cfg.endpoints, cfg.lease_ms)?;
        if cfg.client {
            if !cfg.endpoints.listen.is_empty() || cfg.endpoints.connect.is_empty() {
                return Err(LinkError::Config(
                    "a client of a router connects to it and listens on nothing".into(),
                ));
            }
            zcfg.insert_json5("mode", "\"client\"")
                .map_err(|e| LinkError::Config(format!("mode = client: {e}")))?;
        }
        let dictionary = match &cfg.key {
            Some(k) => Some(authenticate(&mut zcfg, k)?),
            None => None,
        };
        let me = role_name(cfg.role);
        let peer = role_name(cfg.peer);
        let run = cfg.run_id.clone();
        let armed = std::sync::Arc::new(Armed::default());
        let parts = rt.block_on(async {
            let session = zenoh::open(zcfg).await.map_err(z)?;
            drop(dictionary);
            let frame_sub = session
                .declare_subscriber(key(&run, peer, Topic::Frame))
                .with(arrival::handler(std::sync::Arc::clone(&armed), 4))
                .await
                .map_err(z)?;
            let ring = |topic, n| {
                let s = session.clone();
                let k = key(&run, peer, topic);
                async move {
                    s.declare_subscriber(k)
                        .with(RingChannel::new(n))
                        .await
                        .map_err(z)
                }
            };
            let control_sub = ring(Topic::Control, 64).await?;
            let handshake_sub = ring(Topic::Handshake, 4).await?;
            let alive_sub = session
                .liveliness()
                .declare_subscriber(key(&run, peer, Topic::Alive))
                .history(true)
                .with(FifoChannel::new(16))
                .await
                .map_err(z)?;
            let publ = |topic| {
                let s = session.clone();
                let k = key(&run, me, topic);
                async move {
                    s.declare_publisher(k)
                        .congestion_control(CongestionControl::Block)
                        .express(true)
                        .await
                        .map_err(z)
                }
            };
            let frame_pub = publ(Topic::Frame).await?;
            let control_pub = publ(Topic::Control).await?;
            let handshake_pub = publ(Topic::Handshake).await?;
            let token = session
                .liveliness()
                .declare_token(key(&run, me, Topic::Alive))
                .await
                .map_err(z)?;
            Ok::<_, LinkError>((
                session,
                frame_sub,
                control_sub,
                handshake_sub,
                alive_sub,
                frame_pub,
                control_pub,
                handshake_pub,
                token,
            ))
        })?;
        let (
            session,
            frame_sub,
            control_sub,
            handshake_sub,
            alive_sub,
            frame_pub,
            control_pub,
            handshake_pub,
            token,
        ) = parts;
        let check = std::sync::Arc::new(FrameCheck::new(&cfg, None, crate::session::NONE, None));
        let link = Link {
            rt,
            session,
            cfg,
            frame_pub: std::sync::Arc::new(frame_pub),
            control_pub,
            handshake_pub,
            frame_sub,
            check,
            armed,
            control_sub,
            handshake_sub,
            alive_sub,
            _token: token,
            recorder,
            session_key: None,
            session_id: crate::session::NONE,
            foreign_frames: 0,
            last_answer: std::sync::Mutex::new(None),
            refused_control: Default::default(),
            stats: LinkStats::default(),
            last_sent_at: Default::default(),
            my_handshake: Vec::new(),
            behind: std::sync::Mutex::new(None),
        };
        link.wait_for_peer()?;
        Ok(link)
    }

    fn peer(&self) -> &'static str {
        role_name(self.cfg.peer)
    }

    /// Record a message sent by `role` (ours or the peer's) when the link records.
    fn tap(&self, role: &str, topic: Topic, bytes: &[u8]) -> Result<(), LinkError> {
        let Some(r) = &self.recorder else {
            return Ok(());
        };
        let mut r = r
            .lock()
            .map_err(|_| LinkError::Config("the recorder's lock is poisoned".into()))?;
        r.record(&key(&self.cfg.run_id, role, topic), topic, bytes)
            .map_err(|e| LinkError::Config(e.to_string()))
    }

    /// A control message's body when it may be acted on: without a run key, any; with one,
    /// only one sealed with this session's key (or the run key, for an ERROR sent before
    /// the session began). Others are counted in `refused_control` and ignored.
    fn control_body<'a>(&self, sealed: &'a [u8]) -> Option<&'a [u8]> {
        let Some(run_key) = &self.cfg.key else {
            return Some(sealed);
        };
        let body = self
            .session_key
            .as_ref()
            .and_then(|k| k.open(sealed).ok())
            .or_else(|| run_key.open(sealed).ok());
        if body.is_none() {
            self.refused_control
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        body
    }

    /// A control message of this session, decoded; `None` for one whose MAC does not
    /// check, that has no session trailer, or (once the handshake made this link's
    /// session) that belongs to another session. Before that, any is taken: a refusal of
    /// our handshake carries a session id we cannot know yet.
    fn control_msg(&self, sealed: &[u8]) -> Option<Control> {
        let (body, id) = crate::session::split(self.control_body(sealed)?)?;
        let ours = !self.paired() || id == self.session_id;
        ours.then(|| Control::decode(body).ok()).flatten()
    }

    /// Whether the handshake has made this link's session.
    fn paired(&self) -> bool {
        self.session_id != crate::session::NONE
    }

    fn me(&self) -> &'static str {
        role_name(self.cfg.role)
    }

    fn no_peer(&self) -> LinkError {
        LinkError::NoPeer {
            peer: self.peer(),
            run_id: self.cfg.run_id.clone(),
            secs: self.cfg.peer_timeout.as_secs_f64(),
        }
    }

    /// Block until the peer's token is alive and every publisher has a matching subscriber.
    fn wait_for_peer(&self) -> Result<(), LinkError> {
        let deadline = tokio::time::Instant::now() + self.cfg.peer_timeout;
        self.rt.block_on(async {
            loop {
                let s = tokio::time::timeout_at(deadline, self.alive_sub.recv_async())
                    .await
                    .map_err(|_| self.no_peer())?
                    .map_err(z)?;
                if s.kind() == SampleKind::Put {
                    break;
                }
            }
            for p in [&self.handshake_pub, &self.frame_pub, &self.control_pub] {
                let listener = p.matching_listener().await.map_err(z)?;
                if p.matching_status().await.map_err(z)?.matching() {
                    continue;
                }
                loop {
                    let st = tokio::time::timeout_at(deadline, listener.recv_async())
                        .await
                        .map_err(|_| self.no_peer())?
                        .map_err(z)?;
                    if st.matching() {
                        break;
                    }
                }
            }
            Ok(())
        })
    }

    /// Send our handshake and return the peer's, refused when the protocol major version,
    /// the run id, the role or the first step differs, or (with a run key) when its MAC does
    /// not check. A run that resumes at `mine.first_step` counts its frames from there.
    /// With a run key, the two handshakes' nonces make this session's key.
    pub fn handshake(&mut self, mut mine: Handshake) -> Result<Handshake, LinkError> {
        mine.protocol_major = PROTOCOL_VERSION.0;
        mine.protocol_minor = PROTOCOL_VERSION.1;
        mine.run_id = self.cfg.run_id.clone();
        mine.role = self.cfg.role as i32;
        let nonce: [u8; 16] = auth::random_bytes().map_err(LinkError::Config)?;
        mine.nonce = nonce.to_vec().into();
        mine.mac = Default::default();
        let first_step = mine.first_step;
        let mut bytes = mine.encode_to_vec();
        if let Some(k) = &self.cfg.key {
            bytes = k.seal(bytes);
        }
        let timeout = self.cfg.peer_timeout;
        self.tap(self.me(), Topic::Handshake, &bytes)?;
        self.my_handshake = bytes.clone();
        let received = self.rt.block_on(async {
            self.handshake_pub.put(bytes).await.map_err(z)?;
            let s = self
                .next(
                    &self.handshake_sub,
                    timeout,
                    "the handshake",
                    Wait::Handshake,
                )
                .await?;
            Ok::<_, LinkError>(s.payload().to_bytes().into_owned())
        })?;
        self.tap(self.peer(), Topic::Handshake, &received)?;
        // Both must start from the same step (docs/protocol.md, Restart).
        let checked = self
            .check_handshake(&received, &nonce)
            .and_then(|(theirs, key)| {
                if theirs.first_step == first_step {
                    Ok((theirs, key))
                } else {
                    Err(LinkError::Refused(
                        crate::checkpoint::first_step_difference(
                            self.peer(),
                            theirs.first_step,
                            first_step,
                        ),
                    ))
                }
            });
        match checked {
            Ok((theirs, session_key)) => {
                self.session_key = session_key;
                let (dem, fluid) = if self.cfg.role == Role::Dem {
                    (&nonce[..], &theirs.nonce[..])
                } else {
                    (&theirs.nonce[..], &nonce[..])
                };
                self.session_id = crate::session::session_id(dem, fluid);
                let decoder = self.check.decoder.clone();
                self.set_check(decoder, true)?;
                self.resume_at(first_step);
                Ok(theirs)
            }
            Err(e) => {
                // Every refusal tells the peer why (docs/protocol.md, Start-up), sealed with
                // the run key: the session key does not exist yet. It carries the session id
                // when the peer's handshake decoded (the peer may have taken ours and be
                // paired), else none.
                self.session_id = self.refused_session(&received, &nonce);
                let decoder = self.check.decoder.clone();
                self.set_check(decoder, false)?;
                let _ = self.send_control(ControlKind::ControlError, 0, &e.to_string());
                Err(e)
            }
        }
    }

    /// The session id of a handshake this node refuses: that of both nonces when it
    /// decodes (its MAC aside) with a 16-byte nonce, else none.
    fn refused_session(&self, received: &[u8], nonce: &[u8; 16]) -> u64 {
        let body = auth::unsealed(received).unwrap_or(received);
        match Handshake::decode(body) {
            Ok(h) if h.nonce.len() == 16 => match self.cfg.role {
                Role::Dem => crate::session::session_id(nonce, &h.nonce),
                _ => crate::session::session_id(&h.nonce, nonce),
            },
            _ => crate::session::NONE,
        }
    }

    /// The peer's handshake, decoded and checked, and (with a run key) this session's key.
    fn check_handshake(
        &self,
        received: &[u8],
        nonce: &[u8; 16],
    ) -> Result<(Handshake, Option<RunKey>), LinkError> {
        let body = match &self.cfg.key {
            Some(k) => k.open(received).map_err(|e| {
                LinkError::Refused(format!(
                    "the {} node's handshake: {e}; both participants need the run's key \
                     ({} or --key-file)",
                    self.peer(),
                    auth::KEY_ENV
                ))
            })?,
            None => received,
        };
        let theirs = Handshake::decode(body)
            .map_err(|e| LinkError::Refused(format!("handshake is not a valid message: {e}")))?;
        if self.cfg.key.is_none() && !theirs.mac.is_empty() {
            return Err(LinkError::Refused(format!(
                "the {} node holds a run key and this node has none; give it the same key \
                 ({} or --key-file)",
                self.peer(),
                auth::KEY_ENV
            )));
        }
        // Semantic versioning: before 1.0 a minor version may break the wire (0.4's checksum
        // does not check 0.3's frames), so under major 0 the minor must match too.
        if theirs.protocol_major != PROTOCOL_VERSION.0
            || (PROTOCOL_VERSION.0 == 0 && theirs.protocol_minor != PROTOCOL_VERSION.1)
        {
            return Err(LinkError::Refused(format!(
                "the {} node speaks protocol {}.{}, this node {}.{}",
                self.peer(),
                theirs.protocol_major,
                theirs.protocol_minor,
                PROTOCOL_VERSION.0,
                PROTOCOL_VERSION.1
            )));
        }
        if theirs.run_id != self.cfg.run_id {
            return Err(LinkError::Refused(format!(
                "the peer is in run {:?}, this node in {:?}",
                theirs.run_id, self.cfg.run_id
            )));
        }
        if theirs.role != self.cfg.peer as i32 {
            return Err(LinkError::Refused(format!(
                "expected a {} node, the peer says it is role {}",
                self.peer(),
                theirs.role
            )));
        }
        if let Some(c) = theirs
            .capabilities
            .iter()
            .find(|c| !crate::CAPABILITIES.contains(&c.as_str()))
        {
            return Err(LinkError::Refused(format!(
                "the {} node offers capability {c:?}; known: {:?}",
                self.peer(),
                crate::CAPABILITIES
            )));
        }
        if theirs.nonce.len() != 16 {
            return Err(LinkError::Refused(format!(
                "the {} node's handshake has a nonce of {} bytes; 16 are needed (they make the session)",
                self.peer(),
                theirs.nonce.len()
            )));
        }
        if let Some(k) = &self.cfg.key {
            let (dem, fluid) = if self.cfg.role == Role::Dem {
                (&nonce[..], &theirs.nonce[..])
            } else {
                (&theirs.nonce[..], &nonce[..])
            };
            let session = k.session(dem, fluid);
            return Ok((theirs, Some(session)));
        }
        Ok((theirs, None))
    }

    /// Wait for the next sample on `sub`, watching the peer's token and control messages
    /// (and, by `wait`, repeating our handshake or sending WAITING heartbeats).
    async fn next<Q: Queue>(
        &self,
        sub: &Q,
        timeout: Duration,
        what: &'static str,
        wait: Wait,
    ) -> Result<Q::Item, LinkError> {
        let deadline = tokio::time::sleep(timeout);
        tokio::pin!(deadline);
        let lease = Duration::from_millis(self.cfg.lease_ms);
        let first = match wait {
            Wait::Handshake => lease / 2,
            Wait::Frame => lease,
        };
        if matches!(wait, Wait::Frame) {
            // A frame that came while we computed is taken first: the peer's last frame and
            // then its STOP "finished" may both be queued, and the STOP must not hide the
            // frame (the controls stay queued for the next wait or the final linger).
            if let Some(s) = sub.try_take()? {
                return Ok(s);
            }
            // What came while we computed: a STOP or ERROR still counts, a WAITING is stale
            // (sent before the peer had our last frame; a live one repeats within half a
            // lease) and is not judged.
            while let Ok(Some(c)) = self.control_sub.try_recv() {
                self.on_control(c, wait, false).await?;
            }
        }
        let mut beat = tokio::time::interval_at(
            tokio::time::Instant::now() + first,
            (lease / 2).max(Duration::from_millis(10)),
        );
        loop {
            tokio::select! {
                biased;
                s = sub.take() => return s,
                c = self.control_sub.recv_async() => {
                    self.on_control(c.map_err(z)?, wait, true).await?;
                }
                h = self.handshake_sub.recv_async(), if matches!(wait, Wait::Frame) => {
                    // The peer repeats its handshake: ours did not reach it. Again, at most
                    // once per half lease: a peer that itself answers our repeat (or a
                    // second DEM node of this run id that repeats its own) would otherwise
                    // keep the two answering each other.
                    let h = h.map_err(z)?;
                    self.tap(self.peer(), Topic::Handshake, &h.payload().to_bytes())?;
                    let due = {
                        let mut last = self.last_answer.lock().map_err(|_| {
                            LinkError::Config("the link's answer clock is poisoned".into())
                        })?;
                        let due = last.is_none_or(|t| t.elapsed() >= lease / 2);
                        if due {
                            *last = Some(Instant::now());
                        }
                        due
                    };
                    if due {
                        self.repeat_handshake().await?;
                    }
                }
                _ = beat.tick() => {
                    match wait {
                        Wait::Handshake => self.repeat_handshake().await?,
                        // A WAITING tells the peer that the frame it owes has not come, and
                        // the peer judges it as sent after our own last frame: so none goes
                        // while that frame is still being made or put in the background.
                        Wait::Frame if self.putting_behind()? => {}
                        Wait::Frame => {
                            self.send_control_async(ControlKind::ControlWaiting, self.stats.frames_received, "").await?;
                        }
                    }
                }
                a = self.alive_sub.recv_async() => {
                    if a.map_err(z)?.kind() == SampleKind::Delete {
                        return Err(self.gone(wait).await);
                    }
                }
                _ = &mut deadline => {
                    return Err(LinkError::Timeout { what, peer: self.peer(), secs: timeout.as_secs_f64() });
                }
            }
        }
    }

    /// The peer's liveliness token was withdrawn. A peer that stops on purpose sends its
    /// STOP or ERROR first, but that arrives on another subscriber and can be delivered
    /// after the withdrawal (seen once in a full test run under load: a DEM node that
    /// refused the fluid's grid was reported only as gone). So the control messages are
    /// awaited a moment longer, a quarter lease at most 250 ms, and a reason given there is
    /// what is reported; otherwise the peer is gone.
    async fn gone(&self, wait: Wait) -> LinkError {
        let deadline = tokio::time::Instant::now() + self.last_words_grace();
        while let Ok(c) = tokio::time::timeout_at(deadline, self.control_sub.recv_async()).await {
            match c {
                Ok(c) => {
                    if let Err(e) = self.on_control(c, wait, false).await {
                        return e;
                    }
                }
                Err(_) => break,
            }
        }
        LinkError::PeerGone {
            peer: self.peer(),
            lease_ms: self.cfg.lease_ms,
        }
    }

    /// How long a peer whose token went is given for the STOP or ERROR it sent before it:
    /// a quarter lease, at most 250 ms.
    fn last_words_grace(&self) -> Duration {
        Duration::from_millis((self.cfg.lease_ms / 4).clamp(10, 250))
    }

    /// A control message from the peer: STOP or ERROR end the wait; with `judge`, a
    /// WAITING that shows a lost frame ends it too (the peer is told); the rest is ignored.
    async fn on_control(&self, c: Sample, wait: Wait, judge: bool) -> Result<(), LinkError> {
        let b = c.payload().to_bytes();
        self.tap(self.peer(), Topic::Control, &b)?;
        let Some(msg) = self.control_msg(&b) else {
            return Ok(());
        };
        let stop = msg.kind == ControlKind::ControlStop as i32;
        if stop || msg.kind == ControlKind::ControlError as i32 {
            let mut reason = msg.reason;
            // A peer that says it finished owed us the frame we wait for.
            if matches!(wait, Wait::Frame) && stop && reason == "finished" {
                reason = format!(
                    "{reason}, while its frame {} had not arrived (lost, or reordered behind the STOP)",
                    self.stats.frames_received
                );
            }
            return Err(LinkError::PeerStopped {
                peer: self.peer(),
                reason,
            });
        }
        if judge && matches!(wait, Wait::Frame) && msg.kind == ControlKind::ControlWaiting as i32 {
            if let Some(why) = self.lost(msg.step) {
                let reason = format!("a frame was lost: {why}");
                let _ = self
                    .send_control_async(
                        ControlKind::ControlError,
                        self.stats.frames_received,
                        &reason,
                    )
                    .await;
                return Err(LinkError::Lost(why));
            }
        }
        Ok(())
    }

    /// Publish our handshake once more, the same bytes.
    async fn repeat_handshake(&self) -> Result<(), LinkError> {
        self.tap(self.me(), Topic::Handshake, &self.my_handshake)?;
        self.handshake_pub
            .put(self.my_handshake.clone())
            .await
            .map_err(z)
    }

    /// The peer says it waits for our frame `j` while we wait for its next one: lost when
    /// we never sent frame `j` (both wait: the frame we wait for is the lost one), or when
    /// our last frame went out a lease or more ago (a live link delivers within a lease);
    /// `None` while it may still be on its way (a WAITING sent just before our last frame
    /// arrived). Nor while our own last frame is still being made or put in the
    /// background: it is on its way, not lost.
    fn lost(&self, j: u64) -> Option<String> {
        let (r, n) = (self.stats.frames_received, self.stats.frames_sent);
        let peer = self.peer();
        if self.putting_behind().unwrap_or(false) {
            return None;
        }
        if j >= n {
            return Some(format!(
                "the {peer} node waits for this node's frame {j}, which this node has not sent, while this node waits for its frame {r}: that frame was lost or held on the way"
            ));
        }
        let age = self.last_sent_at.lock().ok()?.as_ref()?.elapsed();
        let secs = age.as_secs_f64();
        (age >= Duration::from_millis(self.cfg.lease_ms)).then(|| {
            if j + 1 == n {
                format!("this node's frame {j}, sent {secs:.1} s ago, has not reached the {peer} node, which waits for it: lost or held on the way")
            } else {
                format!("the {peer} node waits for this node's frame {j}, though this node has sent up to frame {}, the last {secs:.1} s ago: frame {j} was lost or held on the way", n - 1)
            }
        })
    }

    /// Publish one encoded frame (blocking congestion control: never dropped).
    pub fn send_frame(&mut self, bytes: Vec<u8>) -> Result<(), LinkError> {
        self.flush()?;
        let t = Instant::now();
        let mut bytes = bytes;
        crate::session::append(&mut bytes, self.session_id);
        let bytes = match &self.session_key {
            Some(k) => k.seal(bytes),
            None => bytes,
        };
        let n = bytes.len() as u64;
        self.tap(self.me(), Topic::Frame, &bytes)?;
        self.rt
            .block_on(async { self.frame_pub.put(bytes).await.map_err(z) })?;
        self.stats.send += t.elapsed();
        self.counted(n)?;
        Ok(())
    }

    /// [`Link::send_frame`] for the frame `encode` makes, with the encoding, the seal and
    /// the put on the link's own thread, so that this thread goes on (to the peer's frame, which the parallel scheme has ready) while they
    /// run: on two cores, when the peer waits for this frame, its core is idle. The same
    /// bytes go out in the same order: every later send, control, linger and close first
    /// waits for this put and returns its error. A recorded link sends in line (the
    /// recording keeps the order of both sides' messages).
    pub fn send_behind<F>(&mut self, encode: F) -> Result<(), LinkError>
    where
        F: FnOnce() -> Vec<u8> + Send + 'static,
    {
        if self.recorder.is_some() {
            return self.send_frame(encode());
        }
        self.flush()?;
        let t = Instant::now();
        let (key, id) = (self.session_key.clone(), self.session_id);
        let publisher = std::sync::Arc::clone(&self.frame_pub);
        let sent_at = std::sync::Arc::clone(&self.last_sent_at);
        let task = self.rt.spawn(async move {
            let t = Instant::now();
            let mut bytes = encode();
            crate::session::append(&mut bytes, id);
            let bytes = match &key {
                Some(k) => k.seal(bytes),
                None => bytes,
            };
            let n = bytes.len() as u64;
            publisher.put(bytes).await.map_err(z)?;
            *sent_at.lock().map_err(|_| poisoned())? = Some(Instant::now());
            Ok((t.elapsed(), n))
        });
        *self.behind.lock().map_err(|_| poisoned())? = Some(task);
        self.stats.send += t.elapsed();
        self.stats.frames_sent += 1;
        Ok(())
    }

    /// Wait for a frame put in the background ([`Link::send_behind`]) and return its
    /// error; its time counts as [`LinkStats::behind`], its bytes as sent.
    pub fn flush(&mut self) -> Result<(), LinkError> {
        let (took, n) = self.join_behind()?;
        self.stats.behind += took;
        self.stats.bytes_sent += n;
        Ok(())
    }

    /// [`Link::flush`] without the counting (for `&self` callers: controls, linger, close).
    fn join_behind(&self) -> Result<(Duration, u64), LinkError> {
        let task = self.behind.lock().map_err(|_| poisoned())?.take();
        match task {
            Some(task) => self
                .rt
                .block_on(task)
                .map_err(|e| LinkError::Zenoh(format!("the frame put in the background: {e}")))?,
            None => Ok((Duration::ZERO, 0)),
        }
    }

    /// Count one frame of `n` bytes sent, now.
    fn counted(&mut self, n: u64) -> Result<(), LinkError> {
        *self.last_sent_at.lock().map_err(|_| poisoned())? = Some(Instant::now());
        self.stats.frames_sent += 1;
        self.stats.bytes_sent += n;
        Ok(())
    }

    /// Whether a frame of ours is still being made or put in the background.
    fn putting_behind(&self) -> Result<bool, LinkError> {
        Ok(self
            .behind
            .lock()
            .map_err(|_| poisoned())?
            .as_ref()
            .is_some_and(|t| !t.is_finished()))
    }

    /// The next frame from the peer (one contiguous copy of the reassembled payload),
    /// without its session trailer and MAC. Frames of another session (a second pair in
    /// this run id) are skipped by the fluid side and end the DEM side
    /// ([`LinkError::Twice`]; docs/protocol.md, Sessions).
    pub fn recv_frame(&mut self) -> Result<Vec<u8>, LinkError> {
        self.recv_frame_shared().map(Vec::from)
    }

    /// [`Link::recv_frame`] without the copy when Zenoh holds the payload in one piece (a
    /// frame in shared memory): the bytes are a view of Zenoh's buffer, which they keep
    /// until dropped. The MAC is checked on those bytes, and they are decoded from the same
    /// bytes: the segments are the user's alone (mode 0600), as the run key's file is.
    pub fn recv_frame_shared(&mut self) -> Result<bytes::Bytes, LinkError> {
        self.recv_checked().map(|(bytes, _)| bytes)
    }

    /// Decode each of the peer's frames with `decode` as it arrives, on Zenoh's receiving
    /// thread, after its MAC and session checks ([`arrival`], decision 89); take them with
    /// [`Link::recv_decoded`]. A frame that came before the handshake's checks were armed
    /// is checked and decoded in line instead, with the same result.
    pub fn decode_on_arrival<T, F>(&mut self, decode: F) -> Result<(), LinkError>
    where
        T: Send + 'static,
        F: Fn(bytes::Bytes) -> T + Send + Sync + 'static,
    {
        let decoder: arrival::Decoder = std::sync::Arc::new(move |b| Box::new(decode(b)));
        self.set_check(Some(decoder), self.session_id != crate::session::NONE)
    }

    /// The next frame from the peer, as the decoder given to [`Link::decode_on_arrival`]
    /// made it (of type `T`, that decoder's result): [`Link::recv_frame_shared`]'s checks,
    /// then the decoder's result, from the arrival or, when there was none, made now.
    pub fn recv_decoded<T: 'static>(&mut self) -> Result<T, LinkError> {
        let (bytes, early) = self.recv_checked()?;
        let t = Instant::now();
        let decoded = match (early, &self.check.decoder) {
            (Some(d), _) => {
                self.stats.decoded_on_arrival += 1;
                d
            }
            (None, Some(decode)) => decode(bytes),
            (None, None) => {
                return Err(LinkError::Config(
                    "recv_decoded needs a decoder: call decode_on_arrival first".into(),
                ))
            }
        };
        // Decoding in line is this node's work after the frame came, as its unpacking is.
        let took = t.elapsed();
        self.stats.wait += took;
        self.stats.unpack += took;
        decoded.downcast::<T>().map(|d| *d).map_err(|_| {
            LinkError::Config(format!(
                "recv_decoded::<{}> does not name the type decode_on_arrival's decoder makes",
                std::any::type_name::<T>()
            ))
        })
    }

    /// Frames from now on are checked with the session's key and id as they are now and
    /// with `decoder`; on arrival too when `arm`.
    fn set_check(&mut self, decoder: Option<arrival::Decoder>, arm: bool) -> Result<(), LinkError> {
        let check = std::sync::Arc::new(FrameCheck::new(
            &self.cfg,
            self.session_key.clone(),
            self.session_id,
            decoder,
        ));
        self.check = std::sync::Arc::clone(&check);
        if arm {
            self.armed.arm(check)?;
        }
        Ok(())
    }

    /// The next frame of this session with the decoder's result if it was decoded on
    /// arrival, and the look at a frame put in the background when none comes.
    fn recv_checked(&mut self) -> Result<(bytes::Bytes, Option<arrival::Decoded>), LinkError> {
        let got = self.recv_frame_in_line();
        if got.is_err() {
            // A frame of ours that failed in the background is why the peer is silent.
            let finished = self
                .behind
                .lock()
                .map_err(|_| poisoned())?
                .as_ref()
                .is_some_and(|t| t.is_finished());
            if finished {
                self.flush()?;
            }
        }
        got
    }

    /// [`Link::recv_checked`] without the look at a frame put in the background.
    fn recv_frame_in_line(
        &mut self,
    ) -> Result<(bytes::Bytes, Option<arrival::Decoded>), LinkError> {
        let t = Instant::now();
        let timeout = self.cfg.step_timeout;
        loop {
            let (got, arrived) = self.rt.block_on(async {
                let a = self
                    .next(&self.frame_sub, timeout, "a frame", Wait::Frame)
                    .await?;
                Ok::<_, LinkError>((a, Instant::now()))
            })?;
            // The arrival's verdict if it was made with the checks of now, else one now.
            let (bytes, body, decoded) = match got.early {
                Some(e) if std::sync::Arc::ptr_eq(&e.check, &self.check) => {
                    (e.bytes, e.body, e.decoded)
                }
                _ => {
                    let bytes = payload_bytes(got.sample.payload());
                    let body = self.check.body(&bytes);
                    (bytes, body, None)
                }
            };
            self.tap(self.peer(), Topic::Frame, &bytes)?;
            match body {
                Ok(n) => {
                    let mut bytes = bytes;
                    bytes.truncate(n);
                    self.stats.wait += t.elapsed();
                    self.stats.unpack += arrived.elapsed();
                    self.stats.on_arrival = self.armed.spent();
                    self.stats.frames_received += 1;
                    self.stats.bytes_received += bytes.len() as u64;
                    return Ok((bytes, decoded));
                }
                Err(FrameOf::Another(id)) if self.cfg.role == Role::Fluid => {
                    self.foreign_frames += 1;
                    if self.foreign_frames == 1 {
                        eprintln!(
                            "warning: a frame of another session ({id:016x}; this one is {:016x}) \
                             on {}: a second DEM node uses run id {:?}; its frames are ignored",
                            self.session_id, self.check.topic, self.cfg.run_id
                        );
                    }
                }
                Err(FrameOf::Another(id)) => {
                    let e = LinkError::Twice(format!(
                        "run id {:?} is in use twice: the fluid node on this endpoint is paired \
                         with another DEM node (its frames carry session {id:016x}, this node's \
                         is {:016x}); give each run its own run id, endpoint or run key",
                        self.cfg.run_id, self.session_id
                    ));
                    // Told to our own session's peer (if it is there); the other pair's
                    // fluid node ignores it.
                    let _ = self.send_control(ControlKind::ControlError, 0, &e.to_string());
                    return Err(e);
                }
                Err(FrameOf::Bad(e)) => {
                    let _ = self.send_control(ControlKind::ControlError, 0, &e.to_string());
                    return Err(e);
                }
            }
        }
    }

    /// Send a control message (STOP or ERROR carry a reason).
    pub fn send_control(
        &self,
        kind: ControlKind,
        step: u64,
        reason: &str,
    ) -> Result<(), LinkError> {
        // A frame put in the background goes first; its error, if any, is this node's
        // to report (the control is still sent).
        let behind = self.join_behind();
        self.rt
            .block_on(self.send_control_async(kind, step, reason))?;
        behind.map(|_| ())
    }

    /// [`Link::send_control`] from inside the link's runtime.
    async fn send_control_async(
        &self,
        kind: ControlKind,
        step: u64,
        reason: &str,
    ) -> Result<(), LinkError> {
        let bytes = self.control_bytes(kind, step, reason)?;
        self.control_pub.put(bytes).await.map_err(z)
    }

    /// A control message encoded, sealed and recorded.
    fn control_bytes(
        &self,
        kind: ControlKind,
        step: u64,
        reason: &str,
    ) -> Result<Vec<u8>, LinkError> {
        let msg = Control {
            kind: kind as i32,
            run_id: self.cfg.run_id.clone(),
            step,
            reason: reason.to_string(),
            ..Default::default()
        };
        let mut bytes = msg.encode_to_vec();
        crate::session::append(&mut bytes, self.session_id);
        if let Some(k) = self.session_key.as_ref().or(self.cfg.key.as_ref()) {
            bytes = k.seal(bytes);
        }
        self.tap(self.me(), Topic::Control, &bytes)?;
        Ok(bytes)
    }

    /// End of run: tell the peer we are done (STOP "finished"), then wait up to `grace`
    /// for its STOP or its token to go, so our last frame is delivered before we close.
    pub fn finish(self, step: u64, grace: Duration) -> Result<(), LinkError> {
        self.send_control(ControlKind::ControlStop, step, "finished")?;
        self.linger(grace);
        self.close()
    }

    /// Wait up to `grace` for the peer's STOP or ERROR, or for its token to go.
    pub fn linger(&self, grace: Duration) {
        let _ = self.join_behind();
        self.rt.block_on(async {
            let deadline = tokio::time::sleep(grace);
            tokio::pin!(deadline);
            loop {
                tokio::select! {
                    c = self.control_sub.recv_async() => {
                        if let Ok(c) = c {
                            let b = c.payload().to_bytes();
                            let _ = self.tap(self.peer(), Topic::Control, &b);
                            if let Some(m) = self.control_msg(&b) {
                                if m.kind == ControlKind::ControlStop as i32 || m.kind == ControlKind::ControlError as i32 { break; }
                            }
                        } else { break; }
                    }
                    a = self.alive_sub.recv_async() => {
                        match a {
                            Ok(s) if s.kind() == SampleKind::Put => {}
                            _ => {
                                // Its STOP may still be on its way behind the withdrawal
                                // (as in `gone`): take it into the recording.
                                let until = tokio::time::Instant::now() + self.last_words_grace();
                                while let Ok(Ok(c)) = tokio::time::timeout_at(until, self.control_sub.recv_async()).await {
                                    let b = c.payload().to_bytes();
                                    let _ = self.tap(self.peer(), Topic::Control, &b);
                                    if self.control_msg(&b).is_some_and(|m| m.kind == ControlKind::ControlStop as i32 || m.kind == ControlKind::ControlError as i32) {
                                        break;
                                    }
                                }
                                break;
                            }
                        }
                    }
                    _ = &mut deadline => break,
                }
            }
        });
    }

    /// Close the session explicitly (never rely on exit handlers; see the Zenoh note §9.11).
    pub fn close(self) -> Result<(), LinkError> {
        let behind = self.join_behind();
        let Link {
            rt,
            session,
            recorder,
            ..
        } = self;
        let closed = rt.block_on(async { session.close().await.map_err(z) });
        if let Some(r) = recorder {
            let r = r
                .into_inner()
                .map_err(|_| LinkError::Config("the recorder's lock is poisoned".into()))?;
            r.finish().map_err(|e| LinkError::Config(e.to_string()))?;
        }
        behind?;
        closed
    }

    /// The run id.
    pub fn run_id(&self) -> &str {
        &self.cfg.run_id
    }

    /// A run resumed from the checkpoint of coupling step `step` (both handshakes gave it
    /// as `first_step`): the next frame either way is frame `step`, as if frames 0 … step − 1
    /// had passed on this link (the WAITING heartbeat names steps of the whole run).
    fn resume_at(&mut self, step: u64) {
        self.stats.frames_sent = step;
        self.stats.frames_received = step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A payload in one piece is viewed without a copy (the view points into Zenoh's
    /// buffer); one in several pieces is copied into one. Both give its bytes.
    #[test]
    fn a_payload_in_one_piece_is_viewed_and_one_in_pieces_is_joined() {
        let whole: Vec<u8> = (0..100_000u32).map(|i| (i % 251) as u8).collect();
        let one = zenoh::bytes::ZBytes::from(whole.clone());
        let view = super::payload_bytes(&one);
        assert_eq!(&view[..], &whole[..]);
        match one.to_bytes() {
            std::borrow::Cow::Borrowed(b) => assert_eq!(view.as_ptr(), b.as_ptr(), "no copy"),
            std::borrow::Cow::Owned(_) => panic!("a Vec payload is one piece"),
        }
        let mut w = zenoh::bytes::ZBytes::writer();
        w.append(zenoh::bytes::ZBytes::from(whole[..40_000].to_vec()));
        w.append(zenoh::bytes::ZBytes::from(whole[40_000..].to_vec()));
        let pieces = w.finish();
        assert!(pieces.slices().count() > 1, "two pieces");
        assert_eq!(&super::payload_bytes(&pieces)[..], &whole[..]);
    }

    #[test]
    fn the_session_config_is_peer_mode_without_multicast() {
        let e = Endpoints {
            listen: vec!["tcp/127.0.0.1:7447".into()],
            connect: vec![],
        };
        let c = session_config(&e, 2000).expect("config");
        let text = format!("{c}");
        assert!(text.contains("\"mode\":\"peer\""), "{text}");
        let bad = Endpoints {
            listen: vec!["localhost".into()],
            connect: vec![],
        };
        let err = session_config(&bad, 2000).expect_err("bad endpoint");
        assert!(err.to_string().contains("\"localhost\""), "{err}");
    }
}
