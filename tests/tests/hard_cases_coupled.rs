//! Hard coupled cases over real Zenoh (two of issue 5's list): each must stay finite, keep
//! its velocity bounded and its momentum ledger balanced, or be refused with a clear message.
use plunge_tests::{
    assert_ok, bead_scene, csv_rows, plunge_run, scratch_dir, shipped_scene, write_scene,
};
use std::path::Path;

/// Every exchange: drag on the particles + momentum given to the fluid = 0 (ledger.csv),
/// within round-off: 1e-12 of Σᵢ|fᵢ| (columns 10-12). Each sum has a few hundred terms, so
/// its round-off is ~1e-14 of Σᵢ|fᵢ| (Higham 2002, §4.2); a resting bed's net drag cancels
/// and is no scale for it. A force lost or counted twice is a whole |fᵢ|, far above 1e-12.
fn assert_ledger_balanced(dem: &Path) {
    for r in csv_rows(&dem.join("ledger.csv")) {
        let drag = (r[2].powi(2) + r[3].powi(2) + r[4].powi(2)).sqrt();
        let magnitude = (r[10].powi(2) + r[11].powi(2) + r[12].powi(2)).sqrt();
        assert!(magnitude >= drag * (1.0 - 1e-9), "Σ|fᵢ| below |Σfᵢ|: {r:?}");
        for a in 0..3 {
            assert!(
                (r[2 + a] + r[5 + a]).abs() <= 1e-12 * magnitude.max(1e-30),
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
    assert_finite_and_bounded(&dir.join("run"), 0.0, 1e-4, 0.4);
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

/// Every energy.csv and metrics.csv value is finite (the plan-view anisotropy of one
/// particle is infinite by definition and left out), and the energy of particles and water
/// never exceeds its start: drag, viscosity and contacts only dissipate, so
/// `KE_p (1 + C_m ρ_f/ρ_p) + PE_p (1 − ρ_f/ρ_p) + elastic + ρ_f KE_f` can only fall (the
/// particles' potential energy net of the water they displace, their added-mass fluid's
/// kinetic energy, and the resolved water's kinetic energy from exchange.csv). 0.1 % of the
/// released energy is allowed for the one-interval lag of the exchange.
fn assert_finite_and_bounded(run: &Path, v0: f64, d: f64, height: f64) {
    assert_finite_and_speed_bounded(run, v0, d, height);
    let (dem, fluid) = (run.join("dem"), run.join("fluid"));
    let (rho_p, rho_f, c_m) = (2420.0, 998.2, 0.5);
    let rows = csv_rows(&dem.join("energy.csv"));
    assert!(rows.len() > 10, "{} energy rows", rows.len());
    let water = csv_rows(&fluid.join("exchange.csv"));
    let water_ke = |t: f64| -> f64 {
        water
            .iter()
            .min_by(|a, b| (a[1] - t).abs().total_cmp(&(b[1] - t).abs()))
            .map_or(0.0, |r| rho_f * r[7])
    };
    // t, kinetic_translation, kinetic_rotation, potential, elastic, dissipated, total, contacts
    let energy = |r: &[f64]| {
        (r[1] + r[2]) * (1.0 + c_m * rho_f / rho_p)
            + r[3] * (1.0 - rho_f / rho_p)
            + r[4]
            + if r[0] > 0.0 { water_ke(r[0]) } else { 0.0 }
    };
    let start = energy(&rows[0]);
    let released = rows
        .iter()
        .map(|r| (rows[0][3] - r[3]).abs())
        .fold(rows[0][1], f64::max);
    for r in &rows {
        assert!(
            r.iter().all(|v| v.is_finite()),
            "non-finite energy row {r:?}"
        );
        let e = energy(r);
        assert!(
            e <= start + 1e-3 * released,
            "energy grew: {e} > {start} (+{}) at t = {}",
            1e-3 * released,
            r[0]
        );
    }
}

/// Every energy, metrics and exchange value is finite (the plan-view anisotropy of one
/// particle is infinite by definition and left out), and nothing moves faster than a
/// particle of diameter `d` thrown at `v0` that fell the whole tank height H: the water's
/// largest speed (exchange.csv) and the particles' rms speed stay under √(v0² + 2 g H).
fn assert_finite_and_speed_bounded(run: &Path, v0: f64, d: f64, height: f64) {
    let (dem, fluid) = (run.join("dem"), run.join("fluid"));
    let bound = (v0 * v0 + 2.0 * 9.81 * height).sqrt() * (1.0 + 1e-9);
    for r in csv_rows(&fluid.join("exchange.csv")) {
        assert!(
            r.iter().all(|v| v.is_finite()),
            "non-finite exchange row {r:?}"
        );
        assert!(
            r[8] < bound,
            "water at {} m/s > {bound} at t = {}",
            r[8],
            r[1]
        );
    }
    // Particle count from the particle volume of the ledger (beads of diameter d).
    let vp = std::f64::consts::PI / 6.0 * d.powi(3);
    let n = csv_rows(&dem.join("ledger.csv"))
        .first()
        .map_or(1.0, |r| (r[8] / vp).round());
    let mass = 2420.0 * vp;
    for r in csv_rows(&dem.join("energy.csv")) {
        assert!(
            r.iter().all(|v| v.is_finite()),
            "non-finite energy row {r:?}"
        );
        let rms = (2.0 * r[1] / (n * mass)).sqrt();
        assert!(
            rms < bound,
            "particles at rms {rms} m/s > {bound} at t = {}",
            r[0]
        );
    }
    let header = std::fs::read_to_string(dem.join("metrics.csv")).expect("metrics.csv");
    let aniso = header
        .lines()
        .next()
        .and_then(|h| h.split(',').position(|c| c == "anisotropy"))
        .expect("anisotropy column");
    for r in csv_rows(&dem.join("metrics.csv")) {
        for (k, v) in r.iter().enumerate() {
            assert!(
                k == aniso || v.is_finite(),
                "non-finite metrics value {k} in {r:?}"
            );
        }
    }
}

/// The water's kinetic energy (exchange.csv) over the second half of a run whose bed has
/// come to rest: it may not grow. Returns (at the half-way point, largest after it, at the
/// end). Issue 11: under the round-1 advection it grew ×20 from 0.24 s to 0.98 s, where the
/// run died; a run this long past that point catches such growth.
fn water_energy_over_last_half(fluid: &Path) -> (f64, f64, f64) {
    let rows = csv_rows(&fluid.join("exchange.csv"));
    let t_end = rows.last().expect("exchange rows")[1];
    let half: Vec<f64> = rows
        .iter()
        .filter(|r| r[1] >= 0.5 * t_end)
        .map(|r| r[7])
        .collect();
    let peak = half.iter().cloned().fold(0.0, f64::max);
    (half[0], peak, *half.last().expect("rows"))
}

/// Particle kinetic energy at the end of the run over the released energy (energy.csv).
fn particle_energy_left(dem: &Path) -> f64 {
    let rows = csv_rows(&dem.join("energy.csv"));
    let released = rows
        .iter()
        .map(|r| (rows[0][3] - r[3]).abs())
        .fold(0.0, f64::max);
    let last = rows.last().expect("energy rows");
    (last[1] + last[2]) / released
}

#[test]
fn a_dense_packed_bed_resting_in_water_stays_at_rest_past_the_old_blow_up() {
    // launch/scenes/hard/dense_bed.toml for 1.5 s: the block collapses and settles by
    // 0.4 s, then rests. Under the round-1 advection the water then spun up and the run died
    // at 0.98 s (issue 11); here the water's energy must fall over the last half.
    let dir = scratch_dir("hard-dense-bed");
    let text = shipped_scene(
        "hard/dense_bed.toml",
        &[("duration = 5.0", "duration = 1.5")],
    );
    let scene = write_scene(&dir, "bed.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let (dem, fluid) = (dir.join("run/dem"), dir.join("run/fluid"));
    // With the divided void fraction this bound failed (water surging to 0.5–0.8 m/s from
    // the ε jumps of whole lattice layers crossing a face); the analytic method is smooth
    // (decision 32, docs/hard-cases.md).
    assert_finite_and_bounded(&dir.join("run"), 0.0, 0.003, 0.096);
    assert_ledger_balanced(&dem);
    let (at_half, peak, end) = water_energy_over_last_half(&fluid);
    assert!(
        peak <= at_half && end < at_half,
        "the water over the resting bed gained energy: {at_half:e} at 0.75 s, peak {peak:e}, end {end:e}"
    );
    let left = particle_energy_left(&dem);
    assert!(
        left < 1e-6,
        "the bed is not at rest: KE/released = {left:e}"
    );
    // The bed is dense: the solid volume the fluid received, over the cells the block spans
    // (20 x 20 x ~2 cm), leaves a void fraction near 0.4 there.
    let ledger = csv_rows(&dem.join("ledger.csv"));
    let last = ledger.last().expect("ledger rows");
    let (vp, from_eps) = (last[8], last[9]);
    assert!(
        (from_eps - vp).abs() <= 1e-9 * vp,
        "no volume clipped: {from_eps} vs {vp}"
    );
    let bed_height = vp / (0.036 * 0.036 * 0.6); // solid fraction ~0.6 once packed
    assert!(
        bed_height > 0.01,
        "a bed over a centimetre deep: {bed_height}"
    );
}

#[test]
fn cells_that_fill_up_are_clipped_reported_and_stay_finite_past_the_old_blow_up() {
    // launch/scenes/hard/full_cells.toml for 1.2 s: cells of 3.2 mm, barely wider than the
    // 3 mm beads (1.2 particle volumes), under a dense FCC block: a cell can hold more solid
    // than 1 − ε_min of its volume. With ε_min raised to 0.3 (so that the dense core,
    // ε ≈ 0.3, reaches it) the DEM node clips ε, reports the clipped volume in the ledger
    // and run.log, and the run stays finite, bounded and momentum-balanced. It died at
    // 0.82 s under the round-1 advection (issue 11).
    let dir = scratch_dir("hard-full-cells");
    let text = shipped_scene(
        "hard/full_cells.toml",
        &[("duration = 5.0", "duration = 1.2")],
    );
    let scene = write_scene(&dir, "full.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let (dem, fluid) = (dir.join("run/dem"), dir.join("run/fluid"));
    assert_finite_and_bounded(&dir.join("run"), 0.0, 0.003, 0.096);
    assert_ledger_balanced(&dem);
    let (at_half, peak, end) = water_energy_over_last_half(&fluid);
    assert!(
        peak <= at_half && end < at_half,
        "the water over the resting bed gained energy: {at_half:e} at 0.6 s, peak {peak:e}, end {end:e}"
    );
    let ledger = csv_rows(&dem.join("ledger.csv"));
    let clipped = ledger.iter().map(|r| r[8] - r[9]).fold(0.0, f64::max);
    assert!(
        clipped > 0.0,
        "the case must actually fill cells: nothing was clipped"
    );
    let log = std::fs::read_to_string(dem.join("run.log")).expect("run.log");
    assert!(log.contains("largest clipped solid volume"), "{log}");

    // Centre-in-cell counting in such cells jumps ε by a third per crossing; it drove the
    // fluid past its Courant limit when allowed, so it is refused before a node starts.
    let text = shipped_scene(
        "hard/full_cells.toml",
        &[
            (
                r#"void_fraction = { method = "analytic" }"#,
                r#"void_fraction = { method = "centre_in_cell" }"#,
            ),
            ("\nmin_void_fraction = 0.3", ""),
        ],
    );
    let scene = write_scene(&dir, "centre.toml", &text);
    let o = plunge_run(&scene, &dir.join("centre"));
    assert_eq!(o.status.code(), Some(2), "refused as bad input");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("centre_in_cell") && err.contains("under 3 particle volumes"),
        "{err}"
    );
    assert!(!dir.join("centre/dem").exists(), "no node was started");
}

#[test]
fn stiff_real_glass_hitting_the_floor_fast_in_water_rebounds_stably() {
    // Real soda-lime glass, E = 6.3e10 Pa, thrown down at 2 m/s from 1 cm above the floor
    // through water: the step comes from the Hertz contact time at the expected impact speed
    // (initial speed + free fall), so the stiff contact is resolved and the bead rebounds.
    let dir = scratch_dir("hard-stiff-glass");
    let text = shipped_scene("hard/stiff_glass.toml", &[]);
    let scene = write_scene(&dir, "stiff.toml", &text);
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    let dem = dir.join("run/dem");
    assert_finite_and_bounded(&dir.join("run"), 2.0, 0.003, 0.096);
    assert_ledger_balanced(&dem);
    let v: Vec<(f64, f64)> = csv_rows(&dem.join("trajectory.csv"))
        .iter()
        .map(|r| (r[0], r[7]))
        .collect();
    assert!(v
        .iter()
        .all(|(_, w)| w.is_finite() && w.abs() <= 2.0 + 9.81 * 0.03));
    let up = v.iter().map(|(_, w)| *w).fold(f64::MIN, f64::max);
    // It lands at about 2 m/s (water slows it a little over 1 cm) and leaves at e_n of that
    // at most (drag and added mass take some): a rebound that is real and not amplified.
    assert!(up > 0.5 && up < 0.9 * 2.05, "rebound speed {up} m/s");
}
