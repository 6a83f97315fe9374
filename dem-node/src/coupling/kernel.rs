//! The exchange kernel: a smoothing kernel of fixed physical width, independent of the
//! fluid grid, through which the void fraction, the momentum source and the fluid velocity
//! (and ∇p′) seen by each particle all pass (issue 13). With a cell-based exchange the
//! averaging volume *is* the cell, so refining the grid changes the physics; with a kernel
//! of width σ held fixed, the grid only samples the same smoothed fields, and cells can go
//! down to about one bead diameter (the approach of Lethe's quadrature-sphere averaging,
//! chaos-polymtl/lethe PR #1450, and of the Gaussian kernels of Yade's FoamCoupling and of
//! Sun & Xiao 2015, "Diffusion-based coarse graining in hybrid continuum–discrete solvers",
//! Int. J. Multiphase Flow 72, 233).
//!
//! # The kernel
//! Per axis a cubic B-spline (the M4 kernel of SPH and particle-in-cell; Monaghan 1985,
//! J. Comput. Phys. 60, 375) of knot spacing `s = √3 σ`, so that its standard deviation is σ,
//! as for a Gaussian of the same σ; support ±2s = ±3.46 σ, C² and exactly compact (no
//! truncation to renormalise). The 3D kernel is the product of the three axis kernels.
//!
//! # Conservation
//! A particle's share in a control interval is the difference of the kernel's CDF at the
//! interval's ends, in closed form (a piecewise quartic). The box faces mirror the kernel
//! (every image `x + 2mL`, `2·lo − x + 2mL` that reaches the box), so the shares of each axis
//! sum to one to round-off, whatever the grid and however close the particle is to a wall,
//! even in a gap narrower than the kernel: ∫(1 − ε) dV equals the particle volume and the
//! face momentum sums equal −Σ F. Mirroring is a zero-flux boundary, the boundary of Sun &
//! Xiao's diffusion kernel. Periodic axes are not wrapped (the DEM side does not know the
//! fluid's boundary conditions): use the kernel in walled boxes.
//!
//! # Control intervals
//! Cells: `[lo + jh, lo + (j+1)h]`, j < n. Faces (the MAC velocity lattice along its own
//! axis): `[lo + (j−½)h, lo + (j+½)h]` cut to the box, j ≤ n, so the two boundary faces hold
//! half intervals.
use super::grid::FluidGrid;
use crate::particles::Particles;
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// `[coupling] kernel = { sigma = … }` or `{ sigma_diameters = … }`: the kernel's standard
/// deviation per axis in metres, or in diameters of the scene's largest particle set.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct KernelSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Kernel width σ in metres.
    pub sigma: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Kernel width σ in diameters of the largest particle set (resolved to `sigma` at load).
    pub sigma_diameters: Option<f64>,
}

impl KernelSpec {
    /// σ in metres for particles of largest nominal diameter `d`.
    pub fn sigma_for(&self, d: f64) -> Option<f64> {
        match (self.sigma, self.sigma_diameters) {
            (Some(s), None) => Some(s),
            (None, Some(k)) => Some(k * d),
            _ => None,
        }
    }
}

/// Smallest σ in diameters: below it a lone bead's peak solid fraction
/// `V_p / ((2π)^{3/2} σ³)` (Gaussian estimate) exceeds 0.5, and a packed bed's smoothed
/// solid fraction would be clipped.
pub const MIN_SIGMA_DIAMETERS: f64 = 0.4;

/// Which control intervals an axis has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Cells (`n` intervals).
    Cells,
    /// The faces normal to this axis (`n + 1` intervals, half ones at the box).
    Faces,
}

/// The exchange kernel on one fluid grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    /// Standard deviation per axis (m).
    pub sigma: f64,
    grid: FluidGrid,
}

/// CDF of the unit cubic B-spline (knot spacing 1, support [−2, 2]) at `t`.
#[inline]
fn m4_cdf(t: f64) -> f64 {
    let a = t.abs();
    let lower = if a >= 2.0 {
        0.0
    } else if a >= 1.0 {
        let u = 2.0 - a;
        u * u * u * u / 24.0
    } else {
        // F(−a) = 1/2 − 2a/3 + a³/3 − a⁴/8 on [0, 1].
        0.5 - a * (2.0 / 3.0 - a * a * (1.0 / 3.0 - a / 8.0))
    };
    if t < 0.0 {
        lower
    } else {
        1.0 - lower
    }
}

impl Kernel {
    /// The cubic B-spline kernel of standard deviation `sigma` (m) on `grid`.
    pub fn new(sigma: f64, grid: FluidGrid) -> Self {
        Kernel { sigma, grid }
    }

    /// Knot spacing of the B-spline (m).
    fn knot(&self) -> f64 {
        3f64.sqrt() * self.sigma
    }

    /// Half-width of the support (m).
    pub fn reach(&self) -> f64 {
        2.0 * self.knot()
    }

    /// The grid the kernel deposits on.
    pub fn grid(&self) -> &FluidGrid {
        &self.grid
    }

    /// Shares of a kernel centred at `x` over the control intervals of axis `a` (index,
    /// share), summing to one; `out` is cleared first.
    pub fn axis_shares(&self, a: usize, layout: Layout, x: f64, out: &mut Vec<(usize, f64)>) {
        self.axis_shares_by::<true>(a, layout, x, out)
    }

    /// [`Self::axis_shares`]; with `SHARED_BOUNDS` false every bound's CDF is evaluated on
    /// its own (the formula as written, against which the shared bounds are tested).
    fn axis_shares_by<const SHARED_BOUNDS: bool>(
        &self,
        a: usize,
        layout: Layout,
        x: f64,
        out: &mut Vec<(usize, f64)>,
    ) {
        out.clear();
        let g = &self.grid;
        let (lo, h, n) = (g.origin[a], g.h[a], g.n[a]);
        let len = h * n as f64;
        let hi = lo + len;
        let (s, r) = (self.knot(), self.reach());
        let last = match layout {
            Layout::Cells => n - 1,
            Layout::Faces => n,
        };
        let bounds = |j: usize| -> (f64, f64) {
            match layout {
                Layout::Cells => (lo + j as f64 * h, lo + (j + 1) as f64 * h),
                Layout::Faces => (
                    (lo + (j as f64 - 0.5) * h).max(lo),
                    (lo + (j as f64 + 0.5) * h).min(hi),
                ),
            }
        };
        let index = |p: f64| -> usize {
            let t = match layout {
                Layout::Cells => ((p - lo) / h).floor(),
                Layout::Faces => ((p - lo) / h + 0.5).floor(),
            };
            (t.max(0.0) as usize).min(last)
        };
        // Every image whose support reaches the box: x + 2mL and 2lo − x + 2mL.
        let reach_m = (r / (2.0 * len)).ceil() as i64 + 1;
        let mut images = 0;
        for m in -reach_m..=reach_m {
            let shift = 2.0 * m as f64 * len;
            for c in [x + shift, 2.0 * lo - x + shift] {
                if c + r <= lo || c - r >= hi {
                    continue;
                }
                images += 1;
                // Neighbouring intervals share a bound: its CDF is taken from the interval
                // before when the bound is the same bits (always, inside the box), so each
                // bound costs one evaluation and every share is what it was.
                let mut upper: Option<(u64, f64)> = None;
                for j in index(c - r)..=index(c + r) {
                    let (b0, b1) = bounds(j);
                    let f0 = match upper {
                        Some((b, f)) if SHARED_BOUNDS && b == b0.to_bits() => f,
                        _ => m4_cdf((b0 - c) / s),
                    };
                    let f1 = m4_cdf((b1 - c) / s);
                    upper = Some((b1.to_bits(), f1));
                    let w = f1 - f0;
                    if w > 0.0 {
                        out.push((j, w));
                    }
                }
            }
        }
        if images > 1 {
            out.sort_unstable_by_key(|&(j, _)| j);
            out.dedup_by(|b, a| {
                if a.0 == b.0 {
                    a.1 += b.1;
                    true
                } else {
                    false
                }
            });
        }
    }

    /// Solid volume (m³) per cell: every particle's volume spread by the kernel.
    pub fn solid_volume(&self, p: &Particles) -> Vec<f64> {
        self.solid_volume_with(&Shares::of(self, &p.x, false), p)
    }

    /// [`Self::solid_volume`] from the shares of the particles' positions.
    pub fn solid_volume_with(&self, shares: &Shares, p: &Particles) -> Vec<f64> {
        let [nx, ny, _] = self.grid.n;
        let mut vs = vec![0.0; self.grid.cells()];
        for i in 0..p.len() {
            let v = p.volume(i);
            for &(k, wz) in shares.get(Layout::Cells, 2, i) {
                for &(j, wy) in shares.get(Layout::Cells, 1, i) {
                    let vyz = v * wy * wz;
                    let row = nx * (j + ny * k);
                    for &(ii, wx) in shares.get(Layout::Cells, 0, i) {
                        vs[row + ii] += vyz * wx;
                    }
                }
            }
        }
        vs
    }

    /// Force per unit volume (N/m³) on the faces of each component: the fluid gets `−force[i]`
    /// of the particle at `x[i]`, spread by the kernel over the faces (the face control
    /// volume is the cell volume; half intervals at the box carry their share as is, so the
    /// face sums × cell volume equal −Σ force).
    pub fn momentum_source(&self, x: &[Vec3], force: &[Vec3]) -> [Vec<f64>; 3] {
        self.momentum_source_with(&Shares::of(self, x, true), force)
    }

    /// [`Self::momentum_source`] from the shares of the positions (both layouts).
    pub fn momentum_source_with(&self, shares: &Shares, force: &[Vec3]) -> [Vec<f64>; 3] {
        let g = &self.grid;
        let inv_vol = 1.0 / g.cell_volume();
        let mut out: [Vec<f64>; 3] = [0, 1, 2].map(|a| {
            let mut d = g.n;
            d[a] += 1;
            vec![0.0; d[0] * d[1] * d[2]]
        });
        // Component a takes the face layout along a and the cell layout along the other two.
        for (i, fi) in force.iter().enumerate() {
            for (a, comp) in out.iter_mut().enumerate() {
                let share = -fi[a] * inv_vol;
                if share == 0.0 {
                    continue;
                }
                let mut d = g.n;
                d[a] += 1;
                let along = |b: usize| {
                    let layout = if b == a { Layout::Faces } else { Layout::Cells };
                    shares.get(layout, b, i)
                };
                for &(k, wz) in along(2) {
                    for &(j, wy) in along(1) {
                        let syz = share * wy * wz;
                        let row = d[0] * (j + d[1] * k);
                        for &(ii, wx) in along(0) {
                            comp[row + ii] += syz * wx;
                        }
                    }
                }
            }
        }
        out
    }
}

/// The kernel's shares of a set of positions along each axis, on the cell layout and
/// (when asked) the face layout, computed once per coupling step: the solid volume, the
/// momentum source and each particle's own solid fraction all read the same positions, so
/// they read the same shares ([`Kernel::axis_shares`]; the same values as computing them
/// anew, so the same bits).
#[derive(Debug, Clone, PartialEq)]
pub struct Shares {
    /// The positions, bit for bit ([`Self::is_for`]).
    x: Vec<Vec3>,
    /// `[layout][axis]`: the (interval, share) lists of every particle, one after another.
    lists: [[Vec<(usize, f64)>; 3]; 2],
    /// `[layout][axis][i]..[i + 1]`: particle i's run in `lists`.
    starts: [[Vec<usize>; 3]; 2],
}

impl Shares {
    /// The shares of positions `x` under `kernel`; the face layout only `with_faces`.
    pub fn of(kernel: &Kernel, x: &[Vec3], with_faces: bool) -> Self {
        let mut one = Vec::new();
        let mut table = |layout: Layout, wanted: bool| {
            [0, 1, 2].map(|b| {
                let (mut list, mut starts) = (Vec::new(), vec![0]);
                if wanted {
                    for xi in x {
                        kernel.axis_shares(b, layout, xi[b], &mut one);
                        list.extend_from_slice(&one);
                        starts.push(list.len());
                    }
                }
                (list, starts)
            })
        };
        let [c0, c1, c2] = table(Layout::Cells, true);
        let [f0, f1, f2] = table(Layout::Faces, with_faces);
        Shares {
            x: x.to_vec(),
            lists: [[c0.0, c1.0, c2.0], [f0.0, f1.0, f2.0]],
            starts: [[c0.1, c1.1, c2.1], [f0.1, f1.1, f2.1]],
        }
    }

    /// Whether these are the shares of positions `x`, bit for bit (and of the face layout
    /// too when `with_faces`).
    pub fn is_for(&self, x: &[Vec3], with_faces: bool) -> bool {
        let same = |a: &Vec3, b: &Vec3| (0..3).all(|k| a[k].to_bits() == b[k].to_bits());
        self.x.len() == x.len()
            && self.x.iter().zip(x).all(|(a, b)| same(a, b))
            && (!with_faces || self.starts[1][0].len() == x.len() + 1)
    }

    /// Particle i's shares along axis `b` on `layout`.
    fn get(&self, layout: Layout, b: usize, i: usize) -> &[(usize, f64)] {
        let l = usize::from(matches!(layout, Layout::Faces));
        let st = &self.starts[l][b];
        &self.lists[l][b][st[i]..st[i + 1]]
    }
}

/// One lattice point's weights: (control interval, share)….
type Row = Vec<(usize, f64)>;

/// The kernel as a filter of grid fields (the fluid velocity and ∇p′ the particles see):
/// per axis, each lattice point's value becomes the kernel average over the control
/// intervals around it, the same shares the deposit uses. Rows sum to one, so a uniform
/// field is kept exactly. Built once per grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// rows[layout][axis][point] = (interval, weight)…; layout 0 = cells, 1 = faces.
    rows: [[Vec<Row>; 3]; 2],
    n: [usize; 3],
}

impl Filter {
    /// The per-axis share tables of `kernel`, ready to filter a field.
    pub fn new(kernel: &Kernel) -> Self {
        let g = *kernel.grid();
        let rows = [Layout::Cells, Layout::Faces].map(|layout| {
            [0, 1, 2].map(|a| {
                let points = match layout {
                    Layout::Cells => g.n[a],
                    Layout::Faces => g.n[a] + 1,
                };
                (0..points)
                    .map(|i| {
                        let off = match layout {
                            Layout::Cells => 0.5,
                            Layout::Faces => 0.0,
                        };
                        let x = g.origin[a] + (i as f64 + off) * g.h[a];
                        let mut out = Vec::new();
                        kernel.axis_shares(a, layout, x, &mut out);
                        out
                    })
                    .collect()
            })
        });
        Filter { rows, n: g.n }
    }

    /// Filter a field on the lattice with axis `faces` on the face layout (or cells).
    ///
    /// Axis by axis, each point's value becomes its row's weighted sum along that axis
    /// (the row's terms in order). Along x the row runs over contiguous values; along y and
    /// z the points of one x-line are filtered together, so the inner loop runs over
    /// contiguous memory too (each point's sum is the same, in the same order).
    fn apply(&self, field: &[f64], faces: Option<usize>) -> Vec<f64> {
        let mut d = self.n;
        if let Some(a) = faces {
            d[a] += 1;
        }
        // The x pass reads the field itself, the y pass its result, the z pass the y
        // pass's result into the first buffer again: no copy of the field is taken.
        let mut cur = vec![0.0; field.len()];
        let mut next = vec![0.0; field.len()];
        let stride = [1, d[0], d[0] * d[1]];
        for b in 0..3 {
            let rows = &self.rows[usize::from(faces == Some(b))][b];
            if b == 0 {
                for (line_in, line_out) in field.chunks_exact(d[0]).zip(cur.chunks_exact_mut(d[0]))
                {
                    for (out, row) in line_out.iter_mut().zip(rows) {
                        *out = row.iter().map(|&(j, w)| w * line_in[j]).sum();
                    }
                }
            } else {
                // The other of y and z: the lines of x-points that are filtered together.
                let o2 = if b == 1 { 2 } else { 1 };
                for q in 0..d[o2] {
                    for (i, row) in rows.iter().enumerate() {
                        let out = q * stride[o2] + i * stride[b];
                        let line_out = &mut next[out..out + d[0]];
                        // Term by term over the line: `Iterator::sum` of f64 starts from
                        // −0.0 and adds in order, as this does.
                        line_out.fill(-0.0);
                        for &(j, w) in row {
                            let from = q * stride[o2] + j * stride[b];
                            for (o, c) in line_out.iter_mut().zip(&cur[from..from + d[0]]) {
                                *o += w * c;
                            }
                        }
                    }
                }
                std::mem::swap(&mut cur, &mut next);
            }
        }
        cur
    }

    /// The filtered face velocities (or any face vector field) of the three components.
    pub fn faces(&self, u: &[Vec<f64>; 3]) -> [Vec<f64>; 3] {
        [0, 1, 2].map(|a| self.apply(&u[a], Some(a)))
    }

    /// A filtered cell field.
    pub fn cells(&self, c: &[f64]) -> Vec<f64> {
        self.apply(c, None)
    }
}

/// Trilinear interpolation of a cell-centred field at `x` (clamped at the outer cell
/// centres): the void fraction a particle sees when the kernel is on (the kernel-smoothed ε
/// is smooth at the scale σ; a cell lookup would step at every face).
pub fn cell_value_at(g: &FluidGrid, c: &[f64], x: Vec3) -> f64 {
    cell_value_at_lattice(g, c, super::interpolate::lattice(g, x))
}

/// [`cell_value_at`] at lattice coordinates `s` (`interpolate::lattice`).
pub fn cell_value_at_lattice(g: &FluidGrid, c: &[f64], s: [f64; 3]) -> f64 {
    cell_value_at_stencils(g, c, &super::interpolate::stencils(g, s))
}

/// [`cell_value_at`] from the point's axis stencils (`interpolate::stencils`): the eight
/// cell centres around the point, clamped at the outer centres.
#[inline]
pub fn cell_value_at_stencils(
    g: &FluidGrid,
    c: &[f64],
    st: &[[super::interpolate::AxisStencil; 2]; 3],
) -> f64 {
    super::interpolate::trilinear([st[0][0], st[1][0], st[2][0]], g.n)
        .iter()
        .map(|&(f, w)| w * c[f])
        .sum()
}

impl Kernel {
    /// The solid fraction each particle's own volume adds to the ε it sees at its centre
    /// (read as [`cell_value_at`] reads ε). A drag law's ε is the ambient suspension's: the
    /// kernel sum at a particle's centre counts the particle itself, a bias of
    /// `V_p W(0) ≈ V_p / ((2π)^{3/2} σ³)` — 0.033 for a 3 mm bead at σ = 3 mm, 0.27 at
    /// 1.5 mm — which would make a lone bead hinder itself (docs/cloud-physics.md §8).
    pub fn own_solid_fraction(&self, p: &Particles) -> Vec<f64> {
        self.own_solid_fraction_with(&Shares::of(self, &p.x, false), p)
    }

    /// [`Self::own_solid_fraction`] from the shares of the particles' positions.
    pub fn own_solid_fraction_with(&self, shares: &Shares, p: &Particles) -> Vec<f64> {
        let g = &self.grid;
        let vc = g.cell_volume();
        let share = |list: &[(usize, f64)], j: usize| {
            list.iter().find(|(c, _)| *c == j).map_or(0.0, |(_, w)| *w)
        };
        let [nx, ny, _] = g.n;
        (0..p.len())
            .map(|i| {
                let s = [0, 1, 2].map(|b| shares.get(Layout::Cells, b, i));
                // The eight cell centres ε is read from (as `cell_value_at` reads it).
                let st = super::interpolate::stencils(g, super::interpolate::lattice(g, p.x[i]));
                let own: f64 = super::interpolate::trilinear([st[0][0], st[1][0], st[2][0]], g.n)
                    .iter()
                    .map(|&(f, w)| {
                        let (a, b, c) = (f % nx, (f / nx) % ny, f / (nx * ny));
                        w * share(s[0], a) * share(s[1], b) * share(s[2], c)
                    })
                    .sum();
                own * p.volume(i) / vc
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NewParticle;
    use rand::{Rng, SeedableRng};

    fn grid(n: [usize; 3], h: f64) -> FluidGrid {
        FluidGrid {
            origin: Vec3::new(-0.01, 0.0, 0.02),
            h: Vec3::repeat(h),
            n,
        }
    }

    #[test]
    fn the_cdf_is_the_integral_of_the_cubic_b_spline() {
        // M4(q) = 2/3 − q² + q³/2 (q < 1), (2 − q)³/6 (1 ≤ q < 2); midpoint-rule integral.
        let m4 = |t: f64| {
            let q = t.abs();
            if q < 1.0 {
                2.0 / 3.0 - q * q + q * q * q / 2.0
            } else if q < 2.0 {
                (2.0 - q).powi(3) / 6.0
            } else {
                0.0
            }
        };
        let n = 200_000;
        let dt = 4.0 / n as f64;
        let mut acc = 0.0;
        let mut var = 0.0;
        for k in 0..n {
            let t = -2.0 + (k as f64 + 0.5) * dt;
            acc += m4(t) * dt;
            var += t * t * m4(t) * dt;
            if k % 10_000 == 9_999 {
                let end = -2.0 + (k + 1) as f64 * dt;
                assert!(
                    (m4_cdf(end) - acc).abs() < 1e-9,
                    "F({end}) {} vs {acc}",
                    m4_cdf(end)
                );
            }
        }
        assert!((acc - 1.0).abs() < 1e-9);
        // Variance 1/3 for knot spacing 1: σ = s/√3, as the module states.
        assert!((var - 1.0 / 3.0).abs() < 1e-8, "variance {var}");
    }

    /// `count` particles of random radius (0.5–1.5 mm) anywhere in the grid's box, and a
    /// random force on each (downward-biased along z).
    /// Every share is the difference of the CDF at its two bounds, each evaluated on its
    /// own (the formula before a bound's CDF was shared with the next interval), to the
    /// bit, for both layouts on each axis, at random points and at points on the walls, on
    /// cell faces and within a support of them (where mirror images add).
    #[test]
    fn shares_with_a_shared_bound_are_the_bits_of_each_bound_evaluated_alone() {
        let g = grid([7, 5, 9], 0.01);
        let k = Kernel::new(0.006, g);
        let r = k.reach();
        let mut want = Vec::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(74);
        let mut got = Vec::new();
        let mut checked = 0;
        for a in 0..3 {
            let (lo, h, n) = (g.origin[a], g.h[a], g.n[a] as f64);
            let mut xs: Vec<f64> = (0..200)
                .map(|_| lo + rng.gen_range(0.0..1.0) * h * n)
                .collect();
            xs.extend([
                lo,
                lo + h * n,
                lo + h,
                lo + 0.5 * h,
                lo + 0.3 * r,
                lo + h * n - 0.7 * r,
            ]);
            for x in xs {
                for layout in [Layout::Cells, Layout::Faces] {
                    k.axis_shares(a, layout, x, &mut got);
                    k.axis_shares_by::<false>(a, layout, x, &mut want);
                    assert_eq!(got.len(), want.len(), "axis {a} at {x}");
                    for (g1, w1) in got.iter().zip(&want) {
                        assert_eq!(
                            (g1.0, g1.1.to_bits()),
                            (w1.0, w1.1.to_bits()),
                            "axis {a} at {x}"
                        );
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 3 * 206 * 2);
    }

    fn random_particles(
        rng: &mut rand_chacha::ChaCha8Rng,
        g: &FluidGrid,
        count: usize,
    ) -> (Particles, Vec<Vec3>) {
        let mut p = Particles::default();
        let mut force = Vec::new();
        for _ in 0..count {
            let x = Vec3::from_fn(|a, _| {
                g.origin[a] + rng.gen_range(0.0..1.0) * g.h[a] * g.n[a] as f64
            });
            p.push(NewParticle {
                x,
                v: Vec3::zeros(),
                omega: Vec3::zeros(),
                radius: rng.gen_range(5e-4..1.5e-3),
                density: 2500.0,
                material: 0,
                set: 0,
            });
            force.push(Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(0.0..2.0),
            ));
        }
        (p, force)
    }

    /// Random particles anywhere in the box, including against the walls and in a gap
    /// narrower than the kernel: ∫(1 − ε) dV = Σ V_p and Σ source V = −Σ F to round-off.
    #[test]
    fn volume_and_momentum_are_conserved_on_any_grid_and_against_walls() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // (cells, h, σ): fine and coarse cells; a one-cell-thick gap narrower than 2·reach.
        for (n, h, sigma) in [
            ([12, 10, 14], 0.004, 0.003),
            ([4, 3, 5], 0.012, 0.002),
            ([20, 1, 16], 0.003, 0.004),
        ] {
            let g = grid(n, h);
            let k = Kernel::new(sigma, g);
            let (p, force) = random_particles(&mut rng, &g, 300);
            let vs = k.solid_volume(&p);
            let total: f64 = (0..p.len()).map(|i| p.volume(i)).sum();
            let sum: f64 = vs.iter().sum();
            assert!(
                (sum / total - 1.0).abs() < 1e-12,
                "{n:?}: volume {sum:e} vs {total:e}"
            );
            assert!(vs.iter().all(|&v| v >= 0.0));
            let src = k.momentum_source(&p.x, &force);
            let f: Vec3 = force.iter().sum();
            for a in 0..3 {
                let s: f64 = src[a].iter().sum::<f64>() * g.cell_volume();
                assert!(
                    (s + f[a]).abs() < 1e-12 * f.norm(),
                    "{n:?} component {a}: {s} vs {}",
                    -f[a]
                );
            }
        }
    }

    /// One table of shares serves every deposit at the same positions, to the bit: the
    /// solid volume and the momentum source read from it equal the per-particle evaluation
    /// they replaced (written out here), and a position moved by one ulp, or a table built
    /// without the face layout, is not taken for the same.
    #[test]
    fn shared_shares_give_the_deposits_of_shares_computed_per_particle() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let g = grid([12, 10, 14], 0.004);
        let k = Kernel::new(0.003, g);
        let (p, force) = random_particles(&mut rng, &g, 200);
        // The per-particle evaluation, as the deposits were written before the table.
        let [nx, ny, _] = g.n;
        let mut vs = vec![0.0; g.cells()];
        let mut src: [Vec<f64>; 3] = [0, 1, 2].map(|a| {
            let mut d = g.n;
            d[a] += 1;
            vec![0.0; d[0] * d[1] * d[2]]
        });
        let mut cells: [Row; 3] = Default::default();
        let mut faces: [Row; 3] = Default::default();
        for (i, fi) in force.iter().enumerate() {
            for b in 0..3 {
                k.axis_shares(b, Layout::Cells, p.x[i][b], &mut cells[b]);
                k.axis_shares(b, Layout::Faces, p.x[i][b], &mut faces[b]);
            }
            let v = p.volume(i);
            for &(kz, wz) in &cells[2] {
                for &(j, wy) in &cells[1] {
                    for &(ii, wx) in &cells[0] {
                        vs[nx * (j + ny * kz) + ii] += v * wy * wz * wx;
                    }
                }
            }
            for (a, comp) in src.iter_mut().enumerate() {
                let share = -fi[a] * (1.0 / g.cell_volume());
                let mut d = g.n;
                d[a] += 1;
                let along = |b: usize| if b == a { &faces[b] } else { &cells[b] };
                for &(kz, wz) in along(2) {
                    for &(j, wy) in along(1) {
                        for &(ii, wx) in along(0) {
                            comp[d[0] * (j + d[1] * kz) + ii] += share * wy * wz * wx;
                        }
                    }
                }
            }
        }
        let table = Shares::of(&k, &p.x, true);
        // The number of values that differ in any bit.
        let differ = |a: &[f64], b: &[f64]| {
            assert_eq!(a.len(), b.len());
            a.iter()
                .zip(b)
                .filter(|(x, y)| x.to_bits() != y.to_bits())
                .count()
        };
        assert_eq!(differ(&k.solid_volume_with(&table, &p), &vs), 0);
        let from_table = k.momentum_source_with(&table, &force);
        for a in 0..3 {
            assert_eq!(differ(&from_table[a], &src[a]), 0, "component {a}");
        }
        assert_eq!(
            differ(
                &k.own_solid_fraction_with(&table, &p),
                &k.own_solid_fraction(&p)
            ),
            0
        );
        // Stale tables are told apart.
        assert!(table.is_for(&p.x, true));
        let mut moved = p.x.clone();
        moved[77].z = f64::from_bits(moved[77].z.to_bits() + 1);
        assert!(!table.is_for(&moved, false));
        assert!(!table.is_for(&p.x[1..], false));
        let cells_only = Shares::of(&k, &p.x, false);
        assert!(cells_only.is_for(&p.x, false) && !cells_only.is_for(&p.x, true));
    }

    /// Far from the walls the kernel is the same function whatever the grid: the solid
    /// volume in a fixed 1 cm probe box around a bead is the same on 1, 2 and 4 mm cells to
    /// the accuracy of sampling (the B-spline's CDF integrates exactly over whole cells).
    #[test]
    fn the_deposit_does_not_depend_on_the_cell_size() {
        let sigma = 0.002;
        let mut shares = Vec::new();
        for h in [0.001f64, 0.002, 0.004] {
            let n = (0.04 / h).round() as usize;
            let g = FluidGrid {
                origin: Vec3::zeros(),
                h: Vec3::repeat(h),
                n: [n; 3],
            };
            let k = Kernel::new(sigma, g);
            let mut p = Particles::default();
            p.push(NewParticle {
                x: Vec3::new(0.0213, 0.0197, 0.0201),
                v: Vec3::zeros(),
                omega: Vec3::zeros(),
                radius: 1e-3,
                density: 2500.0,
                material: 0,
                set: 0,
            });
            let vs = k.solid_volume(&p);
            // Cells inside the probe box [16, 24] mm on every axis (whole cells for each h).
            let (a, b) = ((0.016 / h).round() as usize, (0.024 / h).round() as usize);
            let mut inside = 0.0;
            for kz in a..b {
                for j in a..b {
                    for i in a..b {
                        inside += vs[i + n * (j + n * kz)];
                    }
                }
            }
            shares.push(inside / p.volume(0));
        }
        // The exact share is the product of three axis CDF differences: same for all h.
        for s in &shares {
            assert!((s - shares[0]).abs() < 1e-12, "{shares:?}");
        }
        assert!(shares[0] > 0.5 && shares[0] < 0.99, "{shares:?}");
    }

    #[test]
    fn the_filter_keeps_uniform_fields_and_smooths_a_spike_to_the_kernel() {
        let g = grid([10, 8, 12], 0.002);
        let k = Kernel::new(0.002, g);
        let f = Filter::new(&k);
        let u = [0, 1, 2].map(|a| {
            let mut d = g.n;
            d[a] += 1;
            vec![0.3 - 0.1 * a as f64; d[0] * d[1] * d[2]]
        });
        let s = f.faces(&u);
        for a in 0..3 {
            for (x, y) in s[a].iter().zip(&u[a]) {
                assert!((x - y).abs() < 1e-14);
            }
        }
        // A unit spike in one interior cell spreads with total weight kept (interior rows
        // are symmetric) and its peak falls to the kernel's share at the centre.
        let mut c = vec![0.0; g.cells()];
        let centre = 5 + 10 * (4 + 8 * 6);
        c[centre] = 1.0;
        let sc = f.cells(&c);
        let sum: f64 = sc.iter().sum();
        assert!((sum - 1.0).abs() < 1e-12, "{sum}");
        assert!(sc[centre] < 0.2 && sc[centre] > 0.01, "peak {}", sc[centre]);
    }

    /// A lone bead's own share of the ε it sees is exactly what its deposit puts there:
    /// ε seen + own = 1 in clear water, on fine and coarse cells, in the middle and by a wall;
    /// and it approaches the kernel's peak V_p W(0) on cells much finer than σ.
    #[test]
    fn a_lone_bead_sees_clear_water_once_its_own_volume_is_taken_out() {
        for (h, x) in [
            (0.001f64, Vec3::new(0.0203, 0.0197, 0.0211)),
            (0.004, Vec3::new(0.0203, 0.0197, 0.0211)),
            (0.002, Vec3::new(0.0012, 0.0197, 0.0211)),
        ] {
            let n = (0.04 / h).round() as usize;
            let g = FluidGrid {
                origin: Vec3::zeros(),
                h: Vec3::repeat(h),
                n: [n; 3],
            };
            let k = Kernel::new(0.003, g);
            let mut p = Particles::default();
            p.push(NewParticle {
                x,
                v: Vec3::zeros(),
                omega: Vec3::zeros(),
                radius: 1.5e-3,
                density: 2500.0,
                material: 0,
                set: 0,
            });
            let vs = k.solid_volume(&p);
            let eps: Vec<f64> = vs.iter().map(|v| 1.0 - v / g.cell_volume()).collect();
            let seen = cell_value_at(&g, &eps, x);
            let own = k.own_solid_fraction(&p)[0];
            assert!((seen + own - 1.0).abs() < 1e-12, "h = {h}: {seen} + {own}");
            assert!(own > 0.0);
            if h == 0.001 {
                // W(0) of the product B-spline: (2/3 / s)³, s = √3 σ.
                let peak = p.volume(0) * (2.0 / 3.0 / (3f64.sqrt() * 0.003)).powi(3);
                assert!((own / peak - 1.0).abs() < 0.05, "{own} vs the peak {peak}");
            }
        }
    }

    #[test]
    fn cell_values_are_interpolated_linearly_between_centres() {
        let g = grid([5, 4, 6], 0.01);
        let c: Vec<f64> = (0..g.cells())
            .map(|idx| {
                let (i, j, k) = (idx % 5, (idx / 5) % 4, idx / 20);
                1.0 + 2.0 * i as f64 - 0.5 * j as f64 + 0.25 * k as f64
            })
            .collect();
        // Between centres (i, j, k) = (1.3, 2.25, 3.5) in cell-centre units.
        let x = Vec3::new(
            g.origin.x + 1.8 * 0.01,
            g.origin.y + 2.75 * 0.01,
            g.origin.z + 4.0 * 0.01,
        );
        let want = 1.0 + 2.0 * 1.3 - 0.5 * 2.25 + 0.25 * 3.5;
        assert!((cell_value_at(&g, &c, x) - want).abs() < 1e-12);
    }

    /// The eight-corner sum the kernel's ε was read with before the shared stencils: the
    /// cell indices per axis and their trilinear weights, clamped at the outer centres.
    fn corners(g: &FluidGrid, x: Vec3) -> [([usize; 3], f64); 8] {
        let s = crate::coupling::interpolate::lattice(g, x);
        let mut i0 = [0usize; 3];
        let mut w = [0.0; 3];
        let mut step = [0usize; 3];
        for b in 0..3 {
            let top = g.n[b] - 1;
            if top == 0 {
                continue;
            }
            let s = (s[b] - 0.5).clamp(0.0, top as f64);
            let i = (s as usize).min(top - 1);
            i0[b] = i;
            w[b] = s - i as f64;
            step[b] = 1;
        }
        let mut out = [([0usize; 3], 0.0); 8];
        let mut n = 0;
        for (dk, wk) in [(0, 1.0 - w[2]), (step[2], w[2])] {
            for (dj, wj) in [(0, 1.0 - w[1]), (step[1], w[1])] {
                for (di, wi) in [(0, 1.0 - w[0]), (step[0], w[0])] {
                    out[n] = ([i0[0] + di, i0[1] + dj, i0[2] + dk], wi * wj * wk);
                    n += 1;
                }
            }
        }
        out
    }

    /// The shared stencils (one per axis and lattice, `FrozenFluid::at`) give the ε of the
    /// eight-corner sum bit for bit, at points inside, at the walls, beyond them, and on a
    /// one-cell axis.
    #[test]
    fn the_shared_stencils_interpolate_cells_as_the_corner_sum_does() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for n in [[6, 5, 7], [4, 1, 6]] {
            let g = grid(n, 0.01);
            let c: Vec<f64> = (0..g.cells()).map(|_| rng.gen_range(0.3..1.0)).collect();
            for _ in 0..500 {
                let x = g.origin
                    + Vec3::from_fn(|b, _| rng.gen_range(-0.2..1.2) * g.n[b] as f64 * g.h[b]);
                let [nx, ny, _] = g.n;
                let by_corners: f64 = corners(&g, x)
                    .iter()
                    .map(|&([i, j, k], w)| w * c[i + nx * (j + ny * k)])
                    .sum();
                let st = crate::coupling::interpolate::stencils(
                    &g,
                    crate::coupling::interpolate::lattice(&g, x),
                );
                assert_eq!(
                    cell_value_at_stencils(&g, &c, &st).to_bits(),
                    by_corners.to_bits()
                );
            }
        }
    }
}
