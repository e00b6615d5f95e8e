// `!(x < 0.0)` is deliberate: a NaN reads as "outside", i.e. no contact.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::math::{Real, Vec3};

/// What a segment inside a convex polyhedron contributes ([`contact_segment_poly`]), in
/// the polyhedron's body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentContacts {
    /// Unit normal on the polyhedron, pointing away from the segment: minus the normal of
    /// the face the segment is least deep behind.
    pub normal: Vec3,
    /// Contact points (body frame); the first `count` are valid.
    pub points: [Vec3; 2],
    /// Depth of each point behind that face (> 0).
    pub depths: [Real; 2],
    /// Number of valid points (0, 1 or 2).
    pub count: usize,
}

/// An object edge, the segment `a b` (polyhedron body frame), against the convex
/// polyhedron `faces` (outward unit normals, inside `n . x < w`).
///
/// **Clip.** Cyrus-Beck: the part `[t0, t1]` of the segment strictly inside every face
/// plane (a segment lying on a face plane is outside: a face that only touches an edge
/// gets no edge contact, so an edge along a resting face's border is not counted on top
/// of that face's vertex contacts). `None` when nothing is inside.
///
/// **Normal and depth.** For each face, the depth of the clipped part behind it is the
/// larger of its ends' depths (the clipped part is a segment, so that is how far the
/// polyhedron must move against the face normal to clear it); the face of least such
/// depth gives the normal (`-n_f`: the polyhedron is pushed away from the edge) and both
/// ends are measured behind that face. A segment crossing a face just behind it (a shelf
/// edge under a cube's bottom) thus gets the small depth behind that face at both ends,
/// not the zero depth of the side faces the ends lie on.
///
/// **Points.** The clipped ends, each with its depth when it is positive. An end that is
/// not clipped is the object's own vertex: it is kept only with `keep_a` / `keep_b`, so a
/// vertex shared by several edges is counted by one of them (its owner). The end an edge
/// keeps is decided by the same arithmetic on the same vertex in every edge through it,
/// so owner and non-owners agree on whether the vertex is inside.
///
/// Cost: two dot products per face for the clip, two more for the depths; no storage.
/// The result is continuous in the configuration except where the least-depth face
/// changes: there the depth is continuous but the normal turns (as in
/// [`super::contact_poly_poly`]).
#[inline(always)]
pub fn contact_segment_poly(
    a: Vec3,
    b: Vec3,
    faces: &[[Real; 4]],
    keep_a: bool,
    keep_b: bool,
) -> Option<SegmentContacts> {
    let mut t0: Real = 0.0;
    let mut t1: Real = 1.0;
    for pl in faces {
        let n = Vec3::from4(*pl);
        let da = n.dot(a) - pl[3];
        let db = n.dot(b) - pl[3];
        let (a_in, b_in) = (da < 0.0, db < 0.0);
        if !a_in && !b_in {
            return None;
        }
        if !a_in {
            // Entering: da >= 0 > db, so da - db > 0.
            let t = da / (da - db);
            // NaN propagates into t0 and reads as no contact below.
            if !(t <= t0) {
                t0 = t;
            }
        } else if !b_in {
            // Leaving: da < 0 <= db.
            let t = da / (da - db);
            if !(t >= t1) {
                t1 = t;
            }
        }
    }
    if !(t0 < t1) {
        return None;
    }
    let d = b - a;
    let p0 = if t0 > 0.0 { a + d * t0 } else { a };
    let p1 = if t1 < 1.0 { a + d * t1 } else { b };
    // The face the clipped part is least deep behind.
    let mut best = Real::INFINITY;
    let mut best_d = (0.0 as Real, 0.0 as Real);
    let mut best_n = Vec3::ZERO;
    for pl in faces {
        let n = Vec3::from4(*pl);
        let e0 = pl[3] - n.dot(p0);
        let e1 = pl[3] - n.dot(p1);
        let m = if e0 > e1 { e0 } else { e1 };
        if m < best {
            best = m;
            best_d = (e0, e1);
            best_n = n;
        }
    }
    let mut out = SegmentContacts { normal: -best_n, points: [Vec3::ZERO; 2], depths: [0.0; 2], count: 0 };
    let ends = [(p0, best_d.0, t0 > 0.0 || keep_a), (p1, best_d.1, t1 < 1.0 || keep_b)];
    for (p, depth, keep) in ends {
        if keep && depth > 0.0 {
            // count < 2: one slot per end.
            if let (Some(pp), Some(dd)) = (out.points.get_mut(out.count), out.depths.get_mut(out.count)) {
                *pp = p;
                *dd = depth;
                out.count += 1;
            }
        }
    }
    if out.count == 0 {
        None
    } else {
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cube [-1, 1]^3.
    const CUBE: [[Real; 4]; 6] = [
        [1.0, 0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [0.0, -1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 1.0],
        [0.0, 0.0, -1.0, 1.0],
    ];
    const TOL: Real = 1e-6;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() <= TOL
    }

    #[test]
    fn edge_across_the_bottom_gets_the_bottom_depth_at_both_side_faces() {
        // A shelf edge along y, 0.01 above the bottom face z = -1, at x = 0.3, running
        // through the cube: clipped at y = -1 and y = 1, depth 0.01 behind the bottom face,
        // normal +z (the cube is pushed up, away from the edge).
        let c =
            contact_segment_poly(Vec3::new(0.3, -5.0, -0.99), Vec3::new(0.3, 5.0, -0.99), &CUBE, true, true).unwrap();
        assert_eq!(c.count, 2);
        assert!(close(c.normal, Vec3::new(0.0, 0.0, 1.0)), "{c:?}");
        assert!(
            close(c.points[0], Vec3::new(0.3, -1.0, -0.99)) && close(c.points[1], Vec3::new(0.3, 1.0, -0.99)),
            "{c:?}"
        );
        assert!((c.depths[0] - 0.01).abs() <= TOL && (c.depths[1] - 0.01).abs() <= TOL, "{c:?}");
        // Tilted about x (z = -0.985 - 0.005 y): depth 0.02 at y = -1, 0.01 at y = 1.
        let c =
            contact_segment_poly(Vec3::new(0.3, -3.0, -0.97), Vec3::new(0.3, 5.0, -1.01), &CUBE, true, true).unwrap();
        assert_eq!(c.count, 2);
        assert!((c.depths[0] - 0.02).abs() <= TOL && (c.depths[1] - 0.01).abs() <= TOL, "{c:?}");
    }

    #[test]
    fn vertex_inside_is_kept_only_by_its_owner() {
        // A corner poking 0.1 into the +x face: edge from outside (2, 0.5, 0) to the vertex
        // (0.9, 0, 0). The entry point on the face has zero depth; the vertex has 0.1.
        let (out, v) = (Vec3::new(2.0, 0.5, 0.0), Vec3::new(0.9, 0.0, 0.0));
        let c = contact_segment_poly(out, v, &CUBE, false, true).unwrap();
        assert_eq!(c.count, 1);
        assert!(
            close(c.points[0], v) && (c.depths[0] - 0.1).abs() <= TOL && close(c.normal, Vec3::new(-1.0, 0.0, 0.0)),
            "{c:?}"
        );
        assert!(contact_segment_poly(out, v, &CUBE, false, false).is_none());
        // Reversed, the same vertex as `a`.
        let c = contact_segment_poly(v, out, &CUBE, true, false).unwrap();
        assert!(c.count == 1 && close(c.points[0], v));
    }

    #[test]
    fn segments_outside_or_on_a_face_give_nothing() {
        assert!(contact_segment_poly(Vec3::new(1.5, -5.0, 0.0), Vec3::new(1.5, 5.0, 0.0), &CUBE, true, true).is_none());
        // Passing beside a corner: inside each slab in turn but never inside all.
        assert!(contact_segment_poly(Vec3::new(0.5, 2.0, 0.0), Vec3::new(2.0, 0.5, 0.0), &CUBE, true, true).is_none());
        // Lying on the bottom face plane.
        assert!(
            contact_segment_poly(Vec3::new(0.0, -5.0, -1.0), Vec3::new(0.0, 5.0, -1.0), &CUBE, true, true).is_none()
        );
        // NaN is no contact.
        assert!(contact_segment_poly(Vec3::new(Real::NAN, 0.0, 0.0), Vec3::ZERO, &CUBE, true, true).is_none());
    }

    #[test]
    fn edge_pushed_into_a_side_face_pushes_along_its_normal() {
        // A vertical edge 0.05 inside the -x face: normal +x on the cube, depth 0.05 at the
        // top and bottom faces.
        let c =
            contact_segment_poly(Vec3::new(-0.95, 0.2, -3.0), Vec3::new(-0.95, 0.2, 3.0), &CUBE, true, true).unwrap();
        assert_eq!(c.count, 2);
        assert!(close(c.normal, Vec3::new(1.0, 0.0, 0.0)), "{c:?}");
        assert!((c.depths[0] - 0.05).abs() <= TOL && (c.depths[1] - 0.05).abs() <= TOL);
        assert!((c.points[0].z + 1.0).abs() <= TOL && (c.points[1].z - 1.0).abs() <= TOL);
    }
}
