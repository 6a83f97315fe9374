//! Normal elastic spring: Hertz `e_n = K_n δ^{3/2}`, `K_n = (4/3) E* √r*` (paper eqs. 6, 7, 11).
//!
//! The slot owns its pair coefficient ([`NormalModel::stiffness_factor`]), its force and
//! stored energy, and the contact time the DEM step is chosen from
//! ([`NormalModel::contact_time`], eq. 27).
use super::ContactGeometry;
use crate::material::{Material, PairParams};
use crate::timestep::hertz_contact_time;
use serde::{Deserialize, Serialize};

/// Normal spring slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum NormalModel {
    /// Hertz (1882), paper eq. 6–7.
    #[default]
    Hertz,
}

impl NormalModel {
    /// Pair coefficient `(4/3) E*` with `1/E* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂`, so that
    /// `K_n = factor √r*` (eq. 7; Johnson 1985 §4.2 for unlike materials).
    pub fn stiffness_factor(&self, a: &Material, b: &Material) -> f64 {
        match self {
            NormalModel::Hertz => 4.0 / 3.0 / (a.normal_compliance() + b.normal_compliance()),
        }
    }

    /// Contact time of two equal spheres of `radius` and `material` meeting at `speed`,
    /// from which the DEM step is chosen (eq. 27).
    pub fn contact_time(&self, material: &Material, radius: f64, speed: f64) -> f64 {
        match self {
            NormalModel::Hertz => hertz_contact_time(
                radius,
                material.density,
                material.youngs_modulus,
                material.poisson_ratio,
                speed,
            ),
        }
    }

    /// One line for the start-of-run report.
    pub fn describe(&self) -> String {
        format!("{self:?} (eqs. 6-7, 11)")
    }

    /// Elastic normal force `e_n` and the Hertz constant `K_n`.
    #[inline(always)]
    pub fn force(&self, params: &PairParams, geom: &ContactGeometry) -> (f64, f64) {
        self.force_with(params, geom, geom.delta.sqrt())
    }

    /// As [`NormalModel::force`] with `√δ` already at hand.
    #[inline(always)]
    pub fn force_with(
        &self,
        params: &PairParams,
        geom: &ContactGeometry,
        sqrt_d: f64,
    ) -> (f64, f64) {
        match self {
            NormalModel::Hertz => {
                let k_n = params.kn_factor * geom.r_eff.sqrt();
                (k_n * geom.delta * sqrt_d, k_n)
            }
        }
    }

    /// Stored elastic energy `∫ e_n dδ = (2/5) K_n δ^{5/2}`.
    #[inline(always)]
    pub fn energy(&self, k_n: f64, delta: f64) -> f64 {
        match self {
            NormalModel::Hertz => 0.4 * k_n * delta * delta * delta.sqrt(),
        }
    }
}
