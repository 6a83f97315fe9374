//! The `poured` container fill (issue 13, item 3): beads rain into the closed container,
//! settle under gravity and are struck off at the bulk-volume line. Checked: the packing a
//! pour reaches lies between random loose packing, 0.555 (Onoda & Liniger 1990, Phys. Rev.
//! Lett. 64:2727) and random close packing, 0.64 (Scott & Kilgour 1969, J. Phys. D 2:863) —
//! 0.576 for these frictional (μ = 0.3) soft beads 20 diameters from the walls — and a
//! container 10 diameters wide packs looser at its walls; every bead inside the
//! container and under the line, at rest, without overlaps beyond the soft contact's, the
//! bead count following from the packing, and the same fill from the same seed.
use dem_node::scene::LoadedScene;

fn scene(width: f64, friction: f64, seed: u64) -> String {
    let fill = 0.01;
    format!(
        r#"
[run]
duration = 0.01
seed = {seed}
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.1]
walls = ["x-", "x+", "y-", "y+", "z-"]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
friction = {friction}
restitution = 0.9
[[particles]]
material = "glass"
diameter = 0.002
release = {{ kind = "box", center = [0.05, 0.05], size = [{width}, {width}], bottom = 0.05, bulk_volume = {bulk}, packing = "poured" }}
"#,
        bulk = width * width * fill
    )
}

struct Fill {
    packing: f64,
    count: usize,
    x: Vec<dem_node::Vec3>,
}

fn pour(width: f64, friction: f64, seed: u64) -> Fill {
    let (w, info) = LoadedScene::from_str(&scene(width, friction, seed), "pour.toml")
        .expect("valid scene")
        .build_uncached()
        .expect("builds");
    let f = &info.fills[0];
    let p = &w.particles;
    let (lo, hi) = (0.05 - width / 2.0, 0.05 + width / 2.0);
    for i in 0..p.len() {
        let (x, r) = (p.x[i], p.radius[i]);
        assert!(
            x.x >= lo + r * 0.99
                && x.x <= hi - r * 0.99
                && x.y >= lo + r * 0.99
                && x.y <= hi - r * 0.99,
            "bead {i} at {x:?} outside the container"
        );
        assert!(
            x.z >= 0.05 + 0.99 * r && x.z <= 0.06,
            "bead {i} at z = {}",
            x.z
        );
        assert_eq!(p.v[i].norm(), 0.0, "the fill starts at rest");
    }
    // No overlap beyond the soft contact's (E = 1e7 Pa: ~1 % of the diameter at rest).
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let gap = (p.x[i] - p.x[j]).norm() - p.radius[i] - p.radius[j];
            assert!(
                gap > -0.03 * 2e-3,
                "beads {i}, {j} overlap by {:.2e} m",
                -gap
            );
        }
    }
    let vp = std::f64::consts::PI / 6.0 * 8e-9;
    let bulk = width * width * 0.01;
    assert!((p.len() as f64 * vp / bulk - f.packing).abs() < 1e-12);
    assert!(f.final_speed < dem_node::pour::AT_REST, "{}", f.final_speed);
    assert_eq!(f.poured, f.struck_off + p.len());
    Fill {
        packing: f.packing,
        count: p.len(),
        x: p.x.clone(),
    }
}

#[test]
fn a_pour_reaches_random_packing_and_repeats_by_seed() {
    // 20 diameters wide: the bulk packing of a pour.
    let wide = pour(0.04, 0.3, 1);
    eprintln!(
        "20 d wide: packing {:.3}, {} beads",
        wide.packing, wide.count
    );
    assert!(
        (0.555..=0.64).contains(&wide.packing),
        "packing {:.3}",
        wide.packing
    );
    // 10 diameters wide: looser at the walls (the paper's 3 cm box of 3 mm beads).
    let narrow = pour(0.02, 0.3, 1);
    eprintln!(
        "10 d wide: packing {:.3}, {} beads",
        narrow.packing, narrow.count
    );
    assert!(narrow.packing < wide.packing && narrow.packing > 0.52);
    let again = pour(0.02, 0.3, 1);
    assert_eq!(narrow.x, again.x, "same seed, same fill");
    assert_ne!(narrow.x, pour(0.02, 0.3, 2).x);
}

/// A fill handed on (`dem-node couple --fill`, what `plunge run` does after its check)
/// builds the world of pouring again, to the bit, and one poured for other scene text is
/// refused by name.
#[test]
fn a_saved_fill_builds_the_same_world_and_is_tied_to_its_scene() {
    let text = scene(0.02, 0.3, 1);
    let loaded = LoadedScene::from_str(&text, "pour.toml").expect("valid scene");
    let (w, info) = loaded.build_uncached().expect("builds");
    let hash = plunge_proto::checkpoint::scene_hash(&loaded.source);
    let saved = dem_node::pour::SavedFills {
        scene_hash: format!("{hash:016x}"),
        sets: info.poured.clone(),
    };
    let dir = std::env::temp_dir().join(format!("plunge-fill-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("poured.toml");
    saved.save(&path).expect("saves");
    let back = dem_node::pour::SavedFills::load(&path, hash).expect("loads");
    assert_eq!(back, saved, "the file keeps every value exactly");
    let (w2, info2) = loaded.build_with_fills(Some(&back)).expect("builds");
    assert_eq!(w.particles.x, w2.particles.x);
    assert_eq!(w.particles.radius, w2.particles.radius);
    assert_eq!(info.fills, info2.fills);
    assert_eq!(info.steps, info2.steps);
    assert_eq!(w.dt, w2.dt);
    // Another scene (another seed): refused, naming the file and both hashes.
    let other = LoadedScene::from_str(&scene(0.02, 0.3, 2), "pour.toml").expect("valid");
    let e = dem_node::pour::SavedFills::load(
        &path,
        plunge_proto::checkpoint::scene_hash(&other.source),
    )
    .expect_err("refused");
    assert!(
        e.contains("poured.toml") && e.contains("poured for another scene"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The fill cache (`dem_node::fill_cache`) serves the bits the pour gives: a second build
/// takes the cached fill and places every bead where pouring placed it; an entry cut short
/// is a miss, poured again and rewritten whole; another seed is another key.
#[test]
fn a_cached_fill_is_the_poured_fill_to_the_bit() {
    let dir = std::env::temp_dir().join(format!("plunge-fill-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let loaded = LoadedScene::from_str(&scene(0.02, 0.3, 1), "pour.toml").expect("valid scene");
    let (poured, _) = loaded.build_uncached().expect("builds");
    let build = |l: &LoadedScene| {
        let (w, info) = l.build_with_cache(&dir).expect("builds");
        (
            w.particles.x.clone(),
            w.particles.radius.clone(),
            info.fills[0].cached,
        )
    };
    let (x1, r1, cached1) = build(&loaded);
    assert!(!cached1, "an empty cache is a miss");
    let (x2, r2, cached2) = build(&loaded);
    assert!(cached2, "the second build is served by the cache");
    assert_eq!(x1, poured.particles.x);
    assert_eq!(
        x2, poured.particles.x,
        "the cached fill is the poured one, to the bit"
    );
    assert_eq!(
        (&r1, &r2),
        (&poured.particles.radius, &poured.particles.radius)
    );
    let entries: Vec<_> = std::fs::read_dir(&dir)
        .expect("cache dir")
        .flatten()
        .collect();
    assert_eq!(entries.len(), 1, "one entry, no temporary file left");
    // Cut short: a miss, poured again, and the entry rewritten whole.
    let entry = entries[0].path();
    let bytes = std::fs::read(&entry).expect("entry");
    std::fs::write(&entry, &bytes[..bytes.len() - 9]).expect("cut");
    let (x3, _, cached3) = build(&loaded);
    assert!(!cached3, "a cut entry is a miss");
    assert_eq!(x3, poured.particles.x);
    assert_eq!(
        std::fs::read(&entry).expect("entry"),
        bytes,
        "rewritten whole"
    );
    // A flipped byte of the key inside the entry: a miss too.
    let mut flipped = bytes.clone();
    flipped[dem_node::fill_cache::MAGIC.len() + 3] ^= 1;
    std::fs::write(&entry, &flipped).expect("flip");
    assert!(!build(&loaded).2, "an entry of another key is a miss");
    // Another seed starts the beads elsewhere: another key, another fill.
    let other = LoadedScene::from_str(&scene(0.02, 0.3, 2), "pour.toml").expect("valid scene");
    let (x4, _, cached4) = build(&other);
    assert!(!cached4, "another seed is another key");
    assert_ne!(x4, poured.particles.x);
    assert_eq!(std::fs::read_dir(&dir).expect("cache dir").count(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}
