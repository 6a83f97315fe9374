//! The contact law as slots, each filled by a small model chosen by name in the scene
//! (LAMMPS-granular style): normal, damping, tangential, twisting, rolling.
//!
//! Vector formulation of the paper's local-frame law (eqs. 1–31): `n` is the unit normal
//! from particle i to particle j (the paper's local X axis), the tangential spring is a
//! vector kept in the current tangent plane and rotated with the contact (equivalent to
//! the paper's Y, Z components, without the eq. 5 special case). Forces are on particle i;
//! particle j receives the opposite force (eqs. 28–31).

pub mod batch;
pub mod damping;
pub mod geometry;
pub mod normal;
pub mod rolling;
pub mod tangential;
pub mod twisting;

use crate::material::PairParams;
use crate::Vec3;
pub use damping::{DampingModel, TensionRule};
pub use geometry::ContactGeometry;
pub use normal::NormalModel;
pub use rolling::RollingModel;
use serde::{Deserialize, Serialize};
pub use tangential::{CoulombBasis, TangentialModel};
pub use twisting::TwistingModel;

/// The models in the loop, one per slot. Only slots that are on are computed.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ContactModels {
    #[serde(default)]
    /// Normal spring (eqs. 6–7, 11).
    pub normal: NormalModel,
    #[serde(default)]
    /// Normal dashpot (eqs. 12, 25).
    pub damping: DampingModel,
    #[serde(default)]
    /// Tangential spring, dashpot and slider (eqs. 14–19, 26).
    pub tangential: TangentialModel,
    #[serde(default)]
    /// Twisting moment (eqs. 20–24).
    pub twisting: TwistingModel,
    #[serde(default)]
    /// Rolling resistance (not in the paper; off by default).
    pub rolling: RollingModel,
}

/// History a contact carries from step to step; dropped when the contact opens
/// (paper eqs. 13, 17, 24).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactHistory {
    /// Tangential elastic force on i, `e_t` (eq. 15), in global axes, in the tangent plane.
    pub spring_t: Vec3,
    /// Twisting elastic moment on i about n, `e_r` (eq. 21).
    pub spring_twist: f64,
    /// Rolling-resistance elastic moment on i (tangent-plane vector).
    pub spring_roll: Vec3,
    /// The dashpot's `G(δ)` at the last step (its impulse is the step difference).
    pub dashpot_g: f64,
    /// α′ of this contact, chosen at first touch (0: not yet).
    pub dashpot_alpha: f64,
}

/// What one contact evaluation produces.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOutput {
    /// Total force on particle i (global axes).
    pub force: Vec3,
    /// `n × F_t`: the torque on i is `rᵢ (n × F_t) + moment`, on j `rⱼ (n × F_t) − moment`.
    pub n_cross_ft: Vec3,
    /// Pure moment on i (twisting and rolling); j receives the opposite.
    pub moment: Vec3,
    /// Energy dissipated by dashpots and sliding during this step (J).
    pub dissipated: f64,
    /// Elastic normal force e_n (N), for diagnostics.
    pub normal_elastic: f64,
}

/// Evaluate one closed contact (`geom.delta > 0`) and update its history in place: the
/// composition of the slots, each computing its own part from the geometry, the history
/// and the pair's coefficients.
#[inline]
pub fn evaluate(
    models: &ContactModels,
    params: &PairParams,
    geom: &ContactGeometry,
    history: &mut ContactHistory,
    dt: f64,
) -> ContactOutput {
    let n = geom.normal;
    let sqrt_d = geom.delta.sqrt();
    // Contact radius a = √(r* δ).
    let sqrt_rd = geom.r_eff.sqrt() * sqrt_d;

    // Normal spring and dashpot (eqs. 10–13, 25).
    let (e_n, k_n) = models.normal.force_with(params, geom, sqrt_d);
    let v_n = geom.v_rel.dot(&n); // approach speed, > 0 when closing
    let mut dissipated = 0.0;
    let damped = models.damping.force(
        params.alpha_n,
        geom.m_eff,
        k_n,
        geom.delta,
        sqrt_d,
        e_n,
        v_n,
        (&mut history.dashpot_g, &mut history.dashpot_alpha),
        dt,
    );
    let f_n = damped.total;
    dissipated += damped.dissipated;
    let mut force = -f_n * n;

    // Tangential spring, dashpot and Coulomb slider (eqs. 14–19, 26).
    let mut n_cross_ft = Vec3::zeros();
    let v_t = geom.v_rel - v_n * n;
    let (mut k_t, mut eta_t) = (0.0, 0.0);
    if let Some(out) = models.tangential.force(
        params,
        geom.m_eff,
        sqrt_rd,
        &mut history.spring_t,
        n,
        v_t,
        f_n,
        e_n,
        dt,
    ) {
        dissipated += out.dissipated;
        force += out.force;
        n_cross_ft = n.cross(&out.force);
        (k_t, eta_t) = (out.k_t, out.eta_t);
    }

    // Twisting moment about n (eqs. 20–24).
    let mut moment = Vec3::zeros();
    let twist_rate = geom.w_rel.dot(&n);
    if let Some(out) = models.twisting.moment(
        &mut history.spring_twist,
        twist_rate,
        sqrt_rd,
        geom.r_eff,
        k_t,
        eta_t,
        params.friction,
        e_n,
        dt,
    ) {
        moment += out.moment * n;
        dissipated += out.dissipated;
    }

    // Rolling resistance (optional slot).
    if let Some(out) = models.rolling.moment(
        &mut history.spring_roll,
        n,
        geom.w_rel,
        twist_rate,
        k_n,
        geom.delta,
        geom.r_eff,
        params.rolling_friction,
        f_n,
        dt,
    ) {
        moment += out.moment;
        dissipated += out.dissipated;
    }

    ContactOutput {
        force,
        n_cross_ft,
        moment,
        dissipated,
        normal_elastic: e_n,
    }
}

/// Elastic energy stored in a closed contact's springs (J): Hertz `(2/5) K_n δ^{5/2}` plus
/// `|e|²/(2k)` of the tangential, twisting and rolling springs at the current stiffness,
/// each from its slot.
pub fn stored_energy(
    models: &ContactModels,
    params: &PairParams,
    geom: &ContactGeometry,
    history: &ContactHistory,
) -> f64 {
    let (e_n, k_n) = models.normal.force(params, geom);
    let a = (geom.r_eff * geom.delta).sqrt();
    let (tangential, k_t, eta_t) =
        models
            .tangential
            .stored_energy(params, geom.m_eff, a, &history.spring_t);
    models.normal.energy(k_n, geom.delta)
        + tangential
        + models.twisting.stored_energy(
            history.spring_twist,
            a,
            geom.r_eff,
            k_t,
            eta_t,
            params.friction,
            e_n,
        )
        + models.rolling.stored_energy(
            &history.spring_roll,
            k_n,
            geom.delta,
            geom.r_eff,
            params.rolling_friction,
        )
}

impl ContactModels {
    /// Each slot's own checks, as `(key, message)` of the first that fails.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        self.twisting
            .validate()
            .map_err(|m| ("contact.twisting", m))
    }

    /// One paragraph for the start-of-run report, one clause per slot.
    pub fn describe(&self) -> String {
        format!(
            "normal: {}; damping: {}; tangential: {}; twisting: {}; rolling: {:?}",
            self.normal.describe(),
            self.damping.describe(),
            self.tangential.describe(),
            self.twisting.describe(),
            self.rolling
        )
    }
}
