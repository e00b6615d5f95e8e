use super::Contact;
use crate::math::{Quat, Real, Vec3};
use crate::params::Plane;

/// Contacts of a convex polyhedron (vertices in its body frame, about its centre of mass;
/// position `x`, orientation `q`) with a plane: one contact per vertex below the plane,
/// each handed to `visit` (no buffer: on the GPU it would live in local memory).
///
/// Several simultaneous points are what let a cube rest flat: four equal vertex contacts
/// give no net torque, and a tilt makes the lower vertices push harder, which rights it.
/// Each point gets the plane's normal, its own depth and its own lever arm, so the force
/// model treats it like any other contact.
#[inline(always)]
pub fn contact_poly_plane(x: Vec3, q: Quat, vertices: &[[Real; 4]], plane: &Plane, mut visit: impl FnMut(Contact)) {
    let n = Vec3::from3(plane.normal);
    for v in vertices {
        let arm = q.rotate(Vec3::from4(*v));
        let dist = n.dot(x + arm) - plane.offset;
        if dist < 0.0 {
            visit(Contact { normal: n, depth: -dist, arm_i: arm, arm_j: Vec3::ZERO });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(h: Real) -> [[Real; 4]; 8] {
        let mut v = [[0.0; 4]; 8];
        for (i, c) in v.iter_mut().enumerate() {
            *c = [
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
                0.0,
            ];
        }
        v
    }

    const FLOOR: Plane = Plane { normal: [0.0, 0.0, 1.0], offset: 0.0 };

    fn contacts(x: Vec3, q: Quat, v: &[[Real; 4]]) -> std::vec::Vec<Contact> {
        let mut out = std::vec::Vec::new();
        contact_poly_plane(x, q, v, &FLOOR, |c| out.push(c));
        out
    }

    #[test]
    fn cube_resting_flat_touches_with_four_equal_corners() {
        let out = contacts(Vec3::new(0.3, -0.2, 0.999), Quat::IDENTITY, &cube(1.0));
        assert_eq!(out.len(), 4);
        let mut torque = Vec3::ZERO;
        for c in &out {
            assert_eq!(c.normal, Vec3::new(0.0, 0.0, 1.0));
            assert!((c.depth - 0.001).abs() < 1e-6);
            // Equal forces along the normal at the four corners: no net torque.
            torque += c.arm_i.cross(c.normal * c.depth);
        }
        assert!(torque.length() < 1e-6, "{torque:?}");
    }

    #[test]
    fn tilted_cube_touches_with_its_lowest_corner_only() {
        // 45 degrees about x, then the lowest edge is two corners; a further tilt about y
        // leaves one corner below the floor.
        let s = crate::math::consts::FRAC_PI_8.sin();
        let c = crate::math::consts::FRAC_PI_8.cos();
        let q = Quat { w: c, x: s, y: 0.0, z: 0.0 } * Quat { w: 0.99, x: 0.0, y: 0.141, z: 0.0 }.normalized();
        let v = cube(1.0);
        let lowest = v.iter().map(|p| q.rotate(Vec3::from4(*p)).z).fold(Real::INFINITY, Real::min);
        let out = contacts(Vec3::new(0.0, 0.0, -lowest - 0.01), q, &v);
        assert_eq!(out.len(), 1);
        assert!((out[0].depth - 0.01).abs() < 1e-5);
        // The contact point lies on (just below) the floor.
        assert!((out[0].arm_i.z + (-lowest - 0.01)).abs() < 0.011);
    }
}
