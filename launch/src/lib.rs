#![warn(missing_docs)]
//! Scene files of the Plunge toolkit (`launch/scenes/`) and the `plunge` launcher's parts:
//! finding the node binaries, checking a scene, and starting and watching the nodes.

pub mod bench;
pub mod bench_effects;
pub mod check;
pub mod conform;
pub mod foam_case;
pub mod in_process;
pub mod nodes;
pub mod protocol;
pub mod proxy;
pub mod relay;
pub mod restart;
pub mod run;
pub mod service;
pub mod study;
pub mod supervise;

use std::path::PathBuf;

/// Folder holding the shipped scene files.
pub fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

#[cfg(test)]
mod tests {
    /// Every shipped DEM or coupled scene (all `launch/scenes/**/*.toml` with a
    /// `[[particles]]` table) loads and builds: it validates and yields a DEM step and a
    /// particle count > 0. Fluid-only scenes are read by their own parser.
    #[test]
    fn every_shipped_scene_loads_and_builds() {
        let mut files = Vec::new();
        let mut dirs = vec![super::scenes_dir()];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(&d).expect("scenes folder") {
                let p = e.expect("entry").path();
                if p.is_dir() {
                    dirs.push(p);
                } else if p.extension().is_some_and(|x| x == "toml") {
                    files.push(p);
                }
            }
        }
        let mut built = 0;
        for f in &files {
            let text = std::fs::read_to_string(f).expect("readable");
            if !text.contains("[[particles]]") {
                let parsed = fluid_node::scene::FluidScene::parse(&text, &f.display().to_string());
                assert!(parsed.is_ok(), "{}: {:?}", f.display(), parsed.err());
                continue;
            }
            let loaded = dem_node::scene::LoadedScene::load(f)
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            let (world, info) = loaded
                .build()
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(
                info.step.dt > 0.0 && !world.particles.is_empty(),
                "{}",
                f.display()
            );
            built += 1;
        }
        assert!(built >= 15, "only {built} DEM scenes found in {:?}", files);
    }
}
