//! The real `fluid-node` binary on the shipped cavity scene (shortened): ParaView series,
//! centreline CSV, and a refused bad scene.
use plunge_tests::{run_scene, scratch_dir};

#[test]
fn cavity_run_writes_a_paraview_series_and_the_centreline() {
    let dir = scratch_dir("fluid-run");
    let text = std::fs::read_to_string(plunge_launch::scenes_dir().join("fluid_cavity_re100.toml"))
        .expect("shipped scene")
        .replace("duration = 15.0", "duration = 0.5")
        .replace("interval = 1.0", "interval = 0.25");
    let scene = dir.join("cavity.toml");
    std::fs::write(&scene, text).expect("write");
    let out = dir.join("out");
    let res = run_scene("fluid-node", &scene, &out);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let pvd = std::fs::read_to_string(out.join("fluid.pvd")).expect("pvd");
    let files: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    assert_eq!(files.len(), 3, "t = 0, 0.25, 0.5: {pvd}");
    for f in files {
        let vtr = std::fs::read_to_string(out.join(f)).expect("snapshot");
        assert!(vtr.contains("WholeExtent=\"0 64 0 1 0 64\""));
        let start = vtr.find("Name=\"velocity\"").expect("velocity");
        let body = &vtr[start..];
        let values = body
            [body.find('>').expect("tag") + 1..body.find("</DataArray>").expect("end")]
            .lines()
            .filter(|l| !l.trim().is_empty())
            .count();
        assert_eq!(values, 64 * 64);
    }
    let csv = std::fs::read_to_string(out.join("centreline.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 65);
    // The lid drags the top row forward: the highest centreline value is the top cell's.
    let u: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).expect("u").parse().expect("number"))
        .collect();
    assert!(
        u[63] > 0.3 && u.iter().all(|&v| v <= u[63]),
        "{:?}",
        &u[60..]
    );
}

#[test]
fn a_bad_fluid_scene_exits_2_naming_the_key() {
    let dir = scratch_dir("fluid-bad");
    let text = std::fs::read_to_string(plunge_launch::scenes_dir().join("fluid_cavity_re100.toml"))
        .expect("shipped scene")
        .replace("viscosity = 0.01", "viscosity = -0.01");
    let scene = dir.join("bad.toml");
    std::fs::write(&scene, text).expect("write");
    let res = run_scene("fluid-node", &scene, &dir.join("out"));
    assert_eq!(res.status.code(), Some(2));
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(
        err.contains("bad.toml: `fluid.viscosity`: is -0.01; must be a finite number > 0"),
        "{err}"
    );
}

#[test]
fn still_water_over_a_packed_bed_stays_still() {
    let dir = scratch_dir("fluid-still");
    let scene = plunge_launch::scenes_dir().join("fluid_still_water_bed.toml");
    let out = dir.join("out");
    let res = run_scene("fluid-node", &scene, &out);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let last = std::fs::read_to_string(out.join("fluid_00002.vtr")).expect("last snapshot");
    let block = |name: &str| -> Vec<f64> {
        let start = last.find(&format!("Name=\"{name}\"")).expect("array");
        let body = &last[start..];
        body[body.find('>').expect("tag") + 1..body.find("</DataArray>").expect("end")]
            .split_whitespace()
            .map(|v| v.parse().expect("number"))
            .collect()
    };
    assert!(
        block("velocity").iter().all(|&v| v == 0.0),
        "a current appeared"
    );
    let eps = block("void_fraction");
    assert_eq!(
        eps.iter().filter(|&&e| e == 0.4).count(),
        10 * 10 * 5,
        "5 cm of a 20-cell column is 5 layers"
    );
}

#[test]
fn a_ramped_inflow_through_a_porous_column_gives_the_darcy_pressure_drop_in_layers_csv() {
    // Uniform drag D = 50 1/s, inflow ramped 0 → 0.01 m/s over the first 0.5 s, then held:
    // at the end the column carries u = U everywhere and ∂p/∂z = −ρ D U, so the layer
    // means of layers.csv differ by ρ D U Δz between the bottom and the top layer.
    let dir = scratch_dir("fluid-ramp");
    let scene = dir.join("ramp.toml");
    std::fs::write(
        &scene,
        r#"
[fluid]
cells = [2, 2, 20]
size = [0.02, 0.02, 0.2]
viscosity = 1e-4
density = 1000.0
duration = 1.0
dt = 2e-3
drag = 50.0
[fluid.inflow_ramp]
face = "z-"
start = 0.0
end = 0.5
from = [0.0, 0.0, 0.0]
to = [0.0, 0.0, 0.01]
[fluid.boundaries]
"x-" = { kind = "slip" }
"x+" = { kind = "slip" }
"y-" = { kind = "slip" }
"y+" = { kind = "slip" }
"z-" = { kind = "inflow", velocity = [0.0, 0.0, 0.0] }
"z+" = { kind = "outflow" }
[output]
interval = 0.25
"#,
    )
    .expect("scene");
    let o = run_scene("fluid-node", &scene, &dir.join("out"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = plunge_tests::csv_rows(&dir.join("out/layers.csv"));
    let t_end = rows.last().expect("rows")[0];
    let last: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == t_end).collect();
    assert_eq!(last.len(), 20);
    assert!((t_end - 1.0).abs() < 1e-9);
    let drop = last[0][4] - last[19][4];
    let expected = 1000.0 * 50.0 * 0.01 * 19.0 * 0.01;
    assert!(
        (drop / expected - 1.0).abs() < 0.01,
        "Δp = {drop} Pa, ρDUΔz = {expected}"
    );
    // Mid-ramp (t = 0.25 s) the inflow is half of U: the layer speeds say so.
    let mid: Vec<&Vec<f64>> = rows.iter().filter(|r| (r[0] - 0.25).abs() < 1e-9).collect();
    assert!(
        (mid[10][5] / 0.005 - 1.0).abs() < 0.01,
        "u_z mid-ramp {}",
        mid[10][5]
    );
}

/// Issue 14: a fluid-only run ends on its duration: the last step is cut (a 0.01 s run with a
/// fixed step of its own ended at t = 26.04 s after one whole step).
#[test]
fn a_fluid_run_ends_on_its_duration_whatever_its_step() {
    for (duration, steps) in [("0.003", 1), ("0.025", 3)] {
        let dir = scratch_dir("fluid-duration");
        let text = plunge_tests::shipped_scene(
            "fluid_still_water_bed.toml",
            &[("duration = 1.0", &format!("duration = {duration}"))],
        );
        assert!(text.contains("dt = 0.01"), "the scene's fixed step");
        let scene = plunge_tests::write_scene(&dir, "bed.toml", &text);
        let res = run_scene("fluid-node", &scene, &dir.join("out"));
        let err = String::from_utf8_lossy(&res.stderr);
        assert!(res.status.success(), "{err}");
        let want = format!(
            "{steps} steps to t = {:.4} s",
            duration.parse::<f64>().expect("number")
        );
        assert!(err.contains(&want), "expected {want:?} in:\n{err}");
    }
}

/// Issue 14: NaN or infinite values and a zero step in `[fluid]` are refused at load,
/// naming the key (they used to pass and fail inside the node without naming the input).
#[test]
fn non_finite_fluid_values_and_a_zero_step_are_refused_naming_the_key() {
    for (to, key) in [
        ("dt = 0.01\norigin = [nan, 0.0, 0.0]", "fluid.origin"),
        (
            "dt = 0.01\nbody_force = [0.0, 0.0, inf]",
            "fluid.body_force",
        ),
        ("dt = 0.0", "fluid.dt"),
        ("dt = nan", "fluid.dt"),
        // Decision 68: the pressure solve's tolerance within [1e-12, 1e-3].
        (
            "dt = 0.01\npressure_tolerance = 0.1",
            "fluid.pressure_tolerance",
        ),
        (
            "dt = 0.01\npressure_tolerance = 0.0",
            "fluid.pressure_tolerance",
        ),
        (
            "dt = 0.01\npressure_guess = \"linear\"",
            "expected `previous` or `extrapolated`",
        ),
    ] {
        let dir = scratch_dir("fluid-bad-values");
        let text = plunge_tests::shipped_scene("fluid_still_water_bed.toml", &[("dt = 0.01", to)]);
        let scene = plunge_tests::write_scene(&dir, "bed.toml", &text);
        let res = run_scene("fluid-node", &scene, &dir.join("out"));
        let err = String::from_utf8_lossy(&res.stderr);
        assert!(!res.status.success(), "{key}: accepted");
        assert!(
            err.contains(key) && !err.contains("panicked"),
            "{key}: {err}"
        );
    }
}
