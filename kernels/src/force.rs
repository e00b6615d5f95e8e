//! The force stage: which contacts a particle has (other particles, planes, objects) and
//! how their forces are summed; the force of one contact is `crate::contact_model`'s.
//!
//! Each particle sums the forces of its own contacts in
//! neighbour-list order: no scatter, no float atomics. A particle pair is always evaluated
//! as f(lo, hi), lo the lower particle id, and the other partner takes the flipped result,
//! so the GPU (every pair from both sides) and the CPU (every pair once, then a gather)
//! give the same bits.

use crate::arrays::{ld4, st4, Particles};
use crate::contact_model::normal::{coefficients, dashpot_fraction};
use crate::contact_model::tangential::{spring_growth, tangential_force};
use crate::contact_model::{contact_force, BodyMotion, ContactForce};
use crate::lanes::{Lanes, Serial};
use crate::math::{nonzero, sqrt, tag, untag, Quat, Real, Vec3};
use crate::narrow_phase::dispatch::{contact_point_object, contact_sphere_object, poly_edge_contacts_object};
use crate::narrow_phase::NO_CONTACT;
use crate::narrow_phase::{
    contact_poly_plane, contact_poly_poly_lanes, contact_sphere_plane, contact_sphere_poly, contact_sphere_sphere,
    poly_poly_apart, Contact,
};
use crate::objects::{flags as object_flags, object_cell, ObjectTables, WallObject, MAX_OBJECT_CONTACTS};
use crate::params::{flags, shape, Geometry, PairParams, Plane, PolyView, StepParams};

/// What the force stage reports per particle besides the forces it stores.
#[derive(Clone, Copy, Debug, Default)]
pub struct ForceReport {
    /// Largest overlap / smaller radius over this particle's contacts.
    pub max_overlap_ratio: Real,
    /// The force stored, for a backend that integrates in the same pass
    /// ([`crate::integrate::integrate_post_pre`]).
    pub force: Vec3,
    /// The torque stored, likewise.
    pub torque: Vec3,
}

/// Contact geometry of a listed pair, seen from `lo` (the partner with the lower id; see
/// [`pair_force`]), whatever their shapes; a polyhedron pair's work spread over `lanes`.
///
/// Most listed pairs are apart: a polyhedron pair whose bounding spheres do not touch is
/// rejected before any shape test (and callers run [`pair_apart`] first).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn pair_contact<const POLY: bool, L: Lanes>(
    lanes: &L,
    lo: usize,
    hi: usize,
    (xi, ri, ti): (Vec3, Real, u32),
    (xj, rj, tj): (Vec3, Real, u32),
    a: &Particles,
    g: &Geometry,
) -> Option<Contact> {
    if !POLY {
        return contact_sphere_sphere(xi, ri, xj, rj);
    }
    let (si, sj) = (g.ptype(ti).shape, g.ptype(tj).shape);
    if si == shape::SPHERE && sj == shape::SPHERE {
        return contact_sphere_sphere(xi, ri, xj, rj);
    }
    if spheres_apart((xi, ri), (xj, rj)) {
        return None;
    }
    if si == shape::SPHERE {
        return contact_sphere_poly(xi, ri, xj, Quat::from4(ld4(a.orient.add(hi))), &g.poly(tj));
    }
    let qi = Quat::from4(ld4(a.orient.add(lo)));
    if sj == shape::SPHERE {
        return contact_sphere_poly(xj, rj, xi, qi, &g.poly(ti)).map(Contact::flipped);
    }
    let qj = Quat::from4(ld4(a.orient.add(hi)));
    contact_poly_poly_lanes(lanes, xi, qi, &g.poly(ti), xj, qj, &g.poly(tj))
}

/// `true` when the cheap tests that [`pair_contact`] starts with (bounding spheres, then
/// [`poly_poly_apart`]) find the polyhedron pair `lo`, `hi` apart, so that [`pair_force`]
/// returns `None`, from the same inputs. Pairs with a sphere are not screened: they
/// cost little.
#[inline(always)]
unsafe fn pair_apart<const POLY: bool>(lo: usize, hi: usize, a: &Particles, g: &Geometry) -> bool {
    if !POLY {
        return false;
    }
    let ((xi, ri, ti), (xj, rj, tj)) = (pair_side::<POLY>(lo, a), pair_side::<POLY>(hi, a));
    if g.ptype(ti).shape != shape::POLYHEDRON || g.ptype(tj).shape != shape::POLYHEDRON {
        return false;
    }
    spheres_apart((xi, ri), (xj, rj))
        || poly_poly_apart(
            xi,
            Quat::from4(ld4(a.orient.add(lo))),
            &g.poly(ti),
            xj,
            Quat::from4(ld4(a.orient.add(hi))),
            &g.poly(tj),
        )
}

/// Centre, radius (a polyhedron's bounding radius) and type of particle `k` (type 0
/// unless `POLY`: sphere scenes never look at shapes).
#[inline(always)]
unsafe fn pair_side<const POLY: bool>(k: usize, a: &Particles) -> (Vec3, Real, u32) {
    let p = ld4(a.pos.add(k));
    (Vec3::from4(p), p[3], if POLY { untag(ld4(a.vel_sync.add(k))[3]) } else { 0 })
}

/// `true` when two bounding spheres do not overlap.
#[inline(always)]
fn spheres_apart((xi, ri): (Vec3, Real), (xj, rj): (Vec3, Real)) -> bool {
    let rs = ri + rj;
    (xi - xj).length_squared() >= rs * rs
}

/// A particle as one partner of a listed pair.
#[derive(Clone, Copy)]
struct Side {
    idx: usize,
    x: Vec3,
    r: Real,
    t: u32,
    motion: BodyMotion,
}

/// The contact of a particle pair, evaluated once for both partners (see [`pair_force`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on `lo`; `hi` gets exactly its negation.
    pub force: Vec3,
    /// Torque on `lo` about its centre (tangential force, rolling resistance, and the
    /// normal force of a polyhedron).
    pub torque_lo: Vec3,
    /// Torque on `hi` about its centre.
    pub torque_hi: Vec3,
    /// Overlap / smaller radius.
    pub ratio: Real,
}

impl PairForce {
    /// Force and torque on the `lo` partner, or on `hi`.
    #[inline(always)]
    pub fn on(&self, lo: bool) -> (Vec3, Vec3) {
        if lo {
            (self.force, self.torque_lo)
        } else {
            (-self.force, self.torque_hi)
        }
    }
}

/// Contact force of the listed pair `lo`, `hi`: always evaluated as f(lo, hi) with `lo`
/// the partner of lower particle id, so that both partners, and the CPU's half
/// evaluation, get the same bits. The id, unlike the index, survives re-sorting: `spring`
/// is the pair's canonical tangential spring (as `lo` sees it), the same in both
/// partners' slots, and never needs flipping. Only the indices depend on which partner
/// asks: everything is loaded through them, so a caller that is sometimes `lo` and
/// sometimes `hi` does not branch on it.
#[inline(always)]
unsafe fn pair_force<const FRICTION: bool, const ROTATION: bool, const POLY: bool, L: Lanes>(
    lanes: &L,
    lo: usize,
    hi: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    spring: &mut Vec3,
) -> Option<PairForce> {
    let (s_lo, s_hi) = (pair_side::<POLY>(lo, a), pair_side::<POLY>(hi, a));
    let (r_lo, r_hi) = (s_lo.1, s_hi.1);
    let vel = |k: usize| ld4(a.vel_sync.add(k));
    let c = pair_contact::<POLY, L>(lanes, lo, hi, s_lo, s_hi, a, g)?;
    // Most listed pairs are apart: only a contact reads the motions.
    let (v_lo, v_hi) = (vel(lo), vel(hi));
    let motion = |k: usize, v4: [Real; 4]| BodyMotion {
        v: Vec3::from4(v4),
        w: if ROTATION { Vec3::from4(ld4(a.omega_sync.add(k))) } else { Vec3::ZERO },
    };
    let (t_lo, t_hi) = (untag(v_lo[3]), untag(v_hi[3]));
    let f = contact_force(&c, motion(lo, v_lo), motion(hi, v_hi), g.pair(t_lo, t_hi), spring, p.dt, FRICTION);
    let (mut torque_lo, mut torque_hi) = (f.torque, f.torque_j);
    if POLY {
        let f_n = c.normal * f.normal_force;
        if g.ptype(t_lo).shape == shape::POLYHEDRON {
            torque_lo += c.arm_i.cross(f_n);
        }
        if g.ptype(t_hi).shape == shape::POLYHEDRON {
            torque_hi -= c.arm_j.cross(f_n);
        }
    }
    let rmin = if r_lo < r_hi { r_lo } else { r_hi };
    Some(PairForce { force: f.force, torque_lo, torque_hi, ratio: c.depth / rmin })
}

/// The vertex contacts of a polyhedron against one wall (a plane or a boundary object).
///
/// The normal force acts at every vertex behind the wall, each its own spring-dashpot: a
/// face resting on the floor is held flat by four (or five) equal forces, and rocking
/// compresses one side's dashpots, which damps it. The tangential spring (one per
/// particle and wall: its history) acts once, at the depth-weighted centre of those
/// vertices, capped by `mu` times the total normal force, so a cube on an incline slides
/// exactly when tan(theta) > mu.
struct VertexContacts {
    total: ContactForce,
    arm_sum: Vec3,
    arm_j_sum: Vec3,
    normal_sum: Vec3,
    depth_sum: Real,
    deepest: Real,
}

impl VertexContacts {
    #[inline(always)]
    fn new() -> Self {
        VertexContacts {
            total: ContactForce::default(),
            arm_sum: Vec3::ZERO,
            arm_j_sum: Vec3::ZERO,
            normal_sum: Vec3::ZERO,
            depth_sum: 0.0,
            deepest: 0.0,
        }
    }

    /// The normal spring-dashpot of one vertex contact (`c.arm_i` is the vertex's arm).
    #[inline(always)]
    fn add(&mut self, c: &Contact, body: BodyMotion, wall: BodyMotion, pp: &PairParams, dt: Real) {
        // Normal force only: the spring is not touched.
        let mut no_spring = Vec3::ZERO;
        let f = contact_force(c, body, wall, pp, &mut no_spring, dt, false);
        self.total.force += f.force;
        self.total.torque += c.arm_i.cross(f.force);
        self.total.normal_force += f.normal_force;
        self.arm_sum += c.arm_i * c.depth;
        self.arm_j_sum += c.arm_j * c.depth;
        self.normal_sum += c.normal * c.depth;
        self.depth_sum += c.depth;
        if c.depth > self.deepest {
            self.deepest = c.depth;
        }
    }

    /// Adds the one tangential spring, along `normal` (a plane's) or the contacts'
    /// depth-weighted mean normal; returns the force, the torque about the particle's
    /// centre, and the deepest vertex's depth.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn finish<const FRICTION: bool>(
        mut self,
        normal: Option<Vec3>,
        body: BodyMotion,
        wall: BodyMotion,
        pp: &PairParams,
        spring: &mut Vec3,
        dt: Real,
    ) -> (ContactForce, Real) {
        let n_len2 = self.normal_sum.length_squared();
        if FRICTION && self.depth_sum > 0.0 && n_len2 > 0.0 && pp.mu != 0.0 {
            let n = match normal {
                Some(n) => n,
                None => self.normal_sum * (1.0 / sqrt(n_len2)),
            };
            let w = 1.0 / self.depth_sum;
            let (arm, arm_j) = (self.arm_sum * w, self.arm_j_sum * w);
            let v_rel = (body.v + body.w.cross(arm)) - (wall.v + wall.w.cross(arm_j));
            let vn = v_rel.dot(n);
            let (_, _, kt, gt) = coefficients(pp, self.deepest);
            let gt = gt * dashpot_fraction(self.deepest, vn, dt);
            let growth = spring_growth(pp, self.deepest, vn, dt);
            let f_t = tangential_force(n, v_rel, vn, self.total.normal_force, kt, gt, pp.mu, growth, spring, dt);
            self.total.force += f_t;
            self.total.torque += arm.cross(f_t);
        }
        (self.total, self.deepest)
    }
}

/// A polyhedron against a plane ([`VertexContacts`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn poly_plane_force<const FRICTION: bool>(
    x: Vec3,
    q: Quat,
    poly: &PolyView,
    plane: &Plane,
    body: BodyMotion,
    pp: &PairParams,
    spring: &mut Vec3,
    dt: Real,
) -> (ContactForce, Real) {
    let wall = BodyMotion { v: Vec3::ZERO, w: Vec3::ZERO };
    let mut acc = VertexContacts::new();
    contact_poly_plane(x, q, poly.verts, plane, |c| acc.add(&c, body, wall, pp, dt));
    acc.finish::<FRICTION>(Some(Vec3::from3(plane.normal)), body, wall, pp, spring, dt)
}

/// A polyhedron against a boundary object ([`VertexContacts`]): vertices behind the
/// object's surface by less than the bounding radius `r`, then the object's edges and
/// vertices inside the particle ([`poly_edge_contacts_object`]: polygon sides, mesh edge
/// rows; up to two points per edge, normal from the particle face they are least deep
/// behind), all into the same accumulator. Of a mesh both see only what the grid cell of
/// the particle's centre lists (its reach covers the vertices). The wall moves as `wall` (its
/// velocity and angular velocity about its rotation centre; contacts carry `arm_j` from
/// that centre); the spring acts along the contacts' depth-weighted mean normal.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn poly_object_force<const FRICTION: bool>(
    (x, q, r): (Vec3, Quat, Real),
    poly: &PolyView,
    obj: &WallObject,
    tables: &ObjectTables,
    body: BodyMotion,
    wall: BodyMotion,
    pp: &PairParams,
    spring: &mut Vec3,
    dt: Real,
) -> (ContactForce, Real) {
    let mut acc = VertexContacts::new();
    let mut out = [NO_CONTACT; MAX_OBJECT_CONTACTS];
    let cell = object_cell(obj, tables.cells, x);
    let convex = obj.flags & object_flags::CONVEX != 0;
    for v in poly.verts {
        let arm = q.rotate(Vec3::from4(*v));
        let k = contact_point_object(obj, tables, cell, x + arm, r, &mut out);
        // A closed convex solid: only the face the vertex is least deep behind (its way
        // out), not also the faces it is further behind (a lifter's top, for a vertex
        // just inside its side).
        let (first, k) = if convex && k > 1 {
            let (mut best, mut least) = (0, Real::INFINITY);
            for (j, c) in out.iter().enumerate().take(k) {
                if c.depth < least {
                    (best, least) = (j, c.depth);
                }
            }
            (best, 1)
        } else {
            (0, k)
        };
        for c in out.iter_mut().skip(first).take(k) {
            c.arm_i = arm;
            acc.add(c, body, wall, pp, dt);
        }
    }
    // Object edges and vertices inside the particle (polygons and meshes).
    poly_edge_contacts_object(obj, tables, cell, (x, q, r), poly.faces, |c| acc.add(&c, body, wall, pp, dt));
    acc.finish::<FRICTION>(None, body, wall, pp, spring, dt)
}

/// Forces of the boundary objects on particle `i` (see [`crate::objects`]), added to
/// `force` and `torque`; returns the largest overlap ratio. Spheres: up to
/// [`MAX_OBJECT_CONTACTS`] contacts per object, each with its own tangential spring in
/// history row `n_planes + object * MAX_OBJECT_CONTACTS + k` for the k-th contact the
/// narrow phase returns (a contact changing rank, as when a sphere in a drum's corner
/// leaves the side, inherits the spring of that rank, rotated into its tangent plane).
/// Polyhedra: [`poly_object_force`], one spring in the object's first row. With
/// [`flags::OBJECT_LOADS`] each particle's reaction on each object is written to
/// `object_load` (torque about the object's rotation centre).
///
/// # Safety
/// As [`force_particle`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn object_forces<const FRICTION: bool, const POLY: bool>(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    own: (Vec3, Real, u32, Quat, bool),
    bi: BodyMotion,
    force: &mut Vec3,
    torque: &mut Vec3,
) -> (Real, u32) {
    let (mut max_ratio, mut contacts) = (0.0 as Real, 0u32);
    for o in 0..p.n_objects as usize {
        let r = if p.flags & flags::OBJECT_PASS != 0 {
            ObjectForce::load(a, p, o, i)
        } else {
            object_force::<FRICTION, POLY>(i, o, a, p, g, own, bi)
        };
        if r.ratio > max_ratio {
            max_ratio = r.ratio;
        }
        contacts += r.used;
        *force += r.force;
        *torque += r.torque;
    }
    (max_ratio, contacts)
}

/// One object's forces on one particle.
#[derive(Clone, Copy)]
struct ObjectForce {
    force: Vec3,
    torque: Vec3,
    /// Largest overlap / radius of the contacts.
    ratio: Real,
    /// Contacts.
    used: u32,
}

impl ObjectForce {
    /// Row `2 * object` of `Particles::object_force`: force, w the ratio; row
    /// `2 * object + 1`: torque, w the contacts (exact in Real).
    #[inline(always)]
    unsafe fn store(&self, a: &Particles, p: &StepParams, o: usize, i: usize) {
        let n = p.n as usize;
        st4(a.object_force.add(2 * o * n + i), self.force.to4(self.ratio));
        st4(a.object_force.add((2 * o + 1) * n + i), self.torque.to4(self.used as Real));
    }

    #[inline(always)]
    unsafe fn load(a: &Particles, p: &StepParams, o: usize, i: usize) -> Self {
        let n = p.n as usize;
        let (f, t) = (ld4(a.object_force.add(2 * o * n + i)), ld4(a.object_force.add((2 * o + 1) * n + i)));
        ObjectForce { force: Vec3::from4(f), torque: Vec3::from4(t), ratio: f[3], used: t[3] as u32 }
    }
}

/// Object `o`'s forces on particle `i` (the body of [`object_forces`]), with its history
/// rows and, with [`flags::OBJECT_LOADS`], its load row.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn object_force<const FRICTION: bool, const POLY: bool>(
    i: usize,
    o: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    (xi_pos, ri, ti, qi, i_poly): (Vec3, Real, u32, Quat, bool),
    bi: BodyMotion,
) -> ObjectForce {
    let n = p.n as usize;
    let tables = ObjectTables {
        verts: &g.object_verts[..],
        mesh: core::slice::from_raw_parts(a.triangles, p.n_triangles as usize),
        cells: core::slice::from_raw_parts(a.mesh_cells, p.n_mesh_cells as usize),
    };
    let mut max_ratio = 0.0 as Real;
    let obj = g.object(o);
    let row0 = p.n_planes as usize + o * MAX_OBJECT_CONTACTS;
    let (mut f_sum, mut t_sum) = (Vec3::ZERO, Vec3::ZERO);
    let mut used = 0usize;
    if obj.active() {
        let wall = BodyMotion { v: Vec3::from3(obj.velocity), w: obj.angular_velocity() };
        let pp = g.object_pair(o, ti);
        if POLY && i_poly {
            let hist = a.wall_xi.add(row0 * n + i);
            let mut spring = Vec3::from4(ld4(hist));
            let (f, depth) = poly_object_force::<FRICTION>(
                (xi_pos, qi, ri),
                &g.poly(ti),
                obj,
                &tables,
                bi,
                wall,
                pp,
                &mut spring,
                p.dt,
            );
            if depth > 0.0 {
                used = 1;
                if FRICTION {
                    st4(hist, spring.to4(0.0));
                }
                (f_sum, t_sum) = (f.force, f.torque);
                let ratio = depth / ri;
                if ratio > max_ratio {
                    max_ratio = ratio;
                }
            }
        } else {
            let mut out = [NO_CONTACT; MAX_OBJECT_CONTACTS];
            used = contact_sphere_object(obj, &tables, xi_pos, ri, &mut out);
            for (k, c) in out.iter().take(used).enumerate() {
                let hist = a.wall_xi.add((row0 + k) * n + i);
                let mut spring = Vec3::from4(ld4(hist));
                let f = contact_force(c, bi, wall, pp, &mut spring, p.dt, FRICTION);
                if FRICTION {
                    st4(hist, spring.to4(0.0));
                }
                f_sum += f.force;
                t_sum += f.torque;
                let ratio = c.depth / ri;
                if ratio > max_ratio {
                    max_ratio = ratio;
                }
            }
        }
    }
    if FRICTION {
        // Slots without a contact now start again from zero.
        for k in used..MAX_OBJECT_CONTACTS {
            let hist = a.wall_xi.add((row0 + k) * n + i);
            if nonzero(ld4(hist)) {
                st4(hist, [0.0; 4]);
            }
        }
    }
    if p.flags & flags::OBJECT_LOADS != 0 {
        // Reaction on the object: -F at the contacts; about the object's centre c the
        // particle feels (x - c) x F + its own torque, the object the opposite.
        let lever = xi_pos - Vec3::from3(obj.centre);
        st4(a.object_load.add(2 * o * n + i), (-f_sum).to4(0.0));
        st4(a.object_load.add((2 * o + 1) * n + i), (-(lever.cross(f_sum) + t_sum)).to4(0.0));
    }
    ObjectForce { force: f_sum, torque: t_sum, ratio: max_ratio, used: used as u32 }
}

/// The object pass (GPU, small scenes): object `o`'s forces on particle `i`, stored for the
/// force stage to add in object order ([`flags::OBJECT_PASS`]), the same bits as adding
/// them there; a thread per particle and object, so a scene of few particles and several
/// objects does not wait for one thread to walk every object.
///
/// # Safety
/// As [`force_particle`]; `a.object_force` holds `2 * n_objects * n` rows.
#[inline(always)]
pub unsafe fn object_pass<const FRICTION: bool, const ROTATION: bool, const POLY: bool>(
    i: usize,
    o: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
) {
    let own = own_side::<ROTATION>(i, a);
    let i_poly = POLY && g.ptype(own.t).shape == shape::POLYHEDRON;
    let qi = if i_poly { Quat::from4(ld4(a.orient.add(i))) } else { Quat::IDENTITY };
    object_force::<FRICTION, POLY>(i, o, a, p, g, (own.x, own.r, own.t, qi, i_poly), own.motion).store(a, p, o, i);
}

/// Particle `i` as a pair partner.
#[inline(always)]
unsafe fn own_side<const ROTATION: bool>(i: usize, a: &Particles) -> Side {
    let pi = ld4(a.pos.add(i));
    let vi4 = ld4(a.vel_sync.add(i));
    Side {
        idx: i,
        x: Vec3::from4(pi),
        r: pi[3],
        t: untag(vi4[3]),
        motion: BodyMotion {
            v: Vec3::from4(vi4),
            w: if ROTATION { Vec3::from4(ld4(a.omega_sync.add(i))) } else { Vec3::ZERO },
        },
    }
}

/// The listed neighbours of `i` (at most `p.slots`).
#[inline(always)]
unsafe fn listed(i: usize, a: &Particles, p: &StepParams) -> usize {
    let cnt = *a.contacts.count.add(i) as usize;
    if cnt < p.slots as usize {
        cnt
    } else {
        p.slots as usize
    }
}

/// The sums of one particle's pair contacts, in slot order.
#[derive(Clone, Copy)]
struct PairSums {
    force: Vec3,
    torque: Vec3,
    max_ratio: Real,
    contacts: Real,
}

impl PairSums {
    #[inline(always)]
    fn new() -> Self {
        PairSums { force: Vec3::ZERO, torque: Vec3::ZERO, max_ratio: 0.0, contacts: 0.0 }
    }

    #[inline(always)]
    fn add(&mut self, force: Vec3, torque: Vec3, ratio: Real) {
        self.force += force;
        self.torque += torque;
        self.contacts += 0.5;
        if ratio > self.max_ratio {
            self.max_ratio = ratio;
        }
    }
}

/// Gathers all contact forces on particle `i` (neighbours, planes, then boundary objects),
/// stores force and torque, and updates the particle's own contact history. Body forces (gravity) are
/// added by the integrator, not here. Every pair is evaluated by both partners (the GPU
/// path; [`lead_pair_force`] and [`gather_pair_forces`] are the half evaluation).
///
/// `FRICTION`, `ROTATION` and `POLY` select a specialised variant (the scene's
/// [`crate::params::flags`]): a frictionless scene reads no angular velocities and no
/// history, a scene of spheres never looks at shapes or orientations. `OBJECTS = false`
/// leaves the boundary objects out, for scenes without any: their code alone made the
/// sphere kernel spill registers under its 64-register cap (see
/// [`wall_forces_and_store`]).
///
/// # Safety
/// `i < p.n`, and `a` must describe arrays of the sizes `p` implies; with `OBJECTS =
/// false`, `p.n_objects == 0`.
#[inline(always)]
pub unsafe fn force_particle<const FRICTION: bool, const ROTATION: bool, const POLY: bool, const OBJECTS: bool>(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
) -> ForceReport {
    let key = *a.id.add(i);
    let mut sums = PairSums::new();
    for s in 0..listed(i, a, p) {
        let k = p.slot(i, s);
        let hist = a.contacts.hist.add(k);
        let rec = ld4(hist);
        let partner = rec[3];
        let lo = key < untag(partner);
        let mut spring = if FRICTION { Vec3::from4(rec) } else { Vec3::ZERO };
        let j = *a.contacts.nbr.add(k) as usize;
        let (l, h) = if lo { (i, j) } else { (j, i) };
        let pf = if pair_apart::<POLY>(l, h, a, g) {
            None
        } else {
            pair_force::<FRICTION, ROTATION, POLY, Serial>(&Serial, l, h, a, p, g, &mut spring)
        };
        match pf {
            Some(pf) => {
                if FRICTION {
                    st4(hist, spring.to4(partner));
                }
                let (f, t) = pf.on(lo);
                sums.add(f, t, pf.ratio);
            }
            None => {
                // Contact broken (or not yet made): its history starts again from zero.
                // Most listed pairs are apart: write only when there is something to clear.
                if FRICTION && nonzero(ld4(hist)) {
                    st4(hist, Vec3::ZERO.to4(partner));
                }
            }
        }
    }
    wall_forces_and_store::<FRICTION, POLY, OBJECTS>(&own_side::<ROTATION>(i, a), a, p, g, sums)
}

/// Results of the half evaluation, per neighbour slot (`StepParams::slot`).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct PairResults {
    /// 1 when the slot's pair touches: set by pass 1, cleared by the gather that reads it,
    /// so pass 1 writes nothing for the many listed pairs that do not touch, and the
    /// gather reads no force record for them.
    pub touch: *mut u8,
    /// Force on the slot's particle from its partner, w = overlap ratio (touching pairs).
    pub force: *mut [Real; 4],
    /// Torque on the slot's particle (touching pairs).
    pub torque: *mut [Real; 4],
    /// For a slot of particle i with partner j of higher id: the slot of j that lists i.
    pub rev: *const u32,
}

unsafe impl Send for PairResults {}
unsafe impl Sync for PairResults {}

/// Half evaluation, pass 1, for one pair: slot `s` of `i`, whose partner has the higher
/// id (`broad_phase::list_lead_pairs`; both backends run a task per such pair), evaluated
/// once and stored for both (`r.rev` gives the partner's slot), with the canonical spring
/// written to both slots. Writes only the two slots of this pair: no other task touches
/// them. A polyhedron pair's work is spread over `lanes`; their leader writes.
///
/// # Safety
/// As [`force_particle`]; `r` holds a slot table of the current lists.
#[inline(always)]
pub unsafe fn lead_pair_force<const FRICTION: bool, const ROTATION: bool, const POLY: bool, L: Lanes>(
    lanes: &L,
    i: usize,
    s: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    r: &PairResults,
) {
    let key = *a.id.add(i);
    let k = p.slot(i, s);
    let hist = a.contacts.hist.add(k);
    let rec = ld4(hist);
    let partner = rec[3];
    let mut spring = if FRICTION { Vec3::from4(rec) } else { Vec3::ZERO };
    let pf = pair_force::<FRICTION, ROTATION, POLY, L>(lanes, i, *a.contacts.nbr.add(k) as usize, a, p, g, &mut spring);
    if !lanes.leader() {
        return;
    }
    match pf {
        Some(pf) => {
            let kj = *r.rev.add(k) as usize;
            if FRICTION {
                // The partner's slot lists this particle.
                st4(hist, spring.to4(partner));
                st4(a.contacts.hist.add(kj), spring.to4(tag(key)));
            }
            let (f, t) = pf.on(true);
            st4(r.force.add(k), f.to4(pf.ratio));
            st4(r.torque.add(k), t.to4(0.0));
            let (f, t) = pf.on(false);
            st4(r.force.add(kj), f.to4(pf.ratio));
            st4(r.torque.add(kj), t.to4(0.0));
            (*r.touch.add(k), *r.touch.add(kj)) = (1, 1);
        }
        None => {
            if FRICTION {
                clear_pair_history(i, k, a, r);
            }
        }
    }
}

/// A broken (or not yet made) contact of `i`'s slot `k`: its history, in both partners'
/// slots, starts again from zero. Most listed pairs are apart: written only when there is
/// something to clear.
#[inline(always)]
unsafe fn clear_pair_history(i: usize, k: usize, a: &Particles, r: &PairResults) {
    let hist = a.contacts.hist.add(k);
    let rec = ld4(hist);
    if nonzero(rec) {
        st4(hist, Vec3::ZERO.to4(rec[3]));
        st4(a.contacts.hist.add(*r.rev.add(k) as usize), Vec3::ZERO.to4(tag(*a.id.add(i))));
    }
}

/// Pass 1 in two steps: `true` when slot `s` of `i` needs [`lead_pair_force`]; otherwise
/// the pair is certainly apart ([`pair_apart`]) and what `lead_pair_force` would do for it
/// is done here. The pairs left are the expensive ones, which a GPU then runs densely
/// packed instead of one in a warp of cheap rejections.
///
/// # Safety
/// As [`lead_pair_force`].
#[inline(always)]
pub unsafe fn lead_pair_screen<const FRICTION: bool, const POLY: bool>(
    i: usize,
    s: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    r: &PairResults,
) -> bool {
    let k = p.slot(i, s);
    if !pair_apart::<POLY>(i, *a.contacts.nbr.add(k) as usize, a, g) {
        return true;
    }
    if FRICTION {
        clear_pair_history(i, k, a, r);
    }
    false
}

/// Half evaluation, pass 2: what [`force_particle`] does with the pair results of pass 1
/// instead of evaluating them, summed in the same slot order, so the bits are the same;
/// clears the touch bytes it reads, for the next pass 1.
///
/// # Safety
/// As [`force_particle`]; pass 1 has run over all particles.
#[inline(always)]
pub unsafe fn gather_pair_forces<const FRICTION: bool, const ROTATION: bool, const POLY: bool>(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    r: &PairResults,
) -> ForceReport {
    let mut sums = PairSums::new();
    for s in 0..listed(i, a, p) {
        let k = p.slot(i, s);
        if *r.touch.add(k) != 0 {
            *r.touch.add(k) = 0;
            let f = ld4(r.force.add(k));
            let t = if ROTATION { Vec3::from4(ld4(r.torque.add(k))) } else { Vec3::ZERO };
            sums.add(Vec3::from4(f), t, f[3]);
        }
    }
    wall_forces_and_store::<FRICTION, POLY, true>(&own_side::<ROTATION>(i, a), a, p, g, sums)
}

/// Adds the planes' and, with `OBJECTS`, the boundary objects' forces on `own` to its pair
/// sums and stores force and torque. The object code, even when a scene has no objects
/// and never runs it, set the registers of the whole sphere kernel: at the 64-register
/// cap, `force_friction_rotation` had a 752-byte stack frame and 656 bytes of spill
/// stores with it, 48 and 52 without (ptxas for sm_90, scripts/kernel-report.sh); the
/// spills were two thirds of the kernel's DRAM writes on an H100 (docs/PERFORMANCE.md).
#[inline(always)]
unsafe fn wall_forces_and_store<const FRICTION: bool, const POLY: bool, const OBJECTS: bool>(
    own: &Side,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    sums: PairSums,
) -> ForceReport {
    let n = p.n as usize;
    let (i, xi_pos, ri, ti, bi) = (own.idx, own.x, own.r, own.t, own.motion);
    let i_poly = POLY && g.ptype(ti).shape == shape::POLYHEDRON;
    let PairSums { mut force, mut torque, mut max_ratio, mut contacts } = sums;

    let wall = BodyMotion { v: Vec3::ZERO, w: Vec3::ZERO };
    let qi = if i_poly { Quat::from4(ld4(a.orient.add(i))) } else { Quat::IDENTITY };
    let far = *a.contacts.far_planes.add(i);
    for w in 0..p.n_planes as usize {
        if far & (1 << w) != 0 {
            continue;
        }
        let hist = a.wall_xi.add(w * n + i);
        let plane = g.plane(w);
        // A centre behind a wall got there by tunnelling (scenes never start so): report
        // it as an overlap of more than a radius, so the overlap guard stops the run even
        // when the sphere is already too far behind the wall to touch it.
        let behind = Vec3::from3(plane.normal).dot(xi_pos) - plane.offset;
        if behind < 0.0 {
            let ratio = 1.0 - behind / ri;
            if ratio > max_ratio {
                max_ratio = ratio;
            }
        }
        let mut spring = Vec3::from4(ld4(hist));
        let (f, depth) = if i_poly {
            if behind >= ri {
                (ContactForce::default(), 0.0)
            } else {
                poly_plane_force::<FRICTION>(xi_pos, qi, &g.poly(ti), plane, bi, g.wall_pair(w, ti), &mut spring, p.dt)
            }
        } else {
            match contact_sphere_plane(xi_pos, ri, plane) {
                Some(c) => (contact_force(&c, bi, wall, g.wall_pair(w, ti), &mut spring, p.dt, FRICTION), c.depth),
                None => (ContactForce::default(), 0.0),
            }
        };
        if depth > 0.0 {
            if FRICTION {
                st4(hist, spring.to4(0.0));
            }
            force += f.force;
            torque += f.torque;
            contacts += 1.0;
            let ratio = depth / ri;
            if ratio > max_ratio {
                max_ratio = ratio;
            }
        } else if FRICTION && nonzero(ld4(hist)) {
            st4(hist, [0.0; 4]);
        }
    }

    if OBJECTS && p.n_objects > 0 {
        let (ratio, n_obj) =
            object_forces::<FRICTION, POLY>(i, a, p, g, (xi_pos, ri, ti, qi, i_poly), bi, &mut force, &mut torque);
        if ratio > max_ratio {
            max_ratio = ratio;
        }
        contacts += n_obj as Real;
    }

    st4(a.force.add(i), force.to4(max_ratio));
    // w: this particle's contacts, each particle pair counted a half on either side, so
    // the sum over all particles is the number of contacts (exact in Real below 2^23).
    st4(a.torque.add(i), torque.to4(contacts));
    ForceReport { max_overlap_ratio: max_ratio, force, torque }
}
