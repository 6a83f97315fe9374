//! `plunge study cost` on the wet dump, quick and short for CI: every knob's variants run
//! over Zenoh, the table and plot are written, the errors are measured against each knob's
//! finest run, and the contact model returns its restitution coefficient (theory: e = e_n,
//! whatever the step fraction and the modulus, Tsuji's α being set from e_n).
use plunge_tests::{scratch_dir, workspace_binary};

#[test]
fn the_quick_cost_study_measures_every_knob_against_its_finest_setting() {
    let out = scratch_dir("cost-study");
    let scene = plunge_launch::scenes_dir().join("wet_dump.toml");
    let o = std::process::Command::new(workspace_binary("plunge"))
        .args(["study", "cost"])
        .arg(&scene)
        .args(["--quick", "--duration", "0.1", "--out"])
        .arg(&out)
        .env_remove("CARGO")
        .output()
        .expect("plunge runs");
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(out.join("cost.csv")).expect("cost.csv");
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    for knob in [
        "base",
        "dt",
        "E",
        "interval",
        "cells",
        "void fraction",
        "dims",
    ] {
        assert!(
            rows.iter().any(|r| r[0] == knob),
            "no {knob} variant in\n{text}"
        );
    }
    for r in &rows {
        let wall: f64 = r[3].parse().expect("wall");
        let error: f64 = r[7].parse().expect("error");
        assert!(wall > 0.0 && error.is_finite(), "{r:?}");
        if r[2] == "true" {
            assert_eq!(error, 0.0, "a reference has no error against itself: {r:?}");
        }
        if !r[8].is_empty() {
            let e: f64 = r[8].parse().expect("restitution error");
            assert!(e < 0.03, "restitution off by {:.2} % for {r:?}", 100.0 * e);
        }
    }
    let png = std::fs::read(out.join("cost.png")).expect("cost.png");
    assert_eq!(&png[1..4], b"PNG");
    let md = std::fs::read_to_string(out.join("cost.md")).expect("cost.md");
    assert!(md.contains("![error against wall time](cost.png)"));
}
