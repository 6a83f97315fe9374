//! Prescribed inflow and fixed-pressure outflow: a plane channel develops the Poiseuille
//! profile, the outflow carries exactly the inflow, and the fully developed pressure drop
//! is the laminar one (dφ/dx = −12 ν U / H²).
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{FluidConfig, FluidSolver};
use fluid_node::Grid;

#[test]
fn a_channel_with_inflow_and_outflow_develops_poiseuille_flow() {
    let (nu, u_in, h) = (0.05, 1.0, 1.0);
    let (nx, nz) = (48, 16);
    let mut b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    b.0[0] = [
        Bc::Inflow {
            velocity: [u_in, 0.0, 0.0],
        },
        Bc::Outflow,
    ];
    b.0[1] = [Bc::Slip, Bc::Slip];
    let grid = Grid::new([nx, 1, nz], [6.0, h / nz as f64, h], [0.0; 3]);
    let mut s =
        FluidSolver::new(FluidConfig::new(grid, b, nu).with_tolerance(1e-10)).expect("valid");
    while s.time < 30.0 {
        s.step().expect("stable");
    }
    let g = s.cfg.grid;
    let flux = |i: usize| {
        (0..nz)
            .map(|k| s.u[0][g.f(0, i, 0, k)] * g.h[2])
            .sum::<f64>()
    };
    // Mass: every cross-section, the outlet included, carries the inflow.
    for i in [nx / 2, nx] {
        assert!(
            (flux(i) - u_in * h).abs() < 1e-6,
            "flux at face {i}: {}",
            flux(i)
        );
    }
    assert!(s.max_continuity_error() < 1e-6);
    // Developed profile at x = 4.5 (face 36): u = 6 U z(1 − z)/H², centre 1.5 U. With 16
    // cells the centre sample sits at z = 0.46875 and 0.53125: 1.4941 U.
    let i = 36;
    let centre = 0.5 * (s.u[0][g.f(0, i, 0, nz / 2 - 1)] + s.u[0][g.f(0, i, 0, nz / 2)]);
    let z = 0.5 - 0.5 * g.h[2];
    let exact = 6.0 * u_in * z * (1.0 - z);
    assert!(
        (centre - exact).abs() < 0.01 * exact,
        "centre {centre}, developed {exact}"
    );
    // Pressure gradient of the developed flow, between cell columns 20 and 30. (Columns
    // 30–40 feel the outflow face at 48: there the round-1 advective form gave 1.5 % above
    // the laminar value, the skew-symmetric form of issue 11 3.7 %; both give 0.7 % on
    // columns 20–30, where the flow is developed and the outlet is 18 columns away.)
    let phi = |i: usize| (0..nz).map(|k| s.phi[g.c(i, 0, k)]).sum::<f64>() / nz as f64;
    let dphi_dx = (phi(30) - phi(20)) / (10.0 * g.h[0]);
    let laminar = -12.0 * nu * u_in / (h * h);
    assert!(
        (dphi_dx - laminar).abs() < 0.03 * laminar.abs(),
        "dφ/dx = {dphi_dx}, laminar {laminar}"
    );
    // The pressure is fixed at the outlet face: the last column sits half a cell above 0.
    assert!(phi(nx - 1) > 0.0 && phi(nx - 1) < -laminar * g.h[0]);
}
