//! The faults `plunge protocol proxy` injects, and their spelling on the command line:
//! `KIND[:SENDER-TOPIC][@STEP][,KEY=VALUE]`, e.g. `delay:fluid-frame@3,ms=300`,
//! `drop:dem-frame@2`, `corrupt:dem-frame@2,part=ledger`, `reorder:fluid-frame@last`,
//! `stall@4`, `disconnect:dem@4`. Each fault fires once, on the first message it matches.
use plunge_proto::keys::Topic;
use plunge_proto::msg::Role;

/// Which part of a frame a corruption flips a bit in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    /// The lowest bit of the first value of the first field.
    Fields,
    /// The lowest bit of the frame's time.
    Header,
    /// The lowest bit of the ledger's particle volume (DEM frames).
    Ledger,
}

/// What the proxy does to the message a fault matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// Hold it this many ms, and everything after it in the same direction.
    Delay(u64),
    /// Never forward it.
    Drop,
    /// Forward it twice.
    Duplicate,
    /// Hold it until the next message in the same direction, and send that one first.
    Reorder,
    /// Flip one bit.
    Corrupt(Part),
    /// Forward only its first half.
    Truncate,
    /// Freeze both links (nothing forwarded, nothing answered; only the lease tells).
    Stall,
    /// Cut the TCP connections of one side's node.
    Disconnect(Role),
}

/// One fault: what, on which messages, at which step.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// What it does.
    pub kind: Kind,
    /// The sender of the messages it matches (`None`: either).
    pub sender: Option<Role>,
    /// The topic it matches (frames unless the rule names another).
    pub topic: Topic,
    /// The step it matches (a handshake matches at any).
    pub step: Step,
    /// The text it was given as.
    pub spec: String,
}

/// The step a fault fires at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// This step.
    At(u64),
    /// The run's last step (from the DEM handshake).
    Last,
}

const KINDS: &str = "delay, drop, duplicate, reorder, corrupt, truncate, stall, disconnect";
const RULES: &str =
    "dem-frame, fluid-frame, dem-handshake, fluid-handshake, dem-control, fluid-control";

fn role(s: &str) -> Option<Role> {
    match s {
        "dem" => Some(Role::Dem),
        "fluid" => Some(Role::Fluid),
        _ => None,
    }
}

impl Fault {
    /// Parse one `--fault` (see the module doc); the error names the part and what is
    /// allowed.
    pub fn parse(spec: &str) -> Result<Fault, String> {
        let bad = |what: String| format!("--fault {spec:?}: {what}");
        let (head, params) = match spec.split_once(',') {
            Some((h, p)) => (h, Some(p)),
            None => (spec, None),
        };
        let (head, step) = match head.split_once('@') {
            Some((h, "last")) => (h, Step::Last),
            Some((h, n)) => (
                h,
                Step::At(
                    n.parse()
                        .map_err(|_| bad(format!("step {n:?} is not a number ≥ 0 or \"last\"")))?,
                ),
            ),
            None => (head, Step::At(0)),
        };
        let (kind, rule) = match head.split_once(':') {
            Some((k, r)) => (k, Some(r)),
            None => (head, None),
        };
        let param = |name: &str| -> Option<String> {
            let p = params?;
            p.split(',')
                .find_map(|kv| kv.strip_prefix(name)?.strip_prefix('=').map(String::from))
        };
        let (mut sender, mut topic) = (None, Topic::Frame);
        if let Some(r) = rule {
            if kind != "disconnect" {
                let (who, what) = r
                    .split_once('-')
                    .ok_or_else(|| bad(format!("rule {r:?}; allowed: {RULES}")))?;
                sender =
                    Some(role(who).ok_or_else(|| bad(format!("rule {r:?}; allowed: {RULES}")))?);
                topic = match what {
                    "frame" => Topic::Frame,
                    "handshake" => Topic::Handshake,
                    "control" => Topic::Control,
                    _ => return Err(bad(format!("rule {r:?}; allowed: {RULES}"))),
                };
            }
        }
        let kind = match kind {
            "delay" => {
                let ms = param("ms").unwrap_or_else(|| "300".into());
                Kind::Delay(
                    ms.parse().map_err(|_| {
                        bad(format!("ms={ms:?} is not a whole number of milliseconds"))
                    })?,
                )
            }
            "drop" => Kind::Drop,
            "duplicate" => Kind::Duplicate,
            "reorder" => Kind::Reorder,
            "corrupt" => Kind::Corrupt(match param("part").as_deref() {
                None | Some("fields") => Part::Fields,
                Some("header") => Part::Header,
                Some("ledger") => Part::Ledger,
                Some(p) => return Err(bad(format!("part={p:?}; allowed: fields, header, ledger"))),
            }),
            "truncate" => Kind::Truncate,
            "stall" => Kind::Stall,
            "disconnect" => {
                let side = rule.unwrap_or("dem");
                Kind::Disconnect(
                    role(side).ok_or_else(|| bad(format!("side {side:?}; allowed: dem, fluid")))?,
                )
            }
            other => return Err(bad(format!("unknown fault {other:?}; allowed: {KINDS}"))),
        };
        if matches!(kind, Kind::Corrupt(_) | Kind::Truncate) && topic != Topic::Frame {
            return Err(bad(
                "corrupt and truncate act on frames (dem-frame, fluid-frame)".into(),
            ));
        }
        if kind == Kind::Corrupt(Part::Ledger) && sender != Some(Role::Dem) {
            return Err(bad(
                "only DEM frames carry a ledger: use corrupt:dem-frame".into()
            ));
        }
        Ok(Fault {
            kind,
            sender,
            topic,
            step,
            spec: spec.to_string(),
        })
    }

    /// Whether it fires on this message (`last`: the run's last step, once known).
    pub fn matches(&self, sender: Role, topic: Topic, step: u64, last: Option<u64>) -> bool {
        let at = match self.step {
            Step::At(n) => Some(n),
            Step::Last => last,
        };
        self.sender.is_none_or(|s| s == sender)
            && self.topic == topic
            && (topic == Topic::Handshake || at == Some(step))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_as_documented_and_bad_ones_name_what_is_allowed() {
        let f = Fault::parse("delay:fluid-frame@3,ms=250").expect("valid");
        assert_eq!(f.kind, Kind::Delay(250));
        assert_eq!(
            (f.sender, f.topic, f.step),
            (Some(Role::Fluid), Topic::Frame, Step::At(3))
        );
        let f = Fault::parse("corrupt:dem-frame@2,part=ledger").expect("valid");
        assert_eq!(f.kind, Kind::Corrupt(Part::Ledger));
        assert_eq!(
            Fault::parse("reorder:fluid-frame@last")
                .expect("valid")
                .step,
            Step::Last
        );
        assert_eq!(
            Fault::parse("disconnect:fluid@4").expect("valid").kind,
            Kind::Disconnect(Role::Fluid)
        );
        let f = Fault::parse("stall@5").expect("valid");
        assert!(
            f.matches(Role::Dem, Topic::Frame, 5, None)
                && f.matches(Role::Fluid, Topic::Frame, 5, None)
        );
        assert!(!f.matches(Role::Dem, Topic::Frame, 4, None));
        for (spec, says) in [
            ("melt@3", "allowed: delay, drop"),
            ("drop:dem-framez@3", "allowed: dem-frame"),
            ("drop:dem-frame@x", "not a number"),
            ("corrupt:fluid-frame@1,part=ledger", "only DEM frames"),
            (
                "corrupt:dem-frame@1,part=toes",
                "allowed: fields, header, ledger",
            ),
            ("delay@1,ms=soon", "milliseconds"),
        ] {
            let e = Fault::parse(spec).expect_err(spec);
            assert!(e.contains(says) && e.contains(spec), "{spec}: {e}");
        }
    }
}
