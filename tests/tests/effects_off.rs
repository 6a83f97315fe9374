//! An effect left out of a scene's `effects` list does exactly what turning it off in its
//! own table does: the same end state, bit for bit, for every effect of a wet scene with a
//! pile of beads (the benchmark `plunge bench effects` times the same runs).
use plunge_tests::{scratch_dir, write_scene};

#[test]
fn leaving_an_effect_out_of_the_list_equals_turning_it_off_in_its_table() {
    let dir = scratch_dir("effects-off");
    let path = plunge_launch::scenes_dir().join("bench_effects.toml");
    let text = std::fs::read_to_string(&path)
        .expect("bench_effects.toml")
        .replace("duration = 0.4", "duration = 0.05")
        .replace("bottom = 0.06", "bottom = 0.01");
    let scene = write_scene(&dir, "short.toml", &text);
    let rows =
        plunge_launch::bench_effects::effect_costs(&scene, &dir.join("runs"), 1).expect("runs");
    let names: Vec<&str> = rows.iter().map(|r| r.effect.as_str()).collect();
    assert_eq!(
        names,
        [
            "damping",
            "tangential",
            "twisting",
            "rolling",
            "fluid",
            "drag",
            "buoyancy",
            "pressure_gradient",
            "added_mass"
        ]
    );
    for r in &rows {
        assert!(
            r.same_bits,
            "{}: the two ways of switching it off differ",
            r.effect
        );
    }
}
