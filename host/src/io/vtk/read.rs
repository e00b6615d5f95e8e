//! Reading back the VTK files a run writes: particle snapshots (`.vtu`), walls, polyhedra
//! and objects (`.vtp`), and the times a `.pvd` collection lists, for `blaze render`,
//! `blaze animate` and for continuing a run's series.

use std::path::{Path, PathBuf};

use blaze_kernels::math::Real;
use vtkio::model::{Attribute, DataSet, IOBuffer, Piece, Vtk};

use crate::io::{IoError, Snapshot};
use crate::shape::{norm, polygon_area_normal, scale};

/// `a` scaled to unit length.
pub(crate) fn normalize(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / norm(a))
}

/// `true` when every coordinate is finite.
pub(crate) fn finite3(a: [f64; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

/// One face of a polyhedral particle at its pose (scene coordinates).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleFace {
    /// The particle's global id (matched against the snapshot's ids for its colour).
    pub id: u32,
    /// The particle's type.
    pub ty: u32,
    /// The particle's velocity (m/s): used for the colour when the snapshot lacks the id.
    pub vel: [f64; 3],
    /// The face's vertices in loop order (a convex polygon).
    pub verts: Vec<[f64; 3]>,
}

/// One polygon of a boundary object's surface (scene coordinates).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjectPolygon {
    /// Index of the object in the scene's `objects`.
    pub object: i32,
    /// The vertices in loop order.
    pub verts: Vec<[f64; 3]>,
}

/// A snapshot read from a `.vtu` (owned arrays); [`SnapshotData::as_snapshot`] borrows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SnapshotData {
    /// Simulated time (s); NaN when unknown (no `particles.pvd` lists the file).
    pub time: f64,
    /// Step (from the `particles_NNNNNN.vtu` name; 0 when the name has none).
    pub step: u64,
    /// x, y, z, radius (m).
    pub pos: Vec<[Real; 4]>,
    /// Velocity (m/s), w = 0.
    pub vel: Vec<[Real; 4]>,
    /// Angular velocity (rad/s), w = 0.
    pub omega: Vec<[Real; 4]>,
    /// Global ids.
    pub ids: Vec<u32>,
    /// Type indices.
    pub types: Vec<u32>,
}

impl SnapshotData {
    /// The borrowed view the writers and the renderer take.
    pub fn as_snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            time: self.time,
            step: self.step,
            pos: &self.pos,
            vel: &self.vel,
            omega: &self.omega,
            orient: &[],
            ids: &self.ids,
            types: &self.types,
        }
    }
}

/// Imports a VTK file: a missing or unreadable file is an [`IoError::Io`], a file vtkio
/// cannot parse an [`IoError::InvalidInput`] (both name `path`).
fn import_vtk(path: &Path) -> Result<Vtk, IoError> {
    std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    Vtk::import(path).map_err(|e| IoError::InvalidInput {
        path: path.to_path_buf(),
        reason: format!("cannot read it as VTK XML: {e}"),
    })
}

fn find_array(attrs: &[Attribute], name: &str) -> Option<(IOBuffer, usize)> {
    attrs.iter().find_map(|a| match a {
        Attribute::DataArray(d) if d.name == name => Some((d.data.clone(), d.num_comp())),
        _ => None,
    })
}

/// Reads a particle snapshot written by [`super::write_snapshot_vtu`] (point arrays `radius`,
/// `velocity`, `angular_velocity`, `type`, `id`). The step comes from the file name
/// (`particles_000500.vtu`), the time from a `particles.pvd` in the file's directory or the
/// one above that lists it. Errors name `path`.
pub fn read_snapshot_vtu(path: &Path) -> Result<SnapshotData, IoError> {
    let invalid = |reason: String| IoError::InvalidInput { path: path.to_path_buf(), reason };
    let vtk = import_vtk(path)?;
    let piece = match vtk.data {
        DataSet::UnstructuredGrid { mut pieces, .. } if !pieces.is_empty() => match pieces.remove(0) {
            Piece::Inline(p) => *p,
            _ => return Err(invalid("expected an inline UnstructuredGrid piece".into())),
        },
        _ => return Err(invalid("not a VTK UnstructuredGrid (.vtu) with a piece".into())),
    };
    let points: Vec<Real> = piece.points.cast_into().ok_or_else(|| invalid("points are not numbers".into()))?;
    let n = points.len() / 3;
    if 3 * n != points.len() {
        return Err(invalid(format!("{} point coordinates is not a multiple of 3", points.len())));
    }
    let attrs = &piece.data.point;
    let get = |name: &str, comps: usize, required: bool| -> Result<Option<Vec<f64>>, IoError> {
        match find_array(attrs, name) {
            None if required => Err(invalid(format!("no point array `{name}`"))),
            None => Ok(None),
            Some((buf, nc)) => {
                let v: Vec<f64> = buf.cast_into().ok_or_else(|| invalid(format!("array `{name}` is not numeric")))?;
                if nc != comps || v.len() != comps * n {
                    return Err(invalid(format!(
                        "array `{name}` has {} values in {nc} components, expected {} ({n} points x {comps})",
                        v.len(),
                        comps * n
                    )));
                }
                Ok(Some(v))
            }
        }
    };
    let radius = get("radius", 1, true)?.unwrap_or_default();
    let vel = get("velocity", 3, false)?;
    let omega = get("angular_velocity", 3, false)?;
    let types = get("type", 1, false)?;
    let ids = get("id", 1, false)?;
    let vec4 = |v: &Option<Vec<f64>>| -> Vec<[Real; 4]> {
        match v {
            Some(v) => v.chunks_exact(3).map(|c| [c[0] as Real, c[1] as Real, c[2] as Real, 0.0]).collect(),
            None => vec![[0.0; 4]; n],
        }
    };
    let pos = points.chunks_exact(3).zip(&radius).map(|(c, &r)| [c[0], c[1], c[2], r as Real]).collect();
    let step = step_from_name(path).unwrap_or(0);
    Ok(SnapshotData {
        time: time_from_pvd(path).unwrap_or(f64::NAN),
        step,
        pos,
        vel: vec4(&vel),
        omega: vec4(&omega),
        ids: match ids {
            Some(v) => v.iter().map(|&x| x as u32).collect(),
            None => (0..n as u32).collect(),
        },
        types: match types {
            Some(v) => v.iter().map(|&x| x as u32).collect(),
            None => vec![0; n],
        },
    })
}

/// `particles_000500.vtu` -> 500.
fn step_from_name(path: &Path) -> Option<u64> {
    let stem = path.file_stem()?.to_str()?;
    let digits = stem.rsplit('_').next()?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The `timestep` of the `<DataSet ... file="...NAME"/>` entry for `path` in a
/// `particles.pvd` next to it or one directory up.
fn time_from_pvd(path: &Path) -> Option<f64> {
    let name = path.file_name()?.to_str()?;
    let dir = path.parent()?;
    let dirs = [Some(dir), dir.parent()];
    for d in dirs.into_iter().flatten() {
        let d = if d.as_os_str().is_empty() { Path::new(".") } else { d };
        let Ok(text) = std::fs::read_to_string(d.join("particles.pvd")) else {
            continue;
        };
        for line in text.lines() {
            let Some(file) = xml_attr(line, "file") else {
                continue;
            };
            if file == name || file.ends_with(&format!("/{name}")) {
                if let Some(t) = xml_attr(line, "timestep").and_then(|t| t.parse().ok()) {
                    return Some(t);
                }
            }
        }
    }
    None
}

pub(crate) fn xml_attr<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!(" {key}=\"");
    let start = line.find(&pat)? + pat.len();
    let end = line[start..].find('"')? + start;
    Some(&line[start..end])
}

/// Walls read from a `.vtp` written by [`super::write_walls_vtp`]: one plane per polygon
/// (its first vertex and its `normal`) and the box the polygons span.
#[derive(Clone, Debug, PartialEq)]
pub struct Walls {
    /// (point, inward unit normal) per wall.
    pub planes: Vec<([f64; 3], [f64; 3])>,
    /// (min, max) corners of all polygon vertices; `None` when there are none (a run without
    /// walls writes a `walls.vtp` without polygons).
    pub bounds: Option<([f64; 3], [f64; 3])>,
}

/// Reads the walls' polygons back as planes (see [`Walls`]; none for a file without
/// polygons). A polygon without a usable `normal` cell value gets the normal from its
/// vertices (right-hand order). Errors name `path`.
pub fn read_walls_vtp(path: &Path) -> Result<Walls, IoError> {
    let (pts, polys, attrs) = read_polygons(path)?;
    let normals: Option<Vec<f64>> = find_array(&attrs.cell, "normal").and_then(|(b, _)| b.cast_into());
    let mut planes = Vec::new();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (c, poly) in polys.iter().enumerate() {
        let verts: Vec<[f64; 3]> = poly.iter().map(|&i| pts[i]).collect();
        if verts.len() < 3 {
            continue;
        }
        for v in &verts {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let from_cell = normals
            .as_ref()
            .and_then(|nv| nv.get(3 * c..3 * c + 3))
            .map(|s| [s[0], s[1], s[2]])
            .filter(|nn| finite3(*nn) && norm(*nn) > 0.0);
        let nrm = from_cell.or_else(|| {
            let acc = polygon_area_normal(&verts);
            (norm(acc) > 0.0).then(|| normalize(acc))
        });
        if let Some(nrm) = nrm {
            planes.push((verts[0], normalize(nrm)));
        }
    }
    let bounds = (!planes.is_empty()).then_some((lo, hi));
    Ok(Walls { planes, bounds })
}

/// The `walls.vtp` that belongs to a snapshot: in the snapshot's directory, or one up (a run
/// writes `DIR/walls.vtp` and `DIR/snapshots/particles_*.vtu`).
pub fn find_walls_vtp(snapshot: &Path) -> Option<PathBuf> {
    let dir = snapshot.parent()?;
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    [Some(dir), dir.parent()].into_iter().flatten().map(|d| d.join("walls.vtp")).find(|p| p.is_file())
}

/// Points, polygons (vertex index loops into the points) and their attributes.
type Polygons = (Vec<[f64; 3]>, Vec<Vec<usize>>, vtkio::model::Attributes);

/// The polygons of the first piece of a VTK XML PolyData file. Errors name `path`.
fn read_polygons(path: &Path) -> Result<Polygons, IoError> {
    let invalid = |reason: String| IoError::InvalidInput { path: path.to_path_buf(), reason };
    let vtk = import_vtk(path)?;
    let piece = match vtk.data {
        DataSet::PolyData { mut pieces, .. } if !pieces.is_empty() => match pieces.remove(0) {
            Piece::Inline(p) => *p,
            _ => return Err(invalid("expected an inline PolyData piece".into())),
        },
        _ => return Err(invalid("not a VTK PolyData (.vtp) with a piece".into())),
    };
    let flat: Vec<f64> = piece.points.cast_into().ok_or_else(|| invalid("points are not numbers".into()))?;
    let pts: Vec<[f64; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mut polys = Vec::new();
    if let Some(vn) = piece.polys {
        let (conn, offs) = vn.into_xml();
        let mut start = 0usize;
        for (c, &end) in offs.iter().enumerate() {
            let end = end as usize;
            if end < start || end > conn.len() {
                return Err(invalid(format!("polygon {c}: offsets out of range")));
            }
            let loop_: Vec<usize> = conn[start..end].iter().map(|&i| i as usize).collect();
            if loop_.iter().any(|&i| i >= pts.len()) {
                return Err(invalid(format!("polygon {c}: vertex index out of range")));
            }
            polys.push(loop_);
            start = end;
        }
    }
    Ok((pts, polys, piece.data))
}

/// A cell array of one component per polygon, as numbers (`None` when missing or short).
fn cell_values(attrs: &vtkio::model::Attributes, name: &str, cells: usize) -> Option<Vec<f64>> {
    let (buf, nc) = find_array(&attrs.cell, name)?;
    let v: Vec<f64> = buf.cast_into()?;
    (nc == 1 && v.len() == cells).then_some(v)
}

/// Reads the polyhedral particles' faces from a `.vtp` written by
/// [`super::write_polyhedra_vtp`] (cell data `id`, `type`; point data `velocity`, whose mean
/// over a particle's vertices is its velocity). Errors name `path`.
pub fn read_polyhedra_vtp(path: &Path) -> Result<Vec<ParticleFace>, IoError> {
    let (pts, polys, attrs) = read_polygons(path)?;
    let ids = cell_values(&attrs, "id", polys.len());
    let types = cell_values(&attrs, "type", polys.len());
    let vel: Option<Vec<f64>> = find_array(&attrs.point, "velocity")
        .filter(|(_, nc)| *nc == 3)
        .and_then(|(b, _)| b.cast_into())
        .filter(|v: &Vec<f64>| v.len() == 3 * pts.len());
    // Mean vertex velocity per id (the vertices of all its faces, each counted once).
    let id_of = |c: usize| ids.as_ref().map_or(c as u32, |v| v[c] as u32);
    let mut verts_of = std::collections::HashMap::<u32, std::collections::BTreeSet<usize>>::new();
    if vel.is_some() {
        for (c, poly) in polys.iter().enumerate() {
            verts_of.entry(id_of(c)).or_default().extend(poly.iter().copied());
        }
    }
    let mean: std::collections::HashMap<u32, [f64; 3]> = match &vel {
        Some(vel) => verts_of
            .into_iter()
            .filter(|(_, set)| !set.is_empty())
            .map(|(id, set)| {
                let mut acc = [0.0; 3];
                for &i in &set {
                    for k in 0..3 {
                        acc[k] += vel[3 * i + k];
                    }
                }
                (id, acc.map(|x| x / set.len() as f64))
            })
            .collect(),
        None => Default::default(),
    };
    Ok(polys
        .iter()
        .enumerate()
        .filter(|(_, p)| p.len() >= 3)
        .map(|(c, p)| {
            let id = id_of(c);
            let vel = mean.get(&id).copied().unwrap_or([0.0; 3]);
            ParticleFace {
                id,
                ty: types.as_ref().map_or(0, |v| v[c] as u32),
                vel,
                verts: p.iter().map(|&i| pts[i]).collect(),
            }
        })
        .collect())
}

/// Reads boundary objects' polygons from a `.vtp` written by [`super::write_objects_vtp`]
/// (cell data `object`). Errors name `path`.
pub fn read_objects_vtp(path: &Path) -> Result<Vec<ObjectPolygon>, IoError> {
    let (pts, polys, attrs) = read_polygons(path)?;
    let objs = cell_values(&attrs, "object", polys.len());
    Ok(polys
        .iter()
        .enumerate()
        .filter(|(_, p)| p.len() >= 2)
        .map(|(c, p)| ObjectPolygon {
            object: objs.as_ref().map_or(0, |v| v[c] as i32),
            verts: p.iter().map(|&i| pts[i]).collect(),
        })
        .collect())
}

/// The `polyhedra_<step>.vtp` written with the snapshot `particles_<step>.vtu` (same
/// directory), if there is one.
pub fn find_polyhedra_vtp(snapshot: &Path) -> Option<PathBuf> {
    let name = snapshot.file_name()?.to_str()?;
    let rest = name.strip_prefix("particles_")?;
    let step = rest.strip_suffix(".vtu")?;
    let p = snapshot.with_file_name(format!("polyhedra_{step}.vtp"));
    p.is_file().then_some(p)
}

/// The objects' surfaces that belong to a snapshot: `objects/objects_<step>.vtp` (written per
/// snapshot when objects move or switch) or else `objects.vtp`, in the snapshot's directory
/// or one up (a run writes `DIR/objects.vtp`, `DIR/objects/` and `DIR/snapshots/`).
pub fn find_objects_vtp(snapshot: &Path) -> Option<PathBuf> {
    let dir = snapshot.parent()?;
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let step = step_from_name(snapshot);
    for d in [Some(dir), dir.parent()].into_iter().flatten() {
        if let Some(step) = step {
            let p = d.join("objects").join(format!("objects_{step:06}.vtp"));
            if p.is_file() {
                return Some(p);
            }
        }
        let p = d.join("objects.vtp");
        if p.is_file() {
            return Some(p);
        }
    }
    None
}
