//! Issue 13: the paper's 3 cm box release as shipped (`launch/scenes/paper/box30_v16.2.toml`:
//! 638 beads of 3 mm poured into the container, `standard_ergun` drag, the exchange kernel
//! σ = 3 mm), run for 0.5 s on cells of 7.5 (as shipped), 6 and 5 mm.
//!
//! - Item 1, grid independence: the mean settling speed over 0.3–0.5 s, the front depth and
//!   the cloud's width at 0.5 s (the standard deviation of the beads' x and y: the extent
//!   `spread_x` rests on the outermost one or two beads and is printed, not asserted; it
//!   agreed within 3.2 %) agree within 3 % on every pair of grids (the cell-based exchange
//!   drifted by 8 % between 9 and 4.5 mm cells; with the kernel, 9 mm cells = 3σ still put
//!   the poured cloud's spread 6 % off, hence 2.5σ as the widest cell `plunge check` takes
//!   without a warning).
//! - Item 4, the porous block: the packed fill first falls as one body. Its acceleration
//!   over the first 0.04 s is that of a body of the block's mean density with the added
//!   mass of its own volume, `a_b = φ(ρ_p − ρ)g / (φρ_p + (1−φ)ρ + C_m ρ)` with C_m = 0.5
//!   (docs/cloud-physics.md §6), within 15 % (C_m of a cube-like block is uncertain by
//!   about that much), and well below a lone bead's 4.78 m/s² (the beads do not fall
//!   through their pore water). The cloud's front then runs ahead of a lone bead's standard
//!   terminal speed (0.3455 m/s) over 0.2–0.5 s.
use plunge_tests::{assert_ok, csv_table, plunge_run, scratch_dir, shipped_scene, write_scene};

struct Cloud {
    speed: f64,
    front: f64,
    spread: f64,
    width_x: f64,
    width_y: f64,
    /// Mean settling speed at 0.04 s over 0.04 s: the block's early acceleration.
    early_acceleration: f64,
    /// Front descent over 0.2–0.5 s per second.
    front_speed: f64,
    packing: f64,
}

fn run(cells: &str, tag: &str) -> Cloud {
    let dir = scratch_dir(&format!("kernel-grid-{tag}"));
    let text = shipped_scene(
        "paper/box30_v16.2.toml",
        &[
            ("duration = 0.8", "duration = 0.5"),
            ("cells = [24, 24, 40]", cells),
            ("vtu = true", "vtu = false"),
        ],
    );
    assert!(text.contains("kernel = { sigma = 0.003 }") && text.contains("packing = \"poured\""));
    let scene = write_scene(&dir, "box30.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let m = csv_table(&dir.join("run/dem/metrics.csv"));
    let (t, v, front) = (&m["t"], &m["settling_speed"], &m["front_depth"]);
    // The frame nearest `time` (frames fall on whole DEM steps).
    let at = |time: f64| {
        (0..t.len())
            .min_by(|&a, &b| (t[a] - time).abs().total_cmp(&(t[b] - time).abs()))
            .unwrap_or_else(|| panic!("no frames"))
    };
    let window: Vec<f64> = (at(0.3)..t.len()).map(|k| v[k]).collect();
    assert!(window.len() >= 10, "{} rows in 0.3–0.5 s", window.len());
    let last = t.len() - 1;
    assert!((t[last] - 0.5).abs() < 1e-3, "ran to {}", t[last]);
    let (k04, k20) = (at(0.04), at(0.2));
    let log = std::fs::read_to_string(dir.join("run/dem/run.log")).expect("run.log");
    let packing: f64 = log
        .split("packing ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .expect("the poured fill's packing in run.log");
    Cloud {
        speed: window.iter().sum::<f64>() / window.len() as f64,
        front: front[last],
        spread: m["spread_x"][last],
        width_x: m["std_x"][last],
        width_y: m["std_y"][last],
        early_acceleration: v[k04] / t[k04],
        front_speed: (front[last] - front[k20]) / (t[last] - t[k20]),
        packing,
    }
}

#[test]
fn the_poured_cloud_is_the_same_on_three_grids_and_starts_as_a_porous_body() {
    let clouds = [
        ("7.5 mm", run("cells = [24, 24, 40]", "7.5")),
        ("6 mm", run("cells = [30, 30, 50]", "6")),
        ("5 mm", run("cells = [36, 36, 60]", "5")),
    ];
    for (name, c) in &clouds {
        eprintln!(
            "{name}: settling {:.4} m/s, front {:.4} m, width {:.4} / {:.4} m (extent {:.4} m), early acceleration {:.3} m/s², front speed {:.4} m/s",
            c.speed, c.front, c.width_x, c.width_y, c.spread, c.early_acceleration, c.front_speed
        );
    }
    for (i, (a, ca)) in clouds.iter().enumerate() {
        for (b, cb) in &clouds[i + 1..] {
            for (what, x, y) in [
                ("settling speed", ca.speed, cb.speed),
                ("front depth", ca.front, cb.front),
                ("width in x", ca.width_x, cb.width_x),
                ("width in y", ca.width_y, cb.width_y),
            ] {
                assert!(
                    (x / y - 1.0).abs() < 0.03,
                    "{what}: {x:.4} on {a} cells, {y:.4} on {b} cells"
                );
            }
        }
    }
    // The porous block (item 4), on every grid.
    let (rho_p, rho, g, cm) = (2420.0, 998.2, 9.81, 0.5);
    for (name, c) in &clouds {
        let phi = c.packing;
        let body = phi * (rho_p - rho) * g / (phi * rho_p + (1.0 - phi) * rho + cm * rho);
        let bead = (rho_p - rho) * g / (rho_p + cm * rho);
        assert!(
            (c.early_acceleration / body - 1.0).abs() < 0.15,
            "{name}: early acceleration {:.3} m/s², a body of packing {phi:.3}: {body:.3}",
            c.early_acceleration
        );
        assert!(
            c.early_acceleration < 0.8 * bead,
            "{name}: {:.3} vs a bead's {bead:.3}",
            c.early_acceleration
        );
        assert!(
            c.front_speed > 0.3455,
            "{name}: front speed {:.4} m/s, a lone bead's 0.3455",
            c.front_speed
        );
    }
}
