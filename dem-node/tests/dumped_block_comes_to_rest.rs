//! A dumped block settles (kinetic energy below 1e-6 of the released potential energy) and
//! a pile at rest gains no energy over 1e5 steps. Also: bit-identical results on 1, 2, 3
//! and 5 threads, for beads in lattice order and in random order.
use dem_node::energy::Energies;
use dem_node::parallel::with_threads;
use dem_node::scene::LoadedScene;
use dem_node::DemWorld;

/// Soft glass beads of 3 mm (±5 %) in a 3 x 3 cm box `height` tall, placed by `release`.
fn beads_scene(threads: usize, seed: u64, height: f64, release: &str) -> String {
    format!(
        r#"
[run]
duration = 1.0
seed = {seed}
threads = {threads}
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.03, 0.03, {height}]
walls = ["x-", "x+", "y-", "y+", "z-"]
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.25
density = 2420.0
friction = 0.5
restitution = 0.5
[neighbor]
skin = 0.001
[[particles]]
material = "glass"
diameter = 0.003
diameter_spread = 0.05
release = {release}
"#
    )
}

/// A 6 x 6 x 8 block of soft glass beads dumped into a 3 x 3 cm box (the bench scene, small).
fn block_scene(threads: usize) -> String {
    beads_scene(
        threads,
        5,
        0.12,
        "{ kind = \"lattice\", origin = [0.006, 0.006, 0.04], counts = [6, 6, 8], spacing = 0.0034, jitter = 1e-4 }",
    )
}

fn build(threads: usize) -> DemWorld {
    LoadedScene::from_str(&block_scene(threads), "block.toml")
        .expect("valid scene")
        .build()
        .expect("builds")
        .0
}

#[test]
fn dumped_block_comes_to_rest_and_the_pile_gains_no_energy() {
    let mut w = build(0);
    let pe0 = Energies::of(&w).potential;
    // Settle: up to 3 s simulated.
    let steps_per_check = 2000;
    let mut released = 0.0;
    let mut rested = false;
    for _ in 0..(3.0 / w.dt) as u64 / steps_per_check {
        w.run_steps(steps_per_check).expect("stable");
        let e = Energies::of(&w);
        released = pe0 - e.potential;
        if w.time > 0.3 && e.kinetic() < 1e-6 * released {
            rested = true;
            break;
        }
    }
    assert!(released > 0.0, "the block fell");
    assert!(
        rested,
        "kinetic energy did not fall below 1e-6 of the released {released:e} J by t = {} s",
        w.time
    );

    // The pile at rest: 1e5 more steps, mechanical energy never above its starting value.
    let start = Energies::of(&w).mechanical();
    let mut max_ke: f64 = 0.0;
    for _ in 0..50 {
        w.run_steps(2000).expect("stable");
        let e = Energies::of(&w);
        max_ke = max_ke.max(e.kinetic());
        // Tolerance: round-off of the energy sums (|PE| ~ 1e-2 J, summed in f64).
        assert!(
            e.mechanical() <= start + 1e-12 * released.max(1.0),
            "pile gained {:e} J at t = {} s",
            e.mechanical() - start,
            w.time
        );
    }
    // It stays at rest: a settled pile may still creep (a bead slipping into a gap turns
    // potential energy into a little kinetic energy, seen up to 3e-6 of the released energy;
    // it never adds mechanical energy, checked above), but it does not wake up.
    assert!(max_ke < 1e-5 * released, "pile woke up: KE {max_ke:e} J");

    // The pile's weight is on the walls (dem/walls.csv's loads): over 2000 steps at rest
    // the walls' mean vertical load is the weight within 1e-4 (the pile's momentum change is
    // ~1e-5 of it: KE < 1e-5 of the released energy), mostly on the floor, and the
    // horizontal loads of opposite walls cancel.
    let (before, n0) = w.walls.summed_loads();
    w.run_steps(2000).expect("stable");
    let (after, n1) = w.walls.summed_loads();
    assert_eq!(n1 - n0, 2000, "one load sum per step");
    let mean = |face: &str| {
        let k = after
            .iter()
            .position(|l| l.face.name() == face)
            .unwrap_or_else(|| panic!("a {face} wall"));
        (after[k].force - before[k].force) / 2000.0
    };
    let weight: f64 = w.particles.mass.iter().sum::<f64>() * 9.81;
    let faces = ["x-", "x+", "y-", "y+", "z-"];
    let down: f64 = -faces.iter().map(|f| mean(f).z).sum::<f64>();
    let sideways: dem_node::Vec3 = faces.iter().map(|f| mean(f)).sum();
    eprintln!(
        "pile of {weight:.5} N: walls carry {down:.5} N, the floor {:.5} N; net horizontal {:.2e} N",
        -mean("z-").z,
        sideways.xy().norm()
    );
    assert!(
        (down / weight - 1.0).abs() < 1e-4,
        "walls carry {down} N of {weight} N"
    );
    assert!(-mean("z-").z > 0.5 * weight, "the floor carries the pile");
    assert!(
        sideways.xy().norm() < 1e-4 * weight,
        "net horizontal load {sideways:?}"
    );
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let run = |threads: usize| {
        with_threads(threads, || {
            let mut w = build(threads);
            w.run_steps(3000).expect("stable");
            // Until the block has reached the floor, so the wall loads are compared too.
            let floor_loaded =
                |w: &DemWorld| w.walls.summed_loads().0.iter().any(|l| l.force.z < 0.0);
            while !floor_loaded(&w) && w.time < 0.5 {
                w.run_steps(500).expect("stable");
            }
            (
                w.particles.x.clone(),
                w.particles.v.clone(),
                w.particles.omega.clone(),
                w.dissipated,
                w.walls.summed_loads(),
            )
        })
    };
    let (x1, v1, w1, d1, l1) = run(1);
    let (x2, v2, w2, d2, l2) = run(2);
    // The wall loads too (dem/walls.csv), and the block has reached the floor by then.
    assert_eq!(l1, l2, "wall loads");
    assert!(l1
        .0
        .iter()
        .any(|l| l.face.name() == "z-" && l.force.z < 0.0));
    assert!(x1.iter().zip(&x2).all(|(a, b)| a
        .iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())));
    assert!(v1.iter().zip(&v2).all(|(a, b)| a
        .iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())));
    assert!(w1.iter().zip(&w2).all(|(a, b)| a
        .iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())));
    assert_eq!(d1.to_bits(), d2.to_bits());
    // And it did something: the block has moved and touched.
    assert!(v1.iter().any(|v| v.norm() > 0.1));
}

/// The same box of beads placed by random sequential addition: their indices follow no
/// order in space, so pairs cross between any two of the force pass's domains (the lattice
/// block's cross only at the planes between them).
fn random_box_scene(threads: usize) -> String {
    beads_scene(
        threads,
        11,
        0.08,
        "{ kind = \"box\", center = [0.015, 0.015], size = [0.024, 0.024], bottom = 0.01, bulk_volume = 1.7e-5, packing = \"random\", packing_fraction = 0.28 }",
    )
}

/// 2, 3 and 5 threads give the bits of one: positions, velocities, spins, the energy
/// dissipated and the wall loads, after 4000 steps of fall and impact, in both orders.
#[test]
fn any_thread_count_gives_the_bits_of_one_thread_in_lattice_or_random_order() {
    type Outcome = (Vec<u64>, u64, String);
    let run = |scene: &str, threads: usize| -> Outcome {
        with_threads(threads, || {
            let mut w = LoadedScene::from_str(scene, "scene.toml")
                .expect("valid scene")
                .build()
                .expect("builds")
                .0;
            w.run_steps(4000).expect("stable");
            let p = &w.particles;
            let bits: Vec<u64> =
                p.x.iter()
                    .chain(&p.v)
                    .chain(&p.omega)
                    .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                    .collect();
            (
                bits,
                w.dissipated.to_bits(),
                format!("{:?}", w.walls.summed_loads()),
            )
        })
    };
    for (name, scene) in [
        ("lattice", block_scene as fn(usize) -> String),
        ("random", random_box_scene),
    ] {
        let one = run(&scene(1), 1);
        assert!(one.0.len() > 3 * 3 * 200, "{name}: beads");
        let w = LoadedScene::from_str(&scene(1), "scene.toml")
            .expect("valid")
            .build()
            .expect("builds")
            .0;
        // Random order: most pairs of the first build join beads far apart in index.
        if name == "random" {
            let far = w
                .neighbors
                .pair_i
                .iter()
                .zip(&w.neighbors.pair_j)
                .filter(|(i, j)| (**j - **i) as usize > w.particles.len() / 5)
                .count();
            assert!(
                far * 2 > w.neighbors.len(),
                "{name}: {far} of {} pairs far apart",
                w.neighbors.len()
            );
        }
        for threads in [2, 3, 5] {
            let other = run(&scene(threads), threads);
            assert!(
                other.0 == one.0,
                "{name}: {threads} threads moved the beads differently"
            );
            assert_eq!(other.1, one.1, "{name}: {threads} threads, dissipation");
            assert_eq!(other.2, one.2, "{name}: {threads} threads, wall loads");
        }
    }
}
