//! Materials and the effective properties of a contact between two of them.
//!
//! Normal stiffness factor `K_n = (4/3) E* √r*` (paper eq. 7 for like materials, where
//! `E* = E / (2(1−ν²))`; Johnson 1985 §4.2 `1/E* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂` for unlike ones),
//! tangential factor `K_t = 8 ((2−ν₁)/G₁ + (2−ν₂)/G₂)⁻¹ √r* δ^½` (Mindlin 1949, paper eq. 9).
//! A rigid material (walls) contributes zero compliance.

use crate::contact::ContactModels;
use serde::{Deserialize, Serialize};

/// One material as written in a scene.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used by particle sets and walls.
    pub name: String,
    /// Young's modulus E (Pa). Ignored when `rigid`.
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
    /// Sliding friction coefficient μ (paper eq. 18).
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Normal restitution coefficient e_n, fixes α′ (paper eq. 25).
    pub restitution: f64,
    /// Tangential "restitution" e_t of the tangential dashpot (paper eq. 26); default e_n.
    #[serde(default)]
    pub tangential_restitution: Option<f64>,
    /// Rolling friction coefficient μ_r (used only when the rolling slot is on).
    #[serde(default)]
    pub rolling_friction: f64,
    /// Infinitely stiff (a wall that does not deform).
    #[serde(default)]
    pub rigid: bool,
}

fn default_friction() -> f64 {
    0.5
}

impl Material {
    /// Glass of modulus `youngs_modulus`, Poisson ratio `poisson_ratio` and `density`, with
    /// the wet dump's bead contact (μ = 0.3, e_n = 0.9): the material of the single-bead
    /// and small-world tests.
    pub fn glass(youngs_modulus: f64, poisson_ratio: f64, density: f64) -> Self {
        Material {
            name: "glass".into(),
            youngs_modulus,
            poisson_ratio,
            density,
            friction: 0.3,
            restitution: 0.9,
            tangential_restitution: None,
            rolling_friction: 0.0,
            rigid: false,
        }
    }

    /// Elastic compliance `(1−ν²)/E` (zero when rigid).
    pub fn normal_compliance(&self) -> f64 {
        if self.rigid {
            0.0
        } else {
            (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus
        }
    }

    /// Shear modulus `G = E / (2(1+ν))`.
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Tangential compliance `(2−ν)/G` (zero when rigid).
    pub fn tangential_compliance(&self) -> f64 {
        if self.rigid {
            0.0
        } else {
            (2.0 - self.poisson_ratio) / self.shear_modulus()
        }
    }

    /// Tangential restitution used by the tangential dashpot.
    pub fn tangential_restitution(&self) -> f64 {
        self.tangential_restitution.unwrap_or(self.restitution)
    }
}

/// Effective constants of a contact between two materials, computed once at setup.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    /// `(4/3) E*` so that `K_n = kn_factor √r*` (eq. 7).
    pub kn_factor: f64,
    /// `8 ((2−ν₁)/G₁ + (2−ν₂)/G₂)⁻¹` so that `K_t = kt_factor √(r* δ)` (eq. 9).
    pub kt_factor: f64,
    /// Dimensionless normal damping α′ (eq. 25) from e_n, tabulated over the step
    /// (calibrated on the discrete integrator); `None` without damping.
    pub alpha_n: Option<&'static crate::contact::damping::AlphaTable>,
    /// `(2|ln e_t|/π) / √(1 + (ln e_t/π)²)` so that `η_s = beta_t √(m* K_t)` (eq. 26).
    pub beta_t: f64,
    /// Sliding friction μ.
    pub friction: f64,
    /// Rolling friction μ_r.
    pub rolling_friction: f64,
    /// Normal restitution coefficient of the pair.
    pub restitution: f64,
}

impl PairParams {
    /// Effective constants for materials `a` and `b`, each slot's from that slot. Restitution
    /// and friction of unlike materials are the arithmetic means (`docs/dem-model.md`).
    pub fn new(a: &Material, b: &Material, models: &ContactModels) -> Self {
        let e_n = 0.5 * (a.restitution + b.restitution);
        let (kt_factor, beta_t) = models.tangential.coefficients(a, b);
        PairParams {
            kn_factor: models.normal.stiffness_factor(a, b),
            kt_factor,
            alpha_n: models.damping.coefficient(e_n),
            beta_t,
            friction: 0.5 * (a.friction + b.friction),
            rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
            restitution: e_n,
        }
    }
}

/// Pair constants for every ordered pair of materials, indexed `[a * n + b]`.
#[derive(Debug, Clone)]
pub struct PairTable {
    n: usize,
    entries: Vec<PairParams>,
}

impl PairTable {
    /// Build the table for `materials` (walls use the same table).
    pub fn new(materials: &[Material], models: &ContactModels) -> Self {
        let n = materials.len();
        let mut entries = Vec::with_capacity(n * n);
        for a in materials {
            for b in materials {
                entries.push(PairParams::new(a, b, models));
            }
        }
        PairTable { n, entries }
    }

    /// Constants of the contact between materials `a` and `b`.
    #[inline(always)]
    pub fn get(&self, a: u16, b: u16) -> &PairParams {
        &self.entries[a as usize * self.n + b as usize]
    }
}
