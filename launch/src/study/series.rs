//! Reading a run's outputs back for the studies: CSV columns by name and the particle
//! centres of a VTU frame (the ASCII layout `dem-node/src/output/vtu.rs` writes).
use std::path::Path;

/// A CSV file as named numeric columns.
#[derive(Debug, Clone)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows of values.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Read `path`; every cell must be a number.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| format!("{}: empty", path.display()))?
            .split(',')
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (n, l) in lines.enumerate() {
            let row: Result<Vec<f64>, _> = l.split(',').map(str::parse::<f64>).collect();
            let row = row.map_err(|e| format!("{}:{}: {e}", path.display(), n + 2))?;
            if row.len() != header.len() {
                return Err(format!(
                    "{}:{}: {} values for {} columns",
                    path.display(),
                    n + 2,
                    row.len(),
                    header.len()
                ));
            }
            rows.push(row);
        }
        Ok(Table { header, rows })
    }

    /// The column called `name`.
    pub fn col(&self, name: &str) -> Result<Vec<f64>, String> {
        let k = self
            .header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| format!("no column {name:?} (have {})", self.header.join(",")))?;
        Ok(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// Particle centres of one `particles_NNNNN.vtu` frame.
pub fn vtu_points(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let start = text
        .find("<Points>")
        .and_then(|p| text[p..].find("format=\"ascii\">").map(|q| p + q + 15))
        .ok_or_else(|| format!("{}: no ASCII <Points> array", path.display()))?;
    let end = text[start..]
        .find("</DataArray>")
        .map(|q| start + q)
        .ok_or_else(|| format!("{}: <Points> not closed", path.display()))?;
    let nums: Result<Vec<f64>, _> = text[start..end]
        .split_whitespace()
        .map(str::parse::<f64>)
        .collect();
    let nums = nums.map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(nums.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Linear interpolation of `y(x)` at `x0` on samples with increasing `x` (None outside).
pub fn interpolate(x: &[f64], y: &[f64], x0: f64) -> Option<f64> {
    let k = x.windows(2).position(|w| w[0] <= x0 && x0 <= w[1])?;
    let (x1, x2, y1, y2) = (x[k], x[k + 1], y[k], y[k + 1]);
    Some(if x2 > x1 {
        y1 + (y2 - y1) * (x0 - x1) / (x2 - x1)
    } else {
        y1
    })
}

/// Least-squares slope of `y` against `x`.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    linear_fit(x, y).0
}

/// Least-squares line `y = a x + b` through the points: `(a, b, R²)`.
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len().min(y.len()) as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    let a = sxy / sxx;
    (a, my - a * mx, sxy * sxy / (sxx * syy))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_written_by_the_dem_node_read_back() {
        let mut p = dem_node::particles::Particles::default();
        for k in 0..3 {
            p.push(dem_node::particles::NewParticle {
                x: dem_node::Vec3::new(0.1 * k as f64, -0.25, 1.5e-3 * k as f64),
                v: dem_node::Vec3::zeros(),
                omega: dem_node::Vec3::zeros(),
                radius: 1e-3,
                density: 2500.0,
                material: 0,
                set: 0,
            });
        }
        let dir = std::env::temp_dir().join(format!("plunge-vtu-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("f.vtu");
        std::fs::write(&path, dem_node::output::vtu::frame_xml(&p)).expect("write");
        let pts = vtu_points(&path).expect("read");
        assert_eq!(pts.len(), 3);
        for (k, x) in pts.iter().enumerate() {
            assert!((x[0] - 0.1 * k as f64).abs() < 1e-12 && x[1] == -0.25);
            assert!((x[2] - 1.5e-3 * k as f64).abs() < 1e-15);
        }
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn interpolation_and_slope_of_a_line() {
        let x = [0.0, 1.0, 3.0];
        let y = [1.0, 3.0, 7.0];
        assert_eq!(interpolate(&x, &y, 2.0), Some(5.0));
        assert_eq!(interpolate(&x, &y, 4.0), None);
        assert!((slope(&x, &y) - 2.0).abs() < 1e-12);
    }
}
