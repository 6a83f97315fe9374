//! The real `dem-node` binary: a dry run leaves a ParaView series and CSVs that agree with
//! each other; `check` reports the model and step; bad input exits non-zero naming the
//! file, key and line.
use plunge_tests::{scratch_dir, workspace_binary};
use std::process::Command;

const SMALL: &str = r#"
title = "small dry dump for the CLI test"
[run]
duration = 0.05
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.02, 0.02, 0.05]
walls = ["x-", "x+", "y-", "y+", "z-"]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
restitution = 0.5
[[particles]]
material = "glass"
diameter = 0.003
release = { kind = "box", center = [0.01, 0.01], size = [0.012, 0.012], bottom = 0.01, bulk_volume = 2.0e-6, packing = "fcc" }
[output]
interval = 0.01
trajectory = true
"#;

fn dem_node() -> Command {
    Command::new(workspace_binary("dem-node"))
}

/// Number of values in the `<DataArray ... Name="{name}"...>` block (or the Points block).
fn data_lines(vtu: &str, marker: &str) -> usize {
    let start = vtu
        .find(marker)
        .unwrap_or_else(|| panic!("{marker} missing"));
    // The DataArray tag that holds (or follows) the marker.
    let tag = vtu[..start + marker.len()]
        .rfind("<DataArray")
        .filter(|&t| t >= start.saturating_sub(200));
    let start = tag.unwrap_or_else(|| start + vtu[start..].find("<DataArray").expect("array"));
    let body = &vtu[start..];
    let open = body.find('>').expect("tag end") + 1;
    let close = body.find("</DataArray>").expect("array end");
    body[open..close]
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count()
}

#[test]
fn dry_run_writes_a_consistent_paraview_series_and_csvs() {
    let dir = scratch_dir("cli-run");
    let scene = dir.join("small.toml");
    std::fs::write(&scene, SMALL).expect("write scene");
    let out = dir.join("out");
    let res = dem_node()
        .args([
            "run",
            scene.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
            "--quiet",
        ])
        .output()
        .expect("dem-node runs");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(res.status.success(), "{stderr}");
    assert!(
        stderr.contains("time step: dt = ") && stderr.contains("paper eq. 27"),
        "{stderr}"
    );

    let log = std::fs::read_to_string(out.join("run.log")).expect("run.log");
    let n: usize = log
        .lines()
        .find_map(|l| {
            l.strip_prefix("particle set set0: ")
                .and_then(|r| r.split(' ').next())
                .and_then(|v| v.parse().ok())
        })
        .expect("particle count in log");
    assert!(
        n > 20,
        "fcc box of 2 cm3 holds more than 20 beads of 3 mm: {n}"
    );

    // PVD lists every frame; every frame exists and holds n points with n values per array.
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).expect("pvd");
    let files: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    assert_eq!(files.len(), 6, "t = 0, 0.01 … 0.05: {pvd}");
    for f in &files {
        let vtu = std::fs::read_to_string(out.join(f)).expect("frame exists");
        assert!(vtu.contains(&format!("NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\"")));
        assert_eq!(data_lines(&vtu, "<Points>"), n);
        for name in ["id", "radius", "velocity", "angular_velocity", "force"] {
            assert_eq!(
                data_lines(&vtu, &format!("Name=\"{name}\"")),
                n,
                "{f}: {name}"
            );
        }
    }
    // CSVs: one row per frame; trajectory: one row per particle per step.
    let energy = std::fs::read_to_string(out.join("energy.csv")).expect("energy.csv");
    assert_eq!(energy.lines().count(), 1 + files.len());
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).expect("metrics.csv");
    assert_eq!(metrics.lines().count(), 1 + files.len());
    assert!(metrics.starts_with("t,front_depth,centroid_depth,settling_speed"));
    let steps: usize = std::fs::read_to_string(out.join("counters.txt"))
        .expect("counters")
        .lines()
        .find_map(|l| l.strip_prefix("steps: ").and_then(|v| v.parse().ok()))
        .expect("steps");
    let traj = std::fs::read_to_string(out.join("trajectory.csv")).expect("trajectory.csv");
    assert_eq!(traj.lines().count(), 1 + n * (steps + 1));
    // The beads fell: the last metrics row has a positive front depth and settling speed.
    let last: Vec<f64> = metrics
        .lines()
        .last()
        .expect("row")
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    assert!(last[1] > 0.0 && last[3] > 0.0, "{last:?}");
    // The resolved scene is itself a valid scene.
    let check = dem_node()
        .args([
            "check",
            out.join("scene.resolved.toml").to_str().expect("utf-8"),
        ])
        .output()
        .expect("runs");
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn check_prints_the_model_and_the_step_of_the_shipped_dry_dump() {
    let scene = plunge_launch::scenes_dir().join("dry_dump.toml");
    let res = dem_node()
        .args(["check", scene.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    let out = String::from_utf8_lossy(&res.stdout);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    assert!(out.contains("particle set beads: "), "{out}");
    assert!(out.contains("Hertz contact time t_c"), "{out}");
    assert!(out.contains("tsuji"), "{out}");
}

#[test]
fn a_bad_scene_exits_2_naming_file_key_and_line() {
    let dir = scratch_dir("cli-bad");
    let scene = dir.join("bad.toml");
    std::fs::write(&scene, SMALL.replace("density = 2420.0", "density = 0.0")).expect("write");
    let res = dem_node()
        .args([
            "run",
            scene.to_str().expect("utf-8"),
            "--out",
            dir.join("out").to_str().expect("utf-8"),
        ])
        .output()
        .expect("runs");
    assert_eq!(res.status.code(), Some(2));
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(
        err.contains("bad.toml:13: `materials[0].density`: is 0; must be a finite number > 0"),
        "{err}"
    );
}

#[test]
fn help_lists_the_subcommands() {
    let res = dem_node().arg("--help").output().expect("runs");
    let out = String::from_utf8_lossy(&res.stdout);
    for sub in ["run", "couple", "check", "bench"] {
        assert!(
            out.lines().any(|l| l.trim_start().starts_with(sub)),
            "no line for `{sub}` in:\n{out}"
        );
    }
}

/// `plunge run` pours a poured fill when it checks the scene and hands it to the DEM node
/// (`OUT/poured.toml`, `--fill`; decision 61): the node's outputs are those of `dem-node
/// run` pouring by itself, byte for byte, and a fill poured for other scene text is
/// refused, naming the file.
#[test]
fn plunge_run_hands_its_pour_to_the_dem_node_and_a_foreign_fill_is_refused() {
    let dir = scratch_dir("fill-handed-on");
    let text = SMALL
        .replace("packing = \"fcc\"", "packing = \"poured\"")
        .replace("trajectory = true", "trajectory = false");
    let scene = dir.join("poured.toml");
    std::fs::write(&scene, &text).expect("scene");
    let o = Command::new(workspace_binary("plunge"))
        .args(["run", scene.to_str().expect("utf-8"), "--out"])
        .arg(dir.join("via-plunge"))
        .arg("--quiet")
        .output()
        .expect("plunge runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fill = dir.join("via-plunge/poured.toml");
    assert!(fill.is_file(), "the fill is handed on");
    let o = dem_node()
        .args(["run", scene.to_str().expect("utf-8"), "--quiet", "--out"])
        .arg(dir.join("alone"))
        .output()
        .expect("dem-node runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    plunge_tests::assert_same_outputs(
        &dir.join("alone"),
        &dir.join("via-plunge/dem"),
        &["counters.txt", "run.log"],
    );
    // The same fill for an edited scene: refused before anything runs.
    let edited = dir.join("edited.toml");
    std::fs::write(
        &edited,
        text.replace("seed", "# seed")
            .replace("duration = 0.05", "duration = 0.04"),
    )
    .expect("scene");
    let o = dem_node()
        .args(["run", edited.to_str().expect("utf-8"), "--quiet", "--fill"])
        .arg(&fill)
        .arg("--out")
        .arg(dir.join("edited"))
        .output()
        .expect("dem-node runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("poured.toml") && err.contains("poured for another scene"),
        "{err}"
    );
}
