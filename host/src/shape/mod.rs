//! Convex polyhedral particle shapes (f64, host side) and their mass properties.
//!
//! A [`ConvexShape`] holds its vertices, its faces (each an ordered vertex loop,
//! counter-clockwise seen from outside, with its outward unit normal `n` and offset `d`:
//! the face plane is `n . x = d` and the solid is `n . x <= d` for every face) and its
//! unique edges. Shapes come from
//! - [`ConvexShape::from_vertices`]: the convex hull of a point set (coplanar triangles
//!   merged into polygons, points on edges and faces dropped), or
//! - [`ConvexShape::from_faces`]: explicit vertices and face loops, checked for planarity,
//!   closedness, convexity and orientation (a face whose loop runs clockwise seen from
//!   outside is reversed, not rejected), or
//! - the generators ([`ConvexShape::tetrahedron`], [`ConvexShape::cube`], ...,
//!   [`ConvexShape::prism`]), or a JSON document ([`ConvexShape::from_json_str`]) or a
//!   name such as `dodecahedron` / `box:1x2x3` / `prism:6:0.01:0.02` ([`named`]).
//!
//! Mass properties ([`ConvexShape::mass_properties`]) are integrated over the faces (the
//! divergence theorem on a fan of tetrahedra), never taken from the vertex mean, which is
//! wrong for any shape whose vertices are not spread evenly over its surface (the original
//! code's defect).
//!
//! Tolerances are relative to the diagonal of the vertices' bounding box
//! ([`DEFAULT_TOLERANCE`] unless a `*_with_tolerance` constructor is used). No input makes
//! this module panic: every failure is a [`ShapeError`] naming the vertex, face or field.

mod generators;
mod hull;
mod mass;
#[cfg(test)]
mod tests;

pub use generators::{named, named_vertex_count};
pub use mass::{BodyFrame, MassProperties};

/// Most vertices a particle type may have: the GPU keeps every type's geometry in
/// constant memory (64 KB, shared with walls and contact tables), 512 vertices for all
/// types together, so 64 per type for the 8 types a scene may have (the original allowed
/// 32; a dodecahedron has 20). The host type accepts any number; a scene with a larger
/// shape is refused with a message that names it (see `docs/SHAPES.md`).
pub const MAX_VERTICES: usize = blaze_kernels::params::MAX_POLY_VERTS / blaze_kernels::params::MAX_TYPES;

/// Default geometric tolerance, relative to the diagonal of the vertices' bounding box:
/// points closer than this are duplicates, a point this close to a plane is on it.
pub const DEFAULT_TOLERANCE: f64 = 1e-9;

/// Everything that can go wrong building a shape. `Display` names the vertex, face or
/// field, e.g. `faces[3]: not convex: vertices[7] is 0.2 m outside the face plane ...`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// Fewer than 4 points (or fewer than 4 faces) cannot enclose a volume.
    #[error("a convex shape needs at least 4 {what}, got {got}")]
    TooFew {
        /// "vertices" or "faces".
        what: &'static str,
        /// How many were given.
        got: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertices[{vertex}]: coordinates must be finite, got {value:?}")]
    NotFinite {
        /// Index of the vertex.
        vertex: usize,
        /// Its coordinates.
        value: [f64; 3],
    },
    /// Two points coincide within the tolerance.
    #[error(
        "vertices[{second}] duplicates vertices[{first}]: {distance:e} m apart, within the tolerance \
         {tolerance:e} m"
    )]
    Duplicate {
        /// The earlier vertex.
        first: usize,
        /// The later vertex.
        second: usize,
        /// Their distance.
        distance: f64,
        /// The absolute tolerance used.
        tolerance: f64,
    },
    /// The points do not span a volume (all collinear or coplanar within the tolerance).
    #[error("degenerate shape: {0}")]
    Degenerate(String),
    /// An explicit face is malformed, not planar, open, non-convex, ...
    #[error("faces[{face}]: {problem}")]
    Face {
        /// Index of the face in the input.
        face: usize,
        /// What is wrong.
        problem: String,
    },
    /// An explicit vertex is not used by any face.
    #[error("vertices[{vertex}]: not used by any face")]
    UnusedVertex {
        /// Index of the vertex.
        vertex: usize,
    },
    /// A parameter or document field is out of range or malformed.
    #[error("{field}: {problem}")]
    Invalid {
        /// Parameter name or field path, e.g. `edge` or `vertices[2][1]`.
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// The hull construction ran into numerical trouble it could not resolve.
    #[error("convex hull failed: {0}")]
    Hull(String),
}

impl ShapeError {
    pub(crate) fn invalid(field: impl Into<String>, problem: impl Into<String>) -> Self {
        ShapeError::Invalid { field: field.into(), problem: problem.into() }
    }
}

/// One face: its vertex loop (indices into [`ConvexShape::vertices`], counter-clockwise
/// seen from outside) and its plane `normal . x = offset` (outward unit normal).
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// Vertex indices, counter-clockwise seen from outside.
    pub vertices: Vec<usize>,
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Plane offset: `normal . x = offset` on the face.
    pub offset: f64,
}

/// A convex polyhedron in f64. Its invariants (closed, convex, planar faces, outward
/// normals, unique edges) hold for every value: fields are private.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexShape {
    vertices: Vec<[f64; 3]>,
    faces: Vec<Face>,
    edges: Vec<[usize; 2]>,
}

// ---- small vector helpers -------------------------------------------------------------

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
#[inline]
pub(crate) fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// Diagonal of the bounding box of `points` (0 for an empty set).
pub(crate) fn bbox_diagonal(points: &[[f64; 3]]) -> f64 {
    let (lo, hi) = bbox(points);
    if points.is_empty() {
        0.0
    } else {
        norm(sub(hi, lo))
    }
}

pub(crate) fn bbox(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Newell's normal of a polygon loop (length = twice the area; robust for non-triangles).
fn newell(points: &[[f64; 3]], lp: &[usize]) -> [f64; 3] {
    area_normal(lp.len(), |i| points[lp[i]])
}

/// The area vector of the polygon with corners `v` (right-hand rule over their order;
/// length = twice the area; zero for a degenerate polygon).
pub(crate) fn polygon_area_normal(v: &[[f64; 3]]) -> [f64; 3] {
    area_normal(v.len(), |i| v[i])
}

fn area_normal(len: usize, corner: impl Fn(usize) -> [f64; 3]) -> [f64; 3] {
    let mut n = [0.0; 3];
    if len == 0 {
        return n;
    }
    // Relative to the first vertex for accuracy far from the origin.
    let o = corner(0);
    for i in 0..len {
        n = add(n, cross(sub(corner(i), o), sub(corner((i + 1) % len), o)));
    }
    n
}

/// Input checks shared by both constructors: count, finiteness, duplicates. Returns the
/// absolute tolerance.
fn check_points(points: &[[f64; 3]], rel_tol: f64) -> Result<f64, ShapeError> {
    if !(rel_tol.is_finite() && rel_tol > 0.0 && rel_tol < 0.1) {
        return Err(ShapeError::invalid("tolerance", format!("must be in (0, 0.1), got {rel_tol}")));
    }
    if points.len() < 4 {
        return Err(ShapeError::TooFew { what: "vertices", got: points.len() });
    }
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(ShapeError::NotFinite { vertex: i, value: *p });
        }
    }
    let diag = bbox_diagonal(points);
    if !diag.is_finite() {
        return Err(ShapeError::Degenerate(format!("the points span {diag} m: too large")));
    }
    let tol = rel_tol * diag;
    // Duplicates: sweep along x (sorted), comparing only points within tol in x.
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a][0].total_cmp(&points[b][0]).then(a.cmp(&b)));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if points[j][0] - points[i][0] > tol {
                break;
            }
            let d = norm(sub(points[i], points[j]));
            if d <= tol {
                let (first, second) = (i.min(j), i.max(j));
                return Err(ShapeError::Duplicate { first, second, distance: d, tolerance: tol });
            }
        }
    }
    if diag == 0.0 {
        return Err(ShapeError::Degenerate("all points coincide".into()));
    }
    Ok(tol)
}

impl ConvexShape {
    /// The convex hull of `points` ([`DEFAULT_TOLERANCE`]). Coplanar hull triangles are
    /// merged into polygonal faces (a cube gives 6 quads), and points inside the hull or on
    /// its faces or edges are dropped: the shape's vertices are the hull's corners, in the
    /// order they appear in `points`.
    ///
    /// Errors: fewer than 4 points, a NaN/infinite coordinate, two points within the
    /// tolerance of each other, all points collinear or coplanar.
    pub fn from_vertices(points: &[[f64; 3]]) -> Result<ConvexShape, ShapeError> {
        Self::from_vertices_with_tolerance(points, DEFAULT_TOLERANCE)
    }

    /// [`from_vertices`](Self::from_vertices) with a tolerance relative to the bounding box
    /// diagonal (for coordinates known to fewer digits, e.g. `1e-6` for six).
    pub fn from_vertices_with_tolerance(points: &[[f64; 3]], rel_tol: f64) -> Result<ConvexShape, ShapeError> {
        let tol = check_points(points, rel_tol)?;
        let loops = hull::hull_faces(points, tol)?;
        // Keep the used points, in input order.
        let mut map = vec![usize::MAX; points.len()];
        for lp in &loops {
            for &v in lp {
                map[v] = 0;
            }
        }
        let mut verts = Vec::new();
        for (i, m) in map.iter_mut().enumerate() {
            if *m == 0 {
                *m = verts.len();
                verts.push(points[i]);
            }
        }
        let loops: Vec<Vec<usize>> = loops.iter().map(|lp| lp.iter().map(|&v| map[v]).collect()).collect();
        // The merged faces are planar to within `tol` of their seed plane; allow twice that
        // against the refitted plane.
        let shape = assemble(verts, &loops, 2.0 * tol).map_err(|e| ShapeError::Hull(format!("{e}")))?;
        // Every input point must be inside.
        for (i, p) in points.iter().enumerate() {
            for (f, face) in shape.faces.iter().enumerate() {
                let h = dot(face.normal, *p) - face.offset;
                if h > 4.0 * tol {
                    return Err(ShapeError::Hull(format!(
                        "input point {i} lies {h:e} m outside hull face {f} (tolerance {tol:e} m); \
                         try a larger tolerance"
                    )));
                }
            }
        }
        Ok(shape)
    }

    /// A shape from explicit `vertices` and face loops (indices into `vertices`), with
    /// [`DEFAULT_TOLERANCE`]. Checks, each error naming the face or vertex:
    /// at least 4 vertices and 4 faces, finite coordinates, no duplicate vertices, every
    /// vertex used, each face at least 3 distinct in-range indices with non-zero area and
    /// planar within the tolerance, closed (each edge shared by exactly two faces),
    /// convex (every vertex on or inside every face plane, and each face a convex
    /// polygon), and one closed surface (V - E + F = 2).
    ///
    /// Orientation is fixed, not rejected: a loop running clockwise seen from outside is
    /// reversed ([`from_faces_report`](Self::from_faces_report) says which were).
    pub fn from_faces(vertices: &[[f64; 3]], faces: &[Vec<usize>]) -> Result<ConvexShape, ShapeError> {
        Self::from_faces_report(vertices, faces, DEFAULT_TOLERANCE).map(|(s, _)| s)
    }

    /// [`from_faces`](Self::from_faces) with a relative tolerance; also returns the indices
    /// of the faces whose loops were reversed to face outward.
    pub fn from_faces_report(
        vertices: &[[f64; 3]],
        faces: &[Vec<usize>],
        rel_tol: f64,
    ) -> Result<(ConvexShape, Vec<usize>), ShapeError> {
        let tol = check_points(vertices, rel_tol)?;
        if faces.len() < 4 {
            return Err(ShapeError::TooFew { what: "faces", got: faces.len() });
        }
        let mut used = vec![false; vertices.len()];
        for (f, lp) in faces.iter().enumerate() {
            if lp.len() < 3 {
                return Err(ShapeError::Face {
                    face: f,
                    problem: format!("needs at least 3 vertices, got {}", lp.len()),
                });
            }
            for (k, &v) in lp.iter().enumerate() {
                if v >= vertices.len() {
                    return Err(ShapeError::Face {
                        face: f,
                        problem: format!("vertex index {v} out of range (there are {} vertices)", vertices.len()),
                    });
                }
                if lp[..k].contains(&v) {
                    return Err(ShapeError::Face { face: f, problem: format!("vertex index {v} appears twice") });
                }
                used[v] = true;
            }
        }
        if let Some(v) = used.iter().position(|u| !u) {
            return Err(ShapeError::UnusedVertex { vertex: v });
        }
        let mut loops: Vec<Vec<usize>> = faces.to_vec();
        let n = vertices.len() as f64;
        let mut inner = [0.0; 3];
        for p in vertices {
            inner = add(inner, scale(*p, 1.0 / n));
        }
        // `inner` (the vertex mean) is only an interior reference point for orientation,
        // valid for a convex shape (checked below); it plays no part in mass properties.
        let mut reversed = Vec::new();
        for (f, lp) in loops.iter_mut().enumerate() {
            let nn = newell(vertices, lp);
            let len = norm(nn);
            if len.is_nan() || len <= tol * tol || len <= 1e-300 {
                return Err(ShapeError::Face { face: f, problem: "has zero area".into() });
            }
            let nrm = scale(nn, 1.0 / len);
            let d = lp.iter().map(|&v| dot(nrm, vertices[v])).sum::<f64>() / lp.len() as f64;
            let h = dot(nrm, inner) - d;
            if h.abs() <= tol {
                return Err(ShapeError::Degenerate(format!(
                    "faces[{f}]: its plane passes within the tolerance of the vertex mean: the shape is flat"
                )));
            }
            if h > 0.0 {
                lp.reverse();
                reversed.push(f);
            }
        }
        let shape = assemble(vertices.to_vec(), &loops, tol)?;
        Ok((shape, reversed))
    }

    /// The vertices.
    pub fn vertices(&self) -> &[[f64; 3]] {
        &self.vertices
    }
    /// The faces (loops counter-clockwise seen from outside, outward normals).
    pub fn faces(&self) -> &[Face] {
        &self.faces
    }
    /// The unique edges, each `[i, j]` with `i < j`, sorted.
    pub fn edges(&self) -> &[[usize; 2]] {
        &self.edges
    }
    /// Whether the shape fits the GPU's per-type vertex limit ([`MAX_VERTICES`]).
    pub fn fits_constant_memory(&self) -> bool {
        self.vertices.len() <= MAX_VERTICES
    }

    /// The largest distance of a vertex from the centre of mass.
    pub fn bounding_radius(&self) -> f64 {
        let c = self.mass_properties(1.0).centre_of_mass;
        self.vertices.iter().map(|v| norm(sub(*v, c))).fold(0.0, f64::max)
    }

    /// The shape scaled about its centre of mass so that its bounding radius (about the
    /// centre of mass) is `radius`, e.g. the paper's dodecahedra of bounding radius 4.95 mm.
    pub fn scaled_to_bounding_radius(&self, radius: f64) -> Result<ConvexShape, ShapeError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(ShapeError::invalid("bounding_radius", format!("must be > 0, got {radius}")));
        }
        let c = self.mass_properties(1.0).centre_of_mass;
        let r0 = self.vertices.iter().map(|v| norm(sub(*v, c))).fold(0.0, f64::max);
        let s = radius / r0;
        let out = self.map_points(|p| add(c, scale(sub(p, c), s)), |n| n);
        if !out.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())) {
            return Err(ShapeError::invalid("bounding_radius", format!("scaling to {radius} overflows")));
        }
        Ok(out)
    }

    /// The shape under a map of points `p` and the matching map of normals (a similarity
    /// that keeps orientation); offsets are recomputed from the mapped vertices.
    pub(crate) fn map_points(&self, p: impl Fn([f64; 3]) -> [f64; 3], n: impl Fn([f64; 3]) -> [f64; 3]) -> ConvexShape {
        let vertices: Vec<[f64; 3]> = self.vertices.iter().map(|v| p(*v)).collect();
        let faces = self
            .faces
            .iter()
            .map(|f| {
                let normal = n(f.normal);
                let offset =
                    f.vertices.iter().map(|&v| dot(normal, vertices[v])).sum::<f64>() / f.vertices.len() as f64;
                Face { vertices: f.vertices.clone(), normal, offset }
            })
            .collect();
        ConvexShape { vertices, faces, edges: self.edges.clone() }
    }

    /// A shape from a JSON document `{"vertices": [[x, y, z], ...]}` (convex hull) or
    /// `{"vertices": [...], "faces": [[i, j, k, ...], ...]}` (explicit faces); optional
    /// `"name"` and `"description"` strings are allowed, any other field is an error.
    /// Errors name the field, e.g. `vertices[2]: expected 3 numbers, got 2`.
    pub fn from_json_str(text: &str, rel_tol: f64) -> Result<ConvexShape, ShapeError> {
        Self::from_json_str_report(text, rel_tol).map(|(s, _)| s)
    }

    /// [`from_json_str`](Self::from_json_str) with the notes of
    /// [`from_json_value_report`](Self::from_json_value_report).
    pub fn from_json_str_report(text: &str, rel_tol: f64) -> Result<(ConvexShape, Vec<String>), ShapeError> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| ShapeError::invalid("(document)", format!("not valid JSON: {e}")))?;
        Self::from_json_value_report(&v, rel_tol)
    }

    /// [`from_json_str`](Self::from_json_str) on a parsed value.
    pub fn from_json_value(v: &serde_json::Value, rel_tol: f64) -> Result<ConvexShape, ShapeError> {
        Self::from_json_value_report(v, rel_tol).map(|(s, _)| s)
    }

    /// [`from_json_value`](Self::from_json_value), also saying what was changed in what the
    /// document gave: listed points that are not corners of their convex hull (dropped) and
    /// face loops wound clockwise seen from outside (reversed). One line each, naming the
    /// field; empty when the shape is exactly what was written.
    pub fn from_json_value_report(
        v: &serde_json::Value,
        rel_tol: f64,
    ) -> Result<(ConvexShape, Vec<String>), ShapeError> {
        let obj = v
            .as_object()
            .ok_or_else(|| ShapeError::invalid("(document)", "must be a JSON object with a `vertices` field"))?;
        for (k, val) in obj {
            match k.as_str() {
                "vertices" | "faces" => {}
                "name" | "description" => {
                    if !val.is_string() {
                        return Err(ShapeError::invalid(k.as_str(), "must be a string"));
                    }
                }
                other => {
                    return Err(ShapeError::invalid(
                        other,
                        "unknown field; expected `vertices`, `faces`, `name` or `description`",
                    ))
                }
            }
        }
        let verts = obj.get("vertices").ok_or_else(|| ShapeError::invalid("vertices", "missing field"))?;
        let verts = verts.as_array().ok_or_else(|| ShapeError::invalid("vertices", "must be an array of [x, y, z]"))?;
        let mut points = Vec::with_capacity(verts.len());
        for (i, p) in verts.iter().enumerate() {
            let field = format!("vertices[{i}]");
            let a = p.as_array().ok_or_else(|| ShapeError::invalid(&field, "must be an array [x, y, z]"))?;
            if a.len() != 3 {
                return Err(ShapeError::invalid(&field, format!("expected 3 numbers, got {}", a.len())));
            }
            let mut q = [0.0; 3];
            for k in 0..3 {
                q[k] = a[k].as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    ShapeError::invalid(format!("{field}[{k}]"), format!("must be a finite number, got {}", a[k]))
                })?;
            }
            points.push(q);
        }
        match obj.get("faces") {
            None => {
                let shape = Self::from_vertices_with_tolerance(&points, rel_tol)?;
                let dropped: Vec<usize> = (0..points.len()).filter(|&i| !shape.vertices.contains(&points[i])).collect();
                let notes = if dropped.is_empty() {
                    Vec::new()
                } else {
                    vec![format!(
                        "{}: {} of the {} listed points {} not a corner of their convex hull (inside it, or on \
                         one of its faces or edges) and {} dropped: the shape is the hull of the list",
                        index_list("vertices", &dropped),
                        dropped.len(),
                        points.len(),
                        if dropped.len() == 1 { "is" } else { "are" },
                        if dropped.len() == 1 { "was" } else { "were" },
                    )]
                };
                Ok((shape, notes))
            }
            Some(f) => {
                let f = f.as_array().ok_or_else(|| ShapeError::invalid("faces", "must be an array of index arrays"))?;
                let mut faces = Vec::with_capacity(f.len());
                for (i, lp) in f.iter().enumerate() {
                    let field = format!("faces[{i}]");
                    let a = lp
                        .as_array()
                        .ok_or_else(|| ShapeError::invalid(&field, "must be an array of vertex indices"))?;
                    let mut idx = Vec::with_capacity(a.len());
                    for (k, x) in a.iter().enumerate() {
                        let j = x.as_u64().ok_or_else(|| {
                            ShapeError::invalid(
                                format!("{field}[{k}]"),
                                format!("must be a non-negative integer, got {x}"),
                            )
                        })?;
                        idx.push(usize::try_from(j).unwrap_or(usize::MAX));
                    }
                    faces.push(idx);
                }
                let (shape, reversed) = Self::from_faces_report(&points, &faces, rel_tol)?;
                let notes = if reversed.is_empty() {
                    Vec::new()
                } else {
                    vec![format!(
                        "{}: wound clockwise seen from outside (back-facing); reversed to face outward",
                        index_list("faces", &reversed)
                    )]
                };
                Ok((shape, notes))
            }
        }
    }
}

/// `field[i], field[j], ...`, the first eight and a count of the rest.
fn index_list(field: &str, idx: &[usize]) -> String {
    let mut s: Vec<String> = idx.iter().take(8).map(|i| format!("{field}[{i}]")).collect();
    if idx.len() > 8 {
        s.push(format!("and {} more", idx.len() - 8));
    }
    s.join(", ")
}

/// Builds the shape from oriented loops and validates it: planarity (within `tol` of the
/// fitted plane), convex polygons, closedness with consistent orientation, convexity of
/// the solid, Euler characteristic 2.
fn assemble(vertices: Vec<[f64; 3]>, loops: &[Vec<usize>], tol: f64) -> Result<ConvexShape, ShapeError> {
    let mut faces = Vec::with_capacity(loops.len());
    for (f, lp) in loops.iter().enumerate() {
        let nn = newell(&vertices, lp);
        let len = norm(nn);
        if len.is_nan() || len <= 0.0 {
            return Err(ShapeError::Face { face: f, problem: "has zero area".into() });
        }
        let normal = scale(nn, 1.0 / len);
        let offset = lp.iter().map(|&v| dot(normal, vertices[v])).sum::<f64>() / lp.len() as f64;
        for &v in lp {
            let h = dot(normal, vertices[v]) - offset;
            if h.abs() > tol {
                return Err(ShapeError::Face {
                    face: f,
                    problem: format!(
                        "not planar: vertices[{v}] is {:e} m from the face plane (tolerance {tol:e} m)",
                        h.abs()
                    ),
                });
            }
        }
        // Convex polygon: every turn is to the left (seen from outside), within tol.
        for k in 0..lp.len() {
            let a = vertices[lp[k]];
            let b = vertices[lp[(k + 1) % lp.len()]];
            let c = vertices[lp[(k + 2) % lp.len()]];
            let ab = sub(b, a);
            let turn = dot(cross(ab, sub(c, b)), normal) / norm(ab).max(f64::MIN_POSITIVE);
            if turn < -tol {
                return Err(ShapeError::Face {
                    face: f,
                    problem: format!(
                        "not a convex polygon: it turns the wrong way at vertices[{}]",
                        lp[(k + 1) % lp.len()]
                    ),
                });
            }
        }
        faces.push(Face { vertices: lp.clone(), normal, offset });
    }
    // Closedness: each undirected edge in exactly two faces, traversed in opposite directions.
    let mut edge_faces: std::collections::BTreeMap<[usize; 2], Vec<(usize, bool)>> = Default::default();
    for (f, lp) in loops.iter().enumerate() {
        for k in 0..lp.len() {
            let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
            edge_faces.entry([a.min(b), a.max(b)]).or_default().push((f, a < b));
        }
    }
    for (e, fs) in &edge_faces {
        if fs.len() != 2 {
            return Err(ShapeError::Face {
                face: fs[0].0,
                problem: format!(
                    "edge ({}, {}) is shared by {} face(s) {:?}; a closed surface needs exactly 2",
                    e[0],
                    e[1],
                    fs.len(),
                    fs.iter().map(|x| x.0).collect::<Vec<_>>()
                ),
            });
        }
        if fs[0].1 == fs[1].1 {
            return Err(ShapeError::Face {
                face: fs[1].0,
                problem: format!(
                    "edge ({}, {}) runs the same way in faces {} and {}: inconsistent orientation",
                    e[0], e[1], fs[0].0, fs[1].0
                ),
            });
        }
    }
    // Convexity of the solid.
    for (f, face) in faces.iter().enumerate() {
        for (v, p) in vertices.iter().enumerate() {
            let h = dot(face.normal, *p) - face.offset;
            if h > tol {
                return Err(ShapeError::Face {
                    face: f,
                    problem: format!(
                        "not convex: vertices[{v}] is {h:e} m outside the face plane (tolerance {tol:e} m)"
                    ),
                });
            }
        }
    }
    let (nv, ne, nf) = (vertices.len() as i64, edge_faces.len() as i64, faces.len() as i64);
    if nv - ne + nf != 2 {
        return Err(ShapeError::Degenerate(format!(
            "V - E + F = {nv} - {ne} + {nf} = {} (a single closed convex surface has 2)",
            nv - ne + nf
        )));
    }
    let edges = edge_faces.keys().copied().collect();
    Ok(ConvexShape { vertices, faces, edges })
}
