//! The rules of docs/protocol.md that the conformance suite checks, one row each, and the
//! case that checks them: what the suite sends and what the participant must do.
use super::driver::{Ctx, Observed, Seal};
use plunge_proto::msg::{ControlKind, FieldFrame, Handshake, Role};
use plunge_proto::{GridDims, CAPABILITIES, PROTOCOL_VERSION};
use std::time::Duration;

/// The step at which a case breaks something (step 0 has run cleanly).
pub const AT: u64 = 1;

/// One rule: its id, the section of docs/protocol.md, what a participant must do.
#[derive(Debug, Clone, Copy)]
pub struct Rule {
    /// Short id (`--only` takes it).
    pub id: &'static str,
    /// Section of docs/protocol.md.
    pub section: &'static str,
    /// What a conforming participant does.
    pub text: &'static str,
    /// The participant roles it applies to.
    pub roles: &'static [Role],
    /// Whether it needs a run key.
    pub keyed: bool,
    /// Whether it can only be judged from the participant's exit status.
    pub needs_exit: bool,
}

const BOTH: &[Role] = &[Role::Dem, Role::Fluid];
const DEM: &[Role] = &[Role::Dem];
const FLUID: &[Role] = &[Role::Fluid];

const fn rule(
    id: &'static str,
    section: &'static str,
    text: &'static str,
    roles: &'static [Role],
) -> Rule {
    Rule {
        id,
        section,
        text,
        roles,
        keyed: false,
        needs_exit: false,
    }
}

const fn keyed(r: Rule) -> Rule {
    Rule { keyed: true, ..r }
}

const fn by_exit(r: Rule) -> Rule {
    Rule {
        needs_exit: true,
        ..r
    }
}

/// Every rule, in the order of the table.
pub const RULES: &[Rule] = &[
    rule("handshake.valid", "Start-up", "sends one handshake: its role, the run id, protocol 0.x, known capabilities; DEM: interval > 0, steps >= 1, scheme serial|parallel; fluid: a grid valid whole whose id is its hash, density and viscosity > 0", BOTH),
    keyed(rule("handshake.mac", "7 Access", "seals its handshake with the run key and gives a 16-byte nonce", BOTH)),
    rule("handshake.waits", "Start-up", "sends no frame before it has the peer's handshake", BOTH),
    rule("refuse.version", "Start-up", "a handshake of protocol major + 1: refuses it: an ERROR with the reason, no frame, exit 3", BOTH),
    rule("refuse.run-id", "Start-up", "a handshake naming another run id: refuses it: an ERROR with the reason, no frame, exit 3", BOTH),
    rule("refuse.role", "Start-up", "a handshake claiming the participant's own role: refuses it: an ERROR with the reason, no frame, exit 3", BOTH),
    rule("refuse.capability", "Start-up", "a handshake offering an unknown capability: refuses it: an ERROR with the reason, no frame, exit 3", BOTH),
    keyed(rule("refuse.handshake-mac", "7 Access", "a handshake sealed with another key: refuses it: an ERROR with the reason, no frame, exit 3", BOTH)),
    keyed(rule("refuse.handshake-bare", "7 Access", "a handshake without a MAC in a keyed run: refuses it: an ERROR with the reason, no frame, exit 3", BOTH)),
    rule("refuse.grid-id", "Grid id", "a fluid handshake whose grid id is not the hash of its grid: refuses it: an ERROR with the reason, no frame, exit 3", DEM),
    rule("refuse.grid", "Start-up", "a fluid grid other than the scene's (one more cell along x, id consistent): refuses it: an ERROR with the reason, no frame, exit 3", DEM),
    rule("refuse.boundaries", "Grid description", "a grid description with 5 boundary kinds: refuses it: an ERROR with the reason, no frame, exit 3", DEM),
    rule("refuse.properties", "Start-up", "fluid density -1: refuses it: an ERROR with the reason, no frame, exit 3", DEM),
    rule("refuse.interval", "Start-up", "a DEM handshake with interval 0 s: refuses it: an ERROR with the reason, no frame, exit 3", FLUID),
    rule("refuse.scheme", "Start-up", "a DEM handshake with scheme \"sideways\": refuses it: an ERROR with the reason, no frame, exit 3", FLUID),
    rule("refuse.first-step", "Restart", "a handshake resuming at step 7 (first_step) while the participant starts at 0: refuses it: an ERROR with the reason, no frame, exit 3", BOTH),
    rule("step.frames", "One coupling step k", "every frame passes a receiver's checks: MAC, version, run id, grid id, field lengths, checksum, finite values in range, step k, dt = interval, the time of its state; DEM: the ledger balances", BOTH),
    rule("step.parallel", "One coupling step k", "in the parallel scheme sends its frame k before it receives the peer's", FLUID),
    rule("end.stop", "One coupling step k", "after the last step sends STOP \"finished\" and exits 0", BOTH),
    rule("frame.grid-id", "One coupling step k", "a frame for another grid id: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.length", "Fields", "a field one value short (count and bytes agree): refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.count", "Fields", "a field whose count is not its bytes / 8: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.checksum", "Checksum", "a frame with one bit of data flipped: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.header", "Checksum", "a frame whose time has its lowest bit flipped (in range; checksum not updated): refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.ledger", "Checksum", "a DEM frame whose ledger particle volume has its lowest bit flipped (checksum not updated): refuses it: an ERROR with the reason, no further frame, exit 1", FLUID),
    rule("frame.non-finite", "Fields", "a NaN in a field (checksum right): refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.range", "Fields", "a value of 1e300 in a field: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.ledger-value", "Fields", "a DEM frame whose ledger drag is NaN (checksum right): refuses it: an ERROR with the reason, no further frame, exit 1", FLUID),
    rule("frame.step-skip", "One coupling step k", "the frame of step k + 1 at step k: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.duplicate", "One coupling step k", "the frame of step k - 1 again at step k: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.run-id", "One coupling step k", "a frame naming another run id: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.version", "One coupling step k", "a frame of protocol major + 1: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("frame.dt", "One coupling step k", "a fluid frame whose dt is twice the interval: refuses it: an ERROR with the reason, no further frame, exit 1", DEM),
    rule("frame.time", "One coupling step k", "a fluid frame at time -1 s: refuses it: an ERROR with the reason, no further frame, exit 1", DEM),
    rule("frame.session", "Sessions", "a frame without its session trailer (field 14): refuses it: an ERROR with the reason, no further frame, exit 1", BOTH),
    rule("session.foreign", "Sessions", "a frame of another session (a second DEM node in this run id) before the suite's frame: ignores it and finishes the run (STOP \"finished\", exit 0)", FLUID),
    rule("session.twice", "Sessions", "a frame of another session (the fluid node answers another DEM node): leaves: an ERROR with the reason, no further frame, exit 1", DEM),
    keyed(rule("frame.mac", "7 Access", "a frame sealed with the run key, not the session key: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH)),
    keyed(rule("frame.bare", "7 Access", "a frame without a MAC in a keyed run: refuses it: an ERROR with the reason, no further frame, exit 1", BOTH)),
    rule("control.stop", "Failures", "a STOP mid-run: sends no further frame, ends, exit 1 (the run did not finish)", BOTH),
    rule("control.error", "Failures", "an ERROR mid-run: sends no further frame, ends, exit 1", BOTH),
    keyed(rule("control.forged", "7 Access", "a STOP sealed with another key mid-run: ignores it and finishes the run (STOP \"finished\", exit 0)", BOTH)),
    rule("control.reserved", "One coupling step k", "READY and ADVANCE mid-run: ignores them and finishes the run (STOP \"finished\", exit 0)", BOTH),
    rule("control.waiting", "Failures", "a WAITING for its last frame, sent just now, mid-run: takes it as a heartbeat and finishes the run (STOP \"finished\", exit 0)", BOTH),
    rule("failure.lost", "Failures", "a WAITING for its next frame, which it has not sent, while it waits for the suite's: takes it as a lost frame, sends ERROR, exit 1", BOTH),
    rule("failure.token", "Failures", "the peer's liveliness token withdrawn mid-run (session open): ends within the limit, exit 1", BOTH),
    by_exit(rule("failure.frozen", "Failures", "the peer frozen mid-run (its link stalls): ends within the lease + the limit, exit 1", BOTH)),
];

/// The outcome of one rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// It holds; what was seen.
    Pass(String),
    /// It does not; what happened instead.
    Fail(String),
    /// It cannot be judged in this setting; why.
    NotJudged(String),
}

/// Which case checks a rule: the rules that share one run share a case.
pub fn case_of(id: &str) -> &'static str {
    match id {
        "handshake.valid" | "handshake.mac" | "handshake.waits" | "step.frames" | "end.stop" => {
            "run"
        }
        _ => {
            // Every other rule is its own case.
            RULES.iter().find(|r| r.id == id).map_or("run", |r| r.id)
        }
    }
}

fn short(s: &str) -> String {
    let s = s.replace('\n', " ");
    if s.chars().count() > 110 {
        format!("{}…", s.chars().take(110).collect::<String>())
    } else {
        s
    }
}

/// A refusal as the rules want it: an ERROR, no frame, the exit status `code`.
fn refused(o: &Observed, code: i32, needs_error: bool) -> Verdict {
    let mut wrong = Vec::new();
    if needs_error && o.error.is_none() {
        wrong.push("sent no ERROR".to_string());
    }
    if o.frames > 0 {
        wrong.push(format!("sent {} frame(s) after it", o.frames));
    }
    match o.exit {
        Some(Some(c)) if c != code => wrong.push(format!("exit {c}, expected {code}")),
        Some(None) => wrong.push(format!(
            "still running after {:.1} s (killed)",
            o.took.as_secs_f64()
        )),
        None if !o.gone => wrong.push(format!(
            "its token stayed for {:.1} s",
            o.took.as_secs_f64()
        )),
        _ => {}
    }
    if wrong.is_empty() {
        let what = match (&o.error, &o.exit) {
            (Some(e), _) => format!("ERROR \"{}\"", short(e)),
            (None, Some(Some(c))) => format!("ended in {:.2} s, exit {c}", o.took.as_secs_f64()),
            _ => format!("ended in {:.2} s", o.took.as_secs_f64()),
        };
        Verdict::Pass(what)
    } else {
        Verdict::Fail(wrong.join("; "))
    }
}

/// The participant's handshake against the rules of its role.
fn check_their_handshake(ctx: &Ctx, h: &Handshake) -> Result<(), String> {
    let them = ctx.them();
    if h.role != them as i32 {
        return Err(format!("role {}, expected {}", h.role, them as i32));
    }
    if h.run_id != ctx.run_id {
        return Err(format!("run id {:?}, expected {:?}", h.run_id, ctx.run_id));
    }
    if h.protocol_major != PROTOCOL_VERSION.0 {
        return Err(format!(
            "protocol {}.{}",
            h.protocol_major, h.protocol_minor
        ));
    }
    if let Some(c) = h
        .capabilities
        .iter()
        .find(|c| !CAPABILITIES.contains(&c.as_str()))
    {
        return Err(format!("unknown capability {c:?}"));
    }
    if them == Role::Fluid {
        let g = h.grid.as_ref().ok_or("no grid")?;
        GridDims::checked(g)?;
        let cells = [0, 1, 2].map(|a| u64::from(g.cells[a]));
        let three = |v: &[f64]| [v[0], v[1], v[2]];
        let id = plunge_proto::grid_hash(cells, three(&g.origin), three(&g.spacing));
        if id != g.grid_id {
            return Err(format!("grid id {:#018x}, its hash {id:#018x}", g.grid_id));
        }
        let f = h.fluid.as_ref().ok_or("no fluid properties")?;
        if !(f.density.is_finite()
            && f.density > 0.0
            && f.kinematic_viscosity.is_finite()
            && f.kinematic_viscosity > 0.0)
        {
            return Err(format!(
                "density {} and viscosity {}",
                f.density, f.kinematic_viscosity
            ));
        }
    } else {
        if !(h.dt.is_finite() && h.dt > 0.0) || h.steps == 0 {
            return Err(format!("{} steps of {} s", h.steps, h.dt));
        }
        if h.scheme != "serial" && h.scheme != "parallel" {
            return Err(format!("scheme {:?}", h.scheme));
        }
    }
    if h.nonce.len() != 16 {
        return Err(format!(
            "a nonce of {} bytes (protocol 0.6 needs 16)",
            h.nonce.len()
        ));
    }
    Ok(())
}

/// Take the participant's handshake into the plan (the fluid's grid, the DEM's interval).
fn adopt(ctx: &mut Ctx, h: &Handshake) {
    if ctx.them() == Role::Fluid {
        if let Some(g) = &h.grid {
            if let Ok(d) = GridDims::checked(g) {
                ctx.plan.grid = g.clone();
                ctx.plan.dims = d;
            }
        }
    } else {
        ctx.plan.dt = h.dt;
        ctx.plan.steps = h.steps;
        ctx.plan.scheme = h.scheme.clone();
    }
}

/// Both handshakes, the suite's as a conforming peer sends it.
fn shake(ctx: &mut Ctx) -> Result<(), String> {
    let theirs = ctx.their_handshake()?;
    check_their_handshake(ctx, &theirs).map_err(|e| format!("its handshake: {e}"))?;
    adopt(ctx, &theirs);
    let mine = ctx.my_handshake();
    ctx.send_handshake(&mine, &theirs, Seal::Right)
}

/// The rest of the run from step `from`, then the end: STOP "finished", exit 0.
fn finish(ctx: &mut Ctx, from: u64) -> Verdict {
    for k in from..ctx.plan.steps {
        if let Err(e) = ctx.step(k) {
            return Verdict::Fail(e);
        }
    }
    let steps = ctx.plan.steps;
    if let Err(e) = ctx.send_control(ControlKind::ControlStop, steps, "finished", Seal::Right) {
        return Verdict::Fail(e);
    }
    let o = ctx.observe();
    let mut wrong = Vec::new();
    if o.stop.as_deref() != Some("finished") {
        wrong.push(match &o.stop {
            Some(r) => format!("STOP \"{}\"", short(r)),
            None => "no STOP \"finished\"".into(),
        });
    }
    if let Some(e) = &o.error {
        wrong.push(format!("ERROR \"{}\"", short(e)));
    }
    match o.exit {
        Some(Some(0)) | None => {}
        Some(Some(c)) => wrong.push(format!("exit {c}")),
        Some(None) => wrong.push("still running (killed)".into()),
    }
    if wrong.is_empty() {
        Verdict::Pass(format!("{steps} steps, STOP \"finished\""))
    } else {
        Verdict::Fail(wrong.join("; "))
    }
}

/// Run the case `case` and judge the rules it checks.
pub fn run(case: &str, ctx: &mut Ctx) -> Vec<(&'static str, Verdict)> {
    let fail = |id: &'static str, e: String| vec![(id, Verdict::Fail(e))];
    match case {
        "run" => happy_path(ctx),
        "step.parallel" => {
            ctx.plan.scheme = "parallel".into();
            match shake(ctx) {
                Ok(()) => vec![("step.parallel", finish(ctx, 0))],
                Err(e) => fail("step.parallel", e),
            }
        }
        id if id.starts_with("refuse.") => {
            let id = RULES
                .iter()
                .find(|r| r.id == id)
                .map_or("refuse.?", |r| r.id);
            vec![(id, bad_handshake(ctx, id))]
        }
        id if id.starts_with("frame.") || id == "session.twice" => {
            let id = RULES
                .iter()
                .find(|r| r.id == id)
                .map_or("frame.?", |r| r.id);
            vec![(id, bad_frame(ctx, id))]
        }
        id => {
            let id = RULES.iter().find(|r| r.id == id).map_or("?", |r| r.id);
            vec![(id, mid_run(ctx, id))]
        }
    }
}

fn happy_path(ctx: &mut Ctx) -> Vec<(&'static str, Verdict)> {
    let mut rows = Vec::new();
    let theirs = match ctx.their_handshake() {
        Ok(h) => h,
        Err(e) => {
            let v = Verdict::Fail(e);
            for id in [
                "handshake.valid",
                "handshake.mac",
                "handshake.waits",
                "step.frames",
                "end.stop",
            ] {
                rows.push((id, v.clone()));
            }
            return rows;
        }
    };
    rows.push((
        "handshake.valid",
        match check_their_handshake(ctx, &theirs) {
            Ok(()) => Verdict::Pass(format!("{:?}, {:?}", theirs.software, theirs.capabilities)),
            Err(e) => Verdict::Fail(e),
        },
    ));
    if ctx.key.is_some() {
        rows.push((
            "handshake.mac",
            if theirs.nonce.len() == 16 {
                Verdict::Pass("MAC checks with the run key, nonce of 16 bytes".into())
            } else {
                Verdict::Fail(format!("a nonce of {} bytes", theirs.nonce.len()))
            },
        ));
    }
    adopt(ctx, &theirs);
    // Hold our handshake back: nothing may come before it.
    let early = ctx.quiet_for(Duration::from_millis(300));
    rows.push((
        "handshake.waits",
        match early {
            None => Verdict::Pass("nothing in 0.3 s without the peer's handshake".into()),
            Some(what) => Verdict::Fail(format!("sent {what} before the peer's handshake")),
        },
    ));
    let mine = ctx.my_handshake();
    if let Err(e) = ctx.send_handshake(&mine, &theirs, Seal::Right) {
        rows.push(("step.frames", Verdict::Fail(e)));
        return rows;
    }
    let steps = ctx.plan.steps;
    let mut frames = Verdict::Pass(format!("{steps} frames checked"));
    for k in 0..steps {
        if let Err(e) = ctx.step(k) {
            frames = Verdict::Fail(e);
            break;
        }
    }
    let failed = matches!(frames, Verdict::Fail(_));
    rows.push(("step.frames", frames));
    if failed {
        rows.push((
            "end.stop",
            Verdict::NotJudged("the run did not get to its end".into()),
        ));
        return rows;
    }
    rows.push(("end.stop", finish(ctx, steps)));
    rows
}

fn bad_handshake(ctx: &mut Ctx, id: &str) -> Verdict {
    let theirs = match ctx.their_handshake() {
        Ok(h) => h,
        Err(e) => return Verdict::Fail(e),
    };
    adopt(ctx, &theirs);
    let mut h = ctx.my_handshake();
    let mut seal = Seal::Right;
    match id {
        "refuse.version" => h.protocol_major += 1,
        "refuse.run-id" => h.run_id = "another-run".into(),
        "refuse.role" => h.role = ctx.them() as i32,
        "refuse.capability" => h.capabilities.push("teleport".into()),
        "refuse.handshake-mac" => seal = Seal::Foreign,
        "refuse.handshake-bare" => seal = Seal::Bare,
        "refuse.grid-id" => {
            if let Some(g) = &mut h.grid {
                g.grid_id ^= 1;
            }
        }
        "refuse.grid" => {
            if let Some(g) = &mut h.grid {
                g.cells[0] += 1;
                let cells = [0, 1, 2].map(|a| u64::from(g.cells[a]));
                let o = [g.origin[0], g.origin[1], g.origin[2]];
                let s = [g.spacing[0], g.spacing[1], g.spacing[2]];
                g.grid_id = plunge_proto::grid_hash(cells, o, s);
            }
        }
        "refuse.boundaries" => {
            if let Some(g) = &mut h.grid {
                g.boundaries.pop();
            }
        }
        "refuse.properties" => {
            if let Some(f) = &mut h.fluid {
                f.density = -1.0;
            }
        }
        "refuse.interval" => h.dt = 0.0,
        "refuse.scheme" => h.scheme = "sideways".into(),
        "refuse.first-step" => h.first_step = 7,
        _ => return Verdict::Fail(format!("no case {id}")),
    }
    if let Err(e) = ctx.send_handshake(&h, &theirs, seal) {
        return Verdict::Fail(e);
    }
    refused(&ctx.observe(), 3, true)
}

/// Recompute a frame's checksum after an edit (the edit is then the only fault).
fn rechecksum(f: &mut FieldFrame) {
    f.checksum = plunge_proto::frame::checksum(f);
}

/// Replace the first value of the first field.
fn set_first(f: &mut FieldFrame, v: f64) {
    if let Some(field) = f.fields.first_mut() {
        let mut d = field.data.to_vec();
        if d.len() >= 8 {
            d[..8].copy_from_slice(&v.to_le_bytes());
        }
        field.data = d.into();
    }
}

fn bad_frame(ctx: &mut Ctx, id: &str) -> Verdict {
    if let Err(e) = shake(ctx).and_then(|()| ctx.up_to_my_frame(AT)) {
        return Verdict::Fail(e);
    }
    let mut f = ctx.frame(AT);
    let mut seal = Seal::Right;
    match id {
        "frame.grid-id" => {
            f.grid_id ^= 1;
            rechecksum(&mut f);
        }
        "frame.length" => {
            if let Some(field) = f.fields.first_mut() {
                let d = field.data.to_vec();
                field.data = d[..d.len().saturating_sub(8)].to_vec().into();
                field.count = field.count.saturating_sub(1);
            }
            rechecksum(&mut f);
        }
        "frame.count" => {
            if let Some(field) = f.fields.first_mut() {
                field.count += 1;
            }
            rechecksum(&mut f);
        }
        "frame.checksum" => {
            if let Some(field) = f.fields.last_mut() {
                let mut d = field.data.to_vec();
                let mid = d.len() / 2;
                if let Some(b) = d.get_mut(mid) {
                    *b ^= 0x10;
                }
                field.data = d.into();
            }
        }
        "frame.non-finite" => {
            set_first(&mut f, f64::NAN);
            rechecksum(&mut f);
        }
        "frame.range" => {
            set_first(&mut f, 1e300);
            rechecksum(&mut f);
        }
        // A NaN compares false with any bound: unchecked, it would pass the ledger check.
        "frame.ledger-value" => {
            if let Some(l) = f.ledger.as_mut() {
                l.drag_on_particles[2] = f64::NAN;
            }
            rechecksum(&mut f);
        }
        "frame.step-skip" => f = ctx.frame(AT + 1),
        "frame.duplicate" => f = ctx.frame(AT - 1),
        "frame.run-id" => {
            f.run_id = "another-run".into();
            rechecksum(&mut f);
        }
        "frame.version" => {
            f.protocol_major += 1;
            rechecksum(&mut f);
        }
        "frame.dt" => {
            f.dt *= 2.0;
            rechecksum(&mut f);
        }
        "frame.time" => {
            f.time = -1.0;
            rechecksum(&mut f);
        }
        // The time's lowest bit flipped, the checksum left: only the checksum can tell.
        "frame.header" => f.time = f64::from_bits(f.time.to_bits() ^ 1),
        "frame.ledger" => {
            if let Some(l) = f.ledger.as_mut() {
                l.particle_volume = f64::from_bits(l.particle_volume.to_bits() ^ 1);
            }
        }
        "frame.session" => {
            if let Err(e) = ctx.send_frame_untrailed(&f, seal) {
                return Verdict::Fail(e);
            }
            return refused(&ctx.observe(), 1, true);
        }
        "session.twice" => f.session = ctx.session_id ^ 0x5a5a,
        "frame.mac" => seal = Seal::RunKey,
        "frame.bare" => seal = Seal::Bare,
        _ => return Verdict::Fail(format!("no case {id}")),
    }
    if let Err(e) = ctx.send_frame(&f, seal) {
        return Verdict::Fail(e);
    }
    refused(&ctx.observe(), 1, true)
}

fn mid_run(ctx: &mut Ctx, id: &str) -> Verdict {
    if let Err(e) = shake(ctx).and_then(|()| ctx.up_to_my_frame(AT)) {
        return Verdict::Fail(e);
    }
    let sent = match id {
        "control.stop" => ctx.send_control(
            ControlKind::ControlStop,
            AT,
            "conformance: stop",
            Seal::Right,
        ),
        "control.error" => ctx.send_control(
            ControlKind::ControlError,
            AT,
            "conformance: error",
            Seal::Right,
        ),
        "control.forged" => ctx.send_control(ControlKind::ControlStop, AT, "forged", Seal::Foreign),
        // A second DEM node's frame of this step: another session, its MAC (keyed) made
        // with a key the participant does not hold.
        "session.foreign" => {
            let mut f = ctx.frame(AT);
            f.session = ctx.session_id ^ 0x5a5a;
            let seal = if ctx.key.is_some() {
                Seal::Foreign
            } else {
                Seal::Right
            };
            ctx.send_frame(&f, seal)
        }
        "control.reserved" => ctx
            .send_control(ControlKind::ControlReady, AT, "", Seal::Right)
            .and_then(|()| ctx.send_control(ControlKind::ControlAdvance, AT, "", Seal::Right)),
        // The participant's last frame is AT - 1 when the suite sends first, else AT.
        "control.waiting" => {
            let last = if ctx.sends_first() { AT - 1 } else { AT };
            ctx.send_control(ControlKind::ControlWaiting, last, "", Seal::Right)
        }
        "failure.lost" => {
            // As a waiting peer does: the WAITING again every half lease (one that reaches
            // the participant while it computes is stale by the rules and not judged).
            let next = if ctx.sends_first() { AT } else { AT + 1 };
            (0..3).try_for_each(|k| {
                if k > 0 {
                    std::thread::sleep(Duration::from_millis(ctx.lease_ms / 2));
                }
                ctx.send_control(ControlKind::ControlWaiting, next, "", Seal::Right)
            })
        }
        "failure.token" => ctx.withdraw_token(),
        "failure.frozen" => {
            if ctx.child.is_none() {
                return Verdict::NotJudged(
                    "needs the participant's exit status (--command)".into(),
                );
            }
            ctx.relay.stall();
            Ok(())
        }
        _ => return Verdict::Fail(format!("no case {id}")),
    };
    if let Err(e) = sent {
        return Verdict::Fail(e);
    }
    match id {
        "control.forged" | "control.reserved" | "control.waiting" | "session.foreign" => {
            // Then the suite's frame of this step, as if nothing had come.
            let f = ctx.frame(AT);
            if let Err(e) = ctx.send_frame(&f, Seal::Right) {
                return Verdict::Fail(e);
            }
            if ctx.sends_first() {
                if let Err(e) = ctx.recv_frame(AT) {
                    return Verdict::Fail(e);
                }
            }
            finish(ctx, AT + 1)
        }
        "failure.frozen" => {
            let lease = Duration::from_millis(ctx.lease_ms);
            ctx.limit += lease;
            refused(&ctx.observe(), 1, false)
        }
        _ => refused(&ctx.observe(), 1, false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/protocol.md's conformance table lists every rule the suite judges, and the
    /// ids are unique (a row per rule).
    #[test]
    fn every_rule_is_in_the_protocol_document_once() {
        let doc = include_str!("../../../docs/protocol.md");
        let mut seen = std::collections::HashSet::new();
        for r in RULES {
            assert!(seen.insert(r.id), "rule {} twice", r.id);
            let row = format!("| `{}` | {} |", r.id, r.section);
            assert!(doc.contains(&row), "docs/protocol.md has no row {row}");
        }
    }
}
