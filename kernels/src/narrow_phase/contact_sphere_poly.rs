use super::contact_poly_poly::{face_loop, vert};
use super::Contact;
use crate::math::{sqrt, Quat, Vec3};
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
pub fn contact_sphere_poly(xs: Vec3, r: f32, xp: Vec3, qp: Quat, p: &PolyView) -> Option<Contact> {
    let c = qp.rotate_inv(xs - xp);
    let mut smax = f32::NEG_INFINITY;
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
    if !(smax > f32::NEG_INFINITY) {
        return None;
    }
    let (q, n, depth) = if smax <= 0.0 {
        (c - nmax * smax, nmax, r - smax)
    } else {
        // Closest point over the faces the centre is in front of.
        let mut best_d2 = f32::INFINITY;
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
            let mut edge_d2 = f32::INFINITY;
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
