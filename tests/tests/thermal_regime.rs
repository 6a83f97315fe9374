//! Issue 13, item 4, the thermal limit: a cloud of fine beads (cloud number ≪ 1) is a
//! turbulent thermal (Bush, Thurber & Blanchette 2003, JFM 489:29: it "evolves in a manner
//! consistent with a classical fluid thermal" until it slows to its beads' own speed).
//!
//! The scene is the shipped `launch/scenes/thermal_fine_beads.toml`: the 3 cm box of the
//! paper's studies 1 and 2 with the same buoyancy, but of 0.25 mm glass beads (w_s = 0.030
//! m/s; N_c = w_s L/√B = 0.08) as 638 coarse-grained parcels of 3 mm (1.1·10⁶ beads), on its
//! 6 mm cells, run 1.2 s (the centroid passes 0.23 m; the floor is at 0.30 m). Over
//! centroid depths 0.09–0.21 m (past three source widths, before the floor and the walls
//! confine it; `plunge_launch::study::thermal`, docs/cloud-physics.md §9):
//! - the cloud is far faster than its beads: its peak mean speed exceeds 5 w_s and it is
//!   still above 3 w_s at 0.21 m (a swarm of beads would move at w_s; measured 9.5 and
//!   5.7 w_s). Bush's fall-out depth for these beads (general law, Re_p = w_s a/ν = 3.7),
//!   Z_f = 11 (√B/(w_s a))^0.83 a ≈ 1.1 m, lies beyond the tank;
//! - its radius grows linearly with depth (R² ≥ 0.95) with an entrainment coefficient α in
//!   the band of turbulent thermals, 0.2–0.3 (Scorer 1957: α ≈ 0.25; the note's A7), widened
//!   by 0.05 on each side for the radius' definition (the particles' second moments) and for
//!   the grid-to-grid scatter of α measured by `plunge study thermal` (0.22–0.26);
//! - its water slows as a thermal's: w − w_s ∝ (z − z₀)ⁿ with n within 0.4 of −1 (measured
//!   −0.71 … −0.97 on 7.5, 6 and 5 mm cells), and `(w − w_s)(z − z₀)/√B` is within 30 % of
//!   the integral model's C(α) for the α measured (measured +6 … +27 % on the three grids).
//!
//! The control is the shipped box itself (3 mm beads, N_c = 0.92): the same parcels, the
//! same pour and contacts, only the beads' drag differs. It is a swarm: its speed stays
//! within 1.1 w_s of its beads' (0.3455 m/s) and does not decay (n > −0.2; measured +0.06).
use plunge_launch::study::series::Table;
use plunge_launch::study::thermal::{
    fit, particle_count, sqrt_buoyancy, thermal_constant, CloudScene, ThermalFit, WINDOW,
};
use plunge_tests::{assert_ok, plunge_run, scratch_dir, shipped_scene, write_scene};

/// Run a shipped scene with `edits`; its scales, particle count and thermal fit.
fn run(scene: &str, edits: &[(&str, &str)], tag: &str) -> (CloudScene, usize, ThermalFit) {
    let dir = scratch_dir(&format!("thermal-{tag}"));
    let text = shipped_scene(scene, edits);
    let path = write_scene(&dir, "scene.toml", &text);
    assert_ok(&plunge_run(&path, &dir.join("run")));
    let scales = CloudScene::read(&path).expect("scene");
    let n = particle_count(&dir.join("run")).expect("count");
    let sqrt_b = sqrt_buoyancy(n, scales.sphere, scales.density, scales.fluid_density);
    let metrics = Table::read(&dir.join("run/dem/metrics.csv")).expect("metrics");
    let f = fit(&metrics, WINDOW, sqrt_b, scales.w_s).expect("fit");
    println!(
        "{tag}: {n} spheres of {:.2} mm, beads of {:.3} mm (w_s = {:.4} m/s), √B = {sqrt_b:.5} m²/s; \
         peak {:.4} m/s = {:.1} w_s, end of window {:.1} w_s; α = {:.4} (R² {:.4}, z₀ = {:.4} m, \
         {} frames); C = {:.3} ± {:.0} %, C_f = {:.3} ± {:.0} % (model {:.3})",
        scales.sphere * 1e3,
        scales.bead * 1e3,
        scales.w_s,
        f.peak_speed,
        f.peak_speed / scales.w_s,
        f.end_speed / scales.w_s,
        f.alpha,
        f.r_squared,
        f.origin,
        f.frames(),
        f.c_mean(false),
        100.0 * f.c_spread(false),
        f.c_mean(true),
        100.0 * f.c_spread(true),
        thermal_constant(f.alpha, 0.5)
    );
    (scales, n, f)
}

#[test]
fn a_cloud_of_fine_beads_is_a_thermal_and_a_cloud_of_coarse_beads_is_a_swarm() {
    let (fine_scales, n, fine) = run(
        "thermal_fine_beads.toml",
        &[
            ("duration = 1.6", "duration = 1.2"),
            ("vtu = true", "vtu = false"),
        ],
        "fine",
    );
    let w_s = fine_scales.w_s;
    assert!((0.025..0.035).contains(&w_s), "w_s of 0.25 mm glass {w_s}");
    assert!(
        fine.frames() >= 15,
        "{} frames in the window",
        fine.frames()
    );
    assert!(fine.peak_speed > 5.0 * w_s, "peak {} m/s", fine.peak_speed);
    assert!(
        fine.end_speed > 3.0 * w_s,
        "{} m/s at the window's end",
        fine.end_speed
    );
    assert!(fine.r_squared >= 0.95, "R² {}", fine.r_squared);
    assert!((0.15..=0.35).contains(&fine.alpha), "α = {}", fine.alpha);
    let decay = fine.decay_exponent(true);
    assert!((decay + 1.0).abs() <= 0.4, "w − w_s ∝ (z − z₀)^{decay}");
    let c_model = thermal_constant(fine.alpha, 0.5);
    assert!(
        (fine.c_mean(true) / c_model - 1.0).abs() <= 0.3,
        "C_f = {} against the model's {c_model}",
        fine.c_mean(true)
    );

    // The control in the thermal scene's serial scheme (the paper box runs parallel).
    let (coarse_scales, n3, coarse) = run(
        "paper/box30_v16.2.toml",
        &[
            ("vtu = true", "vtu = false"),
            ("scheme = \"parallel\"", "scheme = \"serial\""),
        ],
        "coarse",
    );
    assert_eq!(n3, n, "the same parcels: the same pour");
    assert!(
        coarse.peak_speed < 1.1 * coarse_scales.w_s,
        "peak {} m/s, beads {}",
        coarse.peak_speed,
        coarse_scales.w_s
    );
    let swarm = coarse.decay_exponent(false);
    assert!(swarm > -0.2, "the coarse cloud's speed ∝ (z − z₀)^{swarm}");
}
