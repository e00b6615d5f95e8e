//! The unique-edge table of a mesh ([`blaze_kernels::objects::MeshEdge`] rows): what
//! polyhedral particles see of a mesh besides its faces.
//!
//! Built once per mesh from its triangles (no adjacency in the STL file: edges are
//! matched by their end points' exact device coordinates, the same values the kernels
//! read). Each undirected edge becomes at most one row, so an edge shared by two triangles
//! is counted once, not twice:
//! - edges between coplanar triangles (normals within 1e-3 rad) are no feature of the
//!   surface and get no row (a floor of two triangles acts like one polygon);
//! - concave edges (the other triangle's far corner in front of the first one's plane)
//!   cannot touch a convex particle before the faces do: no row for a one-sided mesh; a
//!   two-sided mesh keeps them, oriented towards the side they are convex from;
//! - border edges (one triangle) and edges of three or more triangles (non-manifold) are
//!   kept with the first triangle's normal as their side (none for a two-sided mesh's
//!   border).
//!
//! Each mesh vertex on a kept edge is owned by the first kept row that reaches it, so an
//! object vertex inside a particle is one contact however many edges meet there.

use std::collections::HashMap;

use blaze_kernels::math::Real;
use blaze_kernels::objects::MeshEdge;

/// Triangles whose unit normals differ by less than this (sin of the angle) are coplanar.
const COPLANAR_SIN: f64 = 1e-3;

type Key = [u64; 3];

/// An undirected edge's end points as first met, and its triangles with the index of the
/// corner opposite the edge.
type EdgeUse = ([Real; 3], [Real; 3], Vec<(usize, usize)>);

fn key(p: [Real; 3]) -> Key {
    p.map(|x| (x as f64).to_bits())
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        a.map(|x| x / l)
    } else {
        a
    }
}

/// The edge rows of one mesh, given its triangles as the kernels store them (device
/// coordinates, rest frame, `[x, y, z, _]` corners). Rows come in the order the edges
/// first appear (triangle order, then edge ab, bc, ca): deterministic.
pub fn mesh_edges(tris: &[[[Real; 4]; 3]], two_sided: bool) -> Vec<MeshEdge> {
    let corner = |t: usize, k: usize| -> [Real; 3] {
        let c = tris[t][k];
        [c[0], c[1], c[2]]
    };
    let f64c = |p: [Real; 3]| p.map(|x| x as f64);
    let normals: Vec<[f64; 3]> = (0..tris.len())
        .map(|t| {
            let (a, b, c) = (f64c(corner(t, 0)), f64c(corner(t, 1)), f64c(corner(t, 2)));
            unit(cross(sub(b, a), sub(c, a)))
        })
        .collect();
    let mut order: Vec<(Key, Key)> = Vec::new();
    let mut edges: HashMap<(Key, Key), EdgeUse> = HashMap::new();
    for t in 0..tris.len() {
        for k in 0..3 {
            let (p, q, far) = (corner(t, k), corner(t, (k + 1) % 3), (k + 2) % 3);
            let (kp, kq) = (key(p), key(q));
            let id = if kp <= kq { (kp, kq) } else { (kq, kp) };
            edges
                .entry(id)
                .or_insert_with(|| {
                    order.push(id);
                    (p, q, Vec::new())
                })
                .2
                .push((t, far));
        }
    }
    let mut owned: HashMap<Key, ()> = HashMap::new();
    let mut rows = Vec::new();
    for id in order {
        let (p, q, faces) = &edges[&id];
        let n1 = normals[faces[0].0];
        let side = if faces.len() == 2 {
            let (t2, far2) = faces[1];
            let n2 = normals[t2];
            let s = cross(n1, n2);
            if dot(s, s).sqrt() < COPLANAR_SIN && dot(n1, n2) > 0.0 {
                continue;
            }
            // Convex from the front when triangle 2's far corner is behind triangle 1.
            let front = dot(n1, sub(f64c(corner(t2, far2)), f64c(*p)));
            let m = [n1[0] + n2[0], n1[1] + n2[1], n1[2] + n2[2]];
            if front < 0.0 {
                m
            } else if two_sided {
                m.map(|x| -x)
            } else {
                continue;
            }
        } else if two_sided && faces.len() == 1 {
            [0.0; 3]
        } else {
            n1
        };
        let mut own = |v: [Real; 3]| -> Real {
            if owned.insert(key(v), ()).is_none() {
                1.0
            } else {
                0.0
            }
        };
        let (oa, ob) = (own(*p), own(*q));
        rows.push([
            [p[0], p[1], p[2], oa],
            [q[0], q[1], q[2], ob],
            [side[0] as Real, side[1] as Real, side[2] as Real, 0.0],
        ]);
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(a: [Real; 3], b: [Real; 3], c: [Real; 3]) -> [[Real; 4]; 3] {
        [[a[0], a[1], a[2], 0.0], [b[0], b[1], b[2], 0.0], [c[0], c[1], c[2], 0.0]]
    }

    /// The closed unit box [0, 1]^3, two triangles per face, outward winding.
    fn box_mesh() -> Vec<[[Real; 4]; 3]> {
        let mut t = Vec::new();
        for axis in 0..3 {
            for hi in [false, true] {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let p = |a: Real, b: Real| -> [Real; 3] {
                    let mut c = [0.0; 3];
                    c[axis] = if hi { 1.0 } else { 0.0 };
                    c[u] = a;
                    c[v] = b;
                    c
                };
                // Counter-clockwise about +axis on the high face, clockwise on the low one.
                let (a, b, c, d) = (p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0));
                if hi {
                    t.push(tri(a, b, c));
                    t.push(tri(a, c, d));
                } else {
                    t.push(tri(a, c, b));
                    t.push(tri(a, d, c));
                }
            }
        }
        t
    }

    #[test]
    fn closed_box_keeps_its_twelve_edges_and_eight_corners_once() {
        let rows = mesh_edges(&box_mesh(), false);
        // 18 unique edges, of which the 6 face diagonals are coplanar.
        assert_eq!(rows.len(), 12);
        let owners: f64 = rows.iter().map(|r| (r[0][3] + r[1][3]) as f64).sum();
        assert_eq!(owners, 8.0);
        for r in &rows {
            // Side normal: the sum of two axis normals, pointing out of the box.
            let (a, b, m) = (r[0], r[1], r[2]);
            let mid = [(a[0] + b[0]) / 2.0 - 0.5, (a[1] + b[1]) / 2.0 - 0.5, (a[2] + b[2]) / 2.0 - 0.5];
            let out = m[0] * mid[0] + m[1] * mid[1] + m[2] * mid[2];
            assert!(out > 0.0 && ((m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) - 2.0).abs() < 1e-6, "{r:?}");
        }
    }

    #[test]
    fn flat_floor_has_only_its_border_valley_edges_are_dropped() {
        // Two triangles making the unit square floor: the diagonal goes, four borders stay.
        let floor = [
            tri([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]),
            tri([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]),
        ];
        let rows = mesh_edges(&floor, false);
        assert_eq!(rows.len(), 4);
        assert!(rows.iter().all(|r| r[2][2] == 1.0), "{rows:?}");
        // Two-sided: the borders have no side.
        assert!(mesh_edges(&floor, true).iter().all(|r| r[2][..3] == [0.0; 3]));
        // Valley z = |x| (concave from the front): one-sided, only its 4 border edges;
        // two-sided, the valley line too, facing down.
        let valley = [
            tri([0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            tri([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 1.0]),
        ];
        assert_eq!(mesh_edges(&valley, false).len(), 4);
        let two = mesh_edges(&valley, true);
        assert_eq!(two.len(), 5);
        let on_line = |p: &[Real]| p[0] == 0.0 && p[2] == 0.0;
        let line = two.iter().find(|r| on_line(&r[0][..3]) && on_line(&r[1][..3])).unwrap();
        assert!(line[2][2] < 0.0 && line[2][0].abs() < 1e-6, "{line:?}");
    }
}

#[cfg(test)]
mod lifters {
    use super::*;

    #[test]
    fn ball_mill_lifters_keep_their_ridges_once() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/ball_mill_lifters.stl");
        let tris: Vec<[[Real; 4]; 3]> = crate::objects::stl::load_stl(&path, 1.0)
            .unwrap()
            .iter()
            .map(|t| t.map(|c| [c[0] as Real, c[1] as Real, c[2] as Real, 0.0]))
            .collect();
        // 8 bars, each three faces (two sides and the top, open against the drum and at
        // the ends): 8 corners, two 90-degree ridges and 8 border edges per bar; the three
        // face diagonals go.
        assert_eq!(tris.len(), 48);
        let rows = mesh_edges(&tris, false);
        assert_eq!(rows.len(), 80);
        let owners: f64 = rows.iter().map(|r| (r[0][3] + r[1][3]) as f64).sum();
        assert_eq!(owners, 64.0);
        let m2 = |r: &MeshEdge| (r[2][0] * r[2][0] + r[2][1] * r[2][1] + r[2][2] * r[2][2]) as f64;
        assert_eq!(rows.iter().filter(|r| (m2(r) - 2.0).abs() < 1e-4).count(), 16);
        assert_eq!(rows.iter().filter(|r| (m2(r) - 1.0).abs() < 1e-4).count(), 64);
    }
}
