//! Hard cases: each is stable or refused with a clear message (issue: DEM node).
use dem_node::energy::Energies;
use dem_node::run::{run_scene, RunError, RunOptions};
use dem_node::scene::LoadedScene;
use dem_node::DemError;

fn scene(body: &str) -> LoadedScene {
    LoadedScene::from_str(body, "hard.toml").unwrap_or_else(|e| panic!("scene: {e}"))
}

const GLASS_REAL: &str = r#"
[[materials]]
name = "glass"
youngs_modulus = 7.0e10
poisson_ratio = 0.22
density = 2500.0
friction = 0.3
restitution = 0.9
"#;

#[test]
fn real_glass_at_ten_metres_per_second_is_stable_and_rebounds_as_set() {
    // One bead onto the floor and a 3 x 3 x 3 cluster, both at 10 m/s, E = 70 GPa,
    // dt = t_c/10 from eq. 27 at the derived impact speed.
    let text = format!(
        r#"
[run]
duration = 0.004
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.05, 0.05, 0.05]
walls = ["x-", "x+", "y-", "y+", "z-"]
{GLASS_REAL}
[[particles]]
material = "glass"
diameter = 0.003
velocity = [0.0, 0.0, -10.0]
release = {{ kind = "list", positions = [[0.01, 0.01, 0.0025]] }}
[[particles]]
material = "glass"
diameter = 0.003
velocity = [0.0, 0.0, -10.0]
release = {{ kind = "lattice", origin = [0.03, 0.03, 0.0025], counts = [3, 3, 3], spacing = 0.00302 }}
"#
    );
    let (mut w, info) = scene(&text).build().expect("builds");
    assert!(info.step.impact_speed >= 10.0);
    let e0 = Energies::of(&w);
    let steps = (0.004 / w.dt) as u64;
    for _ in 0..steps {
        w.step().expect("stable at 10 m/s with real glass");
        let e = Energies::of(&w);
        // Bounded: no energy is created (beyond round-off of the sums).
        assert!(
            e.mechanical() <= e0.mechanical() * (1.0 + 1e-12),
            "energy grew: {e:?}"
        );
    }
    // The lone bead bounced once: e_out within 0.02 of e_n = 0.9 at t_c/10 (VALIDATION D3).
    let vz = w.particles.v[0].z;
    assert!((vz / 10.0 - 0.9).abs() < 0.02, "rebound {vz} m/s");
}

#[test]
fn radius_ratio_ten_is_stable() {
    // One 10 mm bead under a rain of 125 beads of 1 mm.
    let text = r#"
[run]
duration = 0.25
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.02, 0.02, 0.06]
walls = ["x-", "x+", "y-", "y+", "z-"]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
friction = 0.5
restitution = 0.5
[[particles]]
material = "glass"
diameter = 0.010
release = { kind = "list", positions = [[0.01, 0.01, 0.0051]] }
[[particles]]
material = "glass"
diameter = 0.001
release = { kind = "lattice", origin = [0.006, 0.006, 0.02], counts = [5, 5, 5], spacing = 0.0015, jitter = 1e-5 }
"#;
    let (mut w, info) = scene(text).build().expect("builds");
    // The step is set by the small beads.
    assert!(info.step.contact_time < 3e-4);
    let e0 = Energies::of(&w);
    let steps = (0.25 / w.dt) as u64;
    for _ in 0..50 {
        w.run_steps(steps / 50)
            .expect("stable with radius ratio 10");
        // No energy is created: the mechanical energy never exceeds its initial value
        // (beyond round-off of the sums).
        let e = Energies::of(&w);
        assert!(
            e.mechanical() <= e0.mechanical() * (1.0 + 1e-12),
            "{e:?} from {e0:?}"
        );
    }
    let e = Energies::of(&w);
    assert!(
        e.kinetic() < 0.05 * (e0.potential - e.potential),
        "still agitated: {e:?}"
    );
    // Nothing sank into the big bead: every small bead is outside it.
    let big = w.particles.x[0];
    for i in 1..w.particles.len() {
        let d = (w.particles.x[i] - big).norm();
        assert!(
            d > 0.0055 - 0.0001,
            "bead {i} inside the big one (distance {d})"
        );
    }
}

#[test]
fn overlapping_initial_positions_are_refused_with_the_pair_named() {
    let text = r#"
[run]
duration = 0.1
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.1]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
restitution = 0.5
[[particles]]
material = "glass"
diameter = 0.003
release = { kind = "list", positions = [[0.05, 0.05, 0.05], [0.0515, 0.05, 0.05], [0.02, 0.02, 0.02]] }
"#;
    let err = scene(text).build().expect_err("overlap refused");
    let msg = err.to_string();
    assert!(
        msg.contains("particles 0 and 1 overlap by 100.0 %"),
        "{msg}"
    );
    assert!(msg.contains("run.max_initial_overlap"), "{msg}");
    assert!(msg.starts_with("hard.toml"), "{msg}");
}

#[test]
fn a_particle_leaving_the_box_stops_the_run_and_keeps_the_outputs() {
    let text = r#"
[run]
duration = 0.5
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.1]
walls = ["z-"]
[timestep]
impact_speed = 5.0
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
restitution = 0.5
[[particles]]
material = "glass"
diameter = 0.003
velocity = [0.0, 0.0, 3.0]
release = { kind = "list", positions = [[0.05, 0.05, 0.01], [0.02, 0.02, 0.0016]] }
[output]
interval = 0.005
"#;
    let out = std::env::temp_dir().join(format!("plunge-leave-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opts = RunOptions {
        threads: Some(1),
        ..RunOptions::new(&out)
    };
    let err = run_scene(&scene(text), &opts).expect_err("leaves through the open top");
    match &err {
        RunError::Solver(DemError::LeftDomain { particle, .. }) => assert_eq!(*particle, 0),
        other => panic!("unexpected {other}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("particle 0 left the domain") && msg.contains("outputs up to this point"),
        "{msg}"
    );
    // Thrown up at 3 m/s with z_max 0.1 m: leaves after ~0.03 s; ≥ 5 frames were written.
    let energy = std::fs::read_to_string(out.join("energy.csv")).expect("energy.csv kept");
    assert!(energy.lines().count() >= 6, "{energy}");
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).expect("pvd kept");
    assert!(pvd.matches("<DataSet").count() >= 5);
    assert!(std::fs::read_to_string(out.join("run.log"))
        .expect("log")
        .contains("stopped: particle 0 left"));
    let _ = std::fs::remove_dir_all(&out);
}

fn scene_error(text: &str) -> String {
    LoadedScene::from_str(text, "bad.toml")
        .expect_err("refused")
        .to_string()
}

const MINIMAL: &str = r#"[run]
duration = 0.1
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.1]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
restitution = 0.5
[[particles]]
material = "glass"
diameter = 0.003
release = { kind = "list", positions = [[0.05, 0.05, 0.05]] }
"#;

#[test]
fn zero_or_negative_diameter_or_density_is_refused_naming_file_key_and_line() {
    assert!(LoadedScene::from_str(MINIMAL, "ok.toml").is_ok());
    let msg = scene_error(&MINIMAL.replace("diameter = 0.003", "diameter = 0.0"));
    assert_eq!(
        msg,
        "bad.toml:14: `particles[0].diameter`: is 0; must be a finite number > 0"
    );
    let msg = scene_error(&MINIMAL.replace("diameter = 0.003", "diameter = -0.003"));
    assert!(
        msg.starts_with("bad.toml:14: `particles[0].diameter`: is -0.003"),
        "{msg}"
    );
    let msg = scene_error(&MINIMAL.replace("density = 2420.0", "density = -1.0"));
    assert_eq!(
        msg,
        "bad.toml:10: `materials[0].density`: is -1; must be a finite number > 0"
    );
}

#[test]
fn a_coarse_grain_below_one_or_not_finite_is_refused_naming_the_key() {
    let ok = MINIMAL.replace("diameter = 0.003", "diameter = 0.003\ncoarse_grain = 4");
    assert!(LoadedScene::from_str(&ok, "ok.toml").is_ok());
    for bad in ["0.5", "nan", "1000"] {
        let text = MINIMAL.replace(
            "diameter = 0.003",
            &format!("diameter = 0.003\ncoarse_grain = {bad}"),
        );
        let msg = scene_error(&text);
        assert!(
            msg.starts_with("bad.toml:15: `particles[0].coarse_grain`: is ")
                && msg.contains("must be a number in [1, 100]"),
            "{bad}: {msg}"
        );
    }
}

#[test]
fn unknown_keys_and_model_names_are_refused_with_the_allowed_ones() {
    let msg = scene_error(&MINIMAL.replace("duration = 0.1", "duration = 0.1\nduraton = 2"));
    assert!(
        msg.starts_with("bad.toml:3:")
            && msg.contains("unknown field `duraton`")
            && msg.contains("`duration`"),
        "{msg}"
    );
    let msg = scene_error(&format!(
        "{MINIMAL}[contact]\ndamping = {{ model = \"tsugi\" }}\n"
    ));
    assert!(
        msg.contains("unknown variant `tsugi`")
            && msg.contains("`tsuji`")
            && msg.contains("`none`"),
        "{msg}"
    );
    let msg = scene_error(&MINIMAL.replace("material = \"glass\"", "material = \"sand\""));
    assert!(
        msg.contains("`particles[0].material`")
            && msg.contains("unknown material \"sand\"; defined: glass"),
        "{msg}"
    );
    let msg = scene_error(&MINIMAL.replace("restitution = 0.5", "restitution = 1.5"));
    assert!(
        msg.contains("`materials[0].restitution`: is 1.5; must be in (0, 1]"),
        "{msg}"
    );
}

#[test]
fn a_non_finite_value_stops_the_run_naming_particle_step_and_quantity() {
    let (mut w, _) = scene(MINIMAL).build().expect("builds");
    w.run_steps(10).expect("fine so far");
    w.particles.ext_force[0].x = f64::NAN;
    match w.step() {
        Err(DemError::NonFinite {
            particle,
            step,
            quantity,
            ..
        }) => {
            assert_eq!((particle, step, quantity), (0, 11, "velocity"));
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

/// Issue 14's bad-input table: runaway and non-finite settings are refused before the run,
/// each naming the key (and the numbers that make it absurd).
#[test]
fn runaway_and_non_finite_settings_are_refused_naming_the_key() {
    let refused = |text: &str| -> String {
        match LoadedScene::from_str(text, "bad.toml") {
            Err(e) => e.to_string(),
            Ok(s) => match s.build() {
                Err(e) => e.to_string(),
                Ok(_) => panic!("accepted:\n{text}"),
            },
        }
    };
    let table: [(&str, &str, &str, &str); 13] = [
        (
            "hi = [0.1, 0.1, 0.1]",
            "hi = [0.1, 0.1, inf]",
            "`domain.hi`",
            "finite",
        ),
        (
            "lo = [0.0, 0.0, 0.0]",
            "lo = [nan, 0.0, 0.0]",
            "`domain.lo`",
            "finite",
        ),
        (
            "[domain]",
            "[domain]\ngravity = [nan, 0.0, 0.0]",
            "`domain.gravity`",
            "finite",
        ),
        (
            "positions = [[0.05, 0.05, 0.05]] }",
            "positions = [[0.05, nan, 0.05]] }",
            "`particles[0].release.positions[0]`",
            "finite",
        ),
        (
            "positions = [[0.05, 0.05, 0.05]] }",
            "positions = [[0.05, 0.05, 0.05]], velocities = [[0.0, 0.0, -inf]] }",
            "`particles[0].release.velocities[0]`",
            "finite",
        ),
        (
            "diameter = 0.003",
            "diameter = 0.003\nvelocity = [inf, 0.0, 0.0]",
            "`particles[0].velocity`",
            "finite",
        ),
        (
            "duration = 0.1",
            "duration = 0.1\n[timestep]\ndt = 1e-300",
            "`timestep.dt`",
            "DEM steps",
        ),
        (
            "duration = 0.1",
            "duration = 1e20",
            "`run.duration`",
            "more than 1e11",
        ),
        (
            "duration = 0.1",
            "duration = 0.1\nthreads = 100000",
            "`run.threads`",
            "at most 4096",
        ),
        (
            "release = { kind",
            "release = { kind",
            "`output.interval`",
            "frames",
        ),
        (
            "duration = 0.1",
            "duration = \"0.1\"",
            "`run.duration`",
            "expected f64",
        ),
        (
            "duration = 0.1",
            "duration = 0.1\nseed = -3",
            "`run.seed`",
            "",
        ),
        (
            "[[particles]]",
            "[[particles]]\ndiameter_spread = nan",
            "`particles[0].diameter_spread`",
            "",
        ),
    ];
    for (from, to, key, fragment) in table {
        let mut text = MINIMAL.replace(from, to);
        if key == "`output.interval`" {
            text.push_str("[output]\ninterval = 1e-9\n");
        }
        assert_ne!(text, MINIMAL, "edit {from:?} found nothing");
        let msg = refused(&text);
        assert!(
            msg.contains(key) && msg.contains(fragment),
            "{to:?}: expected {key} and {fragment:?} in: {msg}"
        );
        assert!(msg.starts_with("bad.toml:"), "{msg}");
    }
    // A fixed step of several contact times is warned about in the step report.
    let coarse = MINIMAL.replace("duration = 0.1", "duration = 0.1\n[timestep]\ndt = 1e-3");
    let (_, info) = LoadedScene::from_str(&coarse, "coarse.toml")
        .expect("loads")
        .build()
        .expect("builds");
    let report = info.step.to_string();
    assert!(
        report.contains("WARNING") && report.contains("contact times"),
        "{report}"
    );
}
