//! Test helpers shared by the polyhedron contact tests: [`PolyView`] tables built from an
//! explicit vertex list (convex hull by brute force, in f64), rotations, a small random
//! generator and brute-force reference results.

use std::vec::Vec;

use crate::math::{Quat, Real, Vec3};
use crate::params::PolyView;

/// Owned polyhedron tables.
pub(crate) struct Shape {
    pub verts: Vec<[Real; 4]>,
    pub faces: Vec<[Real; 4]>,
    pub face_loops: Vec<[u16; 2]>,
    pub loops: Vec<u16>,
    pub edges: Vec<[u16; 4]>,
}

type V = [f64; 3];
fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V, b: V) -> V {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

impl Shape {
    /// The convex hull of `pts` (given about the centre of mass): every plane through three
    /// points with all points on one side is a face; its points sorted counter-clockwise
    /// seen from outside; edges from consecutive loop entries.
    pub fn hull(pts: &[V]) -> Shape {
        let mut planes: Vec<(V, f64)> = Vec::new();
        let np = pts.len();
        for i in 0..np {
            for j in i + 1..np {
                for k in j + 1..np {
                    let c = cross(sub(pts[j], pts[i]), sub(pts[k], pts[i]));
                    let l = dot(c, c).sqrt();
                    if l < 1e-9 {
                        continue;
                    }
                    let mut n = [c[0] / l, c[1] / l, c[2] / l];
                    let mut w = dot(n, pts[i]);
                    let above = pts.iter().filter(|p| dot(n, **p) - w > 1e-9).count();
                    let below = pts.iter().filter(|p| dot(n, **p) - w < -1e-9).count();
                    if above > 0 && below > 0 {
                        continue;
                    }
                    if above > 0 {
                        n = [-n[0], -n[1], -n[2]];
                        w = -w;
                    }
                    if !planes.iter().any(|(m, v)| dot(*m, n) > 1.0 - 1e-9 && (v - w).abs() < 1e-9) {
                        planes.push((n, w));
                    }
                }
            }
        }
        let mut s = Shape {
            verts: Vec::new(),
            faces: Vec::new(),
            face_loops: Vec::new(),
            loops: Vec::new(),
            edges: Vec::new(),
        };
        for p in pts {
            s.verts.push([p[0] as Real, p[1] as Real, p[2] as Real, 0.0]);
        }
        for (n, w) in &planes {
            let mut on: Vec<usize> = (0..np).filter(|&i| (dot(*n, pts[i]) - w).abs() < 1e-9).collect();
            let mut c = [0.0; 3];
            for &i in &on {
                for d in 0..3 {
                    c[d] += pts[i][d] / on.len() as f64;
                }
            }
            let u = sub(pts[on[0]], c);
            let v = cross(*n, u);
            let ang = |i: usize| {
                let d = sub(pts[i], c);
                dot(d, v).atan2(dot(d, u))
            };
            on.sort_by(|&a, &b| ang(a).partial_cmp(&ang(b)).unwrap());
            s.face_loops.push([s.loops.len() as u16, on.len() as u16]);
            s.faces.push([n[0] as Real, n[1] as Real, n[2] as Real, *w as Real]);
            for (k, &i) in on.iter().enumerate() {
                s.loops.push(i as u16);
                let j = on[(k + 1) % on.len()];
                if i < j {
                    s.edges.push([i as u16, j as u16, 0, 0]);
                }
            }
        }
        for k in 0..s.edges.len() {
            let [i, j, ..] = s.edges[k];
            let [fl, fr] = super::edge_faces(&s.face_loops, &s.loops, i, j);
            s.edges[k] = [i, j, fl, fr];
        }
        s
    }

    /// A box of half-extents `h`.
    pub fn cuboid(h: [f64; 3]) -> Shape {
        let pts: Vec<V> = (0..8)
            .map(|i| {
                [
                    if i & 1 == 0 { -h[0] } else { h[0] },
                    if i & 2 == 0 { -h[1] } else { h[1] },
                    if i & 4 == 0 { -h[2] } else { h[2] },
                ]
            })
            .collect();
        Shape::hull(&pts)
    }

    /// A cube of half-edge `h`.
    pub fn cube(h: f64) -> Shape {
        Shape::cuboid([h, h, h])
    }

    /// A regular tetrahedron with vertices at (±s, ±s, ±s) (even number of minus signs).
    pub fn tetra(s: f64) -> Shape {
        Shape::hull(&[[s, s, s], [s, -s, -s], [-s, s, -s], [-s, -s, s]])
    }

    /// A regular dodecahedron of circumradius `r`: the cube's corners (±1, ±1, ±1) and the
    /// cyclic permutations of (0, ±1/φ, ±φ), scaled.
    pub fn dodecahedron(r: f64) -> Shape {
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        let k = r / 3f64.sqrt();
        let mut pts: Vec<V> = (0..8).map(|i| [0, 1, 2].map(|a| if i & (1 << a) == 0 { -k } else { k })).collect();
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                let (a, b) = (s1 * k / phi, s2 * k * phi);
                pts.extend([[0.0, a, b], [a, b, 0.0], [b, 0.0, a]]);
            }
        }
        Shape::hull(&pts)
    }

    /// The tables as slices.
    pub fn view(&self) -> PolyView<'_> {
        PolyView {
            verts: &self.verts,
            faces: &self.faces,
            face_loops: &self.face_loops,
            loops: &self.loops,
            edges: &self.edges,
        }
    }

    /// Vertices in the world frame (f64).
    pub fn world(&self, x: Vec3, q: Quat) -> Vec<V> {
        self.verts
            .iter()
            .map(|v| {
                let p = q.rotate(Vec3::from4(*v)) + x;
                [p.x as f64, p.y as f64, p.z as f64]
            })
            .collect()
    }

    /// World face planes (outward normal, offset), f64.
    pub fn world_planes(&self, x: Vec3, q: Quat) -> Vec<(V, f64)> {
        self.faces
            .iter()
            .map(|f| {
                let n = q.rotate(Vec3::from4(*f));
                let n = [n.x as f64, n.y as f64, n.z as f64];
                (n, f[3] as f64 + dot(n, [x.x as f64, x.y as f64, x.z as f64]))
            })
            .collect()
    }
}

/// Rotation by `angle` (rad) about the unit `axis`.
pub(crate) fn axis_angle(axis: [Real; 3], angle: Real) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    let l = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    Quat { w: c, x: s * axis[0] / l, y: s * axis[1] / l, z: s * axis[2] / l }
}

/// xorshift64*: a fixed, seedable sequence for the randomised tests.
pub(crate) struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> Real {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as Real) / (1u64 << 24) as Real
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: Real, hi: Real) -> Real {
        lo + (hi - lo) * self.uniform()
    }
    /// A random unit quaternion.
    pub fn quat(&mut self) -> Quat {
        loop {
            let q = Quat {
                w: self.range(-1.0, 1.0),
                x: self.range(-1.0, 1.0),
                y: self.range(-1.0, 1.0),
                z: self.range(-1.0, 1.0),
            };
            let n = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
            if n > 0.1 && n < 1.0 {
                return q.normalized();
            }
        }
    }
}

/// Brute-force penetration depth: the least overlap over every face normal and every edge
/// pair cross product (f64), `None` when some axis separates.
pub(crate) fn reference_depth(xa: Vec3, qa: Quat, a: &Shape, xb: Vec3, qb: Quat, b: &Shape) -> Option<f64> {
    let (va, vb) = (a.world(xa, qa), b.world(xb, qb));
    let mut axes: Vec<V> = Vec::new();
    for (n, _) in a.world_planes(xa, qa).into_iter().chain(b.world_planes(xb, qb)) {
        axes.push(n);
    }
    for ea in &a.edges {
        for eb in &b.edges {
            let da = sub(va[ea[1] as usize], va[ea[0] as usize]);
            let db = sub(vb[eb[1] as usize], vb[eb[0] as usize]);
            let c = cross(da, db);
            let l = dot(c, c).sqrt();
            if l > 1e-9 * dot(da, da).sqrt() * dot(db, db).sqrt() {
                axes.push([c[0] / l, c[1] / l, c[2] / l]);
            }
        }
    }
    let mut best = f64::INFINITY;
    for n in axes {
        let ext = |v: &Vec<V>| {
            v.iter().map(|p| dot(n, *p)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s), hi.max(s)))
        };
        let (alo, ahi) = ext(&va);
        let (blo, bhi) = ext(&vb);
        let o = (ahi - blo).min(bhi - alo);
        if o <= 0.0 {
            return None;
        }
        best = best.min(o);
    }
    Some(best)
}

/// Volume centroid of a ∩ b by sampling an `n`^3 grid over the overlap of the bodies'
/// bounding boxes (midpoint rule); `None` when no sample is inside both.
pub(crate) fn reference_centroid(xa: Vec3, qa: Quat, a: &Shape, xb: Vec3, qb: Quat, b: &Shape, n: usize) -> Option<V> {
    let (va, vb) = (a.world(xa, qa), b.world(xb, qb));
    let (pa, pb) = (a.world_planes(xa, qa), b.world_planes(xb, qb));
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for d in 0..3 {
        let amin = va.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min);
        let amax = va.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max);
        let bmin = vb.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min);
        let bmax = vb.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max);
        lo[d] = amin.max(bmin);
        hi[d] = amax.min(bmax);
    }
    let inside = |p: V, pl: &Vec<(V, f64)>| pl.iter().all(|(m, w)| dot(*m, p) <= *w);
    let (mut sum, mut cnt) = ([0.0; 3], 0usize);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let p = [
                    lo[0] + (hi[0] - lo[0]) * (i as f64 + 0.5) / n as f64,
                    lo[1] + (hi[1] - lo[1]) * (j as f64 + 0.5) / n as f64,
                    lo[2] + (hi[2] - lo[2]) * (k as f64 + 0.5) / n as f64,
                ];
                if inside(p, &pa) && inside(p, &pb) {
                    for d in 0..3 {
                        sum[d] += p[d];
                    }
                    cnt += 1;
                }
            }
        }
    }
    (cnt > 0).then(|| [sum[0] / cnt as f64, sum[1] / cnt as f64, sum[2] / cnt as f64])
}

/// `|a - b|` for a world point and a reference point.
pub(crate) fn dist(a: Vec3, b: V) -> f64 {
    let d = [a.x as f64 - b[0], a.y as f64 - b[1], a.z as f64 - b[2]];
    dot(d, d).sqrt()
}
