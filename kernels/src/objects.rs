//! Boundary objects: finite convex polygons, cylinders (drums), cone frustums (hoppers) and
//! triangle meshes, each with a rigid motion (rotation about an axis at a constant angular
//! speed plus a constant translation velocity) and an active time window.
//!
//! # Frames
//! Every shape is described in its *rest frame*: world coordinates at the moment the object
//! appears, `t = t_on`. At time `t` the object has turned by the angle `omega * (t - t_on)`
//! about the line through `origin` along `axis`, and that line has moved by
//! `velocity * (t - t_on)`. A rest point `p0` is then at
//! `centre(t) + R(t) (p0 - origin)`, with `centre(t) = origin + velocity * (t - t_on)`.
//!
//! # No trigonometry on the GPU
//! `R(t)` needs cos and sin of half the angle, which PTX has no correctly rounded instruction
//! for. The host writes the current pose into the table once per step
//! ([`WallObject::set_time`], f64 trig, then rounded to Real); kernels only read it
//! ([`WallObject::pose`]) and use `+ - * / sqrt`.
//!
//! # Contacts
//! `narrow_phase::dispatch::contact_sphere_object` maps a sphere into the rest frame, calls the narrow-phase
//! function of the object's kind (`narrow_phase::contact_sphere_*`) and maps the contacts
//! back. Contact conventions: `normal` points from the object towards the particle,
//! `arm_i = normal * -r`, `arm_j` = contact point minus the rotation centre (`centre(t)`),
//! so the wall's velocity at the contact is `omega x arm_j + velocity`
//! ([`WallObject::wall_velocity`]).
//!
//! Memory: [`WallObject`] is 168 bytes (296 in f64); [`MAX_OBJECTS`] of them and the polygon
//! vertex table ([`MAX_OBJECT_VERTS`]) are 3.6 KiB (6.6 KiB in f64), small enough for constant memory next to `Geometry`.
//! Mesh triangles ([`MeshTriangle`]) are many, so they live in a global-memory array, and so
//! does each mesh's broad-phase grid ([`mesh_cell`]), which lets a particle test only the
//! triangles near it.

use crate::math::{Quat, Real, Vec3};

/// Largest number of boundary objects in a scene.
pub const MAX_OBJECTS: usize = 16;
/// Polygon vertices over all polygon objects of a scene.
pub const MAX_OBJECT_VERTS: usize = 64;
/// Most contacts one sphere can have with one object (cylinder: side and two caps; mesh:
/// the candidates kept by [`crate::narrow_phase::contact_sphere_mesh`]).
pub const MAX_OBJECT_CONTACTS: usize = 4;

/// Object kinds ([`WallObject::kind`]).
pub mod kind {
    /// Finite convex planar polygon: vertices `first .. first + count` of the polygon
    /// vertex table, counter-clockwise seen from the front (the side its normal points to).
    pub const POLYGON: u32 = 0;
    /// Cylinder of radius `radius0` from `base` along `dir` for `length`; particles inside.
    pub const CYLINDER: u32 = 1;
    /// Cone frustum: radius `radius0` at `base`, `radius1` at `base + dir * length`;
    /// particles inside. A hopper is a frustum whose small end is open (the orifice).
    pub const CONE: u32 = 2;
    /// Triangle mesh: triangles `first .. first + count` of the mesh triangle table.
    pub const MESH: u32 = 3;
}

/// Object flag bits ([`WallObject::flags`]).
pub mod flags {
    /// Cylinder/cone: a flat end disc closes the end at `base` (s = 0).
    pub const CAP_START: u32 = 1;
    /// Cylinder/cone: a flat end disc closes the end at `base + dir * length` (s = length).
    pub const CAP_END: u32 = 2;
    /// Polygon/mesh: contacts on both sides (thin shell). Without it only the front side
    /// (counter-clockwise winding) acts, and a centre just behind is pushed back to the front.
    pub const TWO_SIDED: u32 = 4;
    /// Host-written before every force stage: the object exists now (`t_on <= t < t_off`,
    /// decided in f64 on the host; an Real time would blur the window after long runs).
    /// Kernels skip objects without it.
    pub const ACTIVE: u32 = 8;
    /// Cylinder/cone: the mesh table holds rim rows for the end at s = 0 (an open end of
    /// nonzero radius, in a scene with polyhedra, not joined to another object's rim).
    pub const RIM_START: u32 = 16;
    /// Cylinder/cone: the same for the end at s = `length` (its rows after the start's).
    pub const RIM_END: u32 = 32;
    /// Mesh: a closed convex solid (a scene's prism or box). A polyhedron vertex inside it
    /// is pushed out through the nearest face only (the least-depth contact of
    /// [`crate::narrow_phase::dispatch::contact_point_object`]), not through every face it is behind.
    pub const CONVEX: u32 = 64;
}

/// One boundary object as the GPU reads it (constant memory), `#[repr(C)]`, 168 bytes
/// (296 in f64).
///
/// The host fills the description once and rewrites `rotation` and `centre` every step
/// ([`WallObject::set_time`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct WallObject {
    /// [`kind`] constant.
    pub kind: u32,
    /// [`flags`] bits.
    pub flags: u32,
    /// First polygon vertex or mesh triangle (cylinder / cone: rim row) in its table.
    pub first: u32,
    /// Number of polygon vertices or mesh triangles.
    pub count: u32,
    /// Mesh: number of edge rows ([`MeshEdge`]) right after the triangles, at
    /// `first + count ..` of the mesh table. Cylinder / cone (`count` 0): number of rim rows
    /// at `first ..` (chords of its open ends' circles, for polyhedra; 0 in scenes without
    /// them). 0 otherwise.
    pub edges: u32,
    /// Mesh: where its grid starts in the mesh cell table ([`mesh_cell`]).
    pub cells: u32,
    /// Mesh: grid cells along x, y, z (rest frame); 0 for other kinds.
    pub grid_dims: [u32; 3],
    /// Unused (keeps the row free of implicit padding in both precisions).
    pub reserved: u32,
    /// Rotation centre at `t_on` (m): a point of the rotation axis, and the reference point
    /// of `arm_j`.
    pub origin: [Real; 3],
    /// Angular speed about `axis` (rad/s), right-handed.
    pub omega: Real,
    /// Unit rotation axis.
    pub axis: [Real; 3],
    /// Time the object appears (s).
    pub t_on: Real,
    /// Translation velocity (m/s).
    pub velocity: [Real; 3],
    /// Time the object disappears (s); active while `t_on <= t < t_off`.
    pub t_off: Real,
    /// Cylinder/cone: centre of the end at s = 0 (rest frame, m).
    pub base: [Real; 3],
    /// Cylinder/cone: length along `dir` (m).
    pub length: Real,
    /// Cylinder/cone: unit shape axis (rest frame), from `base` towards the other end.
    pub dir: [Real; 3],
    /// Cylinder radius; cone radius at s = 0 (m).
    pub radius0: Real,
    /// Current rotation `R(t)` as a unit quaternion `[w, x, y, z]` (host-written each step).
    pub rotation: [Real; 4],
    /// Current rotation centre `centre(t)` (host-written each step).
    pub centre: [Real; 3],
    /// Cone radius at s = `length` (m); unused otherwise.
    pub radius1: Real,
    /// Mesh: lower corner of its grid (rest frame, m).
    pub grid_origin: [Real; 3],
    /// Mesh: 1 / grid cell size (1/m).
    pub grid_inv_cell: Real,
}

/// A mesh triangle (rest frame): corners a, b, c in lanes x, y, z (w unused), the front side
/// is the one its counter-clockwise winding faces. 48 bytes, global memory.
pub type MeshTriangle = [[Real; 4]; 3];

/// A mesh edge row (rest frame), stored in the mesh table after the mesh's triangles
/// (`WallObject::edges` of them), built once on the host: one row per edge that can touch
/// a polyhedron from outside, i.e. every edge except those between coplanar triangles
/// and (one-sided meshes) concave ones. Lanes: `[a.x, a.y, a.z, owns_a]`,
/// `[b.x, b.y, b.z, owns_b]`, `[m.x, m.y, m.z, 0]`: the end points `a`, `b`; `owns_a`
/// (`owns_b`) is 1 when this row counts its end vertex as a contact, 0 when another row
/// does (each mesh vertex on a kept edge is owned by exactly one row); `m` is the side
/// normal (the sum of the adjacent triangles' normals, oriented so the edge is convex
/// towards it): a polyhedron whose centre is behind it (`m . (x - a) < 0`) is not touched,
/// as a sphere is not pulled through a one-sided face. `m = 0`: no side (a two-sided
/// mesh's border). Same type as [`MeshTriangle`], so both live in one table.
pub type MeshEdge = MeshTriangle;

/// The current rigid motion of an object: `world = centre + rotation (rest - origin)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation `R(t)`.
    pub rotation: Quat,
    /// Where the rotation centre is now.
    pub centre: Vec3,
    /// Where the rotation centre was at `t_on`.
    pub origin: Vec3,
}

impl Pose {
    /// A rest-frame point in the world now.
    #[inline(always)]
    pub fn to_world(&self, p_rest: Vec3) -> Vec3 {
        self.centre + self.rotation.rotate(p_rest - self.origin)
    }
    /// A world point in the rest frame.
    #[inline(always)]
    pub fn to_rest(&self, p_world: Vec3) -> Vec3 {
        self.origin + self.rotation.rotate_inv(p_world - self.centre)
    }
}

/// Geometry of a cylinder (rest frame): the axis segment `base + dir * s`, `0 <= s <= length`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Centre of the end at s = 0.
    pub base: Vec3,
    /// Unit axis.
    pub dir: Vec3,
    /// Axial length.
    pub length: Real,
    /// Radius.
    pub radius: Real,
    /// [`flags::CAP_START`] / [`flags::CAP_END`] bits.
    pub caps: u32,
}

/// Geometry of a cone frustum (rest frame): radius `radius0` at s = 0 and `radius1` at
/// s = `length` along `base + dir * s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    /// Centre of the end at s = 0.
    pub base: Vec3,
    /// Unit axis.
    pub dir: Vec3,
    /// Axial length.
    pub length: Real,
    /// Radius at s = 0.
    pub radius0: Real,
    /// Radius at s = length.
    pub radius1: Real,
    /// [`flags::CAP_START`] / [`flags::CAP_END`] bits.
    pub caps: u32,
}

impl WallObject {
    /// A still object of kind `kind`, active forever, with the rest pose written; shape
    /// fields zero.
    pub const fn still(kind: u32, flags: u32) -> WallObject {
        WallObject {
            kind,
            flags,
            first: 0,
            count: 0,
            edges: 0,
            cells: 0,
            grid_dims: [0; 3],
            reserved: 0,
            origin: [0.0; 3],
            omega: 0.0,
            axis: [0.0, 0.0, 1.0],
            t_on: 0.0,
            velocity: [0.0; 3],
            t_off: Real::INFINITY,
            base: [0.0; 3],
            length: 0.0,
            dir: [0.0, 0.0, 1.0],
            radius0: 0.0,
            rotation: [1.0, 0.0, 0.0, 0.0],
            centre: [0.0; 3],
            radius1: 0.0,
            grid_origin: [0.0; 3],
            grid_inv_cell: 0.0,
        }
    }

    /// `true` while the object exists: `t_on <= t < t_off`.
    #[inline(always)]
    pub fn is_active(&self, t: Real) -> bool {
        t >= self.t_on && t < self.t_off
    }

    /// The pose the host wrote for the current step.
    #[inline(always)]
    pub fn pose(&self) -> Pose {
        let [w, x, y, z] = self.rotation;
        Pose { rotation: Quat { w, x, y, z }, centre: Vec3::from3(self.centre), origin: Vec3::from3(self.origin) }
    }

    /// The angular velocity vector `omega * axis` (rad/s). The axis turns about itself, so
    /// it is the same in the rest frame and in the world.
    #[inline(always)]
    pub fn angular_velocity(&self) -> Vec3 {
        Vec3::from3(self.axis) * self.omega
    }

    /// Velocity of the wall material at world point `p` now: `omega x (p - centre) + v`.
    #[inline(always)]
    pub fn wall_velocity(&self, p: Vec3) -> Vec3 {
        self.angular_velocity().cross(p - Vec3::from3(self.centre)) + Vec3::from3(self.velocity)
    }

    /// The same, from a contact's lever arm `arm_j = p - centre`.
    #[inline(always)]
    pub fn wall_velocity_at_arm(&self, arm_j: Vec3) -> Vec3 {
        self.angular_velocity().cross(arm_j) + Vec3::from3(self.velocity)
    }

    /// Cylinder view of the shape fields (rest frame).
    #[inline(always)]
    pub fn cylinder(&self) -> Cylinder {
        Cylinder {
            base: Vec3::from3(self.base),
            dir: Vec3::from3(self.dir),
            length: self.length,
            radius: self.radius0,
            caps: self.flags & (flags::CAP_START | flags::CAP_END),
        }
    }

    /// Frustum view of the shape fields (rest frame).
    #[inline(always)]
    pub fn frustum(&self) -> Frustum {
        Frustum {
            base: Vec3::from3(self.base),
            dir: Vec3::from3(self.dir),
            length: self.length,
            radius0: self.radius0,
            radius1: self.radius1,
            caps: self.flags & (flags::CAP_START | flags::CAP_END),
        }
    }

    /// `true` when the host marked the object as existing now ([`flags::ACTIVE`]).
    #[inline(always)]
    pub fn active(&self) -> bool {
        self.flags & flags::ACTIVE != 0
    }

    /// `true` when the object moves (turns or translates): its pose changes every step.
    #[inline(always)]
    pub fn moves(&self) -> bool {
        self.omega != 0.0 || self.velocity != [0.0; 3]
    }

    /// `true` for two-sided polygons and meshes.
    #[inline(always)]
    pub fn two_sided(&self) -> bool {
        self.flags & flags::TWO_SIDED != 0
    }

    /// Host only: writes the pose at time `t` into `rotation` and `centre`, computed in f64
    /// (`angle = omega (t - t_on)`, `q = [cos(angle/2), axis sin(angle/2)]`) and rounded.
    #[cfg(not(target_arch = "nvptx64"))]
    pub fn set_time(&mut self, t: f64) {
        let tau = t - f64::from(self.t_on);
        let half = 0.5 * f64::from(self.omega) * tau;
        let (s, c) = half.sin_cos();
        let a = self.axis.map(f64::from);
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let k = if n > 0.0 { s / n } else { 0.0 };
        self.rotation = [c as Real, (a[0] * k) as Real, (a[1] * k) as Real, (a[2] * k) as Real];
        for i in 0..3 {
            self.centre[i] = (f64::from(self.origin[i]) + f64::from(self.velocity[i]) * tau) as Real;
        }
    }

    /// Host only: pose and [`flags::ACTIVE`] at time `t` (f64, so the window stays sharp
    /// however long the run). Returns `true` when anything the kernels read changed.
    #[cfg(not(target_arch = "nvptx64"))]
    pub fn update(&mut self, t: f64) -> bool {
        let before = *self;
        if self.moves() {
            self.set_time(t);
        }
        let on = t >= f64::from(self.t_on) && t < f64::from(self.t_off);
        self.flags = if on { self.flags | flags::ACTIVE } else { self.flags & !flags::ACTIVE };
        *self != before
    }
}

/// The object tables besides the rows: the polygon vertex table (constant memory), the mesh
/// table (triangles and edge rows, global memory) and the mesh cell table (global memory).
/// Bad ranges into them read as empty, never panic.
#[derive(Clone, Copy, Debug)]
pub struct ObjectTables<'a> {
    /// Polygon vertices.
    pub verts: &'a [[Real; 4]],
    /// Per mesh its triangles, then its edge rows.
    pub mesh: &'a [MeshTriangle],
    /// Per mesh its grid ([`mesh_cell`]).
    pub cells: &'a [u32],
}

/// What one cell of a mesh's grid lists: the triangles (indices into the mesh's `count`
/// triangles) and edge rows (into its `edges` rows) that a particle whose centre is in the
/// cell can touch, each list ascending, so that testing them gives the same contacts in
/// the same order as testing every triangle and edge.
#[derive(Clone, Copy, Debug)]
pub struct MeshCell<'a> {
    /// Triangle indices, ascending.
    pub tris: &'a [u32],
    /// Edge row indices, ascending.
    pub edges: &'a [u32],
}

impl MeshCell<'_> {
    /// Nothing listed (a centre outside the grid, or an object that is no mesh).
    pub const EMPTY: MeshCell<'static> = MeshCell { tris: &[], edges: &[] };
}

/// The cell of mesh `obj`'s grid that holds the rest-frame point `xr` (a particle centre),
/// [`MeshCell::EMPTY`] outside the grid.
///
/// The grid (built on the host, `host/src/objects/grid.rs`) covers the mesh's bounding box
/// grown by the farthest a particle can reach; cell `c` (x fastest) lists every triangle and
/// edge row within that reach of the cell's box. Its entries in `cells`, from `obj.cells`:
/// `cells[obj.cells + 2c]` is where its triangle list starts, `cells[obj.cells + 2c + 1]`
/// where its edge list starts (the triangle list's end), `cells[obj.cells + 2c + 2]` where
/// its edge list ends; the lists themselves are elsewhere in `cells`.
#[inline(always)]
pub fn mesh_cell<'a>(obj: &WallObject, cells: &'a [u32], xr: Vec3) -> MeshCell<'a> {
    let [nx, ny, nz] = obj.grid_dims;
    let f = (xr - Vec3::from3(obj.grid_origin)) * obj.grid_inv_cell;
    // Written so that NaN falls outside too.
    let inside = f.x >= 0.0 && f.y >= 0.0 && f.z >= 0.0 && f.x < nx as Real && f.y < ny as Real && f.z < nz as Real;
    if !inside {
        return MeshCell::EMPTY;
    }
    // 0 <= f < dims: truncation is the floor, below dims.
    let c = f.x as usize + nx as usize * (f.y as usize + ny as usize * f.z as usize);
    let k = (obj.cells as usize).saturating_add(2 * c);
    let (Some(&t0), Some(&e0), Some(&e1)) = (cells.get(k), cells.get(k + 1), cells.get(k + 2)) else {
        return MeshCell::EMPTY;
    };
    MeshCell {
        tris: cells.get(t0 as usize..e0 as usize).unwrap_or(&[]),
        edges: cells.get(e0 as usize..e1 as usize).unwrap_or(&[]),
    }
}

/// The grid cell of a particle centre `x` (world) for object `obj` in its current pose:
/// [`mesh_cell`] for meshes, [`MeshCell::EMPTY`] for other kinds (they need none).
#[inline(always)]
pub fn object_cell<'a>(obj: &WallObject, cells: &'a [u32], x: Vec3) -> MeshCell<'a> {
    if obj.kind == kind::MESH {
        mesh_cell(obj, cells, obj.pose().to_rest(x))
    } else {
        MeshCell::EMPTY
    }
}

/// Rim rows per block of the cylinder / cone rim cull ([`crate::narrow_phase::dispatch::poly_edge_contacts_object`]);
/// the host writes a multiple of it per rim, at least 2 blocks.
pub const RIM_BLOCK: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narrow_phase::dispatch::contact_sphere_object;
    use crate::narrow_phase::NO_CONTACT;

    fn close(a: Vec3, b: Vec3, tol: Real) -> bool {
        (a - b).length() <= tol
    }

    /// A drum of radius 1 along z, turning at 2 rad/s about its own axis.
    fn drum() -> WallObject {
        let mut d = WallObject::still(kind::CYLINDER, flags::CAP_START | flags::CAP_END);
        d.origin = [0.0, 0.0, 0.0];
        d.axis = [0.0, 0.0, 1.0];
        d.omega = 2.0;
        d.base = [0.0, 0.0, -0.5];
        d.dir = [0.0, 0.0, 1.0];
        d.length = 1.0;
        d.radius0 = 1.0;
        d
    }

    #[test]
    fn table_rows_have_the_documented_sizes() {
        // Ten u32 and 32 floats: 168 bytes in f32, 296 in f64.
        assert_eq!(core::mem::size_of::<WallObject>(), 40 + 32 * core::mem::size_of::<Real>());
        assert_eq!(core::mem::size_of::<MeshTriangle>(), 12 * core::mem::size_of::<Real>());
    }

    #[test]
    fn drum_wall_velocity_is_omega_cross_r() {
        let mut d = drum();
        d.set_time(0.3);
        // omega = 2 z, r = (1, 0, 0.2): omega x r = (0, 2, 0); the axial offset adds nothing.
        assert_eq!(d.wall_velocity(Vec3::new(1.0, 0.0, 0.2)), Vec3::new(0.0, 2.0, 0.0));
        assert_eq!(d.wall_velocity(Vec3::new(0.0, -1.0, 0.0)), Vec3::new(2.0, 0.0, 0.0));
        // A drum that also translates along x at 0.5 m/s: centre(t) moves, v adds.
        d.velocity = [0.5, 0.0, 0.0];
        d.set_time(2.0);
        assert_eq!(d.centre, [1.0, 0.0, 0.0]);
        assert_eq!(d.wall_velocity(Vec3::new(2.0, 0.0, 0.0)), Vec3::new(0.5, 2.0, 0.0));
    }

    #[test]
    fn posed_point_at_time_t_matches_hand_result() {
        // Rotation centre (1, 2, 0), axis z, omega = pi/2 rad/s, velocity (0, 0, 1), t_on = 1.
        // At t = 2: a quarter turn and 1 m up. The rest point (2, 2, 0) is 1 m along +x from
        // the centre; a quarter turn about z takes it to +y: (1, 3, 1).
        let mut o = WallObject::still(kind::POLYGON, 0);
        o.origin = [1.0, 2.0, 0.0];
        o.omega = crate::math::consts::FRAC_PI_2;
        o.velocity = [0.0, 0.0, 1.0];
        o.t_on = 1.0;
        o.set_time(2.0);
        let pose = o.pose();
        // Tolerance 1e-6 m: Real rounding of cos/sin(pi/4) and two quaternion rotations.
        assert!(close(pose.to_world(Vec3::new(2.0, 2.0, 0.0)), Vec3::new(1.0, 3.0, 1.0), 1e-6));
        assert!(close(pose.to_rest(Vec3::new(1.0, 3.0, 1.0)), Vec3::new(2.0, 2.0, 0.0), 1e-6));
        // At t_on the pose is the rest pose, exactly.
        o.set_time(1.0);
        assert_eq!(o.pose().to_world(Vec3::new(2.0, 2.0, 0.0)), Vec3::new(2.0, 2.0, 0.0));
        assert!(o.is_active(1.0) && !o.is_active(0.999));
        o.t_off = 3.0;
        assert!(o.is_active(2.999) && !o.is_active(3.0));
    }

    #[test]
    fn rotated_square_plate_contact_is_mapped_back_to_the_world() {
        // A 2 x 2 square in the z = 0 plane centred on the origin, front +z. A quarter turn
        // about x (through the origin) stands it up in the y = 0 plane, front -y.
        let verts = [[-1.0, -1.0, 0.0, 0.0], [1.0, -1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0]];
        let mut o = WallObject::still(kind::POLYGON, 0);
        o.count = 4;
        o.axis = [1.0, 0.0, 0.0];
        o.omega = crate::math::consts::FRAC_PI_2;
        o.set_time(1.0);
        // R = quarter turn about x: (x, y, z) -> (x, -z, y); the front normal +z -> -y.
        let mut out = [NO_CONTACT; MAX_OBJECT_CONTACTS];
        let n = contact_sphere_object(
            &o,
            &ObjectTables { verts: &verts, mesh: &[], cells: &[] },
            Vec3::new(0.5, -0.25, 0.3),
            0.5,
            &mut out,
        );
        assert_eq!(n, 1);
        let c = out[0];
        // Tolerance 1e-6: Real rotation rounding.
        assert!(close(c.normal, Vec3::new(0.0, -1.0, 0.0), 1e-6), "{c:?}");
        assert!((c.depth - 0.25).abs() < 1e-6);
        assert!(close(c.arm_i, Vec3::new(0.0, 0.5, 0.0), 1e-6));
        // Contact point (0.5, 0, 0.3) on the plate, relative to the centre (origin).
        assert!(close(c.arm_j, Vec3::new(0.5, 0.0, 0.3), 1e-6), "{c:?}");
        // Wall velocity there: omega x arm_j = (pi/2, 0, 0) x (0.5, 0, 0.3) = (0, -0.3 pi/2, 0).
        let v = o.wall_velocity_at_arm(c.arm_j);
        assert!(close(v, Vec3::new(0.0, -0.3 * crate::math::consts::FRAC_PI_2, 0.0), 1e-6), "{v:?}");
    }

    #[test]
    fn drum_object_contacts_side_in_world() {
        let mut d = drum();
        d.set_time(0.7);
        let mut out = [NO_CONTACT; MAX_OBJECT_CONTACTS];
        // Sphere r = 0.1 at (0, 0.95, 0): side overlap 0.05, normal towards the axis -y.
        let n = contact_sphere_object(
            &d,
            &ObjectTables { verts: &[], mesh: &[], cells: &[] },
            Vec3::new(0.0, 0.95, 0.0),
            0.1,
            &mut out,
        );
        assert_eq!(n, 1);
        // Tolerance 1e-6: the point is rotated into the rest frame and back.
        assert!(close(out[0].normal, Vec3::new(0.0, -1.0, 0.0), 1e-6), "{:?}", out[0]);
        assert!((out[0].depth - 0.05).abs() < 1e-6);
        assert!(close(out[0].arm_j, Vec3::new(0.0, 1.0, 0.0), 1e-6));
        assert!(close(d.wall_velocity_at_arm(out[0].arm_j), Vec3::new(-2.0, 0.0, 0.0), 1e-6));
    }
}
