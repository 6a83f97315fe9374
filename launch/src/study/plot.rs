//! PNG figures of the study reports (plotters' bitmap backend; text in the embedded DejaVu
//! Sans, so a fresh machine without fonts draws the same figure).
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A named group of labelled points `(x, y, label)`.
pub type PointGroup = (String, Vec<(f64, f64, String)>);

/// One named curve.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// One plan-view panel: particle centres and flow vectors (from, to).
#[derive(Debug, Clone)]
pub struct Panel {
    /// Plot title.
    pub title: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Arrows from one point to another.
    pub arrows: Vec<((f64, f64), (f64, f64))>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // A font the crate ships is always valid; a failure would only leave text out.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: cannot draw: {e}", path.display())
}

/// A white PNG of `size` pixels at `path`, drawn by `draw`, written out.
fn png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), String> {
    register_font();
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    draw(&root).map_err(|e| err(path, e))?;
    root.present().map_err(|e| err(path, e))
}

fn bounds(pts: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in pts.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let px = 0.04 * (x1 - x0).max(1e-12);
    let py = 0.06 * (y1 - y0).max(1e-12);
    (x0 - px, x1 + px, y0 - py, y1 + py)
}

/// Curves on linear axes, with a legend.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
) -> Result<(), String> {
    png(path, (900, 600), |root| {
        draw_lines(root, title, x_label, y_label, lines)
    })
}

fn draw_lines(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
) -> Result<(), Box<dyn std::error::Error>> {
    let (x0, x1, y0, y1) = bounds(lines.iter().flat_map(|l| l.points.iter().copied()));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()?;
    for (k, l) in lines.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(2)))?
            .label(l.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    Ok(())
}

/// Several line charts side by side.
pub fn line_charts(path: &Path, charts: &[(&str, &str, &str, Vec<Line>)]) -> Result<(), String> {
    png(path, (600 * charts.len() as u32, 520), |root| {
        for (a, (title, xl, yl, lines)) in root.split_evenly((1, charts.len())).iter().zip(charts) {
            draw_lines(a, title, xl, yl, lines)?;
        }
        Ok(())
    })
}

/// Plan views side by side on a common square extent (x0, x1, y0, y1).
pub fn plan_views(
    path: &Path,
    panels: &[Panel],
    extent: (f64, f64, f64, f64),
) -> Result<(), String> {
    png(path, (380 * panels.len() as u32, 420), |root| {
        for (a, p) in root.split_evenly((1, panels.len())).iter().zip(panels) {
            draw_plan(a, p, extent)?;
        }
        Ok(())
    })
}

fn draw_plan(
    area: &DrawingArea<BitMapBackend, Shift>,
    p: &Panel,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Result<(), Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 17))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (cm)")
        .y_desc("y (cm)")
        .label_style(("sans-serif", 12))
        .draw()?;
    chart.draw_series(
        p.points
            .iter()
            .map(|&(x, y)| Circle::new((x, y), 2, COLOURS[0].filled())),
    )?;
    for &(from, to) in &p.arrows {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![from, to],
            COLOURS[1].stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(Circle::new(to, 1, COLOURS[1].filled())))?;
    }
    Ok(())
}

/// Points on log–log axes, one colour per group, each point labelled.
pub fn log_scatter(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[PointGroup],
) -> Result<(), String> {
    png(path, (1000, 650), |root| {
        draw_log_scatter(root, title, x_label, y_label, groups)
    })
}

fn draw_log_scatter(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[PointGroup],
) -> Result<(), Box<dyn std::error::Error>> {
    let all: Vec<(f64, f64)> = groups
        .iter()
        .flat_map(|(_, g)| g.iter().map(|(x, y, _)| (*x, *y)))
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = bounds(all.iter().map(|(x, y)| (x.ln(), y.ln())));
    x0 -= 0.1;
    x1 += 0.3;
    y0 -= 0.2;
    y1 += 0.2;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(
            (x0.exp()..x1.exp()).log_scale(),
            (y0.exp()..y1.exp()).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()?;
    for (k, (name, pts)) in groups.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        let pts: Vec<&(f64, f64, String)> = pts
            .iter()
            .filter(|(x, y, _)| *x > 0.0 && *y > 0.0)
            .collect();
        chart
            .draw_series(
                pts.iter()
                    .map(|(x, y, _)| Circle::new((*x, *y), 5, c.filled())),
            )?
            .label(name.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
        chart.draw_series(pts.iter().map(|(x, y, l)| {
            Text::new(
                l.clone(),
                (*x, *y),
                ("sans-serif", 13).into_font().color(&c),
            )
        }))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_is_a_png_with_drawn_pixels() {
        let dir = std::env::temp_dir().join(format!("plunge-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("c.png");
        let line = Line {
            label: "y = x²".into(),
            points: (0..20).map(|k| (k as f64, (k * k) as f64)).collect(),
        };
        line_chart(&path, "test", "x", "y", &[line]).expect("draws");
        let bytes = std::fs::read(&path).expect("png");
        assert_eq!(&bytes[1..4], b"PNG");
        // Title, labels and the curve add structure: far more than a blank 900x600 PNG.
        assert!(bytes.len() > 10_000, "{} bytes", bytes.len());
        let _ = std::fs::remove_dir_all(dir);
    }
}
