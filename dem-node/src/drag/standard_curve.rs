//! The standard drag curve of a single sphere, C_D(Re), in two forms:
//!
//! - [`clift_grace_weber_1978`]: the recommended piecewise correlations of Clift, Grace &
//!   Weber, *Bubbles, Drops and Particles* (1978), Table 5.2 — the tabulated standard curve,
//!   used as the reference in tests (VALIDATION.md P1's "standard curve" column, 0.3729 m/s
//!   for a 3.38 mm and 0.3455 m/s for a 3 mm glass bead, comes from it).
//! - [`cheng_2009`]: one smooth formula for the whole curve, Cheng, "Comparison of formulas
//!   for drag coefficient and settling velocity of spherical particles", Powder Technol.
//!   189 (2009) 395, eq. 6: `C_D = 24/Re (1 + 0.27 Re)^0.43 + 0.47 (1 − exp(−0.04 Re^0.38))`
//!   (Re < 2·10⁵). Smooth in Re, so the implicit drag has no kinks; the single-sphere drag
//!   of the `standard_ergun` law. Over the Re of 0.5–5 mm glass beads in water it puts the
//!   terminal speed within 2 % of the table (the test below); Brown & Lawler's (2003) and
//!   Turton & Levenspiel's (1986) fits were 3.3 % off at 0.5 mm and were not taken.

/// Terminal speed (m/s) of a sphere of diameter `d` and density `rho_p` in `fluid` under
/// gravity `g`, for a drag curve `cd(Re)`: bisection on ½ ρ C_D (π d²/4) w² = (ρ_p − ρ) V g.
pub fn terminal_speed(
    cd: impl Fn(f64) -> f64,
    fluid: &super::FluidProps,
    d: f64,
    rho_p: f64,
    g: f64,
) -> f64 {
    let pi = std::f64::consts::PI;
    let excess = (rho_p - fluid.density) * pi / 6.0 * d.powi(3) * g;
    let (mut lo, mut hi) = (1e-9, 10.0);
    for _ in 0..200 {
        let w = 0.5 * (lo + hi);
        let re = fluid.density * w * d / fluid.viscosity;
        if 0.5 * fluid.density * cd(re) * pi / 4.0 * d * d * w * w > excess {
            hi = w;
        } else {
            lo = w;
        }
    }
    lo
}

/// Clift, Grace & Weber (1978), Table 5.2, for 0 < Re ≤ 3.38·10⁵ (w = log₁₀ Re).
pub fn clift_grace_weber_1978(re: f64) -> f64 {
    let w = re.log10();
    if re <= 0.01 {
        3.0 / 16.0 + 24.0 / re
    } else if re <= 20.0 {
        24.0 / re * (1.0 + 0.1315 * re.powf(0.82 - 0.05 * w))
    } else if re <= 260.0 {
        24.0 / re * (1.0 + 0.1935 * re.powf(0.6305))
    } else if re <= 1.5e3 {
        10f64.powf(1.6435 - 1.1242 * w + 0.1558 * w * w)
    } else if re <= 1.2e4 {
        10f64.powf(-2.4571 + 2.5558 * w - 0.9295 * w * w + 0.1049 * w * w * w)
    } else if re <= 4.4e4 {
        10f64.powf(-1.9181 + 0.6370 * w - 0.0636 * w * w)
    } else {
        10f64.powf(-4.3390 + 1.5809 * w - 0.1546 * w * w)
    }
}

/// Cheng (2009), eq. 6.
pub fn cheng_2009(re: f64) -> f64 {
    24.0 / re * (1.0 + 0.27 * re).powf(0.43) + 0.47 * (1.0 - (-0.04 * re.powf(0.38)).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terminal(cd: fn(f64) -> f64, d: f64, rho_p: f64) -> f64 {
        let water = crate::drag::FluidProps {
            density: 998.2,
            viscosity: 1.0016e-3,
        };
        terminal_speed(cd, &water, d, rho_p, 9.81)
    }

    #[test]
    fn the_table_gives_validation_md_p1_standard_curve_speeds() {
        // VALIDATION.md P1 (glass, ρ_p = 2420 kg/m³, water at 20 °C).
        for (d, want) in [(3.38e-3, 0.3729), (3.0e-3, 0.3455)] {
            let w = terminal(clift_grace_weber_1978, d, 2420.0);
            assert!((w / want - 1.0).abs() < 0.003, "d = {d}: {w:.4} vs {want}");
        }
    }

    #[test]
    fn the_table_has_the_known_values_and_stokes_limit() {
        // Values read off the standard curve (Clift et al. 1978, fig. 5.3; Re = 1: 27,
        // 10: 4.2, 100: 1.09, 1000: 0.47), within 3 %.
        for (re, cd) in [(1.0, 27.2), (10.0, 4.26), (100.0, 1.09), (1000.0, 0.471)] {
            let got = clift_grace_weber_1978(re);
            assert!((got / cd - 1.0).abs() < 0.03, "Re = {re}: {got} vs {cd}");
        }
        assert!((clift_grace_weber_1978(1e-4) * 1e-4 / 24.0 - 1.0).abs() < 1e-4);
        assert!((cheng_2009(1e-4) * 1e-4 / 24.0 - 1.0).abs() < 1e-3);
    }

    /// The smooth fit stays within 3.5 % of the table in C_D over Re = 3 … 3 000, and puts
    /// the terminal speed of glass beads (ρ_p = 2500) of 0.5–5 mm within 2 % of the table's.
    #[test]
    fn the_smooth_fit_follows_the_table() {
        let mut worst = 0.0f64;
        for k in 0..=300 {
            let re = 10f64.powf(0.5 + 3.0 * k as f64 / 300.0);
            let r = cheng_2009(re) / clift_grace_weber_1978(re) - 1.0;
            worst = worst.max(r.abs());
        }
        assert!(worst < 0.035, "largest C_D deviation {worst:.4}");
        for k in 0..=45 {
            let d = 0.5e-3 * 10f64.powf(k as f64 / 45.0);
            let (a, b) = (
                terminal(clift_grace_weber_1978, d, 2500.0),
                terminal(cheng_2009, d, 2500.0),
            );
            assert!((b / a - 1.0).abs() < 0.02, "d = {d:.2e}: {b:.4} vs {a:.4}");
        }
    }
}
