//! The study's `report.md`: the figures and the trend table.

use super::trends::{
    dry_check, frames, murota_check, nearest_frame, summarise, trends, window, Trend,
};
use super::{PaperStudy, SCENES, WATER_DEPTH};
use crate::study::plot::{line_chart, line_charts, plan_views, Line, Panel};
use crate::study::series::{vtu_points, Table};
use std::fmt::Write as _;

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
