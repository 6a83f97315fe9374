//! Energy-conserving central advection of the volume-averaged momentum equation
//! (docs/fluid-model.md, "Kinetic-energy budget").
//!
//! With the mass flux `m = ε u` the advection `ε (u·∇)u` equals
//!
//! ```text
//!   ε (u·∇)u = (m·∇)u = K(m) u − ½ u ∇·m = K(m) u + ½ u ∂ε/∂t,
//!   K(m) u = ½ [∇·(m u) + (m·∇)u]                 (continuity: ∇·m = −∂ε/∂t)
//! ```
//!
//! `K(m)` is skew-symmetric for any `m` (Morinishi et al. 1998, J. Comput. Phys. 143, for
//! variable density; Felten & Lund 2006 for the staggered form). On the MAC grid it is
//! `[K u]_f = Σ_b (F⁺_b u_{f+b} − F⁻_b u_{f−b}) / (2 h_b)` with `F±_b` the mass flux through
//! the faces of the staggered control volume around face `f`, the mean of the two cell-face
//! fluxes it spans, so `F⁺_b` of one face is `F⁻_b` of the next: `Σ_f u_f [K u]_f = 0`
//! exactly. The kinetic energy `E = ½ Σ_f ε_f u_f² ΔV` then changes under advection by
//! `−Σ u_f (K u + ½ u ∂ε_f/∂t) + ½ Σ u_f² ∂ε_f/∂t = 0`: advection moves energy and never
//! makes it, whatever ε(x, t) does. The round-1 form `(u·∇)u` with four-face averages had
//! no such identity where ε varies (∇·u ≠ 0 there); over a resting bed it grew the water's
//! energy exponentially (issue 11, `fluid-node/tests/energy_budget.rs`).
use super::FluidSolver;
use rayon::prelude::*;

impl FluidSolver {
    /// The mass fluxes `ε_f u_b` on the faces of every component.
    pub(super) fn mass_fluxes(&self) -> [Vec<f64>; 3] {
        [0, 1, 2].map(|b| {
            self.u[b]
                .iter()
                .zip(&self.eps_face[b])
                .map(|(u, e)| u * e)
                .collect()
        })
    }

    /// The advection term per unit mass, `(K(m) u + ½ u ∂ε_f/∂t) / ε_f`, on every face of
    /// component `a` that the momentum equation updates (zero elsewhere).
    pub(super) fn skew_advection(&self, a: usize, m: &[Vec<f64>; 3]) -> Vec<f64> {
        let g = self.cfg.grid;
        let mut out = vec![0.0; g.faces(a)];
        let periodic_a = self.cfg.boundaries.periodic(a);
        if g.n[a] == 1 && !periodic_a {
            return out;
        }
        let d = g.face_dims(a);
        let n = g.n;
        let active: [bool; 3] = [0, 1, 2].map(|b| n[b] > 1 || self.cfg.boundaries.periodic(b));
        let plane = d[0] * d[1];
        out.par_chunks_mut(plane).enumerate().for_each(|(k, o)| {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let idx = [i, j, k];
                    if (!periodic_a && idx[a] == 0) || idx[a] == n[a] {
                        continue;
                    }
                    let f = g.f(a, i, j, k);
                    let here = self.u[a][f];
                    // The a-indices of the cells on both sides of this face.
                    let lo_a = if idx[a] > 0 { idx[a] - 1 } else { n[a] - 1 };
                    let hi_a = idx[a];
                    let mut s = 0.0;
                    for b in 0..3 {
                        if !active[b] {
                            continue;
                        }
                        let face = |c: [usize; 3]| g.f(b, c[0], c[1], c[2]);
                        let (fp, fm) = if b == a {
                            let mut up = idx;
                            up[a] += 1;
                            let mut dn = idx;
                            dn[a] = lo_a;
                            (
                                0.5 * (m[a][f] + m[a][face(up)]),
                                0.5 * (m[a][face(dn)] + m[a][f]),
                            )
                        } else {
                            let flux = |ib: usize| {
                                let (mut c0, mut c1) = (idx, idx);
                                c0[a] = lo_a;
                                c1[a] = hi_a;
                                c0[b] = ib;
                                c1[b] = ib;
                                0.5 * (m[b][face(c0)] + m[b][face(c1)])
                            };
                            (flux(idx[b] + 1), flux(idx[b]))
                        };
                        let (um, up) =
                            (self.neighbour(a, idx, b, -1), self.neighbour(a, idx, b, 1));
                        s += (fp * up - fm * um) / (2.0 * g.h[b]);
                    }
                    let (mut c0, mut c1) = (idx, idx);
                    c0[a] = lo_a;
                    c1[a] = hi_a;
                    let de = 0.5
                        * (self.deps_dt[g.c(c0[0], c0[1], c0[2])]
                            + self.deps_dt[g.c(c1[0], c1[1], c1[2])]);
                    o[i + d[0] * j] = (s + 0.5 * here * de) / self.eps_face[a][f];
                }
            }
        });
        out
    }
}
