//! Backends: the same pipeline stages on the CPU (rayon) or a CUDA GPU (cudarc).
//!
//! Both run the functions of `blaze_kernels`; a backend only owns the buffers and maps an
//! index range onto them. [`Stages`] is deliberately small: one method per pipeline stage.

pub mod cpu;
#[cfg(feature = "cuda")]
pub mod cuda;

use blaze_kernels::math::Real;
use blaze_kernels::objects::WallObject;
use blaze_kernels::params::StepParams;
use blaze_kernels::status;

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
/// Particle-steps per second one CPU core manages: spheres 5e6 (settled bed, 1e7 on this
/// 2-core machine), polyhedra 1.2e5 (cube bed, 2.5e5 to 4.6e5 on 2 cores since each pair
/// is evaluated once), and spheres among boundary objects 7e5 (the mill: 1.4e6 on 2 cores;
/// its lifter mesh dominates).
const CPU_CORE_SPHERE_STEPS_PER_S: f64 = 5e6;
const CPU_CORE_POLY_STEPS_PER_S: f64 = 1.2e5;
const CPU_CORE_OBJECT_STEPS_PER_S: f64 = 7e5;

impl DeviceChoice {
    /// What `Auto` means for a scene of `n` particles (`poly`: some are polyhedra;
    /// `objects`: it has boundary objects): the CPU when it would step faster than a GPU's
    /// small-scene floor, else `Auto` (the GPU when there is one). Both backends give the
    /// same bits, so this changes only speed.
    pub fn for_scene(self, n: usize, poly: bool, objects: bool) -> DeviceChoice {
        if self != DeviceChoice::Auto {
            return self;
        }
        let per_core = if poly {
            CPU_CORE_POLY_STEPS_PER_S
        } else if objects {
            CPU_CORE_OBJECT_STEPS_PER_S
        } else {
            CPU_CORE_SPHERE_STEPS_PER_S
        };
        let cpu_steps_per_s = per_core * rayon::current_num_threads() as f64 / n.max(1) as f64;
        if cpu_steps_per_s > GPU_SMALL_SCENE_STEPS_PER_S {
            DeviceChoice::Cpu
        } else {
            DeviceChoice::Auto
        }
    }
}

/// Status words read back after a stage (see `blaze_kernels::status`).
pub type Status = [u32; status::LEN];

/// The pipeline stages a backend provides.
pub trait Stages {
    /// `"cpu"` or `"cuda"`.
    fn kind(&self) -> &'static str;
    /// The device's name (card model, or the CPU and its thread count).
    fn device_name(&self) -> String;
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
    /// Opens the backend for `choice`; `ptx` is the kernels module (empty without CUDA).
    pub fn open(choice: DeviceChoice, ptx: &str) -> Result<Backend, Error> {
        match choice {
            DeviceChoice::Cpu => Ok(Backend::Cpu(cpu::CpuBackend::new())),
            DeviceChoice::Cuda => Self::open_cuda(ptx),
            DeviceChoice::Auto => match Self::open_cuda(ptx) {
                Ok(b) => Ok(b),
                Err(_) => Ok(Backend::Cpu(cpu::CpuBackend::new())),
            },
        }
    }

    #[cfg(feature = "cuda")]
    fn open_cuda(ptx: &str) -> Result<Backend, Error> {
        if ptx.is_empty() {
            return Err(Error::NoGpu("this build has no GPU kernels (built without the `cuda` feature)".into()));
        }
        Ok(Backend::Cuda(Box::new(cuda::CudaBackend::new(ptx)?)))
    }

    #[cfg(not(feature = "cuda"))]
    fn open_cuda(_ptx: &str) -> Result<Backend, Error> {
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
