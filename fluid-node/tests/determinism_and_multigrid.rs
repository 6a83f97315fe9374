//! Bit-identical results on 1 and 2 threads; pressure iterations that do not grow with the
//! grid on the real projection problem; mass conservation every step.
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{FluidConfig, FluidSolver};
use fluid_node::Grid;

fn cavity3d(n: usize) -> FluidSolver {
    let mut b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    b.0[2][1] = Bc::NoSlip {
        velocity: [1.0, 0.0, 0.0],
    };
    FluidSolver::new(
        FluidConfig::new(Grid::new([n, n, n], [1.0; 3], [0.0; 3]), b, 0.01).with_tolerance(1e-8),
    )
    .expect("valid")
}

fn on_threads<R: Send>(t: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(t)
        .build()
        .expect("pool")
        .install(f)
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let run = |t| {
        on_threads(t, || {
            let mut s = cavity3d(32);
            for _ in 0..10 {
                s.step().expect("stable");
            }
            (s.u.clone(), s.phi.clone())
        })
    };
    let (u1, p1) = run(1);
    let (u2, p2) = run(2);
    for a in 0..3 {
        assert!(
            u1[a]
                .iter()
                .zip(&u2[a])
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "component {a}"
        );
    }
    assert!(p1.iter().zip(&p2).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(
        u1[0].iter().any(|v| v.abs() > 1e-3),
        "the lid moved the fluid"
    );
}

#[test]
fn pressure_iterations_do_not_grow_from_32_to_128_cubed_and_mass_is_conserved() {
    // First step from rest: the hardest solve (no warm start).
    let first = |n: usize| {
        let mut s = cavity3d(n);
        s.step().expect("stable");
        assert!(
            s.max_continuity_error() < 1e-6,
            "n = {n}: continuity {}",
            s.max_continuity_error()
        );
        s.last_pressure.iterations
    };
    let (i32_, i64_, i128_) = (first(32), first(64), first(128));
    assert!(i128_ <= i32_ + 3, "iterations {i32_} {i64_} {i128_}");
    // Every step of a run keeps ∇·(εu) at the solver tolerance.
    let mut s = cavity3d(16);
    for _ in 0..50 {
        s.step().expect("stable");
        assert!(
            s.max_continuity_error() < 1e-6,
            "step {}: {}",
            s.steps,
            s.max_continuity_error()
        );
    }
}
