//! Schiller & Naumann (1933), VDI Zeitschrift 77: `C_d = 24/Re (1 + 0.15 Re^0.687)` for
//! Re < 1000, 0.44 above; `F = ½ ρ_f C_d (π d²/4) |u−v| (u−v)`.
use super::{reynolds, stokes, FluidProps};

/// β (kg/s) for a single sphere.
pub fn coefficient(fluid: &FluidProps, d: f64, slip: f64) -> f64 {
    let re = reynolds(fluid, d, slip);
    if re <= 0.0 {
        return stokes(fluid, d);
    }
    let cd = if re < 1000.0 {
        24.0 / re * (1.0 + 0.15 * re.powf(0.687))
    } else {
        0.44
    };
    0.5 * fluid.density * cd * std::f64::consts::PI * d * d / 4.0 * slip
}
