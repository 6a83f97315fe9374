//! `plunge study cost SCENE`: what accuracy costs in time. The knobs that trade accuracy
//! for speed are varied one at a time from the scene's settings — DEM step fraction, Young's
//! modulus softening, coupling interval, fluid cell size, void-fraction method, quasi-2D vs
//! 3D — each variant is a real `plunge run`, and its error is measured against the finest
//! run of its knob (cloud metrics) and, for the DEM knobs, against theory (the restitution
//! coefficient of a head-on collision at the scene's settling speed, which the contact
//! model must return). Output: `cost.csv`, `cost.md`, `cost.png` (error vs wall time).
use super::plot::{log_scatter, PointGroup};
use super::series::Table;
use crate::nodes::NodeBinaries;
use dem_node::scene::LoadedScene;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use toml::{Table as Toml, Value};

/// One variant of the scene.
#[derive(Debug, Clone)]
pub struct Variant {
    /// The knob varied (e.g. `fluid cells`).
    pub knob: &'static str,
    /// Its setting, for the table.
    pub label: String,
    /// The finest setting of its knob (the reference of the group).
    pub reference: bool,
    /// The scene with the knob set.
    pub scene: Toml,
}

/// One measured variant.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The knob varied.
    pub knob: &'static str,
    /// Its setting.
    pub label: String,
    /// Whether this is the reference (most accurate) run.
    pub reference: bool,
    /// Wall time (s).
    pub wall: f64,
    /// Cloud centroid depth at the end (m).
    pub centroid_depth: f64,
    /// Cloud spread at the end (m).
    pub spread: f64,
    /// Mean settling speed (m/s).
    pub mean_speed: f64,
    /// Largest relative difference of the three from the knob's reference.
    pub error: f64,
    /// |e − e_n| / e_n of a head-on collision with the variant's DEM settings (DEM knobs).
    pub restitution_error: Option<f64>,
}

fn table<'a>(t: &'a mut Toml, key: &str) -> Result<&'a mut Toml, String> {
    t.get_mut(key)
        .and_then(Value::as_table_mut)
        .ok_or_else(|| format!("the scene has no [{key}] table"))
}

fn first<'a>(t: &'a mut Toml, key: &str) -> Result<&'a mut Toml, String> {
    t.get_mut(key)
        .and_then(Value::as_array_mut)
        .and_then(|a| a.first_mut())
        .and_then(Value::as_table_mut)
        .ok_or_else(|| format!("the scene has no [[{key}]] entry"))
}

fn num(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn floats(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(num).collect()
}

fn float_array(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|x| Value::Float(*x)).collect())
}

/// The DEM step of a scene text (from its Hertz contact time or fixed dt).
fn dem_step(scene: &Toml) -> Result<f64, String> {
    let text = toml::to_string(scene).map_err(|e| e.to_string())?;
    let loaded = LoadedScene::from_str(&text, "variant.toml").map_err(|e| e.to_string())?;
    Ok(loaded.build().map_err(|e| e.to_string())?.1.step.dt)
}

/// Keep the coupling interval of `base` when a DEM knob changes the step.
fn keep_interval(v: &mut Toml, base_interval: f64) -> Result<(), String> {
    let dt = dem_step(v)?;
    let substeps = (base_interval / dt).round().max(1.0) as i64;
    table(v, "coupling")?.insert("substeps".into(), Value::Integer(substeps));
    Ok(())
}

/// The quasi-2D version of a 3D box release: the domain, fluid and container cut to two
/// bead rows across y (2.1 d), one fluid cell across y with slip walls, the container's fill
/// height kept, a random packing capped at a solid fraction of 0.25 (MODEL.md §2, paper
/// section 4).
fn quasi_2d(base: &Toml) -> Result<Toml, String> {
    let mut v = base.clone();
    let p = first(&mut v, "particles")?;
    let d = p
        .get("diameter")
        .and_then(num)
        .ok_or("particles[0].diameter")?;
    let ly = 2.1 * d;
    let release = p
        .get_mut("release")
        .and_then(Value::as_table_mut)
        .ok_or("particles[0].release")?;
    let size = release
        .get("size")
        .and_then(floats)
        .ok_or("particles[0].release.size (a box release)")?;
    let center = release
        .get("center")
        .and_then(floats)
        .ok_or("particles[0].release.center")?;
    let bulk = release
        .get("bulk_volume")
        .and_then(num)
        .ok_or("particles[0].release.bulk_volume")?;
    let height = bulk / (size[0] * size[1]);
    release.insert("size".into(), float_array(&[size[0], ly]));
    release.insert("center".into(), float_array(&[center[0], ly / 2.0]));
    release.insert("bulk_volume".into(), Value::Float(size[0] * ly * height));
    // Random sequential addition jams near a solid fraction of 0.27 in a slot two beads
    // thick: a looser request is kept, a denser one capped at 0.25.
    let random = release.get("packing").and_then(Value::as_str) == Some("random");
    let fraction = release.get("packing_fraction").and_then(num);
    if random && fraction.is_some_and(|f| f > 0.25) {
        release.insert("packing_fraction".into(), Value::Float(0.25));
    }
    let domain = table(&mut v, "domain")?;
    let mut hi = domain.get("hi").and_then(floats).ok_or("domain.hi")?;
    let lo = domain.get("lo").and_then(floats).ok_or("domain.lo")?;
    hi[1] = lo[1] + ly;
    domain.insert("hi".into(), float_array(&hi));
    let fluid = table(&mut v, "fluid")?;
    let mut cells = fluid.get("cells").and_then(floats).ok_or("fluid.cells")?;
    let mut fsize = fluid.get("size").and_then(floats).ok_or("fluid.size")?;
    cells[1] = 1.0;
    fsize[1] = ly;
    fluid.insert(
        "cells".into(),
        Value::Array(cells.iter().map(|c| Value::Integer(*c as i64)).collect()),
    );
    fluid.insert("size".into(), float_array(&fsize));
    let b = table(fluid, "boundaries")?;
    for face in ["y-", "y+"] {
        let mut slip = Toml::new();
        slip.insert("kind".into(), Value::String("slip".into()));
        b.insert(face.into(), Value::Table(slip));
    }
    Ok(v)
}

/// The variants of every knob (`quick`: two settings per knob, and no real-glass run).
pub fn variants(base: &Toml, quick: bool) -> Result<Vec<Variant>, String> {
    let mut base = base.clone();
    if let Some(o) = base.get_mut("output").and_then(Value::as_table_mut) {
        o.insert("vtu".into(), Value::Boolean(false));
    }
    let substeps = base
        .get("coupling")
        .and_then(|c| c.get("substeps"))
        .and_then(Value::as_integer)
        .ok_or("the cost study needs a coupled scene ([coupling].substeps)")?;
    let substeps_u32 = u32::try_from(substeps)
        .map_err(|_| format!("[coupling].substeps is {substeps}; must be 1 … 4294967295"))?;
    let interval = dem_node::coupling::plan::coupling_interval(dem_step(&base)?, substeps_u32);
    let mut out = vec![Variant {
        knob: "base",
        label: "scene as given".into(),
        reference: false,
        scene: base.clone(),
    }];
    let push = |out: &mut Vec<Variant>, knob, label: String, reference, scene| {
        out.push(Variant {
            knob,
            label,
            reference,
            scene,
        })
    };
    // DEM step fraction of the contact time (eq. 27), the coupling interval kept.
    let fractions: &[f64] = if quick {
        &[0.2, 0.05]
    } else {
        &[0.2, 0.05, 0.02]
    };
    for (k, &f) in fractions.iter().enumerate() {
        let mut v = base.clone();
        let ts = v
            .entry("timestep")
            .or_insert_with(|| Value::Table(Toml::new()))
            .as_table_mut()
            .ok_or("[timestep] is not a table")?;
        ts.insert("fraction".into(), Value::Float(f));
        keep_interval(&mut v, interval)?;
        push(
            &mut out,
            "dt",
            format!("dt = t_c/{}", (1.0 / f).round()),
            k + 1 == fractions.len(),
            v,
        );
    }
    // Young's modulus (softening), the step and interval following.
    let moduli: &[f64] = if quick { &[1e8] } else { &[1e8, 1e9, 6.3e10] };
    for (k, &e) in moduli.iter().enumerate() {
        let mut v = base.clone();
        first(&mut v, "materials")?.insert("youngs_modulus".into(), Value::Float(e));
        keep_interval(&mut v, interval)?;
        push(
            &mut out,
            "E",
            format!("E = {e:.1e} Pa"),
            k + 1 == moduli.len(),
            v,
        );
    }
    // Coupling interval.
    let factors: &[f64] = if quick {
        &[4.0, 0.25]
    } else {
        &[4.0, 2.0, 0.5, 0.25]
    };
    for (k, &f) in factors.iter().enumerate() {
        let mut v = base.clone();
        let s = ((substeps as f64) * f).round().max(1.0) as i64;
        table(&mut v, "coupling")?.insert("substeps".into(), Value::Integer(s));
        push(
            &mut out,
            "interval",
            format!("{s} DEM steps per exchange"),
            k + 1 == factors.len(),
            v,
        );
    }
    // Fluid cell size (cells per axis scaled).
    let scales: &[f64] = if quick {
        &[0.67, 1.33]
    } else {
        &[0.67, 1.33, 1.5]
    };
    for (k, &f) in scales.iter().enumerate() {
        let mut v = base.clone();
        let fluid = table(&mut v, "fluid")?;
        let cells = fluid.get("cells").and_then(floats).ok_or("fluid.cells")?;
        let size = fluid.get("size").and_then(floats).ok_or("fluid.size")?;
        let new: Vec<i64> = cells
            .iter()
            .map(|c| {
                if *c <= 1.0 {
                    1
                } else {
                    ((c * f).round() as i64).max(1)
                }
            })
            .collect();
        fluid.insert(
            "cells".into(),
            Value::Array(new.iter().map(|c| Value::Integer(*c)).collect()),
        );
        push(
            &mut out,
            "cells",
            format!("cell {:.2} cm", 100.0 * size[0] / new[0] as f64),
            k + 1 == scales.len(),
            v,
        );
    }
    // Void-fraction method; the finest is the divided method with 20 points per axis (its
    // limit is the exact sphere–cell overlap).
    let methods: &[(&str, &str, bool)] = if quick {
        &[
            ("centre in cell", "{ method = \"centre_in_cell\" }", false),
            (
                "divided (20 per axis)",
                "{ method = \"divided\", divisions = 20 }",
                true,
            ),
        ]
    } else {
        &[
            ("centre in cell", "{ method = \"centre_in_cell\" }", false),
            (
                "divided (5 per axis)",
                "{ method = \"divided\", divisions = 5 }",
                false,
            ),
            ("analytic", "{ method = \"analytic\" }", false),
            (
                "divided (20 per axis)",
                "{ method = \"divided\", divisions = 20 }",
                true,
            ),
        ]
    };
    for &(label, method, reference) in methods {
        let mut v = base.clone();
        let m: Toml = toml::from_str(&format!("x = {method}")).map_err(|e| e.to_string())?;
        let coupling = table(&mut v, "coupling")?;
        // The cell-based methods: an exchange kernel in the scene would override them.
        coupling.remove("kernel");
        coupling.insert("void_fraction".into(), m["x"].clone());
        push(&mut out, "void fraction", label.into(), reference, v);
    }
    // Quasi-2D against the 3D scene itself (the reference of this knob is the base run).
    if let Ok(q) = quasi_2d(&base) {
        push(&mut out, "dims", "quasi-2D".into(), false, q);
    }
    Ok(out)
}

/// Restitution of a head-on collision of two beads of the scene's first material and
/// diameter at `speed`, with the variant's timestep settings, against `e_n` (dry, in this
/// process: a DEM-only check).
fn restitution_error(scene: &Toml, speed: f64) -> Result<f64, String> {
    let mut s = scene.clone();
    let d = first(&mut s, "particles")?
        .get("diameter")
        .and_then(num)
        .ok_or("diameter")?;
    let m = first(&mut s, "materials")?.clone();
    let e_n = m
        .get("restitution")
        .and_then(num)
        .ok_or("materials[0].restitution")?;
    let mut ts = s
        .get("timestep")
        .cloned()
        .unwrap_or(Value::Table(Toml::new()));
    if let Some(t) = ts.as_table_mut() {
        t.insert("impact_speed".into(), Value::Float(speed));
    }
    let half = speed / 2.0;
    let text = format!(
        "[run]\nduration = {dur}\n[domain]\nlo = [-0.05, -0.05, -0.05]\nhi = [0.05, 0.05, 0.05]\ngravity = [0.0, 0.0, 0.0]\n\
         [timestep]\n{ts}\n[[materials]]\n{mat}\n[[particles]]\nmaterial = {name}\ndiameter = {d}\n\
         release = {{ kind = \"list\", positions = [[{x0}, 0.0, 0.0], [{x1}, 0.0, 0.0]], velocities = [[{half}, 0.0, 0.0], [{mh}, 0.0, 0.0]] }}\n\
         [contact]\ntangential = {{ model = \"none\" }}\ntwisting = {{ model = \"none\" }}\n[output]\nvtu = false\n",
        dur = 4.0 * d / speed,
        ts = toml::to_string(&ts).map_err(|e| e.to_string())?,
        mat = toml::to_string(&m).map_err(|e| e.to_string())?,
        name = m.get("name").map_or("\"glass\"".into(), |v| v.to_string()),
        x0 = -0.55 * d,
        x1 = 0.55 * d,
        mh = -half,
    );
    let loaded = LoadedScene::from_str(&text, "collision.toml").map_err(|e| e.to_string())?;
    let dir = std::env::temp_dir().join(format!("plunge-collision-{}", std::process::id()));
    let summary = dem_node::run::run_scene(&loaded, &dem_node::run::RunOptions::new(&dir))
        .map_err(|e| e.to_string())?;
    let _ = std::fs::remove_dir_all(&dir);
    let m_each =
        std::f64::consts::PI / 6.0 * d.powi(3) * m.get("density").and_then(num).ok_or("density")?;
    let ke0 = m_each * half * half;
    let e = (summary.final_energies.kinetic_translation / ke0).sqrt();
    Ok((e - e_n).abs() / e_n)
}

/// The error of a variant: the largest relative difference of its (final centroid depth,
/// final spread, mean speed) from the reference's.
fn largest_relative_difference(run: (f64, f64, f64), reference: (f64, f64, f64)) -> f64 {
    [
        (run.0, reference.0),
        (run.1, reference.1),
        (run.2, reference.2),
    ]
    .iter()
    .map(|(a, b)| (a - b).abs() / b.abs().max(1e-12))
    .fold(0.0, f64::max)
}

/// Run every variant of `scene` and write the table, the report and the plot.
pub fn run_cost_study(
    scene: &Path,
    out: &Path,
    duration: Option<f64>,
    quick: bool,
    bins: Option<(&NodeBinaries, &Arc<AtomicBool>)>,
) -> Result<Vec<Measured>, String> {
    let text = std::fs::read_to_string(scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    let mut base: Toml = toml::from_str(&text).map_err(|e| format!("{}: {e}", scene.display()))?;
    if let Some(d) = duration {
        table(&mut base, "run")?.insert("duration".into(), Value::Float(d));
    }
    let list = variants(&base, quick)?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut runs: Vec<(Variant, f64, Table)> = Vec::new();
    for (k, v) in list.into_iter().enumerate() {
        let name = format!("{k:02}");
        let dir = out.join(&name);
        let path = out.join(format!("{name}.toml"));
        let body = toml::to_string(&v.scene).map_err(|e| e.to_string())?;
        std::fs::write(&path, format!("# {}: {}\n{body}", v.knob, v.label))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let wall_file = dir.join("wall_seconds.txt");
        let wall = match bins {
            Some((bins, stop)) => {
                eprintln!("plunge study cost: [{}] {}: {}", name, v.knob, v.label);
                let wall = super::timed_run(
                    &path,
                    &dir,
                    &format!("variant {name} ({})", v.label),
                    bins,
                    stop,
                )?;
                std::fs::write(&wall_file, format!("{wall}\n"))
                    .map_err(|e| format!("{}: {e}", wall_file.display()))?;
                wall
            }
            // Report only: the wall time the run recorded.
            None => std::fs::read_to_string(&wall_file)
                .map_err(|e| format!("{}: {e} (run the study first)", wall_file.display()))?
                .trim()
                .parse()
                .map_err(|e| format!("{}: {e}", wall_file.display()))?,
        };
        let m = Table::read(&dir.join("dem").join("metrics.csv"))?;
        runs.push((v, wall, m));
    }
    let end_values = |m: &Table| -> Result<(f64, f64, f64), String> {
        let t = m.col("t")?;
        let c = m.col("centroid_depth")?;
        let s = m.col("spread_x")?;
        let n = t.len() - 1;
        Ok((c[n], s[n], (c[n] - c[0]) / (t[n] - t[0]).max(1e-12)))
    };
    // Settling speed of the base run: the impact speed the restitution check uses.
    let base_speed = end_values(&runs[0].2)?.2.abs().max(0.05);
    let mut measured = Vec::new();
    for (v, wall, m) in &runs {
        let reference = if v.knob == "dims" || v.knob == "base" {
            &runs[0]
        } else {
            runs.iter()
                .find(|r| r.0.knob == v.knob && r.0.reference)
                .unwrap_or(&runs[0])
        };
        let (c, s, w) = end_values(m)?;
        let error = largest_relative_difference((c, s, w), end_values(&reference.2)?);
        let restitution_error = if matches!(v.knob, "dt" | "E" | "base") {
            Some(restitution_error(&v.scene, base_speed)?)
        } else {
            None
        };
        measured.push(Measured {
            knob: v.knob,
            label: v.label.clone(),
            reference: v.reference,
            wall: *wall,
            centroid_depth: c,
            spread: s,
            mean_speed: w,
            error,
            restitution_error,
        });
    }
    // The scene's own setting of each knob against that knob's finest run.
    let knobs: Vec<&'static str> = runs
        .iter()
        .filter(|r| r.0.reference)
        .map(|r| r.0.knob)
        .collect();
    let (c, s, w) = end_values(&runs[0].2)?;
    for knob in knobs {
        let Some(reference) = runs.iter().find(|r| r.0.knob == knob && r.0.reference) else {
            continue;
        };
        let error = largest_relative_difference((c, s, w), end_values(&reference.2)?);
        let at = measured
            .iter()
            .rposition(|m| m.knob == knob)
            .map_or(measured.len(), |k| k + 1);
        measured.insert(
            at,
            Measured {
                knob,
                label: "the scene's setting".into(),
                reference: false,
                wall: runs[0].1,
                centroid_depth: c,
                spread: s,
                mean_speed: w,
                error,
                restitution_error: None,
            },
        );
    }
    write_outputs(scene, out, &measured)?;
    Ok(measured)
}

fn write_outputs(scene: &Path, out: &Path, measured: &[Measured]) -> Result<(), String> {
    let mut csv = String::from(
        "knob,setting,reference,wall_s,centroid_depth_m,spread_x_m,mean_speed_m_s,error_vs_finest,restitution_error\n",
    );
    let mut md = format!(
        "# What accuracy costs in time: {}\n\nEach row is a `plunge run` of a variant (one knob changed from the scene).\n\
         `error` = the largest relative difference of the final centroid depth, final horizontal\n\
         spread and mean settling speed from the finest run of the same knob (marked *; quasi-2D\n\
         is compared with the 3D scene); `restitution` = |e − e_n|/e_n of a head-on collision\n\
         at the cloud's settling speed with that DEM step and modulus (theory: e = e_n).\n\n\
         | knob | setting | wall (s) | error vs finest | restitution error |\n|---|---|---|---|---|\n",
        scene.display()
    );
    for m in measured {
        let _ = writeln!(
            csv,
            "{},{},{},{:.3},{:.6e},{:.6e},{:.6e},{:.6e},{}",
            m.knob,
            m.label,
            m.reference,
            m.wall,
            m.centroid_depth,
            m.spread,
            m.mean_speed,
            m.error,
            m.restitution_error
                .map_or(String::new(), |e| format!("{e:.6e}"))
        );
        let _ = writeln!(
            md,
            "| {} | {}{} | {:.1} | {} | {} |",
            m.knob,
            m.label,
            if m.reference { " *" } else { "" },
            m.wall,
            if m.reference {
                "(reference)".into()
            } else {
                format!("{:.2} %", 100.0 * m.error)
            },
            m.restitution_error
                .map_or("—".into(), |e| format!("{:.2} %", 100.0 * e))
        );
    }
    md.push_str("\n![error against wall time](cost.png)\n");
    let mut groups: Vec<PointGroup> = Vec::new();
    for m in measured.iter().filter(|m| !m.reference && m.knob != "base") {
        let label = if m.label == "the scene's setting" {
            "scene".to_string()
        } else {
            m.label
                .replace(" DEM steps per exchange", " steps")
                .replace("divided (", "div (")
        };
        let point = (m.wall, m.error.max(1e-4), label);
        match groups.iter_mut().find(|g| g.0 == m.knob) {
            Some(g) => g.1.push(point),
            None => groups.push((m.knob.to_string(), vec![point])),
        }
    }
    log_scatter(
        &out.join("cost.png"),
        "What accuracy costs: error against the finest setting of each knob",
        "wall time of the run (s)",
        "relative error (max of centroid depth, spread, speed; floor 1e-4)",
        &groups,
    )?;
    for (name, body) in [("cost.csv", csv), ("cost.md", md)] {
        let p = out.join(name);
        std::fs::write(&p, body).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}
