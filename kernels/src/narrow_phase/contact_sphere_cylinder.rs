use super::Contact;
use crate::math::{sqrt, Real, Vec3};
use crate::objects::{flags, Cylinder};

/// A unit vector perpendicular to the unit vector `u` (deterministic choice).
#[inline(always)]
pub(crate) fn any_perpendicular(u: Vec3) -> Vec3 {
    // Cross with the coordinate axis least aligned with u.
    let (ax, ay, az) = (u.x.abs(), u.y.abs(), u.z.abs());
    let e = if ax <= ay && ax <= az {
        Vec3::new(1.0, 0.0, 0.0)
    } else if ay <= az {
        Vec3::new(0.0, 1.0, 0.0)
    } else {
        Vec3::new(0.0, 0.0, 1.0)
    };
    let p = u.cross(e);
    p * (1.0 / p.length())
}

/// Axial coordinate `s`, distance `rho` from the axis and the unit radial direction of `x`
/// about the axis `base + dir * s` (any perpendicular on the axis itself).
#[inline(always)]
pub(crate) fn axial_coords(x: Vec3, base: Vec3, dir: Vec3) -> (Real, Real, Vec3) {
    let rel = x - base;
    let s = dir.dot(rel);
    let w = rel - dir * s;
    let rho = w.length();
    let radial = if rho > 0.0 { w * (1.0 / rho) } else { any_perpendicular(dir) };
    (s, rho, radial)
}

/// Writes `c` to the next free slot of `out` (dropped when `out` is full).
#[inline(always)]
pub(crate) fn push(out: &mut [Contact], k: &mut usize, c: Contact) {
    if let Some(o) = out.get_mut(*k) {
        *o = c;
        *k += 1;
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn cylinder_contacts(
    x: Vec3,
    r: Real,
    back: Real,
    rims: bool,
    cyl: &Cylinder,
    reference: Vec3,
    out: &mut [Contact],
) -> usize {
    let (s, rho, radial) = axial_coords(x, cyl.base, cyl.dir);
    let big_r = cyl.radius;
    let mut k = 0;
    let contact = |normal: Vec3, depth: Real, point: Vec3| Contact {
        normal,
        depth,
        arm_i: normal * -r,
        arm_j: point - reference,
    };
    // Side: inward distance of the centre from the wall, sd = R - rho.
    if s >= 0.0 && s <= cyl.length {
        let sd = big_r - rho;
        if sd < r && sd > -back {
            push(out, &mut k, contact(-radial, r - sd, cyl.base + cyl.dir * s + radial * big_r));
        }
    } else if rims {
        // Beyond an open end: the rim circle of that end acts like an edge.
        let (end_s, open) = if s < 0.0 {
            (0.0, cyl.caps & flags::CAP_START == 0)
        } else {
            (cyl.length, cyl.caps & flags::CAP_END == 0)
        };
        if open {
            let q = cyl.base + cyl.dir * end_s + radial * big_r;
            let d = x - q;
            let dist2 = d.length_squared();
            if dist2 < r * r {
                let dist = sqrt(dist2);
                let n = if dist > r * 1e-6 { d * (1.0 / dist) } else { -radial };
                push(out, &mut k, contact(n, r - dist, q));
            }
        }
    }
    // Caps: flat discs of radius R, normals into the cylinder.
    if rho <= big_r {
        if cyl.caps & flags::CAP_START != 0 && s < r && s > -back {
            push(out, &mut k, contact(cyl.dir, r - s, x - cyl.dir * s));
        }
        let sd = cyl.length - s;
        if cyl.caps & flags::CAP_END != 0 && sd < r && sd > -back {
            push(out, &mut k, contact(-cyl.dir, r - sd, x + cyl.dir * sd));
        }
    }
    k
}

/// Contacts of a sphere (centre `x`, radius `r`) inside a cylinder (a drum; the object,
/// with rotation centre `reference`), written to `out` (up to 3: the side and each cap),
/// their number returned.
///
/// * Side (inner surface), where `0 <= s <= length`: contact while the centre's distance
///   from the axis is within `r` of the radius on either side, normal towards the axis.
///   A centre pushed just outside the wall is pushed back in (depth up to `2r`); one more
///   than `r` outside is not in contact (there is no outer surface).
/// * Caps (with [`flags::CAP_START`] / [`flags::CAP_END`]): flat discs, normal into the
///   cylinder, for centres within the radius. In the corner where a cap meets the side both
///   contacts are returned (two walls press on the sphere).
/// * Open ends: beyond an end without a cap, the rim circle acts as an edge (normal from
///   the nearest rim point to the centre), so a sphere leaving the drum near the wall does
///   not snag on a side contact.
///
/// `arm_i = normal * -r`; `arm_j` = contact point on the wall - `reference`.
#[inline(always)]
pub fn contact_sphere_cylinder(x: Vec3, r: Real, cyl: &Cylinder, reference: Vec3, out: &mut [Contact]) -> usize {
    cylinder_contacts(x, r, r, true, cyl, reference, out)
}

/// Point (polyhedron vertex) `p` outside the inner surface of a cylinder by less than
/// `max_depth`: side (radial depth `rho - R`) and caps, as [`contact_sphere_cylinder`] with
/// `r = 0` and no rims. `arm_i` is zero; `arm_j` = wall point - `reference`.
#[inline(always)]
pub fn contact_point_cylinder(p: Vec3, max_depth: Real, cyl: &Cylinder, reference: Vec3, out: &mut [Contact]) -> usize {
    cylinder_contacts(p, 0.0, max_depth, false, cyl, reference, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narrow_phase::NO_CONTACT;

    // Tolerance for hand-computed values: 1e-6 (Real rounding of O(1) quantities).
    const TOL: Real = 1e-6;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() <= TOL
    }

    /// Radius 1 along z from z = 0 to z = 2, both ends capped; rotation centre (0, 0, 1).
    fn drum(caps: u32) -> Cylinder {
        Cylinder { base: Vec3::ZERO, dir: Vec3::new(0.0, 0.0, 1.0), length: 2.0, radius: 1.0, caps }
    }
    const CAPS: u32 = flags::CAP_START | flags::CAP_END;
    const REF: Vec3 = Vec3::new(0.0, 0.0, 1.0);

    fn run(x: Vec3, r: Real, cyl: &Cylinder) -> ([Contact; 4], usize) {
        let mut out = [NO_CONTACT; 4];
        let n = contact_sphere_cylinder(x, r, cyl, REF, &mut out);
        (out, n)
    }

    #[test]
    fn side_contact() {
        let (out, n) = run(Vec3::new(0.95, 0.0, 1.0), 0.1, &drum(CAPS));
        assert_eq!(n, 1);
        assert!(close(out[0].normal, Vec3::new(-1.0, 0.0, 0.0)) && (out[0].depth - 0.05).abs() <= TOL);
        assert!(close(out[0].arm_i, Vec3::new(0.1, 0.0, 0.0)) && close(out[0].arm_j, Vec3::new(1.0, 0.0, 0.0)));
        // Off the coordinate axes: rho = |(0.57, 0.76)| = 0.95, radial (0.6, 0.8).
        let (out, n) = run(Vec3::new(0.57, 0.76, 0.5), 0.1, &drum(CAPS));
        assert_eq!(n, 1);
        assert!(close(out[0].normal, Vec3::new(-0.6, -0.8, 0.0)) && (out[0].depth - 0.05).abs() <= TOL);
        assert!(close(out[0].arm_j, Vec3::new(0.6, 0.8, -0.5)));
        // Free inside.
        assert_eq!(run(Vec3::new(0.3, 0.2, 1.0), 0.1, &drum(CAPS)).1, 0);
    }

    #[test]
    fn caps_and_the_corner() {
        let (out, n) = run(Vec3::new(0.3, 0.0, 0.05), 0.1, &drum(CAPS));
        assert_eq!(n, 1);
        assert!(close(out[0].normal, Vec3::new(0.0, 0.0, 1.0)) && (out[0].depth - 0.05).abs() <= TOL);
        assert!(close(out[0].arm_j, Vec3::new(0.3, 0.0, -1.0)));
        let (out, n) = run(Vec3::new(0.0, 0.3, 1.95), 0.1, &drum(CAPS));
        assert_eq!(n, 1);
        assert!(close(out[0].normal, Vec3::new(0.0, 0.0, -1.0)) && (out[0].depth - 0.05).abs() <= TOL);
        assert!(close(out[0].arm_j, Vec3::new(0.0, 0.3, 1.0)));
        // Corner of the side and the start cap: both touch, 0.05 each.
        let (out, n) = run(Vec3::new(0.95, 0.0, 0.05), 0.1, &drum(CAPS));
        assert_eq!(n, 2);
        assert!(close(out[0].normal, Vec3::new(-1.0, 0.0, 0.0)) && (out[0].depth - 0.05).abs() <= TOL);
        assert!(close(out[1].normal, Vec3::new(0.0, 0.0, 1.0)) && (out[1].depth - 0.05).abs() <= TOL);
        // Without the cap, the same sphere touches the side only.
        assert_eq!(run(Vec3::new(0.95, 0.0, 0.05), 0.1, &drum(flags::CAP_END)).1, 1);
    }

    #[test]
    fn open_end_rim_and_deep_penetration() {
        // Just beyond the open start, next to the wall: rim point (1, 0, 0),
        // d = (-0.05, 0, -0.05).
        let (out, n) = run(Vec3::new(0.95, 0.0, -0.05), 0.1, &drum(0));
        assert_eq!(n, 1);
        let h = crate::math::consts::FRAC_1_SQRT_2;
        assert!(close(out[0].normal, Vec3::new(-h, 0.0, -h)), "{:?}", out[0]);
        assert!((out[0].depth - (0.1 - 0.05 * (2.0 as Real).sqrt())).abs() <= TOL);
        // Leaving through the middle of the open end: nothing.
        assert_eq!(run(Vec3::new(0.0, 0.0, -0.05), 0.1, &drum(0)).1, 0);
        // Centre 0.05 outside the wall: pushed back in with depth 0.15; 0.2 outside: none.
        let (out, n) = run(Vec3::new(1.05, 0.0, 1.0), 0.1, &drum(CAPS));
        assert_eq!(n, 1);
        assert!(close(out[0].normal, Vec3::new(-1.0, 0.0, 0.0)) && (out[0].depth - 0.15).abs() <= TOL);
        assert_eq!(run(Vec3::new(1.2, 0.0, 1.0), 0.1, &drum(CAPS)).1, 0);
    }

    #[test]
    fn tilted_cylinder_side() {
        // Axis (0.6, 0.8, 0) from (1, 1, 1): the wall point 1 m along the axis and 1 m up z.
        let cyl = Cylinder {
            base: Vec3::new(1.0, 1.0, 1.0),
            dir: Vec3::new(0.6, 0.8, 0.0),
            length: 3.0,
            radius: 1.0,
            caps: 0,
        };
        let wall = Vec3::new(1.6, 1.8, 2.0);
        let mut out = [NO_CONTACT; 4];
        let n = contact_sphere_cylinder(wall - Vec3::new(0.0, 0.0, 0.05), 0.1, &cyl, Vec3::ZERO, &mut out);
        assert_eq!(n, 1);
        assert!(close(out[0].normal, Vec3::new(0.0, 0.0, -1.0)) && (out[0].depth - 0.05).abs() <= TOL, "{:?}", out[0]);
        assert!(close(out[0].arm_j, wall));
    }

    #[test]
    fn point_outside_the_wall() {
        let mut out = [NO_CONTACT; 4];
        assert_eq!(contact_point_cylinder(Vec3::new(1.01, 0.0, 1.0), 0.05, &drum(CAPS), REF, &mut out), 1);
        assert!(close(out[0].normal, Vec3::new(-1.0, 0.0, 0.0)) && (out[0].depth - 0.01).abs() <= TOL);
        assert_eq!(out[0].arm_i, Vec3::ZERO);
        assert_eq!(contact_point_cylinder(Vec3::new(0.99, 0.0, 1.0), 0.05, &drum(CAPS), REF, &mut out), 0);
        assert_eq!(contact_point_cylinder(Vec3::new(1.1, 0.0, 1.0), 0.05, &drum(CAPS), REF, &mut out), 0);
        // Below the start cap: depth 0.02 along +z.
        assert_eq!(contact_point_cylinder(Vec3::new(0.5, 0.0, -0.02), 0.05, &drum(CAPS), REF, &mut out), 1);
        assert!(close(out[0].normal, Vec3::new(0.0, 0.0, 1.0)) && (out[0].depth - 0.02).abs() <= TOL);
    }
}
