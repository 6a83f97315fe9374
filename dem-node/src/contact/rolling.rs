//! Optional rolling resistance: the elastic–plastic spring–dashpot ("EPSD", type C) model
//! of Ai, Chen, Rotter & Ooi (2011, Powder Technol. 206:269–282), without its viscous part:
//! `M_r ← M_r − k_r Δθ_r`, `k_r = 2.25 μ_r² r*² k_n` with `k_n = dF_n/dδ = 1.5 K_n δ^½`
//! (the Hertz tangent stiffness), limited to `|M_r| ≤ μ_r r* F_n`. The paper has no rolling
//! resistance: the slot is off by default.
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Rolling slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum RollingModel {
    /// No rolling resistance (the paper's model).
    #[default]
    None,
    /// Ai et al. (2011) elastic–plastic spring.
    Epsd,
}

/// Rolling result for one step.
#[derive(Debug, Clone, Copy)]
pub struct RollOutput {
    /// Moment on i (tangent-plane vector).
    pub moment: Vec3,
    /// Energy dissipated by the slider this step (J).
    pub dissipated: f64,
}

impl RollingModel {
    /// The rolling moment on i from the relative spin `ωᵢ − ωⱼ` (its twist about n removed
    /// here), `K_n`, δ, r*, μ_r and the total normal force; `None` when the slot is off.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn moment(
        &self,
        spring: &mut Vec3,
        n: Vec3,
        w_rel: Vec3,
        twist_rate: f64,
        k_n: f64,
        delta: f64,
        r_eff: f64,
        mu_r: f64,
        f_n: f64,
        dt: f64,
    ) -> Option<RollOutput> {
        match self {
            RollingModel::None => None,
            RollingModel::Epsd => {
                let w_roll = w_rel - twist_rate * n;
                Some(epsd(spring, n, w_roll, k_n, delta, r_eff, mu_r, f_n, dt))
            }
        }
    }

    /// Stored energy `|M_r|²/(2 k_r)` of the spring (0 when off).
    pub fn stored_energy(&self, spring: &Vec3, k_n: f64, delta: f64, r_eff: f64, mu_r: f64) -> f64 {
        match self {
            RollingModel::None => 0.0,
            RollingModel::Epsd => {
                let k = stiffness(k_n, delta, r_eff, mu_r);
                if k > 0.0 {
                    spring.norm_squared() / (2.0 * k)
                } else {
                    0.0
                }
            }
        }
    }
}

/// Rolling stiffness `k_r = 2.25 μ_r² r*² (1.5 K_n δ^½)` (Ai et al. 2011, eq. 6).
#[inline(always)]
pub fn stiffness(k_n_hertz: f64, delta: f64, r_eff: f64, mu_r: f64) -> f64 {
    2.25 * mu_r * mu_r * r_eff * r_eff * 1.5 * k_n_hertz * delta.sqrt()
}

/// EPSD rolling spring; `w_roll` is the tangential part of `ωᵢ − ωⱼ`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn epsd(
    spring: &mut Vec3,
    n: Vec3,
    w_roll: Vec3,
    k_n_hertz: f64,
    delta: f64,
    r_eff: f64,
    mu_r: f64,
    f_n: f64,
    dt: f64,
) -> RollOutput {
    let k_r = stiffness(k_n_hertz, delta, r_eff, mu_r);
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
    let dtheta = dt * w_roll;
    *spring -= k_r * dtheta;
    let limit = mu_r * r_eff * f_n;
    let s2 = spring.norm_squared();
    if s2 > limit * limit {
        let s = s2.sqrt();
        *spring *= if s > 0.0 { limit / s } else { 0.0 };
    }
    let stored = |m: &Vec3| {
        if k_r > 0.0 {
            m.norm_squared() / (2.0 * k_r)
        } else {
            0.0
        }
    };
    let elastic = stored(spring);
    let dissipated = (-0.5 * (old + *spring).dot(&dtheta) - (elastic - stored(&old))).max(0.0);
    RollOutput {
        moment: *spring,
        dissipated,
    }
}
