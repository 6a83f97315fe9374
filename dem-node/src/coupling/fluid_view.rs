//! What the particles last saw of the fluid, for the run's outputs: the peak induced speed
//! (a `metrics.csv` column) and the horizontal plane of cell centres at the cloud's lowest
//! point (`plan_flow.csv`, the flow vectors of the paper's figure 6).
use super::fluid_forces::FrozenFluid;
use crate::Vec3;

/// Cell centres of a frozen grid fluid with the velocity there (trilinear from the faces:
/// the mean of the two faces along each axis). Empty for a uniform fluid.
fn centres(fluid: &FrozenFluid, layer: Option<usize>) -> Vec<(Vec3, Vec3)> {
    let FrozenFluid::Grid { grid, velocity, .. } = fluid else {
        return Vec::new();
    };
    let [nx, ny, nz] = grid.n;
    let ks: Vec<usize> = match layer {
        Some(k) => vec![k.min(nz - 1)],
        None => (0..nz).collect(),
    };
    let mut out = Vec::with_capacity(nx * ny * ks.len());
    for k in ks {
        for j in 0..ny {
            for i in 0..nx {
                let x = grid.origin
                    + Vec3::new(
                        (i as f64 + 0.5) * grid.h.x,
                        (j as f64 + 0.5) * grid.h.y,
                        (k as f64 + 0.5) * grid.h.z,
                    );
                out.push((x, velocity.at(grid, x)));
            }
        }
    }
    out
}

/// Largest speed at a cell centre (0 for a uniform fluid at rest).
pub fn peak_speed(fluid: &FrozenFluid) -> f64 {
    match fluid {
        FrozenFluid::Uniform { velocity, .. } => velocity.norm(),
        FrozenFluid::Grid { .. } => centres(fluid, None)
            .iter()
            .map(|(_, u)| u.norm())
            .fold(0.0, f64::max),
    }
}

/// The layer of cell centres holding height `z`, with their velocities.
pub fn plane_at(fluid: &FrozenFluid, z: f64) -> Vec<(Vec3, Vec3)> {
    let FrozenFluid::Grid { grid, .. } = fluid else {
        return Vec::new();
    };
    let k = ((z - grid.origin.z) / grid.h.z).floor().max(0.0) as usize;
    centres(fluid, Some(k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::interpolate::FaceVelocity;
    use crate::coupling::FluidGrid;

    #[test]
    fn a_solid_rotation_peaks_at_the_outer_cell_centres() {
        // u = Ω × (x − c) about the vertical axis through the box centre, on the faces.
        let grid = FluidGrid {
            origin: Vec3::zeros(),
            h: Vec3::new(0.1, 0.1, 0.1),
            n: [4, 4, 2],
        };
        let c = Vec3::new(0.2, 0.2, 0.0);
        let omega = 2.0;
        let [nx, ny, nz] = grid.n;
        let mut u = [
            vec![0.0; (nx + 1) * ny * nz],
            vec![0.0; nx * (ny + 1) * nz],
            vec![0.0; nx * ny * (nz + 1)],
        ];
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..=nx {
                    let y = (j as f64 + 0.5) * 0.1;
                    u[0][i + (nx + 1) * (j + ny * k)] = -omega * (y - c.y);
                }
            }
            for j in 0..=ny {
                for i in 0..nx {
                    let x = (i as f64 + 0.5) * 0.1;
                    u[1][i + nx * (j + (ny + 1) * k)] = omega * (x - c.x);
                }
            }
        }
        let fluid = FrozenFluid::Grid {
            grid,
            velocity: FaceVelocity { u },
            void_fraction: vec![1.0; grid.cells()],
            own_solid: None,
            pressure_gradient: None,
        };
        // Corner cell centres are (0.15, 0.15) from the axis: |u| = Ω · 0.15 √2.
        let expected = omega * 0.15 * 2f64.sqrt();
        assert!((peak_speed(&fluid) - expected).abs() < 1e-12);
        let plane = plane_at(&fluid, 0.15);
        assert_eq!(plane.len(), nx * ny);
        assert!(plane.iter().all(|(x, _)| (x.z - 0.15).abs() < 1e-12));
        for (x, v) in plane {
            let r = x - c;
            assert!((v.x + omega * r.y).abs() < 1e-12 && (v.y - omega * r.x).abs() < 1e-12);
        }
    }
}
