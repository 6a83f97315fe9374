//! Di Felice (1994), Int. J. Multiphase Flow 20:153–159: the single-sphere drag with the
//! Dallavalle coefficient `C_d0 = (0.63 + 4.8/√Re)²`, corrected by `ε^{−χ}`,
//! `χ = 3.7 − 0.65 exp(−(1.5 − log₁₀ Re)²/2)`, with `Re = ρ_f ε |u−v| d / μ`:
//! `F = ½ ρ_f C_d0 (π d²/4) ε² |u−v| (u−v) ε^{−χ}` (Di Felice's F_d0 ε^{−χ} with the
//! superficial slip ε|u−v|). Codes differ by a factor ε here (CFDEMcoupling's `DiFelice`
//! uses ε^{3−χ}, folding the pressure-gradient share in); the packed-bed test of the coupling
//! decides which convention the coupled force balance needs. At ε = 1 both are Dallavalle's
//! single-sphere drag.
use super::{stokes, FluidProps};

/// β (kg/s).
pub fn coefficient(fluid: &FluidProps, d: f64, eps: f64, slip: f64) -> f64 {
    let re = fluid.density * eps * slip * d / fluid.viscosity;
    if re <= 0.0 {
        // Re → 0: C_d0 → 23.04/Re, i.e. 0.96 × Stokes at ε = 1, times ε^{1−χ}, χ → 3.7.
        return 23.04 / 24.0 * stokes(fluid, d) * eps * eps.powf(-3.7);
    }
    let cd0 = (0.63 + 4.8 / re.sqrt()).powi(2);
    let chi = 3.7 - 0.65 * (-(1.5 - re.log10()).powi(2) / 2.0).exp();
    0.5 * fluid.density * cd0 * std::f64::consts::PI * d * d / 4.0
        * eps
        * eps
        * slip
        * eps.powf(-chi)
}
