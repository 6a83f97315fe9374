//! A peer's frames checked, and decoded, as they arrive: on Zenoh's receiving thread, in
//! the frame subscriber's callback, instead of on the node's own thread when it asks for
//! the frame (decision 89).
//!
//! Why: in the parallel scheme the peer's frame of a step is usually there before the node
//! asks for it, and the node that sets the pace (the fluid in the paper box, the DEM in
//! the wet dump) then spent its own time on the MAC, the checksum and the copy out of the
//! frame while the other core idled. The checks are the same pure functions of the bytes
//! and of the session's key and id, so a frame checked early gives the same verdict, the
//! same error and the same decoded values as one checked in line; the link takes an early
//! verdict only when it was made with the session's checks of now ([`FrameCheck`], by
//! pointer), else it checks again in line.
use super::LinkError;
use crate::auth::RunKey;
use std::any::Any;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::sample::Sample;

/// A decoder's result, as the link holds it (the node names its type when it takes it).
pub(super) type Decoded = Box<dyn Any + Send>;

/// A node's decoder of a frame body (after the MAC and session checks), e.g.
/// `ParticleFields::decode` with its run id, grid id and sizes.
pub(super) type Decoder = Arc<dyn Fn(bytes::Bytes) -> Decoded + Send + Sync>;

/// Why a received frame is not taken.
pub(super) enum FrameOf {
    /// It belongs to another session (its id).
    Another(u64),
    /// It is broken: the error to report.
    Bad(LinkError),
}

/// Everything a frame is checked with: the session's key and id (from the handshake), the
/// names for the errors, and the node's decoder if it gave one.
pub(super) struct FrameCheck {
    pub key: Option<RunKey>,
    pub session_id: u64,
    pub peer: &'static str,
    /// The frame topic's key expression, for the errors.
    pub topic: String,
    pub decoder: Option<Decoder>,
}

impl FrameCheck {
    /// The checks of a link of `cfg` with the session's `key` and `session_id`.
    pub fn new(
        cfg: &super::LinkConfig,
        key: Option<RunKey>,
        session_id: u64,
        decoder: Option<Decoder>,
    ) -> Self {
        let peer = super::role_name(cfg.peer);
        FrameCheck {
            key,
            session_id,
            peer,
            topic: crate::keys::key(&cfg.run_id, peer, crate::keys::Topic::Frame),
            decoder,
        }
    }

    /// The length of a received frame's body (before its session trailer and MAC), or why
    /// it is not a frame of this session (docs/protocol.md, Sessions and MAC).
    pub fn body(&self, bytes: &[u8]) -> Result<usize, FrameOf> {
        let bad = |why: String| {
            FrameOf::Bad(LinkError::BadFrame {
                peer: self.peer,
                reason: format!("the frame on {}: {why}", self.topic),
            })
        };
        let inner = match &self.key {
            Some(k) => match k.open(bytes) {
                Ok(b) => b,
                Err(e) => {
                    // Another keyed session's frame fails our MAC: told apart by its
                    // session id (unauthenticated, so it only ever makes us ignore or leave).
                    return match crate::auth::unsealed(bytes).and_then(crate::session::split) {
                        Some((_, id)) if id != self.session_id => Err(FrameOf::Another(id)),
                        _ => Err(bad(e.to_string())),
                    };
                }
            },
            None => bytes,
        };
        match crate::session::split(inner) {
            Some((body, id)) if id == self.session_id => Ok(body.len()),
            Some((_, id)) => Err(FrameOf::Another(id)),
            None => Err(bad(
                "it does not end with a session trailer (field 14; protocol 0.6)".into(),
            )),
        }
    }
}

/// What the frame subscriber's callback made of a frame when it came.
pub(super) struct Early {
    /// The checks it was made with.
    pub check: Arc<FrameCheck>,
    /// The payload (a view of Zenoh's buffer when it is in one piece).
    pub bytes: bytes::Bytes,
    /// [`FrameCheck::body`]'s verdict.
    pub body: Result<usize, FrameOf>,
    /// The decoder's result for a frame of this session, when the checks had a decoder.
    pub decoded: Option<Decoded>,
}

/// One frame sample as queued for the node.
pub(super) struct Arrival {
    pub sample: Sample,
    /// None while no checks are armed (before the handshake).
    pub early: Option<Early>,
}

/// The checks the callback uses (armed at the handshake) and the time it spent on them.
#[derive(Default)]
pub(super) struct Armed {
    check: Mutex<Option<Arc<FrameCheck>>>,
    nanos: AtomicU64,
}

impl Armed {
    /// From now on, check (and decode) arriving frames with `check`.
    pub fn arm(&self, check: Arc<FrameCheck>) -> Result<(), LinkError> {
        *self.check.lock().map_err(|_| poisoned())? = Some(check);
        Ok(())
    }

    /// The time the callback has spent checking and decoding, so far.
    pub fn spent(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::Relaxed))
    }

    /// The callback's verdict on one sample (none while nothing is armed).
    fn early(&self, sample: &Sample) -> Option<Early> {
        let check = self.check.lock().ok()?.clone()?;
        let t = Instant::now();
        let bytes = super::payload_bytes(sample.payload());
        let body = check.body(&bytes);
        let decoded = match (&body, &check.decoder) {
            (Ok(n), Some(decode)) => Some(decode(bytes.slice(..*n))),
            _ => None,
        };
        let took = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_add(took, Ordering::Relaxed);
        Some(Early {
            check,
            bytes,
            body,
            decoded,
        })
    }
}

fn poisoned() -> LinkError {
    LinkError::Config("the lock of the link's frame checks is poisoned".into())
}

/// The frame subscriber's handler: a callback that checks each sample with what `armed`
/// holds, then queues it in a bounded FIFO of `capacity` (a full queue blocks Zenoh's
/// receiving thread, as Zenoh's own FIFO handler does).
pub(super) fn handler(
    armed: Arc<Armed>,
    capacity: usize,
) -> (
    impl Fn(Sample) + Send + Sync + 'static,
    flume::Receiver<Arrival>,
) {
    let (tx, rx) = flume::bounded(capacity);
    let callback = move |sample: Sample| {
        let early = armed.early(&sample);
        // A send fails only once the link (the receiver) is gone: nothing left to tell.
        let _ = tx.send(Arrival { sample, early });
    };
    (callback, rx)
}
