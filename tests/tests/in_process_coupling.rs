//! Two-way coupling in one process: the DEM world and the fluid solver exchange void
//! fraction, momentum source and velocity every coupling step as encoded `plunge-proto`
//! frames (the wire contract, without the transport). One 3 mm glass bead settles in still
//! water in a 8 × 8 × 40 cm tank with 1 cm cells (≥ 20 d wide, cells ≥ 3 d: VALIDATION.md P1).
use dem_node::coupling::fluid_forces::{FluidForces, ForceUpdate, FrozenFluid};
use dem_node::coupling::interpolate::FaceVelocity;
use dem_node::coupling::momentum_source::momentum_source;
use dem_node::coupling::void_fraction::{solid_volume, void_fraction, VoidFractionMethod};
use dem_node::coupling::FluidGrid;
use dem_node::drag::{DragLaw, FluidProps};
use dem_node::material::Material;
use dem_node::particles::{NewParticle, Particles};
use dem_node::world::{DemWorld, WorldConfig};
use dem_node::Vec3;
use fluid_node::bc::{Bc, Boundaries};
use fluid_node::solver::{FluidConfig, FluidSolver};
use fluid_node::Grid;
use plunge_proto::msg::FieldFrame;
use plunge_proto::{decode_frame, encode_frame, field_values, make_field};

const WATER: FluidProps = FluidProps {
    density: 998.2,
    viscosity: 1.0016e-3,
};
const RUN: &str = "in-process-test";

fn frame(step: u64, fields: Vec<plunge_proto::msg::Field>) -> Vec<u8> {
    encode_frame(FieldFrame {
        run_id: RUN.into(),
        step,
        fields,
        ..Default::default()
    })
}

/// What one bead's coupled settling gave.
struct Settling {
    /// The bead's sinking speed after each coupling step (m/s).
    speeds: Vec<f64>,
    /// The fluid's largest vertical face speed at the end (m/s).
    umax: f64,
    /// The largest continuity error of any step (1/s).
    continuity: f64,
}

/// 300 coupling steps (0.6 s) of the bead, the pressure solved to `tolerance` (from the
/// extrapolated guess of decision 69 when `extrapolated`), its fluid forces evaluated as
/// `update` says.
fn settle(tolerance: f64, extrapolated: bool, update: ForceUpdate) -> Settling {
    let (n, h) = ([8, 8, 40], 0.01);
    let grid = FluidGrid {
        origin: Vec3::zeros(),
        h: Vec3::repeat(h),
        n,
    };
    let mut b = Boundaries::all(Bc::NoSlip { velocity: [0.0; 3] });
    b.0[2][1] = Bc::Slip; // rigid water surface
    let dt_fluid = 2e-3;
    let mut cfg = FluidConfig {
        dt: Some(dt_fluid),
        ..FluidConfig::new(
            Grid::new(n, [0.08, 0.08, 0.40], [0.0; 3]),
            b,
            WATER.viscosity / WATER.density,
        )
        .with_tolerance(tolerance)
    };
    cfg.poisson.extrapolated_guess = extrapolated;
    let mut fluid = FluidSolver::new(cfg).expect("fluid");

    let glass = Material::glass(1e7, 0.25, 2420.0);
    let mut p = Particles::default();
    let d = 3e-3;
    p.push(NewParticle {
        x: Vec3::new(0.04, 0.04, 0.35),
        v: Vec3::zeros(),
        omega: Vec3::zeros(),
        radius: d / 2.0,
        density: 2420.0,
        material: 0,
        set: 0,
    });
    let substeps = 20;
    let mut dem = DemWorld::new(
        WorldConfig {
            materials: vec![glass],
            models: Default::default(),
            domain_lo: Vec3::zeros(),
            domain_hi: Vec3::new(0.08, 0.08, 0.40),
            walls: vec![],
            gravity: Vec3::new(0.0, 0.0, -9.81),
            dt: dt_fluid / substeps as f64,
            skin: 5e-4,
            max_initial_overlap: 0.05,
            plates: Vec::new(),
        },
        p,
    )
    .expect("dem");

    let method = VoidFractionMethod::Divided { divisions: 5 };
    let vp = dem.particles.volume(0);
    let mut eps_old: Option<Vec<f64>> = None;
    let mut speeds = Vec::new();
    let mut continuity = 0.0f64;
    for step in 0..300u64 {
        // DEM → fluid: ε, ∂ε/∂t and the momentum source, as a frame.
        let solid = solid_volume(&dem.particles, &grid, method);
        let (eps, clipped) = void_fraction(&solid, &grid, 0.05);
        assert_eq!(clipped, 0.0);
        let ledger_volume: f64 = solid.iter().sum();
        assert!(
            (ledger_volume - vp).abs() < 1e-15,
            "volume ledger {ledger_volume} vs {vp}"
        );
        let drag: Vec<Vec3> = (0..dem.particles.len())
            .map(|i| {
                dem.particles.drag_coeff[i] * (dem.particles.fluid_velocity[i] - dem.particles.v[i])
            })
            .collect();
        let src = momentum_source(&grid, &dem.particles.x, &drag);
        let deps: Vec<f64> = match &eps_old {
            Some(old) => eps
                .iter()
                .zip(old)
                .map(|(e, o)| (e - o) / dt_fluid)
                .collect(),
            None => vec![0.0; eps.len()],
        };
        let bytes = frame(
            step,
            vec![
                make_field("void_fraction", &eps),
                make_field("void_fraction_rate", &deps),
                make_field("momentum_source_x", &src[0]),
                make_field("momentum_source_y", &src[1]),
                make_field("momentum_source_z", &src[2]),
            ],
        );
        eps_old = Some(eps);

        // Fluid side: decode, advance, answer with the face velocities.
        let got = decode_frame(&bytes, RUN).expect("valid frame");
        fluid
            .set_void_fraction(field_values(&got, "void_fraction").expect("ε"))
            .expect("ε in range");
        fluid.deps_dt = field_values(&got, "void_fraction_rate").expect("dε/dt");
        for (a, name) in [
            "momentum_source_x",
            "momentum_source_y",
            "momentum_source_z",
        ]
        .iter()
        .enumerate()
        {
            // N/m³ → per unit fluid mass.
            fluid.source[a] = field_values(&got, name)
                .expect("source")
                .iter()
                .map(|s| s / WATER.density)
                .collect();
        }
        fluid.step().expect("fluid step");
        let reply = frame(
            step,
            vec![
                make_field("velocity_x", &fluid.u[0]),
                make_field("velocity_y", &fluid.u[1]),
                make_field("velocity_z", &fluid.u[2]),
                make_field("void_fraction", &fluid.eps),
            ],
        );

        // DEM side: freeze the received fluid and take the sub-steps.
        let got = decode_frame(&reply, RUN).expect("valid reply");
        let velocity = FaceVelocity {
            u: ["velocity_x", "velocity_y", "velocity_z"]
                .map(|k| field_values(&got, k).expect("velocity")),
        };
        dem.set_fluid(Some(FluidForces {
            fluid: WATER,
            drag: Some(DragLaw::SchillerNaumann),
            buoyancy: true,
            pressure_gradient: false, // this frame carries no ∇p′
            added_mass: Some(0.5),
            coarse_grain: Vec::new(),
            update,
            state: FrozenFluid::Grid {
                grid,
                velocity,
                void_fraction: field_values(&got, "void_fraction").expect("ε"),
                own_solid: None,
                pressure_gradient: None,
            },
        }));
        dem.run_steps(substeps).expect("dem sub-steps");
        speeds.push(-dem.particles.v[0].z);
        continuity = continuity.max(fluid.max_continuity_error());
    }
    let umax = fluid.u[2].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Settling {
        speeds,
        umax,
        continuity,
    }
}

#[test]
fn a_bead_settles_at_its_terminal_speed_with_two_way_coupling() {
    let Settling {
        speeds,
        umax,
        continuity,
    } = settle(1e-10, false, ForceUpdate::EveryStep);
    assert!(continuity < 1e-6, "continuity error {continuity}");
    // Terminal speed: the mean over the last 0.2 s, within 3 % of Schiller–Naumann (0.3564).
    let tail = &speeds[200..];
    let v = tail.iter().sum::<f64>() / tail.len() as f64;
    eprintln!("two-way coupled terminal speed {v:.4} m/s (Schiller–Naumann 0.3564)");
    assert!((v / 0.3564 - 1.0).abs() < 0.03, "terminal speed {v} m/s");
    // The fluid moved with it: momentum was handed over.
    assert!(umax > 1e-4 && umax < 0.1, "fluid speed {umax}");
}

/// Decisions 68–69: the pressure solved to 1e-6 from the extrapolated guess is the same
/// physics as a tight solve. A lone bead has no contacts, so nothing chaotic amplifies a
/// difference: what the looser solve changes is what it changes in the flow the bead feels.
#[test]
fn a_pressure_solve_to_1e6_from_the_extrapolated_guess_moves_a_bead_by_less_than_1e8_of_its_speed()
{
    let tight = settle(1e-10, false, ForceUpdate::EveryStep);
    let loose = settle(1e-6, true, ForceUpdate::EveryStep);
    let terminal = 0.3564; // Schiller–Naumann, VALIDATION.md P1
    let worst = tight
        .speeds
        .iter()
        .zip(&loose.speeds)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f64, f64::max);
    eprintln!(
        "bead speed, 1e-6 from the extrapolated guess against 1e-10: largest difference \
         {worst:.3e} m/s; continuity {:.2e} vs {:.2e} 1/s",
        loose.continuity, tight.continuity
    );
    // Measured 2.9e-11 m/s (1e-10 of the speed; 1.1e-10 m/s from the last φ); a solve to
    // 1e-3 gives 1.4e-6 m/s and a continuity error of 1e-3 1/s, and fails both checks.
    assert!(worst < 1e-8 * terminal, "speeds differ by {worst} m/s");
    // Continuity still holds far below any rate the coupling carries (|∂ε/∂t| of a 3 mm
    // bead crossing a 1 cm cell at 0.36 m/s is about 0.5 1/s).
    assert!(
        loose.continuity < 1e-6,
        "continuity error {}",
        loose.continuity
    );
    assert!((loose.umax / tight.umax - 1.0).abs() < 1e-5);
}

/// Decision 74: the fluid forces evaluated once per frame and held over the interval. β then
/// lags the slip by up to one interval Δt_c. With β ∝ sⁿ (n from 0, Stokes, to 1, Newton)
/// the held drag is short by about n β a (t − t_k), and the speed runs ahead by about
/// n/(n+1) · a Δt_c/2 ≤ a Δt_c/4 while the bead accelerates at a, which vanishes at the
/// terminal speed. a ≤ (ρ_p − ρ_f) g / (ρ_p + C_m ρ_f), its value at release.
#[test]
fn a_bead_whose_fluid_forces_are_held_over_each_interval_settles_as_one_whose_forces_are_not() {
    let every = settle(1e-10, false, ForceUpdate::EveryStep);
    let held = settle(1e-10, false, ForceUpdate::PerExchange);
    let (rho_p, rho_f, cm) = (2420.0, WATER.density, 0.5);
    let a_max = (rho_p - rho_f) * 9.81 / (rho_p + cm * rho_f);
    let dt_c = 2e-3;
    let worst = every
        .speeds
        .iter()
        .zip(&held.speeds)
        .map(|(a, b)| b - a)
        .fold(0.0f64, |m, d| if d.abs() > m.abs() { d } else { m });
    let tail = |s: &[f64]| s[200..].iter().sum::<f64>() / 100.0;
    let (v_every, v_held) = (tail(&every.speeds), tail(&held.speeds));
    eprintln!(
        "held fluid forces: largest speed difference {worst:.3e} m/s (bound a Δt_c/4 = {:.3e}); \
         terminal {v_held:.6} against {v_every:.6} m/s",
        a_max * dt_c / 4.0
    );
    // Held β is the β of a smaller slip while the bead speeds up: it runs ahead, within
    // the bound.
    assert!(worst >= 0.0, "the held bead lags by {worst} m/s");
    assert!(worst < a_max * dt_c / 4.0, "speeds differ by {worst} m/s");
    // At the terminal speed the slip no longer changes over an interval.
    assert!(
        (v_held / v_every - 1.0).abs() < 1e-4,
        "terminal {v_held} against {v_every} m/s"
    );
    assert!(
        held.continuity < 1e-6,
        "continuity error {}",
        held.continuity
    );
}
