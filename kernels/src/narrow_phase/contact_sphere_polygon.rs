use super::contact_sphere_triangle::{planar_contact, Region};
use super::Contact;
use crate::math::{Real, Vec3};

/// Unit normal of a planar polygon by Newell's method (sum of the edges' cross products
/// about the first vertex): exact for planar polygons and robust when three consecutive
/// vertices are collinear. Counter-clockwise vertices give the front normal.
#[inline(always)]
pub fn polygon_normal(verts: &[[Real; 4]]) -> Vec3 {
    let Some(first) = verts.first() else { return Vec3::ZERO };
    let o = Vec3::from4(*first);
    let mut n = Vec3::ZERO;
    let mut prev = Vec3::ZERO;
    for v in verts.iter().skip(1) {
        let cur = Vec3::from4(*v) - o;
        n += prev.cross(cur);
        prev = cur;
    }
    let l = n.length();
    if l > 0.0 {
        n * (1.0 / l)
    } else {
        n
    }
}

/// Closest point of the convex planar polygon `verts` (counter-clockwise about the unit
/// normal `n`) to `p`, and its region: the projection when it falls inside every edge,
/// otherwise the nearest point over the edges (first edge wins ties). Edge `i` runs from
/// vertex `i` to vertex `i + 1`.
#[inline(always)]
pub fn closest_point_polygon(p: Vec3, verts: &[[Real; 4]], n: Vec3) -> (Vec3, Region) {
    let Some(last) = verts.last() else { return (p, Region::Face) };
    let count = verts.len() as u32;
    // First pass: inside test against every edge.
    let mut inside = true;
    let mut a = Vec3::from4(*last);
    for v in verts {
        let b = Vec3::from4(*v);
        if (b - a).cross(p - a).dot(n) < 0.0 {
            inside = false;
        }
        a = b;
    }
    if inside {
        return (p - n * n.dot(p - a), Region::Face);
    }
    // Outside: the closest boundary point of a convex polygon is the nearest edge point.
    let mut best = (a, Region::Vertex(0));
    let mut best_d2 = Real::INFINITY;
    let mut a = Vec3::from4(*last);
    for (k, v) in verts.iter().enumerate() {
        let b = Vec3::from4(*v);
        let e = b - a;
        let t = e.dot(p - a) / e.length_squared();
        // This edge runs from vertex k - 1 to vertex k.
        let i = if k == 0 { count - 1 } else { k as u32 - 1 };
        let (q, region) = if t <= 0.0 {
            (a, Region::Vertex(i))
        } else if t >= 1.0 {
            (b, Region::Vertex(k as u32))
        } else {
            (a + e * t, Region::Edge(i))
        };
        let d2 = (p - q).length_squared();
        if d2 < best_d2 {
            best_d2 = d2;
            best = (q, region);
        }
        a = b;
    }
    best
}

/// Contact between a sphere (centre `x`, radius `r`) and a finite convex planar polygon
/// (`verts`, at least 3, counter-clockwise seen from the front; the object with rotation
/// centre `reference`): face, edge and vertex regions, one contact at the closest point.
/// One- or two-sided exactly as [`super::contact_sphere_triangle`]. `arm_i = normal * -r`,
/// `arm_j` = closest point - `reference`.
#[inline(always)]
pub fn contact_sphere_polygon(
    x: Vec3,
    r: Real,
    verts: &[[Real; 4]],
    two_sided: bool,
    reference: Vec3,
) -> Option<Contact> {
    if verts.len() < 3 {
        return None;
    }
    let n = polygon_normal(verts);
    let (q, region) = closest_point_polygon(x, verts, n);
    planar_contact(x, r, r, q, region == Region::Face, n, two_sided, true, reference)
}

/// Point (polyhedron vertex) `p` behind the front of the polygon: depth `-s` for
/// `-max_depth < s < 0` with the projection inside, normal the front normal; `arm_i` zero,
/// `arm_j` = projection - `reference`.
#[inline(always)]
pub fn contact_point_polygon(p: Vec3, verts: &[[Real; 4]], max_depth: Real, reference: Vec3) -> Option<Contact> {
    if verts.len() < 3 {
        return None;
    }
    let n = polygon_normal(verts);
    let (q, region) = closest_point_polygon(p, verts, n);
    planar_contact(p, 0.0, max_depth, q, region == Region::Face, n, false, false, reference)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Tolerance for hand-computed values: 1e-6.
    const TOL: Real = 1e-6;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() <= TOL
    }

    /// A 2 x 2 square in z = 1 with an extra collinear vertex on its first edge (Newell's
    /// normal must not care), front +z.
    const SQ: [[Real; 4]; 5] =
        [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], [2.0, 0.0, 1.0, 0.0], [2.0, 2.0, 1.0, 0.0], [0.0, 2.0, 1.0, 0.0]];

    #[test]
    fn normal_and_regions_of_a_square() {
        let n = polygon_normal(&SQ);
        assert_eq!(n, Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(closest_point_polygon(Vec3::new(0.5, 1.5, 3.0), &SQ, n), (Vec3::new(0.5, 1.5, 1.0), Region::Face));
        // Beyond edge 2 (vertex 2 -> 3, x = 2).
        assert_eq!(
            closest_point_polygon(Vec3::new(2.5, 1.5, 1.2), &SQ, n),
            (Vec3::new(2.0, 1.5, 1.0), Region::Edge(2))
        );
        // Beyond edge 4 (vertex 4 -> 0, x = 0).
        assert_eq!(
            closest_point_polygon(Vec3::new(-1.0, 0.5, 1.0), &SQ, n),
            (Vec3::new(0.0, 0.5, 1.0), Region::Edge(4))
        );
        // Beyond vertex 3 (2, 2) and vertex 0.
        assert_eq!(
            closest_point_polygon(Vec3::new(3.0, 3.0, 1.0), &SQ, n),
            (Vec3::new(2.0, 2.0, 1.0), Region::Vertex(3))
        );
        assert_eq!(
            closest_point_polygon(Vec3::new(-1.0, -1.0, 0.0), &SQ, n),
            (Vec3::new(0.0, 0.0, 1.0), Region::Vertex(0))
        );
    }

    #[test]
    fn sphere_contacts_face_edge_vertex_and_back() {
        let o = Vec3::new(1.0, 1.0, 1.0);
        // Face: 0.3 above, r 0.5.
        let c = contact_sphere_polygon(Vec3::new(0.5, 1.5, 1.3), 0.5, &SQ, false, o).unwrap();
        assert!(close(c.normal, Vec3::new(0.0, 0.0, 1.0)) && (c.depth - 0.2).abs() <= TOL);
        assert!(close(c.arm_i, Vec3::new(0.0, 0.0, -0.5)) && close(c.arm_j, Vec3::new(-0.5, 0.5, 0.0)));
        // Edge x = 2: d = (0.3, 0, 0.4), |d| = 0.5.
        let c = contact_sphere_polygon(Vec3::new(2.3, 1.0, 1.4), 0.6, &SQ, false, o).unwrap();
        assert!(close(c.normal, Vec3::new(0.6, 0.0, 0.8)) && (c.depth - 0.1).abs() <= TOL, "{c:?}");
        assert!(close(c.arm_j, Vec3::new(1.0, 0.0, 0.0)));
        // Vertex (2, 2, 1): d = (0.3, 0.4, 0), |d| = 0.5.
        let c = contact_sphere_polygon(Vec3::new(2.3, 2.4, 1.0), 0.6, &SQ, false, o).unwrap();
        assert!(close(c.normal, Vec3::new(0.6, 0.8, 0.0)) && (c.depth - 0.1).abs() <= TOL, "{c:?}");
        // Behind: one-sided pushes to the front (depth r + 0.2), two-sided away (r - 0.2).
        let x = Vec3::new(1.0, 1.0, 0.8);
        let c = contact_sphere_polygon(x, 0.5, &SQ, false, o).unwrap();
        assert!(close(c.normal, Vec3::new(0.0, 0.0, 1.0)) && (c.depth - 0.7).abs() <= TOL);
        let c = contact_sphere_polygon(x, 0.5, &SQ, true, o).unwrap();
        assert!(close(c.normal, Vec3::new(0.0, 0.0, -1.0)) && (c.depth - 0.3).abs() <= TOL);
        assert!(contact_sphere_polygon(Vec3::new(2.3, 1.0, 0.6), 0.6, &SQ, false, o).is_none());
        assert!(contact_sphere_polygon(Vec3::new(3.0, 1.0, 1.0), 0.6, &SQ, true, o).is_none());
    }

    #[test]
    fn tilted_hexagon_face_contact() {
        // Regular hexagon of circumradius 1 in the plane x + z = 0 (front (1, 0, 1)/sqrt 2),
        // centred on the origin: spanned by u = (1, 0, -1)/sqrt 2 and v = (0, 1, 0).
        let h = crate::math::consts::FRAC_1_SQRT_2;
        let u = Vec3::new(h, 0.0, -h);
        let v = Vec3::new(0.0, 1.0, 0.0);
        let mut verts = [[0.0; 4]; 6];
        let cs = [
            (1.0, 0.0),
            (0.5, 0.866_025_4),
            (-0.5, 0.866_025_4),
            (-1.0, 0.0),
            (-0.5, -0.866_025_4),
            (0.5, -0.866_025_4),
        ];
        for (w, (c, s)) in verts.iter_mut().zip(cs) {
            *w = (u * c + v * s).to4(0.0);
        }
        let n = Vec3::new(h, 0.0, h);
        assert!(close(polygon_normal(&verts), n));
        // A centre 0.1 off the face above the point 0.3 u + 0.2 v.
        let q = u * 0.3 + v * 0.2;
        let c = contact_sphere_polygon(q + n * 0.1, 0.25, &verts, false, Vec3::ZERO).unwrap();
        assert!(close(c.normal, n) && (c.depth - 0.15).abs() <= TOL && close(c.arm_j, q), "{c:?}");
    }

    #[test]
    fn point_behind_polygon() {
        let c = contact_point_polygon(Vec3::new(1.0, 1.0, 0.99), &SQ, 0.05, Vec3::ZERO).unwrap();
        assert!(close(c.normal, Vec3::new(0.0, 0.0, 1.0)) && (c.depth - 0.01).abs() <= TOL);
        assert!(contact_point_polygon(Vec3::new(1.0, 1.0, 1.01), &SQ, 0.05, Vec3::ZERO).is_none());
        assert!(contact_point_polygon(Vec3::new(1.0, 1.0, 0.9), &SQ, 0.05, Vec3::ZERO).is_none());
        assert!(contact_point_polygon(Vec3::new(2.1, 1.0, 0.99), &SQ, 0.05, Vec3::ZERO).is_none());
    }
}
