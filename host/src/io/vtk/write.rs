//! VTK XML output through `vtkio`: particle snapshots (`.vtu`), their ParaView collection
//! (`.pvd`) and the walls (`.vtp`).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, IOBuffer, PolyDataPiece, UnstructuredGridPiece,
    Version, VertexNumbers, Vtk,
};

use blaze_kernels::math::{Quat, Real, Vec3};

use crate::io::{fmt_f64, write_atomic, IoError, Snapshot};
use crate::shape::{cross, dot, norm, scale, sub, ConvexShape};

/// XML file format version. 1.0 is the first that carries `header_type` (vtkio writes UInt64
/// block headers), which ParaView needs to decode the base64 arrays.
const XML_VERSION: (u8, u8) = (1, 0);

/// A `vtkio` failure; one that comes from the file system (a full disk, a missing
/// permission) is reported as that I/O error, not as vtkio's nested debug text.
fn vtk_err(path: &Path, source: vtkio::Error) -> IoError {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(&source);
    while let Some(e) = cause {
        if let Some(io) = e.downcast_ref::<std::io::Error>() {
            let io = match io.raw_os_error() {
                Some(code) => std::io::Error::from_raw_os_error(code),
                None => std::io::Error::new(io.kind(), io.to_string()),
            };
            return IoError::io(path, io);
        }
        cause = e.source();
    }
    IoError::Vtk { path: path.to_path_buf(), source }
}

/// Writes the model to `path` as VTK XML (inline base64 binary, little endian), atomically.
fn export_xml(path: &Path, vtk: Vtk) -> Result<(), IoError> {
    write_atomic(path, false, |w| {
        vtk.write_xml(&mut *w).map_err(|e| vtk_err(path, e))?;
        w.write_all(b"\n").map_err(|e| IoError::io(path, e))
    })
}

fn new_vtk(data: DataSet) -> Vtk {
    Vtk {
        version: Version::new(XML_VERSION),
        byte_order: ByteOrder::LittleEndian,
        title: String::new(),
        file_path: None,
        data,
    }
}

/// Writes one snapshot as a VTK XML UnstructuredGrid (`.vtu`): points are the particle
/// centres, one `VTK_VERTEX` cell per particle, point data `radius`, `velocity`, `speed`,
/// `angular_velocity`, `type`, `id`. Particles are written in ascending id order, so files
/// compare equal between runs and backends whatever the device order.
pub fn write_snapshot_vtu(path: &Path, s: &Snapshot) -> Result<(), IoError> {
    let n = s.check(path)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by_key(|&i| (s.ids[i], i));

    let mut points = Vec::with_capacity(3 * n);
    let mut radius = Vec::with_capacity(n);
    let mut velocity = Vec::with_capacity(3 * n);
    let mut speed = Vec::with_capacity(n);
    let mut omega = Vec::with_capacity(3 * n);
    let mut types = Vec::with_capacity(n);
    let mut ids = Vec::with_capacity(n);
    for &i in &order {
        let p = s.pos[i];
        let v = s.vel[i];
        let w = s.omega[i];
        points.extend_from_slice(&p[..3]);
        radius.push(p[3]);
        velocity.extend_from_slice(&v[..3]);
        let (vx, vy, vz) = (v[0] as f64, v[1] as f64, v[2] as f64);
        speed.push((vx * vx + vy * vy + vz * vz).sqrt() as Real);
        omega.extend_from_slice(&w[..3]);
        types.push(s.types[i]);
        ids.push(s.ids[i]);
    }

    let piece = UnstructuredGridPiece {
        points: points.into(),
        cells: Cells {
            cell_verts: VertexNumbers::XML { connectivity: (0..n as u64).collect(), offsets: (1..=n as u64).collect() },
            types: vec![CellType::Vertex; n],
        },
        data: Attributes {
            point: vec![
                // First scalars / vectors become ParaView's active arrays.
                Attribute::scalars("radius", 1).with_data(radius),
                Attribute::vectors("velocity").with_data(velocity),
                Attribute::generic("speed", 1).with_data(speed),
                Attribute::generic("angular_velocity", 3).with_data(omega),
                Attribute::generic("type", 1).with_data(types),
                Attribute::generic("id", 1).with_data(ids),
            ],
            cell: Vec::new(),
        },
    };
    export_xml(path, new_vtk(DataSet::inline(piece)))
}

/// Writes the polyhedral particles of a snapshot as VTK XML PolyData (`.vtp`): each
/// particle's faces as polygons at its position and orientation (`shapes[type]`, body
/// frame; spheres have none and are left out, they are in the `.vtu`). Point data:
/// `velocity` of the body at the vertex (v + w x r); cell data: `id`, `type`.
pub fn write_polyhedra_vtp(path: &Path, s: &Snapshot, shapes: &[Option<ConvexShape>]) -> Result<(), IoError> {
    let n = s.check(path)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by_key(|&i| (s.ids[i], i));
    let (mut points, mut velocity, mut connectivity, mut offsets, mut ids, mut types) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &i in &order {
        let Some(Some(shape)) = shapes.get(s.types[i] as usize) else { continue };
        let q = s.orient.get(i).map(|q| Quat::from4(*q)).unwrap_or(Quat::IDENTITY);
        let (x, v, w) = (Vec3::from4(s.pos[i]), Vec3::from4(s.vel[i]), Vec3::from4(s.omega[i]));
        let base = (points.len() / 3) as u64;
        for p in shape.vertices() {
            let r = q.rotate(Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real));
            let (xp, vp) = (x + r, v + w.cross(r));
            points.extend_from_slice(&[xp.x, xp.y, xp.z]);
            velocity.extend_from_slice(&[vp.x, vp.y, vp.z]);
        }
        for f in shape.faces() {
            connectivity.extend(f.vertices.iter().map(|&k| base + k as u64));
            offsets.push(connectivity.len() as u64);
            ids.push(s.ids[i]);
            types.push(s.types[i]);
        }
    }
    let piece = PolyDataPiece {
        points: points.into(),
        polys: if offsets.is_empty() { None } else { Some(VertexNumbers::XML { connectivity, offsets }) },
        data: Attributes {
            point: vec![Attribute::vectors("velocity").with_data(velocity)],
            cell: vec![Attribute::generic("id", 1).with_data(ids), Attribute::generic("type", 1).with_data(types)],
        },
        ..Default::default()
    };
    export_xml(path, new_vtk(DataSet::inline(piece)))
}

struct PvdEntry {
    time: f64,
    /// Path relative to the `.pvd`, with `/` separators.
    file: String,
}

/// A series of snapshots: `DIR/snapshots/particles_<step>.vtu` files (step zero-padded to six
/// digits) and `DIR/particles.pvd`, the ParaView collection listing them with their simulated
/// times, rewritten (atomically) after every snapshot so it can be opened while the run goes.
///
/// Writing a second snapshot at the same step replaces the first (file and `.pvd` entry).
///
/// A scene with polyhedra also gets `snapshots/polyhedra_<step>.vtp` (the shapes as
/// polygon meshes, see [`write_polyhedra_vtp`]) and their collection `DIR/polyhedra.pvd`.
pub struct SnapshotSeries {
    dir: PathBuf,
    pvd_path: PathBuf,
    entries: Vec<PvdEntry>,
    shapes: Vec<Option<ConvexShape>>,
}

impl SnapshotSeries {
    /// Creates `dir/snapshots/` (and `dir`) when missing. Nothing is written until the first
    /// snapshot; the `.pvd` of an earlier run in the same directory is replaced then.
    pub fn new(dir: &Path) -> Result<Self, IoError> {
        let snaps = dir.join("snapshots");
        std::fs::create_dir_all(&snaps).map_err(|source| IoError::CreateDir { path: snaps.clone(), source })?;
        Ok(SnapshotSeries {
            dir: dir.to_path_buf(),
            pvd_path: dir.join("particles.pvd"),
            entries: Vec::new(),
            shapes: Vec::new(),
        })
    }

    /// Like [`SnapshotSeries::new`], continuing the series of `previous_dir` (this
    /// directory, or another when a resumed run writes elsewhere): the snapshots it lists
    /// before `before_step` stay in the collection, as paths relative to `dir`, so the
    /// `.pvd` opens the whole run. A missing or unreadable `.pvd` there gives nothing.
    pub fn continuing(dir: &Path, previous_dir: &Path, before_step: u64) -> Result<Self, IoError> {
        let mut series = Self::new(dir)?;
        let Ok(xml) = std::fs::read_to_string(previous_dir.join("particles.pvd")) else {
            return Ok(series);
        };
        let attr = |line: &str, key: &str| -> Option<String> {
            let at = line.find(&format!(" {key}=\""))? + key.len() + 3;
            Some(line[at..].split('"').next()?.to_string())
        };
        let prefix = relative_path(previous_dir, dir);
        for line in xml.lines().filter(|l| l.trim_start().starts_with("<DataSet ")) {
            let (Some(time), Some(file)) =
                (attr(line, "timestep").and_then(|t| t.parse::<f64>().ok()), attr(line, "file"))
            else {
                continue;
            };
            let file = xml_unescape(&file);
            // The step is the snapshot's number: `.../particles_<step>.vtu`.
            let step = file.rsplit('_').next().and_then(|s| s.strip_suffix(".vtu")).and_then(|s| s.parse::<u64>().ok());
            if step.is_some_and(|s| s < before_step) {
                let file = match &prefix {
                    Some(p) if !p.as_os_str().is_empty() => p.join(&file).to_string_lossy().replace('\\', "/"),
                    _ => file,
                };
                series.entries.push(PvdEntry { time, file });
            }
        }
        Ok(series)
    }

    /// The body-frame shape of each particle type (`None` for spheres): polyhedra are
    /// written as polygon meshes too.
    pub fn with_shapes(mut self, shapes: Vec<Option<ConvexShape>>) -> Self {
        self.shapes = shapes;
        self
    }

    fn has_polyhedra(&self) -> bool {
        self.shapes.iter().any(Option::is_some)
    }

    /// Writes the snapshot's `.vtu`, updates `particles.pvd`, and returns the `.vtu` path.
    pub fn write(&mut self, s: &Snapshot) -> Result<PathBuf, IoError> {
        let name = format!("particles_{:06}.vtu", s.step);
        let path = self.dir.join("snapshots").join(&name);
        write_snapshot_vtu(&path, s)?;
        if self.has_polyhedra() {
            let poly = self.dir.join("snapshots").join(format!("polyhedra_{:06}.vtp", s.step));
            write_polyhedra_vtp(&poly, s, &self.shapes)?;
        }
        let file = format!("snapshots/{name}");
        match self.entries.iter_mut().find(|e| e.file == file) {
            Some(e) => e.time = s.time,
            None => self.entries.push(PvdEntry { time: s.time, file }),
        }
        self.write_pvd(&self.pvd_path, |f| f.to_string())?;
        if self.has_polyhedra() {
            let to_poly = |f: &str| f.replace("particles_", "polyhedra_").replace(".vtu", ".vtp");
            self.write_pvd(&self.dir.join("polyhedra.pvd"), to_poly)?;
        }
        Ok(path)
    }

    /// Path of the collection file, `DIR/particles.pvd`.
    pub fn pvd_path(&self) -> &Path {
        &self.pvd_path
    }

    /// Number of snapshots listed in the collection.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True before the first snapshot.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    fn write_pvd(&self, path: &Path, file: impl Fn(&str) -> String) -> Result<(), IoError> {
        let mut xml = String::with_capacity(128 + 96 * self.entries.len());
        xml.push_str("<?xml version=\"1.0\"?>\n");
        xml.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
        xml.push_str("  <Collection>\n");
        for e in &self.entries {
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
                fmt_f64(e.time),
                xml_escape(&file(&e.file))
            );
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(path, false, |w| w.write_all(xml.as_bytes()).map_err(|e| IoError::io(path, e)))
    }
}

fn xml_unescape(s: &str) -> String {
    s.replace("&quot;", "\"").replace("&apos;", "'").replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&")
}

/// `target` as a path relative to `base` (both directories that exist), `None` when
/// either cannot be resolved.
fn relative_path(target: &Path, base: &Path) -> Option<PathBuf> {
    let (t, b) = (target.canonicalize().ok()?, base.canonicalize().ok()?);
    let (tc, bc): (Vec<_>, Vec<_>) = (t.components().collect(), b.components().collect());
    let common = tc.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    let mut rel = PathBuf::new();
    for _ in common..bc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c);
    }
    Some(rel)
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

fn positive_finite(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// The polygon where the plane through `point` with normal `normal` cuts the box
/// `[bounds_min, bounds_max]`: 3 to 6 vertices, ordered counter-clockwise seen from the side
/// the normal points to (so the polygon's right-hand normal is `normal`). A plane lying on a
/// box face gives that face. Empty when the plane misses the box or only touches an edge or
/// corner, when `normal` is zero, or when the box is degenerate.
pub fn clip_plane_to_box(
    point: [f64; 3],
    normal: [f64; 3],
    bounds_min: [f64; 3],
    bounds_max: [f64; 3],
) -> Vec<[f64; 3]> {
    let len = norm(normal);
    if !positive_finite(len) {
        return Vec::new();
    }
    let n = scale(normal, 1.0 / len);
    let diag = norm(sub(bounds_max, bounds_min));
    if !positive_finite(diag) || (0..3).any(|k| bounds_max[k] < bounds_min[k]) {
        return Vec::new();
    }
    let eps = 1e-9 * diag;

    let corner = |i: usize| -> [f64; 3] {
        let mut c = [0.0; 3];
        for (k, ck) in c.iter_mut().enumerate() {
            *ck = if i >> k & 1 == 1 { bounds_max[k] } else { bounds_min[k] };
        }
        c
    };
    let corners: Vec<[f64; 3]> = (0..8).map(corner).collect();
    let d: Vec<f64> = corners.iter().map(|&c| dot(n, sub(c, point))).collect();

    let mut pts: Vec<[f64; 3]> = Vec::with_capacity(12);
    let mut push = |p: [f64; 3]| {
        if !pts.iter().any(|q| norm(sub(*q, p)) <= eps) {
            pts.push(p);
        }
    };
    for i in 0..8 {
        if d[i].abs() <= eps {
            push(corners[i]);
        }
    }
    for i in 0..8 {
        for k in 0..3 {
            if i >> k & 1 == 1 {
                continue;
            }
            let j = i | 1 << k;
            let (di, dj) = (d[i], d[j]);
            if (di > eps && dj < -eps) || (di < -eps && dj > eps) {
                // The edge runs along axis k only, so the other two coordinates stay exact.
                let t = di / (di - dj);
                let mut p = corners[i];
                p[k] = corners[i][k] + t * (corners[j][k] - corners[i][k]);
                push(p);
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }

    // Order around the normal: basis (u, v) of the plane with u x v = n.
    let axis = {
        let a = [n[0].abs(), n[1].abs(), n[2].abs()];
        let k = if a[0] <= a[1] && a[0] <= a[2] {
            0
        } else if a[1] <= a[2] {
            1
        } else {
            2
        };
        let mut e = [0.0; 3];
        e[k] = 1.0;
        e
    };
    let u = cross(axis, n);
    let u = scale(u, 1.0 / norm(u));
    let v = cross(n, u);
    let inv = 1.0 / pts.len() as f64;
    let c = pts.iter().fold([0.0; 3], |acc, p| [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]]);
    let c = scale(c, inv);
    let mut keyed: Vec<(f64, [f64; 3])> = pts
        .into_iter()
        .map(|p| {
            let r = sub(p, c);
            (dot(r, v).atan2(dot(r, u)), p)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, p)| p).collect()
}

/// Writes the walls as VTK XML PolyData (`.vtp`): each infinite plane `(point, unit normal)`
/// becomes one polygon, the plane clipped to the box `[bounds_min, bounds_max]` (see
/// [`clip_plane_to_box`]). Cell data: `wall` (index into `planes`) and `normal`. Planes that
/// miss the box are left out.
pub fn write_walls_vtp(
    path: &Path,
    planes: &[([f64; 3], [f64; 3])],
    bounds_min: [f64; 3],
    bounds_max: [f64; 3],
) -> Result<(), IoError> {
    let invalid = |reason: String| IoError::InvalidInput { path: path.to_path_buf(), reason };
    let finite = |a: [f64; 3]| a.iter().all(|x| x.is_finite());
    if !finite(bounds_min) || !finite(bounds_max) || (0..3).any(|k| bounds_max[k] < bounds_min[k]) {
        return Err(invalid(format!("bounds min {bounds_min:?} / max {bounds_max:?} are not a finite box")));
    }
    let mut points = Vec::new();
    let mut connectivity = Vec::new();
    let mut offsets = Vec::new();
    let mut wall = Vec::new();
    let mut normals = Vec::new();
    for (w, &(p, nrm)) in planes.iter().enumerate() {
        let len = norm(nrm);
        if !positive_finite(len) || !finite(p) {
            return Err(invalid(format!("wall {w}: point {p:?} / normal {nrm:?} do not define a plane")));
        }
        let poly = clip_plane_to_box(p, nrm, bounds_min, bounds_max);
        if poly.is_empty() {
            continue;
        }
        for q in &poly {
            connectivity.push((points.len() / 3) as u64);
            points.extend_from_slice(q);
        }
        offsets.push(connectivity.len() as u64);
        wall.push(w as i32);
        normals.extend_from_slice(&scale(nrm, 1.0 / len));
    }
    let piece = PolyDataPiece {
        points: IOBuffer::F64(points),
        polys: if offsets.is_empty() { None } else { Some(VertexNumbers::XML { connectivity, offsets }) },
        data: Attributes {
            point: Vec::new(),
            cell: vec![Attribute::generic("wall", 1).with_data(wall), Attribute::normals("normal").with_data(normals)],
        },
        ..Default::default()
    };
    export_xml(path, new_vtk(DataSet::inline(piece)))
}

/// Writes boundary objects as VTK XML PolyData (`.vtp`): each object's surface in its current
/// pose ([`crate::objects::ObjectTable::surface`], scene coordinates), cylinders and cones with
/// 48 facets around. Objects whose row is not active are left out. Cell data: `object`
/// (index into the scene's `objects`).
pub fn write_objects_vtp(
    path: &Path,
    table: &crate::objects::ObjectTable,
    rows: &[blaze_kernels::objects::WallObject],
    origin: [f64; 3],
) -> Result<(), IoError> {
    let mut posed = table.clone();
    posed.rows = rows.to_vec();
    let (mut points, mut connectivity, mut offsets, mut object) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (o, row) in rows.iter().enumerate() {
        if !row.active() {
            continue;
        }
        let (pts, polys) = posed.surface(o, origin, 48);
        let base = (points.len() / 3) as u64;
        for p in &pts {
            points.extend_from_slice(p);
        }
        for poly in polys {
            connectivity.extend(poly.iter().map(|&k| base + k as u64));
            offsets.push(connectivity.len() as u64);
            object.push(o as i32);
        }
    }
    let piece = PolyDataPiece {
        points: IOBuffer::F64(points),
        polys: if offsets.is_empty() { None } else { Some(VertexNumbers::XML { connectivity, offsets }) },
        data: Attributes { point: Vec::new(), cell: vec![Attribute::generic("object", 1).with_data(object)] },
        ..Default::default()
    };
    export_xml(path, new_vtk(DataSet::inline(piece)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::TempDir;
    use vtkio::model::Piece;

    fn read_ugrid(path: &Path) -> UnstructuredGridPiece {
        let vtk = Vtk::import(path).expect("vtkio reads the file back");
        match vtk.data {
            DataSet::UnstructuredGrid { mut pieces, .. } => match pieces.remove(0) {
                Piece::Inline(p) => *p,
                _ => panic!("expected an inline piece"),
            },
            other => panic!("expected an UnstructuredGrid, got {other:?}"),
        }
    }

    fn array<'a>(attrs: &'a [Attribute], name: &str) -> &'a IOBuffer {
        attrs
            .iter()
            .find_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => Some(&d.data),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no array {name}"))
    }

    struct Owned {
        pos: Vec<[Real; 4]>,
        vel: Vec<[Real; 4]>,
        omega: Vec<[Real; 4]>,
        ids: Vec<u32>,
        types: Vec<u32>,
    }

    /// Five particles in shuffled (device) order.
    fn five() -> Owned {
        let ids = vec![3, 0, 4, 1, 2];
        let pos =
            ids.iter().map(|&i| [i as Real, 10.0 + i as Real, -0.5 * i as Real, 0.01 * (i + 1) as Real]).collect();
        let vel = ids.iter().map(|&i| [3.0, 4.0 * i as Real, 0.0, 0.0]).collect();
        let omega = ids.iter().map(|&i| [0.0, 0.0, i as Real, 0.0]).collect();
        let types = ids.iter().map(|&i| i % 2).collect();
        Owned { pos, vel, omega, ids, types }
    }

    fn snap(o: &Owned, step: u64, time: f64) -> Snapshot<'_> {
        Snapshot { time, step, pos: &o.pos, vel: &o.vel, omega: &o.omega, orient: &[], ids: &o.ids, types: &o.types }
    }

    #[test]
    fn a_full_disk_is_reported_as_an_io_error() {
        let inner = std::io::Error::from_raw_os_error(28);
        let e = vtk_err(Path::new("out/x.vtu"), vtkio::Error::IO(inner));
        assert_eq!(e.to_string(), format!("I/O error on out/x.vtu: {}", std::io::Error::from_raw_os_error(28)));
        assert!(!e.to_string().contains("Os {"), "{e}");
    }

    #[test]
    fn snapshot_round_trips_through_vtkio_in_id_order() {
        let dir = TempDir::new("vtu");
        let path = dir.0.join("p.vtu");
        let o = five();
        write_snapshot_vtu(&path, &snap(&o, 7, 0.25)).unwrap();

        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("type=\"UnstructuredGrid\""));
        assert!(text.contains("version=\"1.0\""));
        assert!(text.contains("header_type=\"UInt64\""));

        let piece = read_ugrid(&path);
        let pts = piece.points.clone().cast_into::<Real>().unwrap();
        let want: Vec<Real> = (0..5).flat_map(|i| [i as Real, 10.0 + i as Real, -0.5 * i as Real]).collect();
        assert_eq!(pts, want);
        assert_eq!(piece.cells.types, vec![CellType::Vertex; 5]);
        let (conn, offs) = piece.cells.cell_verts.clone().into_xml();
        assert_eq!(conn, vec![0, 1, 2, 3, 4]);
        assert_eq!(offs, vec![1, 2, 3, 4, 5]);

        let p = &piece.data.point;
        let radius = array(p, "radius").clone().cast_into::<Real>().unwrap();
        let want_r: Vec<Real> = (0..5).map(|i| 0.01 * (i + 1) as Real).collect();
        assert_eq!(radius, want_r);
        assert_eq!(array(p, "id"), &IOBuffer::U32(vec![0, 1, 2, 3, 4]));
        assert_eq!(array(p, "type"), &IOBuffer::U32(vec![0, 1, 0, 1, 0]));
        let speed = array(p, "speed").clone().cast_into::<Real>().unwrap();
        assert_eq!(speed[1], 5.0); // |(3, 4, 0)|
        let v = array(p, "velocity").clone().cast_into::<Real>().unwrap();
        assert_eq!(v.len(), 15);
        assert_eq!(&v[3..6], &[3.0, 4.0, 0.0]);
        let w = array(p, "angular_velocity").clone().cast_into::<Real>().unwrap();
        assert_eq!(&w[6..9], &[0.0, 0.0, 2.0]);

        // Device order does not matter: the same particles shuffled give the same bytes.
        let mut o2 = five();
        o2.pos.reverse();
        o2.vel.reverse();
        o2.omega.reverse();
        o2.ids.reverse();
        o2.types.reverse();
        let path2 = dir.0.join("p2.vtu");
        write_snapshot_vtu(&path2, &snap(&o2, 7, 0.25)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&path2).unwrap());
    }

    #[test]
    fn empty_snapshot_writes() {
        let dir = TempDir::new("vtu0");
        let path = dir.0.join("empty.vtu");
        let s = Snapshot { time: 0.0, step: 0, pos: &[], vel: &[], omega: &[], orient: &[], ids: &[], types: &[] };
        write_snapshot_vtu(&path, &s).unwrap();
        let piece = read_ugrid(&path);
        assert_eq!(piece.num_points(), 0);
    }

    #[test]
    fn mismatched_snapshot_is_rejected_with_path() {
        let dir = TempDir::new("vtubad");
        let path = dir.0.join("bad.vtu");
        let o = five();
        let mut s = snap(&o, 0, 0.0);
        s.ids = &o.ids[..4];
        let err = write_snapshot_vtu(&path, &s).unwrap_err();
        assert!(matches!(err, IoError::InvalidSnapshot { .. }));
        assert_eq!(err.path(), path.as_path());
        assert!(!path.exists());
    }

    #[test]
    fn series_pvd_lists_both_snapshots() {
        let dir = TempDir::new("pvd");
        let o = five();
        let mut series = SnapshotSeries::new(&dir.0).unwrap();
        let a = series.write(&snap(&o, 0, 0.0)).unwrap();
        let b = series.write(&snap(&o, 123, 1.5e-7)).unwrap();
        assert_eq!(a, dir.0.join("snapshots/particles_000000.vtu"));
        assert_eq!(b, dir.0.join("snapshots/particles_000123.vtu"));
        assert!(a.is_file() && b.is_file());
        let pvd = std::fs::read_to_string(dir.0.join("particles.pvd")).unwrap();
        assert!(pvd.contains("<VTKFile type=\"Collection\""), "{pvd}");
        assert!(pvd.contains("timestep=\"0\""), "{pvd}");
        assert!(pvd.contains("file=\"snapshots/particles_000000.vtu\""), "{pvd}");
        assert!(pvd.contains("timestep=\"1.5e-7\""), "{pvd}");
        assert!(pvd.contains("file=\"snapshots/particles_000123.vtu\""), "{pvd}");
        assert_eq!(pvd.matches("<DataSet ").count(), 2);
        // Same step again replaces, does not duplicate.
        series.write(&snap(&o, 123, 2.0e-7)).unwrap();
        let pvd = std::fs::read_to_string(series.pvd_path()).unwrap();
        assert_eq!(pvd.matches("<DataSet ").count(), 2);
        assert!(pvd.contains("timestep=\"2e-7\""), "{pvd}");
        // No temp files left behind.
        for d in [dir.0.clone(), dir.0.join("snapshots")] {
            for e in std::fs::read_dir(d).unwrap() {
                let name = e.unwrap().file_name().into_string().unwrap();
                assert!(!name.starts_with('.'), "left over {name}");
            }
        }
    }

    fn on_face(p: [f64; 3], lo: [f64; 3], hi: [f64; 3], k: usize) -> bool {
        p[k] == lo[k] || p[k] == hi[k]
    }

    #[test]
    fn axis_plane_clips_to_quad_on_box_faces() {
        let (lo, hi) = ([0.0, -1.0, 0.0], [2.0, 1.0, 3.0]);
        let q = clip_plane_to_box([0.3, 0.0, 1.25], [0.0, 0.0, 1.0], lo, hi);
        assert_eq!(q.len(), 4, "{q:?}");
        for p in &q {
            assert_eq!(p[2], 1.25);
            assert!(on_face(*p, lo, hi, 0) && on_face(*p, lo, hi, 1), "{p:?}");
        }
        assert_eq!(polygon_normal(&q), [0.0, 0.0, 1.0]);
        // A wall lying on a box face (the usual case) gives that face.
        let floor = clip_plane_to_box([5.0, 5.0, 0.0], [0.0, 0.0, 1.0], lo, hi);
        assert_eq!(floor.len(), 4, "{floor:?}");
        assert!(floor.iter().all(|p| p[2] == 0.0));
        let side = clip_plane_to_box([2.0, 0.0, 0.0], [-1.0, 0.0, 0.0], lo, hi);
        assert_eq!(side.len(), 4);
        assert_eq!(polygon_normal(&side), [-1.0, 0.0, 0.0]);
        // Missing the box: nothing.
        assert!(clip_plane_to_box([0.0, 0.0, 5.0], [0.0, 0.0, 1.0], lo, hi).is_empty());
    }

    #[test]
    fn oblique_planes_give_triangle_and_hexagon() {
        let (lo, hi) = ([0.0; 3], [1.0; 3]);
        let n = [1.0, 1.0, 1.0];
        let hex = clip_plane_to_box([0.5; 3], n, lo, hi);
        assert_eq!(hex.len(), 6, "{hex:?}");
        let tri = clip_plane_to_box([0.5, 0.0, 0.0], n, lo, hi);
        assert_eq!(tri.len(), 3, "{tri:?}");
        for poly in [&hex, &tri] {
            let pn = polygon_normal(poly);
            let c = dot(pn, n) / norm(n);
            assert!((c - 1.0).abs() < 1e-12, "{pn:?}");
            for p in poly.iter() {
                assert!((dot(sub(*p, poly[0]), n)).abs() < 1e-12);
            }
        }
    }

    /// Unit normal by Newell's method (right-hand rule over the vertex order).
    fn polygon_normal(p: &[[f64; 3]]) -> [f64; 3] {
        let s = crate::shape::polygon_area_normal(p);
        let l = norm(s);
        scale(s, 1.0 / l)
    }

    #[test]
    fn walls_vtp_round_trips() {
        let dir = TempDir::new("vtp");
        let path = dir.0.join("walls.vtp");
        let (lo, hi) = ([0.0; 3], [1.0, 2.0, 3.0]);
        let planes = [
            ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 0.0, 9.0], [0.0, 0.0, -1.0]), // outside: skipped
            ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        ];
        write_walls_vtp(&path, &planes, lo, hi).unwrap();
        let vtk = Vtk::import(&path).unwrap();
        let piece = match vtk.data {
            DataSet::PolyData { mut pieces, .. } => match pieces.remove(0) {
                Piece::Inline(p) => *p,
                _ => panic!(),
            },
            _ => panic!(),
        };
        assert_eq!(piece.num_points(), 8);
        assert_eq!(piece.num_polys(), 2);
        let (_, offs) = piece.polys.clone().unwrap().into_xml();
        assert_eq!(offs, vec![4, 8]);
        assert_eq!(array(&piece.data.cell, "wall"), &IOBuffer::I32(vec![0, 2]));
        let bad = write_walls_vtp(&path, &[([0.0; 3], [0.0; 3])], lo, hi).unwrap_err();
        assert_eq!(bad.path(), path.as_path());
    }
}
