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
        // Strides of the face arrays of each component and of the cells.
        let strides_of = |b: usize| {
            let mut db = n;
            db[b] += 1;
            [1, db[0], db[0] * db[1]]
        };
        let sf = [strides_of(0), strides_of(1), strides_of(2)];
        let sa = sf[a];
        let sc = [1, n[0], n[0] * n[1]];
        let ua = &self.u[a];
        let rows = super::momentum::RowRanges::new(n, periodic_a, active.map(|x| !x));
        let closed = rows.whole_row_closed(&self.cfg.boundaries);
        let walls = &self.cfg.boundaries;
        out.par_chunks_mut(plane).enumerate().for_each(|(k, o)| {
            let mut acc = vec![0.0; d[0]];
            let bufs = &mut (vec![0.0; d[0]], vec![0.0; d[0]]);
            for j in 0..d[1] {
                if !rows.row_updated(a, j, k) {
                    continue;
                }
                // Faces away from the boundary (`fast`), or in a closed box every updated
                // face of the row (`closed`, the walls' ghost values in place of the
                // neighbours beyond them), go row by row; the rest face by face below.
                let span = if closed {
                    rows.updated(a)
                } else {
                    rows.fast(a, j, k)
                };
                if !span.is_empty() {
                    // One pass per axis b into `acc`: the same operands in the same order per
                    // face as the face-by-face path, so the same bits, but loops over
                    // contiguous slices that the compiler vectorises.
                    let (i0, len) = (span.start, span.len());
                    let row = d[0] * (j + d[1] * k);
                    let f_lo = row + i0;
                    // idx with idx_a − 1 (the cell below this face along a), as offsets of
                    // each component's face array and of the cells, less its i.
                    let below = |st: [usize; 3]| {
                        let mut c = [0, j, k];
                        if a != 0 {
                            c[a] -= 1;
                        }
                        c[1] * st[1] + c[2] * st[2]
                    };
                    let a_shift = usize::from(a == 0);
                    let here = &ua[f_lo..][..len];
                    let acc = &mut acc[..len];
                    acc.fill(0.0);
                    for b in 0..3 {
                        if !active[b] {
                            continue;
                        }
                        let two_h = 2.0 * g.h[b];
                        let (um, up) = super::momentum::neighbour_rows(
                            ua,
                            here,
                            (f_lo, i0, [0, j, k], n),
                            (a, b, sa[b]),
                            walls,
                            bufs,
                        );
                        // The mass fluxes through the staggered cell's faces at −b and +b:
                        // along a the means of consecutive a-faces, across a the means of
                        // the two b-faces on either side of this face along a.
                        let (q0, q1, q2, q3) = if b == a {
                            let ma = &m[a];
                            (
                                &ma[f_lo - sa[a]..][..len],
                                &ma[f_lo..][..len],
                                &ma[f_lo..][..len],
                                &ma[f_lo + sa[a]..][..len],
                            )
                        } else {
                            let sb = sf[b];
                            let mb = &m[b];
                            let f0 = below(sb) + i0 - a_shift;
                            (
                                &mb[f0..][..len],
                                &mb[f0 + sb[a]..][..len],
                                &mb[f0 + sb[b]..][..len],
                                &mb[f0 + sb[a] + sb[b]..][..len],
                            )
                        };
                        for i in 0..len {
                            let fp = 0.5 * (q2[i] + q3[i]);
                            let fm = 0.5 * (q0[i] + q1[i]);
                            acc[i] += (fp * up[i] - fm * um[i]) / two_h;
                        }
                    }
                    let lo = below(sc) + i0 - a_shift;
                    let de_lo = &self.deps_dt[lo..][..len];
                    let de_hi = &self.deps_dt[lo + sc[a]..][..len];
                    let ef = &self.eps_face[a][f_lo..][..len];
                    let out = &mut o[i0 + d[0] * j..][..len];
                    for i in 0..len {
                        let de = 0.5 * (de_lo[i] + de_hi[i]);
                        out[i] = (acc[i] + 0.5 * here[i] * de) / ef[i];
                    }
                }
                for i in rows.updated(a) {
                    if span.contains(&i) {
                        continue;
                    }
                    let idx = [i, j, k];
                    let f = g.f(a, i, j, k);
                    let here = ua[f];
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

#[cfg(test)]
mod tests {
    use crate::bc::{Bc, Boundaries};
    use crate::poisson::PoissonParams;
    use crate::solver::{FluidConfig, FluidSolver};
    use crate::Grid;

    /// A random flow and a random ε (0.35–1) with a random ∂ε/∂t on a 7 x 6 x 9 grid: odd
    /// and even counts, so fast and boundary paths and their seams are all exercised.
    fn random_state(b: Boundaries) -> FluidSolver {
        random_state_on([7, 6, 9], b)
    }

    fn random_state_on(n: [usize; 3], b: Boundaries) -> FluidSolver {
        let grid = Grid::new(n, [0.07, 0.06, 0.09], [0.0; 3]);
        let cfg = FluidConfig {
            poisson: PoissonParams::default(),
            ..FluidConfig::new(grid, b, 1e-6)
        };
        let mut s = FluidSolver::new(cfg).expect("valid");
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let eps: Vec<f64> = (0..grid.cells()).map(|_| 0.35 + 0.65 * rnd()).collect();
        s.set_void_fraction(eps).expect("valid ε");
        s.deps_dt = (0..grid.cells()).map(|_| rnd() - 0.5).collect();
        for a in 0..3 {
            let d = grid.face_dims(a);
            let periodic = s.cfg.boundaries.periodic(a);
            for f in 0..grid.faces(a) {
                let ia = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])][a];
                // Walls carry no normal flow; a periodic axis repeats face 0 at face n.
                if (ia == 0 || ia == grid.n[a]) && !periodic {
                    continue;
                }
                s.u[a][f] = rnd() - 0.5;
            }
            if periodic {
                let mut comp = std::mem::take(&mut s.u[a]);
                s.sync_periodic(&mut comp, a);
                s.u[a] = comp;
            }
        }
        s
    }

    /// `Σ_f ε_f u_f A_f` over the faces the momentum equation updates, against
    /// `½ Σ_f u_f² ∂ε_f/∂t` on the same faces: equal to round-off whatever u and ε are, the
    /// discrete statement that advection neither makes nor destroys kinetic energy.
    fn energy_identity(s: &FluidSolver) -> (f64, f64, f64) {
        let g = s.cfg.grid;
        let m = s.mass_fluxes();
        let (mut work, mut dedt, mut scale) = (0.0, 0.0, 0.0);
        for a in 0..3 {
            let adv = s.skew_advection(a, &m);
            let d = g.face_dims(a);
            let periodic = s.cfg.boundaries.periodic(a);
            for (f, adv_f) in adv.iter().enumerate() {
                let idx = [f % d[0], (f / d[0]) % d[1], f / (d[0] * d[1])];
                if (!periodic && idx[a] == 0) || idx[a] == g.n[a] {
                    continue;
                }
                let (lo, hi) = crate::solver::face_cells(&g, &s.cfg.boundaries, a, idx);
                let de =
                    0.5 * (s.deps_dt[lo.expect("interior")] + s.deps_dt[hi.expect("interior")]);
                let (e, u) = (s.eps_face[a][f], s.u[a][f]);
                work += e * u * adv_f;
                dedt += 0.5 * u * u * de;
                scale += (e * u * adv_f).abs();
            }
        }
        (work, dedt, scale)
    }

    #[test]
    fn advection_work_equals_the_energy_change_of_the_weight_in_a_closed_tank() {
        let wall = Bc::NoSlip { velocity: [0.0; 3] };
        let s = random_state(Boundaries([[wall, wall], [wall, wall], [wall, Bc::Slip]]));
        let (work, dedt, scale) = energy_identity(&s);
        assert!(
            (work - dedt).abs() <= 1e-13 * scale,
            "Σ εuA = {work:e}, ½Σu²∂ε/∂t = {dedt:e} (scale {scale:e})"
        );
    }

    #[test]
    fn advection_work_equals_the_energy_change_of_the_weight_on_periodic_axes() {
        let mut b = Boundaries::all(Bc::Periodic);
        b.0[2] = [Bc::Slip, Bc::Slip];
        let s = random_state(b);
        let (work, dedt, scale) = energy_identity(&s);
        assert!(
            (work - dedt).abs() <= 1e-13 * scale,
            "Σ εuA = {work:e}, ½Σu²∂ε/∂t = {dedt:e} (scale {scale:e})"
        );
    }

    /// Walls, a slip lid, periodic axes and one-cell (quasi-2D) axes, on odd and even
    /// counts: the grids on which the row-wise and fast paths are checked face by face.
    fn boundary_cases() -> [([usize; 3], Boundaries); 4] {
        let wall = Bc::NoSlip { velocity: [0.0; 3] };
        let lid = Bc::NoSlip {
            velocity: [0.3, -0.2, 0.0],
        };
        let mut periodic_x = Boundaries([[wall, wall], [wall, wall], [wall, Bc::Slip]]);
        periodic_x.0[0] = [Bc::Periodic, Bc::Periodic];
        [
            (
                [7, 6, 9],
                Boundaries([[wall, wall], [wall, wall], [wall, lid]]),
            ),
            ([6, 5, 8], periodic_x),
            (
                [7, 1, 9],
                Boundaries([[wall, wall], [Bc::Slip, Bc::Slip], [wall, Bc::Slip]]),
            ),
            (
                [1, 6, 7],
                Boundaries([[Bc::Slip, Bc::Slip], [wall, wall], [wall, lid]]),
            ),
        ]
    }

    /// The fast paths (fixed strides, rows away from the boundary) against the general path
    /// (ghost values, every face): the skew advection evaluates the same operands in the same
    /// order, so the same bits; the Laplacian's fast path multiplies by 1/h² where the
    /// general one divides by h², so it agrees to round-off. Walls, a slip lid, periodic
    /// axes and a one-cell (quasi-2D) axis, on odd and even counts, so that a face put on
    /// the wrong path near any boundary would read a wrong neighbour and show.
    #[test]
    fn the_fast_paths_compute_what_the_general_path_computes_at_every_face() {
        use crate::solver::momentum::GENERAL_ONLY;
        for (n, b) in boundary_cases() {
            let s = random_state_on(n, b);
            let m = s.mass_fluxes();
            let fast: Vec<_> = (0..3)
                .map(|a| (s.skew_advection(a, &m), s.momentum_terms(a, true)))
                .collect();
            GENERAL_ONLY.with(|g| g.set(true));
            let general: Vec<_> = (0..3)
                .map(|a| (s.skew_advection(a, &m), s.momentum_terms(a, true)))
                .collect();
            GENERAL_ONLY.with(|g| g.set(false));
            for a in 0..3 {
                let ((skew_f, (adv_f, lap_f)), (skew_g, (adv_g, lap_g))) = (&fast[a], &general[a]);
                assert_eq!(skew_f, skew_g, "skew advection, component {a}, grid {n:?}");
                let scale = lap_g.iter().fold(1e-30f64, |x, v| x.max(v.abs()));
                for (f, (x, y)) in lap_f.iter().zip(lap_g).enumerate() {
                    assert!(
                        (x - y).abs() <= 1e-12 * scale,
                        "Laplacian a={a} face {f} {n:?}: {x} vs {y}"
                    );
                }
                let scale = adv_g.iter().fold(1e-30f64, |x, v| x.max(v.abs()));
                for (f, (x, y)) in adv_f.iter().zip(adv_g).enumerate() {
                    assert!(
                        (x - y).abs() <= 1e-12 * scale,
                        "advection a={a} face {f} {n:?}: {x} vs {y}"
                    );
                }
            }
        }
    }

    /// The row-wise Laplacian against the face-by-face formulas it replaced, to the bit: on
    /// a fast face Σ_b (u₋ − 2u + u₊)·(1/h_b²) with the ghost values of a one-cell axis, on
    /// every other face [`FluidSolver::laplacian`] (which divides by h_b²). Closed boxes
    /// (every face row-wise), a periodic axis (fast faces row-wise, the rest face by face)
    /// and one-cell axes.
    #[test]
    fn the_row_laplacian_is_the_face_by_face_one_to_the_bit() {
        use crate::solver::momentum::RowRanges;
        for (n, b) in boundary_cases() {
            let s = random_state_on(n, b);
            let g = s.cfg.grid;
            for a in 0..3 {
                let (_, lap) = s.momentum_terms(a, false);
                let periodic_a = s.cfg.boundaries.periodic(a);
                if g.n[a] == 1 && !periodic_a {
                    assert!(lap.iter().all(|x| *x == 0.0));
                    continue;
                }
                let rows = RowRanges::new(g.n, periodic_a, [true; 3]);
                let d = g.face_dims(a);
                let mut checked = 0;
                for k in 0..d[2] {
                    for j in 0..d[1] {
                        if !rows.row_updated(a, j, k) {
                            continue;
                        }
                        let fast = rows.fast(a, j, k);
                        for i in rows.updated(a) {
                            let idx = [i, j, k];
                            let here = s.u[a][g.f(a, i, j, k)];
                            let want = if fast.contains(&i) {
                                let mut sl = 0.0;
                                for b in 0..3 {
                                    if b == a && g.n[a] == 1 {
                                        continue;
                                    }
                                    let (m, p) =
                                        (s.neighbour(a, idx, b, -1), s.neighbour(a, idx, b, 1));
                                    sl += (m - 2.0 * here + p) * (1.0 / (g.h[b] * g.h[b]));
                                }
                                sl
                            } else {
                                s.laplacian(a, idx)
                            };
                            let got = lap[g.f(a, i, j, k)];
                            assert_eq!(
                                got.to_bits(),
                                want.to_bits(),
                                "a={a} {idx:?} {n:?}: {got} vs {want}"
                            );
                            checked += 1;
                        }
                    }
                }
                assert!(checked > 0, "no face of component {a} checked on {n:?}");
            }
        }
    }
}
