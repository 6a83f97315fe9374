//! Decision 69: the pressure solve starts from φ extrapolated linearly in time from the
//! last two steps. A pressure that grows linearly in time is then guessed exactly, and the
//! solve has nothing left to do.
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{FluidConfig, FluidSolver};
use fluid_node::Grid;

/// Water at rest in a closed box, pushed down by a uniform momentum source that grows
/// linearly in time, S_z = −c t: the pressure holds it (∇φ = S, u stays 0), so φ grows
/// linearly in time and its extrapolation from two steps is exact.
#[test]
fn a_pressure_growing_linearly_in_time_is_guessed_exactly() {
    let n = [8, 8, 16];
    let grid = Grid::new(n, [0.08, 0.08, 0.16], [0.0; 3]);
    let b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    let tolerance = 1e-8;
    let mut cfg = FluidConfig {
        dt: Some(1e-3),
        ..FluidConfig::new(grid, b, 1e-6).with_tolerance(tolerance)
    };
    cfg.poisson.extrapolated_guess = true;
    let mut s = FluidSolver::new(cfg).expect("valid");
    let c = 50.0; // m/s³
    let mut iterations = Vec::new();
    for step in 0..12 {
        let t = (step + 1) as f64 * 1e-3;
        s.source[2].iter_mut().for_each(|v| *v = -c * t);
        s.step().expect("step");
        iterations.push(s.last_pressure.iterations);
    }
    eprintln!("iterations per step: {iterations:?}");
    // The first step starts from φ = 0 and has nothing to extrapolate from; from the second
    // on, φ⁰ = 0 (no source at t = 0) and φ¹ give the line exactly. A warm start from the
    // last φ alone would be half of φ² wrong (relative residual 0.5) and iterate.
    assert!(iterations[0] > 0, "{iterations:?}");
    assert!(iterations[1..].iter().all(|&i| i == 0), "{iterations:?}");
    // The water stayed at rest, held by the pressure.
    let umax = s.u[2].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(umax < 1e-9, "u_z up to {umax}");
}
