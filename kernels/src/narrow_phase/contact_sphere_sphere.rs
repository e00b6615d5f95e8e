use super::Contact;
use crate::math::{sqrt, Real, Vec3};

/// Contact between sphere i (centre `xi`, radius `ri`) and sphere j.
///
/// Lever arms are the undeformed radii along the normal (the LAMMPS/LIGGGHTS convention,
/// and what the Chung & Ooi benchmarks assume): the contact is modelled as rigid spheres
/// touching, the overlap only sets the force. Returns `None` when the spheres do not touch,
/// or are concentric (no defined normal).
#[inline(always)]
pub fn contact_sphere_sphere(xi: Vec3, ri: Real, xj: Vec3, rj: Real) -> Option<Contact> {
    let d = xi - xj;
    let dist2 = d.length_squared();
    let rsum = ri + rj;
    if dist2 >= rsum * rsum || dist2 == 0.0 {
        return None;
    }
    let dist = sqrt(dist2);
    let normal = d * (1.0 / dist);
    Some(Contact { normal, depth: rsum - dist, arm_i: normal * -ri, arm_j: normal * rj })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_along_x() {
        let c = contact_sphere_sphere(Vec3::new(0.0, 0.0, 0.0), 1.0, Vec3::new(1.5, 0.0, 0.0), 1.0)
            .expect("overlapping spheres touch");
        assert_eq!(c.normal, Vec3::new(-1.0, 0.0, 0.0));
        assert_eq!(c.depth, 0.5);
        assert_eq!(c.arm_i, Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(c.arm_j, Vec3::new(-1.0, 0.0, 0.0));
    }

    #[test]
    fn apart_or_touching_is_no_contact() {
        assert!(contact_sphere_sphere(Vec3::ZERO, 1.0, Vec3::new(2.0, 0.0, 0.0), 1.0).is_none());
        assert!(contact_sphere_sphere(Vec3::ZERO, 1.0, Vec3::ZERO, 1.0).is_none());
    }
}
