//! `plunge bench effects SCENE`: what each effect costs, and that an effect switched off
//! costs nothing. For every effect the scene has on, three runs in this process (the DEM
//! node's loop, with the fluid side behind the same `FluidPort` when the scene is wet):
//! the scene as given, the effect left out of an `effects` list, and the effect turned off
//! in its own table with no list. The first minus the second is the effect's cost; the
//! second and third must take the same time (both skip the same work), and their difference
//! is compared with the run-to-run spread. Fastest of `repeat` runs each.
use crate::in_process::run_in_process;
use dem_node::scene::LoadedScene;
use std::fmt::Write as _;
use std::path::Path;
use toml::{Table, Value};

/// One effect's three timings (s) and the noise (largest spread of repeated runs).
#[derive(Debug, Clone)]
pub struct EffectCost {
    /// The effect's name.
    pub effect: String,
    /// Wall time with everything on (s).
    pub on: f64,
    /// Wall time with the effect left out of the `effects` list (s).
    pub off_by_list: f64,
    /// Wall time with the effect switched off in its table (s).
    pub off_by_table: f64,
    /// Spread of repeated runs (s).
    pub noise: f64,
    /// The two "off" runs ended in the same state, bit for bit (the same work was done).
    pub same_bits: bool,
}

fn run_once(scene: &Table, dir: &Path) -> Result<(f64, [u64; 3]), String> {
    let text = toml::to_string(scene).map_err(|e| e.to_string())?;
    let path = dir.join("scene.toml");
    std::fs::write(&path, &text).map_err(|e| format!("{}: {e}", path.display()))?;
    let loaded = LoadedScene::from_str(&text, &path).map_err(|e| e.to_string())?;
    let out = dir.join("out");
    let summary = if loaded.scene.coupling.is_some() {
        run_in_process(&path, &out)?
    } else {
        let mut opts = dem_node::run::RunOptions::new(&out);
        opts.threads = Some(1);
        dem_node::run::run_scene(&loaded, &opts).map_err(|e| e.to_string())?
    };
    let e = &summary.final_energies;
    let state = [
        e.kinetic_translation.to_bits(),
        e.potential.to_bits(),
        e.dissipated.to_bits(),
    ];
    Ok((summary.wall_seconds, state))
}

/// Fastest of `repeat` runs, the spread (max − min) and the end state.
fn timed(scene: &Table, dir: &Path, repeat: usize) -> Result<(f64, f64, [u64; 3]), String> {
    let mut t = Vec::new();
    let mut state = [0; 3];
    for _ in 0..repeat.max(1) {
        let (wall, s) = run_once(scene, dir)?;
        t.push(wall);
        state = s;
    }
    let min = t.iter().copied().fold(f64::INFINITY, f64::min);
    let max = t.iter().copied().fold(0.0, f64::max);
    Ok((min, max - min, state))
}

fn sub<'a>(t: &'a mut Table, key: &str) -> Result<&'a mut Table, String> {
    t.entry(key)
        .or_insert_with(|| Value::Table(Table::new()))
        .as_table_mut()
        .ok_or_else(|| format!("`{key}` is not a table"))
}

/// The scene with `effect` turned off in its own table (no effects list).
fn table_off(base: &Table, effect: &str) -> Result<Table, String> {
    let mut s = base.clone();
    s.remove("effects");
    let none = || {
        let mut t = Table::new();
        t.insert("model".into(), Value::String("none".into()));
        Value::Table(t)
    };
    match effect {
        "damping" | "tangential" | "twisting" | "rolling" => {
            sub(&mut s, "contact")?.insert(effect.into(), none());
        }
        "fluid" => {
            s.remove("coupling");
            s.remove("fluid");
        }
        "drag" => {
            sub(&mut s, "coupling")?.insert("drag".into(), Value::String("none".into()));
        }
        "buoyancy" | "pressure_gradient" => {
            sub(&mut s, "coupling")?.insert(effect.into(), Value::Boolean(false));
        }
        "added_mass" => {
            sub(&mut s, "coupling")?.insert("added_mass".into(), Value::Float(0.0));
        }
        _ => {}
    }
    Ok(s)
}

/// Measure every effect the scene has on.
pub fn effect_costs(scene: &Path, out: &Path, repeat: usize) -> Result<Vec<EffectCost>, String> {
    let text = std::fs::read_to_string(scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    let mut base: Table = toml::from_str(&text).map_err(|e| format!("{}: {e}", scene.display()))?;
    if let Some(o) = base.get_mut("output").and_then(Value::as_table_mut) {
        o.insert("vtu".into(), Value::Boolean(false));
    }
    let loaded = LoadedScene::from_str(&text, scene).map_err(|e| e.to_string())?;
    let on: Vec<&str> = dem_node::effects::resolved(&loaded.scene);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let (t_on, noise_on, _) = timed(&base, out, repeat)?;
    let mut rows = Vec::new();
    for e in on.iter().filter(|e| **e != "hertz") {
        let mut listed = base.clone();
        // Leaving out "fluid" also leaves out every fluid force (they need it).
        let keep: Vec<Value> = on
            .iter()
            .filter(|x| {
                *x != e && !(*e == "fluid" && dem_node::effects::fluid_forces().any(|f| f == **x))
            })
            .map(|x| Value::String(x.to_string()))
            .collect();
        listed.insert("effects".into(), Value::Array(keep));
        let (t_list, n_list, s_list) = timed(&listed, out, repeat)?;
        let (t_table, n_table, s_table) = timed(&table_off(&base, e)?, out, repeat)?;
        rows.push(EffectCost {
            effect: e.to_string(),
            on: t_on,
            off_by_list: t_list,
            off_by_table: t_table,
            noise: noise_on.max(n_list).max(n_table),
            same_bits: s_list == s_table,
        });
    }
    Ok(rows)
}

/// The table printed by the command.
pub fn report(rows: &[EffectCost]) -> String {
    let mut s = String::from(
        "effect             on (s)  off, not listed (s)  off in its table (s)  cost of the effect  list vs table  run-to-run spread  same end state\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<16} {:>8.3} {:>20.3} {:>21.3} {:>18.1}% {:>13.1}% {:>17.1}% {:>15}",
            r.effect,
            r.on,
            r.off_by_list,
            r.off_by_table,
            100.0 * (r.on - r.off_by_list) / r.on,
            100.0 * (r.off_by_list - r.off_by_table) / r.off_by_table,
            100.0 * r.noise / r.off_by_table,
            if r.same_bits { "yes" } else { "no" }
        );
    }
    s
}
