//! A CSV time series (one header line, one row of numbers per sample), written by hand.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::{ensure_parent, fmt_f64, IoError};

/// Rows are flushed by themselves at least this often, so `tail -f` and a crash lose little.
const AUTO_FLUSH: Duration = Duration::from_secs(1);

/// CSV writer for scalar time series (`time_s,kinetic_energy_j,...`).
///
/// Values are written in full precision (shortest decimal that parses back to the same f64).
/// The file is created (truncated) by [`TimeSeries::new`]; rows are buffered and flushed by
/// [`TimeSeries::flush`], at least once a second by `push`, and on drop.
pub struct TimeSeries {
    path: PathBuf,
    out: BufWriter<File>,
    columns: usize,
    last_flush: Instant,
}

impl TimeSeries {
    /// Creates `path` (and its parent directory) and writes the header line. Column names
    /// containing commas, quotes or line breaks are quoted.
    pub fn new(path: &Path, header: &[&str]) -> Result<Self, IoError> {
        if header.is_empty() {
            return Err(IoError::InvalidInput { path: path.to_path_buf(), reason: "CSV header has no columns".into() });
        }
        ensure_parent(path)?;
        let file = File::create(path).map_err(|e| IoError::io(path, e))?;
        let mut ts = TimeSeries {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            columns: header.len(),
            last_flush: Instant::now(),
        };
        let line: Vec<String> = header.iter().map(|h| csv_field(h)).collect();
        let line = line.join(",");
        writeln!(ts.out, "{line}").map_err(|e| IoError::io(path, e))?;
        ts.flush()?;
        Ok(ts)
    }

    /// Like [`TimeSeries::new`], but first copies the rows of `previous` (another file,
    /// or `path` itself when a run continues in place) whose step (the second column) is
    /// before `before_step`: a resumed run's series then holds the whole run. A
    /// `previous` that is missing or has other columns gives nothing to copy.
    pub fn continuing(path: &Path, header: &[&str], previous: &Path, before_step: u64) -> Result<Self, IoError> {
        // Read before `new` truncates: `previous` may be `path`.
        let text = std::fs::read_to_string(previous).unwrap_or_default();
        let mut ts = Self::new(path, header)?;
        let mut lines = text.lines();
        let ours: Vec<String> = header.iter().map(|h| csv_field(h)).collect();
        if lines.next() == Some(ours.join(",").as_str()) {
            for line in lines {
                let step = line.split(',').nth(1).and_then(|s| s.parse::<f64>().ok());
                if step.is_some_and(|s| s < before_step as f64) && line.split(',').count() == ts.columns {
                    writeln!(ts.out, "{line}").map_err(|e| IoError::io(path, e))?;
                }
            }
        }
        ts.flush()?;
        Ok(ts)
    }

    /// Appends one row; it must have exactly as many values as the header has columns.
    pub fn push(&mut self, row: &[f64]) -> Result<(), IoError> {
        if row.len() != self.columns {
            return Err(IoError::RowLength { path: self.path.clone(), expected: self.columns, got: row.len() });
        }
        let mut line = String::with_capacity(24 * row.len());
        for (i, &x) in row.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            line.push_str(&fmt_f64(x));
        }
        line.push('\n');
        self.out.write_all(line.as_bytes()).map_err(|e| IoError::io(&self.path, e))?;
        if self.last_flush.elapsed() >= AUTO_FLUSH {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), IoError> {
        self.last_flush = Instant::now();
        self.out.flush().map_err(|e| IoError::io(&self.path, e))
    }

    /// The CSV file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of columns in the header.
    pub fn columns(&self) -> usize {
        self.columns
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::TempDir;
    use super::*;

    #[test]
    fn rows_round_trip_and_wrong_length_is_rejected() {
        let dir = TempDir::new("csv");
        let path = dir.0.join("timeseries.csv");
        let mut ts = TimeSeries::new(&path, &["time_s", "kinetic_energy_j", "a,b"]).unwrap();
        let row = [1.0e-5, 1.0 / 3.0, 6.02e23];
        ts.push(&row).unwrap();
        ts.push(&[0.0, -0.5, f64::NAN]).unwrap();

        let err = ts.push(&[1.0, 2.0]).unwrap_err();
        match &err {
            IoError::RowLength { path: p, expected, got } => {
                assert_eq!(p, &path);
                assert_eq!((*expected, *got), (3, 2));
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(err.to_string().contains("timeseries.csv"), "{err}");
        ts.flush().unwrap();

        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3, "{text}");
        assert_eq!(lines[0], "time_s,kinetic_energy_j,\"a,b\"");
        let back: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(back, row);
        assert_eq!(lines[2], "0,-0.5,NaN");
    }

    #[test]
    fn empty_header_is_rejected() {
        let dir = TempDir::new("csv0");
        let path = dir.0.join("t.csv");
        assert!(matches!(TimeSeries::new(&path, &[]), Err(IoError::InvalidInput { .. })));
    }
}
