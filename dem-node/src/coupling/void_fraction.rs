//! Solid volume per fluid cell and the void fraction ε = 1 − V_s/V_cell (MODEL.md §3).
//!
//! Two methods, both exactly conservative (the cell volumes add up to the particle volume
//! to round-off):
//! - [`VoidFractionMethod::CentreInCell`]: a particle's whole volume goes to the cell of its
//!   centre (crude; noisy when particles are not much smaller than cells).
//! - [`VoidFractionMethod::Divided`]: the sphere is split into sub-volumes, the cubes of an
//!   m × m × m lattice over its bounding box whose centres lie inside it, each carrying
//!   V_p / (number kept), and every sub-volume goes to the cell of its centre (the "divided"
//!   approach of CFDEMcoupling, with a configurable m).
//! - [`VoidFractionMethod::Analytic`]: separable exact marginals. Along each axis the share
//!   of the sphere's volume between two cell planes is exact (spherical caps:
//!   `F(s) = (r + s)² (2r − s) / (4r³)` below the plane at `s` from the centre), and a cell
//!   receives the product of its three axis shares. The shares sum to one, so volume is
//!   conserved; the corner cells of a sphere cut by two planes are approximated by the
//!   product. Unlike the two counting methods it is smooth (C¹) in the particle position,
//!   so ∂ε/∂t has no jumps when particles cross cell faces together (the dense-bed surge of
//!   docs/hard-cases.md came from such jumps).

use super::grid::FluidGrid;
use crate::particles::Particles;
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// How particle volume is put on the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum VoidFractionMethod {
    /// Each particle's whole volume in the cell holding its centre.
    CentreInCell,
    /// The particle's volume divided among the cells it overlaps.
    Divided {
        /// Lattice points per axis over the sphere's bounding cube (≥ 2).
        #[serde(default = "default_divisions")]
        divisions: usize,
    },
    /// Exact sphere–box intersection volumes.
    Analytic,
}

/// Share of a sphere's volume below the plane at signed distance `s` from its centre.
#[inline]
fn below(s: f64, r: f64) -> f64 {
    if s <= -r {
        0.0
    } else if s >= r {
        1.0
    } else {
        (r + s) * (r + s) * (2.0 * r - s) / (4.0 * r * r * r)
    }
}

/// Cells along axis `a` that a sphere at `x` of radius `r` reaches, with its volume share
/// in each (at most 3 cells when the diameter is under a cell; points outside the grid
/// belong to the boundary cells).
fn axis_shares(grid: &FluidGrid, a: usize, x: f64, r: f64) -> ([(usize, f64); 3], usize) {
    let n = grid.n[a];
    let h = grid.h[a];
    let o = grid.origin[a];
    let cell = |z: f64| (((z - o) / h).floor().max(0.0) as usize).min(n - 1);
    let (c0, c1) = (cell(x - r), cell(x + r));
    let mut out = [(0usize, 0.0f64); 3];
    let mut len = 0;
    for c in c0..=c1.min(c0 + 2) {
        let lo = if c == 0 {
            f64::NEG_INFINITY
        } else {
            o + c as f64 * h
        };
        let hi = if c + 1 == n {
            f64::INFINITY
        } else {
            o + (c + 1) as f64 * h
        };
        let share = below(hi - x, r) - below(lo - x, r);
        if share > 0.0 {
            out[len] = (c, share);
            len += 1;
        }
    }
    (out, len)
}

fn default_divisions() -> usize {
    5
}

/// Offsets (in units of the radius) of the sub-volume centres of the divided method.
fn sub_centres(m: usize) -> Vec<Vec3> {
    let mut out = Vec::new();
    let step = 2.0 / m as f64;
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                let p = Vec3::new(
                    -1.0 + (i as f64 + 0.5) * step,
                    -1.0 + (j as f64 + 0.5) * step,
                    -1.0 + (k as f64 + 0.5) * step,
                );
                if p.norm_squared() <= 1.0 {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// Solid volume (m³) in every cell of `grid`.
pub fn solid_volume(p: &Particles, grid: &FluidGrid, method: VoidFractionMethod) -> Vec<f64> {
    let mut vs = vec![0.0; grid.cells()];
    match method {
        VoidFractionMethod::CentreInCell => {
            for i in 0..p.len() {
                vs[grid.cell_of(p.x[i])] += p.volume(i);
            }
        }
        VoidFractionMethod::Divided { divisions } => {
            let offsets = sub_centres(divisions.max(2));
            let share = 1.0 / offsets.len() as f64;
            for i in 0..p.len() {
                let v = p.volume(i) * share;
                for o in &offsets {
                    vs[grid.cell_of(p.x[i] + p.radius[i] * o)] += v;
                }
            }
        }
        VoidFractionMethod::Analytic => {
            let [nx, ny, _] = grid.n;
            for i in 0..p.len() {
                let (x, r, v) = (p.x[i], p.radius[i], p.volume(i));
                let (sx, lx) = axis_shares(grid, 0, x.x, r);
                let (sy, ly) = axis_shares(grid, 1, x.y, r);
                let (sz, lz) = axis_shares(grid, 2, x.z, r);
                for &(k, wz) in &sz[..lz] {
                    for &(j, wy) in &sy[..ly] {
                        for &(ii, wx) in &sx[..lx] {
                            vs[ii + nx * (j + ny * k)] += v * wx * wy * wz;
                        }
                    }
                }
            }
        }
    }
    vs
}

/// Void fraction per cell from the solid volumes, floored at `eps_min` (a cell cannot be
/// emptier of fluid than a dense packing allows; the floor keeps the fluid equations
/// defined). Returns ε and the solid volume removed by the floor (for the ledger).
pub fn void_fraction(solid: &[f64], grid: &FluidGrid, eps_min: f64) -> (Vec<f64>, f64) {
    let vc = grid.cell_volume();
    let mut clipped = 0.0;
    let eps = solid
        .iter()
        .map(|s| {
            let e = 1.0 - s / vc;
            if e < eps_min {
                clipped += (eps_min - e) * vc;
                eps_min
            } else {
                e
            }
        })
        .collect();
    (eps, clipped)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NewParticle;
    use rand::{Rng, SeedableRng};

    fn cloud(n: usize) -> Particles {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut p = Particles::default();
        for _ in 0..n {
            p.push(NewParticle {
                x: Vec3::new(
                    rng.gen_range(0.0..0.1),
                    rng.gen_range(0.0..0.1),
                    rng.gen_range(0.0..0.2),
                ),
                v: Vec3::zeros(),
                omega: Vec3::zeros(),
                radius: rng.gen_range(1e-3..3e-3),
                density: 2420.0,
                material: 0,
                set: 0,
            });
        }
        p
    }

    fn grid() -> FluidGrid {
        FluidGrid {
            origin: Vec3::zeros(),
            h: Vec3::new(0.01, 0.01, 0.01),
            n: [10, 10, 20],
        }
    }

    #[test]
    fn the_analytic_shares_are_the_exact_cap_volumes_and_move_smoothly() {
        // A sphere of radius 1 mm centred 0.4 mm below the plane z = 10 mm (cells of 1 cm):
        // the cap above holds π h² (3r − h)/3 with h = 0.6 mm.
        let mut p = Particles::default();
        let r = 1e-3;
        p.push(NewParticle {
            x: Vec3::new(0.055, 0.055, 0.0096),
            v: Vec3::zeros(),
            omega: Vec3::zeros(),
            radius: r,
            density: 2420.0,
            material: 0,
            set: 0,
        });
        let g = grid();
        let vs = solid_volume(&p, &g, VoidFractionMethod::Analytic);
        let h = 0.6e-3;
        let cap = std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
        let above = vs[5 + 10 * (5 + 10)];
        assert!(
            (above - cap).abs() < 1e-12 * p.volume(0),
            "{above} vs {cap}"
        );
        // Moving the sphere by 1 µm across the plane changes the cell's share by about
        // its cross-section times 1 µm: no jump.
        p.x[0].z += 1e-6;
        let moved = solid_volume(&p, &g, VoidFractionMethod::Analytic)[5 + 10 * (5 + 10)];
        let section = std::f64::consts::PI * (r * r - 0.4e-3 * 0.4e-3) * 1e-6;
        assert!(
            ((moved - above) / section - 1.0).abs() < 0.01,
            "{} vs {section}",
            moved - above
        );
    }

    #[test]
    fn both_methods_conserve_the_particle_volume_to_round_off() {
        let p = cloud(2000);
        let total: f64 = (0..p.len()).map(|i| p.volume(i)).sum();
        for method in [
            VoidFractionMethod::CentreInCell,
            VoidFractionMethod::Divided { divisions: 5 },
            VoidFractionMethod::Analytic,
        ] {
            let vs = solid_volume(&p, &grid(), method);
            let sum: f64 = vs.iter().sum();
            assert!(
                (sum - total).abs() <= 1e-12 * total,
                "{method:?}: {sum} vs {total}"
            );
        }
    }

    #[test]
    fn a_sphere_on_a_cell_corner_is_shared_equally_by_the_divided_method() {
        let mut p = Particles::default();
        p.push(NewParticle {
            x: Vec3::new(0.05, 0.05, 0.05),
            v: Vec3::zeros(),
            omega: Vec3::zeros(),
            radius: 3e-3,
            density: 2420.0,
            material: 0,
            set: 0,
        });
        let g = grid();
        let vs = solid_volume(&p, &g, VoidFractionMethod::Divided { divisions: 6 });
        let shares: Vec<f64> = vs.iter().copied().filter(|v| *v > 0.0).collect();
        assert_eq!(shares.len(), 8);
        for s in &shares {
            assert!((s / p.volume(0) - 0.125).abs() < 1e-12, "{shares:?}");
        }
        // Centre-in-cell puts all of it in one cell.
        let vs = solid_volume(&p, &g, VoidFractionMethod::CentreInCell);
        assert_eq!(vs.iter().filter(|v| **v > 0.0).count(), 1);
    }

    #[test]
    fn the_floor_reports_the_volume_it_removes() {
        let g = grid();
        let mut solid = vec![0.0; g.cells()];
        solid[3] = 0.9 * g.cell_volume();
        let (eps, clipped) = void_fraction(&solid, &g, 0.2);
        assert_eq!(eps[3], 0.2);
        assert!((eps[4] - 1.0).abs() < 1e-15);
        assert!((clipped - 0.1 * g.cell_volume()).abs() < 1e-18);
    }
}
