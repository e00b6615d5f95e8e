//! STL triangle meshes (ASCII or binary) for mesh boundary objects, read with `stl_io`.
//!
//! The triangles come back unindexed, in file order, as `[[f64; 3]; 3]` corners multiplied
//! by a scale factor (for example 1e-3 for a CAD file in millimetres). Vertex winding is
//! kept as in the file; the file's stored facet normals are ignored (many exporters write
//! zeros), the contact code derives normals from the corners.

use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};

/// One triangle: three corners (m, after scaling).
pub type Triangle = [[f64; 3]; 3];

/// A triangle is degenerate when its height over its longest edge is below this: a zero
/// or sliver triangle has no usable normal in `f32` (machine epsilon 1.2e-7).
pub const MIN_ASPECT: f64 = 1e-6;

/// Why an STL file could not be used. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum StlError {
    /// The file could not be opened or is not valid ASCII or binary STL.
    #[error("cannot read STL file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the reader reported.
        source: std::io::Error,
    },
    /// The file's bytes are not STL: empty, too short, a binary triangle count that does
    /// not match the file's length, or ASCII that does not parse.
    #[error("STL file {path}: {problem}; export the mesh again as ASCII or binary STL")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The scale factor is not a finite positive number.
    #[error("STL file {path}: scale factor {scale} must be finite and > 0")]
    BadScale {
        /// The file.
        path: PathBuf,
        /// The scale given.
        scale: f64,
    },
    /// The file holds no triangles.
    #[error("STL file {path} contains no triangles")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A corner coordinate is NaN or infinite.
    #[error("STL file {path}: triangle {index} has a non-finite coordinate")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Index of the triangle in file order (from 0).
        index: usize,
    },
    /// A triangle has (nearly) zero area: coincident or collinear corners.
    #[error(
        "STL file {path}: triangle {index} is degenerate (height / longest edge = {aspect:.3e} < {MIN_ASPECT:e}; \
         corners {corners:?})"
    )]
    Degenerate {
        /// The file.
        path: PathBuf,
        /// Index of the triangle in file order (from 0).
        index: usize,
        /// Its height over its longest edge (0 for coincident corners).
        aspect: f64,
        /// Its corners after scaling.
        corners: Triangle,
    },
}

/// Reads the STL file at `path` (ASCII or binary, detected from the content) and returns
/// its triangles with every coordinate multiplied by `scale`.
pub fn load_stl(path: &Path, scale: f64) -> Result<Vec<Triangle>, StlError> {
    let file = File::open(path).map_err(|source| StlError::Read { path: path.to_path_buf(), source })?;
    read_stl(&mut BufReader::new(file), path, scale)
}

/// [`load_stl`] from any reader; `path` only names the source in errors.
pub fn read_stl<R: Read + Seek>(reader: &mut R, path: &Path, scale: f64) -> Result<Vec<Triangle>, StlError> {
    let named = |source| StlError::Read { path: path.to_path_buf(), source };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(StlError::BadScale { path: path.to_path_buf(), scale });
    }
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes).map_err(named)?;
    let malformed = |problem: String| StlError::Malformed { path: path.to_path_buf(), problem };
    // Binary STL: an 80-byte header, a u32 triangle count, 50 bytes per triangle.
    let binary_count = bytes.get(80..).and_then(|b| crate::codec::Reader::new(b).get::<u32>()).map(u64::from);
    let binary_fits = binary_count.is_some_and(|n| 84 + 50 * n == bytes.len() as u64);
    let ascii = bytes.trim_ascii_start().starts_with(b"solid");
    if bytes.is_empty() {
        return Err(malformed("the file is empty (0 bytes)".into()));
    }
    if !binary_fits && !ascii {
        return Err(malformed(match binary_count {
            None => format!("{} bytes, too short for binary STL (84 bytes at least) and not ASCII STL (which starts with `solid`)", bytes.len()),
            Some(n) => format!(
                "not ASCII STL (which starts with `solid`), and as binary STL its header says {n} triangles, which take {} bytes, \
                 but the file has {}: it is truncated, has bytes appended or is not an STL file",
                84 + 50 * n,
                bytes.len()
            ),
        }));
    }
    let as_stl = |e: std::io::Error| {
        if binary_fits {
            named(e)
        } else {
            malformed(format!("not valid ASCII STL ({e})"))
        }
    };
    let mut cursor = std::io::Cursor::new(&bytes[..]);
    let mut out = Vec::new();
    for (index, t) in stl_io::create_stl_reader(&mut cursor).map_err(as_stl)?.enumerate() {
        let t = t.map_err(as_stl)?;
        let corners = t.vertices.map(|v| v.0.map(|c| f64::from(c) * scale));
        if corners.iter().flatten().any(|c| !c.is_finite()) {
            return Err(StlError::NonFinite { path: path.to_path_buf(), index });
        }
        let aspect = aspect(&corners);
        if aspect.is_nan() || aspect < MIN_ASPECT {
            return Err(StlError::Degenerate { path: path.to_path_buf(), index, aspect, corners });
        }
        out.push(corners);
    }
    if out.is_empty() {
        return Err(StlError::Empty { path: path.to_path_buf() });
    }
    Ok(out)
}

/// Height over longest edge: 2 area / longest edge^2 (0 when all corners coincide).
fn aspect(t: &Triangle) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let len2 = |a: [f64; 3]| a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    let (e0, e1, e2) = (sub(t[1], t[0]), sub(t[2], t[1]), sub(t[0], t[2]));
    let longest2 = len2(e0).max(len2(e1)).max(len2(e2));
    if longest2 == 0.0 {
        return 0.0;
    }
    let c = [e0[1] * e1[2] - e0[2] * e1[1], e0[2] * e1[0] - e0[0] * e1[2], e0[0] * e1[1] - e0[1] * e1[0]];
    len2(c).sqrt() / longest2
}

#[cfg(test)]
mod tests {
    use super::*;
    use stl_io::{Normal, Vertex};

    /// A unit right tetrahedron's four faces, outward winding.
    fn tetra() -> Vec<[[f32; 3]; 3]> {
        let (o, x, y, z) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        vec![[o, y, x], [o, x, z], [o, z, y], [x, y, z]]
    }

    fn ascii(tris: &[[[f32; 3]; 3]]) -> String {
        let mut s = String::from("solid tetra\n");
        for t in tris {
            s += "  facet normal 0 0 0\n    outer loop\n";
            for v in t {
                s += &format!("      vertex {} {} {}\n", v[0], v[1], v[2]);
            }
            s += "    endloop\n  endfacet\n";
        }
        s + "endsolid tetra\n"
    }

    fn binary(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mesh: Vec<stl_io::Triangle> = tris
            .iter()
            .map(|t| stl_io::Triangle { normal: Normal::new([0.0; 3]), vertices: t.map(Vertex::new) })
            .collect();
        let mut bytes = Vec::new();
        stl_io::write_stl(&mut bytes, mesh.iter()).unwrap();
        bytes
    }

    fn expected(scale: f64) -> Vec<Triangle> {
        tetra().iter().map(|t| t.map(|v| v.map(|c| f64::from(c) * scale))).collect()
    }

    #[test]
    fn ascii_and_binary_files_read_back_scaled_in_file_order() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("tetra_ascii.stl");
        let b = dir.path().join("tetra_binary.stl");
        std::fs::write(&a, ascii(&tetra())).unwrap();
        std::fs::write(&b, binary(&tetra())).unwrap();
        // Corners are 0 or 1 (exact in f32), so the scaled values compare exactly.
        assert_eq!(load_stl(&a, 1e-3).unwrap(), expected(1e-3));
        assert_eq!(load_stl(&b, 2.0).unwrap(), expected(2.0));
    }

    #[test]
    fn empty_degenerate_and_missing_files_are_rejected_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.stl");
        std::fs::write(&empty, binary(&[])).unwrap();
        let e = load_stl(&empty, 1.0).unwrap_err();
        assert!(matches!(e, StlError::Empty { .. }), "{e}");
        assert!(e.to_string().contains("empty.stl"), "{e}");

        let flat = dir.path().join("flat.stl");
        let mut tris = tetra();
        tris.push([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]);
        std::fs::write(&flat, ascii(&tris)).unwrap();
        let e = load_stl(&flat, 1.0).unwrap_err();
        assert!(matches!(e, StlError::Degenerate { index: 4, .. }), "{e}");
        assert!(e.to_string().contains("flat.stl") && e.to_string().contains("triangle 4"), "{e}");

        let e = load_stl(&dir.path().join("missing.stl"), 1.0).unwrap_err();
        assert!(matches!(e, StlError::Read { .. }) && e.to_string().contains("missing.stl"), "{e}");

        // Garbage, an empty file and a binary file whose count does not match its length.
        let cases: [(&str, Vec<u8>, &str); 4] = [
            ("zero.stl", Vec::new(), "the file is empty (0 bytes)"),
            ("short.stl", b"hello".to_vec(), "5 bytes, too short for binary STL"),
            ("garbage.stl", vec![7u8; 300], "its header says 117901063 triangles"),
            (
                "cut.stl",
                binary(&tetra())[..150].to_vec(),
                "says 4 triangles, which take 284 bytes, but the file has 150",
            ),
        ];
        for (name, bytes, expect) in cases {
            let f = dir.path().join(name);
            std::fs::write(&f, bytes).unwrap();
            let e = load_stl(&f, 1.0).unwrap_err().to_string();
            assert!(
                e.contains(name) && e.contains(expect) && e.ends_with("export the mesh again as ASCII or binary STL"),
                "{e}"
            );
            assert!(!e.contains("failed to fill whole buffer"), "{e}");
        }
        let bad_ascii = dir.path().join("bad_ascii.stl");
        std::fs::write(&bad_ascii, "solid x\n  facet normal 0 0 0\n    outer loop\n      vertex 1 2\n").unwrap();
        let e = load_stl(&bad_ascii, 1.0).unwrap_err().to_string();
        assert!(e.contains("bad_ascii.stl: not valid ASCII STL"), "{e}");

        let good = dir.path().join("good.stl");
        std::fs::write(&good, binary(&tetra())).unwrap();
        assert!(matches!(load_stl(&good, 0.0), Err(StlError::BadScale { .. })));
        assert!(matches!(load_stl(&good, f64::NAN), Err(StlError::BadScale { .. })));
    }
}
