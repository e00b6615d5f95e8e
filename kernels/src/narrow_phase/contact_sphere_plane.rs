use super::Contact;
use crate::math::{Real, Vec3};
use crate::params::Plane;

/// Contact between sphere i and an infinite plane (the plane is body j, fixed).
///
/// Planes are one-sided: a sphere more than one radius behind a plane is not in contact, so a
/// box's far walls never act on it; a centre pushed just behind the plane is still pushed
/// back (deep overlap, caught by the overlap guard) rather than let through.
#[inline(always)]
pub fn contact_sphere_plane(x: Vec3, r: Real, plane: &Plane) -> Option<Contact> {
    let n = Vec3::from3(plane.normal);
    let dist = n.dot(x) - plane.offset;
    if dist >= r || dist <= -r {
        return None;
    }
    Some(Contact {
        normal: n,
        depth: r - dist,
        // The undeformed radius, as for sphere-sphere contacts.
        arm_i: n * -r,
        // The plane does not rotate: its lever arm is never used for torque.
        arm_j: Vec3::ZERO,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_resting_on_floor() {
        let floor = Plane { normal: [0.0, 0.0, 1.0], offset: 0.0 };
        let c = contact_sphere_plane(Vec3::new(3.0, 4.0, 0.75), 1.0, &floor).expect("touches");
        assert_eq!(c.depth, 0.25);
        assert_eq!(c.normal, Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(c.arm_i, Vec3::new(0.0, 0.0, -1.0));
        assert!(contact_sphere_plane(Vec3::new(0.0, 0.0, 1.5), 1.0, &floor).is_none());
        assert!(contact_sphere_plane(Vec3::new(0.0, 0.0, -1.5), 1.0, &floor).is_none());
        assert_eq!(contact_sphere_plane(Vec3::new(0.0, 0.0, -0.5), 1.0, &floor).map(|c| c.depth), Some(1.5));
    }
}
