//! The contact of a particle with a boundary object of any kind: the particle mapped into
//! the object's rest frame, the `contact_<a>_<b>` function of the object's kind, and the
//! contacts mapped back to the world (`crate::objects` holds the objects' data and poses).

use crate::math::{Quat, Real, Vec3};
use crate::narrow_phase::{
    contact_point_cone, contact_point_cylinder, contact_point_polygon, contact_point_triangle, contact_segment_poly,
    contact_sphere_cone, contact_sphere_cylinder, contact_sphere_mesh, contact_sphere_polygon, polygon_normal, Contact,
};
use crate::objects::{flags, kind, mesh_cell, MeshCell, MeshEdge, ObjectTables, WallObject, RIM_BLOCK};

/// Contacts of sphere (world centre `x`, radius `r`) with object `obj` in its current pose,
/// written to `out` (at most `out.len()`, [`crate::objects::MAX_OBJECT_CONTACTS`] is enough for every kind),
/// their number returned. A mesh tests the triangles of the centre's grid cell
/// ([`mesh_cell`]). Inactive objects are not tested here: the caller checks
/// [`WallObject::is_active`].
///
/// Returned contacts are in the world frame: `normal` and `arm_i` rotated, `arm_j` =
/// contact point - `centre(t)`.
#[inline(always)]
pub fn contact_sphere_object(obj: &WallObject, tables: &ObjectTables, x: Vec3, r: Real, out: &mut [Contact]) -> usize {
    let pose = obj.pose();
    let xr = pose.to_rest(x);
    let start = obj.first as usize;
    let end = start.saturating_add(obj.count as usize);
    let n = match obj.kind {
        kind::POLYGON => {
            let verts = tables.verts.get(start..end).unwrap_or(&[]);
            match (contact_sphere_polygon(xr, r, verts, obj.two_sided(), pose.origin), out.first_mut()) {
                (Some(c), Some(o)) => {
                    *o = c;
                    1
                }
                _ => 0,
            }
        }
        kind::CYLINDER => contact_sphere_cylinder(xr, r, &obj.cylinder(), pose.origin, out),
        kind::CONE => contact_sphere_cone(xr, r, &obj.frustum(), pose.origin, out),
        kind::MESH => {
            let tris = tables.mesh.get(start..end).unwrap_or(&[]);
            contact_sphere_mesh(xr, r, tris, mesh_cell(obj, tables.cells, xr).tris, obj.two_sided(), pose.origin, out)
        }
        _ => 0,
    };
    let n = if n < out.len() { n } else { out.len() };
    for c in out.iter_mut().take(n) {
        c.normal = pose.rotation.rotate(c.normal);
        c.arm_i = pose.rotation.rotate(c.arm_i);
        c.arm_j = pose.rotation.rotate(c.arm_j);
    }
    n
}

/// Contacts of a point `p` (world; a polyhedron vertex) behind the surface of object `obj`
/// by less than `max_depth`, written to `out`, their number returned: the `contact_point_*`
/// function of the kind in the rest frame, mapped back as in [`contact_sphere_object`].
/// Faces and caps only, no edges (see the point functions). `arm_i` is zero: the caller
/// sets the vertex's lever arm. A mesh gives one contact per triangle of `cell` (the grid
/// cell of the particle's centre, [`object_cell`]) the point is behind, at most `out.len()`
/// (the first in triangle order).
#[inline(always)]
pub fn contact_point_object(
    obj: &WallObject,
    tables: &ObjectTables,
    cell: MeshCell,
    p: Vec3,
    max_depth: Real,
    out: &mut [Contact],
) -> usize {
    let pose = obj.pose();
    let pr = pose.to_rest(p);
    let start = obj.first as usize;
    let end = start.saturating_add(obj.count as usize);
    let one = |c: Option<Contact>, out: &mut [Contact]| match (c, out.first_mut()) {
        (Some(c), Some(o)) => {
            *o = c;
            1
        }
        _ => 0,
    };
    let n = match obj.kind {
        kind::POLYGON => {
            let verts = tables.verts.get(start..end).unwrap_or(&[]);
            one(contact_point_polygon(pr, verts, max_depth, pose.origin), out)
        }
        kind::CYLINDER => contact_point_cylinder(pr, max_depth, &obj.cylinder(), pose.origin, out),
        kind::CONE => contact_point_cone(pr, max_depth, &obj.frustum(), pose.origin, out),
        kind::MESH => {
            let tris = tables.mesh.get(start..end).unwrap_or(&[]);
            let mut k = 0;
            for &i in cell.tris {
                if k >= out.len() {
                    break;
                }
                let Some(t) = tris.get(i as usize) else { continue };
                let (a, b, c) = (Vec3::from4(t[0]), Vec3::from4(t[1]), Vec3::from4(t[2]));
                if let (Some(c), Some(o)) =
                    (contact_point_triangle(pr, a, b, c, max_depth, pose.origin), out.get_mut(k))
                {
                    *o = c;
                    k += 1;
                }
            }
            k
        }
        _ => 0,
    };
    let n = if n < out.len() { n } else { out.len() };
    for c in out.iter_mut().take(n) {
        c.normal = pose.rotation.rotate(c.normal);
        c.arm_j = pose.rotation.rotate(c.arm_j);
    }
    n
}

/// Squared distance from `p` to the segment `a b`.
// No `clamp`: it carries a panic path.
#[allow(clippy::manual_clamp)]
#[inline(always)]
fn segment_dist2(p: Vec3, a: Vec3, b: Vec3) -> Real {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 { d.dot(p - a) / l2 } else { 0.0 };
    let t = if t < 0.0 {
        0.0
    } else if t > 1.0 {
        1.0
    } else {
        t
    };
    (p - (a + d * t)).length_squared()
}

/// Cylinder / cone `obj`: `true` when the rest-frame point `xr` is within `reach` of the
/// circle of an end the host wrote rim rows for ([`flags::RIM_START`], [`flags::RIM_END`]),
/// allowing for the chords (`rows`: vertices on the circle, so a chord is inside it by
/// less than half its length, taken from the first row).
#[inline(always)]
fn near_open_rim(obj: &WallObject, rows: &[MeshEdge], xr: Vec3, reach: Real) -> bool {
    let Some(row) = rows.first() else { return false };
    let slack = (Vec3::from4(row[1]) - Vec3::from4(row[0])).length() * 0.5;
    let lim = reach + slack;
    let (base, dir) = (Vec3::from3(obj.base), Vec3::from3(obj.dir));
    let s = dir.dot(xr - base);
    let rho = (xr - base - dir * s).length();
    let r_end = if obj.kind == kind::CONE { obj.radius1 } else { obj.radius0 };
    let ends = [(0.0, obj.radius0, flags::RIM_START), (obj.length, r_end, flags::RIM_END)];
    for (s_end, radius, rim) in ends {
        let (ds, dr) = (s - s_end, rho - radius);
        if obj.flags & rim != 0 && ds * ds + dr * dr <= lim * lim {
            return true;
        }
    }
    false
}

/// Contacts of the object's *edges* with a convex polyhedron (centre of mass `x`,
/// orientation `q`, bounding radius `r`, body-frame face planes `faces`), passed to
/// `emit` one by one in the world frame (`normal` from the object towards the particle,
/// `arm_i` from the centre to the point, `arm_j` from the object's rotation centre):
/// what [`contact_point_object`] (particle vertices behind object faces) does not see.
///
/// * Polygons: every side, vertex `i` counted by the side that starts there; one-sided
///   polygons act only on a centre in front of their plane.
/// * Meshes: the edge rows ([`MeshEdge`]) of `cell` (the grid cell of the particle's
///   centre, [`object_cell`]), each edge once, vertices by their owning row, the row's side
///   test.
/// * Cylinders and cones: the rims of open ends, as chords (rows from `first`, written by
///   the host like mesh edge rows: each vertex owned by one row, `m` the wall's inward
///   normal), for a centre within `r` of a rim circle, in front of the wall or beyond the
///   end plane (where spheres meet the rim too).
///
/// Each edge within `r` of the centre is clipped against the faces
/// ([`contact_segment_poly`]): up to two points per edge. Bounded by the polygon's vertex
/// count or the mesh's edge count; nothing is stored.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn poly_edge_contacts_object(
    obj: &WallObject,
    tables: &ObjectTables,
    cell: MeshCell,
    (x, q, r): (Vec3, Quat, Real),
    faces: &[[Real; 4]],
    mut emit: impl FnMut(Contact),
) {
    let pose = obj.pose();
    let xr = pose.to_rest(x);
    // Rest frame -> body frame: p_b = q^-1 (centre + R (p - origin) - x).
    let qi = Quat { w: q.w, x: -q.x, y: -q.y, z: -q.z };
    let to_body = qi * pose.rotation;
    let offset = qi.rotate(pose.centre - x);
    // Generous against rounding: an object vertex inside the polyhedron is within r of
    // the centre, so every edge through it passes this test.
    let reach = r * 1.001;
    let reach2 = reach * reach;
    let mut edge = |a: Vec3, b: Vec3, keep_a: bool, keep_b: bool| {
        if segment_dist2(xr, a, b) > reach2 {
            return;
        }
        let ab = to_body.rotate(a - pose.origin) + offset;
        let bb = to_body.rotate(b - pose.origin) + offset;
        if let Some(s) = contact_segment_poly(ab, bb, faces, keep_a, keep_b) {
            let normal = q.rotate(s.normal);
            for (p, depth) in s.points.iter().zip(s.depths.iter()).take(s.count) {
                let arm = q.rotate(*p);
                emit(Contact { normal, depth: *depth, arm_i: arm, arm_j: x + arm - pose.centre });
            }
        }
    };
    let start = obj.first as usize;
    let end = start.saturating_add(obj.count as usize);
    match obj.kind {
        kind::POLYGON => {
            let verts = tables.verts.get(start..end).unwrap_or(&[]);
            let (Some(first), Some(last)) = (verts.first(), verts.last()) else { return };
            if verts.len() < 3 {
                return;
            }
            if !obj.two_sided() && polygon_normal(verts).dot(xr - Vec3::from4(*first)) < 0.0 {
                return;
            }
            let mut a = Vec3::from4(*last);
            for v in verts {
                let b = Vec3::from4(*v);
                // The side ending at vertex k counts vertex k - 1 (its start).
                edge(a, b, true, false);
                a = b;
            }
        }
        kind::MESH => {
            let rows = tables.mesh.get(end..end.saturating_add(obj.edges as usize)).unwrap_or(&[]);
            for &e in cell.edges {
                let Some(row) = rows.get(e as usize) else { continue };
                let (a, b, m) = (Vec3::from4(row[0]), Vec3::from4(row[1]), Vec3::from4(row[2]));
                if m.dot(xr - a) < 0.0 {
                    continue;
                }
                edge(a, b, row[0][3] != 0.0, row[1][3] != 0.0);
            }
        }
        kind::CYLINDER | kind::CONE => {
            // Rim rows of the open ends (count = 0, so they start at `first`), looked at
            // only near a rim circle, in blocks of RIM_BLOCK chords (host: a multiple per rim).
            let rows = tables.mesh.get(end..end.saturating_add(obj.edges as usize)).unwrap_or(&[]);
            if !near_open_rim(obj, rows, xr, reach) {
                return;
            }
            let dir = Vec3::from3(obj.dir);
            let mut k = 0;
            while k < rows.len() {
                let e = if k + RIM_BLOCK < rows.len() { k + RIM_BLOCK } else { rows.len() };
                let block = rows.get(k..e).unwrap_or(&[]);
                k = e;
                // The block's arc (at most half the circle) lies within |a b| of the middle
                // of its end points a, b.
                if let (Some(f), Some(l)) = (block.first(), block.last()) {
                    let (a, b) = (Vec3::from4(f[0]), Vec3::from4(l[1]));
                    let lim = reach + (b - a).length();
                    if ((a + b) * 0.5 - xr).length_squared() > lim * lim {
                        continue;
                    }
                }
                for row in block {
                    let (a, b, m) = (Vec3::from4(row[0]), Vec3::from4(row[1]), Vec3::from4(row[2]));
                    // As for spheres: the rim acts on a centre beyond its end plane (lane
                    // w of m: the end's outward sign along `dir`) or in front of the wall.
                    let beyond = row[2][3] * dir.dot(xr - a) > 0.0;
                    if !beyond && m.dot(xr - a) < 0.0 {
                        continue;
                    }
                    edge(a, b, row[0][3] != 0.0, row[1][3] != 0.0);
                }
            }
        }
        _ => {}
    }
}
