//! One glass bead in still water through the fluid-force hooks (the frozen-fluid side of the
//! coupling, no transport): terminal speed of the drag law used (VALIDATION.md P1), initial
//! acceleration with and without added mass, and a neutrally buoyant bead that stays at rest.
mod common;
use common::*;
use dem_node::coupling::fluid_forces::{FluidForces, ForceUpdate, FrozenFluid};
use dem_node::drag::{DragLaw, FluidProps};
use dem_node::Vec3;

const WATER: FluidProps = FluidProps {
    density: 998.2,
    viscosity: 1.0016e-3,
};

fn bead(rho: f64, d: f64, law: Option<DragLaw>, cm: Option<f64>, dt: f64) -> dem_node::DemWorld {
    let mat = material("glass", 1e7, 0.25, rho, 0.3, 0.9);
    let mut w = world(
        vec![mat],
        paper_models(),
        vec![],
        Vec3::new(-1.0, -1.0, -100.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(0.0, 0.0, -9.81),
        dt,
        vec![particle(
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            d / 2.0,
            rho,
            0,
        )],
    );
    w.set_fluid(Some(FluidForces {
        fluid: WATER,
        drag: law,
        buoyancy: true,
        pressure_gradient: true,
        added_mass: cm,
        coarse_grain: Vec::new(),
        update: ForceUpdate::EveryStep,
        state: FrozenFluid::Uniform {
            velocity: Vec3::zeros(),
            void_fraction: 1.0,
        },
    }));
    w
}

#[test]
fn a_glass_bead_settles_at_the_terminal_speed_of_its_drag_law() {
    // VALIDATION.md P1 (within 3 % of the law used): Schiller–Naumann 0.3783 / 0.3564,
    // Dallavalle 0.3236 / 0.2991 m/s for d = 3.38 / 3.00 mm.
    for (d, law, vt) in [
        (3.38e-3, DragLaw::SchillerNaumann, 0.3783),
        (3.00e-3, DragLaw::SchillerNaumann, 0.3564),
        (3.38e-3, DragLaw::DiFelice, 0.3236),
        (3.00e-3, DragLaw::DiFelice, 0.2991),
    ] {
        let mut w = bead(2420.0, d, Some(law), Some(0.5), 1e-4);
        w.run_steps(10_000).expect("stable"); // 1 s: ≫ the relaxation time (~0.05 s)
        let v = -w.particles.v[0].z;
        // VALIDATION.md allows 3 %; the law itself is matched to the table's 4 digits.
        assert!(
            (v / vt - 1.0).abs() < 2e-3,
            "{law:?} d = {d}: {v} m/s, expected {vt}"
        );
    }
}

/// Terminal speed from the tabulated standard curve (Clift, Grace & Weber 1978, Table 5.2).
fn table_terminal_speed(d: f64, rho_p: f64) -> f64 {
    use dem_node::drag::standard_curve::{clift_grace_weber_1978, terminal_speed};
    terminal_speed(clift_grace_weber_1978, &WATER, d, rho_p, 9.81)
}

/// The default law through the integrator: lone glass beads of 0.5–5 mm settle within 3 %
/// of the standard curve (issue 13), and at VALIDATION.md P1's standard-curve speeds.
#[test]
fn the_default_law_settles_glass_beads_at_the_standard_curve_speed() {
    assert!((table_terminal_speed(3.38e-3, 2420.0) / 0.3729 - 1.0).abs() < 1e-3);
    assert!((table_terminal_speed(3.00e-3, 2420.0) / 0.3455 - 1.0).abs() < 1e-3);
    for d in [0.5e-3, 1e-3, 2e-3, 3e-3, 3.38e-3, 4e-3, 5e-3] {
        let mut w = bead(2420.0, d, Some(DragLaw::StandardErgun), Some(0.5), 1e-4);
        w.run_steps(10_000).expect("stable"); // 1 s: > 10 relaxation times for 5 mm
        let v = -w.particles.v[0].z;
        let vt = table_terminal_speed(d, 2420.0);
        assert!(
            (v / vt - 1.0).abs() < 0.03,
            "d = {:.2} mm: {v:.4} m/s, standard curve {vt:.4}",
            d * 1e3
        );
    }
}

/// A coarse-grained parcel (`[[particles]].coarse_grain`): a 3 mm sphere standing for
/// 12³ glass beads of 0.25 mm settles at the 0.25 mm bead's standard-curve speed (0.030
/// m/s, a tenth of the 3 mm sphere's own), within the 3 % of the test above, and its
/// initial acceleration is the bead's (buoyancy and added mass scale with the volume).
#[test]
fn a_parcel_settles_at_the_speed_of_its_beads() {
    let (bead_d, grain) = (0.25e-3, 12.0);
    let parcel = |dt| {
        let mut w = bead(
            2420.0,
            grain * bead_d,
            Some(DragLaw::StandardErgun),
            Some(0.5),
            dt,
        );
        w.fluid.as_mut().expect("fluid").coarse_grain = vec![grain];
        w
    };
    let mut w = parcel(1e-6);
    w.run_steps(10).expect("stable");
    let a = -w.particles.v[0].z / w.time;
    assert!(
        (a / 4.778 - 1.0).abs() < 1e-3,
        "initial acceleration {a} m/s²"
    );
    let mut w = parcel(1e-4);
    w.run_steps(10_000).expect("stable"); // 1 s: ≫ the bead's relaxation time (~0.01 s)
    let v = -w.particles.v[0].z;
    let vt = table_terminal_speed(bead_d, 2420.0);
    assert!(
        (0.025..0.035).contains(&vt),
        "the 0.25 mm bead's standard-curve speed {vt}"
    );
    assert!(
        (v / vt - 1.0).abs() < 0.03,
        "parcel of {grain} beads across: {v:.5} m/s, the bead's standard curve {vt:.5}"
    );
    // The same sphere without coarse graining is a 3 mm bead and falls ten times faster.
    let mut plain = bead(
        2420.0,
        grain * bead_d,
        Some(DragLaw::StandardErgun),
        Some(0.5),
        1e-4,
    );
    plain.run_steps(10_000).expect("stable");
    assert!(-plain.particles.v[0].z > 8.0 * v);
}

#[test]
fn initial_acceleration_is_the_reduced_gravity_with_and_without_added_mass() {
    // (ρ_p − ρ_f) g / ρ_p = 5.764 m/s²; with C_m = 0.5: (ρ_p − ρ_f) g / (ρ_p + ½ρ_f) = 4.778.
    for (cm, a_ref) in [(None, 5.764), (Some(0.5), 4.778)] {
        let dt = 1e-6;
        let mut w = bead(2420.0, 3.38e-3, Some(DragLaw::SchillerNaumann), cm, dt);
        w.run_steps(10).expect("stable");
        let a = -w.particles.v[0].z / w.time;
        assert!(
            (a / a_ref - 1.0).abs() < 1e-3,
            "C_m = {cm:?}: {a} m/s², expected {a_ref}"
        );
    }
}

#[test]
fn a_bead_of_fluid_density_released_at_rest_stays_at_rest() {
    // Weight and buoyancy cancel exactly: any drift means buoyancy is counted twice or not at all.
    let mut w = bead(
        WATER.density,
        3e-3,
        Some(DragLaw::DiFelice),
        Some(0.5),
        1e-4,
    );
    w.run_steps(10_000).expect("stable");
    assert!(
        w.particles.v[0].norm() < 1e-12,
        "drifted to {:?}",
        w.particles.v[0]
    );
    assert!(w.particles.x[0].norm() < 1e-12);
}
