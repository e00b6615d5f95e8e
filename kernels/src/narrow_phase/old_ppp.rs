// `!(x > 0.0)` is deliberate throughout: a NaN reads as "no contact".
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::Contact;
use crate::math::{sqrt, Quat, Real, Vec3};
use crate::params::PolyView;

/// Face axes win over an edge-edge axis unless the edge axis is shallower by more than
/// this factor (0.1 %): resting face contacts keep a face normal through rounding.
const FACE_BIAS: Real = 0.999;
/// Edge pairs with sin^2(angle) below this are skipped as parallel (sin < 1e-5).
const PARALLEL_SIN2: Real = 1e-10;
/// Distance tolerance for "a face lies on a plane", relative to the bodies' size.
const PLANE_TOL: Real = 1e-5;
/// Capacity of a clipped polygon: a face loop plus one vertex per clipping plane.
const CLIP_MAX: usize = 24;

/// Contact between convex polyhedra a (centre of mass `xa`, orientation `qa`, tables `a`)
/// and b, seen from a: `normal` points from b towards a.
///
/// **Axis.** The separating-axis test runs in a's body frame (b is brought there with one
/// rotation matrix; vertices are never transformed for the test, the axis is rotated
/// instead). Axes: the face normals of both bodies and those edge-pair cross products
/// that are faces of the Minkowski difference (the Gauss-map arc test of Gregorius, GDC
/// 2013), so that edge pairs cost a few dot products and no vertex projections. The first
/// axis with non-positive overlap returns `None`. The depth is the least overlap, i.e. the
/// exact penetration depth (minimum translation distance) of the pair. Edge pairs within
/// sin = 1e-5 of parallel are skipped: their Minkowski face is a sliver whose neighbours
/// are face axes, so this changes the depth by at most about 1e-5 times the edge length.
/// An edge axis is used only when it is shallower than the best face axis by more than
/// 0.1 % (`FACE_BIAS`), the usual bias that keeps resting face contacts on a face normal.
///
/// **Point.** The contact point is the volume centroid of the intersection a ∩ b, from
/// its boundary: each face of a clipped to b's half-spaces and each face of b clipped to
/// a's (Sutherland-Hodgman), summed as tetrahedra from a point of the region. Faces of
/// the two bodies that lie on one plane with the same orientation are counted once. When
/// the region is too thin for its volume to be resolved in Real (volume below about 1e-5
/// of `size * diameter^2`), the point blends continuously into the mean of the region's
/// boundary points.
///
/// **Continuity.** The depth is continuous in the configuration, except for jumps of at
/// most 0.1 % of the depth where the face bias hands over between a face and an edge axis,
/// and ~1e-5 of an edge length at the parallel-edge cut-off. The contact point does not
/// depend on the chosen axis, and the volume centroid moves continuously as long as the
/// region has resolvable volume (through vertex-face, edge-edge and face-face changes
/// alike); below that, the point-mean fallback can jump by up to the region's size.
/// The normal is piecewise constant per axis and switches discontinuously where two
/// axes have equal depth (e.g. a cube sliding over another's edge).
///
/// **Symmetry.** `contact_poly_poly(b, a)` gives the same depth and point up to rounding
/// and, away from equal-depth ties, the opposite normal; callers evaluate a pair in one
/// order and use [`Contact::flipped`] for the other body so forces are exactly opposite.
///
/// **Limits.** Clipped polygons hold at most 24 vertices (a face's loop plus one per
/// clipping plane; dodecahedra need 17); further vertices are dropped. Face straddling is
/// cached for the first 64 faces (beyond that it is recomputed). Table indices are
/// expected in range (validated on the host); an out-of-range index reads as vertex/face
/// 0, never panics.
#[inline(always)]
pub fn contact_poly_poly(xa: Vec3, qa: Quat, a: &PolyView, xb: Vec3, qb: Quat, b: &PolyView) -> Option<Contact> {
    let fr = Frame::new(xa, qa, xb, qb);
    // The loops below reuse the two axes that `facing_axes` tried.
    let FacingAxes { fa, first_a, fb, first_b } = facing_axes(a, b, &fr)?;
    let Frame { rot, t, ta } = fr;
    let tol = PLANE_TOL * (max_offset(a) + max_offset(b));

    // Face axes of a: overlap = w - min_b(n . x). Normal candidates point from b to a.
    let mut face_depth = Real::INFINITY;
    let mut face_n = Vec3::ZERO;
    let mut straddle_a = 0u64;
    for (f, pl) in a.faces.iter().enumerate() {
        let (depth, reach) = if f == fa { first_a } else { face_axis_a(pl, b, &rot, t) };
        if !(depth > 0.0) {
            return None;
        }
        if depth < face_depth {
            face_depth = depth;
            face_n = -Vec3::from4(*pl);
        }
        if reach > pl[3] - tol {
            straddle_a |= bit(f);
        }
    }
    // Face axes of b.
    let mut straddle_b = 0u64;
    for (g, pl) in b.faces.iter().enumerate() {
        let (m, depth, hi, w) = if g == fb { first_b } else { face_axis_b(pl, a, &rot, t) };
        if !(depth > 0.0) {
            return None;
        }
        if depth < face_depth {
            face_depth = depth;
            face_n = m;
        }
        if hi > w - tol {
            straddle_b |= bit(g);
        }
    }

    // Edge-edge axes, in b's frame (a's edge data is rotated once per edge of a).
    let mut edge_depth = Real::INFINITY;
    let mut edge_n = Vec3::ZERO;
    for e in a.edges {
        let (va, vb) = (vert(a, e[0]), vert(a, e[1]));
        let dir = rot.mul_t(vb - va);
        let mid = rot.mul_t((va + vb) * 0.5 - t);
        let u1 = rot.mul_t(face_normal(a, e[2]));
        let u2 = rot.mul_t(face_normal(a, e[3]));
        // u2 x u1 is parallel to -dir for a convex body with CCW loops; only signs matter.
        let bxa = -dir;
        let dir2 = dir.length_squared();
        for eb in b.edges {
            let (gl, gr) = (eb[2], eb[3]);
            let (wa, wb) = (vert(b, eb[0]), vert(b, eb[1]));
            let edir = wb - wa;
            // Arcs (u1, u2) and (-m_l, -m_r) on the Gauss map; (-m_r) x (-m_l) ~ -edir.
            let c = -face_normal(b, gl);
            let d = -face_normal(b, gr);
            let dxc = -edir;
            let cba = c.dot(bxa);
            let dba = d.dot(bxa);
            let adc = u1.dot(dxc);
            let bdc = u2.dot(dxc);
            if !(cba * dba < 0.0 && adc * bdc < 0.0 && cba * bdc > 0.0) {
                continue;
            }
            let mut n = dir.cross(edir);
            let len2 = n.length_squared();
            if !(len2 > PARALLEL_SIN2 * dir2 * edir.length_squared()) {
                continue;
            }
            n = n * (1.0 / sqrt(len2));
            if n.dot(mid - ta) < 0.0 {
                n = -n;
            }
            // Offset between the edges with its component along a's edge removed: the
            // computed n is least accurate along the edges when they are nearly parallel.
            let dm = mid - (wa + wb) * 0.5;
            let dm = dm - dir * (dm.dot(dir) / dir2);
            let depth = n.dot(dm);
            if !(depth > 0.0) {
                return None;
            }
            if depth < edge_depth {
                edge_depth = depth;
                edge_n = n;
            }
        }
    }
    let (depth, n_local) =
        if edge_depth < FACE_BIAS * face_depth { (edge_depth, -rot.mul(edge_n)) } else { (face_depth, face_n) };

    let p = intersection_centroid(a, b, &rot, t, tol, straddle_a, straddle_b);
    Some(Contact { normal: qa.rotate(n_local), depth, arm_i: qa.rotate(p), arm_j: qa.rotate(p - t) })
}

/// `true` when the two face axes that [`contact_poly_poly`] tries first (those of the
/// faces turned towards the other body) separate the pair: then it returns `None`, for a
/// fraction of its cost. Most listed pairs are apart and are caught here; the force stage
/// runs this screen first and the full test only on the rest (the GPU packs those densely
/// into the pair kernel's warps).
#[inline(always)]
pub fn poly_poly_apart(xa: Vec3, qa: Quat, a: &PolyView, xb: Vec3, qb: Quat, b: &PolyView) -> bool {
    facing_axes(a, b, &Frame::new(xa, qa, xb, qb)).is_none()
}

/// b seen from a's body frame.
struct Frame {
    /// b's frame -> a's frame: `x_a = rot * x_b + t`.
    rot: Mat3,
    t: Vec3,
    /// a's centre in b's frame.
    ta: Vec3,
}

impl Frame {
    #[inline(always)]
    fn new(xa: Vec3, qa: Quat, xb: Vec3, qb: Quat) -> Self {
        let qai = Quat { w: qa.w, x: -qa.x, y: -qa.y, z: -qa.z };
        let rot = Mat3::from_quat(qai * qb);
        let t = qai.rotate(xb - xa);
        let ta = -rot.mul_t(t);
        Frame { rot, t, ta }
    }
}

/// The face of each body turned most towards the other's centre, with its axis results
/// ([`face_axis_a`], [`face_axis_b`]).
struct FacingAxes {
    fa: usize,
    first_a: (Real, Real),
    fb: usize,
    first_b: (Vec3, Real, Real, Real),
}

/// Most listed pairs are apart, and the faces turned towards the other body separate them
/// first: those two axes, or `None` when one separates (or a body has no faces). The full
/// search returns `None` exactly when some axis separates, so trying these two early
/// changes no result.
#[inline(always)]
fn facing_axes(a: &PolyView, b: &PolyView, fr: &Frame) -> Option<FacingAxes> {
    let fa = facing(a, fr.t);
    let first_a = face_axis_a(a.faces.get(fa)?, b, &fr.rot, fr.t);
    if !(first_a.0 > 0.0) {
        return None;
    }
    let fb = facing(b, fr.ta);
    let first_b = face_axis_b(b.faces.get(fb)?, a, &fr.rot, fr.t);
    if !(first_b.1 > 0.0) {
        return None;
    }
    Some(FacingAxes { fa, first_a, fb, first_b })
}

/// The face of `p` whose normal points most along `d`: towards the other body's centre.
#[inline(always)]
fn facing(p: &PolyView, d: Vec3) -> usize {
    let mut best = (Real::NEG_INFINITY, 0);
    for (k, pl) in p.faces.iter().enumerate() {
        let s = Vec3::from4(*pl).dot(d);
        if s > best.0 {
            best = (s, k);
        }
    }
    best.1
}

/// Face axis `pl` of a (a's frame): the overlap `w - min_b(n . x)`, and how far b reaches
/// along the normal (`max_b(n . x)`).
#[inline(always)]
fn face_axis_a(pl: &[Real; 4], b: &PolyView, rot: &Mat3, t: Vec3) -> (Real, Real) {
    let n = Vec3::from4(*pl);
    let (lo, hi) = extent(b.verts, rot.mul_t(n));
    let off = n.dot(t);
    (pl[3] - (off + lo), off + hi)
}

/// Face axis `pl` of b, in a's frame: the normal, the overlap, how far a reaches along the
/// normal, and the face's offset.
#[inline(always)]
fn face_axis_b(pl: &[Real; 4], a: &PolyView, rot: &Mat3, t: Vec3) -> (Vec3, Real, Real, Real) {
    let m = rot.mul(Vec3::from4(*pl));
    let w = pl[3] + m.dot(t);
    let (lo, hi) = extent(a.verts, m);
    (m, w - lo, hi, w)
}

/// Volume centroid of a ∩ b in a's frame (see [`contact_poly_poly`]).
#[inline(always)]
fn intersection_centroid(a: &PolyView, b: &PolyView, rot: &Mat3, t: Vec3, tol: Real, sa: u64, sb: u64) -> Vec3 {
    let mut acc = Centroid::new();
    let mut p0 = [Vec3::ZERO; CLIP_MAX];
    let mut p1 = [Vec3::ZERO; CLIP_MAX];
    // Faces of b (of the first 64) found coplanar with a straddled face of a: that face
    // stands for both, and the second pass skips them.
    let mut shared_b = 0u64;
    // Faces of a clipped to b.
    for (f, pl) in a.faces.iter().enumerate() {
        if !straddled(sa, f) {
            continue;
        }
        let mut n = load_loop(a, f, &mut p0, |v| v);
        // a's face normal in b's frame: the parallel test needs no rotation per face of b.
        let nf_b = rot.mul_t(Vec3::from4(*pl));
        for (g, plb) in b.faces.iter().enumerate() {
            let ng = Vec3::from4(*plb);
            if ng.dot(nf_b) > 0.99 && coplanar(a, f, b, g, rot, t, tol) {
                shared_b |= bit(g);
                continue;
            }
            if n > 0 {
                let m = rot.mul(ng);
                n = clip(&mut p0, &mut p1, n, m, plb[3] + m.dot(t));
            }
        }
        acc.add(&p0, n);
    }
    // Faces of b clipped to a, except those already covered by a coplanar face of a. (A
    // face of a coplanar with one of b but not straddled, at the rounding edge of the
    // test, was not counted, and b's face is: either way the plane counts once.)
    for (g, plb) in b.faces.iter().enumerate() {
        if !straddled(sb, g) {
            continue;
        }
        let shared = if g < 64 {
            shared_b & bit(g) != 0
        } else {
            // The first pass's test, with the same expressions, so both passes agree.
            let ng = Vec3::from4(*plb);
            a.faces.iter().enumerate().any(|(f, pl)| {
                straddled(sa, f) && ng.dot(rot.mul_t(Vec3::from4(*pl))) > 0.99 && coplanar(a, f, b, g, rot, t, tol)
            })
        };
        if shared {
            continue;
        }
        let mut n = load_loop(b, g, &mut p0, |v| rot.mul(v) + t);
        for pl in a.faces {
            if n == 0 {
                break;
            }
            n = clip(&mut p0, &mut p1, n, Vec3::from4(*pl), pl[3]);
        }
        acc.add(&p0, n);
    }
    acc.point(t)
}

/// Running sums of the boundary polygons of a region, relative to its first point.
struct Centroid {
    r: Vec3,
    started: bool,
    vol6: Real,
    mom: Vec3,
    sum: Vec3,
    count: Real,
    lo: Vec3,
    hi: Vec3,
}

impl Centroid {
    #[inline(always)]
    fn new() -> Self {
        Centroid {
            r: Vec3::ZERO,
            started: false,
            vol6: 0.0,
            mom: Vec3::ZERO,
            sum: Vec3::ZERO,
            count: 0.0,
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
        }
    }

    /// Adds polygon `p[..n]` (counter-clockwise seen from outside the region).
    #[inline(always)]
    fn add(&mut self, p: &[Vec3; CLIP_MAX], n: usize) {
        let n = n.min(CLIP_MAX);
        if n == 0 {
            return;
        }
        if !self.started {
            self.started = true;
            self.r = p[0];
        }
        let a = p[0] - self.r;
        let mut prev = a;
        for (k, q) in p.iter().take(n).enumerate() {
            let c = *q - self.r;
            if k >= 2 {
                let v = a.dot(prev.cross(c));
                self.vol6 += v;
                self.mom += (a + prev + c) * v;
            }
            prev = c;
            self.sum += c;
            self.count += 1.0;
            self.lo = Vec3::new(self.lo.x.min(c.x), self.lo.y.min(c.y), self.lo.z.min(c.z));
            self.hi = Vec3::new(self.hi.x.max(c.x), self.hi.y.max(c.y), self.hi.z.max(c.z));
        }
    }

    /// The volume centroid, blended into the mean of the points for unresolvable volumes;
    /// `fallback` when nothing was found (an overlap at the rounding level).
    #[inline(always)]
    fn point(&self, fallback: Vec3) -> Vec3 {
        if !(self.count > 0.0) {
            return fallback * 0.5;
        }
        let mean = self.sum * (1.0 / self.count);
        let ext = self.hi - self.lo;
        // Points carry an absolute error of ~1e-7 of their coordinates (about the size of
        // the bodies, here r's magnitude plus the extent); the volume is trusted once it is
        // well above that error times the region's squared diameter.
        let size =
            ext.x.abs().max(ext.y.abs()).max(ext.z.abs()) + self.r.x.abs().max(self.r.y.abs()).max(self.r.z.abs());
        let thr = 1e-5 * size * ext.length_squared();
        let w = if self.vol6 > 0.0 && thr > 0.0 { (self.vol6 / thr).min(1.0) } else { 0.0 };
        // A denormal volume (a sliver of a region, at the first touch) makes 0.25 / vol6
        // infinite, and a zero moment component times it NaN; its weight is nil anyway.
        let centroid = self.mom * (0.25 / self.vol6);
        let rel = if w > 0.0 && centroid.is_finite() { mean + (centroid - mean) * w } else { mean };
        self.r + rel
    }
}

/// Loads face `f`'s loop of `p`, mapped by `map`, into `out`; returns the count.
#[inline(always)]
fn load_loop(p: &PolyView, f: usize, out: &mut [Vec3; CLIP_MAX], map: impl Fn(Vec3) -> Vec3) -> usize {
    let lp = face_loop(p, f);
    let mut n = 0;
    for (o, &v) in out.iter_mut().zip(lp.iter()) {
        *o = map(vert(p, v));
        n += 1;
    }
    n
}

/// Clips polygon `p0[..n]` to `m . x <= w` (result back in `p0`, `p1` is scratch).
#[inline(always)]
fn clip(p0: &mut [Vec3; CLIP_MAX], p1: &mut [Vec3; CLIP_MAX], n: usize, m: Vec3, w: Real) -> usize {
    let n = n.min(CLIP_MAX);
    if n == 0 || p0.iter().take(n).all(|q| m.dot(*q) <= w) {
        return n;
    }
    let mut k = 0;
    // 1 <= n <= CLIP_MAX here: the index is in bounds (and the check folds away).
    let mut prev = p0[n - 1];
    let mut dp = m.dot(prev) - w;
    for &cur in p0.iter().take(n) {
        let dc = m.dot(cur) - w;
        if (dc <= 0.0) != (dp <= 0.0) {
            // The signs differ, so dp - dc != 0.
            push(p1, &mut k, prev + (cur - prev) * (dp / (dp - dc)));
        }
        if dc <= 0.0 {
            push(p1, &mut k, cur);
        }
        prev = cur;
        dp = dc;
    }
    for (d, s) in p0.iter_mut().zip(p1.iter()).take(k) {
        *d = *s;
    }
    k
}

#[inline(always)]
fn push(buf: &mut [Vec3; CLIP_MAX], k: &mut usize, p: Vec3) {
    if let Some(slot) = buf.get_mut(*k) {
        *slot = p;
        *k += 1;
    }
}

/// `true` when face `f` of a and face `g` of b lie on one plane (within `tol`) with the
/// same orientation. Called with the same arguments from both clipping passes, so both
/// agree bit for bit.
#[inline(always)]
fn coplanar(a: &PolyView, f: usize, b: &PolyView, g: usize, rot: &Mat3, t: Vec3, tol: Real) -> bool {
    let (Some(pa), Some(pb)) = (a.faces.get(f), b.faces.get(g)) else {
        return false;
    };
    let n = Vec3::from4(*pa);
    let m = rot.mul(Vec3::from4(*pb));
    let w = pb[3] + m.dot(t);
    // a's plane in b's frame: n . (rot v + t) = (rot^T n) . v + n . t.
    let (n_b, w_b) = (rot.mul_t(n), pa[3] - n.dot(t));
    face_loop(a, f).iter().all(|&v| (m.dot(vert(a, v)) - w).abs() <= tol)
        && face_loop(b, g).iter().all(|&v| (n_b.dot(vert(b, v)) - w_b).abs() <= tol)
}

/// The faces on either side of edge (i, j) of a shape's tables (`face_loops` index
/// `loops`): `[face whose loop runs i -> j, face j -> i]`. Built once per shape into the
/// edge table ([`PolyView::edges`]).
pub fn edge_faces(face_loops: &[[u16; 2]], loops: &[u16], i: u16, j: u16) -> [u16; 2] {
    let mut out = [0u16; 2];
    for (f, &[s, n]) in face_loops.iter().enumerate() {
        let lp = loops.get(s as usize..s as usize + n as usize).unwrap_or(&[]);
        let Some(&last) = lp.last() else { continue };
        let mut prev = last;
        for &cur in lp {
            if prev == i && cur == j {
                out[0] = f as u16;
            } else if prev == j && cur == i {
                out[1] = f as u16;
            }
            prev = cur;
        }
    }
    out
}

/// Face `f`'s vertex loop (empty when out of range).
#[inline(always)]
pub(super) fn face_loop<'a>(p: &PolyView<'a>, f: usize) -> &'a [u16] {
    match p.face_loops.get(f) {
        Some(&[s, n]) => p.loops.get(s as usize..s as usize + n as usize).unwrap_or(&[]),
        None => &[],
    }
}

/// Vertex `i` (zero when out of range).
#[inline(always)]
pub(super) fn vert(p: &PolyView, i: u16) -> Vec3 {
    p.verts.get(i as usize).map_or(Vec3::ZERO, |v| Vec3::from4(*v))
}

#[inline(always)]
fn face_normal(p: &PolyView, f: u16) -> Vec3 {
    p.faces.get(f as usize).map_or(Vec3::ZERO, |v| Vec3::from4(*v))
}

/// Largest face offset: the body's size scale.
#[inline(always)]
fn max_offset(p: &PolyView) -> Real {
    p.faces.iter().fold(0.0 as Real, |m, f| m.max(f[3].abs()))
}

/// (min, max) of `d . v` over the vertices.
#[inline(always)]
fn extent(verts: &[[Real; 4]], d: Vec3) -> (Real, Real) {
    let mut lo = Real::INFINITY;
    let mut hi = Real::NEG_INFINITY;
    for v in verts {
        let s = d.dot(Vec3::from4(*v));
        lo = lo.min(s);
        hi = hi.max(s);
    }
    (lo, hi)
}

#[inline(always)]
fn bit(i: usize) -> u64 {
    if i < 64 {
        1u64 << i
    } else {
        0
    }
}

#[inline(always)]
fn straddled(mask: u64, i: usize) -> bool {
    i >= 64 || mask & (1u64 << i) != 0
}

/// A rotation matrix by rows.
struct Mat3 {
    r0: Vec3,
    r1: Vec3,
    r2: Vec3,
}

impl Mat3 {
    /// The matrix of unit quaternion `q` (`m.mul(v) == q.rotate(v)` up to rounding).
    #[inline(always)]
    fn from_quat(q: Quat) -> Mat3 {
        let (x2, y2, z2) = (q.x + q.x, q.y + q.y, q.z + q.z);
        let (xx, yy, zz) = (q.x * x2, q.y * y2, q.z * z2);
        let (xy, xz, yz) = (q.x * y2, q.x * z2, q.y * z2);
        let (wx, wy, wz) = (q.w * x2, q.w * y2, q.w * z2);
        Mat3 {
            r0: Vec3::new(1.0 - (yy + zz), xy - wz, xz + wy),
            r1: Vec3::new(xy + wz, 1.0 - (xx + zz), yz - wx),
            r2: Vec3::new(xz - wy, yz + wx, 1.0 - (xx + yy)),
        }
    }
    #[inline(always)]
    fn mul(&self, v: Vec3) -> Vec3 {
        Vec3::new(self.r0.dot(v), self.r1.dot(v), self.r2.dot(v))
    }
    /// Transpose times `v` (the inverse rotation).
    #[inline(always)]
    fn mul_t(&self, v: Vec3) -> Vec3 {
        self.r0 * v.x + self.r1 * v.y + self.r2 * v.z
    }
}


