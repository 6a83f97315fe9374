//! Tangential spring, dashpot and Coulomb slider (paper eqs. 14–19, 26; Mindlin 1949).
//!
//! Incremental spring `e_t ← e_t − K_t Δs_t` with `K_t` from eq. 9, kept in the current
//! tangent plane (the stored vector is projected and rescaled to its old length each step,
//! so it turns with the contact), dashpot `d_t = −η_s v_t` with `η_s` from eq. 26, and the
//! slider: if `|e_t| > μ e_n`, `e_t = μ e_n e_t/|e_t|` and `d_t = 0` (eqs. 18–19).
//!
//! The slot owns its pair coefficients ([`TangentialModel::coefficients`], eqs. 9, 26), the
//! force ([`TangentialModel::force`]) and its stored energy.
use crate::material::{Material, PairParams};
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Tangential slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum TangentialModel {
    /// No tangential force (frictionless spheres).
    None,
    /// Mindlin (1949) incremental spring with Coulomb slider, paper eqs. 14–19.
    Mindlin {
        /// Which normal force bounds the slider.
        #[serde(default)]
        coulomb: CoulombBasis,
    },
}

impl Default for TangentialModel {
    fn default() -> Self {
        TangentialModel::Mindlin {
            coulomb: CoulombBasis::Total,
        }
    }
}

/// The tangential force of one step, with the spring and dashpot constants the twisting
/// slot reuses (Marshall 2009).
#[derive(Debug, Clone, Copy)]
pub struct TangentialForce {
    /// Spring + dashpot force on i (global axes, tangent plane).
    pub force: Vec3,
    /// Energy dissipated by the dashpot and the slider (J).
    pub dissipated: f64,
    /// `K_t = kt_factor √(r* δ)` (N/m).
    pub k_t: f64,
    /// `η_s = beta_t √(m* K_t)` (N·s/m).
    pub eta_t: f64,
}

impl TangentialModel {
    /// Pair coefficients `(kt_factor, beta_t)`: `K_t = kt_factor √(r* δ)` with
    /// `kt_factor = 8 ((2−ν₁)/G₁ + (2−ν₂)/G₂)⁻¹` (Mindlin 1949, eq. 9), and
    /// `η_s = beta_t √(m* K_t)` with `beta_t = (2|ln e_t|/π) / √(1 + (ln e_t/π)²)` (eq. 26),
    /// `e_t` the mean tangential restitution of the pair. Zero when off.
    pub fn coefficients(&self, a: &Material, b: &Material) -> (f64, f64) {
        match self {
            TangentialModel::None => (0.0, 0.0),
            TangentialModel::Mindlin { .. } => {
                let ct = a.tangential_compliance() + b.tangential_compliance();
                let e_t = 0.5 * (a.tangential_restitution() + b.tangential_restitution());
                let ln_t = e_t.ln().abs() / std::f64::consts::PI;
                let beta_t = if e_t >= 1.0 {
                    0.0
                } else {
                    2.0 * ln_t / (1.0 + ln_t * ln_t).sqrt()
                };
                (8.0 / ct, beta_t)
            }
        }
    }

    /// The tangential force of a closed contact (eqs. 14–19, 26) from the contact radius
    /// `√(r* δ)`, the tangential velocity `v_t`, and the normal forces that may bound the
    /// slider (`total` and `elastic`); `None` when the slot is off.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn force(
        &self,
        params: &PairParams,
        m_eff: f64,
        contact_radius: f64,
        spring: &mut Vec3,
        n: Vec3,
        v_t: Vec3,
        total: f64,
        elastic: f64,
        dt: f64,
    ) -> Option<TangentialForce> {
        let TangentialModel::Mindlin { coulomb } = *self else {
            return None;
        };
        let normal = match coulomb {
            CoulombBasis::Total => total.max(0.0),
            CoulombBasis::Elastic => elastic,
        };
        let k_t = params.kt_factor * contact_radius;
        let eta_t = params.beta_t * (m_eff * k_t).sqrt();
        let out = mindlin(spring, n, v_t, k_t, eta_t, params.friction * normal, dt);
        Some(TangentialForce {
            force: out.force,
            dissipated: out.dissipated,
            k_t,
            eta_t,
        })
    }

    /// `(stored energy, K_t, η_s)` of the spring at contact radius `a`; zeros when off.
    pub fn stored_energy(
        &self,
        params: &PairParams,
        m_eff: f64,
        a: f64,
        spring: &Vec3,
    ) -> (f64, f64, f64) {
        match self {
            TangentialModel::None => (0.0, 0.0, 0.0),
            TangentialModel::Mindlin { .. } => {
                let k_t = params.kt_factor * a;
                let eta_t = params.beta_t * (m_eff * k_t).sqrt();
                let e = if k_t > 0.0 {
                    spring.norm_squared() / (2.0 * k_t)
                } else {
                    0.0
                };
                (e, k_t, eta_t)
            }
        }
    }

    /// One line for the start-of-run report.
    pub fn describe(&self) -> &'static str {
        match self {
            TangentialModel::None => "none",
            TangentialModel::Mindlin {
                coulomb: CoulombBasis::Total,
            } => "mindlin + coulomb on the total normal force (eqs. 14-19, 26)",
            TangentialModel::Mindlin {
                coulomb: CoulombBasis::Elastic,
            } => "mindlin + coulomb on the elastic normal force (eqs. 14-19 as printed, 26)",
        }
    }
}

/// The normal force in the Coulomb limit `|e_t| ≤ μ N`.
///
/// The paper's eq. 18 writes `N = e_n`, the elastic part only. Coulomb's law bounds the
/// friction by the actual normal force, dashpot included (as LIGGGHTS and LAMMPS do); with
/// the elastic part only, the friction impulse of a damped impact falls short of impulse
/// theory (5 % at e = 0.5 in Chung & Ooi test 6). Default: `Total`; `Elastic` is the
/// literal eq. 18. See `docs/dem-model.md`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CoulombBasis {
    /// Total normal force (elastic + dashpot, ≥ 0).
    #[default]
    Total,
    /// Elastic normal force only (paper eq. 18 as printed).
    Elastic,
}

/// Result of the tangential law for one step.
#[derive(Debug, Clone, Copy)]
pub struct TangentialOutput {
    /// Tangential force on i (spring + dashpot).
    pub force: Vec3,
    /// Energy dissipated by the dashpot and by sliding (J).
    pub dissipated: f64,
}

/// Mindlin spring with Coulomb slider. `spring` is the history `e_t`; `v_t` the tangential
/// relative velocity of i's contact point; `limit = μ N`.
///
/// Dissipation: dashpot work `η_s |v_t|² Δt` plus the slider's share, the work of the mean
/// spring force over the step minus the change of stored energy (zero while it sticks).
#[inline(always)]
pub fn mindlin(
    spring: &mut Vec3,
    n: Vec3,
    v_t: Vec3,
    k_t: f64,
    eta_t: f64,
    limit: f64,
    dt: f64,
) -> TangentialOutput {
    // Keep the spring in the current tangent plane, preserving its length.
    let old2 = spring.norm_squared();
    if old2 > 0.0 {
        let proj = *spring - spring.dot(&n) * n;
        let p2 = proj.norm_squared();
        *spring = if p2 > 0.0 {
            proj * (old2 / p2).sqrt()
        } else {
            Vec3::zeros()
        };
    }
    let old = *spring;
    let ds = dt * v_t;
    // Increment (eq. 15): Δs = v_t Δt.
    *spring -= k_t * ds;
    let s2 = spring.norm_squared();
    let (force, damping_loss) = if s2 > limit * limit {
        // Slider (eqs. 18–19): the spring is cut back to μ N and the dashpot is off.
        let s = s2.sqrt();
        *spring *= if limit > 0.0 { limit / s } else { 0.0 };
        (*spring, 0.0)
    } else {
        (*spring - eta_t * v_t, eta_t * v_t.norm_squared() * dt)
    };
    let stored = |s: &Vec3| {
        if k_t > 0.0 {
            s.norm_squared() / (2.0 * k_t)
        } else {
            0.0
        }
    };
    let elastic = stored(spring);
    let slider_loss = (-0.5 * (old + *spring).dot(&ds) - (elastic - stored(&old))).max(0.0);
    TangentialOutput {
        force,
        dissipated: damping_loss + slider_loss,
    }
}
