//! Device-layout views of the particle and contact arrays (structure of arrays).
//!
//! Raw pointers, so the same struct describes device memory (passed by value to a
//! kernel) and host memory (the CPU backend). Per-particle records are four lanes (16 bytes in f32) for
//! vector loads; per-contact arrays are slot-major (`slot * n + i`) so that neighbouring
//! threads touch neighbouring addresses.

use crate::math::{untag, Real};

/// The particle state and the contact lists, as seen by one launch.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct Particles {
    /// x, y, z (m), radius (m).
    pub pos: *mut [Real; 4],
    /// vx, vy, vz (m/s), particle type index as `Real::from_bits`.
    pub vel: *mut [Real; 4],
    /// Angular velocity (rad/s), w unused.
    pub omega: *mut [Real; 4],
    /// Orientation (body -> world) as a unit quaternion `[w, x, y, z]`; identity for
    /// spheres, and only read or written in scenes with polyhedra (null in other scenes:
    /// the backends hold no orientations there).
    pub orient: *mut [Real; 4],
    /// Velocity estimate at the time of the positions (see `integrate`), type in w: what
    /// velocity-dependent forces use.
    pub vel_sync: *mut [Real; 4],
    /// Angular velocity estimate at the time of the positions.
    pub omega_sync: *mut [Real; 4],
    /// Total force on the particle (N) from the last force stage, w = max overlap ratio.
    pub force: *mut [Real; 4],
    /// Total torque (N m) from the last force stage.
    pub torque: *mut [Real; 4],
    /// Position at the last neighbour-list build (Verlet skin check).
    pub x_ref: *mut [Real; 4],
    /// Global particle id (stable across re-sorting).
    pub id: *mut u32,
    /// Tangential spring of each particle-wall contact, `row * n + i`: row `plane` for
    /// planes, then `n_planes + object * MAX_OBJECT_CONTACTS + contact` for objects.
    pub wall_xi: *mut [Real; 4],
    /// Mesh triangles of all mesh objects (rest frame, read only), `StepParams::n_triangles`.
    pub triangles: *const crate::objects::MeshTriangle,
    /// The mesh grids (`crate::objects::mesh_cell`; read only), `StepParams::n_mesh_cells`.
    pub mesh_cells: *const u32,
    /// Load of each particle on each object, written by force stages with
    /// `flags::OBJECT_LOADS`: row `2 * object` the force on the object (N), row
    /// `2 * object + 1` the torque on it about its current rotation centre (N m);
    /// `row * n + i`. The host sums over particles in index order (no float atomics).
    pub object_load: *mut [Real; 4],
    /// Each object's force and torque on each particle from the object pass (GPU only;
    /// `force::object_pass`, rows as `object_load`), for the force stage to add.
    pub object_force: *mut [Real; 4],
    /// The neighbour (Verlet) list and its contact history.
    pub contacts: Contacts,
}

/// A neighbour list with per-slot contact history.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct Contacts {
    /// Number of listed neighbours of each particle.
    pub count: *mut u32,
    /// Neighbour index (into the current particle order), `slot * n + i`.
    pub nbr: *mut u32,
    /// Contact history of the slot, `slot * n + i`: x, y, z the tangential spring (m), w
    /// the global id of the partner as [`crate::math::tag`] (one 16-byte record instead
    /// of a separate id array: the id is read with the spring anyway).
    pub hist: *mut [Real; 4],
    /// Bit `w` set: plane `w` is out of the particle's reach until the next build and its
    /// spring is zero, so the force stage skips it (`broad_phase::far_planes`). Zero, every
    /// plane evaluated, until a build writes it.
    pub far_planes: *mut u32,
}

/// The history rows of a neighbour list without the neighbour indices: what the
/// neighbour build reads back (partner ids and springs) to carry the springs over.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct History {
    /// Number of rows of each particle.
    pub count: *mut u32,
    /// As [`Contacts::hist`].
    pub hist: *mut [Real; 4],
}

// The arrays are shared by every thread, but each thread writes only its own particle's
// entries (gather, never scatter), so concurrent use is race-free by construction. The one
// exception, the CPU's half force evaluation, also writes the partner's slot of each pair
// its particle leads: every slot still has exactly one writer.
unsafe impl Send for Particles {}
unsafe impl Sync for Particles {}
unsafe impl Send for Contacts {}
unsafe impl Sync for Contacts {}
unsafe impl Send for History {}
unsafe impl Sync for History {}

/// A four-lane record as the GPU moves it: one 16-byte vector load or store (two in f64)
/// instead of one per lane, which is what `[Real; 4]`, aligned to a lane only, compiles
/// to. The device arrays start where cuMemAlloc puts them (256-byte aligned) and hold
/// whole records, so every record there is aligned; host arrays promise lane alignment
/// only, so the CPU reads them as they are.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
pub struct Record(pub [Real; 4]);

/// Record `*p` (see [`Record`]).
///
/// # Safety
/// As `*p`; on the GPU `p` also points into a device array of records.
#[inline(always)]
pub unsafe fn ld4(p: *const [Real; 4]) -> [Real; 4] {
    #[cfg(target_arch = "nvptx64")]
    return (*p.cast::<Record>()).0;
    #[cfg(not(target_arch = "nvptx64"))]
    return *p;
}

/// Writes record `*p` (see [`Record`]).
///
/// # Safety
/// As [`ld4`].
#[inline(always)]
pub unsafe fn st4(p: *mut [Real; 4], v: [Real; 4]) {
    #[cfg(target_arch = "nvptx64")]
    p.cast::<Record>().write(Record(v));
    #[cfg(not(target_arch = "nvptx64"))]
    p.write(v);
}

impl Particles {
    /// Type index of particle `i`.
    ///
    /// # Safety
    /// `i` is below the particle count the arrays were made for.
    #[inline(always)]
    pub unsafe fn ptype(&self, i: usize) -> u32 {
        untag(ld4(self.vel.add(i))[3])
    }
}
