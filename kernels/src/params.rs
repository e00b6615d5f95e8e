//! Parameters shared by host and device, `#[repr(C)]` so both sides agree on the bytes.
//!
//! [`Geometry`] is the per-scene table (particle types, contact pairs, walls) that the GPU
//! keeps in constant memory, as the paper does; [`StepParams`] travels by value with every
//! launch (it changes when the grid is rebuilt).

/// Largest number of particle types in one scene.
pub const MAX_TYPES: usize = 8;
/// Largest number of planes (a box counts six).
pub const MAX_PLANES: usize = 32;

/// Per particle-type constants.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct TypeParams {
    /// Sphere radius (m).
    pub radius: f32,
    /// 1 / mass (1/kg).
    pub inv_mass: f32,
    /// 1 / moment of inertia (sphere: 1 / (2/5 m r^2)).
    pub inv_inertia: f32,
    /// Padding to 16 bytes.
    pub _pad: f32,
}

/// Contact models.
pub mod model {
    /// Linear spring-dashpot: constants are used as they are.
    pub const LINEAR: u32 = 0;
    /// Hertz-Mindlin: `kn`, `kt` are multiplied by sqrt(depth), `gamma_n`, `gamma_t` by
    /// depth^(1/4) (EDEM's velocity-independent restitution form).
    pub const HERTZ_MINDLIN: u32 = 1;
}

/// Contact constants of one pair of particle types (or a type and a wall), resolved on the
/// host in f64 from the scene's materials, so kernels never take a logarithm.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct PairParams {
    /// Normal stiffness: k_n (N/m) for the linear model, 4/3 E* sqrt(R*) for Hertz.
    pub kn: f32,
    /// Normal damping: gamma_n (N s/m) for the linear model, its depth^(1/4) coefficient
    /// 2 sqrt(5/6) (-beta) sqrt(2 E* sqrt(R*) m*) for Hertz.
    pub gamma_n: f32,
    /// Tangential stiffness: k_t (N/m) linear, 8 G* sqrt(R*) Hertz; 0 disables the spring.
    pub kt: f32,
    /// Tangential damping (as `gamma_n`).
    pub gamma_t: f32,
    /// Coulomb friction coefficient mu; 0 disables the tangential force.
    pub mu: f32,
    /// [`model`] constant.
    pub model: u32,
    /// Rolling resistance: mu_r R* (m); the torque is this times |F_n| against the
    /// relative rotation. 0 disables it.
    pub roll: f32,
    /// Padding to 32 bytes.
    pub _pad: f32,
}

impl PairParams {
    /// No interaction.
    pub const NONE: PairParams =
        PairParams { kn: 0.0, gamma_n: 0.0, kt: 0.0, gamma_t: 0.0, mu: 0.0, model: model::LINEAR, roll: 0.0, _pad: 0.0 };
}

/// An infinite plane: the signed distance of `x` is `normal . x - offset`, positive inside.
#[derive(Clone, Copy, Default, Debug, PartialEq)]
#[repr(C)]
pub struct Plane {
    /// Unit normal pointing into the domain.
    pub normal: [f32; 3],
    /// `normal . p` for any point p on the plane.
    pub offset: f32,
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
}

impl Geometry {
    /// An empty table (no types, no planes).
    pub const EMPTY: Geometry = Geometry {
        types: [TypeParams { radius: 0.0, inv_mass: 0.0, inv_inertia: 0.0, _pad: 0.0 }; MAX_TYPES],
        pairs: [PairParams::NONE;
            MAX_TYPES * MAX_TYPES],
        wall_pairs: [PairParams::NONE;
            MAX_TYPES * MAX_PLANES],
        planes: [Plane { normal: [0.0; 3], offset: 0.0 }; MAX_PLANES],
    };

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
}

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
    pub dt: f32,
    /// Verlet skin (m): pairs closer than r_i + r_j + skin are listed.
    pub skin: f32,
    /// [`Integrator`] as u32.
    pub integrator: u32,
    /// Number of grid cells (nx * ny * nz).
    pub n_cells: u32,
    /// Gravity (m/s^2).
    pub gravity: [f32; 3],
    /// 1 / cell size (1/m).
    pub inv_cell: f32,
    /// Lower corner of the grid (m).
    pub grid_origin: [f32; 3],
    /// Distance between consecutive slots of one particle in the contact arrays.
    pub slot_stride: u32,
    /// Cells per axis.
    pub grid_dims: [u32; 3],
    /// Distance between the same slot of consecutive particles. Both backends use
    /// slot-major (`slot_stride = n`, 1): it coalesces GPU threads, and on the CPU it
    /// measured faster than particle-major (1, `slots`) too.
    pub part_stride: u32,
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
    /// `true` when rotation is integrated.
    #[inline(always)]
    pub fn rotation(&self) -> bool {
        self.flags & flags::ROTATION != 0
    }
}
