//! Append-only CSV time series that a killed run keeps: rows go through a buffer that is
//! written to the file at least every [`FLUSH_EVERY`] (and on `flush` and drop), so a
//! SIGKILL loses at most that much of the run (issue 14: the buffer was never flushed and a
//! killed DEM node left headers only).
use crate::error::DemError;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Longest time a written row stays in memory only.
pub const FLUSH_EVERY: Duration = Duration::from_millis(250);

/// One CSV file with a header.
#[derive(Debug)]
pub struct CsvSeries {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
    flushed: Instant,
}

impl CsvSeries {
    /// Create (truncate) `path` and write `header`.
    pub fn create(path: impl AsRef<Path>, header: &str) -> Result<Self, DemError> {
        let path = path.as_ref().to_path_buf();
        let f = std::fs::File::create(&path).map_err(|e| DemError::io(&path, e))?;
        let mut s = CsvSeries {
            path,
            out: BufWriter::new(f),
            flushed: Instant::now(),
        };
        s.row(header)?;
        s.flush()?;
        Ok(s)
    }

    /// Continue the series of a run restarted from a checkpoint: `path` is cut back to the
    /// `len` bytes it had then (rows written after the checkpoint are dropped; they will be
    /// written again) and rows append from there.
    pub fn resume(path: impl AsRef<Path>, len: u64) -> Result<Self, DemError> {
        let path = path.as_ref().to_path_buf();
        let f =
            plunge_proto::checkpoint::reopen_at(&path, len).map_err(|e| DemError::io(&path, e))?;
        Ok(CsvSeries {
            path,
            out: BufWriter::new(f),
            flushed: Instant::now(),
        })
    }

    /// Flush and return the file's length, for a checkpoint ([`CsvSeries::resume`]).
    pub fn checkpoint(&mut self) -> Result<u64, DemError> {
        self.flush()?;
        self.out
            .get_mut()
            .stream_position()
            .map_err(|e| DemError::io(&self.path, e))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Append one row (no trailing newline needed).
    pub fn row(&mut self, row: &str) -> Result<(), DemError> {
        writeln!(self.out, "{row}").map_err(|e| DemError::io(&self.path, e))?;
        if self.flushed.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Write the buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), DemError> {
        self.flushed = Instant::now();
        self.out.flush().map_err(|e| DemError::io(&self.path, e))
    }
}
