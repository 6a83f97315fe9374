//! A ParaView time series on disk: numbered frames `PREFIXnnnnn.EXT` and the `.pvd`
//! collection that lists them with their times, rewritten (aside, then renamed) after every
//! frame, so a run that stops early still leaves a readable series. Both nodes keep theirs
//! with it (the DEM's particle VTU, the fluid's VTR snapshots); a fresh series removes the
//! frames of an earlier run in its folder (issue 14), and a run restarted from a checkpoint
//! resumes one with the frames it had listed.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The frames of one series and its PVD.
#[derive(Debug)]
pub struct PvdSeries {
    dir: PathBuf,
    prefix: &'static str,
    ext: &'static str,
    pvd: &'static str,
    entries: Vec<(f64, String)>,
}

impl PvdSeries {
    /// A new series of `PREFIXnnnnn.EXT` listed in `pvd`, in `dir` (created by the caller);
    /// numbered frames of an earlier run there are removed, so the folder never holds frames
    /// its PVD does not list.
    pub fn new(dir: &Path, prefix: &'static str, ext: &'static str, pvd: &'static str) -> Self {
        remove_frames_from(dir, prefix, ext, 0);
        PvdSeries {
            dir: dir.to_path_buf(),
            prefix,
            ext,
            pvd,
            entries: Vec::new(),
        }
    }

    /// The series of a restarted run whose PVD listed `entries`: later frames are removed
    /// and the PVD lists these again.
    pub fn resume(
        dir: &Path,
        prefix: &'static str,
        ext: &'static str,
        pvd: &'static str,
        entries: Vec<(f64, String)>,
    ) -> std::io::Result<Self> {
        remove_frames_from(dir, prefix, ext, entries.len());
        let s = PvdSeries {
            dir: dir.to_path_buf(),
            prefix,
            ext,
            pvd,
            entries,
        };
        s.write_pvd()?;
        Ok(s)
    }

    /// The file name the next frame takes.
    pub fn next_name(&self) -> String {
        format!("{}{:05}{}", self.prefix, self.entries.len(), self.ext)
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The PVD file.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(self.pvd)
    }

    /// List the frame `name` (written by the caller) at time `t` and rewrite the PVD.
    pub fn push(&mut self, t: f64, name: String) -> std::io::Result<()> {
        self.entries.push((t, name));
        self.write_pvd()
    }

    /// The frames listed (time, file name).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    fn write_pvd(&self) -> std::io::Result<()> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, name) in &self.entries {
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{name}\"/>"
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        let tmp = self.dir.join(format!("{}.tmp", self.pvd));
        std::fs::write(&tmp, s)?;
        std::fs::rename(&tmp, self.pvd_path())
    }
}

/// Remove the numbered frames `PREFIXnnnnn.EXT` of `dir` numbered `first` or more (best
/// effort); returns how many were removed.
pub fn remove_frames_from(dir: &Path, prefix: &str, ext: &str, first: usize) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let is_frame = name
            .strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(ext))
            .filter(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|n| n.parse::<usize>().ok())
            .is_some_and(|n| n >= first);
        if is_frame && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_series_keeps_its_frames_and_drops_the_later_ones() {
        let dir = std::env::temp_dir().join(format!("plunge-series-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let mut s = PvdSeries::new(&dir, "f_", ".vtr", "f.pvd");
        for k in 0..3 {
            let name = s.next_name();
            std::fs::write(dir.join(&name), "x").expect("frame");
            s.push(0.1 * k as f64, name).expect("push");
        }
        let kept = s.entries()[..2].to_vec();
        let r = PvdSeries::resume(&dir, "f_", ".vtr", "f.pvd", kept).expect("resume");
        assert_eq!(r.next_name(), "f_00002.vtr");
        assert!(dir.join("f_00001.vtr").exists() && !dir.join("f_00002.vtr").exists());
        let pvd = std::fs::read_to_string(dir.join("f.pvd")).expect("pvd");
        assert_eq!(pvd.matches("<DataSet").count(), 2);
        // A fresh series removes every numbered frame of the folder.
        let _ = PvdSeries::new(&dir, "f_", ".vtr", "f.pvd");
        assert!(!dir.join("f_00000.vtr").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
