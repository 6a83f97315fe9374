//! Drag laws against published numbers: single-bead terminal speeds (VALIDATION.md P1), the
//! Ergun pressure drop of the ErgunTestMPI bed (P2), and the Stokes limit.
use dem_node::drag::{stokes, DragLaw, FluidProps};

const WATER: FluidProps = FluidProps {
    density: 998.2,
    viscosity: 1.0016e-3,
};
const GLASS: f64 = 2420.0;

/// Terminal speed: (ρ_p − ρ_f) g V = β(v) v, by bisection.
fn terminal_speed(law: DragLaw, d: f64) -> f64 {
    let weight = (GLASS - WATER.density) * 9.81 * std::f64::consts::PI / 6.0 * d.powi(3);
    let (mut lo, mut hi) = (0.0, 5.0);
    for _ in 0..200 {
        let v = 0.5 * (lo + hi);
        if law.coefficient(&WATER, d, 1.0, v) * v > weight {
            hi = v;
        } else {
            lo = v;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn terminal_speeds_of_glass_beads_match_the_published_table() {
    // VALIDATION.md P1: Schiller–Naumann 0.3783 / 0.3564 m/s, Dallavalle (Di Felice at
    // ε = 1) 0.3236 / 0.2991 m/s for d = 3.38 / 3.00 mm; the table has 4 digits.
    for (d, sn, dv) in [(3.38e-3, 0.3783, 0.3236), (3.00e-3, 0.3564, 0.2991)] {
        let v = terminal_speed(DragLaw::SchillerNaumann, d);
        assert!((v / sn - 1.0).abs() < 2e-3, "Schiller–Naumann d = {d}: {v}");
        let v = terminal_speed(DragLaw::DiFelice, d);
        assert!((v / dv - 1.0).abs() < 2e-3, "Di Felice d = {d}: {v}");
        // Gidaspow is Wen–Yu above ε = 0.8, which at ε = 1 is Schiller–Naumann.
        let v = terminal_speed(DragLaw::Gidaspow, d);
        assert!((v / sn - 1.0).abs() < 2e-3, "Gidaspow d = {d}: {v}");
    }
}

#[test]
fn gidaspow_gives_the_ergun_pressure_drop_of_the_packed_bed() {
    // VALIDATION.md P2 (CFDEMcoupling ErgunTestMPI): d = 1 mm, fluid ρ = 10, ν = 1.5e-4,
    // ε = 0.4513, bed 15.6 mm: Δp = 23.0, 115.1, 230.5 Pa at U_s = 0.002, 0.010, 0.020 m/s.
    let gas = FluidProps {
        density: 10.0,
        viscosity: 10.0 * 1.5e-4,
    };
    let (d, eps, height) = (1e-3, 0.4513, 0.0156);
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    for (u_s, dp) in [(0.002, 23.0), (0.010, 115.1), (0.020, 230.5)] {
        let u = u_s / eps; // interstitial slip through a fixed bed
        let beta = DragLaw::Gidaspow.coefficient(&gas, d, eps, u);
        // Drag per unit volume K u = n β u with n = (1 − ε)/V_p; set II: ε ∇p = K u.
        let k_u = (1.0 - eps) / vp * beta * u;
        let got = k_u / eps * height;
        assert!(
            (got / dp - 1.0).abs() < 0.01,
            "U_s = {u_s}: Δp = {got} Pa, Ergun {dp}"
        );
    }
}

#[test]
fn every_law_tends_to_stokes_drag_for_a_slow_single_sphere() {
    let d = 1e-4;
    let slow = 1e-9;
    let s = stokes(&WATER, d);
    for (law, factor) in [
        (DragLaw::SchillerNaumann, 1.0),
        (DragLaw::Gidaspow, 1.0),
        (DragLaw::Beetstra, 1.0),
        // Dallavalle's C_d = (0.63 + 4.8/√Re)² → 23.04/Re: 0.96 × Stokes.
        (DragLaw::DiFelice, 0.96),
    ] {
        let b = law.coefficient(&WATER, d, 1.0, slow);
        assert!(
            (b / (factor * s) - 1.0).abs() < 1e-3,
            "{law:?}: {b} against {}",
            factor * s
        );
    }
}

#[test]
fn drag_grows_as_the_bed_packs() {
    // Fewer voids, more drag, for every law (at fixed interstitial slip).
    for law in [DragLaw::DiFelice, DragLaw::Gidaspow, DragLaw::Beetstra] {
        let mut last = 0.0;
        for eps in [0.99, 0.9, 0.7, 0.5, 0.4] {
            let b = law.coefficient(&WATER, 3e-3, eps, 0.05);
            assert!(b > last, "{law:?} at ε = {eps}: {b} ≤ {last}");
            last = b;
        }
    }
}
