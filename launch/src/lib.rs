//! Scene files of the Plunge toolkit (`launch/scenes/`).
//!
//! The `plunge` launcher that starts the DEM and fluid nodes together arrives with the
//! coupling work (issue 4). Until then the scenes here run with `dem-node run`.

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
        assert!(
            dir.join("dry_dump.toml").is_file(),
            "missing {}",
            dir.display()
        );
    }
}
