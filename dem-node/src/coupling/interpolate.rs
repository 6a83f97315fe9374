//! Fluid velocity at a particle from the staggered (MAC) grid: component a lives on the
//! faces normal to a (at `origin + i h` along a, at cell centres along the other axes);
//! each component is interpolated trilinearly from its own lattice, clamped at the box.
use super::grid::FluidGrid;
use crate::Vec3;

/// Face velocities of the three components in the fluid node's face order
/// (`i + (n₀+δ₀)(j + (n₁+δ₁)k)`, δ = 1 along the component's axis).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct FaceVelocity {
    /// Normal velocity on the x, y and z faces (the MAC layout of docs/protocol.md).
    pub u: [Vec<f64>; 3],
}

impl FaceVelocity {
    /// Velocity at point `x`.
    pub fn at(&self, grid: &FluidGrid, x: Vec3) -> Vec3 {
        Vec3::new(
            self.component(grid, 0, x),
            self.component(grid, 1, x),
            self.component(grid, 2, x),
        )
    }

    /// This field and `other` (on the same lattice, e.g. the velocity and ∇p′) at `x`,
    /// with the interpolation weights computed once per component: the same values as two
    /// calls of [`FaceVelocity::at`].
    pub fn at_with(&self, other: &FaceVelocity, grid: &FluidGrid, x: Vec3) -> (Vec3, Vec3) {
        self.at_with_lattice(other, grid, lattice(grid, x))
    }

    /// [`FaceVelocity::at_with`] at lattice coordinates `s` ([`lattice`]), for a caller
    /// that needs them for other fields too.
    pub fn at_with_lattice(
        &self,
        other: &FaceVelocity,
        grid: &FluidGrid,
        s: [f64; 3],
    ) -> (Vec3, Vec3) {
        self.at_with_stencils(other, grid, &stencils(grid, s))
    }

    /// [`FaceVelocity::at_with`] from the axis stencils of the point ([`stencils`]), which
    /// the three components and the cell-centred fields share.
    #[inline]
    pub fn at_with_stencils(
        &self,
        other: &FaceVelocity,
        grid: &FluidGrid,
        st: &[[AxisStencil; 2]; 3],
    ) -> (Vec3, Vec3) {
        let mut a_val = Vec3::zeros();
        let mut b_val = Vec3::zeros();
        for a in 0..3 {
            let mut d = grid.n;
            d[a] += 1;
            // Written out rather than `[0, 1, 2].map(..)`, which the compiler left as a
            // call per element in this loop (perf: 7 % of the DEM node on the paper box).
            let pick = [
                st[0][usize::from(a == 0)],
                st[1][usize::from(a == 1)],
                st[2][usize::from(a == 2)],
            ];
            let weights = trilinear(pick, d);
            a_val[a] = Self::weighted(&self.u[a], &weights);
            b_val[a] = Self::weighted(&other.u[a], &weights);
        }
        (a_val, b_val)
    }

    fn component(&self, g: &FluidGrid, a: usize, x: Vec3) -> f64 {
        Self::weighted(&self.u[a], &face_weights(g, a, x))
    }

    #[inline(always)]
    fn weighted(values: &[f64], weights: &[(usize, f64); 8]) -> f64 {
        weights.iter().map(|&(f, w)| w * values[f]).sum()
    }
}

/// The eight faces normal to `a` around `x` and their trilinear weights (summing to 1;
/// clamped at the box, a one-cell axis has one layer). Interpolation reads the face values
/// with these weights and the momentum source spreads a particle's force with the same
/// ones, so the two operators are adjoint: what the fluid gives a particle and what it
/// takes back are the same average.
pub fn face_weights(g: &FluidGrid, a: usize, x: Vec3) -> [(usize, f64); 8] {
    face_weights_at(g, a, lattice(g, x))
}

/// The position `x` in cell widths from the grid's origin, per axis: `(x − origin) / h`.
/// The face lattice of axis a reads it as it is along a, the cell centres as `s − 0.5`, so
/// one division per axis serves every component and the cell-centred fields (the same
/// arithmetic, in the same order, as computing it for each).
#[inline]
pub fn lattice(g: &FluidGrid, x: Vec3) -> [f64; 3] {
    [
        (x[0] - g.origin[0]) / g.h[0],
        (x[1] - g.origin[1]) / g.h[1],
        (x[2] - g.origin[2]) / g.h[2],
    ]
}

/// [`face_weights`] at lattice coordinates `s` ([`lattice`]).
pub fn face_weights_at(g: &FluidGrid, a: usize, s: [f64; 3]) -> [(usize, f64); 8] {
    let mut d = g.n;
    d[a] += 1;
    let pick = [0, 1, 2].map(|b| axis_stencil(s[b], b == a, g.n[b]));
    trilinear(pick, d)
}

/// One axis of a trilinear stencil: the lower lattice index, the weight of the upper
/// neighbour, and the step to it (0 on a one-cell axis, whose one layer takes it all).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisStencil {
    /// Lower lattice index along the axis.
    pub i0: usize,
    /// Weight of the upper neighbour (the lower one gets 1 − w).
    pub w: f64,
    /// 1, or 0 on an axis with one lattice point.
    pub step: usize,
}

/// The stencil along one axis at lattice coordinate `s` ([`lattice`]): on the face lattice
/// (`n + 1` points at `s`) or on the cell centres (`n` points at `s − ½`), clamped at the
/// outer points.
#[inline]
pub fn axis_stencil(s: f64, faces: bool, n: usize) -> AxisStencil {
    let (s, top) = if faces { (s, n) } else { (s - 0.5, n - 1) };
    if top == 0 {
        return AxisStencil {
            i0: 0,
            w: 0.0,
            step: 0,
        };
    }
    let s = s.clamp(0.0, top as f64);
    // s ≥ 0 (or NaN, which casts to 0 either way): truncation is the floor, without
    // the libm call `floor` costs on the baseline x86-64 target.
    let i0 = (s as usize).min(top - 1);
    AxisStencil {
        i0,
        w: s - i0 as f64,
        step: 1,
    }
}

/// Per axis the stencils of a point on the cell centres (`[b][0]`) and on the face lattice
/// (`[b][1]`): the component normal to a takes the faces along a and the centres across,
/// the cell-centred fields the centres along every axis, so one point's six stencils serve
/// all of them.
#[inline]
pub fn stencils(g: &FluidGrid, s: [f64; 3]) -> [[AxisStencil; 2]; 3] {
    let axis = |b: usize| {
        [
            axis_stencil(s[b], false, g.n[b]),
            axis_stencil(s[b], true, g.n[b]),
        ]
    };
    [axis(0), axis(1), axis(2)]
}

/// The eight lattice points of a stencil (in the order k, j, i, the last fastest) on a
/// lattice of dims `d`, with weights `w_i w_j w_k` (summing to 1).
#[inline]
pub fn trilinear(st: [AxisStencil; 3], d: [usize; 3]) -> [(usize, f64); 8] {
    let mut out = [(0usize, 0.0f64); 8];
    let mut n = 0;
    for (dk, wk) in [(0, 1.0 - st[2].w), (st[2].step, st[2].w)] {
        for (dj, wj) in [(0, 1.0 - st[1].w), (st[1].step, st[1].w)] {
            for (di, wi) in [(0, 1.0 - st[0].w), (st[0].step, st[0].w)] {
                let f = (st[0].i0 + di) + d[0] * ((st[1].i0 + dj) + d[1] * (st[2].i0 + dk));
                out[n] = (f, wi * wj * wk);
                n += 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_field_is_interpolated_exactly() {
        let g = FluidGrid {
            origin: Vec3::new(-0.1, 0.0, 0.2),
            h: Vec3::new(0.02, 0.03, 0.05),
            n: [6, 5, 4],
        };
        // u_a(x) = c_a + G_a · x, sampled at the face positions of component a.
        let grad = [
            Vec3::new(1.0, 2.0, -3.0),
            Vec3::new(-0.5, 0.25, 4.0),
            Vec3::new(0.1, -0.2, 0.3),
        ];
        let c = [0.3, -0.7, 1.1];
        let mut fv = FaceVelocity::default();
        for a in 0..3 {
            let mut d = g.n;
            d[a] += 1;
            let mut u = vec![0.0; d[0] * d[1] * d[2]];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let idx = [i, j, k];
                        let p = Vec3::from_fn(|b, _| {
                            g.origin[b] + (idx[b] as f64 + if b == a { 0.0 } else { 0.5 }) * g.h[b]
                        });
                        u[i + d[0] * (j + d[1] * k)] = c[a] + grad[a].dot(&p);
                    }
                }
            }
            fv.u[a] = u;
        }
        // Points well inside the lattice of every component.
        for x in [
            Vec3::new(-0.05, 0.05, 0.3),
            Vec3::new(0.0, 0.07, 0.33),
            Vec3::new(-0.03, 0.1, 0.27),
        ] {
            let v = fv.at(&g, x);
            for a in 0..3 {
                let exact = c[a] + grad[a].dot(&x);
                assert!(
                    (v[a] - exact).abs() < 1e-12,
                    "component {a} at {x:?}: {} vs {exact}",
                    v[a]
                );
            }
        }
    }
}
