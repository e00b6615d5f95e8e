// `!(x > 0.0)` is deliberate throughout: a NaN reads as "no contact".
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::Contact;
use core::mem::MaybeUninit;

use crate::lanes::{map_real, map_u64, map_vec3, Fold, Lanes, Least, Serial};
use crate::math::{sqrt, Quat, Real, Vec3};
use crate::params::PolyView;

/// Face axes win over an edge-edge axis unless the edge axis is shallower by more than
/// this factor (0.1 %): resting face contacts keep a face normal through rounding.
const FACE_BIAS: Real = 0.999;
/// Edge pairs with sin^2(angle) below this are skipped as parallel (sin < 1e-5).
const PARALLEL_SIN2: Real = 1e-10;
/// Distance tolerance for "a face lies on a plane", relative to the bodies' size.
const PLANE_TOL: Real = 1e-5;
/// Faces of b whose side of an edge plane of a is kept per edge of a ([`edge_axes`]).
const SIDE_CACHE: usize = 64;
/// Capacity of a clipped polygon: a face loop plus one vertex per clipping plane.
const CLIP_MAX: usize = 24;

/// Contact between convex polyhedra a (centre of mass `xa`, orientation `qa`, tables `a`)
/// and b, seen from a: `normal` points from b towards a.
///
/// **Axis.** The separating-axis test runs in a's body frame (b is brought there with one
/// rotation matrix; vertices are never transformed for the test, the axis is rotated
/// instead). Axes: the face normals of both bodies and those edge-pair cross products
/// that are faces of the Minkowski difference (the Gauss-map arc test of Gregorius, GDC
/// 2013), so that edge pairs cost a few dot products and no vertex projections. An axis
/// with non-positive overlap returns `None`. The depth is the least overlap, i.e. the
/// exact penetration depth (minimum translation distance) of the pair. Edge pairs within
/// sin = 1e-5 of parallel are skipped: their Minkowski face is a sliver whose neighbours
/// are face axes, so this changes the depth by at most about 1e-5 times the edge length.
/// An edge axis is used only when it is shallower than the best face axis by more than
/// 0.1 % (`FACE_BIAS`), the usual bias that keeps resting face contacts on a face normal.
///
/// **Point.** The contact point is the volume centroid of the intersection a ∩ b, from
/// its boundary: each face of a clipped to b's half-spaces and each face of b clipped to
/// a's (Sutherland-Hodgman), summed as tetrahedra from the point of the line of centres
/// where the bodies' inscribed sizes meet (near the region, and known before it). Faces of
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
/// **Lanes.** The axes and the faces to clip are items folded over [`Lanes`]
/// ([`contact_poly_poly_lanes`]): a GPU tile shares a pair, and one thread ([`Serial`])
/// plays the same lanes in turn, with the same order of every sum.
///
/// **Symmetry.** `contact_poly_poly(b, a)` gives the same depth and point up to rounding
/// and, away from equal-depth ties, the opposite normal; callers evaluate a pair in one
/// order and use [`Contact::flipped`] for the other body so forces are exactly opposite.
///
/// **Limits.** Clipped polygons hold at most 24 vertices (a face's loop plus one per
/// clipping plane; dodecahedra need 17); further vertices are dropped. Face straddling is
/// cached for the first 64 faces (beyond those every face is clipped). Table indices are
/// expected in range (validated on the host); an out-of-range index reads as vertex/face
/// 0, never panics.
#[inline(always)]
pub fn contact_poly_poly(xa: Vec3, qa: Quat, a: &PolyView, xb: Vec3, qb: Quat, b: &PolyView) -> Option<Contact> {
    // Most pairs that reach here alone are apart, and the facing axes tell that early;
    // the full search finds the same axes, so the result is the same either way.
    if poly_poly_apart(xa, qa, a, xb, qb, b) {
        return None;
    }
    contact_poly_poly_lanes(&Serial, xa, qa, a, xb, qb, b)
}

/// [`contact_poly_poly`] with its axes and faces spread over `lanes` (a GPU tile, or
/// [`Serial`]): the same bits on every [`Lanes`], every lane gets the contact.
#[inline(always)]
pub fn contact_poly_poly_lanes<L: Lanes>(
    lanes: &L,
    xa: Vec3,
    qa: Quat,
    a: &PolyView,
    xb: Vec3,
    qb: Quat,
    b: &PolyView,
) -> Option<Contact> {
    let Frame { rot, t, ta } = Frame::new(xa, qa, xb, qb);
    let tol = PLANE_TOL * (max_offset(a) + max_offset(b));
    let (na, nb) = (a.faces.len(), b.faces.len());
    if na == 0 || nb == 0 {
        return None;
    }

    // Face axes, a's then b's (index na + g): the least overlap, and which faces the
    // other body reaches across (those are clipped below).
    let faces = lanes.fold(na + nb, |k| face_axis(k, a, b, &rot, t, tol));
    if faces.axis.done() {
        return None;
    }
    let face_depth = faces.axis.value;
    let f = faces.axis.index as usize;
    let face_n = if f < na { -face_normal(a, f as u16) } else { rot.mul(face_normal(b, (f - na) as u16)) };

    // Edge-edge axes, a lane per edge of a (index e * edges of b + edge of b).
    let edges = lanes.fold(a.edges.len(), |e| edge_axes(e, a, b, &rot, t, ta));
    if edges.axis.done() {
        return None;
    }
    let (depth, n_local) = if edges.axis.value < FACE_BIAS * face_depth {
        (edges.axis.value, -rot.mul(edges.normal))
    } else {
        (face_depth, face_n)
    };

    // The region's boundary, a face of either body per item.
    let region = lanes.fold(na + nb, |k| clipped_face(k, a, b, &rot, t, tol, (faces.straddle_a, faces.straddle_b)));
    let p = region.point(t * 0.5);
    Some(Contact { normal: qa.rotate(n_local), depth, arm_i: qa.rotate(p), arm_j: qa.rotate(p - t) })
}

/// The face axes' fold: the least overlap and the faces each body straddles.
#[derive(Clone, Copy)]
struct FaceAxes {
    axis: Least,
    /// Faces of a (of the first 64) that b reaches across.
    straddle_a: u64,
    /// Faces of b that a reaches across.
    straddle_b: u64,
}

impl Fold for FaceAxes {
    const EMPTY: FaceAxes = FaceAxes { axis: Least::EMPTY, straddle_a: 0, straddle_b: 0 };

    #[inline(always)]
    fn join(self, o: FaceAxes) -> FaceAxes {
        FaceAxes {
            axis: self.axis.join(o.axis),
            straddle_a: self.straddle_a | o.straddle_a,
            straddle_b: self.straddle_b | o.straddle_b,
        }
    }

    #[inline(always)]
    fn done(&self) -> bool {
        self.axis.done()
    }

    #[inline(always)]
    fn map_words(self, f: &mut impl FnMut(u32) -> u32) -> FaceAxes {
        FaceAxes {
            axis: self.axis.map_words(f),
            straddle_a: map_u64(self.straddle_a, f),
            straddle_b: map_u64(self.straddle_b, f),
        }
    }
}

/// Face axis `k`: face k of a (overlap `w - min_b(n . x)`), or face `k - faces of a` of b.
/// Normal candidates point from b to a.
#[inline(always)]
fn face_axis(k: usize, a: &PolyView, b: &PolyView, rot: &Mat3, t: Vec3, tol: Real) -> FaceAxes {
    if let Some(pl) = a.faces.get(k) {
        let (depth, reach) = face_axis_a(pl, b, rot, t);
        let straddle_a = if reach > pl[3] - tol { bit(k) } else { 0 };
        return FaceAxes { axis: Least::of(depth, k), straddle_a, straddle_b: 0 };
    }
    let g = k - a.faces.len();
    let Some(pl) = b.faces.get(g) else { return FaceAxes::EMPTY };
    let (_, depth, hi, w) = face_axis_b(pl, a, rot, t);
    let straddle_b = if hi > w - tol { bit(g) } else { 0 };
    FaceAxes { axis: Least::of(depth, k), straddle_a: 0, straddle_b }
}

/// The edge-edge axes' fold: the least overlap and its normal (b's frame).
#[derive(Clone, Copy)]
struct EdgeAxes {
    axis: Least,
    normal: Vec3,
}

impl Fold for EdgeAxes {
    const EMPTY: EdgeAxes = EdgeAxes { axis: Least::EMPTY, normal: Vec3::ZERO };

    #[inline(always)]
    fn join(self, o: EdgeAxes) -> EdgeAxes {
        let axis = self.axis.join(o.axis);
        EdgeAxes { axis, normal: if axis.index == self.axis.index { self.normal } else { o.normal } }
    }

    #[inline(always)]
    fn done(&self) -> bool {
        self.axis.done()
    }

    #[inline(always)]
    fn map_words(self, f: &mut impl FnMut(u32) -> u32) -> EdgeAxes {
        EdgeAxes { axis: self.axis.map_words(f), normal: map_vec3(self.normal, f) }
    }
}

/// The axes of edge `e` of a with every edge of b, in b's frame (a's edge data is rotated
/// once): those cross products that are faces of the Minkowski difference.
#[inline(always)]
fn edge_axes(e: usize, a: &PolyView, b: &PolyView, rot: &Mat3, t: Vec3, ta: Vec3) -> EdgeAxes {
    let Some(ea) = a.edges.get(e) else { return EdgeAxes::EMPTY };
    let (va, vb) = (vert(a, ea[0]), vert(a, ea[1]));
    let dir = rot.mul_t(vb - va);
    let mid = rot.mul_t((va + vb) * 0.5 - t);
    let u1 = rot.mul_t(face_normal(a, ea[2]));
    let u2 = rot.mul_t(face_normal(a, ea[3]));
    let dir2 = dir.length_squared();
    // Arcs (u1, u2) and (-m_l, -m_r) on the Gauss map, where u2 x u1 ~ -dir (a convex
    // body with CCW loops; only signs matter) and (-m_r) x (-m_l) ~ -edir. The first
    // test, on which side of the plane normal to a's edge b's face normals lie
    // ((-m) . (-dir) = m . dir), is one dot product per face of b, shared by its edges.
    // Not zeroed: only the entries of b's faces are written, and only those are read.
    let mut side = [MaybeUninit::<Real>::uninit(); SIDE_CACHE];
    for (s, pl) in side.iter_mut().zip(b.faces) {
        s.write(Vec3::from4(*pl).dot(dir));
    }
    let cached = b.faces.len().min(SIDE_CACHE);
    let side_of = |g: u16| match side.get(g as usize) {
        // SAFETY: the entries below `cached` were written above.
        Some(s) if (g as usize) < cached => unsafe { s.assume_init() },
        _ => face_normal(b, g).dot(dir),
    };
    let mut best = EdgeAxes::EMPTY;
    for (j, eb) in b.edges.iter().enumerate() {
        let cba = side_of(eb[2]);
        if !(cba * side_of(eb[3]) < 0.0) {
            continue;
        }
        let (wa, wb) = (vert(b, eb[0]), vert(b, eb[1]));
        let edir = wb - wa;
        let dxc = -edir;
        let adc = u1.dot(dxc);
        let bdc = u2.dot(dxc);
        if !(adc * bdc < 0.0 && cba * bdc > 0.0) {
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
        let axis = Least::of(n.dot(dm), e * b.edges.len() + j);
        if axis.done() {
            return EdgeAxes { axis, normal: n };
        }
        // Indices rise along the loop: the first strict minimum is the fold's.
        if axis.value < best.axis.value {
            best = EdgeAxes { axis, normal: n };
        }
    }
    best
}

/// `true` when the two face axes that [`contact_poly_poly`] tries first (those of the
/// faces turned towards the other body) separate the pair: then it returns `None`, for a
/// fraction of its cost. Most listed pairs are apart and are caught here; the force stage
/// runs this screen first and the full test only on the rest (the GPU packs those densely
/// into the pair kernel's warps).
#[inline(always)]
pub fn poly_poly_apart(xa: Vec3, qa: Quat, a: &PolyView, xb: Vec3, qb: Quat, b: &PolyView) -> bool {
    facing_apart(a, b, &Frame::new(xa, qa, xb, qb))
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

/// Most listed pairs are apart, and the faces turned towards the other body separate them
/// first: `true` when one of those two axes separates (or a body has no faces). The full
/// search returns `None` exactly when some axis separates, so trying these two early
/// changes no result.
#[inline(always)]
fn facing_apart(a: &PolyView, b: &PolyView, fr: &Frame) -> bool {
    let (Some(pa), Some(pb)) = (a.faces.get(facing(a, fr.t)), b.faces.get(facing(b, fr.ta))) else { return true };
    !(face_axis_a(pa, b, &fr.rot, fr.t).0 > 0.0) || !(face_axis_b(pb, a, &fr.rot, fr.t).1 > 0.0)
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

/// Item `k` of the boundary of a ∩ b (a's frame): face k of a clipped to b's half-spaces,
/// or face `k - faces of a` of b clipped to a's, as a [`Region`]. Faces that the
/// other body does not reach across (`straddle`) add nothing. Faces of the two bodies that
/// lie on one plane with the same orientation are counted once, as a's: b's face is
/// skipped, and a's face is not clipped by it.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn clipped_face(k: usize, a: &PolyView, b: &PolyView, rot: &Mat3, t: Vec3, tol: Real, (sa, sb): (u64, u64)) -> Region {
    let mut p0 = [Vec3::ZERO; CLIP_MAX];
    let mut p1 = [Vec3::ZERO; CLIP_MAX];
    let mut region = Region::EMPTY;
    if let Some(pl) = a.faces.get(k) {
        if !straddled(sa, k) {
            return region;
        }
        let mut n = load_loop(a, k, &mut p0, |v| v);
        let nf = Vec3::from4(*pl);
        for (g, plb) in b.faces.iter().enumerate() {
            if n == 0 {
                break;
            }
            // b's face normal in a's frame, for the parallel test and the clip alike.
            let m = rot.mul(Vec3::from4(*plb));
            if m.dot(nf) > 0.99 && coplanar(a, k, b, g, rot, t, tol) {
                continue;
            }
            n = clip(&mut p0, &mut p1, n, m, plb[3] + m.dot(t));
        }
        region.add(&p0, n, k);
        return region;
    }
    let g = k - a.faces.len();
    let Some(plb) = b.faces.get(g) else { return region };
    if !straddled(sb, g) {
        return region;
    }
    // The test above, with the same expressions, so that both sides agree.
    let m = rot.mul(Vec3::from4(*plb));
    let shared = a
        .faces
        .iter()
        .enumerate()
        .any(|(f, pl)| straddled(sa, f) && m.dot(Vec3::from4(*pl)) > 0.99 && coplanar(a, f, b, g, rot, t, tol));
    if shared {
        return region;
    }
    let mut n = load_loop(b, g, &mut p0, |v| rot.mul(v) + t);
    for pl in a.faces {
        if n == 0 {
            break;
        }
        n = clip(&mut p0, &mut p1, n, Vec3::from4(*pl), pl[3]);
    }
    region.add(&p0, n, k);
    region
}

/// Sums over boundary polygons of a region about its origin `o`, the first point of its
/// first polygon (item `first`): six times the volume, the first moment, and the points'
/// sum, count and bounds; with the area vectors' sum `s` and the moments `q` of the area
/// vectors, which move the sums to another origin exactly. Two regions join at the origin
/// of the lower item, so that a fold's origin is that of its first non-empty polygon, as
/// in one pass over the faces: a point of the region, about which the tetrahedra are small
/// and a clipped vertex computed twice, a little differently, in the two passes opens no
/// gap whose volume counts.
#[derive(Clone, Copy)]
struct Region {
    first: u32,
    o: Vec3,
    vol6: Real,
    mom: Vec3,
    s: Vec3,
    /// Rows of the sum of (a + b + c) s^T over the tetrahedra.
    q: [Vec3; 3],
    sum: Vec3,
    count: Real,
    lo: Vec3,
    hi: Vec3,
}

impl Fold for Region {
    const EMPTY: Region = Region {
        first: u32::MAX,
        o: Vec3::ZERO,
        vol6: 0.0,
        mom: Vec3::ZERO,
        s: Vec3::ZERO,
        q: [Vec3::ZERO; 3],
        sum: Vec3::ZERO,
        count: 0.0,
        lo: Vec3 { x: Real::INFINITY, y: Real::INFINITY, z: Real::INFINITY },
        hi: Vec3 { x: Real::NEG_INFINITY, y: Real::NEG_INFINITY, z: Real::NEG_INFINITY },
    };

    #[inline(always)]
    fn join(self, other: Region) -> Region {
        let (base, o) = if self.first <= other.first { (self, other) } else { (other, self) };
        if o.first == u32::MAX {
            return base;
        }
        // o's sums about base's origin: d = base.o - o.o.
        let d = base.o - o.o;
        let ds = d.dot(o.s);
        let qd = Vec3::new(o.q[0].dot(d), o.q[1].dot(d), o.q[2].dot(d));
        Region {
            first: base.first,
            o: base.o,
            vol6: base.vol6 + (o.vol6 - ds),
            mom: base.mom + (o.mom - qd - d * (3.0 * o.vol6) + d * (3.0 * ds)),
            s: base.s + o.s,
            q: [
                base.q[0] + (o.q[0] - o.s * (3.0 * d.x)),
                base.q[1] + (o.q[1] - o.s * (3.0 * d.y)),
                base.q[2] + (o.q[2] - o.s * (3.0 * d.z)),
            ],
            sum: base.sum + (o.sum - d * o.count),
            count: base.count + o.count,
            lo: min3(base.lo, o.lo - d),
            hi: max3(base.hi, o.hi - d),
        }
    }

    #[inline(always)]
    fn map_words(self, f: &mut impl FnMut(u32) -> u32) -> Region {
        Region {
            first: f(self.first),
            o: map_vec3(self.o, f),
            vol6: map_real(self.vol6, f),
            mom: map_vec3(self.mom, f),
            s: map_vec3(self.s, f),
            q: [map_vec3(self.q[0], f), map_vec3(self.q[1], f), map_vec3(self.q[2], f)],
            sum: map_vec3(self.sum, f),
            count: map_real(self.count, f),
            lo: map_vec3(self.lo, f),
            hi: map_vec3(self.hi, f),
        }
    }
}

impl Region {
    /// Adds polygon `p[..n]` (counter-clockwise seen from outside the region) of item `k`.
    #[inline(always)]
    fn add(&mut self, p: &[Vec3; CLIP_MAX], n: usize, k: usize) {
        let n = n.min(CLIP_MAX);
        if n == 0 {
            return;
        }
        if self.first == u32::MAX {
            self.first = k as u32;
            self.o = p[0];
        }
        // The tetrahedra (o, p0, p[j-1], p[j]) from the polygon's own edges.
        let a = p[0] - self.o;
        let a3 = a * 3.0;
        let mut prev = Vec3::ZERO;
        for (j, q) in p.iter().take(n).enumerate() {
            let e = *q - p[0];
            if j >= 2 {
                let s = prev.cross(e);
                let v = a.dot(s);
                let sigma = a3 + prev + e;
                self.vol6 += v;
                self.mom += sigma * v;
                self.s += s;
                self.q[0] += s * sigma.x;
                self.q[1] += s * sigma.y;
                self.q[2] += s * sigma.z;
            }
            prev = e;
            let c = *q - self.o;
            self.sum += c;
            self.count += 1.0;
            self.lo = min3(self.lo, c);
            self.hi = max3(self.hi, c);
        }
    }

    /// The volume centroid, blended into the mean of the points for unresolvable volumes;
    /// `fallback` when nothing was found (an overlap at the rounding level).
    #[inline(always)]
    fn point(&self, fallback: Vec3) -> Vec3 {
        if !(self.count > 0.0) {
            return fallback;
        }
        let mean = self.sum * (1.0 / self.count);
        let ext = self.hi - self.lo;
        // Points carry an absolute error of ~1e-7 of their coordinates (about the size of
        // the bodies, here the origin's magnitude plus the extent); the volume is trusted
        // once it is well above that error times the region's squared diameter.
        let r = self.o;
        let size = ext.x.abs().max(ext.y.abs()).max(ext.z.abs()) + r.x.abs().max(r.y.abs()).max(r.z.abs());
        let thr = 1e-5 * size * ext.length_squared();
        let w = if self.vol6 > 0.0 && thr > 0.0 { (self.vol6 / thr).min(1.0) } else { 0.0 };
        // A denormal volume (a sliver of a region, at the first touch) makes 0.25 / vol6
        // infinite, and a zero moment component times it NaN; its weight is nil anyway.
        let centroid = self.mom * (0.25 / self.vol6);
        let rel = if w > 0.0 && centroid.is_finite() { mean + (centroid - mean) * w } else { mean };
        r + rel
    }
}

#[inline(always)]
fn min3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(a.x.min(b.x), a.y.min(b.y), a.z.min(b.z))
}

#[inline(always)]
fn max3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(a.x.max(b.x), a.y.max(b.y), a.z.max(b.z))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::tests::EmulatedTile;
    use crate::math::consts::{FRAC_PI_4, SQRT_2};
    use crate::narrow_phase::test_shapes::{axis_angle, dist, reference_centroid, reference_depth, Rng, Shape};

    const I: Quat = Quat::IDENTITY;

    fn contact(xa: Vec3, qa: Quat, a: &Shape, xb: Vec3, qb: Quat, b: &Shape) -> Option<Contact> {
        contact_poly_poly(xa, qa, &a.view(), xb, qb, &b.view())
    }

    fn near(a: Vec3, b: Vec3, tol: Real) -> bool {
        (a - b).length() <= tol
    }

    /// Asserts normal, depth and contact point (world) within `tol`.
    #[track_caller]
    fn check(c: Option<Contact>, xa: Vec3, xb: Vec3, normal: Vec3, depth: Real, point: Vec3, tol: Real) {
        let c = c.expect("contact expected");
        assert!(near(c.normal, normal, tol), "normal {:?} expected {normal:?}", c.normal);
        assert!((c.depth - depth).abs() <= tol, "depth {} expected {depth}", c.depth);
        assert!(near(xa + c.arm_i, point, tol), "point {:?} expected {point:?}", xa + c.arm_i);
        assert!(near(xb + c.arm_j, point, tol), "point from b {:?} expected {point:?}", xb + c.arm_j);
    }

    /// Rotation taking cube corner (-1, -1, -1) straight down, then `phi` about z.
    fn corner_down(phi: Real) -> Quat {
        let align = axis_angle([1.0, -1.0, 0.0], (1.0 as Real / (3.0 as Real).sqrt()).acos());
        axis_angle([0.0, 0.0, 1.0], phi) * align
    }

    #[test]
    fn vertex_face_cube_corner_into_face() {
        // The corner of a, pointing down, 0.01 below b's top face: a triangular pyramid of
        // height 0.01 whose axis is vertical, centroid 3/4 of the way from the apex.
        let cube = Shape::cube(1.0);
        let qa = corner_down(0.3);
        let lowest = qa.rotate(Vec3::new(-1.0, -1.0, -1.0));
        assert!(lowest.x.abs() < 1e-6 && lowest.y.abs() < 1e-6);
        let xa = Vec3::new(0.2, 0.1, 1.0 - lowest.z - 0.01);
        let p = Vec3::new(0.2, 0.1, 0.99 + 0.75 * 0.01);
        check(contact(xa, qa, &cube, Vec3::ZERO, I, &cube), xa, Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), 0.01, p, 1e-4);
    }

    #[test]
    fn edge_edge_crossed_cubes() {
        // a: 45 deg about x (lowest edge along x), b: 45 deg about y (highest edge along y),
        // edges 0.01 into each other. Region: |y| <= z - z0, |x| <= z1 - z, symmetric about
        // its mid-height.
        let cube = Shape::cube(1.0);
        let qa = axis_angle([1.0, 0.0, 0.0], FRAC_PI_4);
        let qb = axis_angle([0.0, 1.0, 0.0], FRAC_PI_4);
        let xa = Vec3::new(0.0, 0.0, 2.0 * SQRT_2 - 0.01);
        let p = Vec3::new(0.0, 0.0, SQRT_2 - 0.005);
        check(contact(xa, qa, &cube, Vec3::ZERO, qb, &cube), xa, Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), 0.01, p, 1e-4);
        // 0.01 apart: only the edge-edge axis (z) separates them.
        let xa = Vec3::new(0.0, 0.0, 2.0 * SQRT_2 + 0.01);
        assert!(contact(xa, qa, &cube, Vec3::ZERO, qb, &cube).is_none());
        assert!(reference_depth(xa, qa, &cube, Vec3::ZERO, qb, &cube).is_none());
    }

    #[test]
    fn face_face_offset_cubes() {
        // Overlap patch x in [-0.5, 1], y in [-0.7, 1], slab z in [0.98, 1].
        let cube = Shape::cube(1.0);
        let xa = Vec3::new(0.5, 0.3, 1.98);
        let p = Vec3::new(0.25, 0.15, 0.99);
        check(contact(xa, I, &cube, Vec3::ZERO, I, &cube), xa, Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), 0.02, p, 1e-4);
    }

    #[test]
    fn face_face_with_coplanar_side_faces() {
        // Side faces of a and b on the same planes: counted once.
        let cube = Shape::cube(1.0);
        let xa = Vec3::new(0.0, 0.0, 1.98);
        let up = Vec3::new(0.0, 0.0, 1.0);
        check(contact(xa, I, &cube, Vec3::ZERO, I, &cube), xa, Vec3::ZERO, up, 0.02, Vec3::new(0.0, 0.0, 0.99), 1e-4);
        // A box flush with b's +y face, overlapping x in [0, 1], y in [0, 1].
        let bx = Shape::cuboid([1.0, 0.5, 1.0]);
        let xa = Vec3::new(1.0, 0.5, 1.98);
        check(contact(xa, I, &bx, Vec3::ZERO, I, &cube), xa, Vec3::ZERO, up, 0.02, Vec3::new(0.5, 0.5, 0.99), 1e-4);
    }

    #[test]
    fn parallel_edges_edge_on_edge() {
        // Both 45 deg about x: a's lowest edge lies on b's highest edge, both along x, 0.01
        // into each other. Region: a square prism of diagonal 0.01 (side 0.01 / sqrt 2), x in
        // [-0.5, 1]. The two face normals (0, +-1, 1) / sqrt 2 tie.
        let cube = Shape::cube(1.0);
        let q = axis_angle([1.0, 0.0, 0.0], FRAC_PI_4);
        let xa = Vec3::new(0.5, 0.0, 2.0 * SQRT_2 - 0.01);
        let c = contact(xa, q, &cube, Vec3::ZERO, q, &cube).expect("contact");
        let h = 0.01 / SQRT_2;
        assert!((c.depth - h).abs() < 1e-5, "{c:?}");
        assert!((c.normal.y.abs() - h / 0.01).abs() < 1e-4 && (c.normal.z - h / 0.01).abs() < 1e-4, "{c:?}");
        assert!(near(xa + c.arm_i, Vec3::new(0.25, 0.0, SQRT_2 - 0.005), 1e-4), "{c:?}");
    }

    #[test]
    fn vertex_exactly_on_edge() {
        // a's corner, pointing down, placed on b's top edge (x = 1, z = 1) and pushed 0.01
        // down: the corner lies on b's side plane x = 1. One edge of the corner's pyramid
        // points along -x (its horizontal projection); the cut x <= 1 through the pyramid's
        // axis keeps a triangle of area ~ z'^2 whose centroid sits sqrt(2) z' / 3 towards -x
        // at height z' above the apex, so the region's centroid is
        // (1 - sqrt(2) d / 4, 0, 1 - d + 3 d / 4). The least overlap is the axis of that edge
        // crossed with b's edge, n = (1/sqrt 3, 0, sqrt(2/3)), depth sqrt(2/3) d.
        let cube = Shape::cube(1.0);
        let q0 = corner_down(0.0);
        let e = q0.rotate(Vec3::new(2.0, 0.0, 0.0));
        let qa = corner_down(crate::math::consts::PI - e.y.atan2(e.x));
        let e = qa.rotate(Vec3::new(2.0, 0.0, 0.0));
        assert!(e.y.abs() < 1e-6 && e.x < 0.0);
        let d = 0.01;
        let corner = qa.rotate(Vec3::new(-1.0, -1.0, -1.0));
        let xa = Vec3::new(1.0, 0.0, 1.0 - d) - corner;
        let p = Vec3::new(1.0 - SQRT_2 * d / 4.0, 0.0, 1.0 - d / 4.0);
        let n = Vec3::new(1.0 / (3.0 as Real).sqrt(), 0.0, (2.0 as Real / 3.0).sqrt());
        let c = contact(xa, qa, &cube, Vec3::ZERO, I, &cube);
        check(c, xa, Vec3::ZERO, n, (2.0 as Real / 3.0).sqrt() * d, p, 1e-4);
        let r = reference_depth(xa, qa, &cube, Vec3::ZERO, I, &cube).expect("reference contact");
        assert!((c.expect("contact").depth as f64 - r).abs() < 1e-5);
    }

    #[test]
    fn separated_with_overlapping_bounding_spheres() {
        let cube = Shape::cube(1.0);
        // Centres 2.97 apart (< 2 sqrt 3), a gap of 0.1 along x and y.
        assert!(contact(Vec3::new(2.1, 2.1, 0.0), I, &cube, Vec3::ZERO, I, &cube).is_none());
        // A tetrahedron's face towards a cube's corner region, clear of it.
        let tet = Shape::tetra(1.0);
        let q = corner_down(0.7);
        assert!(contact(Vec3::new(1.9, 1.9, 1.9), q, &cube, Vec3::ZERO, I, &tet).is_none());
        assert!(reference_depth(Vec3::new(1.9, 1.9, 1.9), q, &cube, Vec3::ZERO, I, &tet).is_none());
    }

    fn random_pair(rng: &mut Rng, reach: Real) -> (Vec3, Quat, Vec3, Quat) {
        let xa = Vec3::new(rng.range(-reach, reach), rng.range(-reach, reach), rng.range(-reach, reach));
        (xa, rng.quat(), Vec3::new(0.1, -0.2, 0.05), rng.quat())
    }

    #[test]
    fn random_pairs_match_brute_force_and_are_symmetric() {
        // Depth vs a brute-force SAT over all axes (f64): 2e-5 (+ 0.1 % above it: bias). Point vs a sampled volume
        // centroid (80^3 grid over the bounding-box overlap): 0.02 (1 % of the cube edge).
        // Swapping a and b: depth 2e-5, normal opposite 1e-4, point 1e-4.
        let shapes = [Shape::cube(1.0), Shape::tetra(0.9), Shape::cuboid([1.2, 0.5, 0.8])];
        let mut rng = Rng(0x1234_5678_9abc_def1);
        let (mut n_contact, mut n_sampled, mut worst_p) = (0, 0, 0.0f64);
        for k in 0..600 {
            let (a, b) = (&shapes[k % 3], &shapes[(k / 3) % 3]);
            let (xa, qa, xb, qb) = random_pair(&mut rng, 2.2);
            let c = contact(xa, qa, a, xb, qb, b);
            let r = reference_depth(xa, qa, a, xb, qb, b);
            match (c, r) {
                (None, None) => continue,
                (Some(c), Some(r)) => {
                    n_contact += 1;
                    // The face bias may keep a face axis up to 0.1 % deeper than the least.
                    let d = c.depth as f64 - r;
                    assert!(d > -2e-5 && d < 2e-5 + 1e-3 * r, "case {k}: depth {} reference {r}", c.depth);
                    let s = contact(xb, qb, b, xa, qa, a).expect("swapped contact");
                    assert!((s.depth - c.depth).abs() < 2e-5, "case {k}");
                    assert!(near(s.normal, -c.normal, 1e-4), "case {k}: {c:?} {s:?}");
                    assert!(near(xb + s.arm_i, xa + c.arm_i, 1e-4), "case {k}: {c:?} {s:?}");
                    if r > 0.15 && n_sampled < 40 {
                        n_sampled += 1;
                        let p = reference_centroid(xa, qa, a, xb, qb, b, 80).expect("samples");
                        let e = dist(xa + c.arm_i, p);
                        worst_p = worst_p.max(e);
                        assert!(e < 0.02, "case {k}: point {:?} sampled {p:?}", xa + c.arm_i);
                    }
                }
                (c, r) => {
                    // Only at grazing contact may the two disagree.
                    let d = c.map_or(0.0, |c| c.depth as f64).max(r.unwrap_or(0.0));
                    assert!(d < 1e-5, "case {k}: {c:?} vs {r:?}");
                }
            }
        }
        assert!(n_contact > 100 && n_sampled >= 20, "{n_contact} contacts, {n_sampled} sampled");
        std::println!("{n_contact} contacts, worst point error {worst_p:.4} over {n_sampled} sampled");
    }

    #[test]
    fn the_screen_rejects_only_pairs_without_contact_and_most_of_those() {
        // `poly_poly_apart` is what the GPU's screen kernel trusts: never true for a pair
        // in contact. Of random pairs apart, it should catch most (it tries the two axes
        // that usually separate); the rest go on to the full test.
        let shapes = [Shape::cube(1.0), Shape::tetra(0.9), Shape::cuboid([1.2, 0.5, 0.8])];
        let mut rng = Rng(0x0bad_cafe_1234_5678);
        let (mut apart, mut caught) = (0, 0);
        for k in 0..3000 {
            let (a, b) = (&shapes[k % 3], &shapes[(k / 3) % 3]);
            let (xa, qa, xb, qb) = random_pair(&mut rng, 2.2);
            let screened = poly_poly_apart(xa, qa, &a.view(), xb, qb, &b.view());
            match contact(xa, qa, a, xb, qb, b) {
                Some(c) => assert!(!screened, "case {k}: screened out a contact {c:?}"),
                None => {
                    apart += 1;
                    caught += screened as usize;
                }
            }
        }
        assert!(apart > 1000 && caught * 10 > apart * 8, "{caught} of {apart} pairs apart screened out");
    }

    /// Runs `pose(s)` for s in 0..=steps against b at rest and asserts, over consecutive
    /// steps that both touch, |change of depth| <= `dd` + 0.1 % of the depth (face bias) +
    /// 1e-5. Returns (max depth change, max point change where both depths are >= 0.01,
    /// max point change anywhere, number of steps compared).
    fn sweep(
        a: &Shape,
        b: &Shape,
        steps: usize,
        pose: impl Fn(Real) -> (Vec3, Quat),
        dd: Real,
    ) -> (Real, Real, Real, usize) {
        let mut prev: Option<(Contact, Vec3)> = None;
        let (mut md, mut mp, mut mp_all, mut n) = (0.0 as Real, 0.0 as Real, 0.0 as Real, 0);
        for s in 0..=steps {
            let (xa, qa) = pose(s as Real / steps as Real);
            let c = contact(xa, qa, a, Vec3::ZERO, I, b);
            if let (Some(c), Some((p, pp))) = (c, prev) {
                let d = (c.depth - p.depth).abs();
                assert!(d <= dd + 1e-3 * c.depth + 1e-5, "step {s}: depth {} -> {}", p.depth, c.depth);
                md = md.max(d);
                let dp = (xa + c.arm_i - pp).length();
                mp_all = mp_all.max(dp);
                if c.depth.min(p.depth) >= 0.01 {
                    mp = mp.max(dp);
                }
                n += 1;
            }
            prev = c.map(|c| (c, xa + c.arm_i));
        }
        (md, mp, mp_all, n)
    }

    #[test]
    fn sweeps_are_continuous() {
        // Steps of about 1e-3 (m or rad). Depth: |change| <= the step times the speed of the
        // fastest point of a (translation plus circumradius times rotation) + 0.1 % of the
        // depth (face bias) + 1e-5, at every step. Point: |change| <= 15 times that largest
        // vertex displacement per step (observed up to ~10: the region's shape changes
        // faster than the bodies move; a vertex-average or reference-face clipping jumps by
        // 0.1-1 at feature changes) wherever both depths are >= 0.01. At grazing depth the region
        // can be a sliver along a feature that is nearly parallel to a face, whose centroid
        // legitimately moves at ~ size / depth times the motion (its deep end flips side as
        // the tilt passes zero): that is reported (max anywhere), not bounded.
        let cube = Shape::cube(1.0);
        let tet = Shape::tetra(1.0);
        let q = axis_angle([0.3, 0.5, 0.8], 0.4);
        let n = 5000;
        // Slide a tilted cube across b's top face and off both edges.
        let low = cube.verts.iter().map(|v| q.rotate(Vec3::from4(*v)).z).fold(Real::INFINITY, Real::min);
        let z = 1.0 - low - 0.05;
        let dd = 6.4 / n as Real;
        let (md, mp, ma, k) = sweep(&cube, &cube, n, |s| (Vec3::new(-3.2 + 6.4 * s, 0.4, z), q), dd);
        std::println!("slide: {k} steps, max depth step {md:.2e}, max point step {mp:.2e} (anywhere {ma:.2e})");
        assert!(k > 1000 && mp < 15.0 * dd, "{mp}");
        // Rotate a cube resting 0.05 deep on b's face by 90 deg: face-face, edge, face-face.
        let dd = (3.0 as Real).sqrt() * crate::math::consts::FRAC_PI_2 / n as Real + 0.414 * 2.0 / n as Real;
        let (md, mp, ma, k) = sweep(
            &cube,
            &cube,
            n,
            |s| {
                (
                    Vec3::new(0.3, 0.2, 1.95 + 0.414 * (1.0 - (2.0 * s - 1.0).abs())),
                    axis_angle([0.0, 1.0, 0.0], s * crate::math::consts::FRAC_PI_2),
                )
            },
            dd,
        );
        std::println!("rock: {k} steps, max depth step {md:.2e}, max point step {mp:.2e} (anywhere {ma:.2e})");
        assert!(k == n && mp < 15.0 * dd, "{k} {mp}");
        // Orbit a tumbling tetrahedron around the cube (every feature pair on the way).
        let dd = (2.0 + 3.0 * (3.0 as Real).sqrt()) * crate::math::consts::TAU / (4 * n) as Real;
        let (md, mp, ma, k) = sweep(
            &tet,
            &cube,
            4 * n,
            |s| {
                let a = crate::math::consts::TAU * s;
                (Vec3::new(2.0 * a.cos(), 0.3 * a.sin(), 2.0 * a.sin()), axis_angle([0.2, 0.9, 0.4], 3.0 * a))
            },
            dd,
        );
        std::println!("orbit: {k} steps, max depth step {md:.2e}, max point step {mp:.2e} (anywhere {ma:.2e})");
        assert!(k > 1000 && mp < 15.0 * dd, "{k} {mp}");
    }

    #[test]
    fn a_tile_of_lanes_gives_the_bits_of_one_thread() {
        // Every lane of a GPU tile (emulated: each lane's items, then the butterfly through
        // the words a shuffle moves) ends with the contact of one thread playing all lanes.
        let shapes = [Shape::cube(1.0), Shape::tetra(0.9), Shape::cuboid([1.2, 0.5, 0.8]), Shape::dodecahedron(1.0)];
        let mut rng = Rng(0x005e_ed0f_7113);
        let mut touching = 0;
        for k in 0..400 {
            let (a, b) = (&shapes[k % 4], &shapes[(k / 4) % 4]);
            let (xa, qa, xb, qb) = random_pair(&mut rng, 2.2);
            let (av, bv) = (a.view(), b.view());
            let one = contact_poly_poly_lanes(&Serial, xa, qa, &av, xb, qb, &bv);
            let tile = contact_poly_poly_lanes(&EmulatedTile, xa, qa, &av, xb, qb, &bv);
            assert_eq!(one.map(bits), tile.map(bits), "case {k}");
            assert_eq!(
                contact(xa, qa, a, xb, qb, b).map(bits),
                one.map(bits),
                "case {k}: the screen changed the result"
            );
            touching += one.is_some() as usize;
        }
        assert!(touching > 50, "{touching} touching pairs of 400");
    }

    fn bits(c: Contact) -> [u64; 10] {
        let v = [c.normal, c.arm_i, c.arm_j];
        let mut out = [c.depth.to_bits() as u64; 10];
        for (k, x) in v.iter().flat_map(|v| [v.x, v.y, v.z]).enumerate() {
            out[k + 1] = x.to_bits() as u64;
        }
        out
    }

    #[test]
    fn flipped_swaps_the_point_of_view() {
        let cube = Shape::cube(1.0);
        let xa = Vec3::new(0.5, 0.3, 1.98);
        let c = contact(xa, I, &cube, Vec3::ZERO, I, &cube).expect("contact");
        let f = c.flipped();
        assert_eq!(f.normal, -c.normal);
        assert_eq!((f.arm_i, f.arm_j, f.depth), (c.arm_j, c.arm_i, c.depth));
    }
}
