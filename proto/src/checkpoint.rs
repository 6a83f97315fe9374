//! Checkpoint files: one node's state at the start of a coupling step, so that a run can
//! resume there and end in the same bits as if it had never stopped (issue 14).
//!
//! A checkpoint of a coupled run is a folder `step-NNNNNNNNN` under the run's checkpoint
//! folder, holding `dem.ckpt` and `fluid.ckpt`, both taken when coupling step N is next.
//! Each file is written to `*.partial`, flushed to disk (fsync), renamed into place and the
//! folder synced, so a file that exists is whole; its header carries a checksum of the
//! body besides, so a file damaged later is refused, never half read. A step folder is
//! complete when every file its run needs is there and valid ([`latest_complete`]).
//!
//! Layout (little-endian): the magic `PLUNGECK`, format (u32), protocol major and minor
//! (u32 each), the kind (u8: 1 = DEM, 2 = fluid) and 3 zero bytes, the coupling step
//! (u64), the scene hash (u64, FNV-1a of the scene file's text), the body's length and its
//! FNV-1a (u64 each), then the body (the node's own serialisation of its state).
use crate::hash::Fnv1a;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"PLUNGECK";
/// Version of the file layout, the nodes' bodies included: 2 since the fluid's state holds
/// φ of two steps (decision 69); a file of format 1 is refused, naming both formats.
pub const FORMAT: u32 = 2;
const HEADER: usize = 8 + 4 + 4 + 4 + 4 + 8 + 8 + 8 + 8;

/// Whose state a checkpoint holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The DEM node's (particles, contacts, coupling side, outputs).
    Dem,
    /// The fluid node's (fields, time-stepping history, outputs).
    Fluid,
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Kind::Dem => "DEM node's",
            Kind::Fluid => "fluid node's",
        })
    }
}

impl Kind {
    /// The file name of this kind in a step folder.
    pub fn file_name(self) -> &'static str {
        match self {
            Kind::Dem => "dem.ckpt",
            Kind::Fluid => "fluid.ckpt",
        }
    }

    fn code(self) -> u8 {
        match self {
            Kind::Dem => 1,
            Kind::Fluid => 2,
        }
    }
}

/// The header of a checkpoint file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Info {
    /// Whose state.
    pub kind: Kind,
    /// The coupling step the run resumes at (a dry run: the DEM step).
    pub step: u64,
    /// The protocol version of the writer.
    pub protocol: (u32, u32),
    /// [`scene_hash`] of the scene the run was started with.
    pub scene_hash: u64,
}

impl Info {
    /// The header of a checkpoint this build writes now.
    pub fn new(kind: Kind, step: u64, scene_hash: u64) -> Self {
        Info {
            kind,
            step,
            protocol: crate::PROTOCOL_VERSION,
            scene_hash,
        }
    }

    /// Can this build resume from it with a scene of hash `scene_hash`? The message names
    /// what differs.
    pub fn check(&self, kind: Kind, scene_hash: u64) -> Result<(), String> {
        if self.kind != kind {
            return Err(format!(
                "holds the {} state where the {kind} state is needed",
                self.kind
            ));
        }
        let ours = crate::PROTOCOL_VERSION;
        if self.protocol != ours {
            return Err(format!(
                "was written under protocol {}.{}, this build speaks {}.{}",
                self.protocol.0, self.protocol.1, ours.0, ours.1
            ));
        }
        if self.scene_hash != scene_hash {
            return Err(format!(
                "was written for another scene (hash {:016x}, this scene's is {scene_hash:016x}): a restart needs the scene unchanged",
                self.scene_hash
            ));
        }
        Ok(())
    }
}

/// A checkpoint that cannot be read, with the file and the reason.
#[derive(Debug, Clone, thiserror::Error)]
#[error("checkpoint {path}: {why}")]
pub struct CheckpointError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub why: String,
}

/// The hash that ties a checkpoint to its scene: FNV-1a of the scene file's text.
pub fn scene_hash(text: &str) -> u64 {
    Fnv1a::of(text.as_bytes())
}

/// Why two handshakes' `first_step` do not match (both nodes word it the same way).
pub fn first_step_difference(peer: &str, theirs: u64, mine: u64) -> String {
    let at = |s: u64| match s {
        0 => "starts at step 0".to_string(),
        s => format!("resumes at step {s} from a checkpoint"),
    };
    format!(
        "the {peer} node {}, this node {}: both must start from the same step (restart both from the same checkpoint)",
        at(theirs),
        at(mine)
    )
}

/// The checkpoint period in steps of `step` seconds for one every `every` seconds: the
/// nearest whole number of steps, at least one. Both nodes of a run compute it from the
/// same two numbers (the interval of the DEM node's handshake), so they write at the same
/// steps.
pub fn period(every: f64, step: f64) -> u64 {
    ((every / step).round() as u64).max(1)
}

/// The folder of the checkpoint at coupling step `step` under `root`.
pub fn step_dir(root: &Path, step: u64) -> PathBuf {
    root.join(format!("step-{step:09}"))
}

/// Write `body` with header `info` to `path`, so that `path` either does not exist or
/// holds the whole file: write `path.partial`, fsync, rename, fsync the folder.
pub fn write(path: &Path, info: &Info, body: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut head = Vec::with_capacity(HEADER);
    head.extend_from_slice(MAGIC);
    head.extend_from_slice(&FORMAT.to_le_bytes());
    head.extend_from_slice(&info.protocol.0.to_le_bytes());
    head.extend_from_slice(&info.protocol.1.to_le_bytes());
    head.extend_from_slice(&[info.kind.code(), 0, 0, 0]);
    head.extend_from_slice(&info.step.to_le_bytes());
    head.extend_from_slice(&info.scene_hash.to_le_bytes());
    head.extend_from_slice(&(body.len() as u64).to_le_bytes());
    head.extend_from_slice(&Fnv1a::of(body).to_le_bytes());
    let partial = path.with_extension("partial");
    {
        let mut f = std::fs::File::create(&partial)?;
        f.write_all(&head)?;
        f.write_all(body)?;
        f.sync_all()?;
    }
    std::fs::rename(&partial, path)?;
    if let Some(dir) = path.parent() {
        // The rename itself is durable once the folder is synced (POSIX).
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Read a checkpoint: its header and body, after checking magic, format, length and
/// checksum.
pub fn read(path: &Path) -> Result<(Info, Vec<u8>), CheckpointError> {
    let bad = |why: String| CheckpointError {
        path: path.to_path_buf(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(bad("not a Plunge checkpoint (no PLUNGECK header)".into()));
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let u64_at = |o: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[o..o + 8]);
        u64::from_le_bytes(b)
    };
    let format = u32_at(8);
    if format != FORMAT {
        return Err(bad(format!(
            "file format {format}, this build reads format {FORMAT}"
        )));
    }
    let kind = match bytes[20] {
        1 => Kind::Dem,
        2 => Kind::Fluid,
        k => return Err(bad(format!("unknown kind {k} (1 = DEM, 2 = fluid)"))),
    };
    let info = Info {
        kind,
        protocol: (u32_at(12), u32_at(16)),
        step: u64_at(24),
        scene_hash: u64_at(32),
    };
    let (len, sum) = (u64_at(40), u64_at(48));
    let body = &bytes[HEADER..];
    if body.len() as u64 != len {
        return Err(bad(format!(
            "the body has {} bytes, the header says {len} (a torn or truncated file)",
            body.len()
        )));
    }
    if Fnv1a::of(body) != sum {
        return Err(bad(
            "the body's checksum does not match (a damaged file)".into()
        ));
    }
    Ok((info, body.to_vec()))
}

/// Write `state` (in postcard: compact, f64 bit for bit) to `path` as the checkpoint of
/// `kind` at `step` of the scene with hash `scene_hash` (atomically, [`write`]).
#[cfg(feature = "serde")]
pub fn save<T: serde::Serialize>(
    path: &Path,
    kind: Kind,
    step: u64,
    scene_hash: u64,
    state: &T,
) -> Result<(), String> {
    let body = postcard::to_allocvec(state)
        .map_err(|e| format!("{}: cannot encode the checkpoint: {e}", path.display()))?;
    write(path, &Info::new(kind, step, scene_hash), &body)
        .map_err(|e| format!("{}: cannot write the checkpoint: {e}", path.display()))
}

/// Read the checkpoint of `kind` at `path`, refusing a file of another kind, protocol or
/// scene, or whose body does not decode as `T` (the message names the file and why).
#[cfg(feature = "serde")]
pub fn load<T: serde::de::DeserializeOwned>(
    path: &Path,
    kind: Kind,
    scene_hash: u64,
) -> Result<(Info, T), String> {
    let (info, body) = read(path).map_err(|e| e.to_string())?;
    info.check(kind, scene_hash)
        .map_err(|why| format!("checkpoint {}: {why}", path.display()))?;
    let state = postcard::from_bytes(&body).map_err(|e| {
        format!(
            "checkpoint {}: the body does not decode as this build's {kind} state: {e}",
            path.display()
        )
    })?;
    Ok((info, state))
}

/// Open an output file of a restarted run cut back to the `len` bytes it had at the
/// checkpoint (what came after is written again), positioned at its end to append; a file
/// shorter than that is refused, naming both lengths.
pub fn reopen_at(path: &Path, len: u64) -> std::io::Result<std::fs::File> {
    use std::io::Seek;
    let mut f = std::fs::OpenOptions::new().write(true).open(path)?;
    let have = f.metadata()?.len();
    if have < len {
        return Err(std::io::Error::other(format!(
            "{} has {have} bytes, fewer than the {len} it had at the checkpoint",
            path.display()
        )));
    }
    f.set_len(len)?;
    f.seek(std::io::SeekFrom::End(0))?;
    Ok(f)
}

/// The latest step folder under `root` whose files of `kinds` are all there, valid and of
/// that step (an incomplete or damaged one is passed over for the one before). `None`
/// when there is none.
pub fn latest_complete(root: &Path, kinds: &[Kind]) -> Option<(u64, PathBuf)> {
    let mut steps: Vec<(u64, PathBuf)> = std::fs::read_dir(root)
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name();
            let step = name.to_str()?.strip_prefix("step-")?.parse::<u64>().ok()?;
            Some((step, e.path()))
        })
        .collect();
    steps.sort_by_key(|s| std::cmp::Reverse(s.0));
    steps.into_iter().find(|(step, dir)| {
        kinds.iter().all(|k| {
            read(&dir.join(k.file_name()))
                .is_ok_and(|(info, _)| info.kind == *k && info.step == *step)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("plunge-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_written_checkpoint_reads_back_the_same() {
        let root = tmp("roundtrip");
        let path = step_dir(&root, 7).join(Kind::Dem.file_name());
        let info = Info::new(Kind::Dem, 7, scene_hash("a = 1\n"));
        write(&path, &info, b"state bytes").expect("write");
        let (got, body) = read(&path).expect("read");
        assert_eq!((got, body.as_slice()), (info, &b"state bytes"[..]));
        assert!(!path.with_extension("partial").exists());
        assert_eq!(got.check(Kind::Dem, scene_hash("a = 1\n")), Ok(()));
        let e = got
            .check(Kind::Dem, scene_hash("a = 2\n"))
            .expect_err("scene");
        assert!(e.contains("another scene"), "{e}");
        let e = got.check(Kind::Fluid, info.scene_hash).expect_err("kind");
        assert!(
            e.contains("the DEM node's state where the fluid node's"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_file_of_the_format_before_is_refused_naming_both_formats() {
        // Format 1's bodies lack the fluid's φ of the step before (decision 69): postcard
        // would misread them, so the header's format refuses them first.
        let root = tmp("format");
        let path = step_dir(&root, 3).join(Kind::Fluid.file_name());
        write(&path, &Info::new(Kind::Fluid, 3, 0), b"body").expect("write");
        let mut bytes = std::fs::read(&path).expect("read");
        bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
        std::fs::write(&path, &bytes).expect("rewrite");
        let e = read(&path).expect_err("format 1").to_string();
        assert!(
            e.contains("file format 1, this build reads format 2"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_torn_or_damaged_file_is_refused_and_the_step_before_is_taken() {
        let root = tmp("torn");
        for step in [4u64, 8] {
            for k in [Kind::Dem, Kind::Fluid] {
                let p = step_dir(&root, step).join(k.file_name());
                write(&p, &Info::new(k, step, 1), &[step as u8; 64]).expect("write");
            }
        }
        let kinds = [Kind::Dem, Kind::Fluid];
        assert_eq!(latest_complete(&root, &kinds).map(|s| s.0), Some(8));
        // Cut the last bytes of step 8's fluid file: torn.
        let p = step_dir(&root, 8).join("fluid.ckpt");
        let bytes = std::fs::read(&p).expect("read");
        std::fs::write(&p, &bytes[..bytes.len() - 5]).expect("cut");
        let e = read(&p).expect_err("torn");
        assert!(e.to_string().contains("torn or truncated"), "{e}");
        assert_eq!(latest_complete(&root, &kinds).map(|s| s.0), Some(4));
        // One flipped bit in step 4's DEM body: damaged, and no complete step is left.
        let p = step_dir(&root, 4).join("dem.ckpt");
        let mut bytes = std::fs::read(&p).expect("read");
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        std::fs::write(&p, &bytes).expect("flip");
        assert!(read(&p)
            .expect_err("damaged")
            .to_string()
            .contains("checksum"));
        assert_eq!(latest_complete(&root, &kinds), None);
        // A DEM-only run needs only its own file of step 8.
        assert_eq!(latest_complete(&root, &[Kind::Dem]).map(|s| s.0), Some(8));
        let _ = std::fs::remove_dir_all(&root);
    }
}
