use super::Contact;
use crate::math::{sqrt, Real, Vec3};
use crate::objects::MeshTriangle;

/// Which feature of a triangle or polygon holds the closest point to a query point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    /// The interior of the face: the point projects inside.
    Face,
    /// Edge `i`, from vertex `i` to vertex `i + 1` (mod the vertex count).
    Edge(u32),
    /// Vertex `i`.
    Vertex(u32),
}

/// Closest point of triangle `a b c` to `p`, and the region it lies in (Ericson, *Real-Time
/// Collision Detection* 5.1.5: Voronoi regions tested in order, no square root). Edge 0 is
/// `ab`, 1 `bc`, 2 `ca`. The triangle must not be degenerate (the host rejects those).
#[inline(always)]
pub fn closest_point_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Region) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Region::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Region::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Region::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Region::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Region::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Region::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Region::Face)
}

/// Contact of a sphere (or a point: `r = 0`) with a planar face, given the face's closest
/// point `q` and whether it is in the face interior. Shared by triangles and polygons.
///
/// * Face region, one-sided: signed distance `s = n . (x - q)`; contact while
///   `-back < s < r`, normal `n`, depth `r - s` (a centre behind the face is pushed back to
///   the front, as for planes, never pulled through).
/// * Face region, two-sided: normal `+-n` towards the centre, depth `r - |s|`.
/// * Edge/vertex region (only with `edges`): normal `(x - q) / |x - q|`, depth
///   `r - |x - q|`; one-sided faces ignore centres behind their plane there.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn planar_contact(
    x: Vec3,
    r: Real,
    back: Real,
    q: Vec3,
    face: bool,
    n: Vec3,
    two_sided: bool,
    edges: bool,
    reference: Vec3,
) -> Option<Contact> {
    let s = n.dot(x - q);
    let (normal, depth) = if face {
        if two_sided {
            let (sign, dist) = if s >= 0.0 { (1.0, s) } else { (-1.0, -s) };
            if dist >= r {
                return None;
            }
            (n * sign, r - dist)
        } else {
            if s >= r || s <= -back {
                return None;
            }
            (n, r - s)
        }
    } else {
        if !edges || (!two_sided && s < 0.0) {
            return None;
        }
        let d = x - q;
        let dist2 = d.length_squared();
        if dist2 >= r * r {
            return None;
        }
        let dist = sqrt(dist2);
        // A centre exactly on the edge has no direction to the edge: use the face normal.
        if dist > r * 1e-6 {
            (d * (1.0 / dist), r - dist)
        } else {
            (if s >= 0.0 { n } else { -n }, r)
        }
    };
    Some(Contact { normal, depth, arm_i: normal * -r, arm_j: q - reference })
}

/// Unit normal of triangle `a b c` (counter-clockwise front).
#[inline(always)]
fn triangle_normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let n = (b - a).cross(c - a);
    n * (1.0 / n.length())
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sphere_triangle(
    x: Vec3,
    r: Real,
    back: Real,
    a: Vec3,
    b: Vec3,
    c: Vec3,
    two_sided: bool,
    edges: bool,
    reference: Vec3,
) -> Option<Contact> {
    let (q, region) = closest_point_triangle(x, a, b, c);
    // Cheap rejection before the normal's square root: nothing acts beyond max(r, back).
    let reach = if r > back { r } else { back };
    if (x - q).length_squared() >= reach * reach {
        return None;
    }
    planar_contact(x, r, back, q, region == Region::Face, triangle_normal(a, b, c), two_sided, edges, reference)
}

/// Contact between a sphere (centre `x`, radius `r`) and triangle `a b c` (the object, with
/// rotation centre `reference`), in one frame: face, edge and vertex regions.
///
/// Two-sided (`two_sided`, thin shells such as silo meshes): the normal points from the
/// closest point towards the centre, on either side. A sphere whose centre crosses the
/// triangle's plane is then pushed out on the other side: the overlap must stay below `r`
/// (time step and stiffness), as for any thin wall. One-sided: only the front (the side the
/// counter-clockwise winding `a b c` faces) acts; a centre up to `r` behind the face is
/// pushed back to the front (depth > r), and a centre behind the plane next to an edge gets
/// no contact, so a sphere is never pulled through from the back.
///
/// `arm_i = normal * -r`; `arm_j` = closest point on the triangle - `reference`.
#[inline(always)]
pub fn contact_sphere_triangle(
    x: Vec3,
    r: Real,
    a: Vec3,
    b: Vec3,
    c: Vec3,
    two_sided: bool,
    reference: Vec3,
) -> Option<Contact> {
    sphere_triangle(x, r, r, a, b, c, two_sided, true, reference)
}

/// Point (polyhedron vertex) `p` behind the front of triangle `a b c`: depth `-s` for a
/// signed distance `-max_depth < s < 0` and a projection inside the triangle, normal the
/// front normal. Edges and vertices of the triangle do not act on points. `arm_i` is zero
/// (the caller sets the vertex's lever arm); `arm_j` = projection - `reference`.
#[inline(always)]
pub fn contact_point_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3, max_depth: Real, reference: Vec3) -> Option<Contact> {
    sphere_triangle(p, 0.0, max_depth, a, b, c, false, false, reference)
}

/// Candidates kept per sphere before merging shared-edge and shared-vertex duplicates.
const MESH_CANDIDATES: usize = 8;

#[inline(always)]
fn corners(t: &MeshTriangle) -> (Vec3, Vec3, Vec3) {
    (Vec3::from4(t[0]), Vec3::from4(t[1]), Vec3::from4(t[2]))
}

/// Contacts of a sphere with the triangles `ids` (ascending indices into `tris`: a mesh
/// grid cell's list, or every triangle), written to `out`, their number returned.
///
/// Adjacent triangles see the same edge or vertex: a sphere over a ridge would get one
/// contact from each triangle sharing it, and a sphere on a face next to an edge would get a
/// spurious edge contact from the neighbour. Both are removed with one rule needing no
/// adjacency table: a contact is dropped when its contact point lies on (within `1e-3 r`
/// of) another triangle that has a deeper contact (ties: the lower triangle index wins).
/// That triangle's closest point is then at least as close, so nothing real is lost, and a
/// sphere in a concave corner keeps one contact per face. At most [`MESH_CANDIDATES`] (8)
/// candidates are kept before the merge (the deepest ones).
///
/// Skipping triangles that cannot touch the sphere changes nothing: the candidates and the
/// merge depend only on the contacts found, in index order (ties go to the lower index).
#[inline(always)]
pub fn contact_sphere_mesh(
    x: Vec3,
    r: Real,
    tris: &[MeshTriangle],
    ids: &[u32],
    two_sided: bool,
    reference: Vec3,
    out: &mut [Contact],
) -> usize {
    let mut cand = [Contact { normal: Vec3::ZERO, depth: 0.0, arm_i: Vec3::ZERO, arm_j: Vec3::ZERO }; MESH_CANDIDATES];
    let mut idx = [0u32; MESH_CANDIDATES];
    let mut k = 0usize;
    for &i in ids {
        let Some(t) = tris.get(i as usize) else { continue };
        let (a, b, c) = corners(t);
        let Some(found) = contact_sphere_triangle(x, r, a, b, c, two_sided, reference) else { continue };
        if k < MESH_CANDIDATES {
            // k < MESH_CANDIDATES: in bounds.
            unsafe {
                *cand.get_unchecked_mut(k) = found;
                *idx.get_unchecked_mut(k) = i;
            }
            k += 1;
        } else {
            // Full: replace the shallowest candidate if this one is deeper.
            let mut low = 0;
            for (j, cj) in cand.iter().enumerate() {
                if cj.depth < unsafe { cand.get_unchecked(low) }.depth {
                    low = j;
                }
            }
            unsafe {
                if found.depth > cand.get_unchecked(low).depth {
                    *cand.get_unchecked_mut(low) = found;
                    *idx.get_unchecked_mut(low) = i;
                }
            }
        }
    }
    let tol2 = (1e-3 * r) * (1e-3 * r);
    let mut m = 0;
    for e in 0..k {
        // e, f < k <= MESH_CANDIDATES: in bounds.
        let (ce, ie) = unsafe { (*cand.get_unchecked(e), *idx.get_unchecked(e)) };
        let pe = ce.arm_j + reference;
        let mut dominated = false;
        for f in 0..k {
            let (cf, jf) = unsafe { (cand.get_unchecked(f), *idx.get_unchecked(f)) };
            if f == e || !(cf.depth > ce.depth || (cf.depth == ce.depth && jf < ie)) {
                continue;
            }
            if let Some(t) = tris.get(jf as usize) {
                let (a, b, c) = corners(t);
                let (q, _) = closest_point_triangle(pe, a, b, c);
                if (q - pe).length_squared() <= tol2 {
                    dominated = true;
                    break;
                }
            }
        }
        if !dominated {
            if let Some(o) = out.get_mut(m) {
                *o = ce;
                m += 1;
            }
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    // Tolerance for hand-computed values: 1e-6 (Real rounding of O(1) quantities).
    const TOL: Real = 1e-6;
    const A: Vec3 = Vec3::new(0.0, 0.0, 0.0);
    const B: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    const C: Vec3 = Vec3::new(0.0, 1.0, 0.0);
    const REF: Vec3 = Vec3::new(1.0, 1.0, 1.0);

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() <= TOL
    }

    fn check(x: Vec3, r: Real, two: bool, region: Region, q: Vec3, normal: Vec3, depth: Real) {
        let (cq, creg) = closest_point_triangle(x, A, B, C);
        assert_eq!(creg, region, "{x:?}");
        assert!(close(cq, q), "{cq:?} vs {q:?}");
        let c = contact_sphere_triangle(x, r, A, B, C, two, REF).expect("touches");
        assert!(close(c.normal, normal), "{c:?}");
        assert!((c.depth - depth).abs() <= TOL, "{c:?}");
        assert!(close(c.arm_i, normal * -r));
        assert!(close(c.arm_j, q - REF));
    }

    #[test]
    fn face_edge_and_vertex_regions() {
        for two in [false, true] {
            check(
                Vec3::new(0.25, 0.25, 0.3),
                0.5,
                two,
                Region::Face,
                Vec3::new(0.25, 0.25, 0.0),
                Vec3::new(0.0, 0.0, 1.0),
                0.2,
            );
            // Edge ab: d = (0, -0.3, 0.4), |d| = 0.5.
            check(
                Vec3::new(0.5, -0.3, 0.4),
                0.6,
                two,
                Region::Edge(0),
                Vec3::new(0.5, 0.0, 0.0),
                Vec3::new(0.0, -0.6, 0.8),
                0.1,
            );
            // Edge bc (hypotenuse): foot (0.5, 0.5, 0), d = (0.25, 0.25, 0.1).
            let d = Vec3::new(0.25, 0.25, 0.1);
            let dl = (0.135 as Real).sqrt();
            check(
                Vec3::new(0.75, 0.75, 0.1),
                0.5,
                two,
                Region::Edge(1),
                Vec3::new(0.5, 0.5, 0.0),
                d * (1.0 / dl),
                0.5 - dl,
            );
            // Edge ca.
            check(
                Vec3::new(-0.3, 0.5, 0.4),
                0.6,
                two,
                Region::Edge(2),
                Vec3::new(0.0, 0.5, 0.0),
                Vec3::new(-0.6, 0.0, 0.8),
                0.1,
            );
            // Vertices: |d| = 0.5 each.
            check(Vec3::new(-0.3, -0.4, 0.0), 0.6, two, Region::Vertex(0), A, Vec3::new(-0.6, -0.8, 0.0), 0.1);
            check(Vec3::new(1.3, -0.4, 0.0), 0.6, two, Region::Vertex(1), B, Vec3::new(0.6, -0.8, 0.0), 0.1);
            check(Vec3::new(-0.4, 1.3, 0.0), 0.6, two, Region::Vertex(2), C, Vec3::new(-0.8, 0.6, 0.0), 0.1);
        }
        assert!(contact_sphere_triangle(Vec3::new(0.25, 0.25, 0.5), 0.5, A, B, C, true, REF).is_none());
        assert!(contact_sphere_triangle(Vec3::new(-0.3, -0.4, 0.0), 0.5, A, B, C, true, REF).is_none());
    }

    #[test]
    fn behind_the_face_one_sided_pushes_back_two_sided_pushes_away() {
        let x = Vec3::new(0.25, 0.25, -0.2);
        let one = contact_sphere_triangle(x, 0.5, A, B, C, false, REF).unwrap();
        assert!(close(one.normal, Vec3::new(0.0, 0.0, 1.0)) && (one.depth - 0.7).abs() <= TOL, "{one:?}");
        let two = contact_sphere_triangle(x, 0.5, A, B, C, true, REF).unwrap();
        assert!(close(two.normal, Vec3::new(0.0, 0.0, -1.0)) && (two.depth - 0.3).abs() <= TOL, "{two:?}");
        // One radius or more behind: nothing, either way.
        assert!(contact_sphere_triangle(Vec3::new(0.25, 0.25, -0.5), 0.5, A, B, C, false, REF).is_none());
        assert!(contact_sphere_triangle(Vec3::new(0.25, 0.25, -0.5), 0.5, A, B, C, true, REF).is_none());
        // Behind, next to an edge: a one-sided triangle has no back, a two-sided one does.
        let e = Vec3::new(0.5, -0.3, -0.4);
        assert!(contact_sphere_triangle(e, 0.6, A, B, C, false, REF).is_none());
        let c = contact_sphere_triangle(e, 0.6, A, B, C, true, REF).unwrap();
        assert!(close(c.normal, Vec3::new(0.0, -0.6, -0.8)) && (c.depth - 0.1).abs() <= TOL, "{c:?}");
    }

    #[test]
    fn point_behind_triangle() {
        let c = contact_point_triangle(Vec3::new(0.25, 0.25, -0.01), A, B, C, 0.1, REF).unwrap();
        assert!(close(c.normal, Vec3::new(0.0, 0.0, 1.0)) && (c.depth - 0.01).abs() <= TOL);
        assert_eq!(c.arm_i, Vec3::ZERO);
        assert!(close(c.arm_j, Vec3::new(0.25, 0.25, 0.0) - REF));
        assert!(contact_point_triangle(Vec3::new(0.25, 0.25, 0.01), A, B, C, 0.1, REF).is_none());
        assert!(contact_point_triangle(Vec3::new(0.25, 0.25, -0.2), A, B, C, 0.1, REF).is_none());
        assert!(contact_point_triangle(Vec3::new(-0.1, 0.25, -0.01), A, B, C, 0.1, REF).is_none());
    }

    fn tri(a: [Real; 3], b: [Real; 3], c: [Real; 3]) -> MeshTriangle {
        [[a[0], a[1], a[2], 0.0], [b[0], b[1], b[2], 0.0], [c[0], c[1], c[2], 0.0]]
    }

    fn mesh(tris: &[MeshTriangle], x: Vec3, r: Real, two: bool) -> ([Contact; 4], usize) {
        let mut out = [Contact { normal: Vec3::ZERO, depth: 0.0, arm_i: Vec3::ZERO, arm_j: Vec3::ZERO }; 4];
        let ids: [u32; 16] = core::array::from_fn(|i| i as u32);
        let n = contact_sphere_mesh(x, r, tris, &ids[..tris.len()], two, Vec3::ZERO, &mut out);
        (out, n)
    }

    #[test]
    fn mesh_shared_diagonal_and_neighbour_edges_give_one_contact() {
        // A unit square in z = 0 from two triangles sharing the diagonal (0,0)-(1,1).
        let sq = [
            tri([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]),
            tri([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]),
        ];
        for two in [false, true] {
            // On the diagonal: both triangles report the same edge point: one contact.
            let (out, n) = mesh(&sq, Vec3::new(0.5, 0.5, 0.3), 0.5, two);
            assert_eq!(n, 1);
            assert!(close(out[0].normal, Vec3::new(0.0, 0.0, 1.0)) && (out[0].depth - 0.2).abs() <= TOL);
            // Inside the first triangle near the diagonal: its face contact only.
            let (out, n) = mesh(&sq, Vec3::new(0.6, 0.4, 0.3), 0.5, two);
            assert_eq!(n, 1);
            assert!(close(out[0].arm_j, Vec3::new(0.6, 0.4, 0.0)) && (out[0].depth - 0.2).abs() <= TOL);
            // Over the shared corner (0, 0): one vertex contact.
            let (out, n) = mesh(&sq, Vec3::new(-0.3, -0.4, 0.0), 0.6, two);
            assert_eq!(n, 1);
            assert!(close(out[0].normal, Vec3::new(-0.6, -0.8, 0.0)) && (out[0].depth - 0.1).abs() <= TOL);
        }
    }

    #[test]
    fn mesh_ridge_gives_one_edge_contact_valley_one_per_face() {
        // Convex ridge along y (front up): both faces' closest point is the ridge (0, 0.3, 0).
        let ridge = [
            tri([0.0, 0.0, 0.0], [1.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
            tri([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, -1.0]),
        ];
        for two in [false, true] {
            let (out, n) = mesh(&ridge, Vec3::new(0.0, 0.3, 0.4), 0.5, two);
            assert_eq!(n, 1);
            assert!(
                close(out[0].normal, Vec3::new(0.0, 0.0, 1.0)) && (out[0].depth - 0.1).abs() <= TOL,
                "{:?}",
                out[0]
            );
            assert!(close(out[0].arm_j, Vec3::new(0.0, 0.3, 0.0)));
        }
        // Concave valley z = |x|: a sphere at height 0.5 on the bottom line touches both
        // faces at distance 0.5 / sqrt 2, with normals (-1, 0, 1)/sqrt 2 and (1, 0, 1)/sqrt 2.
        let valley = [
            tri([0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            tri([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 1.0]),
        ];
        let (out, n) = mesh(&valley, Vec3::new(0.0, 0.5, 0.5), 0.4, false);
        assert_eq!(n, 2);
        let h = crate::math::consts::FRAC_1_SQRT_2;
        assert!(close(out[0].normal, Vec3::new(-h, 0.0, h)) && close(out[1].normal, Vec3::new(h, 0.0, h)), "{out:?}");
        for c in &out[..2] {
            assert!((c.depth - (0.4 - 0.5 * h)).abs() <= TOL);
        }
    }
}
