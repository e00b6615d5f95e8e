//! Convex solids of a scene (`"prism"`, `"box"`) as closed triangle meshes with outward
//! winding, and the rim rows of open cylinder and cone ends: what the kernels' mesh and
//! edge machinery reads (no kernel shape of their own).

use std::f64::consts::PI;

use blaze_kernels::math::Real;
use blaze_kernels::objects::MeshEdge;

use super::stl::Triangle;
use crate::scene::unit;
use crate::shape::{add, cross, dot, scale, sub};

/// The closed surface of the prism over the convex planar polygon `base` (either winding)
/// extruded by `extrude`, as triangles facing out of the solid: per side (polygon edge
/// `k -> k + 1`) two triangles, then each end face as a fan from its first corner
/// (`4 n - 4` triangles for `n` corners). Corners are exactly `base[k]` and
/// `base[k] + extrude`.
pub fn prism_triangles(base: &[[f64; 3]], extrude: [f64; 3]) -> Vec<Triangle> {
    let n = base.len();
    let mut tris = Vec::with_capacity(4 * n.saturating_sub(1));
    if n < 3 {
        return tris;
    }
    let top: Vec<[f64; 3]> = base.iter().map(|p| add(*p, extrude)).collect();
    let mean = base.iter().fold([0.0; 3], |m, p| add(m, scale(*p, 1.0 / n as f64)));
    let centre = add(mean, scale(extrude, 0.5));
    // Wind each triangle so that its normal points away from the centre (convex solid).
    let mut push = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        let nrm = cross(sub(b, a), sub(c, a));
        let mid = scale(add(add(a, b), c), 1.0 / 3.0);
        tris.push(if dot(nrm, sub(mid, centre)) >= 0.0 { [a, b, c] } else { [a, c, b] });
    };
    for k in 0..n {
        let k1 = (k + 1) % n;
        push(base[k], base[k1], top[k1]);
        push(base[k], top[k1], top[k]);
    }
    for k in 1..n - 1 {
        push(base[0], base[k], base[k + 1]);
        push(top[0], top[k], top[k + 1]);
    }
    tris
}

/// The box of centre `c`, edge lengths `size` along the axes `u`, `v` (default x, y) and
/// `u x v`, as a prism: the face at `-size[2] / 2` along the third axis, extruded.
pub fn box_triangles(c: [f64; 3], size: [f64; 3], axes: Option<[[f64; 3]; 2]>) -> Vec<Triangle> {
    let [u, v] = axes.map_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], |[u, v]| [unit(u), unit(v)]);
    let w = unit(cross(u, v));
    let h = size.map(|s| 0.5 * s);
    let corner = |a: f64, b: f64| add(c, add(add(scale(u, a * h[0]), scale(v, b * h[1])), scale(w, -h[2])));
    let base = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
    prism_triangles(&base, scale(w, size[2]))
}

/// Rim segments per open end: vertices on the circle, so a chord lies inside it by the
/// sagitta `R (1 - cos(pi / n))`; `n` is the smallest with a sagitta of at most
/// `tolerance`, within `[MIN_RIM_SEGMENTS, MAX_RIM_SEGMENTS]`.
pub const MIN_RIM_SEGMENTS: usize = 16;
/// See [`MIN_RIM_SEGMENTS`].
pub const MAX_RIM_SEGMENTS: usize = 1024;

/// Number of rim segments for a circle of radius `radius` at chord sagitta `tolerance`.
pub fn rim_segments(radius: f64, tolerance: f64) -> usize {
    if !(radius > 0.0 && tolerance > 0.0) {
        return MIN_RIM_SEGMENTS;
    }
    let c = 1.0 - tolerance / radius;
    if c <= -1.0 {
        return MIN_RIM_SEGMENTS;
    }
    let n = (PI / c.acos()).ceil();
    (n as usize).clamp(MIN_RIM_SEGMENTS, MAX_RIM_SEGMENTS)
}

/// The rim rows of one open end (kernel [`MeshEdge`] rows, device coordinates, rest frame):
/// the circle of `radius` about `centre` in the plane normal to the unit `dir`, as `n`
/// chords between points on it, row `k` from corner `k` to corner `k + 1` (the last back to
/// corner 0, with the same coordinates), owning its start corner. The side normal is the
/// wall's inward normal at the chord's middle: `-radial + dir * slope` normalised, with
/// `slope` = d(radius)/ds of the wall (0 for a cylinder; a cone's `(r_end - r_start) /
/// length`), so a particle whose centre is behind the wall (outside the object) is not
/// touched, as for one-sided mesh edges.
pub fn rim_rows(centre: [f64; 3], dir: [f64; 3], radius: f64, slope: f64, n: usize) -> Vec<MeshEdge> {
    let d = unit(dir);
    let a = if d[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = unit(cross(d, a));
    let e2 = cross(d, e1);
    let at = |ang: f64| add(scale(e1, ang.cos()), scale(e2, ang.sin()));
    let corners: Vec<[Real; 3]> = (0..n)
        .map(|k| add(centre, scale(at(2.0 * PI * k as f64 / n as f64), radius)).map(|x| x as Real))
        .collect();
    (0..n)
        .map(|k| {
            let (p, q) = (corners[k], corners[(k + 1) % n]);
            let radial = at(2.0 * PI * (k as f64 + 0.5) / n as f64);
            let m = unit(add(scale(radial, -1.0), scale(d, slope))).map(|x| x as Real);
            [[p[0], p[1], p[2], 1.0], [q[0], q[1], q[2], 0.0], [m[0], m[1], m[2], 0.0]]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::polygon_area_normal;
    use std::collections::HashMap;

    /// Every directed edge of a closed, consistently wound surface appears once, and its
    /// reverse once: each undirected edge is shared by exactly two triangles.
    fn closed_and_consistent(tris: &[Triangle]) -> bool {
        let key = |p: [f64; 3]| p.map(f64::to_bits);
        let mut directed: HashMap<_, usize> = HashMap::new();
        for t in tris {
            for k in 0..3 {
                *directed.entry((key(t[k]), key(t[(k + 1) % 3]))).or_default() += 1;
            }
        }
        directed.iter().all(|(&(a, b), &c)| c == 1 && directed.get(&(b, a)) == Some(&1))
    }

    /// Signed volume by the divergence theorem: positive for outward winding.
    fn volume(tris: &[Triangle]) -> f64 {
        tris.iter().map(|t| dot(t[0], cross(t[1], t[2])) / 6.0).sum()
    }

    #[test]
    fn prism_is_closed_and_outward_in_either_winding() {
        // A hexagon of circumradius 1 in a tilted plane, extruded obliquely.
        let hex: Vec<[f64; 3]> = (0..6)
            .map(|k| {
                let a = PI / 3.0 * k as f64;
                [a.cos() + 0.3, a.sin(), 0.2 * a.cos() + 1.0]
            })
            .collect();
        let e = [0.3, -0.2, 2.0];
        let area = 0.5 * dot(polygon_area_normal(&hex), polygon_area_normal(&hex)).sqrt();
        let n = unit(polygon_area_normal(&hex));
        let vol = area * dot(n, e).abs();
        for base in [hex.clone(), hex.iter().rev().copied().collect()] {
            let tris = prism_triangles(&base, e);
            assert_eq!(tris.len(), 4 * 6 - 4);
            assert!(closed_and_consistent(&tris));
            assert!((volume(&tris) - vol).abs() < 1e-12 * vol, "{} vs {vol}", volume(&tris));
        }
        // Extruded the other way: still outward.
        let tris = prism_triangles(&hex, scale(e, -1.0));
        assert!(closed_and_consistent(&tris) && (volume(&tris) - vol).abs() < 1e-12 * vol);
    }

    #[test]
    fn box_has_its_size_and_axes() {
        let s2 = 0.5f64.sqrt();
        let tris = box_triangles([1.0, 2.0, 3.0], [0.2, 0.4, 0.6], Some([[s2, s2, 0.0], [0.0, 0.0, 2.0]]));
        assert_eq!(tris.len(), 12);
        assert!(closed_and_consistent(&tris));
        assert!((volume(&tris) - 0.048).abs() < 1e-12);
        // Axis 1 is z (size 0.4), axis 2 = u x z = (s2, -s2, 0) (size 0.6).
        let (lo, hi) = tris.iter().flatten().fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), p| {
            (std::array::from_fn(|d| lo[d].min(p[d])), std::array::from_fn(|d| hi[d].max(p[d])))
        });
        assert!((hi[2] - lo[2] - 0.4).abs() < 1e-12 && ((lo[2] + hi[2]) * 0.5 - 3.0).abs() < 1e-12);
        let ext = (0.2 + 0.6) * s2;
        assert!((hi[0] - lo[0] - ext).abs() < 1e-12 && (hi[1] - lo[1] - ext).abs() < 1e-12);
    }

    #[test]
    fn rim_rows_close_the_circle_and_face_inwards() {
        assert_eq!(rim_segments(1.0, 1.0 - (PI / 64.0).cos()), 64);
        assert_eq!(rim_segments(1.0, 0.5), MIN_RIM_SEGMENTS);
        assert_eq!(rim_segments(1.0, 1e-12), MAX_RIM_SEGMENTS);
        let rows = rim_rows([0.0, 0.0, 2.0], [0.0, 0.0, 1.0], 0.5, 0.0, 32);
        assert_eq!(rows.len(), 32);
        for (k, r) in rows.iter().enumerate() {
            let next = &rows[(k + 1) % 32];
            assert_eq!(r[1][..3], next[0][..3], "row {k} ends where the next starts");
            assert!(r[0][3] == 1.0 && r[1][3] == 0.0, "each row owns its start corner");
            let rho = (r[0][0] * r[0][0] + r[0][1] * r[0][1]).sqrt();
            assert!((rho - 0.5).abs() < 1e-6 && r[0][2] == 2.0);
            // Inward: m . (mid - axis) < 0.
            let mid = [(r[0][0] + r[1][0]) * 0.5, (r[0][1] + r[1][1]) * 0.5];
            assert!(r[2][0] * mid[0] + r[2][1] * mid[1] < 0.0 && r[2][2] == 0.0);
        }
        // A cone widening along +z: the inward normal also points up the axis.
        let rows = rim_rows([0.0; 3], [0.0, 0.0, 1.0], 0.5, 1.0, 16);
        assert!(rows.iter().all(|r| (r[2][2] - 0.5f64.sqrt() as Real).abs() < 1e-6));
    }
}
