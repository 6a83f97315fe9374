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
//!
//! **With `integration = "exact"` the restitution asked for is the one obtained at the step
//! the code runs** (issue 13, `docs/dem-model.md`; not yet the default, decision 44). Two
//! things make that so:
//! - The dashpot force is a time derivative, `η_n v_n = α′ √(m* K_n) δ^¼ δ̇ = dG/dt` with
//!   `G(δ) = (4/5) α′ √(m* K_n) δ^{5/4}`, so each step applies the exact impulse of its
//!   drift, `(G(δₙ₊₁) − G(δₙ))/Δt` (history: the last `G`). A contact that begins part-way
//!   through a step gets exactly the dashpot impulse since first touch; with `η_n v_n`
//!   sampled at the step's end the steep δ^¼ made the restitution depend on that phase by
//!   up to ±10 % at e = 0.2 and dt = t_c/10.
//! - α′ is calibrated on that discrete integrator ([`discrete_restitution`], velocity
//!   Verlet on the dimensionless contact, averaged over 8 starting phases) as a function of
//!   the contact's step in its own time unit, `τ = Δt / T` with
//!   `T = (m*/K_n)^{2/5} v₀^{−1/5}` and v₀ the approach speed at first touch; the value is
//!   chosen at first touch and kept for the contact ([`AlphaTable`]).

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
        #[serde(default)]
        /// How the dashpot is stepped.
        integration: DashpotIntegration,
    },
}

/// How the dashpot is stepped (docs/dem-model.md, "Restitution at t_c/10").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DashpotIntegration {
    /// `η_n(δ) v_n` at the step's end with the continuous α′ (the default for now: the
    /// restitution obtained at t_c/10 depends on the phase of first touch, −11 % on average
    /// at e = 0.2).
    #[default]
    Sampled,
    /// The exact impulse of each drift, `(G(δ) − G_prev)/Δt`, with α′ calibrated on this
    /// integrator per contact step: the restitution asked is obtained at t_c/10 (within
    /// 0.03 % on average, 0.7 % for any phase). Not the default yet: it moves the P2
    /// fluidised bed's plateau from 3.5 % to 5.0 % below the buoyant weight (decision 44).
    Exact,
}

impl Default for DampingModel {
    fn default() -> Self {
        DampingModel::Tsuji {
            tension: TensionRule::Clamp,
            integration: DashpotIntegration::Sampled,
        }
    }
}

/// Starting phases within a step the discrete calibration averages over (the mean of a
/// smooth periodic function over evenly spaced phases converges fast: 8 and 16 phases give
/// the same α′ to 1e-4).
const PHASES: usize = 8;

/// The calibration's range of `τ = Δt/T`: the dimensionless elastic contact lasts 3.218, so
/// this is t_c/300 … t_c/3. Finer steps take the value at `TAU_MIN` (their restitution then
/// differs from the asked one by the integrator's bias at t_c/300, under 0.1 %).
const TAU_MIN: f64 = 3.218 / 300.0;
const TAU_MAX: f64 = 3.218 / 3.0;
const TABLE_POINTS: usize = 41;

/// Restitution of one head-on impact of the dimensionless contact under the integrator the
/// code runs: velocity Verlet, the elastic force `u^{3/2}` at the new position and the
/// dashpot as the step difference of `G(u) = (4/5) α′ u^{5/4}`, the contact starting
/// `phase` ∈ (0, 1) of a step `τ` before the first force evaluation.
pub fn discrete_impact(alpha: f64, tau: f64, phase: f64, rule: TensionRule) -> f64 {
    let h = 0.5 * tau;
    let g = |u: f64| 0.8 * alpha * u * u.sqrt().sqrt();
    let (mut u, mut w, mut acc, mut g_prev) = (-(1.0 - phase) * tau, 1.0_f64, 0.0_f64, 0.0);
    let max_steps = (100.0 / tau) as usize + 100;
    for _ in 0..max_steps {
        let wh = w + h * acc;
        u += tau * wh;
        let f = if u > 0.0 {
            let gu = g(u);
            let mut f = u * u.sqrt() + (gu - g_prev) / tau;
            g_prev = gu;
            if rule == TensionRule::Clamp && f < 0.0 {
                f = 0.0;
            }
            f
        } else {
            g_prev = 0.0;
            0.0
        };
        acc = -f;
        w = wh + h * acc;
        if u <= 0.0 && w < 0.0 {
            return -w;
        }
    }
    0.0
}

/// [`discrete_impact`] averaged over [`PHASES`] starting phases.
pub fn discrete_restitution(alpha: f64, tau: f64, rule: TensionRule) -> f64 {
    (0..PHASES)
        .map(|k| discrete_impact(alpha, tau, (k as f64 + 0.5) / PHASES as f64, rule))
        .sum::<f64>()
        / PHASES as f64
}

/// α′ that gives restitution `e` on the discrete integrator at step `tau`, to 1e-10 in the
/// restitution. The discrete restitution falls with α′ only up to a minimum: beyond it
/// the explicit dashpot overshoots (at τ = t_c/10 from α′ ≈ 3, at t_c/3 from α′ ≈ 0.5). The
/// bracket is found by marching α′ up from half the continuous value in steps of
/// 10 %, so it stays on the falling branch; when even the minimum is above `e` (steps
/// coarser than about t_c/5 at e = 0.2), the α′ of that minimum is returned: the most damping
/// that step can give.
pub fn discrete_alpha(e: f64, tau: f64, rule: TensionRule) -> f64 {
    discrete_alpha_from(e, tau, rule, alpha_prime(e, rule))
}

/// [`discrete_alpha`] with the continuous α′ (the march's start) already at hand.
fn discrete_alpha_from(e: f64, tau: f64, rule: TensionRule, continuous: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut prev) = (0.0, f64::INFINITY);
    let mut a = 0.5 * continuous.max(1e-4);
    let hi = loop {
        let r = discrete_restitution(a, tau, rule);
        if r <= e {
            break a;
        }
        if r > prev || a > 1.0e3 {
            return lo;
        }
        (lo, prev) = (a, r);
        a *= 1.1;
    };
    // Regula falsi with the Illinois rule on the bracket (the restitution is smooth in α′):
    // a handful of evaluations instead of bisection's thirty.
    let (mut a_lo, mut a_hi) = (lo, hi);
    let (mut f_lo, mut f_hi) = (
        discrete_restitution(a_lo, tau, rule) - e,
        discrete_restitution(a_hi, tau, rule) - e,
    );
    let mut side = 0;
    for _ in 0..60 {
        let mid = (a_lo * f_hi - a_hi * f_lo) / (f_hi - f_lo);
        let f_mid = discrete_restitution(mid, tau, rule) - e;
        if f_mid.abs() < 1e-10 || (a_hi - a_lo) < 1e-9 * a_hi {
            return mid;
        }
        if f_mid > 0.0 {
            (a_lo, f_lo) = (mid, f_mid);
            if side == 1 {
                f_hi *= 0.5;
            }
            side = 1;
        } else {
            (a_hi, f_hi) = (mid, f_mid);
            if side == -1 {
                f_lo *= 0.5;
            }
            side = -1;
        }
    }
    0.5 * (a_lo + a_hi)
}

/// α′ of one restitution and tension rule on the discrete integrator, tabulated over
/// `ln τ` from t_c/300 to t_c/3 (41 points, 12 % apart; linear in between). Each point is
/// computed the first time a contact needs it (a run's contacts span a few points; a point
/// costs well under a millisecond at t_c/10 and a few at t_c/300).
#[derive(Debug, PartialEq)]
pub struct AlphaTable {
    /// The restitution it was built for.
    pub restitution: f64,
    /// The tension rule it was built for.
    pub rule: TensionRule,
    /// The continuous α′ ([`alpha_prime`]): the sampled dashpot's, and where each point's
    /// search starts.
    pub continuous: f64,
    /// α′ at `TAU_MIN · (TAU_MAX/TAU_MIN)^(k/(n−1))`, once computed.
    alpha: Vec<std::sync::OnceLock<f64>>,
}

impl AlphaTable {
    /// The table for `e` under `rule`, one per process, shared.
    pub fn shared(e: f64, rule: TensionRule) -> &'static AlphaTable {
        use std::sync::{Mutex, OnceLock};
        static CACHE: OnceLock<Mutex<Vec<&'static AlphaTable>>> = OnceLock::new();
        let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
        let mut tables = cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(t) = tables
            .iter()
            .find(|t| t.restitution.to_bits() == e.to_bits() && t.rule == rule)
        {
            return t;
        }
        let t: &'static AlphaTable = Box::leak(Box::new(AlphaTable {
            restitution: e,
            rule,
            continuous: alpha_prime(e, rule),
            alpha: (0..TABLE_POINTS).map(|_| OnceLock::new()).collect(),
        }));
        tables.push(t);
        t
    }

    fn point(&self, k: usize) -> f64 {
        *self.alpha[k].get_or_init(|| {
            discrete_alpha_from(
                self.restitution,
                Self::tau_at(k),
                self.rule,
                self.continuous,
            )
        })
    }

    fn tau_at(k: usize) -> f64 {
        TAU_MIN * (TAU_MAX / TAU_MIN).powf(k as f64 / (TABLE_POINTS - 1) as f64)
    }

    /// α′ at step `tau` (clamped to the table's range).
    pub fn at(&self, tau: f64) -> f64 {
        let tau = if tau.is_finite() { tau } else { TAU_MIN };
        let x = (tau.clamp(TAU_MIN, TAU_MAX) / TAU_MIN).ln() / (TAU_MAX / TAU_MIN).ln()
            * (TABLE_POINTS - 1) as f64;
        let k = (x.floor() as usize).min(TABLE_POINTS - 2);
        let s = x - k as f64;
        let (a, b) = (self.point(k), self.point(k + 1));
        a + s * (b - a)
    }

    /// α′ for a contact of reduced mass `m_eff`, Hertz constant `k_n` that began at approach
    /// speed `v0`, stepped by `dt`: the table at `τ = dt (K_n/m*)^{2/5} v₀^{1/5}`. A contact
    /// that began without approaching (v₀ ≤ 0: an initial overlap) takes the fine-step value.
    pub fn for_contact(&self, m_eff: f64, k_n: f64, v0: f64, dt: f64) -> f64 {
        if self.continuous == 0.0 {
            // Elastic (e = 1): every point is 0; no table walk on each step of the contact.
            return 0.0;
        }
        let tau = if v0 > 0.0 {
            dt * (k_n / m_eff).powf(0.4) * v0.powf(0.2)
        } else {
            0.0
        };
        self.at(tau)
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
    /// Pair coefficient: the α′ table of the pair's restitution `e_n` (eq. 25, calibrated
    /// on the discrete integrator); `None` when the slot is off.
    pub fn coefficient(&self, restitution: f64) -> Option<&'static AlphaTable> {
        match self {
            DampingModel::None => None,
            DampingModel::Tsuji { tension, .. } => Some(AlphaTable::shared(restitution, *tension)),
        }
    }

    /// The total normal force from the elastic force `e_n`, the Hertz constant `K_n`, the
    /// overlap δ (and √δ) and the approach speed `v_n` (> 0 closing), eqs. 12, 25: `sampled`,
    /// `η_n v_n` at the step's end with the continuous α′; `exact`, `η_n v_n = dG/dt` as the
    /// step's impulse `(G(δ) − G_prev)/Δt`, `G = (4/5) α′ √(m* K_n) δ^{5/4}`, where
    /// `history` holds `(G_prev, α′)` of the contact, α′ chosen at first touch.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn force(
        &self,
        table: Option<&AlphaTable>,
        m_eff: f64,
        k_n: f64,
        delta: f64,
        sqrt_d: f64,
        e_n: f64,
        v_n: f64,
        history: (&mut f64, &mut f64),
        dt: f64,
    ) -> DampedNormal {
        let (
            DampingModel::Tsuji {
                tension,
                integration,
            },
            Some(table),
        ) = (*self, table)
        else {
            return DampedNormal {
                total: e_n,
                dissipated: 0.0,
            };
        };
        let d_n = match integration {
            // η_n = α′ √(m* K_n) δ^¼ = α′ √(m* K_n √δ), sampled with the step's v_n.
            DashpotIntegration::Sampled => table.continuous * (m_eff * k_n * sqrt_d).sqrt() * v_n,
            DashpotIntegration::Exact => {
                let (g_prev, alpha) = history;
                let first_touch = *alpha == 0.0;
                if first_touch {
                    *alpha = table.for_contact(m_eff, k_n, v_n, dt);
                }
                let g = 0.8 * *alpha * (m_eff * k_n).sqrt() * delta * sqrt_d.sqrt();
                if first_touch && v_n <= 0.0 {
                    // An overlap that is not closing (one present at t = 0, e.g. a poured
                    // fill) did not form during the last drift: no impulse from before.
                    *g_prev = g;
                }
                let d = (g - *g_prev) / dt;
                *g_prev = g;
                d
            }
        };
        let mut f_n = e_n + d_n;
        if tension == TensionRule::Clamp && f_n < 0.0 {
            f_n = 0.0;
        }
        DampedNormal {
            total: f_n,
            dissipated: (f_n - e_n) * v_n * dt,
        }
    }

    /// One line for the start-of-run report.
    pub fn describe(&self) -> String {
        match self {
            DampingModel::None => "none".to_string(),
            DampingModel::Tsuji {
                tension,
                integration,
            } => format!("tsuji (eq. 25, tension = {tension:?}, integration = {integration:?})"),
        }
    }

    /// The tension rule (Clamp for `None`: an elastic force is never negative anyway).
    pub fn tension(&self) -> TensionRule {
        match self {
            DampingModel::None => TensionRule::Clamp,
            DampingModel::Tsuji { tension, .. } => *tension,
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
