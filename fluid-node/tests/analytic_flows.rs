//! Analytic flows (VALIDATION.md F2–F4) and the still-water checks.
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{FluidConfig, FluidError, FluidSolver};
use fluid_node::Grid;

fn config(grid: Grid, boundaries: Boundaries, nu: f64) -> FluidConfig {
    FluidConfig::new(grid, boundaries, nu).with_tolerance(1e-10)
}

/// Taylor–Green vortex on [0, 2π]² (x–z, one cell across y), ν = 0.01: E(t)/E₀ after time t.
fn taylor_green(n: usize, eps: f64, t_end: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut b = Boundaries::all(Bc::Periodic);
    b.0[1] = [Bc::Slip, Bc::Slip];
    let grid = Grid::new([n, 1, n], [two_pi, two_pi / n as f64, two_pi], [0.0; 3]);
    let mut s = FluidSolver::new(config(grid, b, 0.01)).expect("valid");
    s.set_void_fraction(vec![eps; grid.cells()])
        .expect("valid ε");
    let h = grid.h[0];
    // u = sin x cos z, w = −cos x sin z (divergence-free), sampled on the faces.
    for k in 0..n {
        for i in 0..=n {
            let (x, z) = (i as f64 * h, (k as f64 + 0.5) * h);
            s.u[0][grid.f(0, i, 0, k)] = x.sin() * z.cos();
        }
    }
    for k in 0..=n {
        for i in 0..n {
            let (x, z) = ((i as f64 + 0.5) * h, k as f64 * h);
            s.u[2][grid.f(2, i, 0, k)] = -x.cos() * z.sin();
        }
    }
    let e0 = s.kinetic_energy();
    while s.time < t_end - 1e-12 {
        // Land exactly on t_end.
        let dt = s.next_dt().expect("dt").min(t_end - s.time);
        s.cfg.dt = Some(dt);
        s.step().expect("stable");
        s.cfg.dt = None;
    }
    s.kinetic_energy() / e0
}

#[test]
fn taylor_green_decays_at_the_viscous_rate_and_converges_at_second_order() {
    // E(t)/E₀ = exp(−4νt): 0.960789 at t = 1 (ν = 0.01).
    let exact = (-0.04f64).exp();
    let errs: Vec<f64> = [32, 64, 128]
        .iter()
        .map(|&n| (taylor_green(n, 1.0, 1.0) - exact).abs())
        .collect();
    // Decay rate within 1 % on 64²: rate = −ln(E/E₀)/t against 4ν.
    let rate64 = -(taylor_green(64, 1.0, 1.0)).ln();
    assert!(
        (rate64 / 0.04 - 1.0).abs() < 0.01,
        "rate {rate64} against 0.04"
    );
    let order1 = (errs[0] / errs[1]).log2();
    let order2 = (errs[1] / errs[2]).log2();
    assert!(
        order1 >= 1.8 && order2 >= 1.8,
        "orders {order1} {order2} from errors {errs:?}"
    );
}

#[test]
fn taylor_green_decays_the_same_in_a_uniform_porous_medium() {
    let plain = taylor_green(32, 1.0, 1.0);
    let porous = taylor_green(32, 0.6, 1.0);
    assert!((plain - porous).abs() < 1e-12, "{plain} vs {porous}");
}

/// Channel between no-slip walls at z = 0 and z = H = 1, periodic in x, one cell in y,
/// driven by body force f (m/s²) with optional uniform porosity and linear drag D (1/s).
fn channel(n: usize, nu: f64, f: f64, drag: f64) -> FluidSolver {
    let mut b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    b.0[0] = [Bc::Periodic, Bc::Periodic];
    b.0[1] = [Bc::Slip, Bc::Slip];
    let grid = Grid::new([4, 1, n], [4.0 / n as f64, 1.0 / n as f64, 1.0], [0.0; 3]);
    let mut c = config(grid, b, nu);
    c.body_force = [f, 0.0, 0.0];
    let mut s = FluidSolver::new(c).expect("valid");
    s.drag[0].iter_mut().for_each(|d| *d = drag);
    s
}

/// u at height z on the first column (cell centres at (k + ½)h; linear interpolation).
fn u_at(s: &FluidSolver, z: f64) -> f64 {
    let g = s.cfg.grid;
    let zc = z / g.h[2] - 0.5;
    let k0 = (zc.floor() as usize).min(g.n[2] - 2);
    let t = zc - k0 as f64;
    (1.0 - t) * s.u[0][g.f(0, 0, 0, k0)] + t * s.u[0][g.f(0, 0, 0, k0 + 1)]
}

fn run_to(s: &mut FluidSolver, t_end: f64) {
    while s.time < t_end - 1e-12 {
        let dt = s.next_dt().expect("dt").min(t_end - s.time);
        s.cfg.dt = Some(dt);
        s.step().expect("stable");
        s.cfg.dt = None;
    }
}

#[test]
fn plane_poiseuille_start_up_matches_the_series_solution_within_1_percent() {
    // u_max = f H²/(8ν) = 1 with ν = 0.1, H = 1 → f = 0.8. VALIDATION.md F3.
    let mut s = channel(16, 0.1, 0.8, 0.0);
    run_to(&mut s, 0.5); // ν t / H² = 0.05
    assert!(
        (u_at(&s, 0.5) - 0.37039).abs() < 0.01,
        "u(H/2) = {}",
        u_at(&s, 0.5)
    );
    assert!(
        (u_at(&s, 0.25) - 0.30416).abs() < 0.01,
        "u(H/4) = {}",
        u_at(&s, 0.25)
    );
    run_to(&mut s, 2.0); // ν t / H² = 0.2
    assert!(
        (u_at(&s, 0.5) - 0.85664).abs() < 0.01,
        "u(H/2) = {}",
        u_at(&s, 0.5)
    );
    assert!(
        (u_at(&s, 0.25) - 0.64863).abs() < 0.01,
        "u(H/4) = {}",
        u_at(&s, 0.25)
    );
}

#[test]
fn brinkman_channel_matches_the_analytic_profile_within_1_percent() {
    // u/u_D = 1 − cosh(λ(z − H/2))/cosh(λH/2), u_D = f/D, λ = √(D/ν). VALIDATION.md F4.
    for (lh, centre, flow) in [(5.0f64, 0.836929, 0.605354), (10.0, 0.986525, 0.800018)] {
        let nu = 0.1;
        let drag = lh * lh * nu; // λ² ν with H = 1
        let f = drag; // u_D = 1
        let mut s = channel(32, nu, f, drag);
        // The slowest mode decays at D + νπ²/H²: twenty of its e-folding times.
        run_to(&mut s, 20.0 / (drag + nu * std::f64::consts::PI.powi(2)));
        let g = s.cfg.grid;
        let q: f64 = (0..g.n[2]).map(|k| s.u[0][g.f(0, 0, 0, k)] * g.h[2]).sum();
        assert!(
            (u_at(&s, 0.5) - centre).abs() < 0.01 * centre,
            "λH = {lh}: centre {}",
            u_at(&s, 0.5)
        );
        assert!((q - flow).abs() < 0.01 * flow, "λH = {lh}: Q = {q}");
    }
}

#[test]
fn still_water_stays_still_even_with_a_nonuniform_void_fraction() {
    let b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    let grid = Grid::new([8, 8, 16], [0.1, 0.1, 0.2], [0.0; 3]);
    let mut c = config(grid, b, 1e-6);
    c.dt = Some(1e-3);
    let mut s = FluidSolver::new(c).expect("valid");
    // A packed layer (ε = 0.4) under clear water, with a smooth transition.
    let eps: Vec<f64> = (0..grid.cells())
        .map(|cell| {
            let k = cell / 64;
            0.4 + 0.6 / (1.0 + (-(k as f64 - 6.0)).exp())
        })
        .collect();
    s.set_void_fraction(eps).expect("valid ε");
    for _ in 0..200 {
        s.step().expect("stable");
    }
    let umax = s.u.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert_eq!(umax, 0.0, "spurious current {umax}");
}

#[test]
fn bad_input_is_refused_with_a_clear_error() {
    let b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    let g = Grid::new([8, 8, 8], [1.0; 3], [0.0; 3]);
    let e = FluidSolver::new(config(g, b, 0.0)).expect_err("ν = 0");
    assert_eq!(
        e.to_string(),
        "invalid fluid input: viscosity is 0; must be a finite number > 0"
    );
    let e = FluidSolver::new(config(Grid::new([0, 8, 8], [1.0; 3], [0.0; 3]), b, 1e-3))
        .expect_err("no cells");
    assert!(e.to_string().contains("grid has zero cells"), "{e}");
    let mut s = FluidSolver::new(config(g, b, 1e-3)).expect("valid");
    let e = s
        .set_void_fraction(vec![1.2; g.cells()])
        .expect_err("ε > 1");
    assert!(
        e.to_string()
            .contains("void fraction 1.2 in cell 0 is outside (0, 1]"),
        "{e}"
    );
    // A fixed step above the diffusion limit h²/(6ν) = 2.6 s cannot be met.
    s.cfg.dt = Some(10.0);
    match s.step() {
        Err(FluidError::StepTooLarge { reason, .. }) => assert_eq!(reason, "explicit diffusion"),
        other => panic!("{other:?}"),
    }
    let mut p = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    p.0[0][0] = Bc::Periodic;
    let e = FluidSolver::new(config(g, p, 1e-3)).expect_err("half periodic");
    assert!(
        e.to_string()
            .contains("axis x has a periodic face opposite a non-periodic one"),
        "{e}"
    );
}

#[test]
fn darcy_plug_pressure_drop_is_drag_times_flow_even_with_stiff_drag() {
    // A column with inflow U at the bottom and a porous plug of drag D (1/s) in its middle
    // third; steady state: u = U everywhere (continuity, ε = 1) and ∂φ/∂z = −D U in the
    // plug, so Δφ = D U L. D Δt ≫ 1 here: the pressure correction must carry the same
    // 1/(1 + Δt D) factor as the implicit drag, or the drop comes out (1 + Δt D) times too
    // small.
    let mut b = Boundaries::all(Bc::Slip);
    b.0[2] = [
        Bc::Inflow {
            velocity: [0.0, 0.0, 0.01],
        },
        Bc::Outflow,
    ];
    let n = 30;
    let grid = Grid::new([2, 2, n], [0.02, 0.02, 0.3], [0.0; 3]);
    let mut c = config(grid, b, 1e-4);
    c.dt = Some(2e-3);
    let mut s = FluidSolver::new(c).expect("valid");
    let d = 5e4; // D Δt = 100
    let g = s.cfg.grid;
    for k in 0..=n {
        for j in 0..2 {
            for i in 0..2 {
                if (10..=20).contains(&k) && k > 10 {
                    s.drag[2][g.f(2, i, j, k)] = d;
                }
            }
        }
    }
    for _ in 0..400 {
        s.step().expect("stable");
    }
    // Plug faces k = 11..=20: 10 faces × h = 0.1 m of drag.
    let phi = |k: usize| s.phi[g.c(0, 0, k)];
    let drop = phi(5) - phi(25);
    let expected = d * 0.01 * 0.1;
    assert!(
        (drop / expected - 1.0).abs() < 0.01,
        "Δφ = {drop}, D U L = {expected}"
    );
    assert!(s.max_continuity_error() < 1e-8);
}

#[test]
fn a_periodic_box_with_local_drag_keeps_its_pressure_solve_converging() {
    // Non-uniform drag in a fully periodic box (the coupled case: drag only near a
    // particle); the drag-weighted pressure operator must stay symmetric.
    let grid = Grid::new([4, 4, 4], [8e-3; 3], [0.0; 3]);
    let mut c = config(grid, Boundaries::all(Bc::Periodic), 1.5e-3);
    c.dt = Some(4e-4);
    let mut s = FluidSolver::new(c).expect("valid");
    let g = s.cfg.grid;
    for a in 0..3 {
        s.drag[a][g.f(a, 1, 2, 1)] = 4e3;
        s.drag[a][g.f(a, 2, 2, 1)] = 4e3;
        s.source[a][g.f(a, 1, 2, 1)] = 50.0;
    }
    for _ in 0..50 {
        s.step().expect("pressure solve converges");
    }
    assert!(s.max_continuity_error() < 1e-8);
}

#[test]
fn stiff_drag_over_a_jumping_void_fraction_damps_the_flow() {
    // A packed-bed-like ε field (0.4–1 cell to cell), drag D ∝ (1 − ε)/ε up to D Δt ≈ 1e4,
    // a light viscous fluid, and a disturbance: every speed must decay, not grow.
    let mut b = Boundaries::all(Bc::Slip);
    b.0[2] = [Bc::Inflow { velocity: [0.0; 3] }, Bc::Outflow];
    let grid = Grid::new([5, 5, 22], [0.01, 0.01, 0.044], [0.0, 0.0, -0.004]);
    let mut c = config(grid, b, 1.5e-4);
    c.dt = Some(5e-4);
    let mut s = FluidSolver::new(c).expect("valid");
    let g = s.cfg.grid;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let eps: Vec<f64> = (0..g.cells())
        .map(|c| {
            if c / 25 >= 2 && c / 25 < 15 {
                0.4 + 0.5 * rnd()
            } else {
                1.0
            }
        })
        .collect();
    s.set_void_fraction(eps).expect("ε");
    for a in 0..3 {
        let ef = s.face_void_fraction(a).to_vec();
        s.drag[a] = ef
            .iter()
            .map(|e| 2e7 * (1.0 - e) * (1.0 - e) / (e * e) / 10.0)
            .collect();
        let d = g.face_dims(a);
        for (f, u) in s.u[a].iter_mut().enumerate() {
            let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
            if idx[a] > 0 && idx[a] < g.n[a] {
                *u = 0.01 * (rnd() - 0.5); // interior faces only: walls stay shut
            }
        }
    }
    let mut umax = Vec::new();
    for _ in 0..200 {
        s.step().expect("stable");
        umax.push(s.u.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs())));
    }
    // Viscous decay over 0.1 s (h²/ν = 0.027 s) and drag: at least a factor 10.
    assert!(umax[199] < 0.1 * umax[0], "{} -> {}", umax[0], umax[199]);
}
