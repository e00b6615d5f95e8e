//! The run manifest, `DIR/.blaze-run.json`: the files a run wrote into its output
//! directory, with their sizes. `--force` removes exactly these and nothing else, and
//! refuses a directory that holds anything the manifest does not list, so a file a user
//! put there (or changed since) is never deleted.
//!
//! A run writes the manifest before its first output and again after every snapshot and
//! at its end (also when it fails), listing the files of its own names (see
//! [`is_run_output`]) that are in the directory then.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::IoError;

/// File name of the manifest in a run's output directory.
pub const MANIFEST: &str = ".blaze-run.json";

/// The directories a run creates inside its output directory.
const RUN_DIRS: [&str; 4] = ["snapshots", "objects", "frames", "plots"];

/// One file a run wrote.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ManifestEntry {
    /// Path relative to the output directory, `/`-separated.
    pub path: String,
    /// Its size when the manifest was last written.
    pub bytes: u64,
}

/// What `DIR/.blaze-run.json` holds.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// The blaze that wrote it.
    pub blaze: String,
    /// The run's files, sorted by path.
    pub files: Vec<ManifestEntry>,
}

/// `true` for the names a run gives its outputs (relative, `/`-separated): the top-level
/// files, `snapshots/particles_N.vtu`, `polyhedra_N.vtp` and `particles_final.vtu`, `objects/objects_N.vtp`,
/// `frames/frame_N.png` and `plots/*.png`.
pub fn is_run_output(rel: &str) -> bool {
    const TOP: [&str; 11] = [
        "timeseries.csv",
        "discharge.csv",
        "objects.csv",
        "walls.vtp",
        "objects.vtp",
        "particles.pvd",
        "polyhedra.pvd",
        "summary.json",
        "checkpoint.blz",
        "checkpoint.tmp",
        "failed_state.vtu",
    ];
    let numbered = |name: &str, prefix: &str, ext: &str| {
        name.strip_prefix(prefix)
            .and_then(|s| s.strip_suffix(ext))
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    match rel.split_once('/') {
        None => TOP.contains(&rel),
        Some(("snapshots", f)) => {
            numbered(f, "particles_", ".vtu") || numbered(f, "polyhedra_", ".vtp") || f == "particles_final.vtu"
        }
        Some(("objects", f)) => numbered(f, "objects_", ".vtp"),
        Some(("frames", f)) => numbered(f, "frame_", ".png"),
        Some(("plots", f)) => !f.contains('/') && f.ends_with(".png") && !f.starts_with('.'),
        Some(_) => false,
    }
}

/// Every file below `dir` (relative paths, `/`-separated, sorted) and every directory
/// other than [`RUN_DIRS`] (with a trailing `/`), which counts as foreign.
fn walk(dir: &Path) -> Result<Vec<String>, IoError> {
    fn go(root: &Path, rel: &str, out: &mut Vec<String>) -> Result<(), IoError> {
        let here = if rel.is_empty() { root.to_path_buf() } else { root.join(rel) };
        let rd = std::fs::read_dir(&here).map_err(|e| IoError::io(&here, e))?;
        for entry in rd {
            let entry = entry.map_err(|e| IoError::io(&here, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let path = if rel.is_empty() { name.clone() } else { format!("{rel}/{name}") };
            let ty = entry.file_type().map_err(|e| IoError::io(&entry.path(), e))?;
            if ty.is_dir() && rel.is_empty() && RUN_DIRS.contains(&name.as_str()) {
                go(root, &path, out)?;
            } else if ty.is_dir() {
                out.push(format!("{path}/"));
            } else {
                out.push(path);
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    go(dir, "", &mut out)?;
    out.sort();
    Ok(out)
}

impl Manifest {
    /// The manifest of `dir`, `None` when it has none.
    pub fn read(dir: &Path) -> Result<Option<Manifest>, IoError> {
        let path = dir.join(MANIFEST);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text).map(Some).map_err(|source| IoError::Json { path, source }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(IoError::io(&path, e)),
        }
    }

    /// Lists the run outputs now in `dir` and writes the manifest (atomically).
    pub fn record(dir: &Path) -> Result<Manifest, IoError> {
        let mut files = Vec::new();
        for rel in walk(dir)?.into_iter().filter(|r| is_run_output(r)) {
            let path = dir.join(&rel);
            let bytes = std::fs::metadata(&path).map_err(|e| IoError::io(&path, e))?.len();
            files.push(ManifestEntry { path: rel, bytes });
        }
        let m = Manifest { blaze: format!("blaze {}", env!("CARGO_PKG_VERSION")), files };
        super::write_json_atomic(&dir.join(MANIFEST), &m)?;
        Ok(m)
    }

    /// The first thing in `dir` that removing this manifest's files would not account
    /// for: a file it does not list, one whose size changed since, or a directory of
    /// the user's. `None` when the directory holds only the run's files.
    pub fn foreign(&self, dir: &Path) -> Result<Option<(PathBuf, String)>, IoError> {
        for rel in walk(dir)? {
            if rel == MANIFEST {
                continue;
            }
            let path = dir.join(rel.trim_end_matches('/'));
            match self.files.iter().find(|e| e.path == rel) {
                None => return Ok(Some((path, "not written by the run".into()))),
                Some(e) => {
                    let now = std::fs::metadata(&path).map_err(|err| IoError::io(&path, err))?.len();
                    if now != e.bytes {
                        return Ok(Some((
                            path,
                            format!("changed since the run wrote it ({now} bytes, the manifest says {})", e.bytes),
                        )));
                    }
                }
            }
        }
        Ok(None)
    }

    /// Removes the listed files of `dir`, then the run's directories left empty and the
    /// manifest. Call after [`Manifest::foreign`] found nothing.
    pub fn remove_files(&self, dir: &Path) -> Result<(), IoError> {
        for e in &self.files {
            let path = dir.join(&e.path);
            match std::fs::remove_file(&path) {
                Err(err) if err.kind() != std::io::ErrorKind::NotFound => return Err(IoError::io(&path, err)),
                _ => {}
            }
        }
        for d in RUN_DIRS {
            let path = dir.join(d);
            // Only an empty one goes: `remove_dir` refuses any other.
            let _ = std::fs::remove_dir(&path);
        }
        let path = dir.join(MANIFEST);
        std::fs::remove_file(&path).map_err(|e| IoError::io(&path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_output_names() {
        for ours in [
            "summary.json",
            "snapshots/particles_000100.vtu",
            "plots/kinetic_energy_j.png",
            "frames/frame_000010.png",
            "objects/objects_000001.vtp",
        ] {
            assert!(is_run_output(ours), "{ours}");
        }
        for theirs in [
            "README.md",
            "src/main.rs",
            "snapshots/notes.txt",
            "snapshots/particles_.vtu",
            "plots/a/b.png",
            "frames/frame_12a.png",
            "snapshots/x/particles_1.vtu",
        ] {
            assert!(!is_run_output(theirs), "{theirs}");
        }
    }
}
