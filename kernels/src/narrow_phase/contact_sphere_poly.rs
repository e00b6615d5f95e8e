// `!(x > 0.0)` is deliberate throughout: a NaN reads as "no contact".
// max/min rather than clamp: clamp carries an assertion (a panicking path on the GPU).
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::manual_clamp)]

use super::contact_poly_poly::{face_loop, vert};
use super::Contact;
use crate::math::{sqrt, Quat, Real, Vec3};
use crate::params::PolyView;

/// Contact between sphere i (centre `xs`, radius `r`) and convex polyhedron j (centre of
/// mass `xp`, orientation `qp`, tables `p`), seen from the sphere: `normal` points from
/// the polyhedron towards the sphere.
///
/// Works in the polyhedron's body frame. Outside: the closest point q of the surface to
/// the centre (a face interior, an edge or a vertex), found over the faces whose plane the
/// centre is in front of; normal = (centre - q) / distance (the face normal itself in a
/// face interior), depth = r - distance. Centre inside: the face of least penetration s
/// (signed distance s <= 0), normal = that face's normal, q = the centre projected onto
/// it, depth = r - s. Returns `None` as soon as the centre is more than r in front of any
/// face plane, or when the closest distance is at least r.
///
/// Lever arms as for two spheres: `arm_i = -normal * r`, `arm_j = q - xp` (world frame).
///
/// Continuity: outside, q, the normal and the depth are continuous (the closest point is
/// Lipschitz in the centre). Across the surface the depth and q stay continuous, the
/// normal jumps where the centre crosses at an edge or vertex. Inside, the face of least
/// penetration switches between faces at equal distance, and q and the normal jump there.
#[inline(always)]
pub fn contact_sphere_poly(xs: Vec3, r: Real, xp: Vec3, qp: Quat, p: &PolyView) -> Option<Contact> {
    let c = qp.rotate_inv(xs - xp);
    let mut smax = Real::NEG_INFINITY;
    let mut nmax = Vec3::ZERO;
    for f in p.faces {
        let n = Vec3::from4(*f);
        let s = n.dot(c) - f[3];
        if !(s < r) {
            return None;
        }
        if s > smax {
            smax = s;
            nmax = n;
        }
    }
    if !(smax > Real::NEG_INFINITY) {
        return None;
    }
    let (q, n, depth) = if smax <= 0.0 {
        (c - nmax * smax, nmax, r - smax)
    } else {
        // Closest point over the faces the centre is in front of.
        let mut best_d2 = Real::INFINITY;
        let mut best_q = c;
        let mut interior = false;
        let mut interior_n = nmax;
        for (f, pl) in p.faces.iter().enumerate() {
            let n = Vec3::from4(*pl);
            let s = n.dot(c) - pl[3];
            if !(s > 0.0) {
                continue;
            }
            let lp = face_loop(p, f);
            let Some(&last) = lp.last() else { continue };
            let proj = c - n * s;
            let mut inside = true;
            let mut edge_d2 = Real::INFINITY;
            let mut edge_q = proj;
            let mut v0 = vert(p, last);
            for &i in lp {
                let v1 = vert(p, i);
                let e = v1 - v0;
                if e.cross(proj - v0).dot(n) < 0.0 {
                    inside = false;
                }
                // Closest point of the segment v0 v1 to c.
                let e2 = e.length_squared();
                let u = if e2 > 0.0 { ((c - v0).dot(e) / e2).max(0.0).min(1.0) } else { 0.0 };
                let qe = v0 + e * u;
                let d2 = (c - qe).length_squared();
                if d2 < edge_d2 {
                    edge_d2 = d2;
                    edge_q = qe;
                }
                v0 = v1;
            }
            let (d2, qf) = if inside { (s * s, proj) } else { (edge_d2, edge_q) };
            if d2 < best_d2 {
                best_d2 = d2;
                best_q = qf;
                interior = inside;
                interior_n = n;
            }
        }
        if !(best_d2 < r * r) {
            return None;
        }
        let dist = sqrt(best_d2);
        let n = if interior {
            interior_n
        } else if dist > 1e-6 * r {
            (c - best_q) * (1.0 / dist)
        } else {
            nmax
        };
        (best_q, n, r - dist)
    };
    let normal = qp.rotate(n);
    Some(Contact { normal, depth, arm_i: normal * -r, arm_j: qp.rotate(q) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narrow_phase::test_shapes::{axis_angle, Shape};

    const I: Quat = Quat::IDENTITY;

    /// Asserts normal, depth, arms (arm_i = -normal r, xp + arm_j = point) within `tol`.
    #[track_caller]
    fn check(c: Option<Contact>, r: Real, xp: Vec3, normal: Vec3, depth: Real, point: Vec3, tol: Real) {
        let c = c.expect("contact expected");
        assert!((c.normal - normal).length() <= tol, "normal {:?} expected {normal:?}", c.normal);
        assert!((c.depth - depth).abs() <= tol, "depth {} expected {depth}", c.depth);
        assert!((c.arm_i + normal * r).length() <= tol, "arm_i {:?}", c.arm_i);
        assert!((xp + c.arm_j - point).length() <= tol, "point {:?} expected {point:?}", xp + c.arm_j);
    }

    #[test]
    fn face_edge_vertex_and_inside() {
        // Unit-half-edge cube at the origin; tolerances 1e-6.
        let cube = Shape::cube(1.0);
        let p = cube.view();
        let s = 0.3 / (2.0 as Real).sqrt();
        let t = 0.3 / (3.0 as Real).sqrt();
        let o = Vec3::ZERO;
        // Face: 0.4 above the top face.
        check(
            contact_sphere_poly(Vec3::new(0.2, 0.3, 1.4), 0.5, o, I, &p),
            0.5,
            o,
            Vec3::new(0.0, 0.0, 1.0),
            0.1,
            Vec3::new(0.2, 0.3, 1.0),
            1e-6,
        );
        // Edge (x = 1, z = 1): 0.3 away along (1, 0, 1) / sqrt 2.
        let n = Vec3::new(1.0, 0.0, 1.0) * (1.0 / (2.0 as Real).sqrt());
        check(
            contact_sphere_poly(Vec3::new(1.0 + s, 0.1, 1.0 + s), 0.5, o, I, &p),
            0.5,
            o,
            n,
            0.2,
            Vec3::new(1.0, 0.1, 1.0),
            1e-6,
        );
        // Vertex (1, 1, 1): 0.3 away along the diagonal.
        let n = Vec3::new(1.0, 1.0, 1.0) * (1.0 / (3.0 as Real).sqrt());
        check(
            contact_sphere_poly(Vec3::new(1.0 + t, 1.0 + t, 1.0 + t), 0.5, o, I, &p),
            0.5,
            o,
            n,
            0.2,
            Vec3::new(1.0, 1.0, 1.0),
            1e-6,
        );
        // Centre inside, 0.1 from the +x face: depth r + 0.1.
        check(
            contact_sphere_poly(Vec3::new(0.9, 0.2, 0.1), 0.5, o, I, &p),
            0.5,
            o,
            Vec3::new(1.0, 0.0, 0.0),
            0.6,
            Vec3::new(1.0, 0.2, 0.1),
            1e-6,
        );
        // Centre exactly on an edge: depth r, point on the edge, a face normal.
        let c = contact_sphere_poly(Vec3::new(1.0, 0.3, 1.0), 0.5, o, I, &p).expect("contact");
        assert!((c.depth - 0.5).abs() < 1e-6 && (c.normal.x == 1.0 || c.normal.z == 1.0), "{c:?}");
        assert!((c.arm_j - Vec3::new(1.0, 0.3, 1.0)).length() < 1e-6);
    }

    #[test]
    fn separated() {
        let cube = Shape::cube(1.0);
        let p = cube.view();
        // In front of a face by more than r.
        assert!(contact_sphere_poly(Vec3::new(0.0, 0.0, 1.6), 0.5, Vec3::ZERO, I, &p).is_none());
        // Near the edge (1, 1, z): 0.424 from it, r = 0.4, though 0.3 in front of both faces
        // and well inside the cube's bounding sphere.
        assert!(contact_sphere_poly(Vec3::new(1.3, 1.3, 0.0), 0.4, Vec3::ZERO, I, &p).is_none());
        assert!(contact_sphere_poly(Vec3::new(1.3, 1.3, 0.0), 0.43, Vec3::ZERO, I, &p).is_some());
    }

    #[test]
    fn rotated_and_translated_polyhedron() {
        // The edge case of `face_edge_vertex_and_inside`, with the box moved and turned:
        // the result turns with it (1e-5).
        let cube = Shape::cube(1.0);
        let p = cube.view();
        let q = axis_angle([0.3, -0.5, 0.8], 1.1);
        let xp = Vec3::new(3.0, -1.0, 2.0);
        let s = 0.3 / (2.0 as Real).sqrt();
        let xs = xp + q.rotate(Vec3::new(1.0 + s, 0.1, 1.0 + s));
        let n = q.rotate(Vec3::new(1.0, 0.0, 1.0) * (1.0 / (2.0 as Real).sqrt()));
        check(contact_sphere_poly(xs, 0.5, xp, q, &p), 0.5, xp, n, 0.2, xp + q.rotate(Vec3::new(1.0, 0.1, 1.0)), 1e-5);
        // A tetrahedron: the sphere over the centre of a face (normal (1, 1, 1) / sqrt 3 for
        // the face opposite (-1, -1, -1) ... here the face through the other three).
        let tet = Shape::tetra(1.0);
        let n = Vec3::new(-1.0, -1.0, -1.0) * (1.0 / (3.0 as Real).sqrt());
        let foot = Vec3::new(-1.0, -1.0, -1.0) * (1.0 / 3.0);
        let c = contact_sphere_poly(foot + n * 0.2, 0.25, Vec3::ZERO, I, &tet.view());
        check(c, 0.25, Vec3::ZERO, n, 0.05, foot, 1e-6);
    }

    #[test]
    fn circling_a_box_is_continuous() {
        // A sphere of r = 0.6 orbits a box at 1.3 from its centre through face, edge and vertex
        // regions; steps of ~8e-4: the point and the depth change by at most
        // 2 times the step; outside (at distance d) the normal turns by at most 1.5 step / d
        // (it follows the direction to the closest point, whose rate is 1 / d).
        let bx = Shape::cuboid([1.0, 0.7, 0.5]);
        let p = bx.view();
        let q = axis_angle([0.1, 0.2, 1.0], 0.3);
        let n = 10000;
        let mut prev: Option<(Contact, Vec3)> = None;
        for k in 0..=n {
            let a = crate::math::consts::TAU * k as Real / n as Real;
            let xs = Vec3::new(1.3 * a.cos(), 1.3 * a.sin(), 0.9 * (2.0 * a).sin());
            let step = 1.3 * crate::math::consts::TAU / n as Real * 2.0;
            let c = contact_sphere_poly(xs, 0.6, Vec3::ZERO, q, &p);
            if let (Some(c), Some((pc, pp))) = (c, prev) {
                assert!((c.depth - pc.depth).abs() <= step, "step {k}: {pc:?} -> {c:?}");
                assert!((c.arm_j - pp).length() <= step, "step {k}: {pc:?} -> {c:?}");
                let d = (0.6 - c.depth).min(0.6 - pc.depth);
                if d > 0.0 {
                    assert!((c.normal - pc.normal).length() <= 1.5 * step / d, "step {k}: {pc:?} -> {c:?}");
                }
            }
            prev = c.map(|c| (c, c.arm_j));
        }
    }
}
