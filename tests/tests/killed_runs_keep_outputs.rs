//! Issue 14: a DEM node killed with SIGKILL keeps the CSV rows of the run so far (they were
//! held in an 8 KiB buffer that was never flushed: a kill at t = 0.30 s of the wet dump left
//! headers only). The dry dump, made 100 times longer, runs for 3 s of wall time and is
//! killed; its energy and
//! metrics series must then hold every frame up to at most `FLUSH_EVERY` before the kill,
//! and at least the frames the VTU series shows.
use plunge_tests::{bead_scene, scratch_dir, shipped_scene, workspace_binary, write_scene};
use std::time::Duration;

#[test]
fn a_killed_dem_node_keeps_its_csv_rows() {
    let dir = scratch_dir("killed-dem");
    let out = dir.join("run");
    let text = shipped_scene("dry_dump.toml", &[("duration = 0.6", "duration = 60.0")]);
    let scene = write_scene(&dir, "dry.toml", &text);
    let mut child = std::process::Command::new(workspace_binary("dem-node"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("dem-node starts");
    std::thread::sleep(Duration::from_secs(3));
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("reaped");
    assert!(
        !status.success(),
        "the run should not have finished in 3 s: {status}"
    );
    // Frames on disk: VTU files are written whole, one per frame.
    let vtu = std::fs::read_dir(&out)
        .expect("outputs")
        .filter(|e| {
            e.as_ref()
                .map(|e| e.file_name().to_string_lossy().ends_with(".vtu"))
                .unwrap_or(false)
        })
        .count();
    assert!(vtu >= 3, "only {vtu} frames in 3 s");
    for name in ["energy.csv", "metrics.csv"] {
        let text = std::fs::read_to_string(out.join(name)).expect("csv");
        let rows = text.lines().count() - 1;
        // One row per frame; the frames of the last FLUSH_EVERY (0.25 s of the 3 s) may still
        // have been in memory at the kill.
        let in_memory = (vtu as f64 / 3.0 * 0.25).ceil() as usize + 2;
        assert!(
            rows + in_memory >= vtu && rows > 0,
            "{name}: {rows} rows on disk for {vtu} frames (up to {in_memory} may be lost)"
        );
        // Whole rows, but for the last line a kill may have cut.
        let lines: Vec<&str> = text.lines().collect();
        for l in &lines[1..lines.len().saturating_sub(1)] {
            assert!(
                l.split(',').all(|v| v.trim().parse::<f64>().is_ok()),
                "{name}: a torn row {l:?}"
            );
        }
    }
}

/// Issue 14: a second run into the same `--out` leaves no frames of the first behind (a
/// 0.05 s run and then a 0.01 s one left 11 VTU files while the PVD listed 3).
#[test]
fn a_second_run_into_the_same_folder_keeps_no_stale_frames() {
    let dir = scratch_dir("rerun-same-out");
    let out = dir.join("run");
    let run = |duration: &str| {
        let text = shipped_scene(
            "dry_dump.toml",
            &[("duration = 0.6", &format!("duration = {duration}"))],
        );
        let scene = write_scene(&dir, "dry.toml", &text);
        let o = std::process::Command::new(workspace_binary("dem-node"))
            .arg("run")
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("dem-node runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let frames = || {
        std::fs::read_dir(&out)
            .expect("outputs")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".vtu"))
            .count()
    };
    run("0.05");
    let first = frames();
    run("0.01");
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).expect("pvd");
    let listed = pvd.matches("<DataSet").count();
    assert!(
        first > listed,
        "the first run wrote more frames ({first}) than the second lists"
    );
    assert_eq!(frames(), listed, "frames on disk vs frames in the PVD");
}

/// Issue 14: when the launcher dies, the nodes lose the read ends of their stdout and stderr.
/// The DEM node used to panic on the broken pipe ("failed printing to stdout", exit 101),
/// leaving no stop line in run.log and no counters.txt. Now it finishes the run without its
/// launcher and closes its logs.
#[test]
fn the_nodes_survive_a_dead_launcher_and_close_their_logs() {
    let dir = scratch_dir("dead-launcher");
    let out = dir.join("run");
    let text = bead_scene(&[("duration = 0.6", "duration = 2.0")]);
    let scene = write_scene(&dir, "bead.toml", &text);
    let mut launcher = std::process::Command::new(workspace_binary("plunge"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .env_remove("CARGO")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("plunge starts");
    // Kill the launcher once the coupled run is under way (progress lines are flowing).
    let log = out.join("dem/run.log");
    let started = std::time::Instant::now();
    while !std::fs::read_to_string(&log).is_ok_and(|l| l.contains("coupling:")) {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(700));
    launcher.kill().expect("SIGKILL the launcher");
    let _ = launcher.wait();
    // The DEM node goes on alone: its last lines must come.
    let counters = out.join("dem/counters.txt");
    while !counters.exists() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the DEM node never closed its run (counters.txt missing); run.log:\n{}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(300));
    let text = std::fs::read_to_string(&log).expect("run.log");
    let last = text.lines().last().unwrap_or_default();
    assert!(
        last == "finished" || last.starts_with("stopped:"),
        "run.log ends with {last:?}"
    );
}

/// Issue 14: without a terminal (scripts, CI) `plunge run` used to say only "the dem node
/// ended with exit status: 1"; the reason was in launch.log alone. A bead with no floor
/// under it leaves the domain: the DEM node's error line must reach the launcher's stderr.
#[test]
fn a_nodes_error_reaches_the_launchers_stderr_without_a_terminal() {
    let dir = scratch_dir("node-error-stderr");
    // Released 5 cm above the open bottom: out of the box after about 0.3 s.
    let text = bead_scene(&[
        (
            "walls = [\"x-\", \"x+\", \"y-\", \"y+\", \"z-\"]",
            "walls = [\"x-\", \"x+\", \"y-\", \"y+\"]",
        ),
        (
            "positions = [[0.04, 0.04, 0.35]]",
            "positions = [[0.04, 0.04, 0.05]]",
        ),
    ]);
    let scene = write_scene(&dir, "bead.toml", &text);
    let o = std::process::Command::new(workspace_binary("plunge"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("run"))
        .env_remove("CARGO")
        .output()
        .expect("plunge runs");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "the bead should have left the domain:\n{stderr}"
    );
    assert!(
        stderr.contains("[dem]") && stderr.contains("left the domain"),
        "the reason is not on stderr:\n{stderr}"
    );
}

/// Issue 14: absurd sizes are refused by `plunge check` (and so by `plunge run`) from an
/// estimate, before anything is allocated, naming the key, the estimate and the limit (a
/// lattice of 1000³ particles or `fluid.cells` of 1000³ used to exceed 4 GB in seconds; 1e6³
/// aborted with a backtrace).
#[test]
fn absurd_sizes_are_refused_before_anything_is_allocated() {
    let dir = scratch_dir("absurd-sizes");
    for (tag, edit, key) in [
        (
            "lattice",
            (
                "release = { kind = \"list\", positions = [[0.04, 0.04, 0.35]] }",
                "release = { kind = \"lattice\", origin = [0.01, 0.01, 0.01], counts = [1000000, 1000000, 1000000], spacing = 0.004 }",
            ),
            "run.max_memory_gib",
        ),
        (
            "fluid",
            ("cells = [8, 8, 40]", "cells = [1000, 1000, 1000]"),
            "fluid.max_memory_gib",
        ),
    ] {
        let scene = write_scene(&dir, &format!("{tag}.toml"), &bead_scene(&[edit]));
        let t = std::time::Instant::now();
        let o = std::process::Command::new(workspace_binary("plunge"))
            .arg("check")
            .arg(&scene)
            .env_remove("CARGO")
            .output()
            .expect("plunge runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{tag}: accepted");
        assert!(t.elapsed() < Duration::from_secs(10), "{tag}: took {:?}", t.elapsed());
        assert!(!err.contains("panicked"), "{tag}: {err}");
        assert!(err.contains(key) && err.contains("GiB"), "{tag}: {err}");
    }
}
