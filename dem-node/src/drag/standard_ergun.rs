//! `standard_ergun`: a drag law with both limits right (issue 13), the default.
//!
//! - **Dilute** (and a lone sphere): Wen & Yu (1966), Chem. Eng. Prog. Symp. Ser. 62:100,
//!   `K = ¾ C_D ε (1−ε) ρ_f |u−v| / d · ε^{−2.65}` with the *standard drag curve* for C_D at
//!   `Re = ε ρ_f |u−v| d / μ` (Cheng 2009, `standard_curve::cheng_2009`), so that at ε = 1 a
//!   bead settles at the standard curve's terminal speed (within 2 % of Clift, Grace &
//!   Weber's table for 0.5–5 mm glass beads in water). Gidaspow's Wen–Yu uses
//!   Schiller–Naumann (2–4 % fast at these Re), Di Felice's Dallavalle C_D is 13–19 % slow
//!   (VALIDATION.md P1).
//! - **Dense**: Ergun (1952), Chem. Eng. Prog. 48:89,
//!   `K = 150 (1−ε)² μ / (ε d²) + 1.75 (1−ε) ρ_f |u−v| / d`.
//! - **Between**: the smooth switch of Huilin & Gidaspow (2003), Chem. Eng. Sci. 58:3777,
//!   `φ = ½ + atan(262.5 (ε_s − 0.2)) / π`, ε_s = 1 − ε, `K = (1−φ) K_WY + φ K_E`, shifted
//!   and rescaled so that it is exactly 0 in clear fluid (the published φ is 0.006 at
//!   ε_s = 0, which would add 0.6 % of Ergun's inertial term, up to 3 % of a lone bead's
//!   drag at Re ≈ 1 000). At ε_s ≥ 0.36 (packed beds) φ > 0.992: Ergun within 1 %.
//!
//! Per particle `β = K V_p / (1 − ε)`, the force `β (u − v)`; the pressure-gradient and
//! buoyancy forces are separate (`−V ∇p`, the fluid's momentum carries `ε ∇p`: the
//! convention of Gidaspow's K).
use super::standard_curve::cheng_2009;
use super::{stokes, FluidProps};

/// Huilin & Gidaspow's switch, rescaled to vanish at ε_s = 0 and reach 1 as ε_s → ∞.
pub fn switch(solid: f64) -> f64 {
    /// The published switch at ε_s = 0, computed once (it costs an `atan` per call).
    static P0: std::sync::LazyLock<f64> = std::sync::LazyLock::new(|| published_switch(0.0));
    let p0 = *P0;
    ((published_switch(solid) - p0) / (1.0 - p0)).clamp(0.0, 1.0)
}

/// Huilin & Gidaspow's φ as published: `½ + atan(262.5 (ε_s − 0.2)) / π`.
fn published_switch(solid: f64) -> f64 {
    0.5 + (262.5 * (solid - 0.2)).atan() / std::f64::consts::PI
}

/// β (kg/s).
pub fn coefficient(fluid: &FluidProps, d: f64, eps: f64, slip: f64) -> f64 {
    let eps = eps.clamp(1e-3, 1.0);
    let solid = 1.0 - eps;
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    // Per particle, divided by V_p / (1 − ε) already: Wen–Yu and Ergun as β / V_p.
    let re = fluid.density * eps * slip * d / fluid.viscosity;
    let wen_yu = if re <= 0.0 {
        // Re → 0: C_D → 24/Re, i.e. Stokes × ε^{−2.65}.
        stokes(fluid, d) * eps.powf(-2.65) / vp
    } else {
        0.75 * cheng_2009(re) * eps * fluid.density * slip / d * eps.powf(-2.65)
    };
    let phi = switch(solid);
    if phi == 0.0 {
        return wen_yu * vp;
    }
    let ergun = 150.0 * solid * fluid.viscosity / (eps * d * d) + 1.75 * fluid.density * slip / d;
    ((1.0 - phi) * wen_yu + phi * ergun) * vp
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag::standard_curve::clift_grace_weber_1978;

    const WATER: FluidProps = FluidProps {
        density: 998.2,
        viscosity: 1.0016e-3,
    };

    /// Terminal speed at ε = 1 from β: β(w) w = (ρ_p − ρ_f) V g (bisection).
    fn terminal_by_law(d: f64, rho_p: f64) -> f64 {
        let excess = (rho_p - WATER.density) * std::f64::consts::PI / 6.0 * d.powi(3) * 9.81;
        let (mut lo, mut hi) = (1e-9, 10.0);
        for _ in 0..200 {
            let w = 0.5 * (lo + hi);
            if coefficient(&WATER, d, 1.0, w) * w > excess {
                hi = w;
            } else {
                lo = w;
            }
        }
        lo
    }

    /// The same from the tabulated standard curve (Clift, Grace & Weber 1978, Table 5.2).
    fn terminal_by_table(d: f64, rho_p: f64) -> f64 {
        crate::drag::standard_curve::terminal_speed(clift_grace_weber_1978, &WATER, d, rho_p, 9.81)
    }

    #[test]
    fn a_lone_glass_bead_settles_at_the_standard_curve_speed_from_half_a_mm_to_5_mm() {
        for rho_p in [2420.0, 2500.0] {
            for k in 0..=20 {
                let d = 0.5e-3 * 10f64.powf(k as f64 / 20.0);
                let (law, table) = (terminal_by_law(d, rho_p), terminal_by_table(d, rho_p));
                assert!(
                    (law / table - 1.0).abs() < 0.03,
                    "d = {:.2} mm, ρ_p = {rho_p}: {law:.4} vs the table's {table:.4} m/s",
                    d * 1e3
                );
            }
        }
    }

    /// Packed beds: β within 10 % of Ergun's per-particle coefficient over ε = 0.36 … 0.6 and
    /// superficial Re from creeping flow to 100.
    #[test]
    fn a_packed_bed_follows_ergun() {
        for eps in [0.36, 0.40, 0.45, 0.50, 0.55, 0.60] {
            for re_sup in [1e-3, 0.1, 1.0, 10.0, 100.0] {
                let d = 1e-3;
                let superficial = re_sup * WATER.viscosity / (WATER.density * d);
                let slip = superficial / eps;
                let vp = std::f64::consts::PI / 6.0 * d.powi(3);
                let solid = 1.0 - eps;
                let ergun = (150.0 * solid * WATER.viscosity / (eps * d * d)
                    + 1.75 * WATER.density * slip / d)
                    * vp;
                let got = coefficient(&WATER, d, eps, slip);
                assert!(
                    (got / ergun - 1.0).abs() < 0.10,
                    "ε = {eps}, Re = {re_sup}: β = {got:e}, Ergun {ergun:e}"
                );
            }
        }
    }

    #[test]
    fn the_switch_is_zero_in_clear_fluid_and_smooth() {
        assert_eq!(switch(0.0), 0.0);
        assert!(switch(0.36) > 0.99);
        assert!((switch(0.2) - 0.5).abs() < 0.01);
        // Monotone, no jump larger than the local slope allows on a fine grid.
        let mut last = 0.0;
        for k in 1..=1000 {
            let s = 0.6 * k as f64 / 1000.0;
            let v = switch(s);
            assert!(
                v >= last && v - last < 0.06,
                "switch({s}) = {v} after {last}"
            );
            last = v;
        }
        // The law is continuous in ε across the switch (no Gidaspow jump at ε = 0.8).
        let f = |e: f64| coefficient(&WATER, 2e-3, e, 0.1);
        // A step of 1e-4 in ε changes β by under 1 % anywhere (Gidaspow's jump is ~15 %).
        for k in 0..6000 {
            let e = 0.4 + 0.6 * k as f64 / 6000.0;
            let (a, b) = (f(e), f((e + 1e-4).min(1.0)));
            assert!(
                (b / a - 1.0).abs() < 0.01,
                "β jumps between ε = {e} and {}",
                e + 1e-4
            );
        }
    }
}
