//! The fill cache's code identity (`src/fill_cache.rs`): a hash of everything that decides
//! what a pour computes — this crate's sources and manifest, the workspace's Cargo.lock
//! (the dependencies' versions), the compiler's version and the build profile. A changed
//! line of the DEM code gives another identity, so a fill poured by other code is never
//! served as this code's.
use std::path::{Path, PathBuf};

/// FNV-1a 64 over `bytes`, continuing from `h`.
fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Every file under `dir`, sorted, so the order does not depend on the file system.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let mut list = Vec::new();
    files(&root.join("src"), &mut list);
    list.sort();
    list.push(root.join("Cargo.toml"));
    list.push(root.join("build.rs"));
    list.push(root.join("../Cargo.lock"));
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for p in &list {
        let rel = p.strip_prefix(&root).unwrap_or(p);
        h = fnv(h, rel.to_string_lossy().as_bytes());
        h = fnv(h, &std::fs::read(p).unwrap_or_default());
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("-vV")
        .output()
        .map(|o| o.stdout)
        .unwrap_or_default();
    h = fnv(h, &version);
    for var in ["PROFILE", "TARGET", "OPT_LEVEL", "CARGO_CFG_TARGET_FEATURE"] {
        h = fnv(h, std::env::var(var).unwrap_or_default().as_bytes());
    }
    println!("cargo:rustc-env=PLUNGE_DEM_CODE_ID={h:016x}");
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=../Cargo.lock");
}
