//! Issue 16 item 4: every fault of `plunge protocol proxy`, between our two real nodes over
//! real Zenoh on loopback, in a keyed run as `plunge run` makes them. Each fault is either
//! survived (the run completes with the bits of the same run without the proxy) or refused
//! by both nodes with an error that names it, within about a lease (2 s), with the outputs
//! up to that point kept and exit status 1 (docs/protocol.md, "Failures").
use plunge_tests::{
    assert_same_outputs, csv_rows, free_port, scratch_dir, wait_with_deadline, workspace_binary,
};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TIMINGS: &[&str] = &["counters.txt", "run.log"];
/// The scene's coupling steps (launch/scenes/conform.toml: 12 of 2 ms).
const STEPS: u64 = 12;
const LEASE: Duration = Duration::from_millis(2000);
/// A test-only key (the nodes read it from PLUNGE_RUN_KEY, as `plunge run` gives it).
const KEY: &str = "6b6579206f66207468652066617574742d696e6a656374696f6e207465737473";

fn scene(parallel: bool) -> PathBuf {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch/scenes/conform.toml");
    if !parallel {
        return base;
    }
    let text = std::fs::read_to_string(&base).expect("conform scene");
    let dir = scratch_dir("fault-parallel-scene");
    let p = dir.join("parallel.toml");
    std::fs::write(
        &p,
        text.replace("scheme = \"serial\"", "scheme = \"parallel\""),
    )
    .expect("write");
    p
}

/// One node's end: exit code, stderr, output folder.
struct End {
    code: Option<i32>,
    err: String,
    out: PathBuf,
}

struct Outcome {
    dem: End,
    fluid: End,
    proxy_code: Option<i32>,
    proxy_out: String,
    /// From the DEM node's start to both nodes' exit.
    wall: Duration,
}

fn node(
    bin: &str,
    scene: &Path,
    out: &Path,
    run_id: &str,
    link: [&str; 2],
    key: Option<&str>,
) -> std::process::Child {
    let args = ["--run-id", run_id, link[0], link[1], "--peer-timeout", "20"];
    plunge_tests::couple_node(bin, scene, out, &args, key)
}

/// The run, with the proxy and `faults` between the nodes (none: the two nodes direct).
fn run(
    tag: &str,
    faults: Option<&[&str]>,
    extra: &[&str],
    key: Option<&str>,
    parallel: bool,
) -> Outcome {
    let dir = scratch_dir(&format!("fault-{tag}"));
    let sc = scene(parallel);
    let run_id = format!("fault-{tag}");
    let fluid_port = free_port();
    let fluid_ep = format!("tcp/127.0.0.1:{fluid_port}");
    let mut fluid = node(
        "fluid-node",
        &sc,
        &dir.join("fluid"),
        &run_id,
        ["--listen", &fluid_ep],
        key,
    );
    let (dem_ep, proxy) = match faults {
        None => (fluid_ep.clone(), None),
        Some(faults) => {
            let dem_ep = format!("tcp/127.0.0.1:{}", free_port());
            let mut c = Command::new(workspace_binary("plunge"));
            c.args([
                "protocol",
                "proxy",
                "--run-id",
                &run_id,
                "--dem-side",
                &dem_ep,
                "--fluid-side",
                &fluid_ep,
                "--peer-timeout",
                "20",
            ]);
            for f in faults {
                c.args(["--fault", f]);
            }
            c.args(extra).stdout(Stdio::piped()).stderr(Stdio::piped());
            match key {
                Some(k) => c.env("PLUNGE_RUN_KEY", k),
                None => c.env_remove("PLUNGE_RUN_KEY"),
            };
            (dem_ep, Some(c.spawn().expect("proxy starts")))
        }
    };
    let start = Instant::now();
    let mut dem = node(
        "dem-node",
        &sc,
        &dir.join("dem"),
        &run_id,
        ["--connect", &dem_ep],
        key,
    );
    let (_, dem_err) = wait_with_deadline(&mut dem, Duration::from_secs(60));
    let (_, fluid_err) = wait_with_deadline(&mut fluid, Duration::from_secs(60));
    let wall = start.elapsed();
    let (proxy_code, proxy_out) = match proxy {
        None => (Some(0), String::new()),
        Some(mut p) => {
            let (_, err) = wait_with_deadline(&mut p, Duration::from_secs(60));
            let mut out = String::new();
            if let Some(mut s) = p.stdout.take() {
                use std::io::Read;
                let _ = s.read_to_string(&mut out);
            }
            (p.wait().ok().and_then(|s| s.code()), format!("{out}{err}"))
        }
    };
    Outcome {
        dem: End {
            code: dem.wait().ok().and_then(|s| s.code()),
            err: dem_err,
            out: dir.join("dem"),
        },
        fluid: End {
            code: fluid.wait().ok().and_then(|s| s.code()),
            err: fluid_err,
            out: dir.join("fluid"),
        },
        proxy_code,
        proxy_out,
        wall,
    }
}

fn describe(o: &Outcome) -> String {
    format!(
        "DEM exit {:?}: {}\nfluid exit {:?}: {}\nproxy exit {:?}: {}\nwall {:?}",
        o.dem.code, o.dem.err, o.fluid.code, o.fluid.err, o.proxy_code, o.proxy_out, o.wall
    )
}

/// The run finished with the bits of the run without the proxy.
fn assert_survived(tag: &str, faults: &[&str], parallel: bool) -> Outcome {
    let reference = run(&format!("{tag}-ref"), None, &[], Some(KEY), parallel);
    let o = run(tag, Some(faults), &[], Some(KEY), parallel);
    let all = describe(&o);
    assert_eq!((o.dem.code, o.fluid.code), (Some(0), Some(0)), "{all}");
    assert_eq!(o.proxy_code, Some(0), "every fault fired: {all}");
    assert!(
        o.proxy_out
            .contains(&format!("{} fault(s) fired", faults.len())),
        "{all}"
    );
    assert_same_outputs(&reference.dem.out, &o.dem.out, TIMINGS);
    assert_same_outputs(&reference.fluid.out, &o.fluid.out, TIMINGS);
    o
}

/// Both nodes stopped with exit 1 within `within`, each naming the fault (`dem_says`,
/// `fluid_says`), and the DEM node kept its ledger rows up to the fault.
fn assert_refused(o: &Outcome, dem_says: &str, fluid_says: &str, within: Duration) {
    let all = describe(o);
    assert_eq!((o.dem.code, o.fluid.code), (Some(1), Some(1)), "{all}");
    assert!(
        o.dem.err.contains(dem_says),
        "DEM node should say {dem_says:?}: {all}"
    );
    assert!(
        o.fluid.err.contains(fluid_says),
        "fluid node should say {fluid_says:?}: {all}"
    );
    assert!(
        o.wall < within,
        "took {:?}, more than {within:?}: {all}",
        o.wall
    );
    assert!(o.proxy_out.contains("1 fault(s) fired"), "{all}");
    let rows = csv_rows(&o.dem.out.join("ledger.csv")).len();
    assert!(
        rows >= 2 && (rows as u64) < STEPS,
        "the DEM node kept {rows} ledger rows: {all}"
    );
}

fn refused(tag: &str, fault: &str, extra: &[&str], key: Option<&str>) -> Outcome {
    run(tag, Some(&[fault]), extra, key, false)
}

/// The time a refusal of an immediate check may take (startup and teardown included).
const QUICK: Duration = Duration::from_secs(4);
/// A lost frame or a frozen link: found after a lease, plus startup and teardown.
const LEASE_PLUS: Duration = Duration::from_millis(2000 + 3000);

#[test]
fn a_delay_within_the_lease_is_survived_with_the_same_bits() {
    assert_survived(
        "delay",
        &["delay:fluid-frame@3,ms=400", "delay:dem-frame@6,ms=400"],
        false,
    );
}

#[test]
fn a_lost_handshake_is_sent_again_and_the_run_has_the_same_bits() {
    assert_survived(
        "handshake",
        &["drop:dem-handshake", "drop:fluid-handshake"],
        false,
    );
}

#[test]
fn a_lost_final_stop_is_survived_with_the_same_bits() {
    // The DEM node's STOP "finished" carries the step count; the fluid node waits a grace
    // for it and ends when the DEM node's token goes.
    assert_survived("stop", &[&format!("drop:dem-control@{STEPS}")], false);
}

#[test]
fn a_frame_ahead_of_its_handshake_is_taken_in_the_parallel_scheme() {
    // Parallel scheme: the fluid node sends its frame 0 right after its handshake; held
    // and sent after the next message it still arrives on its own key, in time.
    let o = assert_survived("reorder-parallel", &["reorder:fluid-handshake"], true);
    // The handshake was overtaken, not merely released late.
    assert!(o.proxy_out.contains("proxy: reordered"), "{}", describe(&o));
}

#[test]
fn a_dropped_frame_is_found_by_the_waiting_heartbeat_within_a_lease() {
    // Both sides wait, and both send WAITING after a lease; whichever hears the other's
    // first names the frame and tells the other, so both say "a frame was lost".
    for (tag, fault) in [
        ("drop-fluid", "drop:fluid-frame@3"),
        ("drop-dem", "drop:dem-frame@3"),
    ] {
        let o = refused(tag, fault, &[], Some(KEY));
        assert_refused(&o, "a frame was lost", "a frame was lost", LEASE_PLUS);
        assert!(
            o.dem.err.contains("frame 3") && o.fluid.err.contains("frame 3"),
            "the lost frame is named: {}",
            describe(&o)
        );
        assert!(o.wall >= LEASE, "found before a lease: {}", describe(&o));
    }
}

#[test]
fn a_delay_past_the_lease_is_a_lost_frame() {
    // The fluid node, whose frame it is, finds it lost a lease after sending it. The DEM
    // node gets the late frame, and only then (the proxy keeps the order, as TCP would)
    // the fluid node's ERROR or its departure.
    let o = refused("delay-long", "delay:fluid-frame@3,ms=4000", &[], Some(KEY));
    let all = describe(&o);
    assert_eq!((o.dem.code, o.fluid.code), (Some(1), Some(1)), "{all}");
    // Found a lease (2 s) after sending it, at the first WAITING check past the lease;
    // the checks come every half lease, so a loaded machine (the whole suite at once) may
    // report at the next one, 3.0 s (seen once in the full suite, never alone).
    assert!(
        ["2.0", "3.0"].iter().any(|t| o.fluid.err.contains(&format!(
            "a frame was lost: this node's frame 3, sent {t} s ago, has not reached the dem node"
        ))),
        "{all}"
    );
    assert!(
        o.dem
            .err
            .contains("the fluid node stopped the run: a frame was lost")
            || o.dem.err.contains("the fluid node is gone"),
        "{all}"
    );
    assert!(o.wall < Duration::from_secs(4 + 3), "{all}");
}

#[test]
fn a_duplicated_frame_is_refused_as_a_repeat() {
    let o = refused("duplicate", "duplicate:fluid-frame@3", &[], Some(KEY));
    assert_refused(
        &o,
        "step 3 where step 4 was due",
        "step 3 where step 4 was due",
        QUICK,
    );
    let o = refused("duplicate-dem", "duplicate:dem-frame@3", &[], Some(KEY));
    assert_refused(
        &o,
        "step 3 where step 4 was due",
        "step 3 where step 4 was due",
        QUICK,
    );
}

#[test]
fn a_last_frame_reordered_behind_the_stop_is_named() {
    let o = refused("reorder-last", "reorder:fluid-frame@last", &[], Some(KEY));
    let all = describe(&o);
    assert_eq!(o.dem.code, Some(1), "{all}");
    assert!(
        o.dem
            .err
            .contains("while its frame 11 had not arrived (lost, or reordered behind the STOP)"),
        "{all}"
    );
    // The fluid node did finish its run.
    assert_eq!(o.fluid.code, Some(0), "{all}");
    assert!(o.wall < QUICK, "{all}");
}

#[test]
fn a_corrupt_or_cut_frame_is_refused_by_its_mac_in_a_keyed_run() {
    for (tag, fault, says) in [
        (
            "corrupt-fields",
            "corrupt:dem-frame@2,part=fields",
            "its MAC is wrong",
        ),
        (
            "corrupt-header",
            "corrupt:fluid-frame@2,part=header",
            "its MAC is wrong",
        ),
        (
            "corrupt-ledger",
            "corrupt:dem-frame@2,part=ledger",
            "its MAC is wrong",
        ),
        ("truncate", "truncate:fluid-frame@2", "carries no MAC"),
    ] {
        let o = refused(tag, fault, &[], Some(KEY));
        assert_refused(&o, says, says, QUICK);
    }
}

#[test]
fn a_corrupt_or_cut_frame_sealed_again_is_refused_by_the_checksum_or_the_decoder() {
    // The proxy holds the key and seals the altered frame again: the MAC checks, and the
    // frame's own checks must find the flipped bit (protocol 0.4: the checksum covers the
    // header and the ledger) or the cut (protocol 0.6: a cut frame has lost its session
    // trailer, which the link finds before the decoder would).
    for (tag, fault, says) in [
        (
            "reseal-fields",
            "corrupt:dem-frame@2,part=fields",
            "frame checksum",
        ),
        (
            "reseal-header",
            "corrupt:fluid-frame@2,part=header",
            "frame checksum",
        ),
        (
            "reseal-ledger",
            "corrupt:dem-frame@2,part=ledger",
            "frame checksum",
        ),
        (
            "reseal-truncate",
            "truncate:dem-frame@2",
            "plunge/fault-reseal-truncate/dem/frame: it does not end with a session trailer",
        ),
    ] {
        let o = refused(tag, fault, &["--reseal"], Some(KEY));
        assert_refused(&o, says, says, QUICK);
    }
}

#[test]
fn without_a_run_key_a_flipped_header_or_ledger_bit_is_caught_by_the_checksum() {
    for (tag, fault) in [
        ("open-header", "corrupt:fluid-frame@2,part=header"),
        ("open-ledger", "corrupt:dem-frame@2,part=ledger"),
    ] {
        let o = refused(tag, fault, &[], None);
        assert_refused(&o, "frame checksum", "frame checksum", QUICK);
    }
}

#[test]
fn a_stalled_link_is_found_by_the_lease() {
    let o = refused("stall", "stall@4", &[], Some(KEY));
    assert_refused(
        &o,
        "the fluid node is gone",
        "the dem node is gone",
        LEASE_PLUS,
    );
}

#[test]
fn a_cut_connection_is_found_at_once_on_both_sides() {
    for (tag, fault) in [
        ("cut-dem", "disconnect:dem@4"),
        ("cut-fluid", "disconnect:fluid@4"),
    ] {
        let o = refused(tag, fault, &[], Some(KEY));
        assert_refused(&o, "the fluid node is gone", "the dem node is gone", QUICK);
        assert!(
            o.wall < LEASE,
            "seen at once, not by the lease: {}",
            describe(&o)
        );
    }
}
