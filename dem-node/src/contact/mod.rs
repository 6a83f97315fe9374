//! The contact law as slots, each filled by a small model chosen by name in the scene
//! (LAMMPS-granular style): normal, damping, tangential, twisting, rolling.
//!
//! Vector formulation of the paper's local-frame law (eqs. 1–31): `n` is the unit normal
//! from particle i to particle j (the paper's local X axis), the tangential spring is a
//! vector kept in the current tangent plane and rotated with the contact (equivalent to
//! the paper's Y, Z components, without the eq. 5 special case). Forces are on particle i;
//! particle j receives the opposite force (eqs. 28–31).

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
    pub normal: NormalModel,
    #[serde(default)]
    pub damping: DampingModel,
    #[serde(default)]
    pub tangential: TangentialModel,
    #[serde(default)]
    pub twisting: TwistingModel,
    #[serde(default)]
    pub rolling: RollingModel,
}

/// History a contact carries from step to step; dropped when the contact opens
/// (paper eqs. 13, 17, 24).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactHistory {
    /// Tangential elastic force on i, `e_t` (eq. 15), in global axes, in the tangent plane.
    pub spring_t: Vec3,
    /// Twisting elastic moment on i about n, `e_r` (eq. 21).
    pub spring_twist: f64,
    /// Rolling-resistance elastic moment on i (tangent-plane vector).
    pub spring_roll: Vec3,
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

/// Evaluate one closed contact (`geom.delta > 0`) and update its history in place.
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
    let mut f_n = e_n;
    let mut dissipated = 0.0;
    if let DampingModel::Tsuji { tension } = models.damping {
        // η_n = α′ √(m* K_n) δ^¼ = α′ √(m* K_n √δ).
        let eta_n = params.alpha_n * (geom.m_eff * k_n * sqrt_d).sqrt();
        f_n = e_n + eta_n * v_n;
        if tension == TensionRule::Clamp && f_n < 0.0 {
            f_n = 0.0;
        }
        dissipated += (f_n - e_n) * v_n * dt;
    }
    let mut force = -f_n * n;

    // Tangential spring, dashpot and Coulomb slider (eqs. 14–19, 26).
    let mut n_cross_ft = Vec3::zeros();
    let v_t = geom.v_rel - v_n * n;
    let mut k_t = 0.0;
    let mut eta_t = 0.0;
    if let TangentialModel::Mindlin { coulomb } = models.tangential {
        let normal = match coulomb {
            tangential::CoulombBasis::Total => f_n.max(0.0),
            tangential::CoulombBasis::Elastic => e_n,
        };
        k_t = params.kt_factor * sqrt_rd;
        eta_t = params.beta_t * (geom.m_eff * k_t).sqrt();
        let out = tangential::mindlin(
            &mut history.spring_t,
            n,
            v_t,
            k_t,
            eta_t,
            params.friction * normal,
            dt,
        );
        dissipated += out.dissipated;
        force += out.force;
        n_cross_ft = n.cross(&out.force);
    }

    // Twisting moment about n (eqs. 20–24).
    let mut moment = Vec3::zeros();
    let twist_rate = geom.w_rel.dot(&n);
    if let Some(consts) =
        models
            .twisting
            .constants(sqrt_rd, geom.r_eff, k_t, eta_t, params.friction, e_n)
    {
        let out = twisting::moment(&mut history.spring_twist, twist_rate, consts, dt);
        moment += out.moment * n;
        dissipated += out.dissipated;
    }

    // Rolling resistance (optional slot).
    if let RollingModel::Epsd = models.rolling {
        let w_roll = geom.w_rel - twist_rate * n;
        let out = rolling::epsd(
            &mut history.spring_roll,
            n,
            w_roll,
            k_n,
            geom.delta,
            geom.r_eff,
            params.rolling_friction,
            f_n,
            dt,
        );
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
/// `|e|²/(2k)` of the tangential, twisting and rolling springs at the current stiffness.
pub fn stored_energy(
    models: &ContactModels,
    params: &PairParams,
    geom: &ContactGeometry,
    history: &ContactHistory,
) -> f64 {
    let (e_n, k_n) = models.normal.force(params, geom);
    let mut e = models.normal.energy(k_n, geom.delta);
    let spring = |s2: f64, k: f64| if k > 0.0 { s2 / (2.0 * k) } else { 0.0 };
    let a = (geom.r_eff * geom.delta).sqrt();
    let mut k_t = 0.0;
    let mut eta_t = 0.0;
    if let TangentialModel::Mindlin { .. } = models.tangential {
        k_t = params.kt_factor * a;
        eta_t = params.beta_t * (geom.m_eff * k_t).sqrt();
        e += spring(history.spring_t.norm_squared(), k_t);
    }
    if let Some((k, _, _)) =
        models
            .twisting
            .constants(a, geom.r_eff, k_t, eta_t, params.friction, e_n)
    {
        e += spring(history.spring_twist * history.spring_twist, k);
    }
    if let RollingModel::Epsd = models.rolling {
        let k = rolling::stiffness(k_n, geom.delta, geom.r_eff, params.rolling_friction);
        e += spring(history.spring_roll.norm_squared(), k);
    }
    e
}
