//! Append-only CSV time series, flushed after each row so that a stopped run keeps them.
use crate::error::DemError;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One CSV file with a header.
#[derive(Debug)]
pub struct CsvSeries {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
}

impl CsvSeries {
    /// Create (truncate) `path` and write `header`.
    pub fn create(path: impl AsRef<Path>, header: &str) -> Result<Self, DemError> {
        let path = path.as_ref().to_path_buf();
        let f = std::fs::File::create(&path).map_err(|e| DemError::io(&path, e))?;
        let mut s = CsvSeries {
            path,
            out: BufWriter::new(f),
        };
        s.row(header)?;
        Ok(s)
    }

    /// Append one row (no trailing newline needed).
    pub fn row(&mut self, row: &str) -> Result<(), DemError> {
        writeln!(self.out, "{row}").map_err(|e| DemError::io(&self.path, e))
    }

    /// Flush to disk.
    pub fn flush(&mut self) -> Result<(), DemError> {
        self.out.flush().map_err(|e| DemError::io(&self.path, e))
    }
}
