//! Normal dashpot `d_n = η_n v_n`, `η_n = α′ √(m* K_n) δ^¼` (paper eqs. 12, 25; Tsuji,
//! Tanaka & Ishida 1992), and the mapping from the restitution coefficient e_n to α′.
//!
//! For this dashpot on a Hertz spring the restitution depends on α′ alone: with
//! `δ = L u`, `t = T s` and `T √(K_n/m*) L^¼ = 1`, `v₀T/L = 1` the contact becomes
//! `u'' = −u^{3/2} − α′ u^{1/4} u'`, `u(0) = 0`, `u'(0) = 1`, and `e = −u'(end)`.
//! We integrate that equation (RK4) and invert it by bisection, for both rules of what
//! happens at the end of the contact:
//! - [`TensionRule::Clamp`]: the total normal force is clamped at ≥ 0 (the paper's "no
//!   tension", eq. 13 applied to the total force); the bead leaves when the force reaches 0.
//! - [`TensionRule::Allow`]: the dashpot may pull slightly before δ returns to 0.
//!
//! VALIDATION.md D3 tabulates both mappings; `tests/chung_ooi_d3_restitution.rs` checks them.
//! Mass convention: `m*` is the reduced mass `mᵢmⱼ/(mᵢ+mⱼ)` (the particle mass on a wall).

use serde::{Deserialize, Serialize};

/// What the normal force may do at the end of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TensionRule {
    /// Total normal force clamped at ≥ 0 (paper's no-tension rule; default).
    #[default]
    Clamp,
    /// Dashpot may pull while δ > 0.
    Allow,
}

/// Normal dashpot slot.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum DampingModel {
    /// No normal damping (elastic contact whatever e_n says).
    None,
    /// Tsuji et al. (1992) δ^¼ dashpot with α′ from e_n (paper eq. 25).
    Tsuji {
        #[serde(default)]
        /// What the normal force may do at the end of the contact.
        tension: TensionRule,
    },
}

impl Default for DampingModel {
    fn default() -> Self {
        DampingModel::Tsuji {
            tension: TensionRule::Clamp,
        }
    }
}

/// The damped normal force of one step.
#[derive(Debug, Clone, Copy)]
pub struct DampedNormal {
    /// Total normal force `e_n + d_n` (N), clamped at ≥ 0 under [`TensionRule::Clamp`].
    pub total: f64,
    /// Work done by the dashpot during the step (J).
    pub dissipated: f64,
}

impl DampingModel {
    /// Pair coefficient α′ for the pair's restitution `e_n` (eq. 25); 0 when off.
    pub fn coefficient(&self, restitution: f64) -> f64 {
        match self {
            DampingModel::None => 0.0,
            DampingModel::Tsuji { tension } => alpha_prime(restitution, *tension),
        }
    }

    /// The total normal force from the elastic force `e_n`, the Hertz constant `K_n`, `√δ`
    /// and the approach speed `v_n` (> 0 closing): `η_n = α′ √(m* K_n) δ^¼` (eqs. 12, 25).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn force(
        &self,
        alpha: f64,
        m_eff: f64,
        k_n: f64,
        sqrt_d: f64,
        e_n: f64,
        v_n: f64,
        dt: f64,
    ) -> DampedNormal {
        match *self {
            DampingModel::None => DampedNormal {
                total: e_n,
                dissipated: 0.0,
            },
            DampingModel::Tsuji { tension } => {
                // η_n = α′ √(m* K_n) δ^¼ = α′ √(m* K_n √δ).
                let eta_n = alpha * (m_eff * k_n * sqrt_d).sqrt();
                let mut f_n = e_n + eta_n * v_n;
                if tension == TensionRule::Clamp && f_n < 0.0 {
                    f_n = 0.0;
                }
                DampedNormal {
                    total: f_n,
                    dissipated: (f_n - e_n) * v_n * dt,
                }
            }
        }
    }

    /// One line for the start-of-run report.
    pub fn describe(&self) -> String {
        match self {
            DampingModel::None => "none".to_string(),
            DampingModel::Tsuji { tension } => format!("tsuji (eq. 25, tension = {tension:?})"),
        }
    }

    /// The tension rule (Clamp for `None`: an elastic force is never negative anyway).
    pub fn tension(&self) -> TensionRule {
        match self {
            DampingModel::None => TensionRule::Clamp,
            DampingModel::Tsuji { tension } => *tension,
        }
    }
}

/// Restitution produced by a given α′ (the dimensionless contact above).
pub fn restitution_for_alpha(alpha: f64, rule: TensionRule) -> f64 {
    let h = 1.0e-4;
    let accel = |u: f64, w: f64| -> f64 {
        let up = u.max(0.0);
        let f = up * up.sqrt() + alpha * up.sqrt().sqrt() * w;
        match rule {
            TensionRule::Clamp => -f.max(0.0),
            TensionRule::Allow => -f,
        }
    };
    let (mut u, mut w) = (0.0_f64, 1.0_f64);
    for _ in 0..2_000_000 {
        let (k1u, k1w) = (w, accel(u, w));
        let (k2u, k2w) = (
            w + 0.5 * h * k1w,
            accel(u + 0.5 * h * k1u, w + 0.5 * h * k1w),
        );
        let (k3u, k3w) = (
            w + 0.5 * h * k2w,
            accel(u + 0.5 * h * k2u, w + 0.5 * h * k2w),
        );
        let (k4u, k4w) = (w + h * k3w, accel(u + h * k3u, w + h * k3w));
        let un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        let wn = w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        if un <= 0.0 {
            // Interpolate the exit velocity at u = 0.
            let s = u / (u - un);
            return -(w + s * (wn - w));
        }
        if rule == TensionRule::Clamp && wn < 0.0 && accel(un, wn) == 0.0 {
            // Force has reached zero while separating: free flight from here on.
            return -wn;
        }
        u = un;
        w = wn;
    }
    0.0
}

/// α′ that produces restitution `e` (0 < e ≤ 1) under `rule`, by bisection on
/// [`restitution_for_alpha`] to 1e-10.
pub fn alpha_prime(e: f64, rule: TensionRule) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let mut hi = 1.0;
    while restitution_for_alpha(hi, rule) > e && hi < 1.0e3 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    while hi - lo > 1.0e-10 {
        let mid = 0.5 * (lo + hi);
        if restitution_for_alpha(mid, rule) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
