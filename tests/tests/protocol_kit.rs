//! The protocol kit (issue 16) on real runs over real Zenoh: `plunge run --record` writes an
//! MCAP recording without changing a byte of the run's outputs; `plunge protocol check`
//! passes it (every MAC too, given the run key) and names a corrupted or missing frame; `plunge protocol replay` plays either
//! side against a live node of the other, which ends in the same bits as the original run.
use plunge_proto::keys::Topic;
use plunge_proto::record::{self, Recorder};
use plunge_tests::{
    assert_ok, assert_same_outputs, csv_rows, free_port, scratch_dir, shipped_scene,
    workspace_binary, write_scene,
};
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Files that differ between identical runs (wall times, the launcher's log).
const TIMINGS: &[&str] = &["counters.txt", "run.log", "launch.log"];

/// The run key the recorded runs share (so the test can check their MACs).
const KEY: &str = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";

/// `plunge run` of `scene` into `out` with run id `id` and key [`KEY`], recorded or not.
fn run(scene: &Path, out: &Path, id: &str, record: bool) -> Output {
    let mut c = Command::new(workspace_binary("plunge"));
    c.env(plunge_proto::auth::KEY_ENV, KEY);
    c.arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--run-id", id])
        .env_remove("CARGO");
    if record {
        c.arg("--record");
    }
    c.output().expect("plunge runs")
}

fn plunge(args: &[&str], file: &Path) -> Output {
    Command::new(workspace_binary("plunge"))
        .args(args)
        .arg(file)
        .output()
        .expect("plunge runs")
}

/// Replay the `role` side of `rec` against a live node of the other side (run id `id`,
/// outputs in `out`); both must succeed. Returns the replay's report line.
fn replay(rec: &Path, role: &str, scene: &Path, out: &Path, id: &str) -> String {
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let (listen, connect) = if role == "fluid" {
        ("--listen", "--connect")
    } else {
        ("--connect", "--listen")
    };
    let (node, sub) = if role == "fluid" {
        ("dem-node", "dem")
    } else {
        ("fluid-node", "fluid")
    };
    let player = Command::new(workspace_binary("plunge"))
        .args(["protocol", "replay"])
        .arg(rec)
        .args(["--as", role, listen, &ep, "--peer-timeout", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("replay starts");
    let live = Command::new(workspace_binary(node))
        .arg("couple")
        .arg(scene)
        .arg("--out")
        .arg(out.join(sub))
        .args(["--run-id", id, connect, &ep, "--peer-timeout", "20"])
        .output()
        .expect("live node runs");
    let player = player.wait_with_output().expect("replay ends");
    assert_ok(&live);
    assert_ok(&player);
    String::from_utf8_lossy(&player.stdout).trim().to_string()
}

#[test]
fn a_recorded_wet_dump_has_the_same_outputs_checks_clean_and_replays_to_the_same_bits() {
    let dir = scratch_dir("protocol-kit");
    // The README's main job, shortened to 0.3 s.
    let text = shipped_scene("wet_dump.toml", &[("duration = 1.0", "duration = 0.3")]);
    let scene = write_scene(&dir, "wet_dump.toml", &text);
    let id = "protocol-kit";
    assert_ok(&run(&scene, &dir.join("plain"), id, false));
    assert_ok(&run(&scene, &dir.join("recorded"), id, true));
    let rec = dir.join("recorded/protocol.mcap");
    std::fs::rename(&rec, dir.join("protocol.mcap")).expect("move the recording");
    let rec = dir.join("protocol.mcap");
    // Recording changes no output byte.
    assert_same_outputs(&dir.join("plain"), &dir.join("recorded"), TIMINGS);

    // The recording: both handshakes, a frame a side per exchange (a ledger.csv row), one
    // STOP a side, and any WAITING heartbeats (a side that waits a lease for the other's
    // frame repeats one every half lease; the DEM's poured fill can take that long).
    let steps = csv_rows(&dir.join("plain/dem/ledger.csv")).len();
    assert!(steps > 100, "{steps} exchanges");
    let (msgs, complete) = record::read(&rec).expect("recording reads");
    assert!(complete);
    let count = |sender: &str, topic: &str| {
        msgs.iter()
            .filter(|m| m.sender == sender && m.topic == topic)
            .count()
    };
    for side in ["dem", "fluid"] {
        // A side repeats its handshake byte for byte every half lease until it has the
        // other's (docs/protocol.md, Start-up): one handshake, perhaps sent more than once.
        let hs: Vec<&[u8]> = msgs
            .iter()
            .filter(|m| m.sender == side && m.topic == "handshake")
            .map(|m| &m.data[..])
            .collect();
        assert!(!hs.is_empty(), "{side} handshakes");
        assert!(
            hs.iter().all(|h| *h == hs[0]),
            "{side}: different handshakes"
        );
        assert_eq!(count(side, "frame"), steps, "{side} frames");
    }
    let show = plunge(&["protocol", "show"], &rec);
    assert_ok(&show);
    let shown = String::from_utf8_lossy(&show.stdout);
    for side in ["dem", "fluid"] {
        let sent = |kind: &str| {
            shown
                .matches(&format!("{side} sent CONTROL_{kind}"))
                .count()
        };
        assert_eq!(sent("STOP"), 1, "{side} STOP: {shown}");
        assert_eq!(
            count(side, "control"),
            1 + sent("WAITING"),
            "{side}: controls other than STOP and WAITING: {shown}"
        );
    }
    assert!(
        shown.contains(&format!("plunge/{id}/fluid/frame")),
        "{shown}"
    );
    let check = plunge(&["protocol", "check"], &rec);
    assert_ok(&check);
    let checked = String::from_utf8_lossy(&check.stdout);
    assert!(!checked.contains("FAIL"), "{checked}");
    // With the key every MAC checks; with another, none does.
    let key_file = dir.join("run.key");
    std::fs::write(&key_file, KEY).expect("key file");
    let kf = key_file.to_str().expect("utf-8");
    let o = plunge(&["protocol", "check", "--key-file", kf], &rec);
    assert_ok(&o);
    let out = String::from_utf8_lossy(&o.stdout);
    let all = msgs.len();
    assert!(all >= 2 * steps + 4, "{all} messages");
    assert!(
        out.contains(&format!("ok: MACs: {all} messages checked")),
        "{out}"
    );
    std::fs::write(&key_file, "ff".repeat(32)).expect("key file");
    let o = plunge(&["protocol", "check", "--key-file", kf], &rec);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(out.matches("its MAC does not check").count(), all, "{out}");
    assert!(
        checked.contains(&format!(
            "frames: {steps} from the DEM side, {steps} from the fluid side"
        )),
        "{checked}"
    );

    // The recorded fluid side against a live DEM node: the DEM's frames and its outputs are
    // the original run's bits. And the recorded DEM side against a live fluid node.
    let report = replay(&rec, "fluid", &scene, &dir.join("dem-live"), id);
    assert!(
        report.contains(&format!("{steps} live frames compared, 0 differ")),
        "{report}"
    );
    assert_same_outputs(&dir.join("plain/dem"), &dir.join("dem-live/dem"), TIMINGS);
    let report = replay(&rec, "dem", &scene, &dir.join("fluid-live"), id);
    assert!(
        report.contains(&format!("{steps} live frames compared, 0 differ")),
        "{report}"
    );
    assert_same_outputs(
        &dir.join("plain/fluid"),
        &dir.join("fluid-live/fluid"),
        TIMINGS,
    );

    // A recording with one bit flipped in a fluid frame's field data, and one with a DEM
    // frame left out: `check` fails and names the fault.
    let write = |name: &str, edit: &dyn Fn(usize, &mut Vec<u8>) -> bool| {
        let path = dir.join(name);
        let mut w = Recorder::create(&path).expect("create");
        let mut frames = 0;
        for m in &msgs {
            let mut data = m.data.clone();
            let topic = match m.topic.as_str() {
                "handshake" => Topic::Handshake,
                "frame" => Topic::Frame,
                _ => Topic::Control,
            };
            let keep = if m.topic == "frame" && m.sender == "fluid" {
                frames += 1;
                edit(frames, &mut data)
            } else if m.topic == "frame" && m.sender == "dem" {
                edit(1000 + frames, &mut data)
            } else {
                true
            };
            if keep {
                w.record(&m.key, topic, &data).expect("record");
            }
        }
        w.finish().expect("finish");
        path
    };
    let flipped = write("flipped.mcap", &|k, d| {
        if k == 7 {
            let i = d.len() - 100;
            d[i] ^= 0x10;
        }
        true
    });
    let o = plunge(&["protocol", "check"], &flipped);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("FAIL: a fluid frame") && out.contains("checksum"),
        "{out}"
    );
    let gap = write("gap.mcap", &|k, _| k != 1000 + 12);
    let o = plunge(&["protocol", "check"], &gap);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("FAIL: dem frame for step 13 where step 12 was due"),
        "{out}"
    );
    // The recordings are ~100 MB each; the rest of the scratch folder stays for a look.
    for f in ["protocol.mcap", "flipped.mcap", "gap.mcap"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
}
