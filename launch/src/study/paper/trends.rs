//! The paper's trends judged from the runs' metrics (MODEL.md §4): the cloud summaries,
//! the five trends with their numbers, the Murota side view and the dry check.

use super::WATER_DEPTH;
use crate::study::series::{interpolate, slope, vtu_points, Table};
use std::path::{Path, PathBuf};

/// One trend of MODEL.md §4 and what the runs say about it.
#[derive(Debug, Clone)]
pub struct Trend {
    /// Trend id (1a … D).
    pub id: &'static str,
    /// What the paper says.
    pub statement: &'static str,
    /// Whether our runs show it.
    pub holds: bool,
    /// The numbers behind the verdict.
    pub numbers: String,
}

/// Per-run summary numbers.
#[derive(Debug, Clone)]
pub struct CloudSummary {
    /// Centroid descent over the valid window divided by its duration (m/s).
    pub mean_speed: f64,
    /// Least-squares d(spread_x)/d(centroid depth) over the valid window.
    pub spread_rate: f64,
    /// Largest peak induced fluid speed over the run (m/s).
    pub peak_fluid_speed: f64,
}

/// The valid window of a metrics table: rows after t = 0.05 s (the opening) whose front is
/// above 80 % of the water depth.
pub(super) fn window(m: &Table) -> Result<Vec<usize>, String> {
    let t = m.col("t")?;
    let front = m.col("front_depth")?;
    Ok((0..t.len())
        .filter(|&k| t[k] >= 0.05 && front[k] <= 0.8 * WATER_DEPTH)
        .collect())
}

/// Mean speed, spread rate and peak fluid speed of one run.
pub fn summarise(m: &Table) -> Result<CloudSummary, String> {
    let rows = window(m)?;
    if rows.len() < 3 {
        return Err(
            "fewer than 3 frames in the valid window (front above 80 % of the depth)".into(),
        );
    }
    let t = m.col("t")?;
    let c = m.col("centroid_depth")?;
    let s = m.col("spread_x")?;
    let (a, b) = (rows[0], rows[rows.len() - 1]);
    let pick = |v: &[f64]| rows.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    Ok(CloudSummary {
        mean_speed: (c[b] - c[a]) / (t[b] - t[a]),
        spread_rate: slope(&pick(&c), &pick(&s)),
        peak_fluid_speed: m
            .col("peak_fluid_speed")?
            .iter()
            .fold(0.0, |x, &y| x.max(y)),
    })
}

pub(super) fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-30)
}

/// The five trends of MODEL.md §4 from the runs' metrics (keyed by scene name).
pub fn trends(metrics: &dyn Fn(&str) -> Result<Table, String>) -> Result<Vec<Trend>, String> {
    let sum = |n: &str| {
        metrics(n)
            .and_then(|m| summarise(&m))
            .map_err(|e| format!("{n}: {e}"))
    };
    let mut out = Vec::new();

    // 1. Quasi-2D vs 3D: spread/D at the deepest common front depth/B0; induced flow.
    let q = metrics("quasi2d_box30_3mm")?;
    let d3 = metrics("box30_v16.2")?;
    let last_common = |m: &Table| -> Result<f64, String> {
        let f = m.col("front_depth_over_b0")?;
        Ok(window(m)?.iter().map(|&k| f[k]).fold(0.0, f64::max))
    };
    let z = last_common(&q)?.min(last_common(&d3)?);
    let at = |m: &Table| -> Result<f64, String> {
        interpolate(
            &m.col("front_depth_over_b0")?,
            &m.col("spread_x_over_d")?,
            z,
        )
        .ok_or_else(|| format!("no spread at depth/B0 = {z}"))
    };
    let (sq, s3) = (at(&q)?, at(&d3)?);
    let (fq, f3) = (
        sum("quasi2d_box30_3mm")?.peak_fluid_speed,
        sum("box30_v16.2")?.peak_fluid_speed,
    );
    out.push(Trend {
        id: "1a",
        statement: "3D spreads less than quasi-2D",
        holds: s3 < sq,
        numbers: format!("spread/D at front depth/B0 = {z:.2}: 3D {s3:.2} vs quasi-2D {sq:.2}"),
    });
    out.push(Trend {
        id: "1b",
        statement: "the induced flow is weaker in 3D than in quasi-2D",
        holds: f3 < fq,
        numbers: format!("peak induced speed 3D {f3:.3} vs quasi-2D {fq:.3} m/s"),
    });

    // 2. Square footprint turns round.
    let r = d3.col("roundness_diagonal")?;
    let w = window(&d3)?;
    let (r0, r1) = (r[0], w.last().map_or(r[r.len() - 1], |&k| r[k]));
    out.push(Trend {
        id: "2",
        statement: "the 3 x 3 cm box's square footprint turns round (diagonal/side extent falls to <= 1.15)",
        holds: r0 > 1.18 && r1 <= 1.15,
        numbers: format!("diagonal/side extent {r0:.3} at release, {r1:.3} at the deepest valid frame"),
    });

    // 3. More volume per area: faster and wider.
    let v: Vec<CloudSummary> = ["open18_v5.8", "open18_v11.6", "open18_v17.5"]
        .iter()
        .map(|n| sum(n))
        .collect::<Result<_, _>>()?;
    out.push(Trend {
        id: "3",
        statement: "on the 1.8 cm opening, more volume per area sinks faster and spreads wider",
        holds: v[0].mean_speed < v[1].mean_speed
            && v[1].mean_speed < v[2].mean_speed
            && v[0].spread_rate < v[1].spread_rate
            && v[1].spread_rate < v[2].spread_rate,
        numbers: format!(
            "V0 = 5.8 / 11.6 / 17.5 cm³: mean speed {:.3} / {:.3} / {:.3} m/s, spread rate {:.3} / {:.3} / {:.3}",
            v[0].mean_speed, v[1].mean_speed, v[2].mean_speed, v[0].spread_rate, v[1].spread_rate, v[2].spread_rate
        ),
    });

    // 4. Same volume per area on a larger opening: little change (within 15 %).
    let big = sum("box30_v16.2")?;
    let (dw, ds) = (
        rel(big.mean_speed, v[0].mean_speed),
        rel(big.spread_rate, v[0].spread_rate),
    );
    out.push(Trend {
        id: "4",
        statement: "the same volume per area (1.8 cm) on a larger opening changes the mean speed and spread rate little (< 15 %)",
        holds: dw < 0.15 && ds < 0.15,
        numbers: format!(
            "1.8 cm opening (5.8 cm³) vs 3.0 cm box (16.2 cm³): mean speed {:.3} vs {:.3} m/s ({:.1} %), spread rate {:.3} vs {:.3} ({:.1} %)",
            v[0].mean_speed, big.mean_speed, 100.0 * dw, v[0].spread_rate, big.spread_rate, 100.0 * ds
        ),
    });

    // 5. 2 mm vs 3 mm.
    let small = sum("box30_v16.2_d2mm")?;
    out.push(Trend {
        id: "5a",
        statement:
            "2 mm beads sink faster on average than 3 mm beads (same volume and volume per area)",
        holds: small.mean_speed > big.mean_speed,
        numbers: format!(
            "mean speed 2 mm {:.3} vs 3 mm {:.3} m/s",
            small.mean_speed, big.mean_speed
        ),
    });
    out.push(Trend {
        id: "5b",
        statement: "2 mm beads spread wider than 3 mm beads",
        holds: small.spread_rate > big.spread_rate,
        numbers: format!(
            "spread rate 2 mm {:.3} vs 3 mm {:.3}",
            small.spread_rate, big.spread_rate
        ),
    });
    out.push(Trend {
        id: "5c",
        statement: "2 mm beads drive faster surrounding flow than 3 mm beads",
        holds: small.peak_fluid_speed > big.peak_fluid_speed,
        numbers: format!(
            "peak induced speed 2 mm {:.3} vs 3 mm {:.3} m/s",
            small.peak_fluid_speed, big.peak_fluid_speed
        ),
    });
    Ok(out)
}

/// Frame files of a run's DEM output with their times (from particles.pvd).
pub(super) fn frames(dem: &Path) -> Result<Vec<(f64, PathBuf)>, String> {
    let pvd = dem.join("particles.pvd");
    let text = std::fs::read_to_string(&pvd).map_err(|e| format!("{}: {e}", pvd.display()))?;
    let mut out = Vec::new();
    for l in text.lines().filter(|l| l.contains("<DataSet")) {
        let attr = |name: &str| {
            l.split(&format!("{name}=\""))
                .nth(1)
                .and_then(|r| r.split('"').next())
        };
        if let (Some(t), Some(f)) = (attr("timestep"), attr("file")) {
            let t: f64 = t.parse().map_err(|e| format!("{}: {e}", pvd.display()))?;
            out.push((t, dem.join(f)));
        }
    }
    Ok(out)
}

pub(super) fn nearest_frame(frames: &[(f64, PathBuf)], t: f64) -> Option<&(f64, PathBuf)> {
    frames
        .iter()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
}

/// The Murota check: at 0.6 s the cloud is convex downward (its middle third lower than its
/// outer thirds) and the fluid beside it rises while it sinks under it (a circulation).
pub(super) fn murota_check(dir: &Path, t_check: f64) -> Result<(Trend, Vec<(f64, f64)>), String> {
    let dem = dir.join("dem");
    let fr = frames(&dem)?;
    let (t, file) = nearest_frame(&fr, t_check).ok_or("no frames")?;
    let pts = vtu_points(file)?;
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let mut xs: Vec<f64> = pts.iter().map(|p| (p[0] - mx).abs()).collect();
    xs.sort_by(f64::total_cmp);
    let half = xs[(0.98 * (xs.len() - 1) as f64) as usize];
    let median = |mut v: Vec<f64>| -> f64 {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            f64::NAN
        } else {
            v[v.len() / 2]
        }
    };
    let mid = median(
        pts.iter()
            .filter(|p| (p[0] - mx).abs() < half / 3.0)
            .map(|p| p[2])
            .collect(),
    );
    let outer = median(
        pts.iter()
            .filter(|p| (p[0] - mx).abs() > 2.0 * half / 3.0)
            .map(|p| p[2])
            .collect(),
    );
    let plan = Table::read(&dem.join("plan_flow.csv"))?;
    let (pt, px, puz) = (plan.col("t")?, plan.col("x")?, plan.col("uz")?);
    let tp = pt
        .iter()
        .copied()
        .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
        .ok_or("plan_flow.csv is empty")?;
    let row: Vec<(f64, f64)> = (0..pt.len())
        .filter(|&k| pt[k] == tp)
        .map(|k| (px[k] - mx, puz[k]))
        .collect();
    let under = row
        .iter()
        .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        .map_or(f64::NAN, |r| r.1);
    let beside = row
        .iter()
        .filter(|r| r.0.abs() > half)
        .map(|r| r.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let side: Vec<(f64, f64)> = pts.iter().map(|p| (100.0 * p[0], 100.0 * p[2])).collect();
    Ok((
        Trend {
            id: "M",
            statement: "Murota (quasi-2D, 3.38 mm): at 0.6 s the cloud is convex downward with a circulation beside it",
            holds: mid < outer && under < 0.0 && beside > 0.0,
            numbers: format!(
                "t = {t:.2} s: median height of the middle third {:.2} cm vs outer thirds {:.2} cm; at the front plane u_z = {under:.3} m/s under the cloud, up to {beside:.3} m/s beside it",
                100.0 * mid,
                100.0 * outer
            ),
        },
        side,
    ))
}

/// The dry dump against free fall: the centre of mass of a cloud in air falls as g t²/2
/// until the first bead lands (a check that no fluid force acts). The centre of mass, not
/// the front: the contact forces inside the cloud cancel in pairs, but a poured fill is
/// pre-compressed under its own weight, and when the container opens that stored elastic
/// energy pushes the lowest beads ahead of free fall (by 5 % at 0.16 s with E = 1e7 Pa).
pub(super) fn dry_check(m: &Table) -> Result<Trend, String> {
    let t = m.col("t")?;
    let centroid = m.col("centroid_depth")?;
    let k = t
        .iter()
        .position(|&x| x >= 0.15)
        .ok_or("the dry run is shorter than 0.15 s")?;
    let fall = centroid[k] - centroid[0];
    let theory = 0.5 * 9.81 * t[k] * t[k];
    Ok(Trend {
        id: "D",
        statement: "dry dump: the centre of mass falls freely (g t²/2) until a bead lands",
        holds: rel(fall, theory) < 0.02,
        numbers: format!(
            "centre-of-mass descent at t = {:.3} s: {:.2} cm vs g t²/2 = {:.2} cm ({:.2} %)",
            t[k],
            100.0 * fall,
            100.0 * theory,
            100.0 * rel(fall, theory)
        ),
    })
}
