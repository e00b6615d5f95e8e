use super::Contact;
use crate::math::{Real, Scalar, Vec3};

/// Contact between sphere i (centre `xi`, radius `ri`) and sphere j.
///
/// Lever arms are the undeformed radii along the normal (the LAMMPS/LIGGGHTS convention,
/// and what the Chung & Ooi benchmarks assume): the contact is modelled as rigid spheres
/// touching, the overlap only sets the force. Returns `None` when the spheres do not touch,
/// or are concentric (no defined normal).
#[inline(always)]
pub fn contact_sphere_sphere(xi: Vec3, ri: Real, xj: Vec3, rj: Real) -> Option<Contact> {
    sphere_pairs(xi, ri, xj, rj).map(|(_, c)| c)
}

/// [`contact_sphere_sphere`] of several pairs at once (see [`Scalar`]): `None` when no
/// pair touches, else which do and their contacts (meaningless in the lanes that do not).
#[inline(always)]
pub fn sphere_pairs<S: Scalar>(xi: Vec3<S>, ri: S, xj: Vec3<S>, rj: S) -> Option<(S::Mask, Contact<S>)> {
    let d = xi - xj;
    let dist2 = d.length_squared();
    let rsum = ri + rj;
    let touch = S::not(S::or(dist2.ge(rsum * rsum), dist2.eq(S::splat(0.0))));
    if !S::any(touch) {
        return None;
    }
    let dist = dist2.sqrt();
    let normal = d * (S::splat(1.0) / dist);
    Some((
        touch,
        Contact {
            normal,
            depth: rsum - dist,
            arm_i: normal * -ri,
            arm_j: normal * rj,
        },
    ))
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
