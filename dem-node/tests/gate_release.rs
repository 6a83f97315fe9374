//! A box container that opens as a gate at a set speed (issue 13, item 3; `container.rs`):
//! its floor slides out towards `direction` and the opening grows from the other side.
//!
//! - Exact: frictionless beads in a row on the floor are not dragged by it, so bead i starts
//!   its free fall when the floor's trailing edge passes under its centre, at
//!   `t_i = (x_i − x_lo) / v`, and is 1 mm lower `√(2 · 1 mm / g)` = 14.3 ms later.
//! - A filled box with friction: beads leave only through the opening (the fraction below
//!   the floor never exceeds the fraction of the floor opened), the flow follows the
//!   opening, and all are out once it spans the box and the last has fallen.
use dem_node::scene::LoadedScene;
use dem_node::world::DemWorld;

fn scene(release: &str, friction: f64, duration: f64) -> String {
    format!(
        r#"
[run]
duration = {duration}
seed = 3
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.2]
walls = ["x-", "x+", "y-", "y+", "z-"]
[timestep]
fraction = 0.1
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
friction = {friction}
restitution = 0.3
[[particles]]
material = "glass"
diameter = 0.003
release = {release}
"#
    )
}

fn build(text: &str) -> DemWorld {
    LoadedScene::from_str(text, "gate.toml")
        .expect("valid scene")
        .build()
        .expect("builds")
        .0
}

#[test]
fn frictionless_beads_fall_when_the_floor_edge_passes_under_them() {
    let (v, x_lo, bottom) = (0.05, 0.04, 0.1);
    let release = format!(
        "{{ kind = \"box\", center = [0.05, 0.05], size = [0.02, 0.004], bottom = {bottom}, \
         bulk_volume = 2.4e-7, packing = \"cubic\", gate = {{ speed = {v}, direction = \"x+\" }} }}"
    );
    let mut w = build(&scene(&release, 0.0, 0.5));
    let n = w.particles.len();
    assert!(n >= 5, "a row of beads: {n}");
    assert!(
        w.particles
            .x
            .iter()
            .all(|x| (x.z - w.particles.x[0].z).abs() < 1e-9),
        "one layer"
    );
    let x0: Vec<f64> = w.particles.x.iter().map(|x| x.x).collect();
    let g: f64 = 9.81;
    // Rest height: on the floor (the lattice gap settles within a few ms).
    w.run_steps((0.02 / w.dt) as u64).expect("settles");
    let rest: Vec<f64> = w.particles.x.iter().map(|x| x.z).collect();
    for (i, z) in rest.iter().enumerate() {
        assert!(
            (z - (bottom + 0.0015)).abs() < 2e-5,
            "bead {i} rests on the gate: {z}"
        );
    }
    let mut dropped = vec![f64::NAN; n];
    while w.time < 0.45 {
        w.step().expect("steps");
        for i in 0..n {
            if dropped[i].is_nan() && w.particles.x[i].z < rest[i] - 1e-3 {
                dropped[i] = w.time;
            }
        }
    }
    let fall = (2.0 * 1e-3 / g).sqrt();
    for i in 0..n {
        let opens = (x0[i] - x_lo) / v;
        let want = opens + fall;
        // Frictionless: no bead moved along x while it rode the floor.
        assert!(
            dropped[i].is_finite() && (dropped[i] - want).abs() < 2e-3,
            "bead {i} at x = {:.4} m: 1 mm down at {:.4} s, expected {want:.4} s (opens {opens:.4} s)",
            x0[i],
            dropped[i]
        );
    }
}

#[test]
fn a_filled_box_empties_through_the_opening_only_and_completely() {
    let (v, width, bottom) = (0.1, 0.02, 0.1);
    let release = format!(
        "{{ kind = \"box\", center = [0.05, 0.05], size = [{width}, {width}], bottom = {bottom}, \
         bulk_volume = 7.2e-6, packing = \"cubic\", gate = {{ speed = {v} }} }}"
    );
    let mut w = build(&scene(&release, 0.3, 0.5));
    let n = w.particles.len();
    assert!(n > 50, "{n} beads");
    let open_time = width / v;
    let mut history = Vec::new();
    let mut worst = f64::NEG_INFINITY;
    while w.time < open_time + 0.15 {
        w.run_steps((0.005 / w.dt) as u64).expect("steps");
        let out = w
            .particles
            .x
            .iter()
            .filter(|x| x.z < bottom - 0.0015)
            .count() as f64
            / n as f64;
        let opened = (w.time * v / width).min(1.0);
        worst = worst.max(out - opened);
        history.push((w.time, out, opened));
    }
    // Through the opening only: a bead below the floor fell through the part already open
    // (it falls at most the run of a bead diameter across the opening's edge).
    assert!(
        worst <= 0.05,
        "more out than opened by {worst:.3}: {history:?}"
    );
    // The flow follows the opening: some out at half the opening time, not most (the
    // floor's friction carries the bottom layer along towards x+ for a while, so the first
    // beads fall later than the frictionless row's).
    let at = |t: f64| {
        history
            .iter()
            .find(|(s, _, _)| *s >= t)
            .map_or(0.0, |(_, out, _)| *out)
    };
    assert!(at(0.5 * open_time) > 0.05, "{history:?}");
    assert!(at(0.5 * open_time) < 0.5, "{history:?}");
    // And completely, once open and the last beads have fallen a diameter.
    let last = history.last().map_or(0.0, |h| h.1);
    assert_eq!(last, 1.0, "{history:?}");
    // The gate and the box's sides are walls of the run with their loads.
    let (loads, _) = w.walls.summed_loads();
    let names: Vec<&str> = loads.iter().map(|l| l.name).collect();
    for want in ["box x-", "box x+", "box y-", "box y+", "gate"] {
        assert!(names.contains(&want), "{names:?}");
    }
}

#[test]
fn a_gate_that_cannot_open_is_refused_naming_the_key() {
    for (gate, says) in [
        ("{ speed = 0.0 }", "gate.speed is 0"),
        (
            "{ speed = 0.1, direction = \"z-\" }",
            "gate.direction is \"z-\"",
        ),
        ("{ speed = 0.1, width = 2 }", "width"),
    ] {
        let release = format!(
            "{{ kind = \"box\", center = [0.05, 0.05], size = [0.02, 0.02], bottom = 0.1, \
             bulk_volume = 2.4e-6, gate = {gate} }}"
        );
        let e = LoadedScene::from_str(&scene(&release, 0.3, 0.1), "gate.toml")
            .and_then(|s| s.build().map(|_| ()))
            .expect_err("refused");
        let text = e.to_string();
        assert!(text.contains("gate.toml") && text.contains(says), "{text}");
    }
}
