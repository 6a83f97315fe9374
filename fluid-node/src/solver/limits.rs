//! The step the flow allows: the diffusion and advective (Courant) limits, the adaptive
//! step, and the diagnostics of a flow that diverges or runs away.

use super::{FluidError, FluidSolver};
use crate::bc::Bc;

impl FluidSolver {
    /// Explicit-diffusion limit `1 / (2ν Σ 1/h²)` (axes of one cell excluded).
    pub fn diffusion_limit(&self) -> f64 {
        let g = self.cfg.grid;
        let inv_h2: f64 = (0..3)
            .filter(|&a| g.n[a] > 1)
            .map(|a| 1.0 / (g.h[a] * g.h[a]))
            .sum();
        1.0 / (2.0 * self.cfg.viscosity * inv_h2.max(1e-300))
    }

    /// Step at which the Courant number `max |u| Δt / h` equals `courant` (∞ at rest;
    /// moving walls count).
    pub fn advective_limit(&self, courant: f64) -> f64 {
        let g = self.cfg.grid;
        let mut adv = f64::INFINITY;
        for a in 0..3 {
            let umax = self.u[a].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let lid = self
                .cfg
                .boundaries
                .0
                .iter()
                .flatten()
                .map(|bc| match bc {
                    Bc::NoSlip { velocity } | Bc::Inflow { velocity } => velocity[a].abs(),
                    _ => 0.0,
                })
                .fold(0.0f64, f64::max);
            let umax = umax.max(lid);
            if umax > 0.0 {
                adv = adv.min(courant * g.h[a] / umax);
            }
        }
        adv
    }

    /// The largest step the CFL and diffusion limits allow now (the adaptive step).
    pub fn stable_dt(&self) -> f64 {
        self.diffusion_limit()
            .min(self.advective_limit(self.cfg.cfl))
    }

    /// Position of face `f` normal to axis `a` (m): on the face plane, at the cell centre
    /// across it.
    pub(super) fn face_position(&self, a: usize, f: usize) -> [f64; 3] {
        let g = self.cfg.grid;
        let d = g.face_dims(a);
        let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
        [0, 1, 2].map(|b| g.origin[b] + g.h[b] * (idx[b] as f64 + if b == a { 0.0 } else { 0.5 }))
    }

    /// The largest face speed and the position of its face.
    pub fn fastest_face(&self) -> (f64, [f64; 3]) {
        let mut best = (0.0, [0.0; 3]);
        for (a, comp) in self.u.iter().enumerate() {
            for (f, v) in comp.iter().enumerate() {
                if v.abs() > best.0 {
                    best = (v.abs(), self.face_position(a, f));
                }
            }
        }
        best
    }

    /// Where a step went non-finite: the first such face, its position and the time.
    pub(super) fn non_finite(&self, u: &[Vec<f64>; 3], dt: f64) -> FluidError {
        for (a, comp) in u.iter().enumerate() {
            if let Some(f) = comp.iter().position(|v| !v.is_finite()) {
                return FluidError::NonFinite {
                    step: self.steps + 1,
                    time: self.time + dt,
                    component: ["x", "y", "z"][a],
                    position: self.face_position(a, f),
                    speed_before: self.u[a][f].abs(),
                };
            }
        }
        FluidError::NonFinite {
            step: self.steps + 1,
            time: self.time + dt,
            component: "?",
            position: [f64::NAN; 3],
            speed_before: f64::NAN,
        }
    }

    /// The step the next `step()` takes: the fixed one (checked against the limits) or the
    /// smaller of the CFL and diffusion limits.
    pub fn next_dt(&self) -> Result<f64, FluidError> {
        let diff = self.diffusion_limit();
        match self.cfg.dt {
            Some(dt) => {
                if dt > diff {
                    return Err(FluidError::StepTooLarge {
                        dt,
                        limit: diff,
                        reason: "explicit diffusion",
                    });
                }
                let adv = self.advective_limit(1.0);
                if dt > adv {
                    return Err(FluidError::StepTooLarge {
                        dt,
                        limit: adv,
                        reason: "advective Courant number 1",
                    });
                }
                Ok(dt)
            }
            None => Ok(diff.min(self.advective_limit(self.cfg.cfl))),
        }
    }
}
