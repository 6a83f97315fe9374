//! Tangential spring, dashpot and Coulomb slider (paper eqs. 14–19, 26; Mindlin 1949).
//!
//! Incremental spring `e_t ← e_t − K_t Δs_t` with `K_t` from eq. 9, kept in the current
//! tangent plane (the stored vector is projected and rescaled to its old length each step,
//! so it turns with the contact), dashpot `d_t = −η_s v_t` with `η_s` from eq. 26, and the
//! slider: if `|e_t| > μ e_n`, `e_t = μ e_n e_t/|e_t|` and `d_t = 0` (eqs. 18–19).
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
