//! The kinetic-energy budget of the volume-averaged momentum equation (docs/fluid-model.md,
//! "Kinetic-energy budget"; issue 11). Over a resting bed — ε(x) fixed, ∂ε/∂t = 0, no
//! source, no drag, almost no viscosity — nothing may add energy: pressure does no work
//! (Σ ε u·∇φ = −Σ φ ∇·(εu) = 0), so the water's energy `½ Σ ε u²` can only fall. The
//! round-1 advective form grows it; the skew-symmetric form holds it.
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{Advection, FluidConfig, FluidSolver};
use fluid_node::Grid;

/// A tank like the hard cases' (no-slip walls and floor, slip lid), 12 x 12 x 24 cells of
/// 4 mm, over a bed of varying porosity: ε ≈ 0.4 in the bottom third with ±0.1 of
/// cell-to-cell noise (the granular texture of a real bed), a two-cell ramp to 1 above.
fn bed_tank(advection: Advection, nu: f64, cfl: f64) -> FluidSolver {
    let n = [12, 12, 24];
    let grid = Grid::new(n, [0.048, 0.048, 0.096], [0.0; 3]);
    let wall = Bc::NoSlip { velocity: [0.0; 3] };
    let b = Boundaries([[wall, wall], [wall, wall], [wall, Bc::Slip]]);
    let cfg = FluidConfig {
        cfl,
        advection,
        ..FluidConfig::new(grid, b, nu).with_tolerance(1e-11)
    };
    let mut s = FluidSolver::new(cfg).expect("valid config");
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut eps = vec![1.0; grid.cells()];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let base = match k {
                    0..=7 => 0.4,
                    8 => 0.6,
                    9 => 0.8,
                    _ => 1.0,
                };
                let noise = if k <= 9 { 0.2 * rnd() } else { 0.0 };
                eps[grid.c(i, j, k)] = base + noise;
            }
        }
    }
    s.set_void_fraction(eps).expect("valid ε");
    // A random flow of about 0.1 m/s (the water over the settled bed of issue 11 moved at
    // 0.09 m/s); the first step projects it onto ∇·(εu) = 0.
    for a in 0..3 {
        let d = grid.face_dims(a);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let idx = [i, j, k];
                    if idx[a] == 0 || idx[a] == n[a] {
                        continue;
                    }
                    s.u[a][grid.f(a, i, j, k)] = 0.2 * rnd();
                }
            }
        }
    }
    s
}

/// The water's energy after the projecting first step, and its largest and last values over
/// the following `t_end` seconds (relative to the first).
fn energy_growth(advection: Advection, nu: f64, cfl: f64, t_end: f64) -> (f64, f64, f64) {
    let mut s = bed_tank(advection, nu, cfl);
    s.step().expect("first step");
    let e0 = s.kinetic_energy();
    let mut peak: f64 = e0;
    while s.time < t_end {
        s.step().expect("step");
        let e = s.kinetic_energy();
        assert!(e.is_finite(), "non-finite energy at t = {}", s.time);
        peak = peak.max(e);
    }
    (e0, peak / e0, s.kinetic_energy() / e0)
}

#[test]
fn over_a_resting_bed_the_skew_symmetric_form_never_adds_energy() {
    // ν = 1e-9: cell Reynolds number 4e5, no viscous help, so only the time integration is
    // left: Adams–Bashforth 2 on a skew operator gains (λΔt)⁴/4 per step, which the
    // projection's loss outweighs at CFL 0.25 (measured: +0.02 % at 1.5 s; at CFL 0.125,
    // −0.13 %; at CFL 0.5, +2 % in 2 s, docs/fluid-model.md). Over 2 s (about 400 steps)
    // the energy must not rise by 0.1 %.
    let (_, peak, end) = energy_growth(Advection::Central, 1e-9, 0.25, 2.0);
    assert!(peak < 1.001, "energy rose to {peak} of its start");
    assert!(end <= peak, "end {end}");
}

#[test]
fn the_round_one_advective_form_grows_the_same_flow() {
    // The mechanism of issue 11, kept as evidence: the same tank and flow under the
    // advective form (u·∇)u, whose discrete operator is not skew in the ε-weighted norm
    // where ε varies, gains energy that no term supplies.
    // Same step as above; it grows until the run diverges.
    let mut s = bed_tank(Advection::CentralAdvective, 1e-9, 0.25);
    s.step().expect("first step");
    let e0 = s.kinetic_energy();
    let mut peak: f64 = 1.0;
    while s.time < 2.0 {
        match s.step() {
            Ok(_) if s.kinetic_energy().is_finite() => peak = peak.max(s.kinetic_energy() / e0),
            _ => {
                peak = f64::INFINITY;
                break;
            }
        }
    }
    assert!(
        peak > 1.05,
        "the advective form should have grown: peak {peak}"
    );
}

#[test]
fn with_water_viscosity_the_energy_falls_monotonically_after_the_first_steps() {
    // ν of water: every term now dissipates or moves energy; it falls step by step.
    // At the default CFL 0.5.
    let mut s = bed_tank(Advection::Central, 1.0e-6, 0.5);
    s.step().expect("first step");
    let mut last = s.kinetic_energy();
    while s.time < 1.0 {
        s.step().expect("step");
        let e = s.kinetic_energy();
        assert!(
            e <= last * (1.0 + 1e-9),
            "energy rose at t = {}: {e} > {last}",
            s.time
        );
        last = e;
    }
}
