//! Chung & Ooi (2011) test 3 and the paper's damping constant α′ (VALIDATION.md D3):
//! the α′(e) mapping for both tension rules against the tabulated values, and the
//! restitution a simulated impact produces (Al oxide, r = 2.5 mm, v = 3.9 m/s onto a plane):
//! |e_out − e_in| ≤ 0.005 at t_c/50, ≤ 0.02 at t_c/10.
mod common;
use common::*;
use dem_node::contact::damping::{alpha_prime, restitution_for_alpha};
use dem_node::contact::{ContactModels, DampingModel, TensionRule};
use dem_node::timestep::hertz_contact_time;
use dem_node::walls::Face;
use dem_node::Vec3;

const TABLE: [(f64, f64, f64); 4] = [
    // e, α′ tension allowed, α′ force clamped ≥ 0
    (0.2, 1.0195, 1.635),
    (0.5, 0.4818, 0.5708),
    (0.7, 0.2522, 0.2733),
    (0.9, 0.0749, 0.0766),
];

#[test]
fn alpha_prime_for_clamped_force_matches_the_table() {
    for (e, _, a) in TABLE {
        let got = alpha_prime(e, TensionRule::Clamp);
        // The table gives 4 significant figures.
        assert!(rel(got, a) < 1e-3, "e = {e}: α′ = {got}, table {a}");
    }
}

#[test]
fn alpha_prime_with_tension_matches_the_table_and_the_closed_form() {
    for (e, a, _) in TABLE {
        let got = alpha_prime(e, TensionRule::Allow);
        assert!(rel(got, a) < 1e-3, "e = {e}: α′ = {got}, table {a}");
        let ln = e.ln();
        let closed = 5f64.sqrt() * (-ln) / (ln * ln + std::f64::consts::PI.powi(2)).sqrt();
        assert!(
            rel(got, closed) < 2e-3,
            "e = {e}: α′ = {got}, closed form {closed}"
        );
    }
}

#[test]
fn the_mapping_inverts() {
    for e in [0.1, 0.3, 0.6, 0.95, 0.99] {
        for rule in [TensionRule::Clamp, TensionRule::Allow] {
            let back = restitution_for_alpha(alpha_prime(e, rule), rule);
            assert!((back - e).abs() < 1e-6, "{rule:?} e = {e}: back {back}");
        }
    }
}

fn simulated_restitution(e_in: f64, steps_per_tc: f64, rule: TensionRule) -> f64 {
    let (e, nu, rho, r, v) = (380e9, 0.23, 4000.0, 2.5e-3, 3.9);
    let mat = material("alox", e, nu, rho, 0.0, e_in);
    let wall = rigid(&mat);
    let tc = hertz_contact_time(r, rho, e, nu, v); // eq. 27 (two spheres; the wall's is shorter)
    let models = ContactModels {
        damping: DampingModel::Tsuji {
            tension: rule,
            integration: Default::default(),
        },
        ..ContactModels::default()
    };
    let mut w = world(
        vec![mat, wall],
        models,
        vec![(Face::ZMin, 1)],
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::zeros(),
        tc / steps_per_tc,
        vec![particle(
            Vec3::new(0.0, 0.0, r + 1e-7),
            Vec3::new(0.0, 0.0, -v),
            Vec3::zeros(),
            r,
            rho,
            0,
        )],
    );
    run_impact(
        &mut w,
        |w| w.particles.radius[0] - w.particles.x[0].z,
        100_000,
    );
    w.particles.v[0].z / v
}

#[test]
fn simulated_restitution_matches_input_at_tc_over_50() {
    for e in [0.2, 0.5, 0.7, 0.9] {
        for rule in [TensionRule::Clamp, TensionRule::Allow] {
            let got = simulated_restitution(e, 50.0, rule);
            assert!(
                (got - e).abs() <= 0.005,
                "{rule:?} e_in = {e}: e_out = {got}"
            );
        }
    }
}

#[test]
fn simulated_restitution_matches_input_at_tc_over_10() {
    for e in [0.2, 0.5, 0.7, 0.9] {
        let got = simulated_restitution(e, 10.0, TensionRule::Clamp);
        assert!((got - e).abs() <= 0.02, "e_in = {e}: e_out = {got}");
    }
}
