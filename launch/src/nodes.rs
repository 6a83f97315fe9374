//! Where the node binaries are: `--dem-bin`/`--fluid-bin` if given (an external code can
//! stand in), else next to the `plunge` executable. Under `cargo run` (the `CARGO`
//! variable is set) the nodes are built first, so they are never stale or missing.
use std::path::{Path, PathBuf};
use std::process::Command;

/// The two node programs.
#[derive(Debug, Clone)]
pub struct NodeBinaries {
    /// The dem-node binary.
    pub dem: PathBuf,
    /// The fluid-node binary.
    pub fluid: PathBuf,
}

/// Find (and under cargo, build) the node binaries.
pub fn locate(dem: Option<PathBuf>, fluid: Option<PathBuf>) -> Result<NodeBinaries, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find own executable: {e}"))?;
    let dir = exe
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    if (dem.is_none() || fluid.is_none()) && under_cargo_run() {
        if let Ok(cargo) = std::env::var("CARGO") {
            build_with_cargo(&cargo, &dir)?;
        }
    }
    let pick = |given: Option<PathBuf>, name: &str| -> Result<PathBuf, String> {
        let p = given.unwrap_or_else(|| dir.join(name));
        if p.is_file() {
            Ok(p)
        } else {
            Err(format!(
                "node binary {} not found; build it with `cargo build --release --workspace` \
                 or name it with --{}-bin",
                p.display(),
                name.trim_end_matches("-node")
            ))
        }
    };
    Ok(NodeBinaries {
        dem: pick(dem, "dem-node")?,
        fluid: pick(fluid, "fluid-node")?,
    })
}

/// Whether this process is `plunge` started by `cargo run -p plunge-launch` (cargo then
/// sets `CARGO` and this package's `CARGO_PKG_NAME`). A test of another package that
/// starts `plunge` passes its own `CARGO` on too: building the nodes from there would
/// rebuild them with that one package's features (minutes, and the binaries the other
/// tests run replaced under them), so only `cargo run` builds.
fn under_cargo_run() -> bool {
    std::env::var("CARGO_PKG_NAME").is_ok_and(|p| p == env!("CARGO_PKG_NAME"))
}

fn build_with_cargo(cargo: &str, dir: &Path) -> Result<(), String> {
    let release = dir.file_name().is_some_and(|n| n == "release");
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "--quiet", "-p", "dem-node", "-p", "fluid-node"]);
    if release {
        cmd.arg("--release");
    }
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run {cargo} to build the nodes: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("building the node binaries failed ({status})"))
    }
}
