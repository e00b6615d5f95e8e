//! Output: particle snapshots and walls for ParaView (VTK XML via `vtkio`), a CSV time
//! series, atomic JSON files and a terminal/CI progress reporter.
//!
//! See `docs/OUTPUT.md` for the files a run writes and how to open them.
//!
//! Every error names the file it failed on ([`IoError`]). Files that other programs may read
//! while a run is going (`.vtu`, `.pvd`, `.json`) are written to a temporary file in the same
//! directory and renamed into place, so a reader never sees a half-written file.

#[cfg(feature = "pictures")]
pub mod animate;
pub mod manifest;
#[cfg(feature = "pictures")]
pub mod plot;
mod progress;
#[cfg(feature = "pictures")]
pub mod render;
mod timeseries;
pub mod vtk;

pub use progress::Progress;
pub use timeseries::TimeSeries;
pub use vtk::{
    clip_plane_to_box, write_objects_vtp, write_polyhedra_vtp, write_snapshot_vtu, write_walls_vtp, SnapshotSeries,
};

use blaze_kernels::math::Real;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// One particle snapshot, structure of arrays, in the host's Real device layout.
///
/// All slices must have the same length (one entry per particle); they may be in any order
/// (device order), writers sort by `ids`.
#[derive(Clone, Copy, Debug)]
pub struct Snapshot<'a> {
    /// Simulated time (s).
    pub time: f64,
    /// Step index.
    pub step: u64,
    /// x, y, z, radius (m).
    pub pos: &'a [[Real; 4]],
    /// vx, vy, vz, (w unused) (m/s).
    pub vel: &'a [[Real; 4]],
    /// Angular velocity (rad/s), w unused.
    pub omega: &'a [[Real; 4]],
    /// Orientation quaternions `[w, x, y, z]`, or empty (all unrotated).
    pub orient: &'a [[Real; 4]],
    /// Global particle id.
    pub ids: &'a [u32],
    /// Particle type index.
    pub types: &'a [u32],
}

impl Snapshot<'_> {
    /// Number of particles (length of `pos`).
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when the snapshot has no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Checks that all arrays have the same length; `path` is the file the snapshot was for.
    pub(crate) fn check(&self, path: &Path) -> Result<usize, IoError> {
        let n = self.pos.len();
        let lens = [
            ("vel", self.vel.len()),
            ("omega", self.omega.len()),
            ("ids", self.ids.len()),
            ("types", self.types.len()),
            ("orient", if self.orient.is_empty() { n } else { self.orient.len() }),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(IoError::InvalidSnapshot {
                    path: path.to_path_buf(),
                    reason: format!("`{name}` has {len} entries but `pos` has {n}"),
                });
            }
        }
        Ok(n)
    }
}

/// Output error. Every variant names the file (or directory) that failed.
#[derive(thiserror::Error, Debug)]
pub enum IoError {
    /// Creating, writing, syncing or renaming a file failed.
    #[error("I/O error on {}: {source}", .path.display())]
    Io {
        /// The file (or directory) that failed.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Creating an output directory failed.
    #[error("cannot create directory {}: {source}", .path.display())]
    CreateDir {
        /// The file (or directory) that failed.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// `vtkio` failed to convert or write a VTK file.
    #[error("VTK output to {} failed: {source}", .path.display())]
    Vtk {
        /// The file (or directory) that failed.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: vtkio::Error,
    },
    /// Serialising a value to JSON failed.
    #[error("JSON output to {} failed: {source}", .path.display())]
    Json {
        /// The file (or directory) that failed.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// A CSV row does not have as many values as the header has columns.
    #[error("{}: row has {got} values but the header has {expected} columns", .path.display())]
    RowLength {
        /// The file (or directory) that failed.
        path: PathBuf,
        /// Columns in the header.
        expected: usize,
        /// Values in the rejected row.
        got: usize,
    },
    /// The particle arrays of a snapshot disagree in length.
    #[error("{}: invalid snapshot: {reason}", .path.display())]
    InvalidSnapshot {
        /// The file that failed.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Other invalid arguments (empty CSV header, zero wall normal, inverted bounds, ...).
    #[error("{}: invalid input: {reason}", .path.display())]
    InvalidInput {
        /// The file that failed.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

impl IoError {
    /// The file or directory the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::Io { path, .. }
            | IoError::CreateDir { path, .. }
            | IoError::Vtk { path, .. }
            | IoError::Json { path, .. }
            | IoError::RowLength { path, .. }
            | IoError::InvalidSnapshot { path, .. }
            | IoError::InvalidInput { path, .. } => path,
        }
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        IoError::Io { path: path.to_path_buf(), source }
    }
}

/// Writes `value` as pretty JSON (with a trailing newline) to `path`: temporary file in the same
/// directory, fsync, rename. The parent directory is created when missing.
pub fn write_json_atomic<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let mut bytes =
        serde_json::to_vec_pretty(value).map_err(|source| IoError::Json { path: path.to_path_buf(), source })?;
    bytes.push(b'\n');
    write_atomic(path, true, |w| w.write_all(&bytes).map_err(|e| IoError::io(path, e)))
}

/// Creates the parent directory of `path` when it is missing.
pub(crate) fn ensure_parent(path: &Path) -> Result<(), IoError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => {
            fs::create_dir_all(dir).map_err(|source| IoError::CreateDir { path: dir.to_path_buf(), source })
        }
        _ => Ok(()),
    }
}

/// A temporary file name next to `path`: `.NAME.tmp-PID-N` (hidden, same filesystem, so the
/// rename is atomic; unique per process and call).
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".to_string());
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes a file atomically: `fill` writes the content to a temporary file next to `path`,
/// which is then flushed (and fsynced when `fsync`) and renamed onto `path`. On any error the
/// temporary file is removed. Errors from `fill` should name `path` (the target), not the
/// temporary file.
pub(crate) fn write_atomic(
    path: &Path,
    fsync: bool,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), IoError>,
) -> Result<(), IoError> {
    ensure_parent(path)?;
    let tmp = temp_path(path);
    let result = (|| {
        let file = File::create(&tmp).map_err(|e| IoError::io(path, e))?;
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| IoError::io(path, e.into_error()))?;
        if fsync {
            file.sync_all().map_err(|e| IoError::io(path, e))?;
        }
        drop(file);
        fs::rename(&tmp, path).map_err(|e| IoError::io(path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        return result;
    }
    if fsync {
        sync_parent_dir(path);
    }
    Ok(())
}

/// Best effort: make the rename itself durable.
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Formats an f64 so that it parses back to the same value: the shortest round-trip decimal,
/// plain for magnitudes in [1e-4, 1e15) and zero, in exponent form (`1.5e-7`) otherwise.
pub(crate) fn fmt_f64(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// A fresh, empty directory under the system temp dir; removed by [`TempDir`]'s drop.
    pub struct TempDir(pub PathBuf);

    impl TempDir {
        pub fn new(tag: &str) -> Self {
            static N: AtomicU64 = AtomicU64::new(0);
            let nanos =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
            let dir = std::env::temp_dir().join(format!(
                "blaze_io_test_{tag}_{}_{}_{nanos}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            std::fs::create_dir_all(&dir).unwrap();
            TempDir(dir)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::TempDir;
    use super::*;

    #[derive(serde::Serialize)]
    struct Summary {
        steps: u64,
        energy_j: f64,
        name: String,
    }

    #[test]
    fn json_atomic_write_leaves_no_temp_file() {
        let dir = TempDir::new("json");
        let path = dir.0.join("summary.json");
        let v = Summary { steps: 42, energy_j: 1.25e-7, name: "box".into() };
        write_json_atomic(&path, &v).unwrap();
        // Overwrite: still exactly one file.
        write_json_atomic(&path, &v).unwrap();
        let names: Vec<_> =
            fs::read_dir(&dir.0).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        assert_eq!(names, vec!["summary.json".to_string()]);
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.ends_with("}\n"));
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["steps"], 42);
        assert_eq!(back["energy_j"].as_f64().unwrap(), 1.25e-7);
    }

    #[test]
    fn json_error_names_the_path() {
        let dir = TempDir::new("jsonerr");
        // A directory where the file should go: the rename fails.
        let path = dir.0.join("taken");
        fs::create_dir_all(path.join("inner")).unwrap();
        let err = write_json_atomic(&path, &1u32).unwrap_err();
        assert_eq!(err.path(), path.as_path());
        assert!(err.to_string().contains("taken"), "{err}");
        // The temp file was cleaned up.
        assert_eq!(fs::read_dir(&dir.0).unwrap().count(), 1);
    }

    #[test]
    fn f64_format_round_trips() {
        for x in [0.0, 1.0, -2.5, 0.1, 1e-4, 3.2e-9, 6.02e23, 1.0 / 3.0, 123456.789, -1e-300] {
            let s = fmt_f64(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        assert_eq!(fmt_f64(0.5), "0.5");
        assert_eq!(fmt_f64(1.5e-7), "1.5e-7");
    }
}
