//! Normal elastic spring: Hertz `e_n = K_n δ^{3/2}`, `K_n = (4/3) E* √r*` (paper eqs. 6, 7, 11).
use super::ContactGeometry;
use crate::material::PairParams;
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
