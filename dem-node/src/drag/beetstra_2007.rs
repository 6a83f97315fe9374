//! Beetstra, van der Hoef & Kuipers (2007), AIChE J. 53:489–501, monodisperse fit:
//! `F / (3π μ d ε U) = 10φ/ε² + ε²(1 + 1.5√φ) + 0.413 Re/(24ε²) · (1/ε + 3εφ + 8.4 Re^{−0.343})
//! / (1 + 10^{3φ} Re^{−(1+4φ)/2})`, φ = 1 − ε, `U = ε|u−v|` the superficial slip and
//! `Re = ρ_f U d / μ`. The force F here is the total fluid force (pressure gradient
//! included); β = F / |u−v|.
use super::{stokes, FluidProps};

/// β (kg/s).
pub fn coefficient(fluid: &FluidProps, d: f64, eps: f64, slip: f64) -> f64 {
    let phi = 1.0 - eps;
    let u_sup = eps * slip;
    let re = fluid.density * u_sup * d / fluid.viscosity;
    let mut f = 10.0 * phi / (eps * eps) + eps * eps * (1.0 + 1.5 * phi.sqrt());
    if re > 0.0 {
        f += 0.413 * re / (24.0 * eps * eps)
            * (1.0 / eps + 3.0 * eps * phi + 8.4 * re.powf(-0.343))
            / (1.0 + 10f64.powf(3.0 * phi) * re.powf(-(1.0 + 4.0 * phi) / 2.0));
    }
    stokes(fluid, d) * eps * eps * f
}
