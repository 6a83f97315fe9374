//! The optional rolling-resistance slot and the coupling hooks of the integrator.
mod common;
use common::*;
use dem_node::contact::RollingModel;
use dem_node::timestep::hertz_contact_time;
use dem_node::walls::Face;
use dem_node::Vec3;

#[test]
fn rolling_resistance_stops_a_rolling_sphere_in_the_distance_theory_gives() {
    // A sphere rolling without slip on a plane under a constant resisting moment
    // M = μ_r r m g: (I + m r²) α = −M, so it decelerates at a = (5/7) μ_r g and stops after
    // s = v₀² / (2a). EPSD (Ai et al. 2011) reaches the plastic limit within a few steps.
    let (r, rho, mu_r, v0): (f64, f64, f64, f64) = (5e-3, 2500.0, 0.05, 0.1);
    let mut mat = material("glass", 1e8, 0.25, rho, 0.5, 0.5);
    mat.rolling_friction = mu_r;
    let mut models = paper_models();
    models.rolling = RollingModel::Epsd;
    let tc = hertz_contact_time(r, rho, 1e8, 0.25, 0.5);
    // Start resting on the floor at its static overlap, rolling: ω = v/r about −y... +y.
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let k_n = 4.0 / 3.0 * 1e8 / (1.0 - 0.0625) * r.sqrt();
    let delta = (m * 9.81 / k_n).powf(2.0 / 3.0);
    let mut w = world(
        vec![mat],
        models,
        vec![(Face::ZMin, 0)],
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(0.0, 0.0, -9.81),
        tc / 20.0,
        vec![particle(
            Vec3::new(0.0, 0.0, r - delta),
            Vec3::new(v0, 0.0, 0.0),
            Vec3::new(0.0, v0 / r, 0.0),
            r,
            rho,
            0,
        )],
    );
    let a = 5.0 / 7.0 * mu_r * 9.81;
    let t_stop = v0 / a;
    while w.time < 1.5 * t_stop && w.particles.v[0].x > 1e-4 {
        w.step().expect("stable");
    }
    let s = w.particles.x[0].x;
    let expected = v0 * v0 / (2.0 * a);
    assert!(
        rel(s, expected) < 0.05,
        "stopped after {s} m, theory {expected} m"
    );
    assert!(
        rel(w.time, t_stop) < 0.05,
        "stopped at {} s, theory {t_stop} s",
        w.time
    );
}

#[test]
fn implicit_drag_hook_relaxes_to_the_fluid_velocity_exactly_and_stays_stable() {
    // F = β (u_f − v), no gravity: v(t) = u_f (1 − exp(−t/τ)), τ = m/β. The implicit half
    // kicks are the trapezoidal rule, second order: error ~ (Δt/τ)²/12 per unit time.
    let (r, rho): (f64, f64) = (1e-3, 2500.0);
    let mat = material("glass", 1e8, 0.25, rho, 0.5, 0.5);
    for dt_over_tau in [0.01, 100.0] {
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let tau = 1e-3;
        let dt = dt_over_tau * tau;
        let mut w = world(
            vec![mat.clone()],
            paper_models(),
            vec![],
            Vec3::new(-10.0, -10.0, -10.0),
            Vec3::new(10.0, 10.0, 10.0),
            Vec3::zeros(),
            dt,
            vec![particle(
                Vec3::zeros(),
                Vec3::zeros(),
                Vec3::zeros(),
                r,
                rho,
                0,
            )],
        );
        w.particles.drag_coeff[0] = m / tau;
        w.particles.fluid_velocity[0] = Vec3::new(0.2, 0.0, 0.0);
        let mut max_v: f64 = 0.0;
        for _ in 0..((5.0 * tau / dt).ceil() as usize).max(20) {
            w.step().expect("stable");
            max_v = max_v.max(w.particles.v[0].x);
        }
        let exact = 0.2 * (1.0 - (-w.time / tau).exp());
        let v = w.particles.v[0].x;
        if dt_over_tau < 1.0 {
            assert!(
                (v - exact).abs() < 1e-4 * 0.2,
                "Δt/τ = {dt_over_tau}: v = {v}, exact {exact}"
            );
        }
        // Even at Δt = 100 τ nothing overshoots the fluid velocity.
        assert!(
            max_v <= 0.2 * (1.0 + 1e-12),
            "Δt/τ = {dt_over_tau}: overshoot {max_v}"
        );
        assert!(
            (v - 0.2).abs() < 0.01 * 0.2,
            "Δt/τ = {dt_over_tau}: did not relax: {v}"
        );
    }
}
