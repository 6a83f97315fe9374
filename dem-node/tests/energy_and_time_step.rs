//! Energy conservation of elastic contacts, the energy balance with dissipation, and the
//! time-step rule of eq. 27.
mod common;
use common::*;
use dem_node::contact::{ContactModels, DampingModel, TangentialModel, TwistingModel};
use dem_node::energy::Energies;
use dem_node::scene::LoadedScene;
use dem_node::timestep::hertz_contact_time;
use dem_node::walls::Face;
use dem_node::Vec3;
use rand::{Rng, SeedableRng};

/// A gas of `n` spheres in a closed box, random velocities of ~`speed`.
fn gas(
    models: ContactModels,
    mu: f64,
    e_n: f64,
    n_side: usize,
    speed: f64,
    steps_per_tc: f64,
) -> dem_node::DemWorld {
    let (r, rho, e, nu) = (1e-3, 2500.0, 1e8, 0.25);
    let mat = material("g", e, nu, rho, mu, e_n);
    let box_len = 2.5 * r * n_side as f64 + 2.0 * r;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut ps = Vec::new();
    for k in 0..n_side.pow(3) {
        let (i, j, l) = (k % n_side, (k / n_side) % n_side, k / n_side / n_side);
        let x = Vec3::new(i as f64, j as f64, l as f64) * 2.5 * r + Vec3::repeat(2.0 * r);
        let v = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ) * speed;
        let w = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ) * speed
            / r;
        ps.push(particle(x, v, w, r, rho, 0));
    }
    let tc = hertz_contact_time(r, rho, e, nu, 2.0 * speed * 3f64.sqrt());
    world(
        vec![mat],
        models,
        Face::ALL.iter().map(|&f| (f, 0)).collect(),
        Vec3::zeros(),
        Vec3::repeat(box_len),
        Vec3::new(0.0, 0.0, -9.81),
        tc / steps_per_tc,
        ps,
    )
}

#[test]
fn elastic_frictionless_collisions_conserve_energy() {
    let models = ContactModels {
        damping: DampingModel::None,
        tangential: TangentialModel::None,
        twisting: TwistingModel::None,
        ..ContactModels::default()
    };
    let mut w = gas(models, 0.0, 1.0, 5, 0.5, 20.0);
    let e0 = Energies::of(&w);
    let mut collisions_seen = 0;
    let mut max_dev: f64 = 0.0;
    for _ in 0..40 {
        w.run_steps(500).expect("stable");
        collisions_seen = collisions_seen.max(w.contact_count());
        let e = Energies::of(&w);
        assert_eq!(
            e.dissipated, 0.0,
            "nothing dissipates without dashpots and sliders"
        );
        max_dev = max_dev.max((e.total() - e0.total()).abs() / e0.kinetic());
    }
    // 125 spheres at 0.5 m/s in a 1.45 cm box: each hits something every ~10 ms, so the
    // 20 000 steps (~0.1 s) hold well over a thousand collisions.
    assert!(collisions_seen > 0);
    // Verlet at t_c/20: the rebound error per collision is ≤ 5e-4 (D1 test) with random sign
    // from the contact phase; the energy drift over the run stays below 0.5 % of the kinetic
    // energy.
    assert!(
        max_dev < 5e-3,
        "energy drift {max_dev:e} of the kinetic energy"
    );
}

/// |Δ(mechanical + dissipated)| over the run, relative to the initial kinetic energy.
fn balance_error(models: ContactModels, mu: f64, steps_per_tc: f64) -> (f64, Energies, Energies) {
    let mut w = gas(models, mu, 0.7, 5, 0.5, steps_per_tc);
    let e0 = Energies::of(&w);
    w.run_steps((1000.0 * steps_per_tc) as u64).expect("stable");
    let e = Energies::of(&w);
    ((e.total() - e0.total()).abs() / e0.kinetic(), e0, e)
}

#[test]
fn dissipation_ledger_accounts_for_the_lost_energy_and_converges() {
    // Frictionless spheres with restitution 0.7 settle into a pile: the dashpot work is the
    // only loss. The ledger evaluates it with the half-step velocities, so it is first order
    // in dt (measured: 1.4 % at t_c/20, 0.5 % at t_c/50, 0.24 % at t_c/100).
    let m = ContactModels {
        tangential: TangentialModel::None,
        twisting: TwistingModel::None,
        ..ContactModels::default()
    };
    let (coarse, e0, e) = balance_error(m, 0.0, 20.0);
    let (fine, _, _) = balance_error(m, 0.0, 50.0);
    assert!(
        e.dissipated > 0.5 * e0.kinetic(),
        "restitution 0.7 dissipates: {e:?}"
    );
    assert!(fine < 6e-3, "balance off by {fine:e} at t_c/50");
    assert!(
        fine < 0.5 * coarse,
        "ledger does not converge: {coarse:e} at t_c/20, {fine:e} at t_c/50"
    );
}

#[test]
fn dissipation_with_friction_and_twisting_stays_balanced_at_a_fine_step() {
    // Sliding and twisting losses are counted as the work of the mean spring force minus
    // the change of stored energy. The incremental Mindlin spring with δ-dependent K_t is
    // not exactly conservative, so this balance is looser than the frictionless one
    // (measured 0.4 % at t_c/50). At t_c/10 the twisting ledger over-counts (see
    // docs/dem-model.md, "Energy ledger"); the dynamics are unaffected.
    let (err, e0, e) = balance_error(ContactModels::default(), 0.5, 50.0);
    assert!(e.dissipated > 0.5 * e0.kinetic());
    assert!(
        err < 0.02,
        "balance off by {err:e} of the initial kinetic energy"
    );
}

#[test]
fn time_step_is_the_fraction_of_eq_27() {
    let text = r#"
[run]
duration = 0.01
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.1, 0.5]
walls = ["z-"]
[timestep]
fraction = 0.1
[[materials]]
name = "glass"
youngs_modulus = 6.3e10
poisson_ratio = 0.25
density = 2420.0
restitution = 0.9
[[particles]]
material = "glass"
diameter = 0.003
release = { kind = "list", positions = [[0.05, 0.05, 0.2]] }
"#;
    let scene = LoadedScene::from_str(text, "dt.toml").expect("valid");
    let (w, info) = scene.build().expect("builds");
    // Free fall from z = 0.2 m to the floor.
    let v = (2.0f64 * 9.81 * 0.2).sqrt();
    assert!(rel(info.step.impact_speed, v) < 1e-12);
    // Eq. 27 by hand.
    let (rho, e, nu, r) = (2420.0f64, 6.3e10f64, 0.25f64, 0.0015f64);
    let c = 5.0 * 2f64.sqrt() * std::f64::consts::PI * rho / 4.0 * (1.0 - nu * nu) / e;
    let tc = 2.94 * c.powf(0.4) * r / v.powf(0.2);
    assert!(rel(info.step.contact_time, tc) < 1e-12);
    assert!(rel(w.dt, 0.1 * tc) < 1e-12);
}

#[test]
fn eq_27_agrees_with_the_closed_form_hertz_contact_time() {
    // Glass spheres of C&O test 1 at 20 m/s: closed form 40.34 µs; eq. 27 uses 2.94 where
    // the exact constant gives 2.943 · (δ_max/v), so within 0.3 %.
    let tc = hertz_contact_time(0.01, 2800.0, 48e9, 0.2, 20.0);
    assert!(rel(tc, 40.34e-6) < 3e-3, "eq. 27 gives {tc:e}");
}
