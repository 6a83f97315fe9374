//! `plunge protocol proxy`: a fault-injection proxy between the two nodes of a run (issue 16
//! item 4). The DEM node connects to the proxy instead of the fluid node; the proxy is a
//! fluid participant towards it and a DEM participant towards the real fluid node (two
//! [`RawPeer`]s, one per side, so no message can pass around it), and forwards every
//! handshake, frame and control message, byte for byte, except the ones a [`Fault`] picks:
//! those it delays, drops, duplicates, reorders, corrupts or truncates. It can also freeze
//! both links (stall) or cut one node's connection (disconnect), through a TCP relay
//! ([`Relay`]) in front of each side. When a node's token goes, the proxy withdraws its own
//! towards the other node (after whatever it still had to deliver to it), so each node
//! sees what it would see without the proxy: its peer gone.
//!
//! With the run key the proxy takes part in Zenoh's authentication; a corrupted or cut
//! frame then keeps its original MAC trailer, so the receiver's MAC check is what refuses
//! it, unless `reseal` is set: then the proxy seals the altered frame again with the
//! session key (it has seen both nonces), like a participant with a bug would, and the
//! receiver's own checks (checksum, decoding) must find the fault.
pub mod fault;

use crate::relay::Relay;
use fault::{Fault, Kind, Part};
use plunge_proto::auth::{unsealed, RunKey};
use plunge_proto::keys::Topic;
use plunge_proto::msg::{Control, ControlKind, FieldFrame, Handshake, Role};
use plunge_proto::peer::{Event, PeerSpec, RawPeer};
use plunge_proto::transport::{role_name, Endpoints};
use prost::Message;
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How long after the overtaking message a reordered one follows.
pub const REORDER_GAP: Duration = Duration::from_millis(200);

/// How long after its last message to a node the proxy withdraws its token there.
const MIRROR_GRACE: Duration = Duration::from_millis(150);

/// What the proxy is told.
pub struct Options {
    /// The run id of both nodes.
    pub run_id: String,
    /// Where the proxy listens for the DEM node (give the DEM node `--connect` to it).
    pub dem_side: SocketAddr,
    /// Where the fluid node listens.
    pub fluid_side: SocketAddr,
    /// The faults, each fired once.
    pub faults: Vec<Fault>,
    /// The run key, if the run has one.
    pub key: Option<RunKey>,
    /// Seal altered frames again (see the module doc).
    pub reseal: bool,
    /// Zenoh lease of the proxy's sessions (ms).
    pub lease_ms: u64,
    /// How long to wait for both nodes.
    pub startup: Duration,
}

/// What happened.
#[derive(Debug, Default)]
pub struct Report {
    /// Messages forwarded to the DEM node, to the fluid node.
    pub forwarded: [u64; 2],
    /// One line per fault that fired: what it did to which message.
    pub fired: Vec<String>,
    /// The faults that never matched a message.
    pub unfired: Vec<String>,
}

/// A message on its way to one side.
struct Out {
    due: Instant,
    topic: Topic,
    bytes: Vec<u8>,
}

/// What the proxy knows of a message.
struct Seen {
    step: u64,
    /// A handshake, frame, STOP or ERROR (what a reorder swaps with), not a heartbeat.
    substantive: bool,
}

fn body(bytes: &[u8], keyed: bool) -> &[u8] {
    if keyed {
        unsealed(bytes).unwrap_or(bytes)
    } else {
        bytes
    }
}

fn look(topic: Topic, b: &[u8]) -> Seen {
    match topic {
        Topic::Frame => Seen {
            step: FieldFrame::decode(b).map_or(u64::MAX, |f| f.step),
            substantive: true,
        },
        Topic::Control => match Control::decode(b) {
            Ok(c) => Seen {
                step: c.step,
                substantive: c.kind != ControlKind::ControlWaiting as i32,
            },
            Err(_) => Seen {
                step: u64::MAX,
                substantive: false,
            },
        },
        _ => Seen {
            step: 0,
            substantive: true,
        },
    }
}

fn flip_low_bit(x: f64) -> f64 {
    f64::from_bits(x.to_bits() ^ 1)
}

/// The frame with one bit flipped in `part`; its MAC kept (so now wrong) or, with
/// `reseal`, made again.
fn corrupt(bytes: &[u8], part: Part, key: Option<&RunKey>) -> Result<Vec<u8>, String> {
    let keyed = key.is_some() || unsealed(bytes).is_some();
    let b = body(bytes, keyed);
    let mut f = FieldFrame::decode(b).map_err(|e| format!("not a frame: {e}"))?;
    match part {
        Part::Fields => {
            let field = f.fields.first_mut().ok_or("the frame has no field")?;
            let mut d = field.data.to_vec();
            let first = d.first_mut().ok_or("the first field is empty")?;
            *first ^= 1;
            field.data = d.into();
        }
        Part::Header => f.time = flip_low_bit(f.time),
        Part::Ledger => {
            let l = f.ledger.as_mut().ok_or("the frame has no ledger")?;
            l.particle_volume = flip_low_bit(l.particle_volume);
        }
    }
    Ok(seal_like(bytes, f.encode_to_vec(), key))
}

/// `new` with `old`'s MAC trailer (`key` None), sealed with `key`, or bare if `old` had none.
fn seal_like(old: &[u8], new: Vec<u8>, key: Option<&RunKey>) -> Vec<u8> {
    match (key, unsealed(old)) {
        (Some(k), _) => k.seal(new),
        (None, Some(b)) => {
            let mut out = new;
            out.extend_from_slice(&old[b.len()..]);
            out
        }
        (None, None) => new,
    }
}

/// Run the proxy until both nodes are gone; `say` gets one line per event worth telling.
pub fn run(opts: &Options, say: &mut dyn FnMut(&str)) -> Result<Report, String> {
    let lease = Duration::from_millis(opts.lease_ms);
    let (tx, rx) = channel();
    let inner = crate::relay::free_port()?;
    let relay_dem = Relay::start_on(opts.dem_side, ([127, 0, 0, 1], inner).into())
        .map_err(|e| format!("listen on {} for the DEM node: {e}", opts.dem_side))?;
    let relay_fluid = Relay::start(opts.fluid_side).map_err(|e| format!("relay: {e}"))?;
    let towards_dem = Endpoints {
        listen: vec![format!("tcp/127.0.0.1:{inner}")],
        connect: vec![],
    };
    let towards_fluid = Endpoints {
        listen: vec![],
        connect: vec![format!("tcp/127.0.0.1:{}", relay_fluid.port)],
    };
    let spec = |role, peer, endpoints| PeerSpec {
        run_id: &opts.run_id,
        role,
        peer,
        endpoints,
        lease_ms: opts.lease_ms,
        key: opts.key.as_ref(),
    };
    let to_dem = RawPeer::open_into(&spec(Role::Fluid, Role::Dem, &towards_dem), 0, tx.clone())
        .map_err(|e| e.to_string())?;
    let to_fluid = RawPeer::open_into(&spec(Role::Dem, Role::Fluid, &towards_fluid), 1, tx)
        .map_err(|e| e.to_string())?;
    let mut peers = [Some(to_dem), Some(to_fluid)];
    for (i, (who, at)) in [("DEM", opts.dem_side), ("fluid", opts.fluid_side)]
        .into_iter()
        .enumerate()
    {
        let ready = peers[i]
            .as_ref()
            .map(|p| p.wait_for_peer(opts.startup))
            .transpose()
            .map_err(|e| e.to_string())?;
        if ready != Some(true) {
            return Err(format!(
                "no {who} node at {at} within {:.0} s (run id {:?})",
                opts.startup.as_secs_f64(),
                opts.run_id
            ));
        }
    }
    say(&format!(
        "proxy: both nodes of run {:?} connected; {} fault(s) armed",
        opts.run_id,
        opts.faults.len()
    ));

    let mut report = Report::default();
    let mut fired = vec![false; opts.faults.len()];
    // Index 0: towards the DEM node; 1: towards the fluid node.
    let mut queues: [VecDeque<Out>; 2] = [VecDeque::new(), VecDeque::new()];
    let mut held: [Option<(Instant, Out)>; 2] = [None, None];
    let mut gone = [false; 2];
    let mut last_put = [Instant::now(); 2];
    let mut mirrored = [false; 2];
    let mut gone_at: Option<Instant> = None;
    let mut stalled = false;
    let mut last_step: Option<u64> = None;
    let (mut dem_nonce, mut fluid_nonce) = (None::<Vec<u8>>, None::<Vec<u8>>);
    let mut session: Option<RunKey> = None;

    loop {
        let now = Instant::now();
        // A held message nothing followed within a lease goes out late (a delay, then).
        for (d, h) in held.iter_mut().enumerate() {
            if h.as_ref().is_some_and(|(until, _)| *until <= now) {
                if let Some((_, out)) = h.take() {
                    say(&format!("proxy: nothing followed the held message within a lease; released it to the {} node", role_name(if d == 0 { Role::Dem } else { Role::Fluid })));
                    queues[d].push_back(Out { due: now, ..out });
                }
            }
        }
        for d in 0..2 {
            while queues[d].front().is_some_and(|o| o.due <= now) {
                let Some(o) = queues[d].pop_front() else {
                    break;
                };
                if let Some(p) = &peers[d] {
                    if !stalled && p.put(o.topic, o.bytes).is_ok() {
                        report.forwarded[d] += 1;
                        last_put[d] = Instant::now();
                    }
                }
            }
            // The other node went: tell this one, once what it was owed is out and has had
            // time to arrive (Zenoh sends a token's withdrawal ahead of queued data, so an
            // ERROR put just before it would come second).
            if gone[1 - d]
                && !mirrored[d]
                && queues[d].is_empty()
                && held[d].is_none()
                && last_put[d].elapsed() > MIRROR_GRACE
            {
                mirrored[d] = true;
                // Our session towards it closes: it sees its peer gone and ends on its own.
                gone[d] = true;
                if let Some(mut p) = peers[d].take() {
                    let _ = p.withdraw_token();
                    let _ = p.close();
                }
            }
        }
        if gone[0] && gone[1] {
            break;
        }
        if gone_at.is_some_and(|t| t.elapsed() > 3 * lease + Duration::from_secs(5)) {
            say("proxy: one node is still there long after the other went; stopping");
            break;
        }
        let next_due = queues
            .iter()
            .filter_map(|q| q.front().map(|o| o.due))
            .chain(held.iter().flatten().map(|(t, _)| *t))
            .min();
        let wait = next_due
            .map_or(Duration::from_millis(20), |t| {
                t.saturating_duration_since(Instant::now())
            })
            .min(Duration::from_millis(20));
        let (side, ev) = match rx.recv_timeout(wait) {
            Ok(x) => x,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let side = usize::from(side);
        let sender = if side == 0 { Role::Dem } else { Role::Fluid };
        let dest = 1 - side;
        let (topic, bytes) = match ev {
            Event::PeerAlive => continue,
            Event::PeerGone => {
                if !gone[side] {
                    gone[side] = true;
                    gone_at.get_or_insert_with(Instant::now);
                    say(&format!("proxy: the {} node is gone", role_name(sender)));
                }
                continue;
            }
            Event::Handshake(b) => (Topic::Handshake, b),
            Event::Frame(b) => (Topic::Frame, b),
            Event::Control(b) => (Topic::Control, b),
        };
        if stalled {
            continue;
        }
        let keyed = opts.key.is_some();
        let seen = look(topic, body(&bytes, keyed));
        if topic == Topic::Handshake {
            if let Ok(h) = Handshake::decode(body(&bytes, keyed)) {
                if sender == Role::Dem {
                    last_step = h.steps.checked_sub(1);
                    dem_nonce = Some(h.nonce.to_vec());
                } else {
                    fluid_nonce = Some(h.nonce.to_vec());
                }
                if let (Some(k), Some(d), Some(f)) = (&opts.key, &dem_nonce, &fluid_nonce) {
                    session = Some(k.session(d, f));
                }
            }
        }
        let reseal_key = if opts.reseal { session.as_ref() } else { None };
        let pick = opts
            .faults
            .iter()
            .enumerate()
            .find(|(i, f)| !fired[*i] && f.matches(sender, topic, seen.step, last_step));
        let now = Instant::now();
        let push = |queues: &mut [VecDeque<Out>; 2], bytes: Vec<u8>, due: Instant| {
            // Order is kept: a message never overtakes a delayed one before it.
            let due = queues[dest].back().map_or(due, |b| b.due.max(due));
            queues[dest].push_back(Out { due, topic, bytes });
        };
        let Some((i, f)) = pick else {
            push(&mut queues, bytes, now);
            if seen.substantive {
                if let Some((_, out)) = held[dest].take() {
                    say(&format!(
                        "proxy: reordered: the held message goes to the {} node after this one",
                        role_name(if dest == 0 { Role::Dem } else { Role::Fluid })
                    ));
                    // A gap, so the receiver has taken the overtaking message before the
                    // held one arrives (else it may read both in its own order).
                    queues[dest].push_back(Out {
                        due: now + REORDER_GAP,
                        ..out
                    });
                }
            }
            continue;
        };
        fired[i] = true;
        let what = format!(
            "{} {} of step {}",
            role_name(sender),
            match topic {
                Topic::Frame => "frame",
                Topic::Handshake => "handshake",
                _ => "control message",
            },
            seen.step
        );
        let did = match f.kind {
            Kind::Delay(ms) => {
                push(&mut queues, bytes, now + Duration::from_millis(ms));
                format!("delayed the {what} by {ms} ms")
            }
            Kind::Drop => format!("dropped the {what}"),
            Kind::Duplicate => {
                push(&mut queues, bytes.clone(), now);
                push(&mut queues, bytes, now);
                format!("sent the {what} twice")
            }
            Kind::Reorder => {
                held[dest] = Some((
                    now + lease,
                    Out {
                        due: now,
                        topic,
                        bytes,
                    },
                ));
                format!("held the {what} until the next message the same way")
            }
            Kind::Corrupt(part) => match corrupt(&bytes, part, reseal_key) {
                Ok(b) => {
                    push(&mut queues, b, now);
                    format!(
                        "flipped the lowest bit of the {what}'s {}{}",
                        match part {
                            Part::Fields => "first value",
                            Part::Header => "time",
                            Part::Ledger => "ledger particle volume",
                        },
                        if reseal_key.is_some() {
                            " (sealed again)"
                        } else {
                            ""
                        }
                    )
                }
                Err(e) => {
                    push(&mut queues, bytes, now);
                    format!("could not corrupt the {what} ({e}); forwarded it as it was")
                }
            },
            Kind::Truncate => {
                let b = match reseal_key {
                    Some(k) => {
                        let inner = body(&bytes, true);
                        k.seal(inner[..inner.len() / 2].to_vec())
                    }
                    None => bytes[..bytes.len() / 2].to_vec(),
                };
                let n = b.len();
                push(&mut queues, b, now);
                format!("cut the {what} to {n} of {} bytes", bytes.len())
            }
            Kind::Stall => {
                relay_dem.stall();
                relay_fluid.stall();
                stalled = true;
                format!("froze both links at the {what}")
            }
            Kind::Disconnect(role) => {
                if role == Role::Dem {
                    relay_dem.cut();
                } else {
                    relay_fluid.cut();
                }
                format!(
                    "cut the {} node's connection at the {what}",
                    role_name(role)
                )
            }
        };
        let line = format!("fault {}: {did}", f.spec);
        say(&format!("proxy: {line}"));
        report.fired.push(line);
    }
    for (i, f) in opts.faults.iter().enumerate() {
        if !fired[i] {
            report.unfired.push(f.spec.clone());
        }
    }
    for p in peers.into_iter().flatten() {
        let _ = p.close();
    }
    Ok(report)
}
