//! Coupled runs of the real binaries over real Zenoh on loopback (peer mode, no router):
//! a bead at its terminal speed (VALIDATION.md P1) with and without added mass, a neutral
//! bead at rest, the same numbers as the in-process port, a killed fluid node noticed
//! within 3 s, another protocol version or grid refused, two runs at once apart, the
//! small-particle case (P3) and the semi-implicit exchange; a run through a router.
use plunge_tests::{
    assert_ok, bead_scene, csv_rows, free_port, plunge_run, scratch_dir, wait_with_deadline,
    workspace_binary, write_scene,
};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// (t, vz) of particle 0 from a trajectory CSV.
fn bead_vz(dir: &Path) -> Vec<(f64, f64)> {
    csv_rows(&dir.join("trajectory.csv"))
        .iter()
        .map(|r| (r[0], r[7]))
        .collect()
}

/// Mean settling speed of the bead over the last 0.2 s of a 0.6 s run.
fn terminal_speed(dem_dir: &Path) -> f64 {
    let tail: Vec<f64> = bead_vz(dem_dir)
        .iter()
        .filter(|(t, _)| *t > 0.4)
        .map(|(_, w)| -w)
        .collect();
    tail.iter().sum::<f64>() / tail.len() as f64
}

/// Lines written so far to the fluid node's (unbuffered) exchange log under `run_dir`.
fn exchange_lines(run_dir: &Path) -> usize {
    std::fs::read_to_string(run_dir.join("fluid/exchange.csv")).map_or(0, |s| s.lines().count())
}

#[test]
fn a_bead_settles_at_its_terminal_speed_over_zenoh_and_the_ledger_balances() {
    let dir = scratch_dir("zenoh-bead");
    // The pressure solved to 1e-9, whatever the default (decision 68), so that continuity
    // is checked to 1e-8 1/s below (a solve to 1e-6 leaves 1e-7 1/s).
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("[fluid]", "[fluid]\npressure_tolerance = 1e-9")]),
    );
    let o = plunge_run(&scene, &dir.join("run"));
    assert_ok(&o);
    // Terminal speed: mean over the last 0.2 s, within 3 % of Schiller–Naumann (0.3564 m/s,
    // VALIDATION.md P1 for d = 3 mm).
    let mean = terminal_speed(&dir.join("run/dem"));
    assert!((mean / 0.3564 - 1.0).abs() < 0.03, "terminal speed {mean}");
    // Initial acceleration with added mass C_m = 0.5: (1 − ρf/ρp) g / (1 + C_m ρf/ρp) = 4.778.
    let (t1, w1) = bead_vz(&dir.join("run/dem"))[1];
    let a0 = -w1 / t1;
    assert!((a0 / 4.778 - 1.0).abs() < 0.01, "initial acceleration {a0}");
    // Ledger: the fluid got exactly the drag the particle felt, and ∫(1 − ε) = V_p.
    let ledger = csv_rows(&dir.join("run/dem/ledger.csv"));
    assert_eq!(ledger.len(), 300);
    for r in &ledger[1..] {
        let drag = (r[2].powi(2) + r[3].powi(2) + r[4].powi(2)).sqrt();
        assert!(drag > 0.0);
        for a in 0..3 {
            assert!((r[2 + a] + r[5 + a]).abs() <= 1e-12 * drag, "row {r:?}");
        }
        assert!((r[8] - r[9]).abs() <= 1e-12 * r[8], "volume row {r:?}");
    }
    // The fluid node checked every frame's ledger and kept continuity.
    for r in csv_rows(&dir.join("run/fluid/exchange.csv")) {
        assert!(r[4] < 1e-8, "continuity error {}", r[4]);
        assert!(r[5] < 1e-12 && r[6] < 1e-12, "ledger imbalance {r:?}");
    }
    assert!(dir.join("run/fluid/fluid.pvd").is_file());
}

#[test]
fn without_added_mass_the_bead_starts_at_the_buoyant_acceleration() {
    let dir = scratch_dir("zenoh-bead-no-am");
    let text = bead_scene(&[
        ("added_mass = 0.5", "added_mass = 0.0"),
        ("duration = 0.6", "duration = 0.02"),
    ]);
    let scene = write_scene(&dir, "bead.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let (t1, w1) = bead_vz(&dir.join("run/dem"))[1];
    // (1 − ρf/ρp) g = 5.764 m/s² (VALIDATION.md P1).
    assert!((-w1 / t1 / 5.764 - 1.0).abs() < 0.01, "{}", -w1 / t1);
}

#[test]
fn a_bead_of_fluid_density_stays_at_rest() {
    let dir = scratch_dir("zenoh-neutral");
    let text = bead_scene(&[
        ("density = 2420.0", "density = 998.2"),
        ("duration = 0.6", "duration = 0.2"),
    ]);
    let scene = write_scene(&dir, "neutral.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let worst = bead_vz(&dir.join("run/dem"))
        .iter()
        .fold(0.0f64, |m, (_, w)| m.max(w.abs()));
    assert!(worst < 1e-9, "a neutral bead moved at {worst} m/s");
    let umax = csv_rows(&dir.join("run/fluid/exchange.csv"))
        .iter()
        .fold(0.0f64, |m, r| m.max(r[8]));
    assert!(umax < 1e-9, "the water moved at {umax} m/s");
}

#[test]
fn the_same_scene_over_zenoh_and_in_process_gives_the_same_bits() {
    let dir = scratch_dir("zenoh-vs-in-process");
    let text = bead_scene(&[("duration = 0.6", "duration = 0.2")]);
    let scene = write_scene(&dir, "bead.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("zenoh")));

    plunge_launch::in_process::run_in_process(&scene, &dir.join("in-process"))
        .expect("in-process run");
    let a = std::fs::read_to_string(dir.join("zenoh/dem/trajectory.csv")).expect("zenoh");
    let b = std::fs::read_to_string(dir.join("in-process/trajectory.csv")).expect("in-process");
    assert_eq!(a.lines().count(), 2002, "header, t = 0 and 2000 steps");
    assert!(a == b, "the trajectories differ");
}

/// `plunge run --dem-threads 1 --fluid-threads 2 --lease-ms 3000` reaches the nodes (the DEM
/// node's run.log says one thread) and changes no bit of either node's outputs.
#[test]
fn plunge_run_passes_threads_and_lease_to_the_nodes_and_changes_no_bits() {
    let dir = scratch_dir("run-threads");
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.2")]),
    );
    assert_ok(&plunge_run(&scene, &dir.join("default")));
    let o = Command::new(workspace_binary("plunge"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("set"))
        .args([
            "--quiet",
            "--dem-threads",
            "1",
            "--fluid-threads",
            "2",
            "--lease-ms",
            "3000",
        ])
        .output()
        .expect("plunge run");
    assert_ok(&o);
    let log = std::fs::read_to_string(dir.join("set/dem/run.log")).expect("run.log");
    assert!(log.contains("threads: 1"), "{log}");
    for side in ["dem", "fluid"] {
        plunge_tests::assert_same_outputs(
            &dir.join("default").join(side),
            &dir.join("set").join(side),
            &["counters.txt", "run.log"],
        );
    }
}

/// `plunge run --router`: both nodes join a Zenoh router on the run's endpoint as its
/// clients (neither listens), and the run ends in the bits of the direct one.
#[test]
fn a_run_through_a_router_has_the_bits_of_a_direct_one() {
    let dir = scratch_dir("run-router");
    let scene = write_scene(
        &dir,
        "bead.toml",
        &bead_scene(&[("duration = 0.6", "duration = 0.2")]),
    );
    assert_ok(&plunge_run(&scene, &dir.join("direct")));
    let o = Command::new(workspace_binary("plunge"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("routed"))
        .args(["--quiet", "--router"])
        .output()
        .expect("plunge run");
    assert_ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("routed through a Zenoh router"), "{err}");
    let launch = std::fs::read_to_string(dir.join("routed/launch.log")).expect("launch.log");
    assert!(
        launch.contains("[dem]") && launch.contains("[fluid]"),
        "{launch}"
    );
    for side in ["dem", "fluid"] {
        plunge_tests::assert_same_outputs(
            &dir.join("direct").join(side),
            &dir.join("routed").join(side),
            &["counters.txt", "run.log"],
        );
    }
}

fn spawn(bin: &str, args: &[&str], scene: &Path, out: &Path) -> std::process::Child {
    plunge_tests::couple_node(bin, scene, out, args, None)
}

/// A 30 s bead run of both nodes started by hand under run id `run_id`, returned once 50
/// exchanges are logged (the fluid node's exchange log is unbuffered).
fn a_long_run_under_way(
    name: &str,
    run_id: &str,
) -> (std::path::PathBuf, std::process::Child, std::process::Child) {
    let dir = scratch_dir(name);
    let text = bead_scene(&[("duration = 0.6", "duration = 30.0")]);
    let scene = write_scene(&dir, "long.toml", &text);
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let fluid = spawn(
        "fluid-node",
        &["--run-id", run_id, "--listen", &ep],
        &scene,
        &dir.join("fluid"),
    );
    let dem = spawn(
        "dem-node",
        &["--run-id", run_id, "--connect", &ep],
        &scene,
        &dir.join("dem"),
    );
    let t = Instant::now();
    while exchange_lines(&dir) < 50 {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    (dir, fluid, dem)
}

#[test]
fn killing_the_fluid_node_mid_run_is_reported_within_three_seconds() {
    let name = "zenoh-kill";
    let (dir, mut fluid, mut dem) = a_long_run_under_way(name, "kill");
    fluid.kill().expect("kill the fluid node");
    let killed = Instant::now();
    let _ = fluid.wait();
    let (ok, err) = wait_with_deadline(&mut dem, Duration::from_secs(10));
    let took = killed.elapsed();
    assert!(!ok, "dem-node must fail when its peer dies");
    assert!(took < Duration::from_secs(3), "noticed after {took:?}");
    assert!(err.contains("fluid node is gone"), "{err}");
    // The outputs so far are kept and the log says why it stopped.
    let log = std::fs::read_to_string(dir.join("dem/run.log")).expect("run.log");
    assert!(
        log.contains("stopped: coupling: the fluid node is gone"),
        "{log}"
    );
    assert!(csv_rows(&dir.join("dem/trajectory.csv")).len() > 100);
}

/// Freeze one node (SIGSTOP: process alive, socket open) mid-run and time how long the
/// other takes to stop with "… is gone". Issue 14: a frozen fluid node was seen after 12 s
/// (the DEM node reconnected into the frozen process's listen backlog and waited out
/// Zenoh's 10 s open timeout); the target is 3 s either side.
fn frozen_peer_is_noticed(freeze_fluid: bool) {
    let name = if freeze_fluid {
        "zenoh-freeze-fluid"
    } else {
        "zenoh-freeze-dem"
    };
    let (_dir, mut fluid, mut dem) = a_long_run_under_way(name, "freeze");
    let (frozen, watcher) = if freeze_fluid {
        (&mut fluid, &mut dem)
    } else {
        (&mut dem, &mut fluid)
    };
    let stop = |sig: &str, pid: u32| {
        Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .expect("kill runs")
    };
    stop("-STOP", frozen.id());
    let froze = Instant::now();
    let (ok, err) = wait_with_deadline(watcher, Duration::from_secs(20));
    let took = froze.elapsed();
    stop("-KILL", frozen.id());
    let _ = frozen.wait();
    let peer = if freeze_fluid { "fluid" } else { "dem" };
    eprintln!("frozen {peer} node noticed after {took:?}");
    assert!(!ok, "the other node must fail when its peer freezes");
    assert!(err.contains(&format!("{peer} node is gone")), "{err}");
    assert!(
        took < Duration::from_secs(3),
        "frozen {peer} node noticed after {took:?}"
    );
}

#[test]
fn a_frozen_fluid_node_is_noticed_within_three_seconds() {
    frozen_peer_is_noticed(true);
}

#[test]
fn a_frozen_dem_node_is_noticed_within_three_seconds() {
    frozen_peer_is_noticed(false);
}

#[test]
fn a_fluid_grid_other_than_the_scenes_is_refused_saying_what_differs() {
    let dir = scratch_dir("zenoh-grid");
    let dem_scene = write_scene(&dir, "dem.toml", &bead_scene(&[]));
    let fluid_scene = write_scene(
        &dir,
        "fluid.toml",
        &bead_scene(&[("cells = [8, 8, 40]", "cells = [8, 8, 20]")]),
    );
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let mut fluid = spawn(
        "fluid-node",
        &["--run-id", "grid", "--listen", &ep],
        &fluid_scene,
        &dir.join("fluid"),
    );
    let mut dem = spawn(
        "dem-node",
        &["--run-id", "grid", "--connect", &ep],
        &dem_scene,
        &dir.join("dem"),
    );
    let (ok, err) = wait_with_deadline(&mut dem, Duration::from_secs(20));
    assert!(!ok);
    assert!(
        err.contains("the fluid node's grid has [8, 8, 20] cells, the scene expects [8, 8, 40]"),
        "{err}"
    );
    let (ok, err) = wait_with_deadline(&mut fluid, Duration::from_secs(20));
    assert!(!ok, "the fluid node must stop too");
    assert!(err.contains("grid has [8, 8, 20] cells"), "{err}");
}

/// A DEM node of run `run_id` on `scene` (outputs under `dir`) connected to a hand-written
/// fluid participant, once its handshake has reached that participant: the runtime, the
/// participant and the node.
fn dem_node_against_raw_fluid(
    run_id: &str,
    scene: &Path,
    dir: &Path,
) -> (
    tokio::runtime::Runtime,
    plunge_tests::RawFluid,
    std::process::Child,
) {
    let (rt, ep, raw) = raw_fluid_listening(run_id);
    let dem = spawn(
        "dem-node",
        &["--run-id", run_id, "--connect", &ep],
        scene,
        &dir.join("dem"),
    );
    rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(20), raw.handshakes.recv_async())
            .await
            .expect("the DEM node sends its handshake")
            .expect("sample");
    });
    (rt, raw, dem)
}

/// A hand-written fluid participant of run `run_id` listening on a free loopback port, its
/// runtime and endpoint (a 2 s lease, as the nodes').
fn raw_fluid_listening(run_id: &str) -> (tokio::runtime::Runtime, String, plunge_tests::RawFluid) {
    use plunge_proto::transport::{session_config, Endpoints};
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .expect("runtime");
    let (ep, raw) = plunge_tests::RawFluid::listening(&rt, run_id, |ep| {
        session_config(
            &Endpoints {
                listen: vec![ep.to_string()],
                connect: vec![],
            },
            2000,
        )
        .expect("config")
    });
    (rt, ep, raw)
}

#[test]
fn a_peer_speaking_another_protocol_version_is_refused() {
    use plunge_proto::msg::{Handshake, Role};
    use prost::Message;
    let dir = scratch_dir("zenoh-version");
    let scene = write_scene(&dir, "bead.toml", &bead_scene(&[]));
    // A hand-written fluid participant (raw Zenoh, following docs/protocol.md) that
    // claims protocol 9.0.
    let (rt, raw, mut dem) = dem_node_against_raw_fluid("v9", &scene, &dir);
    rt.block_on(async {
        let mine = Handshake {
            protocol_major: 9,
            protocol_minor: 0,
            run_id: "v9".into(),
            role: Role::Fluid as i32,
            ..Default::default()
        };
        raw.handshake_pub
            .put(mine.encode_to_vec())
            .await
            .expect("put");
    });
    let (ok, err) = wait_with_deadline(&mut dem, Duration::from_secs(20));
    assert!(!ok);
    let (major, minor) = plunge_proto::PROTOCOL_VERSION;
    assert!(
        err.contains(&format!(
            "the fluid node speaks protocol 9.0, this node {major}.{minor}"
        )),
        "{err}"
    );
    rt.block_on(async { raw.session.close().await.expect("close") });
}

/// A peer's ERROR that arrives after its liveliness token is withdrawn is still what is
/// reported (the link waits a quarter lease, at most 250 ms, for it): the order the two
/// arrive in is not fixed, and once, under load, a refusal was reported only as "gone".
#[test]
fn a_peer_that_leaves_just_before_its_error_arrives_is_reported_with_its_reason() {
    let dir = scratch_dir("zenoh-last-words");
    let scene = write_scene(&dir, "bead.toml", &bead_scene(&[]));
    let (rt, mut raw, mut dem) = dem_node_against_raw_fluid("last-words", &scene, &dir);
    // The DEM node now waits for our handshake: leave, and say why 30 ms later.
    raw.leave_then_say(
        &rt,
        "planted: the fluid's disk is full",
        Duration::from_millis(30),
    );
    let (ok, err) = wait_with_deadline(&mut dem, Duration::from_secs(20));
    assert!(!ok);
    assert!(
        err.contains("the fluid node stopped the run: planted: the fluid's disk is full"),
        "{err}"
    );
    rt.block_on(async { raw.session.close().await.expect("close") });
}

#[test]
fn two_runs_on_one_zenoh_network_do_not_cross_talk() {
    let dir = scratch_dir("zenoh-two-runs");
    let text = bead_scene(&[("duration = 0.6", "duration = 0.1")]);
    let scene = write_scene(&dir, "bead.toml", &text);
    // Both DEM nodes listen; both fluid nodes connect to both: one network, two runs.
    let (pa, pb) = (free_port(), free_port());
    let (ea, eb) = (format!("tcp/127.0.0.1:{pa}"), format!("tcp/127.0.0.1:{pb}"));
    let mut dem_a = spawn(
        "dem-node",
        &["--run-id", "run-a", "--listen", &ea],
        &scene,
        &dir.join("a/dem"),
    );
    let mut dem_b = spawn(
        "dem-node",
        &["--run-id", "run-b", "--listen", &eb],
        &scene,
        &dir.join("b/dem"),
    );
    let both = ["--connect", ea.as_str(), "--connect", eb.as_str()];
    let mut fa = spawn(
        "fluid-node",
        &[&["--run-id", "run-a"][..], &both].concat(),
        &scene,
        &dir.join("a/fluid"),
    );
    let mut fb = spawn(
        "fluid-node",
        &[&["--run-id", "run-b"][..], &both].concat(),
        &scene,
        &dir.join("b/fluid"),
    );
    for c in [&mut dem_a, &mut dem_b, &mut fa, &mut fb] {
        let (ok, err) = wait_with_deadline(c, Duration::from_secs(60));
        assert!(ok, "{err}");
    }
    let a = std::fs::read_to_string(dir.join("a/dem/trajectory.csv")).expect("a");
    let b = std::fs::read_to_string(dir.join("b/dem/trajectory.csv")).expect("b");
    assert_eq!(a, b, "the two runs of one scene must agree");
    // Each fluid node received exactly its own run's frames.
    for r in ["a", "b"] {
        assert_eq!(
            csv_rows(&dir.join(format!("{r}/fluid/exchange.csv"))).len(),
            50
        );
    }
}

#[test]
fn a_small_particle_settles_as_in_cfdem_settling_test() {
    // VALIDATION.md P3: U(0.2 s) = 0.13734 m/s, displacement 0.02579 m, within 2 %.
    let dir = scratch_dir("zenoh-p3");
    let scene = plunge_launch::scenes_dir().join("small_particle_settling.toml");
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let rows = csv_rows(&dir.join("run/dem/trajectory.csv"));
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    assert!((last[0] - 0.2).abs() < 1e-9, "ends at t = {}", last[0]);
    let u = -last[7];
    let s = first[4] - last[4];
    assert!((u / 0.13734 - 1.0).abs() < 0.02, "U(0.2 s) = {u}");
    assert!((s / 0.02579 - 1.0).abs() < 0.02, "displacement {s}");
}

#[test]
fn the_semi_implicit_exchange_gives_the_same_terminal_speed_and_the_same_bits_in_process() {
    let dir = scratch_dir("zenoh-semi-implicit");
    let text = bead_scene(&[(
        "added_mass = 0.5",
        "added_mass = 0.5\nmomentum = \"semi_implicit\"",
    )]);
    let scene = write_scene(&dir, "bead.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let mean = terminal_speed(&dir.join("run/dem"));
    assert!((mean / 0.3564 - 1.0).abs() < 0.03, "terminal speed {mean}");
    // Every field of the semi-implicit frame (K included) crosses the wire: the run over
    // Zenoh and the one in process are the same bits.
    plunge_launch::in_process::run_in_process(&scene, &dir.join("in-process"))
        .expect("in-process run");
    let a = std::fs::read_to_string(dir.join("run/dem/trajectory.csv")).expect("zenoh");
    let b = std::fs::read_to_string(dir.join("in-process/trajectory.csv")).expect("in-process");
    assert!(a == b, "the trajectories differ");
}

#[test]
fn a_3_38_mm_bead_settles_at_its_terminal_speed_over_zenoh() {
    // The Murota et al. bead (VALIDATION.md P1): 0.3783 m/s by Schiller–Naumann, within 3 %.
    let dir = scratch_dir("zenoh-bead-338");
    let text = bead_scene(&[("diameter = 0.003", "diameter = 0.00338")]);
    let scene = write_scene(&dir, "bead.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let mean = terminal_speed(&dir.join("run/dem"));
    assert!((mean / 0.3783 - 1.0).abs() < 0.03, "terminal speed {mean}");
}

#[test]
fn ctrl_c_stops_both_nodes_cleanly_and_keeps_their_outputs() {
    let dir = scratch_dir("zenoh-ctrl-c");
    let text = bead_scene(&[("duration = 0.6", "duration = 60.0")]);
    let scene = write_scene(&dir, "long.toml", &text);
    let mut launcher = Command::new(workspace_binary("plunge"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("run"))
        .arg("--quiet")
        .env_remove("CARGO")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("plunge starts");
    let t = Instant::now();
    while exchange_lines(&dir.join("run")) < 50 {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // What a terminal's Ctrl-C sends to the launcher.
    let status = Command::new("kill")
        .args(["-INT", &launcher.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let sent = Instant::now();
    let (ok, err) = wait_with_deadline(&mut launcher, Duration::from_secs(15));
    assert!(
        sent.elapsed() < Duration::from_secs(5),
        "stopped after {:?}",
        sent.elapsed()
    );
    assert!(!ok, "an interrupted run is not a success");
    assert!(
        !err.contains("was killed"),
        "a node had to be killed: {err}"
    );
    // Told apart from a failure (issue 14): the launcher says so and exits 130.
    assert!(
        err.contains("plunge: interrupted") && !err.contains("run failed"),
        "{err}"
    );
    assert_eq!(
        launcher.try_wait().ok().flatten().and_then(|s| s.code()),
        Some(130)
    );
    let log = std::fs::read_to_string(dir.join("run/dem/run.log")).expect("run.log");
    assert!(log.contains("stopped: interrupted"), "{log}");
    assert!(csv_rows(&dir.join("run/dem/trajectory.csv")).len() > 100);
    assert!(dir.join("run/fluid/fluid.pvd").is_file());
}
