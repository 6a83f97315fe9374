//! A cache of poured fills. A pour (`pour::settle`) is a deterministic DEM run of its own:
//! on the paper box it takes 2.7 s of a 12 s `plunge run`, before either node starts. The
//! same inputs and the same code give the same bits, so the result is kept under a key of
//! both and served again: a rerun, a study that varies the fluid, or a second scene with
//! the same fill skip the pour and get the bits the pour would have given.
//!
//! - The key is BLAKE3 over the code identity (`build.rs`: this crate's sources, Cargo.lock,
//!   the compiler's version, the profile) and every input of the pour: the world template's
//!   `Debug` text (Rust prints an `f64` in its shortest round-trip form, so the text is
//!   exact), the container, the materials, the density, and the bits of every start
//!   position and radius.
//! - The directory is `$PLUNGE_CACHE_DIR/fills`, else `$XDG_CACHE_HOME/plunge/fills`, else
//!   `$HOME/.cache/plunge/fills`; `PLUNGE_CACHE_DIR=off` turns the cache off.
//! - An entry is `MAGIC`, the 32-byte key, then the fill in postcard. A file that does not
//!   read back as exactly that (cut short, another key, another format) is a miss: the
//!   fill is poured again and the entry rewritten. Entries are written to a temporary file
//!   and renamed, so concurrent runs never read half an entry.
use crate::pour::{PourInputs, Poured};
use std::path::{Path, PathBuf};

/// First bytes of a cache entry (the format's version is in it).
pub const MAGIC: &[u8; 16] = b"PLUNGE-FILL-1\n\0\0";

/// The environment variable naming the cache's root (`off` turns the cache off).
pub const ENV: &str = "PLUNGE_CACHE_DIR";

/// The code identity of this build (`build.rs`).
pub const CODE_ID: &str = env!("PLUNGE_DEM_CODE_ID");

/// The key of one pour: its code and all of its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FillKey(pub [u8; 32]);

impl FillKey {
    /// The key of a pour's inputs under this build's code.
    pub fn of(input: &PourInputs) -> FillKey {
        let mut h = blake3::Hasher::new();
        h.update(CODE_ID.as_bytes());
        h.update(format!("{:?}", input.template).as_bytes());
        h.update(format!("{:?}", input.container).as_bytes());
        h.update(&input.wall_material.to_le_bytes());
        h.update(&input.material.to_le_bytes());
        h.update(&input.density.to_bits().to_le_bytes());
        h.update(&(input.x.len() as u64).to_le_bytes());
        for p in input.x {
            for c in p.iter() {
                h.update(&c.to_bits().to_le_bytes());
            }
        }
        h.update(&(input.radius.len() as u64).to_le_bytes());
        for r in input.radius {
            h.update(&r.to_bits().to_le_bytes());
        }
        FillKey(*h.finalize().as_bytes())
    }

    /// The entry's file name: the key in hex.
    pub fn file_name(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// The cache directory the environment names, or `None` when it is off or no home is known.
pub fn default_dir() -> Option<PathBuf> {
    let root = match std::env::var_os(ENV) {
        Some(v) if v == "off" || v.is_empty() => return None,
        Some(v) => PathBuf::from(v),
        None => match std::env::var_os("XDG_CACHE_HOME") {
            Some(x) if !x.is_empty() => PathBuf::from(x).join("plunge"),
            _ => PathBuf::from(std::env::var_os("HOME")?)
                .join(".cache")
                .join("plunge"),
        },
    };
    Some(root.join("fills"))
}

/// The fill cached under `key` in `dir`, if an intact entry is there.
pub fn load(dir: &Path, key: &FillKey) -> Option<Poured> {
    let bytes = std::fs::read(dir.join(key.file_name())).ok()?;
    let rest = bytes.strip_prefix(MAGIC.as_slice())?;
    let body = rest.strip_prefix(key.0.as_slice())?;
    let fill: Poured = postcard::from_bytes(body).ok()?;
    (fill.x.len() == fill.radius.len() && fill.x.iter().flatten().all(|c| c.is_finite()))
        .then_some(fill)
}

/// Keep `fill` under `key` in `dir` (created if missing): written whole, then renamed.
pub fn store(dir: &Path, key: &FillKey, fill: &Poured) -> Result<(), String> {
    let body = postcard::to_allocvec(fill).map_err(|e| format!("fill cache: {e}"))?;
    std::fs::create_dir_all(dir).map_err(|e| format!("fill cache {}: {e}", dir.display()))?;
    let name = key.file_name();
    // Unique per process and per call: the service runs scenes on threads of one process.
    static SERIAL: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let serial = SERIAL.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{}.{serial}.tmp", std::process::id()));
    let mut bytes = Vec::with_capacity(MAGIC.len() + 32 + body.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&key.0);
    bytes.extend_from_slice(&body);
    std::fs::write(&tmp, &bytes).map_err(|e| format!("fill cache {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, dir.join(&name)).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("fill cache {}: {e}", dir.display())
    })
}
