//! Gidaspow (1994), *Multiphase Flow and Fluidization*: Ergun (1952) for ε ≤ 0.8,
//! Wen & Yu (1966) above. Interphase coefficient per unit volume
//! - Ergun: `K = 150 (1−ε)² μ / (ε d²) + 1.75 (1−ε) ρ_f |u−v| / d`,
//! - Wen–Yu: `K = ¾ C_d ε (1−ε) ρ_f |u−v| / d · ε^{−2.65}`, `C_d = 24/(εRe)(1 + 0.15 (εRe)^0.687)`
//!   (0.44 above εRe = 1000), `Re = ρ_f |u−v| d / μ`;
//!
//! and per particle `β = K V_p / (1 − ε)`.
use super::{reynolds, stokes, FluidProps};

/// β (kg/s).
pub fn coefficient(fluid: &FluidProps, d: f64, eps: f64, slip: f64) -> f64 {
    let solid = 1.0 - eps;
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    if solid <= 0.0 {
        // Dilute limit of Wen–Yu: the single-sphere Schiller–Naumann drag.
        return super::schiller_naumann_1933::coefficient(fluid, d, slip);
    }
    let k = if eps <= 0.8 {
        150.0 * solid * solid * fluid.viscosity / (eps * d * d)
            + 1.75 * solid * fluid.density * slip / d
    } else {
        let re = eps * reynolds(fluid, d, slip);
        let cd = if re <= 0.0 {
            return stokes(fluid, d) * eps.powf(-2.65);
        } else if re < 1000.0 {
            24.0 / re * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44
        };
        0.75 * cd * eps * solid * fluid.density * slip / d * eps.powf(-2.65)
    };
    k * vp / solid
}
