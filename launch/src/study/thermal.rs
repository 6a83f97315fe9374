//! `plunge study thermal`: is a cloud of fine beads a turbulent thermal? (issue 13, item 4;
//! docs/cloud-physics.md §9).
//!
//! A turbulent thermal of buoyancy B = g′V grows linearly with the depth it has fallen,
//! `R = α (z − z₀)` (z₀ its virtual origin), and its momentum balance
//! `d/dt[(1 + k) ρ (4π/3) R³ w] = ρ B` with `w = dz/dt` gives `z ∝ t^½` and
//! `w (z − z₀) = C √B` with `C = (2 (1 + k) (4π/3) α³)^−½` (the integral model of Morton,
//! Taylor & Turner 1956 and Scorer 1957; k = 0.5, a sphere's added mass: C = 2.26 for
//! α = 0.25, as in `../shared/notes/cloud-physics.md` A1). Bush, Thurber & Blanchette (2003,
//! JFM 489:29) find that a particle cloud "evolves in a manner consistent with a classical
//! fluid thermal" until it slows to its particles' own speed w_s; their beads then move at
//! the thermal's speed plus w_s, hence the second constant `(w − w_s)(z − z₀)/√B`.
//!
//! The cloud's radius is that of the uniform sphere with the same horizontal second moment
//! as the particle centres: `R = √(5/2 (σ_x² + σ_y²))`.
//!
//! The study runs the scene (default `launch/scenes/thermal_fine_beads.toml`) on three
//! grids, and the same scene with the parcels made beads (the shipped 3 mm box: the same
//! pour and contacts, only the drag differs) as the control; `report.md`, `thermal.csv`,
//! `thermal.png`.
use super::plot::{line_charts, Line};
use super::series::{linear_fit, slope, Table};
use crate::nodes::NodeBinaries;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Centroid depths (m) of the thermal window: from three source widths of the 3 cm box
/// (the acceleration phase ends within 1–3 source widths, `../shared/notes/cloud-physics.md`
/// A2) to where the floor 9 cm below and the walls 9 cm aside begin to confine the cloud.
pub const WINDOW: (f64, f64) = (0.09, 0.21);

/// What [`fit`] found over a window of centroid depths.
#[derive(Debug, Clone)]
pub struct ThermalFit {
    /// The entrainment coefficient α = dR/dz (least squares over the window).
    pub alpha: f64,
    /// The virtual origin z₀ (m, depth where the fitted R is zero).
    pub origin: f64,
    /// Coefficient of determination of the linear fit.
    pub r_squared: f64,
    /// Largest mean settling speed of the run (m/s).
    pub peak_speed: f64,
    /// Mean settling speed at the last frame of the window (m/s).
    pub end_speed: f64,
    /// Per frame in the window: centroid depth and mean settling speed (m, m/s).
    pub speeds: Vec<(f64, f64)>,
    /// The beads' own settling speed w_s (m/s).
    pub w_s: f64,
    /// √B (m²/s).
    pub sqrt_b: f64,
}

impl ThermalFit {
    /// Frames in the window.
    pub fn frames(&self) -> usize {
        self.speeds.len()
    }

    /// The cloud's speed w (`slip = false`) or its water's, w − w_s, per frame in the window.
    fn speed(&self, w: f64, slip: bool) -> f64 {
        if slip {
            w - self.w_s
        } else {
            w
        }
    }

    /// `w (z − z₀)/√B` (`slip = false`) or `(w − w_s)(z − z₀)/√B` per frame in the window.
    pub fn constants(&self, slip: bool) -> Vec<f64> {
        self.speeds
            .iter()
            .map(|&(z, w)| self.speed(w, slip) * (z - self.origin) / self.sqrt_b)
            .collect()
    }

    /// Mean of [`ThermalFit::constants`] over the window.
    pub fn c_mean(&self, slip: bool) -> f64 {
        let c = self.constants(slip);
        c.iter().sum::<f64>() / c.len().max(1) as f64
    }

    /// Largest relative departure of the constant from its mean over the window.
    pub fn c_spread(&self, slip: bool) -> f64 {
        let m = self.c_mean(slip);
        self.constants(slip)
            .iter()
            .map(|c| (c / m - 1.0).abs())
            .fold(0.0, f64::max)
    }

    /// The exponent n of `w ∝ (z − z₀)ⁿ` over the window (least squares in logarithms), of
    /// the cloud's speed w (`slip = false`) or of its water's, w − w_s: −1 for a thermal,
    /// 0 for a swarm of beads falling at a constant speed.
    pub fn decay_exponent(&self, slip: bool) -> f64 {
        let (x, y): (Vec<f64>, Vec<f64>) = self
            .speeds
            .iter()
            .map(|&(z, w)| (z - self.origin, self.speed(w, slip)))
            .filter(|&(x, y)| x > 0.0 && y > 0.0)
            .map(|(x, y)| (x.ln(), y.ln()))
            .unzip();
        slope(&x, &y)
    }
}

/// The thermal constant C of the integral model for entrainment coefficient `alpha` and
/// added-mass coefficient `k`: `w (z − z₀) = C √B`.
pub fn thermal_constant(alpha: f64, k: f64) -> f64 {
    1.0 / (2.0 * (1.0 + k) * 4.0 / 3.0 * std::f64::consts::PI * alpha.powi(3)).sqrt()
}

/// Radius of the cloud (m) from the standard deviations of its particles' x and y.
pub fn radius(std_x: f64, std_y: f64) -> f64 {
    (2.5 * (std_x * std_x + std_y * std_y)).sqrt()
}

/// √B = √(g′ V) of `count` spheres of diameter `d` and density `rho_p` in a fluid of
/// density `rho` (m²/s).
pub fn sqrt_buoyancy(count: usize, d: f64, rho_p: f64, rho: f64) -> f64 {
    let v = count as f64 * std::f64::consts::PI / 6.0 * d.powi(3);
    (9.81 * (rho_p - rho) / rho * v).sqrt()
}

/// Fit the thermal laws to the frames of a `dem/metrics.csv` whose centroid depth lies in
/// `window`; `sqrt_b` is √B (m²/s), `w_s` the beads' own settling speed (m/s).
pub fn fit(
    metrics: &Table,
    window: (f64, f64),
    sqrt_b: f64,
    w_s: f64,
) -> Result<ThermalFit, String> {
    let (z, w) = (
        metrics.col("centroid_depth")?,
        metrics.col("settling_speed")?,
    );
    let (sx, sy) = (metrics.col("std_x")?, metrics.col("std_y")?);
    let rows: Vec<usize> = (0..z.len())
        .filter(|&k| (window.0..=window.1).contains(&z[k]))
        .collect();
    if rows.len() < 5 {
        return Err(format!(
            "only {} frames with the centroid at {}–{} m: run longer",
            rows.len(),
            window.0,
            window.1
        ));
    }
    let r: Vec<f64> = rows.iter().map(|&k| radius(sx[k], sy[k])).collect();
    let zs: Vec<f64> = rows.iter().map(|&k| z[k]).collect();
    let (alpha, intercept, r_squared) = linear_fit(&zs, &r);
    Ok(ThermalFit {
        alpha,
        origin: -intercept / alpha,
        r_squared,
        peak_speed: w.iter().copied().fold(0.0, f64::max),
        end_speed: rows.last().map_or(0.0, |&k| w[k]),
        speeds: rows.iter().map(|&k| (z[k], w[k])).collect(),
        w_s,
        sqrt_b,
    })
}

/// The physical scales of a cloud scene's first particle set.
#[derive(Debug, Clone, Copy)]
pub struct CloudScene {
    /// Diameter of the simulated spheres (m).
    pub sphere: f64,
    /// Diameter of the beads (m).
    pub bead: f64,
    /// Bead density (kg/m³).
    pub density: f64,
    /// The beads' standard-curve settling speed in the scene's fluid (m/s).
    pub w_s: f64,
    /// Fluid density (kg/m³).
    pub fluid_density: f64,
    /// Fluid kinematic viscosity (m²/s).
    pub viscosity: f64,
}

impl CloudScene {
    /// Read the scales from a scene file.
    pub fn read(scene: &Path) -> Result<Self, String> {
        use dem_node::drag::standard_curve::{clift_grace_weber_1978, terminal_speed};
        let s = dem_node::scene::LoadedScene::load(scene).map_err(|e| e.to_string())?;
        let set = s.scene.particles.first().ok_or("no particle set")?;
        let density = s
            .scene
            .materials
            .iter()
            .find(|m| m.name == set.material)
            .map(|m| m.density)
            .ok_or("no material")?;
        let fluid = s.scene.fluid.as_ref().ok_or("a dry scene: no [fluid]")?;
        let num = |k: &str| {
            fluid
                .get(k)
                .and_then(|v| v.as_float())
                .ok_or_else(|| format!("{}: [fluid].{k} is needed", scene.display()))
        };
        let (rho, nu) = (num("density")?, num("viscosity")?);
        let water = dem_node::drag::FluidProps {
            density: rho,
            viscosity: rho * nu,
        };
        let g = s.scene.domain.gravity[2].abs();
        Ok(CloudScene {
            sphere: set.simulated_diameter(),
            bead: set.diameter,
            density,
            w_s: terminal_speed(clift_grace_weber_1978, &water, set.diameter, density, g),
            fluid_density: rho,
            viscosity: nu,
        })
    }
}

/// Fall-out of a cloud against Bush, Thurber & Blanchette (2003): the depth below its source
/// at which the cloud has slowed to its beads' own speed.
#[derive(Debug, Clone, Copy)]
pub struct FallOut {
    /// The beads' Reynolds number w_s a/ν (a the bead radius), Bush's Re_p.
    pub re_p: f64,
    /// Bush's general law (Re_p 0.1–300), `Z_f/a = (11 ± 2)(√B/(w_s a))^0.83`: the
    /// central value and the band (m).
    pub bush: (f64, f64, f64),
    /// Depth below the source (m) where the cloud's mean speed, past its peak, is first
    /// within 2 % and within 5 % of w_s (`None`: not within the run).
    pub simulated: (Option<f64>, Option<f64>),
    /// The cloud's speed at the end of the run over w_s.
    pub end_over_ws: f64,
}

/// Bush's fall-out depth and the simulated one for a run's metrics.
pub fn fall_out(metrics: &Table, scales: &CloudScene, sqrt_b: f64) -> Result<FallOut, String> {
    let (z, w) = (
        metrics.col("centroid_depth")?,
        metrics.col("settling_speed")?,
    );
    let a = scales.bead / 2.0;
    let x = (sqrt_b / (scales.w_s * a)).powf(0.83) * a;
    let peak = (0..w.len())
        .max_by(|&i, &j| w[i].total_cmp(&w[j]))
        .ok_or("no frames")?;
    let below = |f: f64| {
        (peak..w.len())
            .find(|&k| w[k] <= f * scales.w_s)
            .map(|k| z[k] - z[0])
    };
    Ok(FallOut {
        re_p: scales.w_s * a / scales.viscosity,
        bush: (11.0 * x, 9.0 * x, 13.0 * x),
        simulated: (below(1.02), below(1.05)),
        end_over_ws: w.last().copied().unwrap_or(0.0) / scales.w_s,
    })
}

/// The number of particles of the first set, from a run's `dem/run.log`.
pub fn particle_count(run: &Path) -> Result<usize, String> {
    let path = run.join("dem/run.log");
    let log = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    log.lines()
        .find_map(|l| {
            l.split_once("particle set ")
                .and_then(|(_, r)| r.split_once(": "))
                .and_then(|(_, r)| r.split_whitespace().next())
                .and_then(|n| n.parse().ok())
        })
        .ok_or_else(|| format!("{}: no particle count", path.display()))
}

/// One run of the study and its fit.
#[derive(Debug, Clone)]
pub struct ThermalRun {
    /// Short name (`grid-24`, `control-3mm`…).
    pub name: String,
    /// Fluid cells.
    pub cells: [i64; 3],
    /// The scene's scales.
    pub scales: CloudScene,
    /// Particles simulated.
    pub count: usize,
    /// The fit over [`WINDOW`].
    pub fit: ThermalFit,
    /// Wall time of the run (s).
    pub wall: f64,
    /// Its metrics, for the figure.
    pub metrics: Table,
    /// Its fall-out (the run with the deep tank).
    pub fall_out: Option<FallOut>,
}

fn edit(base: &toml::Table, cells: [i64; 3], beads: bool) -> Result<toml::Table, String> {
    let mut t = base.clone();
    let fluid = t
        .get_mut("fluid")
        .and_then(|f| f.as_table_mut())
        .ok_or("the scene has no [fluid] table")?;
    fluid.insert(
        "cells".into(),
        toml::Value::Array(cells.iter().map(|&n| n.into()).collect()),
    );
    if beads {
        let set = t
            .get_mut("particles")
            .and_then(|p| p.as_array_mut())
            .and_then(|a| a.first_mut())
            .and_then(|s| s.as_table_mut())
            .ok_or("no [[particles]]")?;
        let d = set
            .get("diameter")
            .and_then(|d| d.as_float())
            .ok_or("particles[0].diameter")?;
        let l = match set.remove("coarse_grain") {
            Some(toml::Value::Integer(l)) => l as f64,
            Some(toml::Value::Float(l)) => l,
            _ => 1.0,
        };
        set.insert("diameter".into(), toml::Value::Float(d * l));
    }
    Ok(t)
}

/// Run (or, with `bins = None`, re-read) the study into `out` and write its report.
pub fn run_thermal_study(
    scene: &Path,
    fallout_scene: &Path,
    out: &Path,
    bins: Option<(&NodeBinaries, &Arc<AtomicBool>)>,
) -> Result<Vec<ThermalRun>, String> {
    let text = std::fs::read_to_string(scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    let base: toml::Table =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", scene.display()))?;
    let [nx, ny, nz] = cells_of(&base, scene)?;
    // 0.8, 1 and 1.2 times the scene's cells along each axis, and the control on its grid.
    let grid = |f: i64| [nx * f / 5, ny * f / 5, nz * f / 5];
    let variants = [
        (format!("grid-{}", nx * 4 / 5), grid(4), false),
        (format!("grid-{nx}"), grid(5), false),
        (format!("grid-{}", nx * 6 / 5), grid(6), false),
        (format!("beads-grid-{nx}"), grid(5), true),
    ];
    let mut tables = Vec::new();
    for (name, cells, beads) in variants {
        tables.push((name, cells, edit(&base, cells, beads)?, false));
    }
    let ftext = std::fs::read_to_string(fallout_scene)
        .map_err(|e| format!("{}: {e}", fallout_scene.display()))?;
    let fbase: toml::Table =
        toml::from_str(&ftext).map_err(|e| format!("{}: {e}", fallout_scene.display()))?;
    let fcells = cells_of(&fbase, fallout_scene)?;
    tables.push(("fallout".to_string(), fcells, fbase, true));
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut runs = Vec::new();
    for (name, cells, table, deep) in tables {
        let path = out.join(format!("{name}.toml"));
        let body = toml::to_string(&table).map_err(|e| e.to_string())?;
        std::fs::write(&path, format!("# plunge study thermal: {name}\n{body}"))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let dir = out.join(&name);
        let wall_file = dir.join("wall_seconds.txt");
        // A run already made from the same scene text is kept (an interrupted study goes on).
        let done = dir.join("study-scene.toml");
        let kept = std::fs::read_to_string(&done).is_ok_and(|t| t == body) && wall_file.exists();
        let wall = match bins {
            Some((bins, stop)) if !kept => {
                eprintln!(
                    "plunge study thermal: {name} ({} x {} x {} cells)",
                    cells[0], cells[1], cells[2]
                );
                let wall = super::timed_run(&path, &dir, &name, bins, stop)?;
                std::fs::write(&wall_file, format!("{wall}\n"))
                    .map_err(|e| format!("{}: {e}", wall_file.display()))?;
                std::fs::write(&done, &body).map_err(|e| format!("{}: {e}", done.display()))?;
                wall
            }
            _ => read_number(&wall_file)?,
        };
        let scales = CloudScene::read(&path)?;
        let count = particle_count(&dir)?;
        let sqrt_b = sqrt_buoyancy(count, scales.sphere, scales.density, scales.fluid_density);
        let metrics = Table::read(&dir.join("dem/metrics.csv"))?;
        let fit = fit(&metrics, WINDOW, sqrt_b, scales.w_s).map_err(|e| format!("{name}: {e}"))?;
        let fall_out = if deep {
            Some(fall_out(&metrics, &scales, sqrt_b)?)
        } else {
            None
        };
        runs.push(ThermalRun {
            fall_out,
            name,
            cells,
            scales,
            count,
            fit,
            wall,
            metrics,
        });
    }
    write_report(scene, out, &runs)?;
    Ok(runs)
}

/// `[fluid].cells` of a scene table.
fn cells_of(t: &toml::Table, path: &Path) -> Result<[i64; 3], String> {
    t.get("fluid")
        .and_then(|f| f.get("cells"))
        .and_then(|c| c.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_integer())
                .collect::<Vec<i64>>()
        })
        .and_then(|v| <[i64; 3]>::try_from(v).ok())
        .ok_or_else(|| format!("{}: [fluid].cells must be three integers", path.display()))
}

fn read_number(path: &Path) -> Result<f64, String> {
    std::fs::read_to_string(path)
        .map_err(|e| format!("{}: {e} (run the study first)", path.display()))?
        .trim()
        .parse()
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// One line of the table per run.
pub fn table_line(r: &ThermalRun) -> String {
    let f = &r.fit;
    format!(
        "| {} | {}×{}×{} | {:.2} mm beads{} | {:.4} | {:.3} | {:.3} m | {:.2} ± {:.0} % | {:.2} ± {:.0} % | {:.2} | {:.2} / {:.2} | {:.1} | {:.1} | {:.0} s |",
        r.name,
        r.cells[0],
        r.cells[1],
        r.cells[2],
        r.scales.bead * 1e3,
        if r.scales.sphere != r.scales.bead {
            format!(" as {:.0} mm parcels", r.scales.sphere * 1e3)
        } else {
            String::new()
        },
        f.alpha,
        f.r_squared,
        f.origin,
        f.c_mean(false),
        100.0 * f.c_spread(false),
        f.c_mean(true),
        100.0 * f.c_spread(true),
        thermal_constant(f.alpha, 0.5),
        f.decay_exponent(false),
        f.decay_exponent(true),
        f.peak_speed / r.scales.w_s,
        f.end_speed / r.scales.w_s,
        r.wall
    )
}

fn write_report(scene: &Path, out: &Path, runs: &[ThermalRun]) -> Result<(), String> {
    let mut csv = String::from("run,nx,ny,nz,bead_mm,sphere_mm,count,sqrt_b,w_s,alpha,r_squared,origin,c_cloud,c_cloud_spread,c_fluid,c_fluid_spread,c_model,decay,decay_fluid,peak_over_ws,end_over_ws,wall_s\n");
    for r in runs {
        let f = &r.fit;
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4},{:.1}\n",
            r.name, r.cells[0], r.cells[1], r.cells[2], r.scales.bead * 1e3, r.scales.sphere * 1e3,
            r.count, r.fit.sqrt_b, r.scales.w_s, f.alpha, f.r_squared, f.origin, f.c_mean(false),
            f.c_spread(false), f.c_mean(true), f.c_spread(true), thermal_constant(f.alpha, 0.5),
            f.decay_exponent(false), f.decay_exponent(true), f.peak_speed / r.scales.w_s, f.end_speed / r.scales.w_s, r.wall
        ));
    }
    let csv_path = out.join("thermal.csv");
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let line = |r: &ThermalRun, y: &dyn Fn(usize) -> Option<f64>| -> Result<Line, String> {
        let z = r.metrics.col("centroid_depth")?;
        Ok(Line {
            label: r.name.clone(),
            points: (0..z.len())
                .filter_map(|k| y(k).map(|v| (z[k], v)))
                .collect(),
        })
    };
    let mut radius_lines = Vec::new();
    let mut c_lines = Vec::new();
    for r in runs {
        let (sx, sy) = (r.metrics.col("std_x")?, r.metrics.col("std_y")?);
        let (z, w) = (
            r.metrics.col("centroid_depth")?,
            r.metrics.col("settling_speed")?,
        );
        radius_lines.push(line(r, &|k| Some(radius(sx[k], sy[k])))?);
        let (z0, sb) = (r.fit.origin, r.fit.sqrt_b);
        c_lines.push(line(r, &|k| {
            (z[k] > 0.03).then(|| w[k] * (z[k] - z0) / sb)
        })?);
    }
    let png = out.join("thermal.png");
    line_charts(
        &png,
        &[
            (
                "cloud radius R",
                "centroid depth z (m)",
                "R (m)",
                radius_lines,
            ),
            ("w (z − z0) / √B", "centroid depth z (m)", "C", c_lines),
        ],
    )?;
    let mut md = format!(
        "# plunge study thermal\n\nScene: `{}`. Window: centroid depth {}–{} m. R = √(5/2 (σx² + σy²)); \
         α = dR/dz and the virtual origin z₀ by least squares; C = w (z − z₀)/√B from the cloud's mean \
         speed, C_f = (w − w_s)(z − z₀)/√B from the speed of its water (the beads slip at w_s); \
         C(α) = (2 (1 + k)(4π/3) α³)^−½ with k = 0.5, the integral thermal model; n: the exponent of \
         w ∝ (z − z₀)ⁿ, of w and of w − w_s (−1 for a thermal, 0 for a swarm).\n\n\
         | run | cells | beads | α | R² | z₀ | C | C_f | C(α) | n (w / w − w_s) | peak / w_s | end / w_s | wall |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        scene.display(),
        WINDOW.0,
        WINDOW.1
    );
    for r in runs {
        md.push_str(&table_line(r));
        md.push('\n');
    }
    for r in runs {
        if let Some(f) = &r.fall_out {
            let show =
                |d: Option<f64>| d.map_or("not reached".to_string(), |d| format!("{d:.3} m"));
            md.push_str(&format!(
                "\n**Fall-out** ({}: {:.2} mm beads, w_s = {:.4} m/s, Re_p = {:.0}): Bush, Thurber & \
                 Blanchette (2003), Z_f/a = (11 ± 2)(√B/(w_s a))^0.83, put it {:.3} m below the source \
                 ({:.3}–{:.3} m). Simulated: the cloud's speed is within 2 % of w_s {} below the \
                 source, within 5 % {}; at the end of the run it moves at {:.3} w_s.\n",
                r.name,
                r.scales.bead * 1e3,
                r.scales.w_s,
                f.re_p,
                f.bush.0,
                f.bush.1,
                f.bush.2,
                show(f.simulated.0),
                show(f.simulated.1),
                f.end_over_ws
            ));
        }
    }
    md.push_str("\n![R and C against depth](thermal.png)\n");
    let md_path = out.join("report.md");
    std::fs::write(&md_path, md).map_err(|e| format!("{}: {e}", md_path.display()))
}

/// The shipped thermal scene.
pub fn default_scene() -> PathBuf {
    crate::scenes_dir().join("thermal_fine_beads.toml")
}

/// The shipped fall-out scene (1 mm beads, a 60 cm tank).
pub fn default_fallout_scene() -> PathBuf {
    crate::scenes_dir().join("fallout_1mm.toml")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_integral_model_gives_the_notes_constant() {
        // ../shared/notes/cloud-physics.md A1: C = 2.26 for α = 0.25, k = 0.5.
        assert!((thermal_constant(0.25, 0.5) - 2.257).abs() < 1e-3);
    }

    #[test]
    fn the_control_makes_the_parcels_beads_of_their_size() {
        // `coarse_grain = 12` is a TOML integer: the control's beads are 12 × 0.25 mm.
        let base: toml::Table = toml::from_str(
            "[fluid]\ncells = [30, 30, 50]\n[[particles]]\ndiameter = 0.00025\ncoarse_grain = 12\n",
        )
        .expect("toml");
        let t = edit(&base, [24, 24, 40], true).expect("edit");
        let set = &t["particles"].as_array().expect("sets")[0];
        assert!((set["diameter"].as_float().expect("d") - 0.003).abs() < 1e-15);
        assert!(set.get("coarse_grain").is_none());
        assert_eq!(t["fluid"]["cells"].as_array().map(|a| a.len()), Some(3));
    }

    #[test]
    fn fall_out_is_where_the_speed_comes_down_to_the_beads() {
        // w = w_s (1 + 0.5 e^{−z/0.1}) from a peak at z = 0.05: within 2 % of w_s at
        // z = 0.1 ln 25 = 0.322 m, within 5 % at 0.230 m (from the first frame's depth 0).
        let (w_s, dz) = (0.1, 0.001);
        let rows = (0..600)
            .map(|k| {
                let z = k as f64 * dz;
                let w = if z < 0.05 {
                    w_s * 1.5 * z / 0.05
                } else {
                    w_s * (1.0 + 0.5 * (-(z - 0.05) / 0.1).exp())
                };
                vec![z, w]
            })
            .collect();
        let t = Table {
            header: ["centroid_depth", "settling_speed"]
                .map(String::from)
                .to_vec(),
            rows,
        };
        let scales = CloudScene {
            sphere: 1e-3,
            bead: 1e-3,
            density: 2420.0,
            w_s,
            fluid_density: 998.2,
            viscosity: 1e-6,
        };
        let f = fall_out(&t, &scales, 0.01).expect("fall-out");
        let (d2, d5) = (f.simulated.0.expect("2 %"), f.simulated.1.expect("5 %"));
        assert!((d2 - (0.05 + 0.1 * 25f64.ln())).abs() < 2.0 * dz, "{d2}");
        assert!((d5 - (0.05 + 0.1 * 10f64.ln())).abs() < 2.0 * dz, "{d5}");
        assert!((f.re_p - 50.0).abs() < 1e-9);
        assert!((f.bush.0 / f.bush.1 - 11.0 / 9.0).abs() < 1e-12);
    }

    #[test]
    fn a_synthetic_thermal_is_recovered() {
        // R = 0.2 (z + 0.05), w = 3 √B / (z + 0.05): the fit returns α, z₀ and C exactly.
        let sqrt_b = 0.011;
        let z: Vec<f64> = (0..40).map(|k| 0.01 * k as f64).collect();
        let rows = z
            .iter()
            .map(|&z| {
                let s = 0.2 * (z + 0.05) / 5f64.sqrt();
                vec![z, 3.0 * sqrt_b / (z + 0.05), s, s]
            })
            .collect();
        let t = Table {
            header: ["centroid_depth", "settling_speed", "std_x", "std_y"]
                .map(String::from)
                .to_vec(),
            rows,
        };
        let f = fit(&t, (0.05, 0.3), sqrt_b, 0.0).expect("fit");
        assert!((f.alpha - 0.2).abs() < 1e-12 && (f.origin + 0.05).abs() < 1e-12);
        assert!((f.c_mean(false) - 3.0).abs() < 1e-9 && f.c_spread(false) < 1e-9);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert!((f.decay_exponent(false) + 1.0).abs() < 1e-9);
        assert!(fit(&t, (0.5, 0.6), sqrt_b, 0.0).is_err());
    }
}
