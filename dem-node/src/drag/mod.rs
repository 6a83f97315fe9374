//! Fluid drag on a sphere, as a per-particle drag coefficient β (kg/s) such that the force
//! on the particle is `F = β (u_f − v)`; the integrator treats it implicitly
//! ([`crate::integrate`]). Each law is named after its paper and year (salva style), chosen
//! by name in a scene's effects (coupling issue). The void fraction ε is that of the fluid
//! cell around the particle (1 for a single sphere in clear fluid).

pub mod beetstra_2007;
pub mod di_felice_1994;
pub mod gidaspow_1994;
pub mod schiller_naumann_1933;
pub mod standard_curve;
pub mod standard_ergun;

use serde::{Deserialize, Serialize};

/// Fluid properties the drag laws need.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
pub struct FluidProps {
    /// Density ρ_f (kg/m³).
    pub density: f64,
    /// Dynamic viscosity μ (Pa·s).
    pub viscosity: f64,
}

/// The drag law of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DragLaw {
    /// Single sphere, standard-curve fit (Schiller & Naumann 1933).
    SchillerNaumann,
    /// Dallavalle C_d with the ε^{−χ} voidage correction (Di Felice 1994).
    DiFelice,
    /// Ergun below ε = 0.8, Wen–Yu above (Gidaspow 1994).
    Gidaspow,
    /// Lattice-Boltzmann fit for monodisperse arrays (Beetstra, van der Hoef & Kuipers 2007).
    Beetstra,
    /// The standard drag curve (Cheng 2009) × Wen–Yu's ε^{−2.65} when dilute, Ergun when
    /// dense, Huilin–Gidaspow's switch between (`standard_ergun`).
    StandardErgun,
}

impl DragLaw {
    /// Drag coefficient β (kg/s) of a sphere of diameter `d` in a cell of void fraction
    /// `eps`, at relative speed `slip` = |u_f − v|.
    pub fn coefficient(&self, fluid: &FluidProps, d: f64, eps: f64, slip: f64) -> f64 {
        match self {
            DragLaw::SchillerNaumann => schiller_naumann_1933::coefficient(fluid, d, slip),
            DragLaw::DiFelice => di_felice_1994::coefficient(fluid, d, eps, slip),
            DragLaw::Gidaspow => gidaspow_1994::coefficient(fluid, d, eps, slip),
            DragLaw::Beetstra => beetstra_2007::coefficient(fluid, d, eps, slip),
            DragLaw::StandardErgun => standard_ergun::coefficient(fluid, d, eps, slip),
        }
    }
}

/// Particle Reynolds number `ρ_f |u − v| d / μ`.
pub fn reynolds(fluid: &FluidProps, d: f64, slip: f64) -> f64 {
    fluid.density * slip * d / fluid.viscosity
}

/// Stokes drag coefficient `3π μ d` (the Re → 0 limit of every law at ε = 1).
pub fn stokes(fluid: &FluidProps, d: f64) -> f64 {
    3.0 * std::f64::consts::PI * fluid.viscosity * d
}
