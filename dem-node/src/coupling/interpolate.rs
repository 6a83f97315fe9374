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
        let mut a_val = Vec3::zeros();
        let mut b_val = Vec3::zeros();
        for a in 0..3 {
            let weights = face_weights_at(grid, a, s);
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
    [0, 1, 2].map(|b| (x[b] - g.origin[b]) / g.h[b])
}

/// [`face_weights`] at lattice coordinates `s` ([`lattice`]).
pub fn face_weights_at(g: &FluidGrid, a: usize, s: [f64; 3]) -> [(usize, f64); 8] {
    let mut d = g.n;
    d[a] += 1;
    // Lattice coordinate along each axis: faces along a, centres elsewhere.
    let mut base = [0usize; 3];
    let mut w = [0.0; 3];
    for b in 0..3 {
        let s = s[b] - if b == a { 0.0 } else { 0.5 };
        let top = d[b] - 1;
        if top == 0 {
            continue;
        }
        let s = s.clamp(0.0, top as f64);
        // s ≥ 0 (or NaN, which casts to 0 either way): truncation is the floor, without
        // the libm call `floor` costs on the baseline x86-64 target.
        let i0 = (s as usize).min(top - 1);
        base[b] = i0;
        w[b] = s - i0 as f64;
    }
    let step = |b: usize| usize::from(d[b] > 1);
    let mut out = [(0usize, 0.0f64); 8];
    let mut n = 0;
    for (dk, wk) in [(0, 1.0 - w[2]), (step(2), w[2])] {
        for (dj, wj) in [(0, 1.0 - w[1]), (step(1), w[1])] {
            for (di, wi) in [(0, 1.0 - w[0]), (step(0), w[0])] {
                let f = (base[0] + di) + d[0] * ((base[1] + dj) + d[1] * (base[2] + dk));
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
