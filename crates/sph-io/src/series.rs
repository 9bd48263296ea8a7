//! CSV time series of global quantities and probes.
//!
//! Rows are kept in memory and the whole file is rewritten atomically at each flush (every
//! frame and at the end), so the file on disk is always complete; numbers are written in
//! Rust's shortest round-trip form, so a reader gets back the exact `f64`.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::Error;
use crate::points::write_atomic;

/// A CSV series: a header and rows whose first column is the step number.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<String>,
}

impl Series {
    /// A new, empty series to be written at `path`.
    pub fn new(path: &Path, header: Vec<String>) -> Self {
        Series {
            path: path.to_path_buf(),
            header,
            rows: Vec::new(),
        }
    }

    /// Continues the series at `path` after a restart: keeps the rows of steps up to
    /// `step` if the file has the same header, starts afresh otherwise (or if there is no
    /// file).
    pub fn resume(path: &Path, header: Vec<String>, step: u64) -> Result<Self, Error> {
        let mut series = Series::new(path, header);
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(series),
            Err(e) => return Err(Error::file(path, e)),
        };
        let mut lines = text.lines();
        if lines.next() != Some(series.header.join(",").as_str()) {
            return Ok(series);
        }
        for line in lines {
            let first = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
            match first {
                Some(s) if s <= step => series.rows.push(line.to_owned()),
                _ => break,
            }
        }
        Ok(series)
    }

    /// The column names.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Appends a row: the step, then one value per remaining column.
    pub fn push(&mut self, step: u64, values: &[f64]) -> Result<(), Error> {
        if values.len() + 1 != self.header.len() {
            return Err(Error::FieldLength {
                field: "series row".into(),
                expected: self.header.len() - 1,
                found: values.len(),
            });
        }
        let mut row = step.to_string();
        for v in values {
            row.push(',');
            row.push_str(&v.to_string());
        }
        self.rows.push(row);
        Ok(())
    }

    /// Writes the whole series (atomically).
    pub fn flush(&self) -> Result<(), Error> {
        write_atomic(&self.path, |out| {
            writeln!(out, "{}", self.header.join(","))?;
            for r in &self.rows {
                writeln!(out, "{r}")?;
            }
            Ok(())
        })
    }
}
