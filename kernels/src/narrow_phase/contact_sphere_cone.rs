use super::contact_sphere_cylinder::{axial_coords, push};
use super::Contact;
use crate::math::{sqrt, Real, Vec3};
use crate::objects::{flags, Frustum};

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn cone_contacts(x: Vec3, r: Real, back: Real, rims: bool, f: &Frustum, reference: Vec3, out: &mut [Contact]) -> usize {
    let (s, rho, radial) = axial_coords(x, f.base, f.dir);
    let mut k = 0;
    let contact = |normal: Vec3, depth: Real, point: Vec3| Contact {
        normal,
        depth,
        arm_i: normal * -r,
        arm_j: point - reference,
    };
    // The wall's generator in the (s, rho) half-plane: from (0, r0) to (L, r1).
    let dr = f.radius1 - f.radius0;
    let l2 = f.length * f.length + dr * dr;
    let inv_l = 1.0 / sqrt(l2);
    // Inward unit normal of the generator in (s, rho): (dr, -L) / l.
    let (ns, nr) = (dr * inv_l, -f.length * inv_l);
    let t = (s * f.length + (rho - f.radius0) * dr) / l2;
    if (0.0..=1.0).contains(&t) {
        // Sloped wall: signed inward distance of the centre from the generator line.
        let sd = s * ns + (rho - f.radius0) * nr;
        if sd < r && sd > -back {
            let n = f.dir * ns + radial * nr;
            let q = f.base + f.dir * (t * f.length) + radial * (f.radius0 + t * dr);
            push(out, &mut k, contact(n, r - sd, q));
        }
    } else if rims {
        // Beyond the wall's end: an open end (the orifice) has a rim circle that acts as an
        // edge; a capped end leaves it to the cap.
        let (end_s, end_r, open) = if t < 0.0 {
            (0.0, f.radius0, f.caps & flags::CAP_START == 0)
        } else {
            (f.length, f.radius1, f.caps & flags::CAP_END == 0)
        };
        if open {
            let (ds, drho) = (s - end_s, rho - end_r);
            let dist2 = ds * ds + drho * drho;
            if dist2 < r * r {
                let dist = sqrt(dist2);
                let n = if dist > r * 1e-6 {
                    (f.dir * ds + radial * drho) * (1.0 / dist)
                } else {
                    f.dir * ns + radial * nr
                };
                push(out, &mut k, contact(n, r - dist, f.base + f.dir * end_s + radial * end_r));
            }
        }
    }
    // Caps: flat discs of the end radii, normals into the frustum.
    if f.caps & flags::CAP_START != 0 && rho <= f.radius0 && s < r && s > -back {
        push(out, &mut k, contact(f.dir, r - s, x - f.dir * s));
    }
    let sd = f.length - s;
    if f.caps & flags::CAP_END != 0 && rho <= f.radius1 && sd < r && sd > -back {
        push(out, &mut k, contact(-f.dir, r - sd, x + f.dir * sd));
    }
    k
}

/// Contacts of a sphere (centre `x`, radius `r`) inside a cone frustum (a hopper; the
/// object, with rotation centre `reference`), written to `out` (up to 3: the sloped wall and
/// each cap), their number returned.
///
/// The wall is the surface swept by the segment from radius `radius0` at s = 0 to
/// `radius1` at s = `length` about the axis. Working in the half-plane through the axis and
/// the centre, the closest point on that segment gives:
/// * sloped wall, where the foot falls on the segment: normal into the frustum (for a
///   converging hopper it has an upward component, towards s = 0), depth `r - sd` with `sd`
///   the centre's inward distance from the wall; as for cylinders a centre just outside is
///   pushed back in, one more than `r` outside is free;
/// * beyond an open end (a hopper's orifice): the rim circle acts as an edge, so spheres
///   pass through the orifice and touch only its rim;
/// * caps ([`flags::CAP_START`] / [`flags::CAP_END`], e.g. a closed gate): flat discs as for
///   cylinders. Where the foot falls beyond a capped end the cap alone acts.
///
/// A sphere on the axis of an orifice narrower than itself touches the whole rim; one
/// contact point in the sphere's own half-plane stands for it (any half-plane on the axis),
/// and its radial part centres the sphere.
///
/// `arm_i = normal * -r`; `arm_j` = contact point on the wall - `reference`.
#[inline(always)]
pub fn contact_sphere_cone(x: Vec3, r: Real, f: &Frustum, reference: Vec3, out: &mut [Contact]) -> usize {
    cone_contacts(x, r, r, true, f, reference, out)
}

/// Point (polyhedron vertex) `p` outside the inner surface of a frustum by less than
/// `max_depth`: sloped wall and caps, no rims. `arm_i` is zero; `arm_j` = wall point -
/// `reference`.
#[inline(always)]
pub fn contact_point_cone(p: Vec3, max_depth: Real, f: &Frustum, reference: Vec3, out: &mut [Contact]) -> usize {
    cone_contacts(p, 0.0, max_depth, false, f, reference, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narrow_phase::contact_sphere_cylinder;
    use crate::narrow_phase::NO_CONTACT;
    use crate::objects::Cylinder;

    // Tolerance for hand-computed values: 1e-6 (Real rounding of O(1) quantities).
    const TOL: Real = 1e-6;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() <= TOL
    }

    /// A hopper: top radius 1 at z = 0, orifice radius 0.2 at z = -1 (axis pointing down).
    fn hopper(caps: u32) -> Frustum {
        Frustum { base: Vec3::ZERO, dir: Vec3::new(0.0, 0.0, -1.0), length: 1.0, radius0: 1.0, radius1: 0.2, caps }
    }

    fn run(x: Vec3, r: Real, f: &Frustum) -> ([Contact; 4], usize) {
        let mut out = [NO_CONTACT; 4];
        let n = contact_sphere_cone(x, r, f, Vec3::ZERO, &mut out);
        (out, n)
    }

    #[test]
    fn sphere_on_the_sloped_hopper_wall() {
        // Generator from (s, rho) = (0, 1) to (1, 0.2): length sqrt(1.64); inward normal in
        // the x-z plane (-1, 0, 0.8) / sqrt(1.64) (inwards and up). The wall point half way
        // down is (0.6, 0, -0.5); put the centre 0.05 from it along the normal, r = 0.1.
        let l = (1.64 as Real).sqrt();
        let n = Vec3::new(-1.0 / l, 0.0, 0.8 / l);
        let q = Vec3::new(0.6, 0.0, -0.5);
        let (out, k) = run(q + n * 0.05, 0.1, &hopper(0));
        assert_eq!(k, 1);
        assert!(close(out[0].normal, n) && (out[0].depth - 0.05).abs() <= TOL, "{:?}", out[0]);
        assert!(close(out[0].arm_j, q) && close(out[0].arm_i, n * -0.1));
        // The same, turned 90 degrees about the axis (+y side).
        let (out, k) = run(Vec3::new(0.0, 0.6, -0.5) + Vec3::new(0.0, -1.0 / l, 0.8 / l) * 0.05, 0.1, &hopper(0));
        assert_eq!(k, 1);
        assert!(close(out[0].normal, Vec3::new(0.0, -1.0 / l, 0.8 / l)) && (out[0].depth - 0.05).abs() <= TOL);
    }

    #[test]
    fn open_orifice_passes_spheres_and_its_rim_acts_as_an_edge() {
        // Falling through the middle of the orifice (radius 0.2) with r = 0.1: free.
        assert_eq!(run(Vec3::new(0.0, 0.0, -1.0), 0.1, &hopper(0)).1, 0);
        assert_eq!(run(Vec3::new(0.05, 0.0, -1.2), 0.1, &hopper(0)).1, 0);
        // Just below the rim point (0.2, 0, -1): pushed down, depth 0.05.
        let (out, k) = run(Vec3::new(0.2, 0.0, -1.05), 0.1, &hopper(0));
        assert_eq!(k, 1);
        assert!(close(out[0].normal, Vec3::new(0.0, 0.0, -1.0)) && (out[0].depth - 0.05).abs() <= TOL, "{:?}", out[0]);
        assert!(close(out[0].arm_j, Vec3::new(0.2, 0.0, -1.0)));
    }

    #[test]
    fn closed_gate_holds_the_sphere() {
        // With the small end capped, a sphere resting on the gate on the axis: normal +z.
        let (out, k) = run(Vec3::new(0.0, 0.0, -0.95), 0.1, &hopper(flags::CAP_END));
        assert_eq!(k, 1);
        assert!(close(out[0].normal, Vec3::new(0.0, 0.0, 1.0)) && (out[0].depth - 0.05).abs() <= TOL);
        assert!(close(out[0].arm_j, Vec3::new(0.0, 0.0, -1.0)));
    }

    #[test]
    fn equal_radii_agree_with_the_cylinder() {
        let f = Frustum {
            base: Vec3::ZERO,
            dir: Vec3::new(0.0, 0.0, 1.0),
            length: 2.0,
            radius0: 1.0,
            radius1: 1.0,
            caps: 3,
        };
        let c = Cylinder { base: Vec3::ZERO, dir: Vec3::new(0.0, 0.0, 1.0), length: 2.0, radius: 1.0, caps: 3 };
        for x in [
            Vec3::new(0.95, 0.0, 1.0),
            Vec3::new(0.57, 0.76, 0.5),
            Vec3::new(0.95, 0.0, 0.05),
            Vec3::new(0.2, -0.3, 1.93),
            Vec3::new(1.05, 0.0, 1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ] {
            let mut a = [NO_CONTACT; 4];
            let mut b = [NO_CONTACT; 4];
            let na = contact_sphere_cone(x, 0.1, &f, Vec3::ZERO, &mut a);
            let nb = contact_sphere_cylinder(x, 0.1, &c, Vec3::ZERO, &mut b);
            assert_eq!(na, nb, "{x:?}");
            for (p, q) in a[..na].iter().zip(&b[..nb]) {
                assert!(
                    close(p.normal, q.normal) && (p.depth - q.depth).abs() <= TOL && close(p.arm_j, q.arm_j),
                    "{p:?} {q:?}"
                );
            }
        }
    }

    #[test]
    fn point_outside_the_hopper_wall() {
        let l = (1.64 as Real).sqrt();
        let n = Vec3::new(-1.0 / l, 0.0, 0.8 / l);
        let q = Vec3::new(0.6, 0.0, -0.5);
        let mut out = [NO_CONTACT; 4];
        assert_eq!(contact_point_cone(q - n * 0.01, 0.05, &hopper(0), Vec3::ZERO, &mut out), 1);
        assert!(close(out[0].normal, n) && (out[0].depth - 0.01).abs() <= TOL);
        assert_eq!(contact_point_cone(q + n * 0.01, 0.05, &hopper(0), Vec3::ZERO, &mut out), 0);
        assert_eq!(contact_point_cone(Vec3::new(0.21, 0.0, -1.01), 0.05, &hopper(0), Vec3::ZERO, &mut out), 0);
    }
}
