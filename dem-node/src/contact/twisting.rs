//! Twisting moment about the contact normal (paper eqs. 20–24):
//! `M_r = e_r + d_r`, `e_r ← e_r − K_r r² ΔΦ`, `d_r = −η_r r² ΔΦ/Δt`, limited to a
//! Coulomb-like bound. The paper leaves `K_r` and `η_r` open; the default
//! [`TwistingModel::Marshall`] takes them from the tangential law over the contact area
//! (Marshall 2009, J. Comput. Phys. 228: `K_r r² = ½ K_t a²`, `η_r r² = ½ η_s a²`,
//! `|M_r| ≤ (2/3) μ a e_n`, with `a = √(r* δ)` the contact radius), as LAMMPS's
//! `twisting marshall` does. [`TwistingModel::Linear`] uses constants given in the scene.
//!
//! The slot owns its constants, its moment ([`TwistingModel::moment`]), and its checks
//! ([`TwistingModel::validate`]).
use serde::{Deserialize, Serialize};

/// Twisting slot.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum TwistingModel {
    /// No twisting resistance.
    None,
    /// Constants from the tangential law over the contact radius (Marshall 2009).
    #[default]
    Marshall,
    /// The paper's eqs. 21–22 with fixed `K_r` (N/m) and `η_r` (N·s/m) and `r = r*`;
    /// limit `|M_r| ≤ friction · e_n · r*`.
    Linear {
        /// Twisting stiffness K_r (N/m).
        stiffness: f64,
        /// Twisting damping η_r (N·s/m).
        damping: f64,
        /// Limit factor: |M_r| ≤ friction · e_n · r*.
        friction: f64,
    },
}

/// Twisting result for one step.
#[derive(Debug, Clone, Copy)]
pub struct TwistOutput {
    /// Moment on i about n (N·m).
    pub moment: f64,
    /// Energy dissipated by the dashpot and the slider this step (J).
    pub dissipated: f64,
}

impl TwistingModel {
    /// The slot's own check: the linear constants must be ≥ 0 (message for
    /// `contact.twisting`).
    pub fn validate(&self) -> Result<(), String> {
        if let TwistingModel::Linear {
            stiffness,
            damping,
            friction,
        } = *self
        {
            if !(stiffness >= 0.0 && damping >= 0.0 && friction >= 0.0) {
                return Err("stiffness, damping and friction must be ≥ 0".into());
            }
        }
        Ok(())
    }

    /// Update the twisting spring from the relative twist rate `(ωᵢ−ωⱼ)·n` and return the
    /// moment on i about n; `None` when the slot is off. `k_t`, `eta_t` are the tangential
    /// slot's constants (0 when it is off), `e_n` the elastic normal force.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn moment(
        &self,
        spring: &mut f64,
        twist_rate: f64,
        contact_radius: f64,
        r_eff: f64,
        k_t: f64,
        eta_t: f64,
        mu: f64,
        e_n: f64,
        dt: f64,
    ) -> Option<TwistOutput> {
        let consts = self.constants(contact_radius, r_eff, k_t, eta_t, mu, e_n)?;
        Some(moment(spring, twist_rate, consts, dt))
    }

    /// Stored energy `e_r²/(2k)` of the spring (0 when off).
    #[allow(clippy::too_many_arguments)]
    pub fn stored_energy(
        &self,
        spring: f64,
        contact_radius: f64,
        r_eff: f64,
        k_t: f64,
        eta_t: f64,
        mu: f64,
        e_n: f64,
    ) -> f64 {
        match self.constants(contact_radius, r_eff, k_t, eta_t, mu, e_n) {
            Some((k, _, _)) if k > 0.0 => spring * spring / (2.0 * k),
            _ => 0.0,
        }
    }

    /// One line for the start-of-run report.
    pub fn describe(&self) -> String {
        match self {
            TwistingModel::None => "none".to_string(),
            TwistingModel::Marshall => "marshall (eqs. 20-24, Marshall 2009 constants)".to_string(),
            TwistingModel::Linear {
                stiffness,
                damping,
                friction,
            } => {
                format!("linear (K_r = {stiffness}, eta_r = {damping}, limit {friction} e_n r*)")
            }
        }
    }

    /// `(K_r r², η_r r², limit)` of the slot, or `None` when it is off.
    #[inline(always)]
    pub fn constants(
        &self,
        contact_radius: f64,
        r_eff: f64,
        k_t: f64,
        eta_t: f64,
        mu: f64,
        e_n: f64,
    ) -> Option<(f64, f64, f64)> {
        match *self {
            TwistingModel::None => None,
            TwistingModel::Marshall => {
                let a2 = contact_radius * contact_radius;
                Some((
                    0.5 * k_t * a2,
                    0.5 * eta_t * a2,
                    2.0 / 3.0 * mu * contact_radius * e_n,
                ))
            }
            TwistingModel::Linear {
                stiffness,
                damping,
                friction,
            } => {
                let r2 = r_eff * r_eff;
                Some((stiffness * r2, damping * r2, friction * e_n * r_eff))
            }
        }
    }
}

/// Update the twisting spring `spring` from the relative twist rate `(ωᵢ−ωⱼ)·n` with the
/// slot's `(k, η, limit)` from [`TwistingModel::constants`] and return the moment.
#[inline(always)]
pub fn moment(
    spring: &mut f64,
    twist_rate: f64,
    constants: (f64, f64, f64),
    dt: f64,
) -> TwistOutput {
    let (k, eta, limit) = constants;
    let old = *spring;
    let dphi = twist_rate * dt;
    *spring -= k * dphi;
    let (moment, damping_loss) = if spring.abs() > limit {
        *spring = limit * spring.signum();
        (*spring, 0.0)
    } else {
        (
            *spring - eta * twist_rate,
            eta * twist_rate * twist_rate * dt,
        )
    };
    let stored = |m: f64| if k > 0.0 { m * m / (2.0 * k) } else { 0.0 };
    let elastic = stored(*spring);
    let slider_loss = -0.5 * (old + *spring) * dphi - (elastic - stored(old));
    TwistOutput {
        moment,
        dissipated: damping_loss + slider_loss,
    }
}
