//! `plunge study paper`: the paper's scene set (`launch/scenes/paper/`, MODEL.md §4), each
//! run with the two nodes over Zenoh like any `plunge run`, then the figures (5, 6, 7, the
//! 2 mm vs 3 mm comparison, the Murota side view) and the five trends as holds / does not
//! hold with their numbers, in `report.md` and `trends.csv`.
mod report;
mod trends;

use crate::nodes::NodeBinaries;
pub use report::report;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;
pub use trends::{summarise, trends, CloudSummary, Trend};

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
