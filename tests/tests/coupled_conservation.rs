//! Momentum conservation of the coupled step (both sides in one process, the code the
//! nodes run): one sphere (d = h/3) moving through a fully periodic box of a light fluid, no
//! gravity. The particle's momentum plus the fluid's ∫ρ ε u dV stays constant while drag
//! brings the two to a common velocity. The explicit exchange hands over exactly the
//! particle's impulse (what remains is the fluid's own ε-weighted pressure and the
//! non-conservative form of its momentum equation); the semi-implicit one also lags: the
//! fluid is dragged by the particle velocity at the start of the interval, the particle by
//! the fluid velocity at its end, an error of first order in the interval.
use dem_node::coupling::participant::{DemParticipant, Unobserved};
use dem_node::coupling::port::FluidSetup;
use dem_node::coupling::spec::{CouplingSpec, ForceUpdate, MomentumExchange, Scheme};
use dem_node::coupling::void_fraction::VoidFractionMethod;
use dem_node::coupling::CouplingPlan;
use dem_node::coupling::FluidGrid;
use dem_node::drag::{DragLaw, FluidProps};
use dem_node::material::Material;
use dem_node::particles::{NewParticle, Particles};
use dem_node::world::{DemWorld, WorldConfig};
use dem_node::Vec3;
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::coupled::FluidSide;
use fluid_node::solver::{FluidConfig, FluidSolver};
use fluid_node::Grid;
use plunge_launch::in_process::InProcessFluid;

fn fluid_momentum(s: &FluidSolver, rho: f64) -> Vec3 {
    let g = s.cfg.grid;
    let v = g.h[0] * g.h[1] * g.h[2];
    let m = [0, 1, 2].map(|a| {
        s.u[a]
            .iter()
            .zip(s.face_void_fraction(a))
            .enumerate()
            // Periodic: the last face along a is the first one again.
            .filter(|(f, _)| {
                let d = g.face_dims(a);
                let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
                idx[a] < g.n[a]
            })
            .map(|(_, (u, e))| rho * e * u * v)
            .sum::<f64>()
    });
    Vec3::new(m[0], m[1], m[2])
}

/// (start, particle, fluid) momentum after 0.2 s.
fn run(momentum: MomentumExchange, pg: bool, substeps: u32) -> (Vec3, Vec3, Vec3) {
    let rho = 10.0;
    let n = [4, 4, 4];
    let h = 2e-3;
    let fluid = FluidSolver::new(
        FluidConfig::new(
            Grid::new(n, [4.0 * h; 3], [0.0; 3]),
            Boundaries::all(Bc::Periodic),
            1.5e-3,
        )
        .with_tolerance(1e-12),
    )
    .expect("fluid");
    let mut p = Particles::default();
    p.push(NewParticle {
        x: Vec3::new(3.1e-3, 4.2e-3, 3.7e-3),
        v: Vec3::new(0.02, -0.01, 0.03),
        omega: Vec3::zeros(),
        radius: 3e-4,
        density: 2420.0,
        material: 0,
        set: 0,
    });
    let glass = Material::glass(1e7, 0.25, 2420.0);
    let dt = 1e-4;
    let mut dem = DemWorld::new(
        WorldConfig {
            materials: vec![glass],
            models: Default::default(),
            domain_lo: Vec3::repeat(-1.0),
            domain_hi: Vec3::repeat(1.0),
            walls: vec![],
            gravity: Vec3::zeros(),
            dt,
            skin: 5e-4,
            max_initial_overlap: 0.05,
            plates: Vec::new(),
        },
        p,
    )
    .expect("dem");
    let spec = CouplingSpec {
        scheme: Scheme::Serial,
        substeps,
        drag: Some(DragLaw::SchillerNaumann),
        buoyancy: false,
        pressure_gradient: pg,
        added_mass: 0.0,
        void_fraction: VoidFractionMethod::Divided { divisions: 5 },
        momentum,
        min_void_fraction: 0.05,
        fluid_forces: ForceUpdate::EveryStep,
        coarse_grain: Vec::new(),
        kernel: None,
    };
    let setup = FluidSetup {
        grid: FluidGrid {
            origin: Vec3::zeros(),
            h: Vec3::repeat(h),
            n,
        },
        grid_id: 0,
        fluid: FluidProps {
            density: rho,
            viscosity: 1.5e-3 * rho,
        },
    };
    // The DEM participant the node runs, against the fluid side behind the in-process port.
    let plan = CouplingPlan::new(dt, substeps, 2000);
    let mut dem_side = DemParticipant::initialize(spec, setup, plan);
    let mut port = InProcessFluid(FluidSide {
        solver: fluid,
        density: rho,
        interval: plan.interval(),
        ramp: None,
    });
    let m0 = dem.particles.mass[0] * dem.particles.v[0];
    while !dem_side.done() {
        dem_side
            .advance(&mut dem, &mut port, u64::from(substeps), &mut Unobserved)
            .expect("coupling step");
    }
    assert_eq!(dem.step, 2000, "the plan's steps and no more");
    let mp = dem.particles.mass[0] * dem.particles.v[0];
    (m0, mp, fluid_momentum(&port.0.solver, rho))
}

/// |p_particle + p_fluid − p_start| / |p_start − p_particle| (the error per exchanged momentum).
fn relative_error(m: (Vec3, Vec3, Vec3)) -> f64 {
    let (m0, mp, mf) = m;
    assert!(
        mp.norm() < 0.2 * m0.norm(),
        "too little exchanged: {mp:?} of {m0:?}"
    );
    (mp + mf - m0).norm() / (m0 - mp).norm()
}

#[test]
fn the_explicit_exchange_conserves_the_total_momentum() {
    for pg in [false, true] {
        let e = relative_error(run(MomentumExchange::Explicit, pg, 5));
        eprintln!("explicit, pressure-gradient force {pg}: relative error {e:.2e}");
        assert!(e < 0.01, "explicit exchange: {e}");
    }
}

#[test]
fn the_semi_implicit_exchange_converges_to_conservation_at_first_order() {
    let coarse = relative_error(run(MomentumExchange::SemiImplicit, true, 5));
    let fine = relative_error(run(MomentumExchange::SemiImplicit, true, 1));
    eprintln!(
        "semi-implicit: relative error {coarse:.3e} (5 DEM steps per exchange), {fine:.3e} (1)"
    );
    assert!(coarse < 0.3, "{coarse}");
    // First order: five times shorter intervals, about five times smaller error.
    assert!(coarse / fine > 3.0, "{coarse} / {fine}");
}
