//! Convex solids of a scene (`"prism"`, `"box"`) as closed triangle meshes with outward
//! winding, and the rim rows of open cylinder and cone ends: what the kernels' mesh and
//! edge machinery reads (no kernel shape of their own).

use std::f64::consts::PI;

use blaze_kernels::math::Real;
use blaze_kernels::objects::{MeshEdge, RIM_BLOCK};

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

/// Fewest rim segments per open end (two cull blocks: a block spans at most half the
/// circle).
pub const MIN_RIM_SEGMENTS: usize = 2 * RIM_BLOCK;
/// Most rim segments per open end.
pub const MAX_RIM_SEGMENTS: usize = 1024;

/// Number of rim segments for a circle of radius `radius`: chords at most `side` long
/// (the smallest polyhedron's bounding radius), rounded up to a multiple of the kernel's
/// cull block, within `[MIN_RIM_SEGMENTS, MAX_RIM_SEGMENTS]`.
pub fn rim_segments(radius: f64, side: f64) -> usize {
    if !(radius > 0.0 && side > 0.0) {
        return MIN_RIM_SEGMENTS;
    }
    // Chord of n segments: 2 R sin(pi / n) <= 2 pi R / n.
    let n = (2.0 * PI * radius / side).ceil().min(MAX_RIM_SEGMENTS as f64) as usize;
    n.div_ceil(RIM_BLOCK).saturating_mul(RIM_BLOCK).clamp(MIN_RIM_SEGMENTS, MAX_RIM_SEGMENTS)
}

/// The rim rows of one open end (kernel [`MeshEdge`] rows, device coordinates, rest frame):
/// the circle of `radius` about `centre` in the plane normal to the unit `dir`, as `n`
/// chords between points on it, row `k` from corner `k` to corner `k + 1` (the last back to
/// corner 0, with the same coordinates), owning its start corner. The side normal is the
/// wall's inward normal at the chord's middle: `-radial + dir * slope` normalised, with
/// `slope` = d(radius)/ds of the wall (0 for a cylinder; a cone's `(r_end - r_start) /
/// length`), its `w` lane `outward` (-1 at the start end, +1 at the far end: the direction
/// along `dir` out of the object), so the kernel lets the rim act on a centre in front of
/// the wall or beyond the end plane.
pub fn rim_rows(centre: [f64; 3], dir: [f64; 3], radius: f64, slope: f64, outward: f64, n: usize) -> Vec<MeshEdge> {
    let d = unit(dir);
    let a = if d[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = unit(cross(d, a));
    let e2 = cross(d, e1);
    let at = |ang: f64| add(scale(e1, ang.cos()), scale(e2, ang.sin()));
    let corners: Vec<[Real; 3]> =
        (0..n).map(|k| add(centre, scale(at(2.0 * PI * k as f64 / n as f64), radius)).map(|x| x as Real)).collect();
    (0..n)
        .map(|k| {
            let (p, q) = (corners[k], corners[(k + 1) % n]);
            let radial = at(2.0 * PI * (k as f64 + 0.5) / n as f64);
            let m = unit(add(scale(radial, -1.0), scale(d, slope))).map(|x| x as Real);
            [[p[0], p[1], p[2], 1.0], [q[0], q[1], q[2], 0.0], [m[0], m[1], m[2], outward as Real]]
        })
        .collect()
}

/// One end of a cylinder or cone, in scene coordinates.
struct Rim {
    object: usize,
    centre: [f64; 3],
    dir: [f64; 3],
    radius: f64,
    /// Unit direction along the wall from the rim into the object (meridian plane at the
    /// radial direction `radial`).
    along: [f64; 3],
    /// Inward unit normal of the wall there.
    inward: [f64; 3],
}

/// Which ends of each object get rim rows (`[start, end]`; false for other kinds): the
/// open ends of nonzero radius of cylinders and cones, except where two objects moving
/// alike meet at the same circle (a hopper's cone under its bin): a joint that is flat or
/// concave from inside is no edge (the walls touch a particle first, as concave mesh
/// edges), and a convex one is one edge, kept by the first object.
pub fn rims(scene: &crate::scene::Scene) -> Vec<[bool; 2]> {
    use crate::scene::{object_motion, Caps, ObjectShape};
    let mut keep = vec![[false; 2]; scene.objects.len()];
    let mut all: Vec<(Rim, usize)> = Vec::new();
    let radial = [1.0, 0.0, 0.0];
    for (i, o) in scene.objects.iter().enumerate() {
        let (base, axis, length, r0, r1, caps) = match &o.shape {
            ObjectShape::Cylinder { base, axis, length, radius, caps } => {
                (*base, *axis, *length, *radius, *radius, *caps)
            }
            ObjectShape::Cone { base, axis, length, radius_start, radius_end, caps } => {
                (*base, *axis, *length, *radius_start, *radius_end, *caps)
            }
            _ => continue,
        };
        let d = unit(axis);
        // A radial direction across the axis, the same for parallel and opposite axes (so
        // two rims' walls are compared in one meridian half-plane; any will do, the test
        // is the same all round).
        let c = if d[0].abs() > 1e-12 {
            d[0]
        } else if d[1].abs() > 1e-12 {
            d[1]
        } else {
            d[2]
        };
        let dc = scale(d, c.signum());
        let u = unit(cross(dc, if dc[0].abs() < 0.9 { radial } else { [0.0, 1.0, 0.0] }));
        let slope = (r1 - r0) / length;
        let inward = unit(add(scale(u, -1.0), scale(d, slope)));
        let gen = unit(add(scale(d, length), scale(u, r1 - r0)));
        let open = [!matches!(caps, Caps::Start | Caps::Both), !matches!(caps, Caps::End | Caps::Both)];
        for (e, (s, r, along)) in [(0.0, r0, gen), (length, r1, scale(gen, -1.0))].into_iter().enumerate() {
            if open[e] && r > 0.0 {
                keep[i][e] = true;
                all.push((Rim { object: i, centre: add(base, scale(d, s)), dir: d, radius: r, along, inward }, e));
            }
        }
    }
    for (a, (ra, ea)) in all.iter().enumerate() {
        for (rb, eb) in all.iter().skip(a + 1) {
            let size = ra.radius.max(rb.radius);
            let same = ra.object != rb.object
                && object_motion(&scene.objects, ra.object) == object_motion(&scene.objects, rb.object)
                && norm3(sub(ra.centre, rb.centre)) <= 1e-9 * size
                && (ra.radius - rb.radius).abs() <= 1e-9 * size
                && norm3(cross(ra.dir, rb.dir)) <= 1e-9;
            if !same {
                continue;
            }
            // Concave or flat from inside: b's wall leaves the rim in front of (or along)
            // a's wall. Convex: one edge, a's.
            if dot(ra.inward, rb.along) >= -1e-9 {
                keep[ra.object][*ea] = false;
            }
            keep[rb.object][*eb] = false;
        }
    }
    keep
}

fn norm3(v: [f64; 3]) -> f64 {
    dot(v, v).sqrt()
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
        // Chords at most `side`: 2 pi / 0.1 = 62.8 -> 63 -> 64 (a multiple of the block).
        assert_eq!(rim_segments(1.0, 0.1), 64);
        assert_eq!(rim_segments(1.0, 2.0), MIN_RIM_SEGMENTS);
        assert_eq!(rim_segments(1.0, 1e-12), MAX_RIM_SEGMENTS);
        let rows = rim_rows([0.0, 0.0, 2.0], [0.0, 0.0, 1.0], 0.5, 0.0, 1.0, 32);
        assert_eq!(rows.len(), 32);
        for (k, r) in rows.iter().enumerate() {
            let next = &rows[(k + 1) % 32];
            assert_eq!(r[1][..3], next[0][..3], "row {k} ends where the next starts");
            assert!(r[0][3] == 1.0 && r[1][3] == 0.0, "each row owns its start corner");
            let rho = (r[0][0] * r[0][0] + r[0][1] * r[0][1]).sqrt();
            assert!((rho - 0.5).abs() < 1e-6 && r[0][2] == 2.0);
            // Inward: m . (mid - axis) < 0.
            let mid = [(r[0][0] + r[1][0]) * 0.5, (r[0][1] + r[1][1]) * 0.5];
            assert!(r[2][0] * mid[0] + r[2][1] * mid[1] < 0.0 && r[2][2] == 0.0 && r[2][3] == 1.0);
        }
        // A cone widening along +z: the inward normal also points up the axis.
        let rows = rim_rows([0.0; 3], [0.0, 0.0, 1.0], 0.5, 1.0, -1.0, 16);
        assert!(rows.iter().all(|r| (r[2][2] - 0.5f64.sqrt() as Real).abs() < 1e-6));
    }

    fn scene_with(objects: &str) -> crate::scene::Scene {
        crate::scene::Scene::from_json_str(&format!(
            r#"{{"name": "rims", "gravity": [0, 0, -9.81], "dt": 1e-5, "duration": 0.1,
                "materials": [{{"name": "m", "density": 2500}}],
                "particle_types": [{{"name": "c", "shape": "polyhedron", "polyhedron": "cube", "radius": 0.005, "material": "m"}}],
                "interactions": [{{"materials": ["m", "m"], "stiffness": 1e4, "restitution": 0.5, "friction": 0.3}}],
                "objects": [{objects}],
                "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "c", "position": [0, 0, 0.3]}}]}}]}}"#
        ))
        .unwrap()
    }

    #[test]
    fn joined_rims_are_one_edge_or_none() {
        let cone = r#"{"kind": "cone", "base": [0, 0, 0], "axis": [0, 0, 1], "length": 0.14, "radius_start": 0.025, "radius_end": 0.1, "material": "m"}"#;
        // A hopper's bin on its cone: the joint is concave from inside, no edge; the
        // orifice and the bin's top are rims.
        let bin = r#"{"kind": "cylinder", "base": [0, 0, 0.14], "axis": [0, 0, 1], "length": 0.4, "radius": 0.1, "material": "m"}"#;
        assert_eq!(rims(&scene_with(&format!("{cone}, {bin}"))), vec![[true, false], [false, true]]);
        // The same bin given from its top down: the same joint.
        let bin_down = r#"{"kind": "cylinder", "base": [0, 0, 0.54], "axis": [0, 0, -1], "length": 0.4, "radius": 0.1, "material": "m"}"#;
        assert_eq!(rims(&scene_with(&format!("{cone}, {bin_down}"))), vec![[true, false], [true, false]]);
        // Capped ends and different motions are no joints.
        let turning = bin.replace(
            r#""material": "m""#,
            r#""material": "m", "rotation": {"axis_point": [0, 0, 0], "axis": [0, 0, 1], "rpm": 10}"#,
        );
        assert_eq!(rims(&scene_with(&format!("{cone}, {turning}"))), vec![[true, true], [true, true]]);
        let capped = bin.replace(r#""material": "m""#, r#""material": "m", "caps": "start""#);
        assert_eq!(rims(&scene_with(&format!("{cone}, {capped}"))), vec![[true, true], [false, true]]);
        // A tube widening below its joint (a diverging outlet): convex from inside, one edge.
        let tube = r#"{"kind": "cylinder", "base": [0, 0, 0], "axis": [0, 0, 1], "length": 0.2, "radius": 0.1, "material": "m"}"#;
        let outlet = r#"{"kind": "cone", "base": [0, 0, -0.1], "axis": [0, 0, 1], "length": 0.1, "radius_start": 0.15, "radius_end": 0.1, "material": "m"}"#;
        assert_eq!(rims(&scene_with(&format!("{tube}, {outlet}"))), vec![[true, true], [true, false]]);
    }
}
