//! `plunge study`: runs of a scene set and their report (Markdown + PNG).
pub mod cost;
pub mod paper;
pub mod plot;
pub mod series;
pub mod thermal;

use crate::nodes::NodeBinaries;
use crate::run::{run_scene, RunScene};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// One run of a study: `plunge run` of `scene` into `out` without a progress bar; its wall
/// time (s), or an error naming `what` and the log to read when a node failed.
pub fn timed_run(
    scene: &Path,
    out: &Path,
    what: &str,
    bins: &NodeBinaries,
    stop: &Arc<AtomicBool>,
) -> Result<f64, String> {
    let start = std::time::Instant::now();
    let quiet = RunScene {
        quiet: true,
        ..RunScene::default()
    };
    if run_scene(scene, out, bins, &quiet, stop)? {
        Ok(start.elapsed().as_secs_f64())
    } else {
        Err(format!(
            "{what} failed: see {}",
            out.join("launch.log").display()
        ))
    }
}
