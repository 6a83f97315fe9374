//! VALIDATION.md P2 over real Zenoh (the ErgunTestMPI replica, `launch/scenes/fluidised_bed.toml`):
//! ~1 500 spheres of 1 mm poured into a 1 × 1 cm column, a light fluid blown in from below
//! at a speed ramped from 0 to 0.03 m/s. Between 0.3 and 0.8 U_mf the pressure drop across
//! the bed follows Ergun's equation with the bed's own void-fraction profile (the mean ratio
//! within 10 %: VALIDATION.md's tolerance; the snapshots scatter about ±10 % around it,
//! because the pressure of each snapshot carries the ∂ε/∂t of the beads still rattling, so
//! each must stay within 25 %); above 1.2 U_mf it sits on the buoyant bed weight per area
//! (within 5 %, time-averaged over the fluctuations of the fluidised bed).
//!
//! The plateau's momentum balance is closed too: time-averaged over the fluidised window,
//! the pressure drop times the area plus the loads of the beads on the floor and the side
//! walls (`dem/walls.csv`) equals the buoyant weight within 2 %. The plateau's deficit from
//! the weight (a few per cent, growing while the inflow rises) is the floor's share: the
//! agitated beads of a bubbling bed keep striking the distributor plate and a particle
//! pressure at the floor carries that part of the weight, not the fluid (decision 44).
//!
//! Why the fixed bed sits at 0.90 of Ergun on the layers' mean ε (issue 13): the bed is not
//! uniform across a layer (the beads pack looser against the walls), and Ergun's resistance
//! `(1−ε)²/ε³` is so convex that the flow takes the looser cells. Applied cell by cell, with
//! the cells of a layer in parallel (the fluid redistributes freely across one 2 mm layer),
//! Ergun gives the measured drop within 3 %: the drag law and the coupling are right, the
//! layer-mean reference was not. Both are asserted.
use plunge_tests::{assert_ok, csv_rows, plunge_run, pvd_series, scratch_dir, vtk_array};
use std::collections::BTreeMap;

const D: f64 = 1e-3;
const MU: f64 = 1.5e-3; // ρ ν = 10 × 1.5e-4
const RHO: f64 = 10.0;
const RHO_P: f64 = 2000.0;
const H: f64 = 2e-3; // cell height
const AREA: f64 = 1e-4;

/// Ergun's pressure drop over the layers of void fraction `eps` at superficial speed `u`.
fn ergun(eps: &[f64], u: f64) -> f64 {
    eps.iter()
        .filter(|&&e| e < 0.999)
        .map(|&e| {
            (150.0 * MU * u * (1.0 - e).powi(2) / (e.powi(3) * D * D)
                + 1.75 * RHO * u * u * (1.0 - e) / (e.powi(3) * D))
                * H
        })
        .sum()
}

/// Ergun's resistance per metre of bed and per m/s of superficial speed at void fraction `e`
/// (the inertial term at the superficial speed `u`).
fn resistance(e: f64, u: f64) -> f64 {
    150.0 * MU * (1.0 - e).powi(2) / (e.powi(3) * D * D)
        + 1.75 * RHO * u * (1.0 - e) / (e.powi(3) * D)
}

/// Ergun cell by cell: in each layer of `nx·ny` cells the cells carry the flow in parallel
/// (layer drop `u h / mean(1/R)`), the layers in series. A layer with a clear cell (the
/// bed's ragged top) is taken at its mean ε, as `ergun` does.
fn ergun_cellwise(eps: &[f64], cells_per_layer: usize, u: f64) -> f64 {
    eps.chunks(cells_per_layer)
        .map(|layer| {
            let mean = layer.iter().sum::<f64>() / layer.len() as f64;
            if mean >= 0.999 {
                0.0
            } else if layer.iter().any(|&e| e >= 0.999) {
                resistance(mean, u) * u * H
            } else {
                let conductance =
                    layer.iter().map(|&e| 1.0 / resistance(e, u)).sum::<f64>() / layer.len() as f64;
                u * H / conductance
            }
        })
        .sum()
}

/// The ramp of the scene: 0 → 0.03 m/s between 0.25 and 1.25 s.
fn inflow(t: f64) -> f64 {
    0.03 * ((t - 0.25) / 1.0).clamp(0.0, 1.0)
}

#[test]
fn the_bed_follows_ergun_then_carries_its_buoyant_weight() {
    let dir = scratch_dir("p2-bed");
    let scene = plunge_launch::scenes_dir().join("fluidised_bed.toml");
    assert_ok(&plunge_run(&scene, &dir.join("run")));
    // layers.csv: t, k, z, void_fraction, pressure, velocity_z.
    let mut snapshots: BTreeMap<u64, Vec<Vec<f64>>> = BTreeMap::new();
    for r in csv_rows(&dir.join("run/fluid/layers.csv")) {
        snapshots
            .entry((r[0] * 1e6).round() as u64)
            .or_default()
            .push(r);
    }
    let particles = 1490.0;
    let weight = particles * std::f64::consts::PI / 6.0 * D.powi(3) * (RHO_P - RHO) * 9.81 / AREA;
    // U_mf from Ergun over the settled bed (t = 0.25 s) equal to the weight.
    let settled: Vec<f64> = snapshots
        .range(249_000..)
        .next()
        .expect("a snapshot at the start of the ramp")
        .1
        .iter()
        .map(|r| r[3])
        .collect();
    let (mut lo, mut hi) = (0.0, 0.1);
    for _ in 0..100 {
        let m = 0.5 * (lo + hi);
        if ergun(&settled, m) > weight {
            hi = m;
        } else {
            lo = m;
        }
    }
    let umf = lo;
    eprintln!(
        "buoyant weight {weight:.2} Pa, U_mf {umf:.4} m/s (VALIDATION.md: 0.0145 at ε = 0.4513)"
    );
    let vtr: BTreeMap<u64, std::path::PathBuf> = pvd_series(&dir.join("run/fluid/fluid.pvd"))
        .into_iter()
        .map(|(t, f)| ((t * 1e6).round() as u64, f))
        .collect();
    let mut fixed = Vec::new();
    let mut cellwise = Vec::new();
    let mut plateau = Vec::new();
    for (key, layers) in &snapshots {
        let t = *key as f64 * 1e-6;
        let u = inflow(t);
        let drop = layers[0][4] - layers[layers.len() - 1][4];
        let eps: Vec<f64> = layers.iter().map(|r| r[3]).collect();
        if u >= 0.3 * umf && u <= 0.8 * umf {
            let e = ergun(&eps, u);
            assert!(
                (drop / e - 1.0).abs() < 0.25,
                "t = {t:.2} s, U = {u:.4} m/s: Δp = {drop:.2} Pa, Ergun {e:.2} Pa"
            );
            fixed.push(drop / e);
            if let Some(f) = vtr.get(key) {
                let cells = vtk_array(f, "void_fraction");
                assert_eq!(cells.len(), 5 * 5 * 22, "{}", f.display());
                cellwise.push(drop / ergun_cellwise(&cells, 25, u));
            }
        }
        if u >= 1.2 * umf {
            plateau.push(drop);
        }
    }
    assert!(fixed.len() >= 20, "{} fixed-bed snapshots", fixed.len());
    let ratio = fixed.iter().sum::<f64>() / fixed.len() as f64;
    eprintln!(
        "fixed bed: mean Δp / Ergun = {ratio:.3} over {} snapshots",
        fixed.len()
    );
    assert!((ratio - 1.0).abs() < 0.10, "mean Δp / Ergun = {ratio}");
    assert!(
        cellwise.len() >= 20,
        "{} snapshots with cells",
        cellwise.len()
    );
    let cell_ratio = cellwise.iter().sum::<f64>() / cellwise.len() as f64;
    eprintln!(
        "fixed bed: mean Δp / Ergun cell by cell = {cell_ratio:.3} over {} snapshots",
        cellwise.len()
    );
    assert!(
        (cell_ratio - 1.0).abs() < 0.03,
        "mean Δp / Ergun cell by cell = {cell_ratio} (layer means: {ratio})"
    );
    assert!(plateau.len() >= 10, "{} fluidised snapshots", plateau.len());
    momentum_balance_closes(&dir.join("run"), &snapshots, 1.2 * umf, weight);
    let mean = plateau.iter().sum::<f64>() / plateau.len() as f64;
    eprintln!("plateau Δp {mean:.2} Pa over {} snapshots", plateau.len());
    assert!(
        (mean / weight - 1.0).abs() < 0.05,
        "plateau {mean:.2} Pa, weight {weight:.2} Pa"
    );
}

/// Over the output intervals that lie wholly in the fluidised window (inflow ≥ `u_min`):
/// mean Δp·A + the mean loads on the floor and the side walls = the buoyant weight, within
/// 2 %. The loads are interval means from `dem/walls.csv` (t, wall, fx, fy, fz: the force of
/// the beads on the wall); Δp is the mean of the fluid snapshots in the same intervals.
fn momentum_balance_closes(
    run: &std::path::Path,
    snapshots: &BTreeMap<u64, Vec<Vec<f64>>>,
    u_min: f64,
    weight: f64,
) {
    const INTERVAL: f64 = 0.05; // [output] interval of the scene
    let path = run.join("dem/walls.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    // Per output time: the summed z-load of the floor, of the side walls, of the lid.
    let mut loads: BTreeMap<u64, [f64; 3]> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols.len(), 5, "{}: {line}", path.display());
        let t: f64 = cols[0].parse().expect("a time");
        let fz: f64 = cols[4].parse().expect("a force");
        let slot = match cols[1] {
            "z-" => 0,
            "z+" => 2,
            _ => 1,
        };
        loads.entry((t * 1e6).round() as u64).or_default()[slot] += fz;
    }
    let window: Vec<(f64, [f64; 3])> = loads
        .iter()
        .map(|(&k, &l)| (k as f64 * 1e-6, l))
        .filter(|&(t, _)| inflow(t - INTERVAL) >= u_min)
        .collect();
    assert!(
        window.len() >= 5,
        "{} fluidised load intervals",
        window.len()
    );
    let (t0, t1) = (window[0].0 - INTERVAL, window[window.len() - 1].0);
    let drops: Vec<f64> = snapshots
        .iter()
        .map(|(&k, layers)| (k as f64 * 1e-6, layers))
        .filter(|&(t, _)| t > t0 + 1e-9 && t <= t1 + 1e-9)
        .map(|(_, l)| l[0][4] - l[l.len() - 1][4])
        .collect();
    let n = window.len() as f64;
    // The force of the beads on a wall points down where they weigh on it: minus fz is the
    // share of the weight it carries.
    let floor = -window.iter().map(|(_, l)| l[0]).sum::<f64>() / n / AREA;
    let sides = -window.iter().map(|(_, l)| l[1]).sum::<f64>() / n / AREA;
    let lid = -window.iter().map(|(_, l)| l[2]).sum::<f64>() / n / AREA;
    let drop = drops.iter().sum::<f64>() / drops.len() as f64;
    let total = drop + floor + sides + lid;
    eprintln!(
        "fluidised {t0:.2}-{t1:.2} s: Δp {:.3}, floor {:.3}, side walls {:.3}, lid {:.3} of the \
         weight; sum {:.4}",
        drop / weight,
        floor / weight,
        sides / weight,
        lid / weight,
        total / weight
    );
    assert!(
        (total / weight - 1.0).abs() < 0.02,
        "Δp {drop:.2} + floor {floor:.2} + sides {sides:.2} + lid {lid:.2} Pa ≠ weight {weight:.2} Pa"
    );
}
