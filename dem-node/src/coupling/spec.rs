//! `[coupling]` of a scene: how the particles meet the fluid. Only the effects named here
//! are computed (a scene without `[coupling]` is dry, and no fluid node is started).
use super::kernel::KernelSpec;
use super::void_fraction::VoidFractionMethod;
use crate::drag::DragLaw;
use serde::{Deserialize, Serialize};

/// Order of the two solvers within a coupling step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Fluid first (from the particles at t_k), then the particles with the new fluid.
    #[default]
    Serial,
    /// Both advance at once from the other's frame at t_k (uses both cores).
    Parallel,
}

impl Scheme {
    /// Name on the wire (handshake).
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Serial => "serial",
            Scheme::Parallel => "parallel",
        }
    }
}

/// How the fluid receives the drag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MomentumExchange {
    /// The mean drag of the last interval as an explicit source: the fluid receives exactly
    /// the impulse the particles got (ledger balance to round-off). Unstable when the fluid
    /// is much lighter than the particles (its drag relaxation time ρ_f ε / K below the
    /// fluid step).
    #[default]
    Explicit,
    /// `K (v_p − u)` with K per face and u implicit in the fluid (CFDEMcoupling's implicit
    /// Ksl): stable for light fluids and dense beds; momentum balances only to the lag of u
    /// within one interval.
    SemiImplicit,
}

/// When the fluid forces on a particle are evaluated between two frames (`coupling.fluid_forces`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceUpdate {
    /// At every DEM step, from the particle's position and velocity then: the fluid at
    /// the particle is interpolated and the drag law evaluated 1 × `substeps` per frame.
    #[default]
    EveryStep,
    /// Once per frame, when it arrives, and held over the coupling interval: β, the fluid
    /// velocity the particle sees, buoyancy, −V ∇p′ and the added mass. The drag itself
    /// stays `β (u_f − v)` with the particle's velocity of each step, implicit
    /// (CFDEMcoupling holds the whole drag force, explicit, over its coupling interval).
    /// β lags the slip by at most one interval, against a drag relaxation time of tens of
    /// intervals in the paper's scenes (decision 74).
    PerExchange,
}

impl ForceUpdate {
    /// For the run log.
    pub fn describe(self) -> &'static str {
        match self {
            ForceUpdate::EveryStep => "at every DEM step",
            ForceUpdate::PerExchange => "once per frame, held over the interval",
        }
    }
}

/// `[coupling]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    #[serde(default)]
    /// Serial or parallel exchange order (docs/protocol.md §4).
    pub scheme: Scheme,
    /// DEM steps per fluid step (the coupling interval is this many DEM steps).
    pub substeps: u32,
    /// Drag law, or "none".
    #[serde(default = "default_drag", with = "drag_or_none")]
    pub drag: Option<DragLaw>,
    /// Buoyancy (hydrostatic pressure on the particle volume).
    #[serde(default = "yes")]
    pub buoyancy: bool,
    /// The pressure-gradient force −V ∇p′ of the moving fluid (the dynamic part; buoyancy
    /// is the hydrostatic part).
    #[serde(default = "yes")]
    pub pressure_gradient: bool,
    /// Added-mass coefficient C_m (the paper's inertia term; 0 turns it off).
    #[serde(default = "default_cm")]
    pub added_mass: f64,
    /// How particle volume is put on the fluid grid (when no `kernel` is given).
    #[serde(default = "default_method")]
    pub void_fraction: VoidFractionMethod,
    /// The exchange kernel of fixed width (`coupling/kernel.rs`): when given, the void
    /// fraction, the momentum source and the fluid velocity the particles see all pass
    /// through it, independent of the fluid cells, and `void_fraction` is not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel: Option<KernelSpec>,
    /// Explicit or semi-implicit momentum exchange to the fluid.
    #[serde(default)]
    pub momentum: MomentumExchange,
    /// Smallest void fraction handed to the fluid (a fuller cell is clipped, and the clipped
    /// volume is reported).
    #[serde(default = "default_eps_min")]
    pub min_void_fraction: f64,
    /// When the fluid forces are evaluated: every DEM step, or once per frame and held.
    #[serde(default)]
    pub fluid_forces: ForceUpdate,
    /// Beads across one parcel, per particle set (`[[particles]].coarse_grain`; filled in
    /// by `LoadedScene::load`, not a key of `[coupling]`). Empty: every set is beads.
    #[serde(skip)]
    pub coarse_grain: Vec<f64>,
}

fn default_drag() -> Option<DragLaw> {
    Some(DragLaw::StandardErgun)
}
fn yes() -> bool {
    true
}
fn default_cm() -> f64 {
    0.5
}
fn default_method() -> VoidFractionMethod {
    VoidFractionMethod::Analytic
}
fn default_eps_min() -> f64 {
    0.05
}

/// `drag = "standard_ergun" | "di_felice" | "gidaspow" | "schiller_naumann" | "beetstra" | "none"`.
mod drag_or_none {
    use crate::drag::DragLaw;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<DragLaw>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(l) => l.serialize(s),
            None => s.serialize_str("none"),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<DragLaw>, D::Error> {
        let name = String::deserialize(d)?;
        if name == "none" {
            return Ok(None);
        }
        DragLaw::deserialize(serde::de::value::StrDeserializer::<D::Error>::new(&name))
            .map(Some)
            .map_err(|_| {
                serde::de::Error::custom(format!(
                    "unknown drag law {name:?}; allowed: \"standard_ergun\", \"di_felice\", \"gidaspow\", \
                     \"schiller_naumann\", \"beetstra\", \"none\""
                ))
            })
    }
}
