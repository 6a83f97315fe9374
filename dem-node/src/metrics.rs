//! Cloud metrics over time (definitions in `docs/metrics.md`).
//!
//! Depths are measured downwards from a reference height `z_ref` (the initial top of the
//! particles, or the water surface in coupled scenes). Extents use the 1st and 99th
//! percentiles so that a few stray beads do not set the cloud size.
use crate::particles::Particles;

/// Metrics of the cloud at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CloudMetrics {
    /// `z_ref − z₀₁`, z₀₁ the 1st percentile of particle centre heights (m).
    pub front_depth: f64,
    /// `z_ref − mean z` (m).
    pub centroid_depth: f64,
    /// Mean downward velocity `−mean v_z` (m/s).
    pub settling_speed: f64,
    /// Horizontal extents `x₉₉ − x₀₁` and `y₉₉ − y₀₁` (m).
    pub spread_x: f64,
    /// Spread across y: max − min of the particle centres (m).
    pub spread_y: f64,
    /// Standard deviations of x and y (m).
    pub std_x: f64,
    /// Standard deviation of the particle centres across y (m).
    pub std_y: f64,
    /// Plan-view diagonal/side extent ratio: mean percentile extent along the two
    /// diagonals over the mean along x and y. 1.24 for a uniformly filled square (√2 for
    /// its hull; the percentiles trim the sparse corners), 1 for a disc.
    pub roundness_diagonal: f64,
    /// Second-moment anisotropy √(λ_max/λ_min) of the plan-view covariance (1 = isotropic).
    pub anisotropy: f64,
    /// Largest fluid speed at a cell centre of the last fluid frame (m/s; 0 when dry).
    pub peak_fluid_speed: f64,
}

/// Length scales of the normalised columns: the paper's figure 5 plots the spread over the
/// bead diameter `D` against the depth over the container width `B₀`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudScales {
    /// Bead diameter D (m).
    pub diameter: f64,
    /// Container width B₀ (m).
    pub container_width: f64,
}

fn extent(values: &mut [f64]) -> f64 {
    let n = values.len();
    if n < 2 {
        return 0.0;
    }
    let lo_i = (0.01 * (n - 1) as f64).round() as usize;
    let hi_i = (0.99 * (n - 1) as f64).round() as usize;
    let lo = *values.select_nth_unstable_by(lo_i, f64::total_cmp).1;
    let hi = *values.select_nth_unstable_by(hi_i, f64::total_cmp).1;
    hi - lo
}

impl CloudMetrics {
    /// Metrics of all particles.
    pub fn of(p: &Particles, z_ref: f64) -> Self {
        let n = p.len();
        if n == 0 {
            return CloudMetrics::default();
        }
        let nf = n as f64;
        let mean = |f: &dyn Fn(usize) -> f64| (0..n).map(f).sum::<f64>() / nf;
        let mx = mean(&|i| p.x[i].x);
        let my = mean(&|i| p.x[i].y);
        let mz = mean(&|i| p.x[i].z);
        let sxx = mean(&|i| (p.x[i].x - mx).powi(2));
        let syy = mean(&|i| (p.x[i].y - my).powi(2));
        let sxy = mean(&|i| (p.x[i].x - mx) * (p.x[i].y - my));
        let tr = sxx + syy;
        let disc = ((sxx - syy).powi(2) / 4.0 + sxy * sxy).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
        let mut zs: Vec<f64> = p.x.iter().map(|x| x.z).collect();
        let k = (0.01 * (n - 1) as f64).round() as usize;
        let z01 = *zs.select_nth_unstable_by(k, f64::total_cmp).1;
        let mut xs: Vec<f64> = p.x.iter().map(|x| x.x).collect();
        let mut ys: Vec<f64> = p.x.iter().map(|x| x.y).collect();
        let s2 = std::f64::consts::FRAC_1_SQRT_2;
        let mut d1: Vec<f64> = p.x.iter().map(|x| (x.x + x.y) * s2).collect();
        let mut d2: Vec<f64> = p.x.iter().map(|x| (x.x - x.y) * s2).collect();
        let (ex, ey) = (extent(&mut xs), extent(&mut ys));
        let (e1, e2) = (extent(&mut d1), extent(&mut d2));
        let side = 0.5 * (ex + ey);
        CloudMetrics {
            front_depth: z_ref - z01,
            centroid_depth: z_ref - mz,
            settling_speed: -mean(&|i| p.v[i].z),
            spread_x: ex,
            spread_y: ey,
            std_x: sxx.sqrt(),
            std_y: syy.sqrt(),
            roundness_diagonal: if side > 0.0 {
                0.5 * (e1 + e2) / side
            } else {
                1.0
            },
            anisotropy: if l2 > 0.0 {
                (l1 / l2).sqrt()
            } else {
                f64::INFINITY
            },
            peak_fluid_speed: 0.0,
        }
    }

    /// CSV header matching [`CloudMetrics::csv_row`].
    pub const CSV_HEADER: &'static str = "t,front_depth,centroid_depth,settling_speed,spread_x,spread_y,std_x,std_y,roundness_diagonal,anisotropy,peak_fluid_speed,spread_x_over_d,spread_y_over_d,front_depth_over_b0,centroid_depth_over_b0";

    /// One CSV row; the last four columns are normalised by `scales`.
    pub fn csv_row(&self, t: f64, scales: &CloudScales) -> String {
        let (d, b0) = (scales.diameter, scales.container_width);
        format!(
            "{t:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
            self.front_depth,
            self.centroid_depth,
            self.settling_speed,
            self.spread_x,
            self.spread_y,
            self.std_x,
            self.std_y,
            self.roundness_diagonal,
            self.anisotropy,
            self.peak_fluid_speed,
            self.spread_x / d,
            self.spread_y / d,
            self.front_depth / b0,
            self.centroid_depth / b0
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NewParticle;
    use crate::Vec3;

    fn cloud(points: impl Iterator<Item = (f64, f64)>) -> Particles {
        let mut p = Particles::default();
        for (x, y) in points {
            p.push(NewParticle {
                x: Vec3::new(x, y, 0.0),
                v: Vec3::new(0.0, 0.0, -0.1),
                omega: Vec3::zeros(),
                radius: 1e-3,
                density: 2500.0,
                material: 0,
                set: 0,
            });
        }
        p
    }

    #[test]
    fn a_square_footprint_has_diagonal_ratio_1_24_and_a_disc_one() {
        let n = 101;
        let grid = (0..n * n).map(|k| ((k % n) as f64 / 100.0, (k / n) as f64 / 100.0));
        let sq = CloudMetrics::of(&cloud(grid), 0.0);
        // Uniform square of side L: axis extent (1st–99th percentile) 0.98 L; along a
        // diagonal x + y is triangular on [0, 2L], its 1 % tail ends at √0.02 L, so the
        // extent is (2 − 2√0.02) L / √2 = 1.2142 L: ratio 1.239 (the hull would give √2).
        let expected = (2.0 - 2.0 * 0.02f64.sqrt()) / 2f64.sqrt() / 0.98;
        assert!((sq.roundness_diagonal - expected).abs() < 0.02, "{sq:?}");
        assert!((sq.anisotropy - 1.0).abs() < 1e-9);
        // Uniform disc (rings of equal area density).
        let mut pts = Vec::new();
        for r in 1..60 {
            let m = 6 * r;
            for a in 0..m {
                let t = a as f64 / m as f64 * std::f64::consts::TAU;
                pts.push((r as f64 * t.cos(), r as f64 * t.sin()));
            }
        }
        let disc = CloudMetrics::of(&cloud(pts.into_iter()), 0.0);
        assert!((disc.roundness_diagonal - 1.0).abs() < 0.02, "{disc:?}");
        assert!((disc.settling_speed - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_normalised_columns_divide_by_d_and_b0() {
        let pts = (0..400).map(|k| ((k % 20) as f64 * 1e-3, (k / 20) as f64 * 2e-3));
        let m = CloudMetrics::of(&cloud(pts), 0.05);
        let scales = CloudScales {
            diameter: 3e-3,
            container_width: 0.03,
        };
        let row: Vec<f64> = m
            .csv_row(0.5, &scales)
            .split(',')
            .map(|v| v.parse().expect("number"))
            .collect();
        let col = |name: &str| {
            let k = CloudMetrics::CSV_HEADER
                .split(',')
                .position(|h| h == name)
                .expect(name);
            row[k]
        };
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(col("spread_x_over_d"), m.spread_x / 3e-3) < 1e-9);
        assert!(rel(col("spread_y_over_d"), m.spread_y / 3e-3) < 1e-9);
        assert!(rel(col("front_depth_over_b0"), 0.05 / 0.03) < 1e-9);
        assert!(rel(col("centroid_depth_over_b0"), 0.05 / 0.03) < 1e-9);
        assert_eq!(row.len(), CloudMetrics::CSV_HEADER.split(',').count());
    }

    #[test]
    fn an_elongated_cloud_is_anisotropic() {
        let pts = (0..2000).map(|k| ((k % 100) as f64 * 3.0, (k / 100) as f64));
        let m = CloudMetrics::of(&cloud(pts), 0.0);
        // x = 3·(0…99), y = 0…19 uniform: std ratio 3 √((100² − 1)/(20² − 1)) = 15.018.
        let expected = 3.0 * (9999.0f64 / 399.0).sqrt();
        assert!((m.anisotropy - expected).abs() < 1e-9, "{m:?}");
    }
}
