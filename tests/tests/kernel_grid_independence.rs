//! Issue 13, item 1: with the exchange kernel held fixed, the cloud does not depend on the
//! fluid grid. The paper's 3 cm box release (`launch/scenes/paper/box30_v16.2.toml`, 287
//! beads of 3 mm) with `kernel = { sigma = 0.003 }` and the default drag, run for 0.5 s on
//! cells of 9, 7.5 and 6 mm: the mean settling speed over 0.3–0.5 s, the front depth and
//! the spread at 0.5 s agree within 3 % on every pair of grids. The same release with the
//! cell-based exchange drifted by 8 % between 9 and 4.5 mm cells (issue 13).
use plunge_tests::{assert_ok, csv_table, plunge_run, scratch_dir, shipped_scene, write_scene};

struct Cloud {
    speed: f64,
    front: f64,
    spread: f64,
}

fn run(cells: &str, tag: &str) -> Cloud {
    let dir = scratch_dir(&format!("kernel-grid-{tag}"));
    let text = shipped_scene(
        "paper/box30_v16.2.toml",
        &[
            ("duration = 0.8", "duration = 0.5"),
            ("cells = [20, 20, 33]", cells),
            ("drag = \"di_felice\"", "drag = \"standard_ergun\""),
            (
                "void_fraction = { method = \"analytic\" }",
                "kernel = { sigma = 0.003 }",
            ),
            ("vtu = true", "vtu = false"),
        ],
    );
    let scene = write_scene(&dir, "box30.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let m = csv_table(&dir.join("run/dem/metrics.csv"));
    let (t, v) = (&m["t"], &m["settling_speed"]);
    let window: Vec<f64> = t
        .iter()
        .zip(v)
        .filter(|(t, _)| **t >= 0.3 - 1e-9)
        .map(|(_, v)| *v)
        .collect();
    assert!(window.len() >= 10, "{} rows in 0.3–0.5 s", window.len());
    let last = t.len() - 1;
    assert!((t[last] - 0.5).abs() < 1e-3, "ran to {}", t[last]);
    Cloud {
        speed: window.iter().sum::<f64>() / window.len() as f64,
        front: m["front_depth"][last],
        spread: m["spread_x"][last],
    }
}

#[test]
fn the_cloud_is_the_same_on_three_grids_with_the_kernel_fixed() {
    let clouds = [
        ("9 mm", run("cells = [20, 20, 33]", "9")),
        ("7.5 mm", run("cells = [24, 24, 40]", "7.5")),
        ("6 mm", run("cells = [30, 30, 50]", "6")),
    ];
    for (name, c) in &clouds {
        eprintln!(
            "{name}: settling {:.4} m/s, front {:.4} m, spread {:.4} m",
            c.speed, c.front, c.spread
        );
    }
    for (i, (a, ca)) in clouds.iter().enumerate() {
        for (b, cb) in &clouds[i + 1..] {
            for (what, x, y) in [
                ("settling speed", ca.speed, cb.speed),
                ("front depth", ca.front, cb.front),
                ("spread", ca.spread, cb.spread),
            ] {
                assert!(
                    (x / y - 1.0).abs() < 0.03,
                    "{what}: {x:.4} on {a} cells, {y:.4} on {b} cells"
                );
            }
        }
    }
    // A cloud, not a trickle: it moves at the order of its beads' speed (0.35 m/s).
    assert!(clouds[2].1.speed > 0.25, "{:.4} m/s", clouds[2].1.speed);
}
