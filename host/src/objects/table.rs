//! Scene objects -> the kernels' object rows ([`WallObject`]), polygon vertex table, mesh
//! triangle table and mesh grids, in device coordinates (scene coordinates minus the world
//! origin), and their surfaces for output.

use blaze_kernels::math::Real;
use std::f64::consts::PI;

use blaze_kernels::objects::{flags, kind, MeshTriangle, WallObject};

use super::grid::{build_grid, MAX_GRID_CELLS};
use super::stl::load_stl;
use crate::scene::object::object_motion;
use crate::scene::object::MAX_MESH_TRIANGLES;
use crate::scene::{unit, Caps, ObjectShape, Scene, SceneError, Shape};

/// The object tables of a scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjectTable {
    /// One row per scene object, in scene order, posed and flagged for t = 0.
    pub rows: Vec<WallObject>,
    /// Polygon vertices of all polygons (rest frame, device coordinates).
    pub verts: Vec<[Real; 4]>,
    /// The mesh table (rest frame, device coordinates): per mesh, its triangles
    /// (`first .. first + count`) followed by its edge rows (`edges` of them,
    /// [`super::edges::mesh_edges`]).
    pub triangles: Vec<MeshTriangle>,
    /// Mesh triangles in the table (without the edge rows).
    pub n_mesh_triangles: usize,
    /// The mesh cell table: per mesh its broad-phase grid ([`super::grid`]), at its row's
    /// `cells`.
    pub cells: Vec<u32>,
    /// The reach the grids are built for (m): the farthest a particle centre can be from a
    /// mesh triangle or edge it touches.
    pub reach: f64,
}

fn real3(a: [f64; 3]) -> [Real; 3] {
    a.map(|x| x as Real)
}

fn rel(p: [f64; 3], o: [f64; 3]) -> [f64; 3] {
    [p[0] - o[0], p[1] - o[1], p[2] - o[2]]
}

fn caps_bits(c: Caps) -> u32 {
    match c {
        Caps::None => 0,
        Caps::Start => flags::CAP_START,
        Caps::End => flags::CAP_END,
        Caps::Both => flags::CAP_START | flags::CAP_END,
    }
}

impl ObjectTable {
    /// The tables of a validated scene, device coordinates `x - origin`, mesh grids for
    /// particles reaching `reach` ([`ObjectTable::reach`]). Loads mesh files (an
    /// unreadable or bad file is an error naming `objects[i].file`).
    pub fn build(scene: &Scene, origin: [f64; 3], reach: f64) -> Result<ObjectTable, SceneError> {
        let mut t = ObjectTable { reach, ..ObjectTable::default() };
        // Rims of open cylinder and cone ends are edges for polyhedra only (spheres see the
        // exact circle): chords at most half the smallest polyhedron's bounding radius long.
        let rim_side = scene
            .particle_types
            .iter()
            .filter(|p| p.shape == Shape::Polyhedron)
            .map(|p| 0.5 * p.radius)
            .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.min(r))));
        let rims = super::solid::rims(scene);
        for (i, o) in scene.objects.iter().enumerate() {
            let (mut row, reference) = match &o.shape {
                ObjectShape::Polygon { vertices, two_sided } => {
                    let mut row = WallObject::still(kind::POLYGON, if *two_sided { flags::TWO_SIDED } else { 0 });
                    row.first = t.verts.len() as u32;
                    row.count = vertices.len() as u32;
                    let mut c = [0.0; 3];
                    for v in vertices {
                        let q = rel(*v, origin);
                        t.verts.push([q[0] as Real, q[1] as Real, q[2] as Real, 0.0]);
                        for d in 0..3 {
                            c[d] += q[d] / vertices.len() as f64;
                        }
                    }
                    (row, c)
                }
                ObjectShape::Cylinder { base, axis, length, radius, caps } => {
                    let mut row = WallObject::still(kind::CYLINDER, caps_bits(*caps));
                    row.base = real3(rel(*base, origin));
                    row.dir = real3(unit(*axis));
                    row.length = *length as Real;
                    row.radius0 = *radius as Real;
                    t.push_rims(
                        &mut row,
                        rel(*base, origin),
                        unit(*axis),
                        *length,
                        (*radius, *radius),
                        rims[i],
                        rim_side,
                    );
                    (row, rel(*base, origin))
                }
                ObjectShape::Cone { base, axis, length, radius_start, radius_end, caps } => {
                    let mut row = WallObject::still(kind::CONE, caps_bits(*caps));
                    row.base = real3(rel(*base, origin));
                    row.dir = real3(unit(*axis));
                    row.length = *length as Real;
                    row.radius0 = *radius_start as Real;
                    row.radius1 = *radius_end as Real;
                    t.push_rims(
                        &mut row,
                        rel(*base, origin),
                        unit(*axis),
                        *length,
                        (*radius_start, *radius_end),
                        rims[i],
                        rim_side,
                    );
                    (row, rel(*base, origin))
                }
                ObjectShape::Mesh { .. } | ObjectShape::Prism { .. } | ObjectShape::Box { .. } => {
                    // Prisms and boxes are closed one-sided meshes (super::solid).
                    let (tris, two_sided, path) = match &o.shape {
                        ObjectShape::Mesh { file, scale, two_sided } => {
                            let path = format!("objects[{i}].file");
                            (
                                load_stl(file, *scale).map_err(|e| SceneError::invalid(&path, e.to_string()))?,
                                two_sided,
                                path,
                            )
                        }
                        ObjectShape::Prism { vertices, extrude } => (
                            super::solid::prism_triangles(vertices, *extrude),
                            &false,
                            format!("objects[{i}].vertices"),
                        ),
                        ObjectShape::Box { centre, size, axes } => {
                            (super::solid::box_triangles(*centre, *size, *axes), &false, format!("objects[{i}].size"))
                        }
                        _ => unreachable!("matched above"),
                    };
                    if t.n_mesh_triangles + tris.len() > MAX_MESH_TRIANGLES {
                        return Err(SceneError::invalid(
                            path,
                            format!(
                                "the meshes have {} triangles in all, more than {MAX_MESH_TRIANGLES} (simplify the mesh)",
                                t.n_mesh_triangles + tris.len()
                            ),
                        ));
                    }
                    let mut row = WallObject::still(kind::MESH, if *two_sided { flags::TWO_SIDED } else { 0 });
                    if !matches!(o.shape, ObjectShape::Mesh { .. }) {
                        row.flags |= flags::CONVEX;
                    }
                    row.first = t.triangles.len() as u32;
                    row.count = tris.len() as u32;
                    let mut c = [0.0; 3];
                    for tri in &tris {
                        let mut m = [[0.0 as Real; 4]; 3];
                        for (k, corner) in tri.iter().enumerate() {
                            let q = rel(*corner, origin);
                            m[k] = [q[0] as Real, q[1] as Real, q[2] as Real, 0.0];
                            for d in 0..3 {
                                c[d] += q[d] / (3 * tris.len()) as f64;
                            }
                        }
                        t.triangles.push(m);
                    }
                    t.n_mesh_triangles += tris.len();
                    let edges = super::edges::mesh_edges(&t.triangles[row.first as usize..], *two_sided);
                    row.edges = edges.len() as u32;
                    t.triangles.extend(edges);
                    (row, c)
                }
            };
            let motion = object_motion(&scene.objects, i);
            match &motion.rotation {
                Some(r) => {
                    row.origin = real3(rel(r.axis_point, origin));
                    row.axis = real3(unit(r.axis));
                    row.omega = (r.rpm * 2.0 * PI / 60.0) as Real;
                }
                // No rotation: the reference point for lever arms and loads is the shape's
                // base or centroid.
                None => row.origin = real3(reference),
            }
            row.velocity = real3(motion.velocity);
            row.t_on = motion.t_on as Real;
            row.t_off = motion.t_off.map_or(Real::INFINITY, |t| t as Real);
            row.set_time(0.0);
            row.update(0.0);
            t.rows.push(row);
        }
        t.build_grids(MAX_GRID_CELLS)?;
        Ok(t)
    }

    /// (Re)builds every mesh's grid with at most `max_cells` cells. [`ObjectTable::build`]
    /// uses [`MAX_GRID_CELLS`]; 1 gives one cell listing every triangle and edge, which is
    /// the full loop (every particle tests everything: for comparing and measuring).
    pub fn build_grids(&mut self, max_cells: usize) -> Result<(), SceneError> {
        self.cells.clear();
        for (i, row) in self.rows.iter_mut().enumerate().filter(|(_, r)| r.kind == kind::MESH) {
            let (s, m) = (row.first as usize, (row.first + row.count) as usize);
            let e = m + row.edges as usize;
            build_grid(row, &self.triangles[s..m], &self.triangles[m..e], self.reach, max_cells, &mut self.cells)
                .map_err(|err| SceneError::invalid(format!("objects[{i}]"), err.to_string()))?;
        }
        Ok(())
    }

    /// Cylinder or cone `row` (device coordinates): in a scene with polyhedra (`side`: the
    /// longest chord), appends the rim rows of the ends `keep` selects
    /// ([`super::solid::rims`]) to the mesh table, the start end's first
    /// ([`super::solid::rim_rows`]), flags them and points `first` / `edges` at them.
    #[allow(clippy::too_many_arguments)]
    fn push_rims(
        &mut self,
        row: &mut WallObject,
        base: [f64; 3],
        dir: [f64; 3],
        length: f64,
        (r0, r1): (f64, f64),
        keep: [bool; 2],
        side: Option<f64>,
    ) {
        let Some(side) = side else { return };
        row.first = self.triangles.len() as u32;
        let slope = (r1 - r0) / length;
        let ends = [(0.0, r0, -1.0, flags::RIM_START), (length, r1, 1.0, flags::RIM_END)];
        for ((s, r, outward, bit), keep) in ends.into_iter().zip(keep) {
            if keep {
                let c = std::array::from_fn(|d| base[d] + dir[d] * s);
                let rows = super::solid::rim_rows(c, dir, r, slope, outward, super::solid::rim_segments(r, side));
                self.triangles.extend(rows);
                row.flags |= bit;
            }
        }
        row.edges = self.triangles.len() as u32 - row.first;
    }

    /// `true` when some object turns or translates (its pose must be rewritten every step).
    pub fn any_moving(&self) -> bool {
        self.rows.iter().any(WallObject::moves)
    }

    /// The surface of object `o` in its current pose, in scene coordinates (`origin`
    /// added back): points and polygons (indices into the points). Cylinders and cones are
    /// drawn with `segments` facets around.
    pub fn surface(&self, o: usize, origin: [f64; 3], segments: usize) -> (Vec<[f64; 3]>, Vec<Vec<usize>>) {
        let row = &self.rows[o];
        let pose = row.pose();
        let world = |p: [f64; 3]| -> [f64; 3] {
            let w = pose.to_world(blaze_kernels::math::Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real));
            [w.x as f64 + origin[0], w.y as f64 + origin[1], w.z as f64 + origin[2]]
        };
        let (mut pts, mut polys) = (Vec::new(), Vec::new());
        let (s, e) = (row.first as usize, row.first as usize + row.count as usize);
        match row.kind {
            kind::POLYGON => {
                for v in &self.verts[s..e] {
                    pts.push(world([v[0] as f64, v[1] as f64, v[2] as f64]));
                }
                polys.push((0..pts.len()).collect());
            }
            kind::MESH => {
                for tri in &self.triangles[s..e] {
                    let k = pts.len();
                    for c in tri {
                        pts.push(world([c[0] as f64, c[1] as f64, c[2] as f64]));
                    }
                    polys.push(vec![k, k + 1, k + 2]);
                }
            }
            _ => {
                let (r0, r1) =
                    if row.kind == kind::CONE { (row.radius0, row.radius1) } else { (row.radius0, row.radius0) };
                let b = row.base.map(f64::from);
                let d = row.dir.map(f64::from);
                // Two unit vectors across the axis.
                let a = if d[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
                let u = unit([d[1] * a[2] - d[2] * a[1], d[2] * a[0] - d[0] * a[2], d[0] * a[1] - d[1] * a[0]]);
                let v = [d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0]];
                let len = row.length as f64;
                let n = segments.max(3);
                for (s_ax, r) in [(0.0, r0 as f64), (len, r1 as f64)] {
                    for k in 0..n {
                        let ang = 2.0 * PI * k as f64 / n as f64;
                        let (c, sn) = (ang.cos() * r, ang.sin() * r);
                        pts.push(world(std::array::from_fn(|q| b[q] + d[q] * s_ax + u[q] * c + v[q] * sn)));
                    }
                }
                for k in 0..n {
                    let k1 = (k + 1) % n;
                    polys.push(vec![k, k1, n + k1, n + k]);
                }
                if row.flags & flags::CAP_START != 0 {
                    polys.push((0..n).collect());
                }
                if row.flags & flags::CAP_END != 0 {
                    polys.push((n..2 * n).collect());
                }
            }
        }
        (pts, polys)
    }
}
