//! `plunge study paper`: the paper's scene set (`launch/scenes/paper/`, MODEL.md §4), each
//! run with the two nodes over Zenoh like any `plunge run`, then the figures (5, 6, 7, the
//! 2 mm vs 3 mm comparison, the Murota side view) and the five trends as holds / does not
//! hold with their numbers, in `report.md` and `trends.csv`.
use super::plot::{line_chart, line_charts, plan_views, Line, Panel};
use super::series::{interpolate, slope, vtu_points, Table};
use crate::nodes::NodeBinaries;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// The scenes of the study, in run order.
pub const SCENES: [&str; 8] = [
    "box30_v16.2",
    "quasi2d_box30_3mm",
    "murota_quasi2d",
    "open18_v5.8",
    "open18_v11.6",
    "open18_v17.5",
    "box30_v16.2_d2mm",
    "dry_box30_v16.2",
];

/// Water depth of the paper scenes (m): rows whose front is deeper than 80 % of it are left
/// out of speeds and spreads (the floor stops the cloud there).
const WATER_DEPTH: f64 = 0.30;

/// What the study is asked to do.
#[derive(Debug, Clone)]
pub struct PaperStudy {
    /// Folder of the paper scenes.
    pub scenes_dir: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Simulated time of each wet run (None = the scene's own, 0.8 s).
    pub duration: Option<f64>,
}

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
fn window(m: &Table) -> Result<Vec<usize>, String> {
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

fn rel(a: f64, b: f64) -> f64 {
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
fn frames(dem: &Path) -> Result<Vec<(f64, PathBuf)>, String> {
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

fn nearest_frame(frames: &[(f64, PathBuf)], t: f64) -> Option<&(f64, PathBuf)> {
    frames
        .iter()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
}

/// The Murota check: at 0.6 s the cloud is convex downward (its middle third lower than its
/// outer thirds) and the fluid beside it rises while it sinks under it (a circulation).
fn murota_check(dir: &Path, t_check: f64) -> Result<(Trend, Vec<(f64, f64)>), String> {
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
fn dry_check(m: &Table) -> Result<Trend, String> {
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

/// Write the scene to run: the shipped one, with `run.duration` replaced when asked.
fn prepare_scene(study: &PaperStudy, name: &str) -> Result<PathBuf, String> {
    let src = study.scenes_dir.join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&src).map_err(|e| format!("{}: {e}", src.display()))?;
    let Some(d) = study.duration else {
        return Ok(src);
    };
    let dry = name.starts_with("dry");
    let mut out = String::new();
    let mut in_run = false;
    for l in text.lines() {
        let t = l.trim();
        if t.starts_with('[') {
            in_run = t == "[run]";
        }
        if in_run && t.starts_with("duration") && !dry {
            let _ = writeln!(out, "duration = {d}");
        } else {
            let _ = writeln!(out, "{l}");
        }
    }
    let dir = study.out.join("scenes");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, out).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Run the study; returns the trends (also in `report.md` and `trends.csv`).
pub fn run_paper_study(
    study: &PaperStudy,
    bins: &NodeBinaries,
    stop: &Arc<AtomicBool>,
) -> Result<Vec<Trend>, String> {
    std::fs::create_dir_all(&study.out).map_err(|e| format!("{}: {e}", study.out.display()))?;
    let mut walls = Vec::new();
    let total = Instant::now();
    for (k, name) in SCENES.iter().enumerate() {
        let scene = prepare_scene(study, name)?;
        eprintln!("plunge study paper: [{}/{}] {name}", k + 1, SCENES.len());
        let wall = super::timed_run(
            &scene,
            &study.out.join(name),
            &format!("the run of {name}"),
            bins,
            stop,
        )?;
        walls.push((name.to_string(), wall));
    }
    let total = total.elapsed().as_secs_f64();
    report(study, &walls, total)
}

/// Figures, trends and the report from the runs in `study.out`.
pub fn report(
    study: &PaperStudy,
    walls: &[(String, f64)],
    total: f64,
) -> Result<Vec<Trend>, String> {
    let out = &study.out;
    let metrics = |n: &str| Table::read(&out.join(n).join("dem").join("metrics.csv"));
    let mut all = trends(&metrics)?;
    let (murota, side) = murota_check(&out.join("murota_quasi2d"), 0.6)?;
    all.push(murota);
    all.push(dry_check(&metrics("dry_box30_v16.2")?)?);

    // Figure 5: spread/D vs front depth/B0.
    let curve = |n: &str, x: &str, y: &str, sx: f64, sy: f64| -> Result<Vec<(f64, f64)>, String> {
        let m = metrics(n)?;
        let (xs, ys) = (m.col(x)?, m.col(y)?);
        Ok(window(&m)?
            .iter()
            .map(|&k| (sx * xs[k], sy * ys[k]))
            .collect())
    };
    line_chart(
        &out.join("fig5_spread.png"),
        "Figure 5: horizontal spread of the cloud (3 mm beads, B0 = 3 cm)",
        "front depth / B0",
        "spread_x / D",
        &[
            Line {
                label: "quasi-2D".into(),
                points: curve(
                    "quasi2d_box30_3mm",
                    "front_depth_over_b0",
                    "spread_x_over_d",
                    1.0,
                    1.0,
                )?,
            },
            Line {
                label: "3D".into(),
                points: curve(
                    "box30_v16.2",
                    "front_depth_over_b0",
                    "spread_x_over_d",
                    1.0,
                    1.0,
                )?,
            },
        ],
    )?;
    // Figure 6: plan views with the flow at the cloud's lowest plane.
    let dem = out.join("box30_v16.2").join("dem");
    let fr = frames(&dem)?;
    let plan = Table::read(&dem.join("plan_flow.csv"))?;
    let (pt, px, py, pux, puy) = (
        plan.col("t")?,
        plan.col("x")?,
        plan.col("y")?,
        plan.col("ux")?,
        plan.col("uy")?,
    );
    let t_end = fr.last().map_or(0.0, |f| f.0);
    let umax = pux
        .iter()
        .zip(&puy)
        .map(|(a, b)| a.hypot(*b))
        .fold(1e-9, f64::max);
    let scale = 1.5 / umax; // cm per m/s: the fastest vector is 1.5 cm long
    let mut panels = Vec::new();
    for frac in [0.1, 0.35, 0.6, 0.85] {
        let Some((t, file)) = nearest_frame(&fr, frac * t_end) else {
            continue;
        };
        let pts = vtu_points(file)?;
        let zmin = pts.iter().map(|p| p[2]).fold(f64::MAX, f64::min);
        let tp = pt
            .iter()
            .copied()
            .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
            .unwrap_or(*t);
        let arrows = (0..pt.len())
            .filter(|&k| pt[k] == tp)
            .map(|k| {
                let from = (100.0 * px[k], 100.0 * py[k]);
                (from, (from.0 + scale * pux[k], from.1 + scale * puy[k]))
            })
            .collect();
        panels.push(Panel {
            title: format!("t = {t:.2} s, depth {:.1} cm", 100.0 * (WATER_DEPTH - zmin)),
            points: pts.iter().map(|p| (100.0 * p[0], 100.0 * p[1])).collect(),
            arrows,
        });
    }
    plan_views(
        &out.join("fig6_plan_views.png"),
        &panels,
        (0.0, 18.0, 0.0, 18.0),
    )?;
    // Figure 7: settling speed vs time for the three volumes.
    let speed = |n: &str| curve(n, "t", "settling_speed", 1.0, 1.0);
    line_chart(
        &out.join("fig7_settling_speed.png"),
        "Figure 7: mean settling speed, 1.8 x 1.8 cm opening (3 mm beads)",
        "t (s)",
        "mean settling speed (m/s)",
        &[
            Line {
                label: "V0 = 5.8 cm³".into(),
                points: speed("open18_v5.8")?,
            },
            Line {
                label: "V0 = 11.6 cm³".into(),
                points: speed("open18_v11.6")?,
            },
            Line {
                label: "V0 = 17.5 cm³".into(),
                points: speed("open18_v17.5")?,
            },
            Line {
                label: "3 cm box, 16.2 cm³ (same V0/A as 5.8)".into(),
                points: speed("box30_v16.2")?,
            },
        ],
    )?;
    // 2 mm vs 3 mm.
    line_charts(
        &out.join("fig_2mm_vs_3mm.png"),
        &[
            (
                "settling speed",
                "t (s)",
                "m/s",
                vec![
                    Line {
                        label: "2 mm".into(),
                        points: speed("box30_v16.2_d2mm")?,
                    },
                    Line {
                        label: "3 mm".into(),
                        points: speed("box30_v16.2")?,
                    },
                ],
            ),
            (
                "spread",
                "centroid depth (cm)",
                "spread_x (cm)",
                vec![
                    Line {
                        label: "2 mm".into(),
                        points: curve(
                            "box30_v16.2_d2mm",
                            "centroid_depth",
                            "spread_x",
                            100.0,
                            100.0,
                        )?,
                    },
                    Line {
                        label: "3 mm".into(),
                        points: curve("box30_v16.2", "centroid_depth", "spread_x", 100.0, 100.0)?,
                    },
                ],
            ),
            (
                "peak induced fluid speed",
                "t (s)",
                "m/s",
                vec![
                    Line {
                        label: "2 mm".into(),
                        points: curve("box30_v16.2_d2mm", "t", "peak_fluid_speed", 1.0, 1.0)?,
                    },
                    Line {
                        label: "3 mm".into(),
                        points: curve("box30_v16.2", "t", "peak_fluid_speed", 1.0, 1.0)?,
                    },
                ],
            ),
        ],
    )?;
    // Murota side view.
    plan_views(
        &out.join("fig_murota_side.png"),
        &[Panel {
            title: "Murota quasi-2D, 3.38 mm, t = 0.6 s (x-z)".into(),
            points: side,
            arrows: Vec::new(),
        }],
        (5.0, 25.0, 5.0, 30.0),
    )?;

    let mut md = String::new();
    let _ = writeln!(md, "# The paper's studies (MODEL.md §4)\n");
    let _ = writeln!(
        md,
        "Generated by `plunge study paper`; scenes in `launch/scenes/paper/`{}. Each run is a real\n\
         `plunge run` (both nodes over Zenoh). Definitions of the metrics: docs/metrics.md;\n\
         the valid window of each run ends when the front passes 80 % of the 30 cm depth.\n",
        study.duration.map_or(String::new(), |d| format!(" with the wet runs cut to {d} s (reduced study)"))
    );
    let _ = writeln!(
        md,
        "## Trends\n\n| # | trend | verdict | numbers |\n|---|---|---|---|"
    );
    for t in &all {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            t.id,
            t.statement,
            if t.holds { "holds" } else { "does not hold" },
            t.numbers
        );
    }
    let _ = writeln!(md, "\n## Runs\n\n| scene | mean speed (m/s) | spread rate | peak fluid speed (m/s) | wall (s) |\n|---|---|---|---|---|");
    for name in SCENES {
        let wall = walls
            .iter()
            .find(|(n, _)| n == name)
            .map_or("—".to_string(), |(_, w)| format!("{w:.1}"));
        let s = metrics(name).and_then(|m| summarise(&m));
        match s {
            Ok(s) if !name.starts_with("dry") => {
                let _ = writeln!(
                    md,
                    "| {name} | {:.3} | {:.3} | {:.3} | {wall} |",
                    s.mean_speed, s.spread_rate, s.peak_fluid_speed
                );
            }
            _ => {
                let _ = writeln!(md, "| {name} | (dry, see D) | | | {wall} |");
            }
        }
    }
    if total > 0.0 {
        let _ = writeln!(md, "\nWhole study: {total:.0} s wall on this machine.");
    }
    let _ = writeln!(md, "\n## Figures\n");
    for (f, what) in [
        ("fig5_spread.png", "Figure 5: spread/D against front depth/B0, quasi-2D vs 3D"),
        ("fig6_plan_views.png", "Figure 6: plan views of the 3 cm box's cloud, flow vectors in the horizontal plane at its lowest point"),
        ("fig7_settling_speed.png", "Figure 7: settling speed against time for V0 = 5.8, 11.6, 17.5 cm³"),
        ("fig_2mm_vs_3mm.png", "2 mm vs 3 mm beads"),
        ("fig_murota_side.png", "Murota validation: side view at 0.6 s"),
    ] {
        let _ = writeln!(md, "### {what}\n\n![{what}]({f})\n");
    }
    let path = out.join("report.md");
    std::fs::write(&path, md).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut csv = String::from("id,holds,statement,numbers\n");
    for t in &all {
        let _ = writeln!(
            csv,
            "{},{},\"{}\",\"{}\"",
            t.id,
            t.holds,
            t.statement,
            t.numbers.replace('"', "'")
        );
    }
    let path = out.join("trends.csv");
    std::fs::write(&path, csv).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(all)
}
