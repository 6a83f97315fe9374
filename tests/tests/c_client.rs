//! Issue 15 item 1: the C ABI client library (`link-c`) pairs with our nodes over real Zenoh.
//! The two C examples are compiled with the system C compiler against the generated header
//! and the built library:
//! - `prescribed_flow.c` takes the fluid role against `dem-node couple` of the bead scene:
//!   in still water the bead settles at the Schiller–Naumann terminal speed of its size and
//!   density (the scene's drag law, solved here by bisection) within 0.2 %, and a uniform
//!   0.1 m/s upflow slows it by 0.1 m/s within 0.1 %;
//! - `empty_dem.c` takes the DEM role against `fluid-node couple`, sending no particles in
//!   both schemes: the fluid stays at rest exactly and both sides end cleanly.
use plunge_tests::{
    compile_c_example, couple_node, csv_table, free_port, scratch_dir, shipped_scene,
    wait_with_deadline, write_scene,
};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

/// The mean settling speed of the bead over t ≥ 0.4 s of a run in `out`.
fn settling_speed(out: &Path) -> f64 {
    let m = csv_table(&out.join("metrics.csv"));
    let (t, v) = (&m["t"], &m["settling_speed"]);
    let late: Vec<f64> = t
        .iter()
        .zip(v)
        .filter(|(t, _)| **t >= 0.4)
        .map(|(_, v)| *v)
        .collect();
    assert!(late.len() >= 10, "{} rows after 0.4 s", late.len());
    late.iter().sum::<f64>() / late.len() as f64
}

/// The bead of `bead_settling.toml` settling under the prescribed flow `w` (m/s up).
fn bead_in_prescribed_flow(exe: &Path, dir: &Path, w: f64) -> f64 {
    let scene = write_scene(dir, "bead.toml", &shipped_scene("bead_settling.toml", &[]));
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let id = format!("c-flow-{}", (w * 1000.0) as i64);
    let mut fluid = Command::new(exe)
        .args([
            "listen",
            &ep,
            &id,
            "8",
            "8",
            "40",
            "0.01",
            "0",
            "0",
            "0",
            "998.2",
            "1.0034e-6",
        ])
        .arg(format!("{w}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the C fluid starts");
    let out = dir.join(format!("dem-{id}"));
    let mut dem = couple_node(
        "dem-node",
        &scene,
        &out,
        &["--run-id", &id, "--connect", &ep],
        None,
    );
    let (ok_d, err_d) = wait_with_deadline(&mut dem, Duration::from_secs(60));
    let (ok_f, err_f) = wait_with_deadline(&mut fluid, Duration::from_secs(30));
    assert!(ok_d && ok_f, "dem: {err_d}\nC fluid: {err_f}");
    settling_speed(&out)
}

#[test]
fn a_c_fluid_participant_settles_the_bead_at_its_terminal_speed() {
    let dir = scratch_dir("c-fluid");
    let exe = compile_c_example("prescribed_flow", &dir);
    // The scene's bead and fluid (bead_settling.toml): 3 mm, 2420 kg/m³ in water of
    // 998.2 kg/m³ and 1.0034e-6 m²/s; Schiller–Naumann: C_D = 24/Re (1 + 0.15 Re^0.687)
    // below Re = 1000, 0.44 above (this bead settles at Re ≈ 1070: the Newton branch;
    // VALIDATION.md P1 gives 0.3564 m/s).
    let fluid = dem_node::drag::FluidProps {
        density: 998.2,
        viscosity: 1.0034e-6 * 998.2,
    };
    let sn = |re: f64| {
        if re < 1000.0 {
            24.0 / re * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44
        }
    };
    let theory = dem_node::drag::standard_curve::terminal_speed(sn, &fluid, 0.003, 2420.0, 9.81);
    let still = bead_in_prescribed_flow(&exe, &dir, 0.0);
    assert!(
        (still - theory).abs() < 2e-3 * theory,
        "still water: {still} m/s against the terminal speed {theory} m/s"
    );
    let up = bead_in_prescribed_flow(&exe, &dir, 0.1);
    let shift = still - up;
    assert!(
        (shift - 0.1).abs() < 1e-4,
        "a 0.1 m/s upflow shifted the settling speed by {shift} m/s ({still} → {up})"
    );
}

#[test]
fn a_c_dem_participant_without_particles_leaves_the_fluid_at_rest() {
    let dir = scratch_dir("c-dem");
    let exe = compile_c_example("empty_dem", &dir);
    let scene = write_scene(&dir, "bead.toml", &shipped_scene("bead_settling.toml", &[]));
    for scheme in ["serial", "parallel"] {
        let ep = format!("tcp/127.0.0.1:{}", free_port());
        let id = format!("c-dem-{scheme}");
        let mut fluid = couple_node(
            "fluid-node",
            &scene,
            &dir.join(&id),
            &["--run-id", &id, "--listen", &ep],
            None,
        );
        let mut dem = Command::new(&exe)
            .args([&ep, &id, "50", "0.002", scheme])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the C DEM starts");
        let (ok_d, err_d) = wait_with_deadline(&mut dem, Duration::from_secs(30));
        let (ok_f, err_f) = wait_with_deadline(&mut fluid, Duration::from_secs(30));
        assert!(ok_d && ok_f, "{scheme}: C DEM: {err_d}\nfluid: {err_f}");
        let mut said = String::new();
        if let Some(mut o) = dem.stdout.take() {
            use std::io::Read;
            let _ = o.read_to_string(&mut said);
        }
        assert!(
            said.contains("grid 8 x 8 x 40, density 998.2, largest fluid speed 0.000e+00 m/s"),
            "{scheme}: {said}"
        );
        assert!(err_f.contains("50 coupling steps"), "{scheme}: {err_f}");
    }
}
