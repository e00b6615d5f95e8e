//! The rigid body of a particle type: mass, principal moments of inertia and, for a
//! polyhedron, its shape in the body frame (centre of mass at the origin, principal axes
//! along x, y, z), which is what the kernels store.

use blaze_kernels::math::Real;
use blaze_kernels::params::{
    shape as kshape, Geometry, PolyShape, MAX_POLY_EDGES, MAX_POLY_FACES, MAX_POLY_LOOP, MAX_POLY_VERTS,
};

use super::{fv, sig, ParticleType, Scene, SceneError, Shape};
use crate::shape::{self, ConvexShape, DEFAULT_TOLERANCE};

/// Most points a polyhedron written out vertex by vertex may list.
pub const MAX_LISTED_POINTS: usize = 16 * shape::MAX_VERTICES;

/// Mass properties of one particle type.
#[derive(Debug, Clone)]
pub struct TypeBody {
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments of inertia about the centre of mass (kg m^2).
    pub inertia: [f64; 3],
    /// A polyhedron in its body frame, scaled to the type's bounding radius; `None` for a sphere.
    pub shape: Option<ConvexShape>,
}

impl Scene {
    /// The bodies of all particle types, in order.
    pub fn type_bodies(&self) -> Result<Vec<TypeBody>, SceneError> {
        (0..self.particle_types.len()).map(|t| self.type_body(t)).collect()
    }

    /// What the loader changed in the polyhedra the scene wrote out vertex by vertex
    /// (points inside the hull dropped, back-facing faces reversed), one line each naming
    /// the field; the run prints them before it starts.
    pub fn shape_notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        for (i, t) in self.particle_types.iter().enumerate() {
            if let (Shape::Polyhedron, Some(v @ serde_json::Value::Object(_))) = (t.shape, &t.polyhedron) {
                if let Ok((_, n)) = ConvexShape::from_json_value_report(v, DEFAULT_TOLERANCE) {
                    notes.extend(n.into_iter().map(|n| format!("particle_types[{i}].polyhedron.{n}")));
                }
            }
        }
        notes
    }

    /// The kernels' shape tables (type shapes, radii, polyhedra) when the scene has
    /// polyhedra: the host's exact overlap checks use the very narrow phase of the run.
    pub(crate) fn poly_geometry(&self) -> Result<Option<Box<Geometry>>, SceneError> {
        if !self.particle_types.iter().any(|t| t.shape == Shape::Polyhedron) {
            return Ok(None);
        }
        let bodies = self.type_bodies()?;
        let mut g = Box::new(Geometry::EMPTY);
        pack_polyhedra(&mut g, &bodies)?;
        for (t, (pt, b)) in self.particle_types.iter().zip(&bodies).enumerate() {
            g.types[t].radius = pt.radius as Real;
            g.types[t].shape = if b.shape.is_some() { kshape::POLYHEDRON } else { kshape::SPHERE };
        }
        Ok(Some(g))
    }

    /// The body of particle type `i`: a sphere's closed forms, or the polyhedron's mass
    /// properties integrated over its faces.
    pub fn type_body(&self, i: usize) -> Result<TypeBody, SceneError> {
        let t = &self.particle_types[i];
        let density = self.material_index(&t.material).map(|m| self.materials[m].density).unwrap_or(f64::NAN);
        let field = format!("particle_types[{i}].polyhedron");
        match (t.shape, &t.polyhedron) {
            (Shape::Sphere, None) => {
                let m = density * 4.0 / 3.0 * std::f64::consts::PI * t.radius.powi(3);
                Ok(TypeBody { mass: m, inertia: [0.4 * m * t.radius * t.radius; 3], shape: None })
            }
            (Shape::Sphere, Some(_)) => {
                Err(SceneError::invalid(field, "only a type with \"shape\": \"polyhedron\" takes a polyhedron"))
            }
            (Shape::Polyhedron, None) => Err(SceneError::invalid(
                field,
                "missing: a \"polyhedron\" type needs a shape name (cube, dodecahedron, box:AxBxC, ...) or \
                 {\"vertices\": [...]}",
            )),
            (Shape::Polyhedron, Some(spec)) => {
                let raw = match spec {
                    serde_json::Value::String(name) => match shape::named_vertex_count(name) {
                        // Refused before the hull is built: a large prism takes minutes.
                        Some(n) if n > shape::MAX_VERTICES => {
                            return Err(SceneError::invalid(
                                field,
                                format!(
                                "{name:?} has {n} vertices; a particle type may have at most {} (the GPU keeps every \
                                     shape in constant memory)",
                                shape::MAX_VERTICES
                            ),
                            ))
                        }
                        _ => shape::named(name, None),
                    },
                    v => match v.get("vertices").and_then(|l| l.as_array()).map(Vec::len) {
                        // Bounds the hull's work before it starts; its corners are checked below.
                        Some(n) if n > MAX_LISTED_POINTS => {
                            return Err(SceneError::invalid(
                                format!("{field}.vertices"),
                                format!(
                                    "{n} points listed; list at most {MAX_LISTED_POINTS} (a particle type's hull may \
                                     have at most {} corners)",
                                    shape::MAX_VERTICES
                                ),
                            ))
                        }
                        _ => ConvexShape::from_json_value(v, DEFAULT_TOLERANCE),
                    },
                }
                .map_err(|e| SceneError::invalid(field.clone(), e.to_string()))?;
                let (body, _) = raw
                    .scaled_to_bounding_radius(t.radius)
                    .map_err(|e| SceneError::invalid(format!("particle_types[{i}].radius"), e.to_string()))?
                    .centred();
                if body.vertices().len() > shape::MAX_VERTICES {
                    return Err(SceneError::invalid(
                        field,
                        format!(
                            "{} vertices; a particle type may have at most {} (the GPU keeps every shape in \
                             constant memory)",
                            body.vertices().len(),
                            shape::MAX_VERTICES
                        ),
                    ));
                }
                let mp = body.mass_properties(density);
                Ok(TypeBody { mass: mp.mass, inertia: mp.principal_moments, shape: Some(body) })
            }
        }
    }
}

/// Why a type's mass or inertia cannot be used by the kernels, which store `1/m` and `1/I`
/// in single precision: each of `m`, `1/m`, `I_k`, `1/I_k` must be a normal `Real` number
/// (about 1.2e-38 to 3.4e38; computed in f64, then rounded).
pub(super) fn mass_check(i: usize, t: &ParticleType, body: &TypeBody, density: f64) -> Result<(), SceneError> {
    let m = body.mass;
    let what = if body.shape.is_some() { "bounding " } else { "" };
    if !(normal_f32(m) && normal_f32(1.0 / m)) {
        return Err(SceneError::invalid(
            format!("particle_types[{i}]"),
            format!(
                "type {:?} has mass {} kg ({what}radius {} m, density {} kg/m^3 of material {:?}); \
                 the mass and its inverse must lie within the single-precision range 1.2e-38 to 3.4e38 the \
                 kernels compute in",
                t.name,
                fv(sig(m)),
                fv(t.radius),
                fv(density),
                t.material
            ),
        ));
    }
    if let Some(&inertia) = body.inertia.iter().find(|&&x| !(normal_f32(x) && normal_f32(1.0 / x))) {
        return Err(SceneError::invalid(
            format!("particle_types[{i}]"),
            format!(
                "type {:?} has {} {} kg m^2 ({}mass {} kg, {what}radius {} m); it and its inverse \
                 must lie within the single-precision range 1.2e-38 to 3.4e38 the kernels compute in",
                t.name,
                if body.shape.is_some() { "a principal moment of inertia of" } else { "moment of inertia" },
                fv(sig(inertia)),
                if body.shape.is_some() { "" } else { "2/5 m r^2 with " },
                fv(sig(m)),
                fv(t.radius)
            ),
        ));
    }
    Ok(())
}

/// Writes every polyhedral type's body-frame shape into the polyhedron tables of `g`;
/// the error names the type and the table that is full.
pub fn pack_polyhedra(g: &mut Geometry, bodies: &[TypeBody]) -> Result<(), SceneError> {
    let mut tables = PolyTables::default();
    for (t, b) in bodies.iter().enumerate() {
        if let Some(shape) = &b.shape {
            tables
                .add(g, t, shape)
                .map_err(|why| SceneError::invalid(format!("particle_types[{t}].polyhedron"), why))?;
        }
    }
    Ok(())
}

/// Fills the polyhedron tables of [`Geometry`] type by type.
#[derive(Default)]
struct PolyTables {
    verts: usize,
    faces: usize,
    edges: usize,
    loops: usize,
}

impl PolyTables {
    /// Appends the body-frame `shape` of type `t`; the error says which table is full.
    fn add(&mut self, g: &mut Geometry, t: usize, shape: &ConvexShape) -> Result<(), String> {
        let (v, f, e) = (shape.vertices(), shape.faces(), shape.edges());
        let l: usize = f.iter().map(|f| f.vertices.len()).sum();
        for (what, used, more, max) in [
            ("vertices", self.verts, v.len(), MAX_POLY_VERTS),
            ("faces", self.faces, f.len(), MAX_POLY_FACES),
            ("edges", self.edges, e.len(), MAX_POLY_EDGES),
            ("face-vertex entries", self.loops, l, MAX_POLY_LOOP),
        ] {
            if used + more > max {
                return Err(format!(
                    "{more} {what}, and the polyhedron types before it use {used}: all types of a scene may have \
                     at most {max} {what} together (GPU constant memory)"
                ));
            }
        }
        g.polys[t] = PolyShape {
            vert_start: self.verts as u32,
            n_verts: v.len() as u32,
            face_start: self.faces as u32,
            n_faces: f.len() as u32,
            edge_start: self.edges as u32,
            n_edges: e.len() as u32,
            loop_start: self.loops as u32,
            n_loop: l as u32,
        };
        for (k, p) in v.iter().enumerate() {
            g.poly_verts[self.verts + k] = [p[0] as Real, p[1] as Real, p[2] as Real, 0.0];
        }
        let mut at = 0;
        for (k, face) in f.iter().enumerate() {
            let n = face.normal;
            g.poly_faces[self.faces + k] = [n[0] as Real, n[1] as Real, n[2] as Real, face.offset as Real];
            g.poly_face_loops[self.faces + k] = [at as u16, face.vertices.len() as u16];
            for &vi in &face.vertices {
                g.poly_loops[self.loops + at] = vi as u16;
                at += 1;
            }
        }
        let face_loops = &g.poly_face_loops[self.faces..self.faces + f.len()];
        let loops = &g.poly_loops[self.loops..self.loops + l];
        for (k, ed) in e.iter().enumerate() {
            let (i, j) = (ed[0] as u16, ed[1] as u16);
            let [fl, fr] = blaze_kernels::narrow_phase::edge_faces(face_loops, loops, i, j);
            g.poly_edges[self.edges + k] = [i, j, fl, fr];
        }
        (self.verts, self.faces, self.edges, self.loops) =
            (self.verts + v.len(), self.faces + f.len(), self.edges + e.len(), self.loops + l);
        Ok(())
    }
}

/// `true` when `x` is a normal (not zero, subnormal, infinite or NaN) `f32` once rounded.
fn normal_f32(x: f64) -> bool {
    (x as f32).is_normal()
}
