//! Chung & Ooi (2011) tests 4, 5 and 6 (VALIDATION.md D4–D6): oblique impacts and a
//! spinning sphere on a plane, in the gross-sliding regime where rigid-body impulse theory
//! gives the answer whatever the tangential stiffness.
mod common;
use common::*;
use dem_node::material::Material;
use dem_node::timestep::hertz_contact_time;
use dem_node::walls::Face;
use dem_node::{DemWorld, Vec3};

/// A sphere of `mat` hitting the floor (a wall of the same material) with velocity `v` and
/// spin `omega`, at dt = t_c/50 (eq. 27 at the normal speed). Returns the world after the
/// contact.
fn impact(mat: Material, r: f64, v: Vec3, omega: Vec3) -> DemWorld {
    let tc = hertz_contact_time(
        r,
        mat.density,
        mat.youngs_modulus,
        mat.poisson_ratio,
        v.z.abs(),
    );
    let rho = mat.density;
    let mut w = world(
        vec![mat],
        paper_models(),
        vec![(Face::ZMin, 0)],
        Vec3::new(-10.0, -10.0, 0.0),
        Vec3::new(10.0, 10.0, 10.0),
        Vec3::zeros(),
        tc / 50.0,
        vec![particle(
            Vec3::new(0.0, 0.0, r * (1.0 + 1e-6)),
            v,
            omega,
            r,
            rho,
            0,
        )],
    );
    run_impact(
        &mut w,
        |w| w.particles.radius[0] - w.particles.x[0].z,
        1_000_000,
    );
    w
}

#[test]
fn oblique_impact_in_gross_sliding_matches_impulse_theory() {
    // Al oxide, r = 2.5 mm, |v| = 3.9 m/s, μ = 0.092, e = 0.98 (C&O test 4).
    let (r, speed, mu, e) = (2.5e-3, 3.9, 0.092, 0.98);
    for (theta_deg, et_ref, w_ref) in [
        (40.0, 0.783, 544.1),
        (60.0, 0.895, 355.4),
        (80.0, 0.968, 123.1),
    ] {
        let th: f64 = f64::to_radians(theta_deg);
        // Impulse theory (the table's source): e_t = 1 − μ(1+e)/tan θ, ω′ = 5/2 μ(1+e) v cos θ / r.
        assert!((1.0 - mu * (1.0 + e) / th.tan() - et_ref).abs() < 1e-3);
        // (The table rounds: 123.1 against 123.36 from the formula at 80°.)
        assert!(rel(2.5 * mu * (1.0 + e) * speed * th.cos() / r, w_ref) < 3e-3);
        let v = Vec3::new(speed * th.sin(), 0.0, -speed * th.cos());
        let w = impact(
            material("alox", 380e9, 0.23, 4000.0, mu, e),
            r,
            v,
            Vec3::zeros(),
        );
        let et = w.particles.v[0].x / v.x;
        let omega = w.particles.omega[0].norm();
        assert!(
            (et - et_ref).abs() <= 0.01,
            "θ = {theta_deg}°: e_t = {et}, expected {et_ref}"
        );
        assert!(
            rel(omega, w_ref) <= 0.02,
            "θ = {theta_deg}°: ω′ = {omega}, expected {w_ref}"
        );
        // Symmetry: nothing moves out of the plane of incidence.
        assert!(w.particles.v[0].y.abs() < 1e-12 && w.particles.omega[0].x.abs() < 1e-9);
    }
}

#[test]
fn normalised_oblique_impact_gives_minus_five_and_psi_minus_seven() {
    // r = 10 µm, v_n = 5 m/s, μ = 0.3, e = 1; steel and polyethylene (C&O test 5).
    let (r, vn, mu) = (10e-6, 5.0, 0.3);
    for mat in [
        material("steel", 208e9, 0.30, 7850.0, mu, 1.0),
        material("polyethylene", 1e9, 0.40, 1400.0, mu, 1.0),
    ] {
        let name = mat.name.clone();
        for psi1 in [8.0, 10.0, 14.0] {
            let v = Vec3::new(psi1 * mu * vn, 0.0, -vn);
            let w = impact(mat.clone(), r, v, Vec3::zeros());
            // Rotation about t × n_wall = x × z = −y, as C&O sign it.
            let omega = w.particles.omega[0].dot(&-Vec3::y());
            let spin = r * omega / (mu * vn);
            // Contact-point tangential velocity after the impact: v + ω × (−r ẑ).
            let vcp = w.particles.v[0] + w.particles.omega[0].cross(&Vec3::new(0.0, 0.0, -r));
            let psi2 = vcp.x / (mu * vn);
            assert!(
                (spin + 5.0).abs() <= 0.05,
                "{name} ψ₁ = {psi1}: rω′/(μv_n) = {spin}"
            );
            assert!(
                (psi2 - (psi1 - 7.0)).abs() <= 0.1,
                "{name} ψ₁ = {psi1}: ψ₂ = {psi2}"
            );
        }
    }
}

#[test]
fn spinning_sphere_dropped_on_a_plane_slides_as_impulse_theory_says() {
    // v_n = 0.2 m/s, r = 0.1 m, μ = 0.4, e = 0.5, no centre tangential velocity (C&O test 6),
    // Al alloy. Sliding throughout (χ = 2.1 v_n/(ω₀ r) < 1): v_t′ = μ(1+e)v_n = 0.12 m/s,
    // ω′ = ω₀ − (5/2) μ(1+e) v_n / r = ω₀ − 3 rad/s.
    let (r, vn, mu, e) = (0.1, 0.2, 0.4, 0.5);
    for omega0 in [21.0, 30.0] {
        assert!(2.1 * vn / (omega0 * r) < 1.0);
        let w = impact(
            material("al", 70e9, 0.30, 2699.0, mu, e),
            r,
            Vec3::new(0.0, 0.0, -vn),
            Vec3::new(0.0, omega0, 0.0),
        );
        let vt = w.particles.v[0].x.abs();
        let omega = w.particles.omega[0].y;
        assert!(rel(vt, 0.12) <= 0.02, "ω₀ = {omega0}: v_t′ = {vt}");
        assert!(
            rel(omega, omega0 - 3.0) <= 0.02,
            "ω₀ = {omega0}: ω′ = {omega}"
        );
        assert!(
            rel(w.particles.v[0].z, e * vn) <= 0.02,
            "rebound {}",
            w.particles.v[0].z
        );
    }
}

#[test]
fn oblique_impact_at_15_degrees_follows_the_published_mindlin_curve() {
    // Below 30° the tangential spring matters: C&O's curve at 15° gives e_t = 0.624 and
    // ω′ = −378 rad/s (tolerance ± 0.03 / ± 8 %, VALIDATION.md D4).
    let (r, speed, mu, e) = (2.5e-3, 3.9, 0.092, 0.98);
    let th = 15f64.to_radians();
    let v = Vec3::new(speed * th.sin(), 0.0, -speed * th.cos());
    let w = impact(
        material("alox", 380e9, 0.23, 4000.0, mu, e),
        r,
        v,
        Vec3::zeros(),
    );
    let et = w.particles.v[0].x / v.x;
    let omega = w.particles.omega[0].norm();
    assert!((et - 0.624).abs() <= 0.03, "e_t = {et}");
    assert!(rel(omega, 378.0) <= 0.08, "|ω′| = {omega}");
}

#[test]
fn coulomb_on_the_elastic_force_alone_falls_short_of_impulse_theory() {
    // The literal eq. 18 (μ e_n): the dashpot's share of the normal impulse carries no
    // friction, so a damped impact (e = 0.5) slides less than Coulomb's law says. This pins
    // the reason the default basis is the total normal force (docs/dem-model.md).
    use dem_node::contact::{CoulombBasis, TangentialModel};
    let (r, vn, mu, e) = (0.1, 0.2, 0.4, 0.5);
    let mat = material("al", 70e9, 0.30, 2699.0, mu, e);
    let tc = hertz_contact_time(r, mat.density, mat.youngs_modulus, mat.poisson_ratio, vn);
    let mut models = paper_models();
    models.tangential = TangentialModel::Mindlin {
        coulomb: CoulombBasis::Elastic,
    };
    let mut w = world(
        vec![mat],
        models,
        vec![(Face::ZMin, 0)],
        Vec3::new(-10.0, -10.0, 0.0),
        Vec3::new(10.0, 10.0, 10.0),
        Vec3::zeros(),
        tc / 50.0,
        vec![particle(
            Vec3::new(0.0, 0.0, r * (1.0 + 1e-6)),
            Vec3::new(0.0, 0.0, -vn),
            Vec3::new(0.0, 21.0, 0.0),
            r,
            2699.0,
            0,
        )],
    );
    run_impact(
        &mut w,
        |w| w.particles.radius[0] - w.particles.x[0].z,
        1_000_000,
    );
    let vt = w.particles.v[0].x.abs();
    assert!(vt < 0.12 * 0.97 && vt > 0.12 * 0.85, "v_t′ = {vt}");
}
