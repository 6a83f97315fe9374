//! Di Felice (1994), Int. J. Multiphase Flow 20:153–159: the single-sphere drag with the
//! Dallavalle coefficient `C_d0 = (0.63 + 4.8/√Re)²`, corrected by `ε^{−χ}`,
//! `χ = 3.7 − 0.65 exp(−(1.5 − log₁₀ Re)²/2)`, with `Re = ρ_f ε |u−v| d / μ`:
//! `F = ½ ρ_f C_d0 (π d²/4) ε² |u−v| (u−v) ε^{−χ}`.
//!
//! **The ε factor (resolved, issue 13).** The paper defines the drag on a particle in a
//! suspension as "the product of the drag force on an unhindered particle, subject to the
//! same volumetric flux of fluid, and a voidage function ε^{−β}" (its abstract). The same
//! volumetric flux is the superficial slip ε|u−v|, in the force (ε²|u−v|²) and in Re, so
//! F₀ ε^{−χ} is exactly the formula above; this code follows the paper. Codes that carry one
//! ε more or less fold part of the pressure force into the drag (another split of
//! `−V∇p`); with Plunge's split (buoyancy and `−V∇p′` separate, `ε∇p` in the fluid) the
//! paper's form is the consistent one. At ε = 1 it is Dallavalle's single-sphere drag,
//! 13–19 % slower than the standard curve for mm glass beads (VALIDATION.md P1); the default
//! law is therefore `standard_ergun`, and this one is kept by its name.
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
