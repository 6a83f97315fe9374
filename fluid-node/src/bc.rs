//! Boundary conditions per face of the box.
use serde::{Deserialize, Serialize};

/// Condition on one face of the domain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Bc {
    /// No-slip wall moving with `velocity` in its own plane (a lid); normal velocity 0.
    NoSlip {
        #[serde(default)]
        /// Wall velocity in its own plane (m/s); zero for a fixed wall.
        velocity: [f64; 3],
    },
    /// Free-slip wall: normal velocity 0, no shear (the paper's rigid water surface).
    Slip,
    /// Periodic with the opposite face (both faces must say so).
    Periodic,
    /// Prescribed velocity: the normal component sets the inflow, the tangential ones the
    /// velocity of the fluid entering (no-slip with that velocity).
    Inflow {
        /// Velocity of the entering fluid (m/s).
        velocity: [f64; 3],
    },
    /// Outflow at fixed pressure (φ = 0 on the face), zero normal gradient of the velocity.
    Outflow,
}

impl Bc {
    /// The kind's name on the link (docs/protocol.md, `GridDescription.boundaries`).
    pub fn link_name(&self) -> &'static str {
        match self {
            Bc::NoSlip { .. } => "no_slip",
            Bc::Slip => "slip",
            Bc::Periodic => "periodic",
            Bc::Inflow { .. } => "inflow",
            Bc::Outflow => "outflow",
        }
    }
}

/// Conditions of the six faces, `[axis][0 = low, 1 = high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boundaries(pub [[Bc; 2]; 3]);

impl Boundaries {
    /// All six faces the same.
    pub fn all(bc: Bc) -> Self {
        Boundaries([[bc; 2]; 3])
    }

    /// Whether axis `a` is periodic.
    pub fn periodic(&self, a: usize) -> bool {
        matches!(self.0[a][0], Bc::Periodic)
    }

    /// Which faces hold a fixed pressure (outflow), `[axis][low, high]`.
    pub fn dirichlet(&self) -> [[bool; 2]; 3] {
        self.0.map(|sides| sides.map(|b| matches!(b, Bc::Outflow)))
    }

    /// Check that periodic faces come in pairs.
    pub fn validate(&self) -> Result<(), String> {
        for a in 0..3 {
            let (lo, hi) = (self.0[a][0], self.0[a][1]);
            if matches!(lo, Bc::Periodic) != matches!(hi, Bc::Periodic) {
                return Err(format!(
                    "axis {} has a periodic face opposite a non-periodic one",
                    ["x", "y", "z"][a]
                ));
            }
        }
        Ok(())
    }
}
