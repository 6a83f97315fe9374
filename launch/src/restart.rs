//! Checkpoints of `plunge run` (issue 14): the manifest that ties the nodes' checkpoint
//! files to the scene and the protocol, and the plan of a restart from the last complete
//! checkpoint.
//!
//! `plunge run SCENE --out DIR --checkpoint-every T` has both nodes write
//! `DIR/checkpoints/step-N/{dem,fluid}.ckpt` at the same coupling steps and writes
//! `DIR/checkpoints/manifest.toml`. `plunge run --restart DIR` takes the latest step folder
//! whose files are all there and valid (a step one node had not finished writing is passed
//! over), checks the scene against the manifest, and starts both nodes from it with their
//! outputs continued where the checkpoint left them.
use plunge_proto::checkpoint::{self as ck, Kind};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The manifest's file name in the checkpoint folder.
pub const MANIFEST: &str = "manifest.toml";

/// `DIR/checkpoints/manifest.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The scene the run was started with (absolute when it could be made so).
    pub scene: PathBuf,
    /// FNV-1a of the scene file's text ([`ck::scene_hash`]), as 16 hex digits.
    pub scene_hash: String,
    /// The protocol version of the nodes, "major.minor".
    pub protocol: String,
    /// Simulated time between checkpoints (s).
    pub every: f64,
    /// Whether the run has a fluid node (its checkpoints hold fluid.ckpt too).
    pub coupled: bool,
}

/// The checkpoint folder of a run folder.
pub fn checkpoint_dir(out: &Path) -> PathBuf {
    out.join("checkpoints")
}

fn protocol() -> String {
    let (major, minor) = plunge_proto::PROTOCOL_VERSION;
    format!("{major}.{minor}")
}

fn scene_hash_of(scene: &Path) -> Result<(String, String), String> {
    let text = std::fs::read_to_string(scene)
        .map_err(|e| format!("{}: cannot read: {e}", scene.display()))?;
    Ok((format!("{:016x}", ck::scene_hash(&text)), text))
}

/// Write the manifest of a run that checkpoints every `every` seconds.
pub fn write_manifest(out: &Path, scene: &Path, every: f64, coupled: bool) -> Result<(), String> {
    let dir = checkpoint_dir(out);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let m = Manifest {
        scene: std::fs::canonicalize(scene).unwrap_or_else(|_| scene.to_path_buf()),
        scene_hash: scene_hash_of(scene)?.0,
        protocol: protocol(),
        every,
        coupled,
    };
    let text = format!(
        "# Plunge checkpoints of this run (docs/reliability.md): `plunge run --restart {}`\n{}",
        out.display(),
        toml::to_string(&m).map_err(|e| format!("manifest: {e}"))?
    );
    let path = dir.join(MANIFEST);
    let tmp = dir.join("manifest.toml.partial");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Where a restart starts.
#[derive(Debug, Clone, PartialEq)]
pub struct RestartPoint {
    /// The scene to run (the manifest's, or the one given, which must be the same).
    pub scene: PathBuf,
    /// The coupling step (a dry run: the DEM step) it resumes at.
    pub step: u64,
    /// The DEM node's checkpoint.
    pub dem: PathBuf,
    /// The fluid node's, in a coupled run.
    pub fluid: Option<PathBuf>,
    /// The checkpoint period of the run, kept for the rest of it.
    pub every: f64,
}

/// Plan the restart of the run in `out`: the manifest, the scene check (by hash, naming the
/// keys that differ from the copy the run kept in `out/scene.toml`), the protocol check and
/// the latest complete checkpoint.
pub fn plan_restart(out: &Path, scene: Option<&Path>) -> Result<RestartPoint, String> {
    let dir = checkpoint_dir(out);
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "{}: cannot read ({e}); a run writes it with --checkpoint-every",
            path.display()
        )
    })?;
    let m: Manifest = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if m.protocol != protocol() {
        return Err(format!(
            "{}: the checkpoints were written under protocol {}, these nodes speak {}",
            path.display(),
            m.protocol,
            protocol()
        ));
    }
    let scene = scene.map_or_else(|| m.scene.clone(), Path::to_path_buf);
    let (hash, now) = scene_hash_of(&scene)?;
    if hash != m.scene_hash {
        let kept = out.join("scene.toml");
        let what = match std::fs::read_to_string(&kept) {
            Ok(then) => match scene_differences(&then, &now) {
                d if d.is_empty() => "its text".to_string(),
                d => d.join(", "),
            },
            Err(_) => "its text".to_string(),
        };
        return Err(format!(
            "{} has changed since the checkpoints were written (against the copy in {}: {what}); a restart needs the same scene",
            scene.display(),
            kept.display()
        ));
    }
    let kinds: &[Kind] = if m.coupled {
        &[Kind::Dem, Kind::Fluid]
    } else {
        &[Kind::Dem]
    };
    let Some((step, at)) = ck::latest_complete(&dir, kinds) else {
        return Err(format!(
            "{}: no complete checkpoint (every step folder lacks a valid {})",
            dir.display(),
            kinds
                .iter()
                .map(|k| k.file_name())
                .collect::<Vec<_>>()
                .join(" or ")
        ));
    };
    Ok(RestartPoint {
        scene,
        step,
        dem: at.join(Kind::Dem.file_name()),
        fluid: m.coupled.then(|| at.join(Kind::Fluid.file_name())),
        every: m.every,
    })
}

/// The dotted keys whose values differ between two scene texts (TOML), sorted; a text that
/// does not parse is one difference, "the whole file".
pub fn scene_differences(a: &str, b: &str) -> Vec<String> {
    let (Ok(a), Ok(b)) = (a.parse::<toml::Table>(), b.parse::<toml::Table>()) else {
        return vec!["the whole file".into()];
    };
    let mut out = Vec::new();
    diff_tables("", &a, &b, &mut out);
    out.sort();
    out
}

fn diff_tables(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<String>) {
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                diff_tables(&name, x, y, out)
            }
            (x, y) if x != y => out.push(format!("`{name}`")),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_keys_that_differ_are_named() {
        let a = "[run]\nduration = 0.5\n[fluid]\ncells = [4, 4, 8]\n";
        let b = "[run]\nduration = 0.6\n[fluid]\ncells = [4, 4, 8]\nsnapshot_interval = 0.1\n";
        assert_eq!(
            scene_differences(a, b),
            vec!["`fluid.snapshot_interval`", "`run.duration`"]
        );
        assert!(scene_differences(a, a).is_empty());
        assert_eq!(scene_differences(a, "[run"), vec!["the whole file"]);
    }
}
