//! Hard coupled cases over real Zenoh (two of issue 5's list): each must stay finite, keep
//! its velocity bounded and its momentum ledger balanced, or be refused with a clear message.
use plunge_tests::{assert_ok, bead_scene, csv_rows, plunge_run, scratch_dir, write_scene};
use std::path::Path;

/// Every exchange: drag on the particles + momentum given to the fluid = 0 (ledger.csv).
fn assert_ledger_balanced(dem: &Path) {
    for r in csv_rows(&dem.join("ledger.csv")) {
        let drag = (r[2].powi(2) + r[3].powi(2) + r[4].powi(2)).sqrt();
        for a in 0..3 {
            assert!(
                (r[2 + a] + r[5 + a]).abs() <= 1e-12 * drag.max(1e-30),
                "row {r:?}"
            );
        }
    }
}

/// (t, vz) of the one particle; all finite, and never faster than free fall.
fn checked_velocities(dem: &Path) -> Vec<(f64, f64)> {
    let v: Vec<(f64, f64)> = csv_rows(&dem.join("trajectory.csv"))
        .iter()
        .map(|r| (r[0], r[7]))
        .collect();
    for (t, w) in &v {
        assert!(w.is_finite(), "non-finite velocity at t = {t}");
        assert!(
            w.abs() <= 9.81 * t + 1e-9,
            "faster than free fall at t = {t}: {w}"
        );
    }
    v
}

/// Schiller–Naumann terminal speed of a glass sphere of diameter `d` in water (bisection).
fn schiller_naumann_terminal(d: f64) -> f64 {
    let (rho_p, rho, mu) = (2420.0, 998.2, 1.0016e-3);
    let weight = (rho_p - rho) * 9.81 * std::f64::consts::PI / 6.0 * d.powi(3);
    let drag = |v: f64| {
        let re = rho * v * d / mu;
        3.0 * std::f64::consts::PI * mu * d * v * (1.0 + 0.15 * re.powf(0.687))
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if drag(m) > weight {
            hi = m;
        } else {
            lo = m;
        }
    }
    lo
}

#[test]
fn a_particle_larger_than_a_fluid_cell_is_refused_naming_both_sizes() {
    // A 1.5 cm bead in 1 cm cells: its void fraction cannot be represented (the cell of its
    // centre would be more than full) and its pressure force turns unphysical (it outran
    // free fall when this was allowed), so `plunge run` refuses it before starting a node.
    let dir = scratch_dir("hard-big-particle");
    let text = bead_scene(&[
        ("diameter = 0.003", "diameter = 0.015"),
        ("duration = 0.6", "duration = 0.3"),
    ]);
    let scene = write_scene(&dir, "big.toml", &text);
    let o = plunge_run(&scene, &dir.join("run"));
    assert_eq!(o.status.code(), Some(2), "refused as bad input");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("particles of up to 1.5000e-2 m are wider than the fluid cells (1.0000e-2 m)"),
        "{err}"
    );
    assert!(!dir.join("run/dem").exists(), "no node was started");
}

#[test]
fn a_small_particle_with_a_coupling_interval_far_above_its_relaxation_time_is_stable() {
    // d = 0.1 mm glass in water: τ_p = ρ_p d²/(18 μ) = 1.3 ms; 200 DEM steps of 0.1 ms per
    // exchange: the interval is 15 τ_p. Drag is implicit and re-evaluated every DEM step, so
    // the bead still reaches its Schiller–Naumann terminal speed (within 3 %).
    let dir = scratch_dir("hard-small-particle");
    let text = bead_scene(&[
        ("diameter = 0.003", "diameter = 0.0001"),
        ("substeps = 20 ", "substeps = 200 "),
    ]);
    let scene = write_scene(&dir, "small.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let dem = dir.join("run/dem");
    let v = checked_velocities(&dem);
    let tail: Vec<f64> = v
        .iter()
        .filter(|(t, _)| *t > 0.3)
        .map(|(_, w)| -w)
        .collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let expected = schiller_naumann_terminal(1e-4);
    assert!(
        (mean / expected - 1.0).abs() < 0.03,
        "terminal {mean} m/s, expected {expected}"
    );
    assert_ledger_balanced(&dem);
}
