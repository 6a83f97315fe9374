//! The conformance suite's side of a run: a raw peer of the role opposite the participant
//! under test, which sends good or deliberately broken messages and watches what comes
//! back ([`Ctx`]), and the participant process itself when the suite starts it.
use crate::relay::Relay;
use plunge_proto::auth::RunKey;
use plunge_proto::keys::Topic;
use plunge_proto::msg::{
    Control, ControlKind, FieldFrame, FluidProperties, GridDescription, Handshake, Role,
};
use plunge_proto::peer::{Event, RawPeer};
use plunge_proto::{FluidFields, GridDims, LedgerValues, ParticleFields, PROTOCOL_VERSION};
use prost::Message;
use std::collections::VecDeque;
use std::process::Child;
use std::time::{Duration, Instant};

/// How a message the suite sends is sealed (docs/protocol.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seal {
    /// As a conforming peer would: handshakes with the run key, the rest with the session
    /// key (nothing without a run key).
    Right,
    /// With the run key (wrong for frames, which need the session key).
    RunKey,
    /// With a key the participant does not hold.
    Foreign,
    /// No MAC trailer at all.
    Bare,
}

/// What the participant did after the suite's last action.
#[derive(Debug, Default)]
pub struct Observed {
    /// The reason of the ERROR it sent, if it sent one.
    pub error: Option<String>,
    /// The reason of the STOP it sent, if it sent one.
    pub stop: Option<String>,
    /// Frames it sent.
    pub frames: usize,
    /// Its token went away.
    pub gone: bool,
    /// Its exit status, when the suite started it: `Some(None)` when it was still running
    /// at the limit (then killed).
    pub exit: Option<Option<i32>>,
    /// How long it took to end (or the limit).
    pub took: Duration,
}

/// What the suite knows of the run.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The grid (the fluid side's handshake, or the scene's when the suite is the fluid).
    pub grid: GridDescription,
    /// Its sizes.
    pub dims: GridDims,
    /// The fluid properties the suite announces as the fluid side.
    pub fluid: FluidProperties,
    /// Coupling interval (s).
    pub dt: f64,
    /// Coupling steps.
    pub steps: u64,
    /// "serial" or "parallel".
    pub scheme: String,
}

/// One case's run: the suite's peer, the participant, the plan.
pub struct Ctx {
    /// The suite's raw participant.
    pub peer: Option<RawPeer>,
    /// The participant under test, when the suite started it.
    pub child: Option<Child>,
    /// The relay between the two (stalled for the frozen-peer case).
    pub relay: Relay,
    /// This case's run id.
    pub run_id: String,
    /// The suite's role.
    pub me: Role,
    /// The run key, if the run has one.
    pub key: Option<RunKey>,
    /// The session key, once both handshakes are out.
    pub session: Option<RunKey>,
    /// The session id (protocol 0.6), once both handshakes are out; 0 before.
    pub session_id: u64,
    /// The nonce of the suite's handshake.
    pub nonce: [u8; 16],
    /// The run as far as known.
    pub plan: Plan,
    /// How long the participant may take to react.
    pub limit: Duration,
    /// The Zenoh lease of the run (ms).
    pub lease_ms: u64,
    pending: VecDeque<Event>,
}

fn name(role: Role) -> &'static str {
    plunge_proto::transport::role_name(role)
}

impl Ctx {
    /// A context around an open peer; the key, time limit and lease come from `opts`.
    pub fn new(
        peer: RawPeer,
        relay: Relay,
        run_id: String,
        me: Role,
        plan: Plan,
        opts: &super::Options,
    ) -> Result<Ctx, String> {
        Ok(Ctx {
            peer: Some(peer),
            child: None,
            relay,
            run_id,
            me,
            key: opts.key.clone(),
            session: None,
            session_id: plunge_proto::session::NONE,
            nonce: plunge_proto::auth::random_bytes()?,
            plan,
            limit: opts.limit,
            lease_ms: opts.lease_ms,
            pending: VecDeque::new(),
        })
    }

    /// The participant's role.
    pub fn them(&self) -> Role {
        if self.me == Role::Dem {
            Role::Fluid
        } else {
            Role::Dem
        }
    }

    fn peer(&self) -> Result<&RawPeer, String> {
        self.peer
            .as_ref()
            .ok_or_else(|| "the suite's session is closed".to_string())
    }

    /// The next event within `wait` (pushed-back ones first).
    fn next(&mut self, wait: Duration) -> Option<Event> {
        if let Some(e) = self.pending.pop_front() {
            return Some(e);
        }
        self.peer.as_ref()?.next(wait)
    }

    fn seal(&self, bytes: Vec<u8>, seal: Seal, session: bool) -> Result<Vec<u8>, String> {
        Ok(match (seal, &self.key) {
            (Seal::Bare, _) | (Seal::Right, None) => bytes,
            (Seal::Right, Some(_)) if session => self
                .session
                .as_ref()
                .ok_or("no session key yet")?
                .seal(bytes),
            (Seal::Right, Some(k)) | (Seal::RunKey, Some(k)) => k.seal(bytes),
            (Seal::RunKey, None) => bytes,
            (Seal::Foreign, _) => RunKey::generate()?.seal(bytes),
        })
    }

    /// The body of a message from the participant: its MAC checked when the run has a key.
    fn open<'a>(&self, bytes: &'a [u8], session: bool) -> Result<&'a [u8], String> {
        let Some(k) = &self.key else {
            return Ok(bytes);
        };
        let by_session = self.session.as_ref().and_then(|s| s.open(bytes).ok());
        match by_session {
            Some(b) if session => Ok(b),
            _ => k.open(bytes).map_err(|e| e.to_string()),
        }
    }

    /// Wait for the participant's handshake and decode it (MAC checked with the run key).
    pub fn their_handshake(&mut self) -> Result<Handshake, String> {
        let deadline = Instant::now() + self.limit;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next(left) {
                Some(Event::Handshake(b)) => {
                    let body = self.open(&b, false).map_err(|e| {
                        format!("its handshake's MAC does not check with the run key: {e}")
                    })?;
                    return Handshake::decode(body)
                        .map_err(|e| format!("its handshake is not a valid message: {e}"));
                }
                Some(Event::PeerAlive) => {}
                Some(other) => {
                    return Err(format!(
                        "{} before its handshake",
                        describe(&other, self.them())
                    ))
                }
                None => {
                    return Err(format!(
                        "no handshake within {:.1} s",
                        self.limit.as_secs_f64()
                    ))
                }
            }
        }
    }

    /// The handshake a conforming peer of the suite's role sends.
    pub fn my_handshake(&self) -> Handshake {
        let mut h = Handshake {
            protocol_major: PROTOCOL_VERSION.0,
            protocol_minor: PROTOCOL_VERSION.1,
            run_id: self.run_id.clone(),
            role: self.me as i32,
            software: format!("plunge protocol conform {}", env!("CARGO_PKG_VERSION")),
            nonce: self.nonce.to_vec().into(),
            ..Default::default()
        };
        if self.me == Role::Fluid {
            h.grid = Some(self.plan.grid.clone());
            h.fluid = Some(self.plan.fluid.clone());
        } else {
            h.dt = self.plan.dt;
            h.steps = self.plan.steps;
            h.scheme = self.plan.scheme.clone();
            h.substeps = 1;
        }
        h
    }

    /// Send a handshake (encoded as it is, then sealed) and, with a run key, make the
    /// session key from both nonces.
    pub fn send_handshake(
        &mut self,
        h: &Handshake,
        theirs: &Handshake,
        seal: Seal,
    ) -> Result<(), String> {
        let bytes = self.seal(h.encode_to_vec(), seal, false)?;
        self.peer()?
            .put(Topic::Handshake, bytes)
            .map_err(|e| e.to_string())?;
        let (dem, fluid) = if self.me == Role::Dem {
            (&self.nonce[..], &theirs.nonce[..])
        } else {
            (&theirs.nonce[..], &self.nonce[..])
        };
        self.session_id = plunge_proto::session::session_id(dem, fluid);
        if let Some(k) = &self.key {
            self.session = Some(k.session(dem, fluid));
        }
        Ok(())
    }

    /// A good frame of the suite's role for step `k` (still water, no particles), as the
    /// message with its version and checksum set.
    pub fn frame(&self, k: u64) -> FieldFrame {
        let d = self.plan.dims;
        let bytes = if self.me == Role::Dem {
            ParticleFields {
                step: k,
                time: k as f64 * self.plan.dt,
                dt: self.plan.dt,
                void_fraction: vec![1.0; d.cells()],
                void_fraction_rate: vec![0.0; d.cells()],
                momentum_source: [0, 1, 2].map(|a| vec![0.0; d.faces(a)]),
                drag_coefficient: None,
                ledger: LedgerValues::default(),
            }
            .encode(&self.run_id, self.plan.grid.grid_id)
        } else {
            let ahead = u64::from(self.plan.scheme != "parallel");
            FluidFields {
                step: k,
                time: (k + ahead) as f64 * self.plan.dt,
                dt: self.plan.dt,
                velocity: [0, 1, 2].map(|a| vec![0.0; d.faces(a)]),
                pressure_gradient: None,
            }
            .encode(&self.run_id, self.plan.grid.grid_id)
        };
        FieldFrame::decode(&*bytes).unwrap_or_default()
    }

    /// Send a frame message as it is (its checksum is the caller's), ending with this
    /// session's trailer unless `f.session` names another.
    pub fn send_frame(&mut self, f: &FieldFrame, seal: Seal) -> Result<(), String> {
        let mut bytes = f.encode_to_vec();
        if f.session == plunge_proto::session::NONE {
            plunge_proto::session::append(&mut bytes, self.session_id);
        }
        let bytes = self.seal(bytes, seal, true)?;
        self.peer()?
            .put(Topic::Frame, bytes)
            .map_err(|e| e.to_string())
    }

    /// Send a frame message without the session trailer protocol 0.6 needs.
    pub fn send_frame_untrailed(&mut self, f: &FieldFrame, seal: Seal) -> Result<(), String> {
        let bytes = self.seal(f.encode_to_vec(), seal, true)?;
        self.peer()?
            .put(Topic::Frame, bytes)
            .map_err(|e| e.to_string())
    }

    /// Send a control message.
    pub fn send_control(
        &mut self,
        kind: ControlKind,
        step: u64,
        reason: &str,
        seal: Seal,
    ) -> Result<(), String> {
        let c = Control {
            kind: kind as i32,
            run_id: self.run_id.clone(),
            step,
            reason: reason.to_string(),
            ..Default::default()
        };
        let mut bytes = c.encode_to_vec();
        plunge_proto::session::append(&mut bytes, self.session_id);
        let bytes = self.seal(bytes, seal, true)?;
        self.peer()?
            .put(Topic::Control, bytes)
            .map_err(|e| e.to_string())
    }

    /// The participant's frame for step `k`, checked as a conforming receiver checks it
    /// (MAC, decode, grid, lengths, ranges, step, dt, time; DEM frames: ledger balance).
    pub fn recv_frame(&mut self, k: u64) -> Result<(), String> {
        let deadline = Instant::now() + self.limit;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next(left) {
                Some(Event::Frame(b)) => return self.check_frame(&b, k),
                Some(Event::PeerAlive) => {}
                Some(e) => return Err(format!("{} where frame {k} was due", self.describe(&e))),
                None => {
                    return Err(format!(
                        "no frame {k} within {:.1} s",
                        self.limit.as_secs_f64()
                    ))
                }
            }
        }
    }

    fn check_frame(&self, bytes: &[u8], k: u64) -> Result<(), String> {
        let body = self
            .open(bytes, true)
            .map_err(|e| format!("frame {k}: its MAC does not check with the session key: {e}"))?;
        let body = match plunge_proto::session::split(body) {
            Some((b, id)) if id == self.session_id => b,
            Some((_, id)) => {
                return Err(format!(
                    "frame {k}: session {id:016x}, the handshakes make {:016x}",
                    self.session_id
                ))
            }
            None => return Err(format!("frame {k}: no session trailer (field 14)")),
        };
        let (run, id, dims) = (&self.run_id, self.plan.grid.grid_id, self.plan.dims);
        let (step, time, dt) = if self.them() == Role::Dem {
            let p = ParticleFields::decode(body.to_vec(), run, id, dims)
                .map_err(|e| format!("frame {k}: {e}"))?;
            let drag = p.ledger.drag_on_particles;
            let size = p.ledger.momentum_scale();
            for (a, (d, s)) in drag.iter().zip(p.ledger.source_to_fluid).enumerate() {
                let off = (d + s).abs();
                if off > 1e-12 * size.max(1e-30) {
                    return Err(format!("frame {k}: ledger off by {off:e} N on axis {a}"));
                }
            }
            (p.step, p.time, p.dt)
        } else {
            let f = FluidFields::decode(body.to_vec(), run, id, dims)
                .map_err(|e| format!("frame {k}: {e}"))?;
            (f.step, f.time, f.dt)
        };
        if step != k {
            return Err(format!("frame for step {step} where step {k} was due"));
        }
        if dt != self.plan.dt {
            return Err(format!(
                "frame {k}: dt {dt} s, the handshake's interval {} s",
                self.plan.dt
            ));
        }
        let expected = if self.them() == Role::Dem || self.plan.scheme == "parallel" {
            k as f64 * self.plan.dt
        } else {
            (k + 1) as f64 * self.plan.dt
        };
        if (time - expected).abs() > 1e-9 * self.plan.dt.max(expected.abs()) {
            return Err(format!(
                "frame {k}: time {time} s, its state is at {expected} s"
            ));
        }
        Ok(())
    }

    fn describe(&self, e: &Event) -> String {
        match e {
            Event::Control(b) => match self
                .open(b, true)
                .ok()
                .and_then(|b| Control::decode(b).ok())
            {
                Some(c) => format!(
                    "{} \"{}\"",
                    ControlKind::try_from(c.kind).map_or("a control message", |k| k.as_str_name()),
                    c.reason
                ),
                None => "a control message that does not check".into(),
            },
            other => describe(other, self.them()),
        }
    }

    /// Whether the suite sends first in a step: as the DEM side in the serial scheme. In
    /// the parallel one both sides send first, and the suite receives before it sends, so
    /// a participant that waits for the peer's frame is caught.
    pub fn sends_first(&self) -> bool {
        self.me == Role::Dem && self.plan.scheme != "parallel"
    }

    /// Wait `d`; the first message that arrives meanwhile (described), if any.
    pub fn quiet_for(&mut self, d: Duration) -> Option<String> {
        let end = Instant::now() + d;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            match self.next(left) {
                Some(Event::PeerAlive) => {}
                Some(e) => {
                    let what = self.describe(&e);
                    self.unread(e);
                    return Some(what);
                }
                None => return None,
            }
        }
    }

    /// One good coupling step `k`.
    pub fn step(&mut self, k: u64) -> Result<(), String> {
        if self.sends_first() {
            let f = self.frame(k);
            self.send_frame(&f, Seal::Right)?;
            self.recv_frame(k)
        } else {
            self.recv_frame(k)?;
            let f = self.frame(k);
            self.send_frame(&f, Seal::Right)
        }
    }

    /// Steps `0..n`.
    pub fn steps(&mut self, n: u64) -> Result<(), String> {
        (0..n).try_for_each(|k| self.step(k))
    }

    /// Up to the suite's frame of step `k`: steps `0..k`, then (when the participant sends
    /// first) its frame `k`. The caller sends what stands in for the suite's frame `k`.
    pub fn up_to_my_frame(&mut self, k: u64) -> Result<(), String> {
        self.steps(k)?;
        if !self.sends_first() {
            self.recv_frame(k)?;
        }
        Ok(())
    }

    /// Watch what the participant does until it is gone and (when started here) has exited,
    /// or the limit passes (then it is killed).
    pub fn observe(&mut self) -> Observed {
        let start = Instant::now();
        let deadline = start + self.limit;
        let mut o = Observed::default();
        let mut exited_at: Option<Instant> = None;
        while Instant::now() < deadline {
            if exited_at.is_none() {
                if let Some(c) = &mut self.child {
                    if let Ok(Some(_)) = c.try_wait() {
                        exited_at = Some(Instant::now());
                    }
                }
            }
            let done = match (&self.child, exited_at) {
                // Without the process, its token says when it is gone.
                (None, _) => o.gone || self.peer.is_none(),
                // Messages sent just before the exit may still be on the way.
                (Some(_), Some(t)) => o.gone || t.elapsed() > Duration::from_millis(300),
                (Some(_), None) => false,
            };
            if done {
                break;
            }
            match self.next(Duration::from_millis(20)) {
                Some(Event::Frame(_)) => o.frames += 1,
                Some(Event::Control(b)) => {
                    let c = self
                        .open(&b, true)
                        .ok()
                        .and_then(|b| Control::decode(b).ok());
                    if let Some(c) = c {
                        if c.kind == ControlKind::ControlError as i32 {
                            o.error.get_or_insert(c.reason);
                        } else if c.kind == ControlKind::ControlStop as i32 {
                            o.stop.get_or_insert(c.reason);
                        }
                    }
                }
                Some(Event::PeerGone) => o.gone = true,
                Some(_) | None => {}
            }
        }
        o.took = exited_at.map_or_else(|| start.elapsed(), |t| t - start);
        if let Some(c) = &mut self.child {
            o.exit = Some(match c.try_wait() {
                Ok(Some(s)) => s.code(),
                _ => {
                    let _ = c.kill();
                    let _ = c.wait();
                    None
                }
            });
        }
        o
    }

    /// Close the suite's session (its token goes with it).
    pub fn close(&mut self) {
        if let Some(p) = self.peer.take() {
            let _ = p.close();
        }
    }

    /// Withdraw the suite's liveliness token, keeping the session.
    pub fn withdraw_token(&mut self) -> Result<(), String> {
        match &mut self.peer {
            Some(p) => p.withdraw_token().map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    /// Push an event back (seen but not consumed).
    pub fn unread(&mut self, e: Event) {
        self.pending.push_front(e);
    }
}

fn describe(e: &Event, who: Role) -> String {
    let who = name(who);
    match e {
        Event::Handshake(_) => format!("a second {who} handshake"),
        Event::Frame(_) => format!("a {who} frame"),
        Event::Control(_) => format!("a {who} control message"),
        Event::PeerAlive => format!("the {who} token"),
        Event::PeerGone => format!("the {who} token withdrawn"),
    }
}
