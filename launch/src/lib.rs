//! Scene files of the Plunge toolkit (`launch/scenes/`) and the `plunge` launcher's parts:
//! finding the node binaries, checking a scene, and starting and watching the nodes.

pub mod bench;
pub mod bench_effects;
pub mod check;
pub mod in_process;
pub mod nodes;
pub mod run;
pub mod study;
pub mod supervise;

use std::path::PathBuf;

/// Folder holding the shipped scene files.
pub fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_scenes_exist() {
        let dir = super::scenes_dir();
        for f in ["dry_dump.toml", "bead_settling.toml"] {
            assert!(dir.join(f).is_file(), "missing {f} in {}", dir.display());
        }
    }
}
