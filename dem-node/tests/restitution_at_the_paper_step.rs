//! The restitution asked for is the restitution obtained at the paper's step (issue 13,
//! item 7; `docs/dem-model.md` §"Restitution at t_c/10"): head-on impacts of 3.38 mm glass
//! beads at 0.5 m/s, bead–wall, bead–bead of equal size and of 3.38 mm on 2 mm, each at
//! dt = t_c/10 of its own contact (closed-form Hertz, VALIDATION.md D1), for e_n from 0.2 to 1.
//! Each case starts the contact at 8 phases within a step (the gap before first touch is
//! swept over one step), since where in a step the contact begins moved the result by up to
//! ±10 % at e = 0.2 before the dashpot's impulse was integrated exactly.
//!
//! Two more cases step a contact with a step chosen for another one, as a scene does: a
//! wall contact at the bead–bead step, and a 2 m/s impact at the 0.5 m/s step. α′ follows
//! each contact's own step (chosen at first touch from its approach speed).
//!
//! The dashpot is `integration = "exact"` (not yet the default: decision 44); one test
//! shows the default `sampled` one misses the asked restitution at this step.
//!
//! Asserted: the mean over the phases within 0.5 % of e_n; every phase within 1.2 % (2 %
//! for the 2 m/s impact, at t_c/7.6 of its own contact).
mod common;
use common::*;
use dem_node::walls::Face;
use dem_node::Vec3;

const GLASS: (f64, f64, f64) = (6.3e10, 0.23, 2500.0);
const SPEED: f64 = 0.5;
const PHASES: usize = 8;

#[derive(Clone, Copy, Debug)]
enum Case {
    Wall,
    Equal,
    Unequal,
    /// A bead on the wall stepped with the bead–bead step, as a scene runs it: the wall
    /// contact is 13 % shorter, so this is t_c/8.7 of its own contact.
    WallAtTheBeadStep,
    /// Two equal beads meeting at 2 m/s with the step of 0.5 m/s (t_c ∝ v^{−1/5}: t_c/7.6).
    FasterThanTheStepWasChosenFor,
}

/// Restitution of one impact with the exact dashpot.
fn impact(case: Case, e_n: f64, phase: f64) -> f64 {
    impact_with(case, e_n, phase, exact_dashpot_models())
}

/// Restitution of one impact: the relative normal speed after over before.
fn impact_with(case: Case, e_n: f64, phase: f64, models: dem_node::contact::ContactModels) -> f64 {
    let (e, nu, rho) = GLASS;
    let glass = material("glass", e, nu, rho, 0.3, e_n);
    let r1 = 3.38e-3 / 2.0;
    let r2 = match case {
        Case::Unequal => 1.0e-3,
        _ => r1,
    };
    let m = |r: f64| rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let e_pair = e / (1.0 - nu * nu);
    let wall = matches!(case, Case::Wall | Case::WallAtTheBeadStep);
    let bead_bead = (
        e_pair / 2.0,
        r1 * r2 / (r1 + r2),
        m(r1) * m(r2) / (m(r1) + m(r2)),
    );
    let (e_star, r_star, m_star) = if wall { (e_pair, r1, m(r1)) } else { bead_bead };
    let (_, _, tc) = match case {
        Case::WallAtTheBeadStep => hertz_impact(bead_bead.0, bead_bead.1, bead_bead.2, SPEED),
        _ => hertz_impact(e_star, r_star, m_star, SPEED),
    };
    let dt = tc / 10.0;
    let speed = match case {
        Case::FasterThanTheStepWasChosenFor => 4.0 * SPEED,
        _ => SPEED,
    };
    // The gap closes at `speed`: first touch `phase` of a step before the end of step 3.
    let gap = speed * dt * (3.0 - phase);
    let (lo, hi) = (Vec3::new(-0.02, -0.02, 0.0), Vec3::new(0.02, 0.02, 0.04));
    let mut w = match case {
        Case::Wall | Case::WallAtTheBeadStep => world(
            vec![glass.clone(), rigid(&glass)],
            models,
            vec![(Face::ZMin, 1)],
            lo,
            hi,
            Vec3::zeros(),
            dt,
            vec![particle(
                Vec3::new(0.0, 0.0, r1 + gap),
                Vec3::new(0.0, 0.0, -speed),
                Vec3::zeros(),
                r1,
                rho,
                0,
            )],
        ),
        _ => {
            // Equal and opposite momenta: the centre of mass stays put.
            let (m1, m2) = (m(r1), m(r2));
            let v1 = speed * m2 / (m1 + m2);
            let v2 = speed - v1;
            let z = 0.02;
            world(
                vec![glass],
                models,
                vec![],
                lo,
                hi,
                Vec3::zeros(),
                dt,
                vec![
                    particle(
                        Vec3::new(0.0, 0.0, z + r1 + gap),
                        Vec3::new(0.0, 0.0, -v1),
                        Vec3::zeros(),
                        r1,
                        rho,
                        0,
                    ),
                    particle(
                        Vec3::new(0.0, 0.0, z - r2),
                        Vec3::new(0.0, 0.0, v2),
                        Vec3::zeros(),
                        r2,
                        rho,
                        0,
                    ),
                ],
            )
        }
    };
    let two = w.particles.len() == 2;
    let overlap = |w: &dem_node::world::DemWorld| {
        let p = &w.particles;
        if two {
            p.radius[0] + p.radius[1] - (p.x[0] - p.x[1]).norm()
        } else {
            p.radius[0] - p.x[0].z
        }
    };
    let rec = run_impact(&mut w, overlap, 10_000);
    assert!(rec.delta_max > 0.0, "{case:?}: no contact");
    let p = &w.particles;
    let v_rel = if two { p.v[0].z - p.v[1].z } else { p.v[0].z };
    v_rel / speed
}

fn check(case: Case, phase_tolerance: f64) {
    let mut worst = (0.0f64, 0.0f64);
    for e_n in [0.2, 0.3, 0.45, 0.7, 0.9, 1.0] {
        let got: Vec<f64> = (0..PHASES)
            .map(|k| impact(case, e_n, (k as f64 + 0.5) / PHASES as f64))
            .collect();
        let mean = got.iter().sum::<f64>() / PHASES as f64;
        let spread = got
            .iter()
            .map(|g| (g / e_n - 1.0).abs())
            .fold(0.0, f64::max);
        println!(
            "{case:?} e_n = {e_n}: mean {mean:.5} ({:+.3} %), phases {:?}",
            100.0 * (mean / e_n - 1.0),
            got.iter().map(|g| format!("{g:.4}")).collect::<Vec<_>>()
        );
        worst = (worst.0.max((mean / e_n - 1.0).abs()), worst.1.max(spread));
        assert!(
            (mean / e_n - 1.0).abs() <= 0.005,
            "{case:?} e_n = {e_n}: mean restitution {mean:.5} over {PHASES} phases"
        );
        assert!(
            spread <= phase_tolerance,
            "{case:?} e_n = {e_n}: a phase is {:.2} % off: {got:?}",
            100.0 * spread
        );
    }
    println!(
        "{case:?}: worst mean {:.3} %, worst phase {:.3} %",
        100.0 * worst.0,
        100.0 * worst.1
    );
}

#[test]
fn a_bead_on_a_wall_rebounds_with_the_restitution_asked_at_tc_over_10() {
    check(Case::Wall, 0.012);
}

#[test]
fn two_equal_beads_rebound_with_the_restitution_asked_at_tc_over_10() {
    check(Case::Equal, 0.012);
}

#[test]
fn unequal_beads_rebound_with_the_restitution_asked_at_tc_over_10() {
    check(Case::Unequal, 0.012);
}

#[test]
fn a_wall_contact_stepped_with_the_bead_step_still_rebounds_as_asked() {
    check(Case::WallAtTheBeadStep, 0.012);
}

#[test]
fn a_faster_impact_than_the_step_was_chosen_for_still_rebounds_as_asked() {
    // t_c/7.6: the phase spread is second order in the step, 1.8 % here (the mean stays).
    check(Case::FasterThanTheStepWasChosenFor, 0.02);
}

/// The default (sampled) dashpot at t_c/10: the phase-averaged restitution misses e_n = 0.2
/// by more than 5 %, the reason `exact` exists.
#[test]
fn the_sampled_dashpot_misses_the_asked_restitution_at_tc_over_10() {
    let e_n = 0.2;
    let got: Vec<f64> = (0..PHASES)
        .map(|k| {
            impact_with(
                Case::Wall,
                e_n,
                (k as f64 + 0.5) / PHASES as f64,
                paper_models(),
            )
        })
        .collect();
    let mean = got.iter().sum::<f64>() / PHASES as f64;
    assert!(mean / e_n - 1.0 < -0.05, "sampled mean {mean} over {got:?}");
}
