//! `plunge protocol`: read, check and replay protocol recordings (MCAP files written by a
//! node run with `--record`, or by `plunge run --record`; layout in docs/protocol-kit.md).
//!
//! - [`show`]: the channels, message counts and sizes, the run id and the time span.
//! - [`check`]: every message through the decoders and the rules of docs/protocol.md that a
//!   recording can show (handshakes, frame checks, step sequence, ledger balance, STOP), as
//!   a regression test of the wire format.
//! - [`replay`]: one side of a recording played against a live node of the other side; the
//!   live node's frames are compared byte for byte with the recorded ones.
use plunge_proto::auth::RunKey;
use plunge_proto::msg::{Control, ControlKind, Handshake, Role};
use plunge_proto::record::{self, Recorded};
use plunge_proto::transport::{role_name, Endpoints, Link, LinkConfig};
use plunge_proto::{FluidFields, GridDims, ParticleFields};
use prost::Message;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// A recording read whole, with its run id.
fn load(path: &Path) -> Result<(Vec<Recorded>, bool, String), String> {
    let (msgs, complete) = record::read(path).map_err(|e| e.to_string())?;
    let run_id = record::run_id(&msgs)
        .ok_or_else(|| format!("{}: the recording holds no messages", path.display()))?
        .to_string();
    Ok((msgs, complete, run_id))
}

/// One line per channel (messages, bytes), then the run id, the span and whether the file
/// ended properly.
pub fn show(path: &Path) -> Result<Vec<String>, String> {
    let (msgs, complete, run_id) = load(path)?;
    let mut channels: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for m in &msgs {
        let c = channels.entry(&m.key).or_default();
        c.0 += 1;
        c.1 += m.data.len();
    }
    let mut lines = vec![format!(
        "{:<48} {:>9} {:>14}",
        "channel", "messages", "bytes"
    )];
    for (k, (n, b)) in &channels {
        lines.push(format!("{k:<48} {n:>9} {b:>14}"));
    }
    let span = match (msgs.first(), msgs.last()) {
        (Some(a), Some(b)) => b.log_time.saturating_sub(a.log_time) as f64 * 1e-9,
        _ => 0.0,
    };
    lines.push(format!(
        "run {run_id}: {} messages over {span:.3} s; file {}",
        msgs.len(),
        if complete {
            "complete"
        } else {
            "cut short (its writer was stopped)"
        }
    ));
    for m in msgs.iter().filter(|m| m.topic == "control") {
        if let Ok(c) = Control::decode(&*m.data) {
            let kind = ControlKind::try_from(c.kind).map_or("?", |k| k.as_str_name());
            lines.push(format!(
                "  {} sent {kind} at step {}: {}",
                m.sender, c.step, c.reason
            ));
        }
    }
    Ok(lines)
}

/// What [`check`] found: one line per rule checked, and the problems (empty: all passed).
#[derive(Debug, Default)]
pub struct CheckReport {
    /// One line per rule: what was checked and on how many messages.
    pub lines: Vec<String>,
    /// Every violation, with the message it was found in.
    pub problems: Vec<String>,
}

/// The handshake `role` sent, decoded.
fn handshake_of(msgs: &[Recorded], role: &str) -> Result<Handshake, String> {
    let hs: Vec<&Recorded> = msgs
        .iter()
        .filter(|m| m.topic == "handshake" && m.sender == role)
        .collect();
    // A node repeats its handshake, byte for byte, every half lease until it has the
    // peer's (docs/protocol.md, Start-up): repeats are one handshake, different ones two.
    match hs.as_slice() {
        [] => Err(format!("the recording has no {role} handshake")),
        [one, rest @ ..] if rest.iter().all(|m| m.data == one.data) => {
            Handshake::decode(&*one.data)
                .map_err(|e| format!("the {role} handshake is not a valid message: {e}"))
        }
        many => Err(format!(
            "the recording has {} different {role} handshakes; a run has one (repeated as it waits)",
            many.len()
        )),
    }
}

/// Replay both sides offline: handshakes (one each, the run id of their keys, known
/// capabilities, the grid from the fluid side checked whole with its id and, if the DEM
/// side sends one too, the same), every frame
/// through the codec's checks (version, run id, checksum, grid id, field lengths), steps
/// 0, 1, 2, … on each side with the handshake's dt, the ledger balanced on every DEM frame
/// (drag on the particles + source to the fluid = 0 within 1e-12 of Σ|fᵢ|, or of the drag
/// when the frame does not carry Σ|fᵢ|), and a STOP
/// at the end of a complete run.
///
/// With the run's key, also every MAC: the handshakes' with the run key, the frames' and
/// control messages' with the session key the two handshakes' nonces give (docs/protocol.md
/// §7).
pub fn check(path: &Path, key: Option<&RunKey>) -> Result<CheckReport, String> {
    let (msgs, complete, run_id) = load(path)?;
    let mut r = CheckReport::default();
    if let Some(k) = key {
        check_macs(&msgs, k, &mut r);
    }
    let (dem, fluid) = match (handshake_of(&msgs, "dem"), handshake_of(&msgs, "fluid")) {
        (Ok(d), Ok(f)) => (d, f),
        (d, f) => {
            for e in [d.err(), f.err()].into_iter().flatten() {
                r.problems.push(e);
            }
            return Ok(r);
        }
    };
    for (role, h) in [("dem", &dem), ("fluid", &fluid)] {
        if h.run_id != run_id {
            r.problems.push(format!(
                "the {role} handshake names run {:?}, its key {run_id:?}",
                h.run_id
            ));
        }
    }
    for (role, h) in [("dem", &dem), ("fluid", &fluid)] {
        for c in &h.capabilities {
            if !plunge_proto::CAPABILITIES.contains(&c.as_str()) {
                r.problems.push(format!(
                    "the {role} handshake offers unknown capability {c:?}"
                ));
            }
        }
    }
    let grid = fluid.grid.clone().unwrap_or_default();
    if dem.grid.as_ref().is_some_and(|g| g != &grid) {
        r.problems
            .push("the DEM handshake carries a grid other than the fluid's".into());
    }
    let dims = match GridDims::checked(&grid) {
        Ok(d) => d,
        Err(e) => {
            r.problems.push(format!("fluid handshake: {e}"));
            return Ok(r);
        }
    };
    r.lines.push(format!(
        "handshakes: one per side, run {run_id}, grid {:?} (id {:#018x}), dt {} s, {} steps, {} scheme",
        grid.cells, grid.grid_id, dem.dt, dem.steps, dem.scheme
    ));
    let mut next_step = [0u64; 2];
    let mut worst_ledger = 0.0f64;
    for m in msgs.iter().filter(|m| m.topic == "frame") {
        let data = m.data.clone();
        let (side, step, time, dt) = if m.sender == "dem" {
            match ParticleFields::decode(data, &run_id, grid.grid_id, dims) {
                Ok(p) => {
                    let drag = p.ledger.drag_on_particles;
                    let size = p.ledger.momentum_scale();
                    for (a, (d, s)) in drag.iter().zip(p.ledger.source_to_fluid).enumerate() {
                        let off = (d + s).abs();
                        if off > 1e-12 * size.max(1e-30) {
                            r.problems.push(format!(
                                "dem frame {}: ledger off by {off:e} N on axis {a}",
                                p.step
                            ));
                        }
                        worst_ledger = worst_ledger.max(off / size.max(1e-30));
                    }
                    (0, p.step, p.time, p.dt)
                }
                Err(e) => {
                    r.problems.push(format!("a dem frame: {e}"));
                    continue;
                }
            }
        } else {
            match FluidFields::decode(data, &run_id, grid.grid_id, dims) {
                Ok(f) => (1, f.step, f.time, f.dt),
                Err(e) => {
                    r.problems.push(format!("a {} frame: {e}", m.sender));
                    continue;
                }
            }
        };
        let name = ["dem", "fluid"][side];
        if step != next_step[side] {
            r.problems.push(format!(
                "{name} frame for step {step} where step {} was due",
                next_step[side]
            ));
        }
        if dt != dem.dt {
            r.problems.push(format!(
                "{name} frame {step}: dt {dt}, handshake {}",
                dem.dt
            ));
        }
        if !time.is_finite() {
            r.problems.push(format!("{name} frame {step}: time {time}"));
        }
        next_step[side] = step + 1;
    }
    r.lines.push(format!(
        "frames: {} from the DEM side, {} from the fluid side, each decoded and checked \
         (version, run id, checksum, grid id, field lengths), steps in sequence",
        next_step[0], next_step[1]
    ));
    r.lines.push(format!(
        "ledger: balanced on every DEM frame (worst |drag + source| / |drag| = {worst_ledger:.1e})"
    ));
    let stops: Vec<Control> = msgs
        .iter()
        .filter(|m| m.topic == "control")
        .filter_map(|m| Control::decode(&*m.data).ok())
        .collect();
    let errors = stops
        .iter()
        .filter(|c| c.kind == ControlKind::ControlError as i32)
        .count();
    if complete {
        for (side, n) in next_step.iter().enumerate() {
            if *n != dem.steps {
                r.problems.push(format!(
                    "{} frames: {n}, the handshake announced {}",
                    ["dem", "fluid"][side],
                    dem.steps
                ));
            }
        }
        if !stops
            .iter()
            .any(|c| c.kind == ControlKind::ControlStop as i32)
        {
            r.problems
                .push("a complete recording without a STOP message".into());
        }
    }
    r.lines.push(format!(
        "control: {} STOP/ERROR messages ({errors} ERROR); file {}",
        stops.len(),
        if complete { "complete" } else { "cut short" }
    ));
    Ok(r)
}

/// The MACs of every message of a recording (see [`check`]).
fn check_macs(msgs: &[Recorded], key: &RunKey, r: &mut CheckReport) {
    let nonce = |role: &str| handshake_of(msgs, role).map(|h| h.nonce.to_vec());
    let (Ok(dem), Ok(fluid)) = (nonce("dem"), nonce("fluid")) else {
        return;
    };
    let session = key.session(&dem, &fluid);
    let mut checked = 0;
    for m in msgs {
        let ok = match m.topic.as_str() {
            "handshake" => key.open(&m.data).is_ok(),
            "control" => session.open(&m.data).is_ok() || key.open(&m.data).is_ok(),
            _ => session.open(&m.data).is_ok(),
        };
        checked += 1;
        if !ok {
            r.problems.push(format!(
                "a {} {} (message {checked}): its MAC does not check with this key",
                m.sender, m.topic
            ));
        }
    }
    r.lines.push(format!(
        "MACs: {checked} messages checked with the run key and the session key of the two nonces"
    ));
}

/// How to replay.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The side the recording plays (the live node takes the other).
    pub role: Role,
    /// Where to listen or connect.
    pub endpoints: Endpoints,
    /// Seconds to wait for the live node.
    pub peer_timeout: Duration,
    /// The live run's key (the player seals its messages with it), if it has one.
    pub key: Option<RunKey>,
}

/// A recorded frame without its session trailer and MAC trailer (those of the recorded
/// session; the player's link adds the live session's).
fn frame_body(data: &[u8]) -> &[u8] {
    let data = match plunge_proto::msg::FieldFrame::decode(data) {
        Ok(f) if f.mac.len() == 32 => &data[..data.len() - plunge_proto::auth::TRAILER_LEN],
        _ => data,
    };
    plunge_proto::session::split(data).map_or(data, |(body, _)| body)
}

/// A handshake without what changes from session to session (nonce, MAC).
fn without_session(mut h: Handshake) -> Handshake {
    h.nonce = Default::default();
    h.mac = Default::default();
    h
}

/// What a replay found.
#[derive(Debug, Default)]
pub struct ReplayReport {
    /// Frames the recording sent to the live node.
    pub sent: u64,
    /// Frames received from the live node and compared with the recorded ones.
    pub compared: u64,
    /// Steps whose live frame differed from the recorded one.
    pub differing: Vec<u64>,
}

/// Play the `opts.role` side of the recording at `path` against a live node of the other
/// side (started with the recording's run id): our handshake and frames are the recorded
/// bytes, sent in the order the recording has them, and every frame the live node sends is
/// compared with the recorded one. The live node needs nothing but the recorded frames to
/// end in the same bits as the recorded run (its outputs are its own to compare).
pub fn replay(path: &Path, opts: &Replay) -> Result<ReplayReport, String> {
    let (msgs, _, run_id) = load(path)?;
    let me = role_name(opts.role);
    let peer_role = match opts.role {
        Role::Dem => Role::Fluid,
        _ => Role::Dem,
    };
    let peer = role_name(peer_role);
    let mine = handshake_of(&msgs, me)?;
    let steps = handshake_of(&msgs, "dem")?.steps;
    let mut cfg = LinkConfig::new(&run_id, opts.role, peer_role, opts.endpoints.clone());
    cfg.peer_timeout = opts.peer_timeout;
    cfg.key.clone_from(&opts.key);
    let mut link = Link::open(cfg).map_err(|e| e.to_string())?;
    let theirs = link.handshake(mine).map_err(|e| e.to_string())?;
    let recorded_theirs = handshake_of(&msgs, peer)?;
    if without_session(theirs) != without_session(recorded_theirs) {
        eprintln!("plunge: note: the live {peer} node's handshake differs from the recorded one");
    }
    let mut report = ReplayReport::default();
    for m in msgs.iter().filter(|m| m.topic == "frame") {
        if m.sender == me {
            link.send_frame(frame_body(&m.data).to_vec())
                .map_err(|e| e.to_string())?;
            report.sent += 1;
        } else if m.sender == peer {
            let live = link.recv_frame().map_err(|e| e.to_string())?;
            if live != frame_body(&m.data) {
                report.differing.push(report.compared);
            }
            report.compared += 1;
        }
    }
    link.finish(steps, Duration::from_secs(2))
        .map_err(|e| e.to_string())?;
    Ok(report)
}
