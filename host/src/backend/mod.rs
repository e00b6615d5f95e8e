//! Backends: the same pipeline stages on the CPU (rayon) or a CUDA GPU (cudarc).
//!
//! Both run the functions of `blaze_kernels`; a backend only owns the buffers and maps an
//! index range onto them. [`Stages`] is deliberately small: one method per pipeline stage.

pub mod cpu;
#[cfg(feature = "cuda")]
pub mod cuda;

use blaze_kernels::broad_phase::SortShape;
use blaze_kernels::math::Real;
use blaze_kernels::objects::WallObject;
use blaze_kernels::params::StepParams;

use crate::checkpoint::FullState;
use crate::error::Error;
use crate::world::{HostState, World};

/// Which device to run on (`--device`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DeviceChoice {
    /// The GPU when a driver and a card are present, else the CPU.
    #[default]
    Auto,
    /// The CPU backend.
    Cpu,
    /// The CUDA backend; an error when no GPU can be used.
    Cuda,
}

impl std::str::FromStr for DeviceChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(DeviceChoice::Auto),
            "cpu" => Ok(DeviceChoice::Cpu),
            "cuda" | "gpu" => Ok(DeviceChoice::Cuda),
            other => Err(format!("--device: must be one of auto, cpu, cuda; got {other:?}")),
        }
    }
}

/// The load of the particles on one boundary object.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObjectLoad {
    /// Force on the object (N).
    pub force: [f64; 3],
    /// Torque on the object about its current rotation centre (N m).
    pub torque: [f64; 3],
}

/// Sums the per-(object, particle) load rows (`2 * object` force, `2 * object + 1` torque,
/// `row * n + i`) over particles in index order, in f64.
pub(crate) fn sum_object_loads(rows: &[[Real; 4]], n: usize, n_objects: usize) -> Vec<ObjectLoad> {
    (0..n_objects)
        .map(|o| {
            let mut l = ObjectLoad::default();
            for i in 0..n {
                let (f, t) = (rows[2 * o * n + i], rows[(2 * o + 1) * n + i]);
                for d in 0..3 {
                    l.force[d] += f64::from(f[d]);
                    l.torque[d] += f64::from(t[d]);
                }
            }
            l
        })
        .collect()
}

/// Steps per second a GPU manages on a small scene whatever its size: the floor set by
/// kernel launches (steps run in batches, one status read per batch): 21,300 for the silo
/// (1,950 beads) and 22,100 for the mill (242 balls) on an H200 (docs/PERFORMANCE.md).
const GPU_SMALL_SCENE_STEPS_PER_S: f64 = 20_000.0;
/// Particle-steps per second one CPU thread manages (stepping on the pool,
/// `Simulation::on_pool`; docs/PERFORMANCE.md): spheres 2e7 (the
/// LIGGGHTS box, 66,560 beads, 2.2-2.5e7; the 512-bead quick box 2.4e7), spheres among
/// boundary objects 6e6 (the 242-ball mill 6.2e6; its lifter mesh dominates), polyhedra
/// 1.2e5 (cube bed, 2.5e5 to 4.6e5 on 2 cores since each pair is evaluated once).
const CPU_THREAD_SPHERE_STEPS_PER_S: f64 = 2e7;
const CPU_THREAD_POLY_STEPS_PER_S: f64 = 1.2e5;
const CPU_THREAD_OBJECT_STEPS_PER_S: f64 = 6e6;
/// Threads counted: two gave 1.7-1.9 times one on the small scenes of this 2-core
/// machine; more were never measured, and memory bandwidth does not grow with them.
const CPU_THREADS_COUNTED: usize = 2;

impl DeviceChoice {
    /// What `Auto` means for a scene of `n` particles (`poly`: some are polyhedra;
    /// `objects`: it has boundary objects): the CPU when it would step faster than a GPU's
    /// small-scene floor, else `Auto` (the GPU when there is one). Both backends give the
    /// same bits, so this changes only speed.
    pub fn for_scene(self, n: usize, poly: bool, objects: bool) -> DeviceChoice {
        if self != DeviceChoice::Auto {
            return self;
        }
        let per_thread = if poly {
            CPU_THREAD_POLY_STEPS_PER_S
        } else if objects {
            CPU_THREAD_OBJECT_STEPS_PER_S
        } else {
            CPU_THREAD_SPHERE_STEPS_PER_S
        };
        let threads = rayon::current_num_threads().min(CPU_THREADS_COUNTED);
        let cpu_steps_per_s = per_thread * threads as f64 / n.max(1) as f64;
        if cpu_steps_per_s > GPU_SMALL_SCENE_STEPS_PER_S {
            DeviceChoice::Cpu
        } else {
            DeviceChoice::Auto
        }
    }
}

/// Where the per-particle four-lane arrays live in a backend's one allocation of them,
/// [`StateLayout::records`] records in blocks of `n`: pos, vel, omega, vel_sync,
/// omega_sync, orient (scenes with polyhedra only: spheres never turn theirs), then the
/// wall rows (`Particles::wall_xi`), in this order and contiguous; and x_ref, in the block
/// below or above them.
///
/// So there is one set of particle arrays and no spare: at the reorder into sorted order
/// x_ref is stale (it is reset to the new positions), so its block is free. Each array
/// is gathered into the free block next to it, which frees its own block for the next
/// array; after the last one the free block is at the other end, and x_ref goes there.
/// The arrays thus slide by one block per reorder, alternately up and down, and the
/// wall rows stay contiguous.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct StateLayout {
    n: usize,
    /// Blocks that move at a reorder (all but x_ref).
    moved: usize,
    orient: bool,
    /// 1: the moved blocks start at block 1 and x_ref is block 0; 0: x_ref is the last.
    base: usize,
}

impl StateLayout {
    /// The layout for `n` particles with the launch parameters `p`.
    pub fn new(n: usize, p: &StepParams) -> Self {
        StateLayout { n, moved: 5 + p.poly() as usize + p.wall_rows(), orient: p.poly(), base: 0 }
    }

    /// Records of the whole allocation.
    pub fn records(&self) -> usize {
        (self.moved + 1) * self.n
    }

    fn block(&self, b: usize) -> usize {
        (self.base + b) * self.n
    }

    /// First record of each array.
    pub fn pos(&self) -> usize {
        self.block(0)
    }
    pub fn vel(&self) -> usize {
        self.block(1)
    }
    pub fn omega(&self) -> usize {
        self.block(2)
    }
    pub fn vel_sync(&self) -> usize {
        self.block(3)
    }
    pub fn omega_sync(&self) -> usize {
        self.block(4)
    }
    /// `None` in scenes without polyhedra (orientations are the identity there).
    pub fn orient(&self) -> Option<usize> {
        self.orient.then(|| self.block(5))
    }
    /// Row 0 of the wall springs (`row * n + i` from here).
    pub fn wall_xi(&self) -> usize {
        self.block(5 + self.orient as usize)
    }
    pub fn x_ref(&self) -> usize {
        if self.base == 1 {
            0
        } else {
            self.moved * self.n
        }
    }

    /// The first record of each array that starts from the world's state, with its
    /// contents: x_ref and the synchronous velocities start as the positions and
    /// velocities; the plane springs start at zero.
    pub fn initial<'a>(&self, s: &'a HostState) -> Vec<(usize, &'a [[Real; 4]])> {
        let mut v = vec![
            (self.pos(), &s.pos[..]),
            (self.x_ref(), &s.pos[..]),
            (self.vel(), &s.vel[..]),
            (self.vel_sync(), &s.vel[..]),
            (self.omega(), &s.omega[..]),
            (self.omega_sync(), &s.omega[..]),
        ];
        v.extend(self.orient().map(|o| (o, &s.orient[..])));
        v
    }

    /// The records of the checkpoint array `name` ([`FullState::VEC4_NAMES`] but force
    /// and torque, which are arrays of their own); `None` for orient when not held.
    pub fn span(&self, name: &str) -> Option<std::ops::Range<usize>> {
        let n = self.n;
        let (first, len) = match name {
            "pos" => (self.pos(), n),
            "vel" => (self.vel(), n),
            "omega" => (self.omega(), n),
            "vel_sync" => (self.vel_sync(), n),
            "omega_sync" => (self.omega_sync(), n),
            "orient" => (self.orient()?, n),
            "x_ref" => (self.x_ref(), n),
            "wall_xi" => (self.wall_xi(), (self.moved - 5 - self.orient as usize) * n),
            other => unreachable!("{other} is not a state array"),
        };
        Some(first..first + len)
    }

    /// The gathers of one reorder, `(from, to)` first records of a block each, in the order
    /// they must run; the layout is then the one after the reorder, where x_ref must be
    /// set to the (new) positions.
    pub fn reorder(&mut self) -> Vec<(usize, usize)> {
        let n = self.n;
        let moves = if self.base == 1 {
            (0..self.moved).map(|b| ((b + 1) * n, b * n)).collect()
        } else {
            (0..self.moved).rev().map(|b| (b * n, (b + 1) * n)).collect()
        };
        self.base = 1 - self.base;
        moves
    }
}

/// The orientation a backend reports for particles in scenes without polyhedra, which it
/// does not store.
pub(crate) const IDENTITY: [Real; 4] = [1.0, 0.0, 0.0, 0.0];

/// The capacity of the cell arrays (each of start and end) for a grid of `cells` cells:
/// grown to a power of two, so a grid that changes a little does not reallocate.
pub(crate) fn cell_capacity(cells: usize) -> usize {
    cells.next_power_of_two().max(1024)
}

/// Element counts of the arrays a backend allocates for `p.n` particles: the one source
/// of both backends' allocations and of [`ArraySizes::bytes`], the memory model.
#[derive(Clone, Debug, PartialEq)]
pub struct ArraySizes {
    /// Four-lane records of the particle state ([`StateLayout`]).
    pub state: usize,
    /// Entries of each of id, force and torque.
    pub particles: usize,
    /// Entries of each neighbour-count array (current and previous list) and of the far
    /// planes (`Contacts::far_planes`).
    pub counts: usize,
    /// Entries of each per-slot array of the current list: neighbour index, history.
    pub slots: usize,
    /// Entries of the previous list's history: none without friction (no springs to
    /// carry over to the next list).
    pub history: usize,
    /// Entries of each of the four radix-sort buffers (keys and values, twice).
    pub sort: usize,
    /// Entries of the radix histogram.
    pub histogram: usize,
    /// Entries of each scan level, for the histogram or `n` entries, whichever is longer
    /// (the pair table scans one entry per particle).
    pub scan_levels: Vec<usize>,
    /// Entries of each of the cell start and end arrays for the grid of `p`.
    pub cells: usize,
    /// Four-lane records of the per-object loads.
    pub object_load: usize,
}

impl ArraySizes {
    /// The sizes for the launch parameters `p` (its particle count, slots and grid) on a
    /// backend that sorts in the shape `sort`.
    pub fn new(p: &StepParams, sort: SortShape) -> Self {
        let n = p.n as usize;
        let hist = sort.histogram(n);
        ArraySizes {
            state: StateLayout::new(n, p).records(),
            particles: n,
            counts: n,
            slots: n * p.slots as usize,
            history: if p.friction() { n * p.slots as usize } else { 0 },
            sort: n,
            histogram: hist,
            scan_levels: cpu::scan_level_sizes(sort, hist.max(n)),
            cells: cell_capacity(p.n_cells as usize),
            object_load: 2 * p.n_objects as usize * n,
        }
    }

    /// Bytes of all the arrays (mesh tables and constant memory aside).
    pub fn bytes(&self) -> usize {
        let (r4, u) = (size_of::<[Real; 4]>(), size_of::<u32>());
        self.state * r4
            + self.particles * (u + 2 * r4)
            + 3 * self.counts * u
            + self.slots * (u + r4)
            + self.history * r4
            + 4 * self.sort * u
            + (self.histogram + self.scan_levels.iter().sum::<usize>()) * u
            + 2 * self.cells * u
            + self.object_load * r4
    }
}

/// Four-lane arrays a halo refresh copies per ghost ([`Stages::halo_pack`]): position,
/// velocity, angular velocity, force, torque and, in scenes with polyhedra, orientation.
/// These are everything the first integration half reads, so a ghost that holds its
/// owner's copy integrates to the owner's bits (`crate::decomp::halo`).
pub fn halo_arrays(p: &StepParams) -> usize {
    5 + p.poly() as usize
}

/// The status read back after a stage (see `blaze_kernels::status`).
pub use blaze_kernels::status::Status;

/// The pipeline stages a backend provides.
pub trait Stages {
    /// `"cpu"` or `"cuda"`.
    fn kind(&self) -> &'static str;
    /// The device's name (card model, or the CPU and its thread count).
    fn device_name(&self) -> String;
    /// How this backend splits the radix sort (it sizes the histogram, [`ArraySizes`]).
    fn sort_shape(&self) -> SortShape;
    /// Bytes this backend's arrays may still take: the host's available memory on the
    /// CPU ([`crate::limits::host_available`]), the device's free memory on a GPU; `None`
    /// when unknown.
    fn free_memory(&self) -> Result<Option<u64>, Error>;
    /// Allocates buffers for the world and uploads tables and particles.
    fn upload(&mut self, world: &World) -> Result<(), Error>;
    /// Resets the given status entries to their initial values.
    fn reset_status(&mut self, entries: &[usize]) -> Result<(), Error>;
    /// Waits for the device and returns the status words.
    fn read_status(&mut self) -> Result<Status, Error>;
    /// First half of the time step (integrate).
    fn integrate_pre(&mut self, p: &StepParams) -> Result<(), Error>;
    /// Broad phase, part 1: bounding box of the particle centres into the status.
    fn bbox(&mut self, p: &StepParams) -> Result<(), Error>;
    /// Broad phase, part 2: cell keys, radix sort, reorder, cell ranges, neighbour lists.
    /// The largest neighbour count goes to the status.
    fn sort_and_list(&mut self, p: &StepParams) -> Result<(), Error>;
    /// Rebuilds only the neighbour lists (after [`Stages::grow_slots`]).
    fn list_again(&mut self, p: &StepParams) -> Result<(), Error>;
    /// Grows the neighbour-list capacity to `new.slots`, keeping the history of the
    /// previous lists (laid out as `old`); the current lists are rebuilt after this.
    fn grow_slots(&mut self, old: &StepParams, new: &StepParams) -> Result<(), Error>;
    /// Contact forces (narrow phase and force models).
    fn force(&mut self, p: &StepParams) -> Result<(), Error>;
    /// `force`, `integrate_post`, then the next step's `integrate_pre` (what this default
    /// does), with the same bits. The CPU integrates in its force stage's last pass, where
    /// each particle's force is at hand, instead of reading the state twice more.
    fn force_post_pre(&mut self, p: &StepParams) -> Result<(), Error> {
        self.force(p)?;
        self.integrate_post(p)?;
        self.integrate_pre(p)
    }
    /// Replaces object rows `first .. first + rows.len()` of the geometry table (poses and
    /// activity, rewritten by the host before a force stage when they change).
    fn update_objects(&mut self, first: usize, rows: &[WallObject]) -> Result<(), Error>;
    /// Force and torque (about its rotation centre) of the particles on each object, from
    /// the last force stage run with `flags::OBJECT_LOADS`: the per-particle loads summed
    /// in f64 in particle order (deterministic).
    fn object_loads(&mut self, p: &StepParams) -> Result<Vec<ObjectLoad>, Error>;
    /// Second half of the time step.
    fn integrate_post(&mut self, p: &StepParams) -> Result<(), Error>;
    /// Copies the particle state back (in the current, sorted order).
    fn download(&mut self) -> Result<HostState, Error>;
    /// Everything a resumed run needs, in the current order (for checkpoints).
    fn save_state(&mut self, p: &StepParams) -> Result<FullState, Error>;
    /// Replaces the whole state (after [`Stages::upload`] of the same world).
    fn load_state(&mut self, p: &StepParams, s: &FullState) -> Result<(), Error>;
    /// The [`halo_arrays`] records of particles `idx` (current order), array-major
    /// (`array * idx.len() + k`): what a decomposed run sends to the subdomains that hold
    /// these particles as ghosts.
    fn halo_pack(&mut self, p: &StepParams, idx: &[u32]) -> Result<Vec<[Real; 4]>, Error>;
    /// Writes records made by [`Stages::halo_pack`] into particles `idx` (distinct).
    fn halo_unpack(&mut self, p: &StepParams, idx: &[u32], rows: &[[Real; 4]]) -> Result<(), Error>;
}

/// A backend chosen at run time.
// One per run: the size difference between the variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Backend {
    /// rayon over the host cores.
    Cpu(cpu::CpuBackend),
    /// A CUDA GPU.
    #[cfg(feature = "cuda")]
    Cuda(Box<cuda::CudaBackend>),
}

impl Backend {
    /// Opens the backend for `choice` (`auto`: the GPU when there is one, else the CPU).
    pub fn open(choice: DeviceChoice) -> Result<Backend, Error> {
        match choice {
            DeviceChoice::Cpu => Ok(Backend::Cpu(cpu::CpuBackend::new())),
            DeviceChoice::Cuda => Self::open_gpu(0),
            DeviceChoice::Auto => Self::open_gpu(0).or_else(|_| Ok(Backend::Cpu(cpu::CpuBackend::new()))),
        }
    }

    /// The CUDA backend on GPU `ordinal` (one per subdomain of a decomposed run).
    #[cfg(feature = "cuda")]
    pub fn open_gpu(ordinal: usize) -> Result<Backend, Error> {
        Ok(Backend::Cuda(Box::new(cuda::CudaBackend::on_device(ordinal)?)))
    }

    /// Without the `cuda` feature there is no GPU backend.
    #[cfg(not(feature = "cuda"))]
    pub fn open_gpu(_ordinal: usize) -> Result<Backend, Error> {
        Err(Error::NoGpu("this build has no CUDA backend (built without the `cuda` feature)".into()))
    }

    /// The backend as its stage interface.
    pub fn stages(&mut self) -> &mut dyn Stages {
        match self {
            Backend::Cpu(b) => b,
            #[cfg(feature = "cuda")]
            Backend::Cuda(b) => b.as_mut(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--device auto` on the scenes of docs/PERFORMANCE.md, whatever the number of
    /// cores: the mill (242 balls among objects) and the quick box (512 beads) step faster
    /// on one CPU thread than on a GPU; the silo (1,950 beads among objects), the paper's
    /// box (32,768 beads) and 100 polyhedra do not.
    #[test]
    fn auto_takes_the_cpu_only_for_scenes_it_steps_faster() {
        let auto = DeviceChoice::Auto;
        assert_eq!(auto.for_scene(242, false, true), DeviceChoice::Cpu);
        assert_eq!(auto.for_scene(512, false, false), DeviceChoice::Cpu);
        assert_eq!(auto.for_scene(32_768, false, false), DeviceChoice::Auto);
        assert_eq!(auto.for_scene(1950, false, true), DeviceChoice::Auto);
        assert_eq!(auto.for_scene(100, true, false), DeviceChoice::Auto);
        assert_eq!(auto.for_scene(1_000_000, false, false), DeviceChoice::Auto);
        assert_eq!(DeviceChoice::Cuda.for_scene(10, false, false), DeviceChoice::Cuda);
    }

    /// Runs the gathers of `reorder` over an allocation whose records name their array and
    /// particle, as the backends do, and checks every array against a direct gather.
    #[test]
    fn state_arrays_slide_into_the_free_block_and_stay_whole() {
        let n = 5;
        let perm = [3usize, 0, 4, 1, 2];
        for poly in [false, true] {
            let bed = crate::bench_scenes::settled_bed(n);
            let mut p = World::from_scene(&bed, &crate::world::WorldOptions { allow_large_dt: true }).unwrap().params;
            p.flags = if poly { blaze_kernels::params::flags::POLY } else { 0 };
            p.n_planes = 3;
            let mut l = StateLayout::new(n, &p);
            let names = ["pos", "vel", "omega", "vel_sync", "omega_sync", "orient", "wall_xi"];
            // Record of array `a`, particle (or wall row * n + particle) `i`.
            let rec = |a: usize, i: usize| [a as Real, i as Real, 0.0, 0.0];
            let mut state = vec![[-1.0; 4]; l.records()];
            for (a, name) in names.iter().enumerate() {
                if let Some(r) = l.span(name) {
                    for (i, k) in r.enumerate() {
                        state[k] = rec(a, i);
                    }
                }
            }
            for round in 0..3 {
                let before = l;
                for (from, to) in l.reorder() {
                    for k in 0..n {
                        state[to + k] = state[from + perm[k]];
                    }
                }
                let (pos, x_ref) = (l.pos(), l.x_ref());
                state.copy_within(pos..pos + n, x_ref);
                assert_ne!(before, l);
                for (a, name) in names.iter().enumerate() {
                    let Some(r) = l.span(name) else { continue };
                    let len = r.len();
                    let got = &state[r];
                    for k in 0..len {
                        // Each round applies `perm` once more to every block of n.
                        let (row, mut i) = (k / n, k % n);
                        for _ in 0..=round {
                            i = perm[i];
                        }
                        assert_eq!(got[k], rec(a, row * n + i), "poly {poly}, round {round}: {name}[{k}]");
                    }
                }
                assert_eq!(&state[l.x_ref()..l.x_ref() + n], &state[l.pos()..l.pos() + n]);
            }
        }
    }
}
