//! Parameters shared by host and device, `#[repr(C)]` so both sides agree on the bytes.
//!
//! [`Geometry`] is the per-scene table (particle types, contact pairs, walls, boundary
//! objects) that the GPU
//! keeps in constant memory, as the paper does; [`StepParams`] travels by value with every
//! launch (it changes when the grid is rebuilt).

use crate::math::Real;
use crate::objects::{WallObject, MAX_OBJECTS, MAX_OBJECT_CONTACTS, MAX_OBJECT_VERTS};

/// Largest number of particle types in one scene.
pub const MAX_TYPES: usize = 8;
/// Largest number of planes (a box counts six).
pub const MAX_PLANES: usize = 32;
/// Polyhedron vertices over all types of a scene (constant memory holds them all): 512
/// in f32, 256 in f64, where each takes twice the bytes of the 64 KiB bank.
pub const MAX_POLY_VERTS: usize = 2048 / core::mem::size_of::<Real>();
/// Polyhedron faces over all types (512 in f32, 256 in f64).
pub const MAX_POLY_FACES: usize = 2048 / core::mem::size_of::<Real>();
/// Polyhedron edges over all types (1024 in f32, 512 in f64: with Euler's E = V + F - 2,
/// as many as the vertex and face tables allow).
pub const MAX_POLY_EDGES: usize = 4096 / core::mem::size_of::<Real>();
/// Entries of all face vertex loops over all types (the sum of the faces' vertex counts).
pub const MAX_POLY_LOOP: usize = 2048;

/// Particle shape kinds ([`TypeParams::shape`]).
pub mod shape {
    /// A sphere of radius [`super::TypeParams::radius`].
    pub const SPHERE: u32 = 0;
    /// A convex polyhedron: the type's [`super::PolyShape`] in [`super::Geometry::polys`].
    pub const POLYHEDRON: u32 = 1;
}

/// Per particle-type constants.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct TypeParams {
    /// Sphere radius, or a polyhedron's bounding radius about its centre of mass (m): what
    /// the broad phase sees.
    pub radius: Real,
    /// 1 / mass (1/kg).
    pub inv_mass: Real,
    /// [`shape`] constant.
    pub shape: u32,
    /// Padding to 16 bytes.
    pub _pad: Real,
    /// 1 / principal moments of inertia, body frame (sphere: all 1 / (2/5 m r^2)).
    pub inv_inertia: [Real; 3],
    /// Padding to 32 bytes.
    pub _pad2: Real,
}

/// Where one polyhedral type's tables sit in [`Geometry`]'s shared arrays. Vertices are
/// in the body frame: about the centre of mass, along the principal axes of inertia.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct PolyShape {
    /// First vertex in `poly_verts`.
    pub vert_start: u32,
    /// Number of vertices.
    pub n_verts: u32,
    /// First face in `poly_faces` and `poly_face_loops`.
    pub face_start: u32,
    /// Number of faces.
    pub n_faces: u32,
    /// First edge in `poly_edges`.
    pub edge_start: u32,
    /// Number of edges.
    pub n_edges: u32,
    /// First entry in `poly_loops`.
    pub loop_start: u32,
    /// Number of entries in `poly_loops`.
    pub n_loop: u32,
}

/// One polyhedron's tables as slices (body frame). Indices are relative to the shape:
/// `edges` and `loops` index `verts`, `face_loops[f] = [start, len]` indexes `loops`.
#[derive(Clone, Copy, Debug)]
pub struct PolyView<'a> {
    /// Vertices x, y, z (w unused).
    pub verts: &'a [[Real; 4]],
    /// Face planes: outward unit normal x, y, z and offset w; inside is `n . x <= w`.
    pub faces: &'a [[Real; 4]],
    /// Each face's vertex loop (counter-clockwise seen from outside) in `loops`.
    pub face_loops: &'a [[u16; 2]],
    /// Vertex indices of all faces' loops.
    pub loops: &'a [u16],
    /// Edges: vertex indices i and j, then the faces whose loops run i -> j and j -> i
    /// (see [`crate::narrow_phase::edge_faces`]), so the contact test never searches.
    pub edges: &'a [[u16; 4]],
}

/// Contact models: the law in the low bit, options above it (one word, which the force
/// kernel reads once).
pub mod model {
    /// Linear spring-dashpot: constants are used as they are.
    pub const LINEAR: u32 = 0;
    /// Hertz-Mindlin: `kn`, `kt` are multiplied by sqrt(depth), `gamma_n`, `gamma_t` by
    /// depth^(1/4) (EDEM's velocity-independent restitution form).
    pub const HERTZ_MINDLIN: u32 = 1;
    /// The law's bits.
    pub const LAW: u32 = 1;
    /// Option: the normal dashpot may pull (the raw viscoelastic force); without it the
    /// normal force is clamped at zero. The damping constants are resolved for the one
    /// chosen, so that a binary collision gives the scene's restitution either way.
    pub const TENSION: u32 = 2;
}

/// Contact constants of one pair of particle types (or a type and a wall), resolved on the
/// host in f64 from the scene's materials, so kernels never take a logarithm.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct PairParams {
    /// Normal stiffness: k_n (N/m) for the linear model, 4/3 E* sqrt(R*) for Hertz.
    pub kn: Real,
    /// Normal damping: gamma_n (N s/m) for the linear model, its depth^(1/4) coefficient
    /// 2 sqrt(5/6) (-beta) sqrt(2 E* sqrt(R*) m*) for Hertz.
    pub gamma_n: Real,
    /// Tangential stiffness: k_t (N/m) linear, 8 G* sqrt(R*) Hertz; 0 disables the spring.
    pub kt: Real,
    /// Tangential damping (as `gamma_n`).
    pub gamma_t: Real,
    /// Coulomb friction coefficient mu; 0 disables the tangential force.
    pub mu: Real,
    /// [`model`] law, with its option bits.
    pub model: u32,
    /// Rolling resistance: mu_r R* (m); the torque is this times |F_n| against the
    /// relative rotation. 0 disables it.
    pub roll: Real,
    /// Padding to 32 bytes.
    pub _pad: Real,
}

impl PairParams {
    /// Hertz-Mindlin (else linear).
    #[inline(always)]
    pub fn hertz(&self) -> bool {
        self.model & model::LAW == model::HERTZ_MINDLIN
    }

    /// The normal force may be tensile ([`model::TENSION`]).
    #[inline(always)]
    pub fn tension(&self) -> bool {
        self.model & model::TENSION != 0
    }

    /// No interaction.
    pub const NONE: PairParams = PairParams {
        kn: 0.0,
        gamma_n: 0.0,
        kt: 0.0,
        gamma_t: 0.0,
        mu: 0.0,
        model: model::LINEAR,
        roll: 0.0,
        _pad: 0.0,
    };
}

/// An infinite plane: the signed distance of `x` is `normal . x - offset`, positive inside.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct Plane {
    /// Unit normal pointing into the domain.
    pub normal: [Real; 3],
    /// `normal . p` for any point p on the plane.
    pub offset: Real,
}

/// Per-scene tables; the GPU holds one copy in constant memory (`GEOM`).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct Geometry {
    /// Particle types.
    pub types: [TypeParams; MAX_TYPES],
    /// Type-type contact constants, `pairs[a * MAX_TYPES + b]` (symmetric).
    pub pairs: [PairParams; MAX_TYPES * MAX_TYPES],
    /// Type-plane contact constants, `wall_pairs[plane * MAX_TYPES + type]`.
    pub wall_pairs: [PairParams; MAX_TYPES * MAX_PLANES],
    /// Planes.
    pub planes: [Plane; MAX_PLANES],
    /// Polyhedral shape of each type (unused for spheres).
    pub polys: [PolyShape; MAX_TYPES],
    /// Vertices of all polyhedral types.
    pub poly_verts: [[Real; 4]; MAX_POLY_VERTS],
    /// Face planes of all polyhedral types.
    pub poly_faces: [[Real; 4]; MAX_POLY_FACES],
    /// Face loops of all polyhedral types.
    pub poly_face_loops: [[u16; 2]; MAX_POLY_FACES],
    /// Loop entries of all polyhedral types.
    pub poly_loops: [u16; MAX_POLY_LOOP],
    /// Edges of all polyhedral types.
    pub poly_edges: [[u16; 4]; MAX_POLY_EDGES],
    /// Boundary objects (see [`crate::objects`]); the host rewrites the rows of moving
    /// objects (pose) and of objects switching on or off before a force stage.
    pub objects: [WallObject; MAX_OBJECTS],
    /// Polygon vertices of all polygon objects (rest frame).
    pub object_verts: [[Real; 4]; MAX_OBJECT_VERTS],
    /// Type-object contact constants, `object_pairs[object * MAX_TYPES + type]`.
    pub object_pairs: [PairParams; MAX_TYPES * MAX_OBJECTS],
}

impl Geometry {
    /// An empty table (no types, no planes).
    pub const EMPTY: Geometry = Geometry {
        types: [TypeParams {
            radius: 0.0,
            inv_mass: 0.0,
            shape: shape::SPHERE,
            _pad: 0.0,
            inv_inertia: [0.0; 3],
            _pad2: 0.0,
        }; MAX_TYPES],
        pairs: [PairParams::NONE; MAX_TYPES * MAX_TYPES],
        wall_pairs: [PairParams::NONE; MAX_TYPES * MAX_PLANES],
        planes: [Plane { normal: [0.0; 3], offset: 0.0 }; MAX_PLANES],
        polys: [PolyShape {
            vert_start: 0,
            n_verts: 0,
            face_start: 0,
            n_faces: 0,
            edge_start: 0,
            n_edges: 0,
            loop_start: 0,
            n_loop: 0,
        }; MAX_TYPES],
        poly_verts: [[0.0; 4]; MAX_POLY_VERTS],
        poly_faces: [[0.0; 4]; MAX_POLY_FACES],
        poly_face_loops: [[0; 2]; MAX_POLY_FACES],
        poly_loops: [0; MAX_POLY_LOOP],
        poly_edges: [[0; 4]; MAX_POLY_EDGES],
        objects: [WallObject::still(0, 0); MAX_OBJECTS],
        object_verts: [[0.0; 4]; MAX_OBJECT_VERTS],
        object_pairs: [PairParams::NONE; MAX_TYPES * MAX_OBJECTS],
    };

    /// The tables of polyhedral type `t` as slices.
    ///
    /// The ranges are validated on the host (inside the arrays); building the slices with
    /// raw parts keeps bounds-check panics out of the PTX.
    #[inline(always)]
    pub fn poly(&self, t: u32) -> PolyView<'_> {
        let s = unsafe { self.polys.get_unchecked(t as usize & (MAX_TYPES - 1)) };
        unsafe {
            PolyView {
                verts: core::slice::from_raw_parts(
                    self.poly_verts.as_ptr().add(s.vert_start as usize),
                    s.n_verts as usize,
                ),
                faces: core::slice::from_raw_parts(
                    self.poly_faces.as_ptr().add(s.face_start as usize),
                    s.n_faces as usize,
                ),
                face_loops: core::slice::from_raw_parts(
                    self.poly_face_loops.as_ptr().add(s.face_start as usize),
                    s.n_faces as usize,
                ),
                loops: core::slice::from_raw_parts(
                    self.poly_loops.as_ptr().add(s.loop_start as usize),
                    s.n_loop as usize,
                ),
                edges: core::slice::from_raw_parts(
                    self.poly_edges.as_ptr().add(s.edge_start as usize),
                    s.n_edges as usize,
                ),
            }
        }
    }

    /// Contact constants for two particle types.
    #[inline(always)]
    pub fn pair(&self, a: u32, b: u32) -> &PairParams {
        // Type indices are validated on the host (< MAX_TYPES); the mask keeps the
        // access in bounds without a panicking branch on the GPU.
        unsafe { self.pairs.get_unchecked(((a as usize) * MAX_TYPES + b as usize) & (MAX_TYPES * MAX_TYPES - 1)) }
    }
    /// Contact constants for a particle type against a plane.
    #[inline(always)]
    pub fn wall_pair(&self, plane: usize, t: u32) -> &PairParams {
        unsafe { self.wall_pairs.get_unchecked((plane * MAX_TYPES + t as usize) % (MAX_TYPES * MAX_PLANES)) }
    }
    /// Constants of a particle type.
    #[inline(always)]
    pub fn ptype(&self, t: u32) -> &TypeParams {
        unsafe { self.types.get_unchecked(t as usize & (MAX_TYPES - 1)) }
    }
    /// A plane.
    #[inline(always)]
    pub fn plane(&self, w: usize) -> &Plane {
        unsafe { self.planes.get_unchecked(w % MAX_PLANES) }
    }
    /// A boundary object (the host keeps `o < MAX_OBJECTS`; the mask keeps it in bounds).
    #[inline(always)]
    pub fn object(&self, o: usize) -> &WallObject {
        unsafe { self.objects.get_unchecked(o & (MAX_OBJECTS - 1)) }
    }
    /// Contact constants for a particle type against an object.
    #[inline(always)]
    pub fn object_pair(&self, o: usize, t: u32) -> &PairParams {
        unsafe { self.object_pairs.get_unchecked((o * MAX_TYPES + t as usize) & (MAX_TYPES * MAX_OBJECTS - 1)) }
    }
}

// The masks above need powers of two.
const _: () = assert!(MAX_OBJECTS.is_power_of_two() && MAX_TYPES.is_power_of_two());

/// Time integration scheme, chosen per scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Integrator {
    /// x += v dt; v += a dt (the paper's; gains energy in undamped contacts).
    ForwardEuler = 0,
    /// v += a dt; x += v dt (symplectic, first order).
    SymplecticEuler = 1,
    /// Half kick, drift, force, half kick (symplectic, second order in position).
    VelocityVerlet = 2,
}

/// Feature bits of a scene: stages a scene does not need are skipped.
pub mod flags {
    /// Tangential (friction) force and its history.
    pub const FRICTION: u32 = 1;
    /// Angular velocity integration and contact torques.
    pub const ROTATION: u32 = 2;
    /// The scene has polyhedra: orientations are integrated and shapes dispatched.
    pub const POLY: u32 = 4;
    /// The force stage writes each particle's load on each object (`Particles::object_load`),
    /// for the host to sum: set only on steps whose object loads are read.
    pub const OBJECT_LOADS: u32 = 8;
    /// One step of a batch run without host round trips: the kernels record the events
    /// the host acts on and stop (`crate::status`).
    pub const BATCH: u32 = 16;
    /// The object forces were computed by the object pass (`force::object_pass`, one
    /// thread per particle and object) into `Particles::object_force`: the force stage
    /// adds them instead of computing them.
    pub const OBJECT_PASS: u32 = 32;
}

/// Everything a launch needs besides the arrays; passed by value.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct StepParams {
    /// Number of particles.
    pub n: u32,
    /// Neighbour slots per particle (capacity of the Verlet list).
    pub slots: u32,
    /// Number of active planes.
    pub n_planes: u32,
    /// [`flags`] bits.
    pub flags: u32,
    /// Time step (s).
    pub dt: Real,
    /// Verlet skin (m): pairs closer than r_i + r_j + skin are listed.
    pub skin: Real,
    /// [`Integrator`] as u32.
    pub integrator: u32,
    /// Number of grid cells (nx * ny * nz).
    pub n_cells: u32,
    /// Gravity (m/s^2).
    pub gravity: [Real; 3],
    /// 1 / cell size (1/m).
    pub inv_cell: Real,
    /// Lower corner of the grid (m).
    pub grid_origin: [Real; 3],
    /// Distance between consecutive slots of one particle in the contact arrays.
    pub slot_stride: u32,
    /// Cells per axis.
    pub grid_dims: [u32; 3],
    /// Distance between the same slot of consecutive particles. Both backends use
    /// slot-major (`slot_stride = n`, 1): it coalesces GPU threads, and on the CPU it
    /// measured faster than particle-major (1, `slots`) too.
    pub part_stride: u32,
    /// Number of boundary objects (`Geometry::objects`), active or not.
    pub n_objects: u32,
    /// Number of mesh triangles (`Particles::triangles`).
    pub n_triangles: u32,
    /// Index of this step in its batch (`flags::BATCH`; 0 otherwise).
    pub batch_step: u32,
    /// Entries of the mesh cell table (`Particles::mesh_cells`).
    pub n_mesh_cells: u32,
}

impl StepParams {
    /// `true` when the scene has friction.
    #[inline(always)]
    pub fn friction(&self) -> bool {
        self.flags & flags::FRICTION != 0
    }
    /// Index of slot `s` of particle `i` in the contact arrays.
    #[inline(always)]
    pub fn slot(&self, i: usize, s: usize) -> usize {
        s * self.slot_stride as usize + i * self.part_stride as usize
    }
    /// `true` when the scene has polyhedra.
    #[inline(always)]
    pub fn poly(&self) -> bool {
        self.flags & flags::POLY != 0
    }
    /// Rows of per-particle wall history (`Particles::wall_xi`): one per plane, then
    /// [`MAX_OBJECT_CONTACTS`] per object.
    #[inline(always)]
    pub fn wall_rows(&self) -> usize {
        self.n_planes as usize + self.n_objects as usize * MAX_OBJECT_CONTACTS
    }
    /// `true` when rotation is integrated.
    #[inline(always)]
    pub fn rotation(&self) -> bool {
        self.flags & flags::ROTATION != 0
    }
}

// The GPU keeps the whole table in one 64 KiB constant bank, in either precision.
const _: () = assert!(core::mem::size_of::<Geometry>() <= 64 * 1024, "Geometry outgrew constant memory");
