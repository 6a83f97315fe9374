//! Lid-driven cavity in the quasi-2D mode (one cell across y, slip walls on the y faces)
//! against Ghia, Ghia & Shin (1982), VALIDATION.md F1.
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{FluidConfig, FluidSolver};
use fluid_node::Grid;

/// Ghia et al. Table I: u on the vertical centreline, (y, Re 100, Re 1000); lid row excluded.
const GHIA_U: [(f64, f64, f64); 11] = [
    (0.9766, 0.84123, 0.65928),
    (0.9531, 0.68717, 0.46604),
    (0.8516, 0.23151, 0.33304),
    (0.7344, 0.00332, 0.18719),
    (0.6172, -0.13641, 0.05702),
    (0.5000, -0.20581, -0.06080),
    (0.4531, -0.21090, -0.10648),
    (0.2813, -0.15662, -0.27805),
    (0.1719, -0.10150, -0.38289),
    (0.1016, -0.06434, -0.29730),
    (0.0625, -0.04192, -0.20196),
];

/// Quasi-2D cavity in x–z (z is Ghia's y), lid at z = 1 moving in +x.
fn cavity(n: usize, re: f64) -> FluidSolver {
    let mut b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    b.0[1] = [Bc::Slip, Bc::Slip];
    b.0[2][1] = Bc::NoSlip {
        velocity: [1.0, 0.0, 0.0],
    };
    FluidSolver::new(
        FluidConfig::new(
            Grid::new([n, 1, n], [1.0, 1.0 / n as f64, 1.0], [0.0; 3]),
            b,
            1.0 / re,
        )
        .with_tolerance(1e-8),
    )
    .expect("valid cavity")
}

/// Run to steady state: until the largest change of u over 1 time unit is below `tol`.
fn run_steady(s: &mut FluidSolver, tol: f64, t_max: f64) {
    let mut last = s.u[0].clone();
    let mut next_check = 1.0;
    while s.time < t_max {
        s.step().expect("stable step");
        if s.time >= next_check {
            let change = s.u[0]
                .iter()
                .zip(&last)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if change < tol {
                return;
            }
            last.clone_from(&s.u[0]);
            next_check += 1.0;
        }
    }
    panic!("not steady by t = {t_max}");
}

/// u on x = 0.5 interpolated to height z (u faces at x = i h; centres at z = (k + ½) h).
fn centreline_u(s: &FluidSolver, z: f64) -> f64 {
    let g = s.cfg.grid;
    let n = g.n[2];
    let i = g.n[0] / 2;
    let zc = z / g.h[2] - 0.5;
    let k0 = (zc.floor() as usize).min(n - 2);
    let t = zc - k0 as f64;
    let u = |k: usize| s.u[0][g.f(0, i, 0, k)];
    (1.0 - t) * u(k0) + t * u(k0 + 1)
}

fn max_deviation(s: &FluidSolver, col: usize) -> f64 {
    GHIA_U
        .iter()
        .map(|row| {
            let reference = if col == 1 { row.1 } else { row.2 };
            (centreline_u(s, row.0) - reference).abs()
        })
        .fold(0.0, f64::max)
}

/// Run the cavity to steady state and check it against Ghia's column (1: Re 100, 2: Re 1000)
/// within `tol`, and continuity to the solver tolerance.
fn assert_matches_ghia(n: usize, re: f64, col: usize, t_max: f64, tol: f64) {
    let mut s = cavity(n, re);
    run_steady(&mut s, 1e-3, t_max);
    let dev = max_deviation(&s, col);
    eprintln!(
        "Re {re}, {n}²: max deviation {dev} at t = {}, steps {}",
        s.time, s.steps
    );
    assert!(
        dev <= tol,
        "Re {re}, {n}²: max deviation {dev} at t = {}",
        s.time
    );
    assert!(
        s.max_continuity_error() < 1e-5,
        "{}",
        s.max_continuity_error()
    );
}

#[test]
fn cavity_re_100_matches_ghia_within_0_02_on_64_squared() {
    // VALIDATION.md allows ≥ 128²; the coarser grid is the harder test of the same tolerance
    // (OpenFOAM's icoFoam: 0.0034 at 64²).
    assert_matches_ghia(64, 100.0, 1, 60.0, 0.02);
}

#[test]
fn cavity_re_100_matches_ghia_within_0_02_on_128_squared() {
    // The VALIDATION.md grid (≈ 45 s here).
    assert_matches_ghia(128, 100.0, 1, 60.0, 0.02);
}

#[test]
fn cavity_re_1000_matches_ghia_within_0_03_on_128_squared() {
    // VALIDATION.md F1, Re = 1000 (≈ 85 s here).
    assert_matches_ghia(128, 1000.0, 2, 150.0, 0.03);
}
