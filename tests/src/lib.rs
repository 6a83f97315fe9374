//! Helpers for the cross-crate tests: locate the workspace binaries.
use std::path::PathBuf;

/// Path of a workspace binary built next to the test executable (`target/<profile>/NAME`).
pub fn workspace_binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> -> target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target directory")
        .to_path_buf();
    dir.join(name)
}

/// A fresh scratch directory under the target directory.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target directory")
        .join("test-scratch")
        .join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Run `<binary> run SCENE --out OUT` and return its output.
pub fn run_scene(
    binary: &str,
    scene: &std::path::Path,
    out: &std::path::Path,
) -> std::process::Output {
    std::process::Command::new(workspace_binary(binary))
        .args([
            "run",
            scene.to_str().expect("utf-8 path"),
            "--out",
            out.to_str().expect("utf-8 path"),
        ])
        .output()
        .expect("binary runs")
}
