//! The momentum the fluid receives from the particles, on the MAC faces (MODEL.md §3: the
//! force on the particles with the opposite sign, per unit volume). Component a of a
//! particle's fluid force is spread over the eight a-faces around its centre with the
//! trilinear weights the fluid velocity is interpolated with (`interpolate::face_weights`),
//! so the face sum equals minus the summed particle force to round-off (the exchange is
//! conservative) and distribution and interpolation are adjoint (the semi-implicit drag
//! `K u` the fluid feels is the `β u(x_p)` the particle feels).
use super::grid::FluidGrid;
use super::interpolate::face_weights;
use crate::Vec3;

/// Force per unit volume (N/m³) on every face of each component, from the fluid forces
/// `force[i]` acting on particles at `x[i]` (the fluid gets `−force`).
pub fn momentum_source(grid: &FluidGrid, x: &[Vec3], force: &[Vec3]) -> [Vec<f64>; 3] {
    let inv_vol = 1.0 / grid.cell_volume();
    let mut out: [Vec<f64>; 3] = [0, 1, 2].map(|a| {
        let mut d = grid.n;
        d[a] += 1;
        vec![0.0; d[0] * d[1] * d[2]]
    });
    for (xi, fi) in x.iter().zip(force) {
        for (a, comp) in out.iter_mut().enumerate() {
            let share = -fi[a] * inv_vol;
            for (f, w) in face_weights(grid, a, *xi) {
                comp[f] += w * share;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_fluid_receives_exactly_minus_the_force_on_the_particles() {
        let g = FluidGrid {
            origin: Vec3::zeros(),
            h: Vec3::new(0.01, 0.02, 0.01),
            n: [8, 4, 12],
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let x: Vec<Vec3> = (0..500)
            .map(|_| {
                Vec3::new(
                    rng.gen_range(-0.01..0.09),
                    rng.gen_range(0.0..0.08),
                    rng.gen_range(0.0..0.12),
                )
            })
            .collect();
        let f: Vec<Vec3> = (0..500)
            .map(|_| {
                Vec3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(0.0..2.0),
                ) * 1e-4
            })
            .collect();
        let src = momentum_source(&g, &x, &f);
        let total: Vec3 = f.iter().sum();
        for a in 0..3 {
            let sum: f64 = src[a].iter().sum::<f64>() * g.cell_volume();
            assert!(
                (sum + total[a]).abs() <= 1e-12 * total[a].abs().max(1e-6),
                "component {a}: {sum} vs {}",
                -total[a]
            );
        }
    }
}
