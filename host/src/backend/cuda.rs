//! The CUDA backend: the same stages as the CPU backend, launched as the PTX entry points
//! of `blaze_kernels::gpu` through cudarc (the driver is loaded at run time, so the same
//! binary runs where there is no GPU).
//!
//! All buffers are allocated in [`Stages::upload`] and grown geometrically; a step makes
//! no allocation. The only synchronisation per step is the status read after the first
//! integration half (it decides whether the neighbour lists must be rebuilt).

use blaze_kernels::math::Real;
use std::marker::PhantomData;
use std::sync::Arc;

use blaze_kernels::arrays::{Contacts, History, Particles};
use blaze_kernels::broad_phase::{SortShape, GPU_SORT};
use blaze_kernels::force::PairResults;
use blaze_kernels::lanes::TILE;
use blaze_kernels::objects::WallObject;
use blaze_kernels::params::{flags, Geometry, Integrator, StepParams};
use blaze_kernels::status;
use cudarc::driver::{
    CudaContext, CudaFunction, CudaModule, CudaSlice, CudaStream, DevicePtr, DeviceRepr, DriverError, LaunchConfig,
    PushKernelArg, ValidAsZeroBits,
};
use cudarc::nvrtc::Ptx;

use super::{
    cell_capacity, halo_arrays, sum_object_loads, ArraySizes, ObjectLoad, Stages, StateLayout, Status, IDENTITY,
};
use crate::checkpoint::{merge_history, relayout, split_history, FullState};
use crate::error::Error;
use crate::world::{HostState, World};

/// Passes a `#[repr(C)]` kernel struct by value.
#[repr(transparent)]
struct Arg<T>(T);
unsafe impl<T: Copy> DeviceRepr for Arg<T> {}

const BLOCK: u32 = 256;

fn cfg(n: usize) -> LaunchConfig {
    LaunchConfig { grid_dim: ((n as u32).div_ceil(BLOCK).max(1), 1, 1), block_dim: (BLOCK, 1, 1), shared_mem_bytes: 0 }
}

fn err(stage: &'static str) -> impl Fn(cudarc::driver::DriverError) -> Error {
    move |e| Error::Cuda { stage, message: e.to_string() }
}

/// A PTX entry point whose parameters are the tuple `A`, as `blaze_kernels::with_entries!`
/// declares them: a launch takes exactly those types.
struct Entry<A> {
    f: CudaFunction,
    _params: PhantomData<fn(A)>,
}

impl<A> Clone for Entry<A> {
    fn clone(&self) -> Self {
        Entry { f: self.f.clone(), _params: PhantomData }
    }
}

/// `Entry::launch` for entries of one arity.
macro_rules! entry_launch {
    ($($a:ident: $T:ident),+) => {
        impl<$($T: Copy),+> Entry<($($T,)+)> {
            /// Launches a thread per item of `n` on `stream`, the parameters passed by value
            /// in the entry's order.
            ///
            /// # Safety
            /// Every pointer (also inside a parameter struct) is a device pointer to a buffer
            /// that the kernel may read and write as the entry's types say.
            #[allow(clippy::too_many_arguments)] // what the entry takes, in its order
            unsafe fn launch(&self, stream: &CudaStream, n: usize, $($a: $T),+) -> Result<(), DriverError> {
                $(let $a = Arg($a);)+
                let mut l = stream.launch_builder(&self.f);
                $(l.arg(&$a);)+
                l.launch(cfg(n)).map(|_| ())
            }
        }
    };
}
entry_launch!(a: A, b: B, c: C);
entry_launch!(a: A, b: B, c: C, d: D);
entry_launch!(a: A, b: B, c: C, d: D, e: E);
entry_launch!(a: A, b: B, c: C, d: D, e: E, f: F);
entry_launch!(a: A, b: B, c: C, d: D, e: E, f: F, g: G);
entry_launch!(a: A, b: B, c: C, d: D, e: E, f: F, g: G, h: H);

/// The entry points this backend loads, from the kernels' table: the `Kernels` fields
/// (typed launchers), [`KERNEL_ENTRIES`] and [`KERNEL_PARAMS`], which a test checks against
/// the PTX, so that a renamed entry or a changed parameter fails on a machine without a
/// GPU rather than at a GPU's first run.
macro_rules! kernels {
    ($($name:ident($($t:ty),* $(,)?)),* $(,)?) => {
        struct Kernels {
            $($name: Entry<($($t,)*)>,)*
        }

        /// Names of the PTX entry points the CUDA backend loads.
        pub const KERNEL_ENTRIES: &[&str] = &[$(stringify!($name)),*];

        /// Per entry, the (size, alignment) in bytes of each parameter a launch passes.
        pub const KERNEL_PARAMS: &[(&str, &[(usize, usize)])] =
            &[$((stringify!($name), &[$((size_of::<$t>(), align_of::<$t>())),*])),*];

        impl Kernels {
            fn load(module: &Arc<CudaModule>) -> Result<Self, Error> {
                let f = |name: &str| module.load_function(name).map_err(err("loading a kernel"));
                Ok(Kernels { $($name: Entry { f: f(stringify!($name))?, _params: PhantomData },)* })
            }
        }
    };
}
blaze_kernels::with_entries!(kernels);

struct ContactSet {
    count: CudaSlice<u32>,
    nbr: CudaSlice<u32>,
    hist: CudaSlice<[Real; 4]>,
    far_planes: CudaSlice<u32>,
}

struct HistorySet {
    count: CudaSlice<u32>,
    hist: CudaSlice<[Real; 4]>,
}

/// Every device array, sized by [`ArraySizes`].
struct Buffers {
    /// The four-lane particle arrays, laid out by `layout`.
    state: CudaSlice<[Real; 4]>,
    layout: StateLayout,
    id: CudaSlice<u32>,
    force: CudaSlice<[Real; 4]>,
    torque: CudaSlice<[Real; 4]>,
    contacts: ContactSet,
    prev: HistorySet,
    keys: [CudaSlice<u32>; 2],
    vals: [CudaSlice<u32>; 2],
    counts: CudaSlice<u32>,
    levels: Vec<CudaSlice<u32>>,
    cell_start: CudaSlice<u32>,
    cell_end: CudaSlice<u32>,
    status: CudaSlice<u32>,
    /// Mesh triangles, three `[Real; 4]` corners each.
    triangles: CudaSlice<[Real; 4]>,
    /// Mesh grids (`ObjectTable::cells`).
    mesh_cells: CudaSlice<u32>,
    object_load: CudaSlice<[Real; 4]>,
    /// The object pass's results (`Particles::object_force`), in scenes that use it.
    object_force: CudaSlice<[Real; 4]>,
}

/// The half evaluation's tables (`force::PairResults` per slot, and the list of pairs
/// each evaluated once), allocated at the first force stage that uses them.
struct HalfPairs {
    touch: CudaSlice<u8>,
    force: CudaSlice<[Real; 4]>,
    torque: CudaSlice<[Real; 4]>,
    rev: CudaSlice<u32>,
    pairs: CudaSlice<[u32; 2]>,
    /// The pairs of `pairs` that the screen leaves for the whole test, this step.
    live: CudaSlice<[u32; 2]>,
    /// Per particle: pairs it leads, then (scanned) its first entry in `pairs`.
    offsets: CudaSlice<u32>,
    /// [total pairs, one-sided lists, entries of `live`]
    result: CudaSlice<u32>,
}

/// The entry of a kernel family that a scene's flags select, from the family's five
/// specialisations in this order: polyhedra with friction, polyhedra, friction (with
/// rotation), rotation, plain.
fn variant<T>(p: &StepParams, [poly_friction, poly, friction, rotation, plain]: [T; 5]) -> T {
    match (p.poly(), p.friction(), p.rotation()) {
        (true, true, _) => poly_friction,
        (true, false, _) => poly,
        (false, true, _) => friction,
        (false, false, true) => rotation,
        (false, false, false) => plain,
    }
}

/// Whether polyhedron pairs run through the half evaluation on the GPU (the default:
/// their pair costs are large and uneven). `BLAZE_FULL_PAIRS` (set to anything) turns it
/// off, a measuring knob. Spheres keep a thread per particle: through the half
/// evaluation they ran 1.4-1.5x slower on an H100 (docs/PERFORMANCE.md).
fn half_pairs_from_env() -> bool {
    std::env::var_os("BLAZE_FULL_PAIRS").is_none()
}

/// Registers per thread for the sphere force kernels unless `BLAZE_FORCE_MAXNREG` says
/// otherwise: the compiler takes 124, which leaves a quarter of the warps a multiprocessor
/// could hold, and the kernel waits on neighbour loads; at 64 twice as many warps hide
/// that latency (1.1-1.2x on the whole step at 1e5-4e6 spheres on an H100, more than 80 or
/// 96 give; docs/PERFORMANCE.md). The polyhedron kernels of a thread per particle gain
/// nothing from a cap.
const SPHERE_FORCE_REGISTERS: u32 = 64;

/// Registers per thread for the pair-parallel polyhedron kernels (`pairs_poly*`,
/// `gather_poly*`) unless `BLAZE_FORCE_MAXNREG` says otherwise: the compiler takes 158 and
/// 225, one block of 256 threads per multiprocessor. On an H200 a settled bed of 1e5
/// cubes ran 1.59x faster at 80 (4.52e7 -> 7.20e7 polyhedron-steps/s; 6.61e7 at 128,
/// 6.42e7 at 96, 7.10e7 at 64), but a loose dodecahedron bed (6% touching) 11% slower
/// at 96: the cap is for the beds where contacts dominate (docs/PERFORMANCE.md).
const POLY_PAIR_REGISTERS: u32 = 80;

/// `BLAZE_FORCE_MAXNREG` (a tuning knob): registers per thread for every force kernel, or
/// `none` for the compiler's choice everywhere. Unset: [`SPHERE_FORCE_REGISTERS`] on the
/// sphere force kernels.
fn register_caps() -> Result<RegisterCaps, Error> {
    match std::env::var("BLAZE_FORCE_MAXNREG") {
        Err(_) => Ok(RegisterCaps {
            spheres: Some(SPHERE_FORCE_REGISTERS),
            poly: None,
            poly_pairs: Some(POLY_PAIR_REGISTERS),
        }),
        Ok(v) if v == "none" => Ok(RegisterCaps { spheres: None, poly: None, poly_pairs: None }),
        Ok(v) => match v.parse::<u32>() {
            Ok(n) if (16..=255).contains(&n) => {
                Ok(RegisterCaps { spheres: Some(n), poly: Some(n), poly_pairs: Some(n) })
            }
            _ => Err(Error::NoGpu(format!(
                "BLAZE_FORCE_MAXNREG = {v:?}: expected a register count from 16 to 255, or none"
            ))),
        },
    }
}

/// `.maxnreg` per force kernel family.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RegisterCaps {
    spheres: Option<u32>,
    poly: Option<u32>,
    poly_pairs: Option<u32>,
}

/// The PTX as the backend loads it: [`blaze_ptx::PTX`] with the register caps of
/// `BLAZE_FORCE_MAXNREG` or the defaults. Written out by `blaze bench kernels`, so that
/// ptxas can report each kernel's registers and spills without a GPU
/// (scripts/kernel-report.sh).
pub fn loaded_ptx() -> Result<String, Error> {
    with_register_caps(blaze_ptx::PTX)
}

/// Another build's PTX text (an older commit's, for the kernel report) with this build's
/// register caps, as [`loaded_ptx`] applies them.
pub fn with_register_caps(text: &str) -> Result<String, Error> {
    Ok(cap_registers(text, register_caps()?))
}

/// The PTX with a `.maxnreg` directive on the force kernels' entries: the polyhedron
/// caps on `force_poly*` and on the pair-parallel `pairs_poly*` and `gather_poly*`, the
/// sphere cap on the other `force_*`.
fn cap_registers(ptx: &str, caps: RegisterCaps) -> String {
    let mut out = String::with_capacity(ptx.len() + 256);
    let mut pending = None;
    for line in ptx.lines() {
        if let Some(name) = line.strip_prefix(".visible .entry ") {
            pending = if name.starts_with("force_poly") {
                caps.poly
            } else if name.starts_with("pairs_poly") || name.starts_with("gather_poly") {
                caps.poly_pairs
            } else if name.starts_with("force_") {
                caps.spheres
            } else {
                None
            };
        } else if line == "{" {
            if let Some(n) = pending.take() {
                out.push_str(&format!(".maxnreg {n}\n"));
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// Whether the object forces run as their own pass, a thread per particle and object
/// (`force::object_pass`): in small scenes with several objects, where a thread per
/// particle leaves the card idle while each thread walks every object. Measured on an
/// H100 (docs/PERFORMANCE.md): the ball mill (242 balls, 9 objects) 1.5x faster; the same
/// drum without its lifters (1 object) and the silo (1,950 beads, 3 objects) a little
/// slower, the pass's launch and its round trip through memory costing more than it
/// spreads. Large scenes have threads enough.
fn object_pass(p: &StepParams) -> bool {
    p.n_objects as usize >= OBJECT_PASS_MIN_OBJECTS && p.n as usize <= OBJECT_PASS_MAX_N
}

/// Fewest objects that take the object pass.
const OBJECT_PASS_MIN_OBJECTS: usize = 4;
/// Largest scene that takes the object pass: about the threads one H100 runs at once.
const OBJECT_PASS_MAX_N: usize = 1 << 16;

/// Copies the checkpoint array `name` into entries `range` of `dst`.
fn htod<T: DeviceRepr>(
    stream: &Arc<CudaStream>,
    name: &str,
    v: &[T],
    dst: &mut CudaSlice<T>,
    range: std::ops::Range<usize>,
) -> Result<(), Error> {
    if range.len() != v.len() || range.end > dst.len() {
        return Err(Error::Physics(format!("checkpoint: {name} holds {} entries, expected {}", v.len(), range.len())));
    }
    if !v.is_empty() {
        stream.memcpy_htod(v, &mut dst.slice_mut(range)).map_err(err("loading a checkpoint"))?;
    }
    Ok(())
}

/// The CUDA backend.
pub struct CudaBackend {
    ctx: Arc<CudaContext>,
    stream: Arc<CudaStream>,
    module: Arc<CudaModule>,
    k: Kernels,
    name: String,
    buf: Option<Buffers>,
    n: usize,
    half_pairs: bool,
    half: Option<HalfPairs>,
    /// The pair table of the current lists: `None` until built, then the number of pairs,
    /// or `Some(None)` when the lists are one-sided (every pair from both sides then).
    pair_table: Option<Option<u32>>,
    /// `BLAZE_TRACE_REBUILD`: the time since the last mark, synchronised, at each phase
    /// of a rebuild, on stderr (Nsight Systems does not run on the lent machines).
    trace: Option<std::cell::Cell<std::time::Instant>>,
    /// Scratch of the halo refresh of a decomposed run (indices, records), grown by
    /// powers of two: allocated at the first refresh, not per step.
    halo: Option<(CudaSlice<u32>, CudaSlice<[Real; 4]>)>,
}

/// GPUs the driver sees (0 without a driver): how many subdomains one process can drive.
pub fn device_count() -> usize {
    if !unsafe { cudarc::driver::sys::is_culib_present() } {
        return 0;
    }
    CudaContext::device_count().map_or(0, |n| n.max(0) as usize)
}

impl CudaBackend {
    /// Loads the driver, opens GPU 0 and loads the kernels.
    pub fn new() -> Result<Self, Error> {
        Self::on_device(0)
    }

    /// The stream every stage of this backend runs on (a decomposed run makes its NCCL
    /// communicator on it, so halo messages queue behind the stages that fill them).
    pub fn stream(&self) -> Arc<CudaStream> {
        self.stream.clone()
    }

    /// As [`CudaBackend::new`] on GPU `ordinal` (one backend per GPU of a decomposed run).
    pub fn on_device(ordinal: usize) -> Result<Self, Error> {
        // CudaContext::new panics when libcuda is missing: ask first.
        if !unsafe { cudarc::driver::sys::is_culib_present() } {
            return Err(Error::NoGpu("no CUDA driver (libcuda.so) found".into()));
        }
        let ctx = CudaContext::new(ordinal).map_err(|e| Error::NoGpu(format!("no usable GPU {ordinal}: {e}")))?;
        // One stream, raw pointers in kernel structs: cudarc's per-buffer events would only
        // add overhead.
        unsafe { ctx.disable_event_tracking() };
        let stream = ctx.default_stream();
        let module = ctx.load_module(Ptx::from_src(loaded_ptx()?)).map_err(err("loading the PTX module"))?;
        let k = Kernels::load(&module)?;
        let name = ctx.name().unwrap_or_else(|_| "CUDA GPU".into());
        Ok(CudaBackend {
            ctx,
            stream,
            module,
            k,
            name,
            buf: None,
            n: 0,
            half_pairs: half_pairs_from_env(),
            half: None,
            pair_table: None,
            trace: std::env::var_os("BLAZE_TRACE_REBUILD").map(|_| std::cell::Cell::new(std::time::Instant::now())),
            halo: None,
        })
    }

    /// Uploads `idx` into the halo scratch (grown to fit it and its records) and returns
    /// the device address of each halo array ([`halo_arrays`] order).
    fn halo_scratch(&mut self, p: &StepParams, idx: &[u32]) -> Result<Vec<u64>, Error> {
        let (m, rows) = (idx.len(), halo_arrays(p) * idx.len());
        if self.halo.as_ref().is_none_or(|(i, r)| i.len() < m || r.len() < rows) {
            let (i, r) =
                (self.alloc::<u32>(m.next_power_of_two())?, self.alloc::<[Real; 4]>(rows.next_power_of_two())?);
            self.halo = Some((i, r));
        }
        if m > 0 {
            let stream = self.stream.clone();
            let (i, _) = self.halo.as_mut().expect("scratch made");
            stream.memcpy_htod(idx, &mut i.slice_mut(0..m)).map_err(err("halo: indices"))?;
        }
        let b = self.buf.as_ref().expect("uploaded");
        let l = b.layout;
        let mut a = vec![
            self.state_ptr(l.pos()),
            self.state_ptr(l.vel()),
            self.state_ptr(l.omega()),
            self.ptr(&b.force),
            self.ptr(&b.torque),
        ];
        a.extend(l.orient().map(|o| self.state_ptr(o)));
        debug_assert_eq!(a.len(), halo_arrays(p));
        Ok(a)
    }

    /// With [`CudaBackend::trace`]: waits for the device and prints the time since the
    /// last mark under `what`.
    fn mark(&self, what: &str) {
        if let Some(t) = &self.trace {
            let _ = self.stream.synchronize();
            let now = std::time::Instant::now();
            eprintln!("rebuild trace, n = {}: {what} {:.1} us", self.n, (now - t.get()).as_secs_f64() * 1e6);
            t.set(now);
        }
    }

    fn buf(&mut self) -> &mut Buffers {
        self.buf.as_mut().expect("upload() runs before any stage")
    }

    fn ptr<T>(&self, s: &CudaSlice<T>) -> u64 {
        s.device_ptr(&self.stream).0
    }

    /// `s` as the kernels' pointer type (a device address).
    fn dev<T>(&self, s: &CudaSlice<T>) -> *mut T {
        self.ptr(s) as *mut T
    }

    fn contacts_view(&self, c: &ContactSet) -> Contacts {
        Contacts {
            count: self.ptr(&c.count) as *mut u32,
            nbr: self.ptr(&c.nbr) as *mut u32,
            hist: self.ptr(&c.hist) as *mut _,
            far_planes: self.ptr(&c.far_planes) as *mut u32,
        }
    }

    fn history_view(&self, h: &HistorySet) -> History {
        History { count: self.ptr(&h.count) as *mut u32, hist: self.ptr(&h.hist) as *mut _ }
    }

    /// Device address of record `first` of the state arrays.
    /// The state rows from row `first` on, as the kernels' pointer type.
    fn state_rows(&self, first: usize) -> *mut [Real; 4] {
        self.state_ptr(first) as *mut [Real; 4]
    }

    fn state_ptr(&self, first: usize) -> u64 {
        self.ptr(&self.buf.as_ref().expect("uploaded").state) + (first * size_of::<[Real; 4]>()) as u64
    }

    fn particles(&self) -> Particles {
        let b = self.buf.as_ref().expect("uploaded");
        let l = b.layout;
        let at = |first: usize| self.state_ptr(first) as *mut [Real; 4];
        Particles {
            pos: at(l.pos()),
            vel: at(l.vel()),
            omega: at(l.omega()),
            vel_sync: at(l.vel_sync()),
            omega_sync: at(l.omega_sync()),
            orient: l.orient().map_or(std::ptr::null_mut(), at),
            force: self.ptr(&b.force) as *mut _,
            torque: self.ptr(&b.torque) as *mut _,
            x_ref: at(l.x_ref()),
            id: self.ptr(&b.id) as *mut _,
            wall_xi: at(l.wall_xi()),
            triangles: self.ptr(&b.triangles) as *const _,
            mesh_cells: self.ptr(&b.mesh_cells) as *const _,
            object_load: self.ptr(&b.object_load) as *mut _,
            object_force: self.ptr(&b.object_force) as *mut _,
            contacts: self.contacts_view(&b.contacts),
        }
    }

    /// Copies `bytes` from device address `src` to `dst` on the stream.
    fn copy_dtod(&self, src: u64, dst: u64, bytes: usize, stage: &'static str) -> Result<(), Error> {
        if bytes == 0 {
            return Ok(());
        }
        unsafe { cudarc::driver::result::memcpy_dtod_async(dst, src, bytes, self.stream.cu_stream()) }
            .map_err(err(stage))
    }

    /// Entries `r` of `s` (no copy for none: a zero-size copy is not asked of the driver).
    fn read<T: DeviceRepr>(
        &self,
        s: &CudaSlice<T>,
        r: std::ops::Range<usize>,
    ) -> Result<Vec<T>, cudarc::driver::DriverError> {
        if r.is_empty() {
            return Ok(Vec::new());
        }
        self.stream.clone_dtoh(&s.slice(r))
    }

    fn alloc<T: DeviceRepr + ValidAsZeroBits>(&self, n: usize) -> Result<CudaSlice<T>, Error> {
        let s = self.stream.alloc_zeros::<T>(n.max(1)).map_err(err("allocating device memory"))?;
        // The kernels move four-lane records in 16-byte loads (`arrays::ld4`); the driver
        // aligns allocations far more than that, and this says so if one ever is not.
        let at = self.ptr(&s);
        if !at.is_multiple_of(16) {
            return Err(Error::Cuda {
                stage: "allocating device memory",
                message: format!("the driver returned address {at:#x}, not 16-byte aligned"),
            });
        }
        Ok(s)
    }

    fn upload_vec<T: DeviceRepr + ValidAsZeroBits>(&self, v: &[T]) -> Result<CudaSlice<T>, Error> {
        let mut d = self.alloc::<T>(v.len())?;
        if !v.is_empty() {
            self.stream.memcpy_htod(v, &mut d).map_err(err("uploading particles"))?;
        }
        Ok(d)
    }

    fn status_ptr(&self) -> *mut u32 {
        self.dev(&self.buf.as_ref().expect("uploaded").status)
    }

    fn contact_set(&self, s: &ArraySizes) -> Result<ContactSet, Error> {
        Ok(ContactSet {
            count: self.alloc(s.counts)?,
            nbr: self.alloc(s.slots)?,
            hist: self.alloc(s.slots)?,
            far_planes: self.alloc(s.counts)?,
        })
    }

    fn history_set(&self, s: &ArraySizes) -> Result<HistorySet, Error> {
        Ok(HistorySet { count: self.alloc(s.counts)?, hist: self.alloc(s.history)? })
    }

    /// Exclusive scan of the first `m` entries of `data` (levels as on the CPU).
    fn scan(&self, data: *mut u32, m: usize, level: usize) -> Result<(), Error> {
        let null = std::ptr::null();
        let m32 = m as u32;
        if m <= GPU_SORT.chunk {
            unsafe { self.k.scan_chunk_apply.launch(&self.stream, 1, data, m32, null) }
                .map_err(err("broad phase: scan"))?;
            return Ok(());
        }
        let sums = self.dev(&self.buf.as_ref().expect("uploaded").levels[level]);
        let nc = GPU_SORT.chunks(m);
        unsafe { self.k.scan_chunk_sum.launch(&self.stream, nc, data, m32, sums) }.map_err(err("broad phase: scan"))?;
        self.scan(sums, nc, level + 1)?;
        unsafe { self.k.scan_chunk_apply.launch(&self.stream, nc, data, m32, sums) }
            .map_err(err("broad phase: scan"))?;
        Ok(())
    }

    fn build(&mut self, p: &StepParams) -> Result<(), Error> {
        let a = self.particles();
        let b = self.buf.as_ref().expect("uploaded");
        let prev = self.history_view(&b.prev);
        let (s, e, st) = (self.dev(&b.cell_start), self.dev(&b.cell_end), self.dev(&b.status));
        let pp = *p;
        unsafe { self.k.build_neighbors.launch(&self.stream, self.n, a, prev, pp, s, e, st) }
            .map_err(err("broad phase: neighbour lists"))?;
        self.pair_table = None;
        Ok(())
    }

    /// The half evaluation's pair table for the current lists (built once per list, with
    /// one synchronisation to learn the pair count): the number of pairs, or `None` when
    /// the lists are one-sided.
    fn pair_table(&mut self, p: &StepParams) -> Result<Option<u32>, Error> {
        if let Some(t) = self.pair_table {
            return Ok(t);
        }
        let (n, len) = (self.n, self.n * p.slots as usize);
        if self.half.as_ref().is_none_or(|h| h.rev.len() != len.max(1) || h.offsets.len() != n.max(1)) {
            self.half = None; // free before allocating anew
            self.half = Some(HalfPairs {
                touch: self.alloc(len)?,
                force: self.alloc(len)?,
                torque: self.alloc(len)?,
                rev: self.alloc(len)?,
                pairs: self.alloc(len)?,
                live: self.alloc(len)?,
                offsets: self.alloc(n)?,
                result: self.alloc(3)?,
            });
        }
        let h = self.half.as_ref().expect("allocated");
        let (a, pp) = (self.particles(), *p);
        let (rev, offsets, pairs) = (self.dev(&h.rev), self.dev(&h.offsets), self.dev(&h.pairs));
        let total = self.dev(&h.result);
        let one_sided = total.wrapping_add(1);
        let mut result = [0u32; 3];
        let stream = self.stream.clone();
        stream.memset_zeros(&mut self.half.as_mut().expect("allocated").result).map_err(err("pair table"))?;
        unsafe { self.k.pair_counts.launch(&self.stream, n, a, pp, rev, offsets, one_sided) }
            .map_err(err("pair table: counts"))?;
        self.scan(offsets, n, 0)?;
        unsafe { self.k.pair_list.launch(&self.stream, n, a, pp, offsets, pairs, total) }
            .map_err(err("pair table: list"))?;
        let h = self.half.as_ref().expect("allocated");
        stream.memcpy_dtoh(&h.result, &mut result).map_err(err("pair table"))?;
        stream.synchronize().map_err(err("pair table"))?;
        let t = (result[1] == 0).then_some(result[0]);
        self.pair_table = Some(t);
        Ok(t)
    }

    /// The object pass (see [`object_pass`]).
    fn objects(&mut self, p: &StepParams) -> Result<(), Error> {
        let k = &self.k;
        let f = variant(
            p,
            [
                &k.objects_poly_friction,
                &k.objects_poly,
                &k.objects_friction_rotation,
                &k.objects_rotation,
                &k.objects_plain,
            ],
        );
        let (a, pp, st) = (self.particles(), *p, self.status_ptr());
        unsafe { f.launch(&self.stream, self.n * p.n_objects as usize, a, pp, st) }.map_err(err("force: objects"))?;
        Ok(())
    }

    /// The force stage through the half evaluation, when it applies to this scene and the
    /// lists are symmetric; `false` otherwise.
    fn force_half(&mut self, p: &StepParams) -> Result<bool, Error> {
        let k = &self.k;
        // Cloned: the pair table below needs the backend.
        let (screen_k, pairs_k, gather_k) = match (p.poly(), p.friction()) {
            _ if !self.half_pairs || self.n == 0 => return Ok(false),
            (true, true) => {
                (k.screen_poly_friction.clone(), k.pairs_poly_friction.clone(), k.gather_poly_friction.clone())
            }
            (true, false) => (k.screen_poly.clone(), k.pairs_poly.clone(), k.gather_poly.clone()),
            (false, _) => return Ok(false),
        };
        let Some(n_pairs) = self.pair_table(p)? else { return Ok(false) };
        let h = self.half.as_ref().expect("built with the table");
        let r = PairResults {
            touch: self.dev(&h.touch),
            force: self.dev(&h.force),
            torque: self.dev(&h.torque),
            rev: self.dev(&h.rev),
        };
        let (a, pp, st) = (self.particles(), *p, self.status_ptr());
        let (pairs, live, n_live) = (self.dev(&h.pairs), self.dev(&h.live), self.dev(&h.result).wrapping_add(2));
        if n_pairs > 0 {
            // The screen's list is unordered; the pair kernel's results go to each pair's
            // own slots, so the bits do not depend on that order.
            let stream = self.stream.clone();
            let h = self.half.as_mut().expect("built with the table");
            stream.memset_zeros(&mut h.result.slice_mut(2..3)).map_err(err("force: screen"))?;
            unsafe { screen_k.launch(&self.stream, n_pairs as usize, a, pp, r, pairs, n_pairs, live, n_live, st) }
                .map_err(err("force: screen"))?;
            // A tile of TILE threads per pair (`blaze_kernels::lanes`).
            unsafe { pairs_k.launch(&self.stream, n_pairs as usize * TILE, a, pp, r, live, n_live, st) }
                .map_err(err("force: pairs"))?;
        }
        unsafe { gather_k.launch(&self.stream, self.n, a, pp, r, st) }.map_err(err("force: gather"))?;
        Ok(true)
    }
}

impl Stages for CudaBackend {
    fn kind(&self) -> &'static str {
        "cuda"
    }

    fn sort_shape(&self) -> SortShape {
        GPU_SORT
    }

    fn free_memory(&self) -> Result<Option<u64>, Error> {
        // The host variable caps the device too: one knob to keep a run small.
        let cap = crate::limits::host_available()
            .map_err(Error::Physics)?
            .filter(|_| std::env::var_os(crate::limits::MEMORY_ENV).is_some());
        let free = self.ctx.mem_get_info().ok().map(|(free, _)| free as u64);
        Ok(match (free, cap) {
            (Some(f), Some(c)) => Some(f.min(c)),
            (f, c) => f.or(c),
        })
    }

    fn device_name(&self) -> String {
        self.name.clone()
    }

    fn upload(&mut self, w: &World) -> Result<(), Error> {
        let n = w.state.len();
        self.n = n;
        // The constant-memory tables.
        let bytes: &[u8] =
            unsafe { std::slice::from_raw_parts((&w.geometry as *const Geometry).cast::<u8>(), size_of::<Geometry>()) };
        {
            let mut sym = self.module.get_global("GEOM", &self.stream).map_err(err("finding GEOM"))?;
            if sym.len() != bytes.len() {
                return Err(Error::Cuda {
                    stage: "uploading geometry",
                    message: format!(
                        "GEOM is {} bytes on the device, {} on the host: the PTX was built from other kernels \
                         or for the other precision (this host is {})",
                        sym.len(),
                        bytes.len(),
                        crate::PRECISION
                    ),
                });
            }
            self.stream.memcpy_htod(bytes, &mut sym).map_err(err("uploading geometry"))?;
        }
        let p = StepParams { n: n as u32, ..w.params };
        let sizes = ArraySizes::new(&p, GPU_SORT);
        let layout = StateLayout::new(n, &p);
        let tri_corners: Vec<[Real; 4]> = w.objects.triangles.iter().flatten().copied().collect();
        // Drop the previous world's arrays before allocating this one's.
        self.buf = None;
        let mut state = self.alloc::<[Real; 4]>(sizes.state)?;
        for (first, v) in layout.initial(&w.state) {
            if n > 0 {
                self.stream
                    .memcpy_htod(&v[..n], &mut state.slice_mut(first..first + n))
                    .map_err(err("uploading particles"))?;
            }
        }
        let buf = Buffers {
            state,
            layout,
            id: self.upload_vec(&w.state.id)?,
            force: self.alloc(sizes.particles)?,
            torque: self.alloc(sizes.particles)?,
            contacts: self.contact_set(&sizes)?,
            prev: self.history_set(&sizes)?,
            keys: [self.alloc(sizes.sort)?, self.alloc(sizes.sort)?],
            vals: [self.alloc(sizes.sort)?, self.alloc(sizes.sort)?],
            counts: self.alloc(sizes.histogram)?,
            levels: sizes.scan_levels.iter().map(|&m| self.alloc(m)).collect::<Result<_, _>>()?,
            cell_start: self.alloc(sizes.cells)?,
            cell_end: self.alloc(sizes.cells)?,
            status: self.upload_vec(&status::INIT)?,
            triangles: self.upload_vec(&tri_corners)?,
            mesh_cells: self.upload_vec(&w.objects.cells)?,
            object_load: self.alloc(sizes.object_load)?,
            object_force: self.alloc(if object_pass(&w.params) { sizes.object_load } else { 0 })?,
        };
        self.buf = Some(buf);
        self.pair_table = None;
        Ok(())
    }

    fn reset_status(&mut self, entries: &[usize]) -> Result<(), Error> {
        // Entries are contiguous ranges in practice; write the whole small array's
        // affected span from the initial values.
        let lo = *entries.iter().min().unwrap_or(&0);
        let hi = *entries.iter().max().unwrap_or(&0) + 1;
        let stream = self.stream.clone();
        let b = self.buf();
        let mut view = b.status.slice_mut(lo..hi);
        stream.memcpy_htod(&status::INIT[lo..hi], &mut view).map_err(err("resetting status"))?;
        Ok(())
    }

    fn read_status(&mut self) -> Result<Status, Error> {
        let mut out = [0u32; status::LEN];
        let stream = self.stream.clone();
        let b = self.buf();
        stream.memcpy_dtoh(&b.status, &mut out).map_err(err("reading status"))?;
        stream.synchronize().map_err(err("step (a kernel failed)"))?;
        Ok(Status::from_words(out))
    }

    fn integrate_pre(&mut self, p: &StepParams) -> Result<(), Error> {
        let (a, pp, st) = (self.particles(), *p, self.status_ptr());
        unsafe { self.k.integrate_pre.launch(&self.stream, self.n, a, pp, st) }.map_err(err("integrate"))?;
        Ok(())
    }

    fn bbox(&mut self, p: &StepParams) -> Result<(), Error> {
        self.mark("since the last mark");
        let (a, st) = (self.particles(), self.status_ptr());
        unsafe { self.k.bbox.launch(&self.stream, self.n, a, p.n, st) }.map_err(err("broad phase: bounding box"))?;
        Ok(())
    }

    fn sort_and_list(&mut self, p: &StepParams) -> Result<(), Error> {
        self.mark("before the sort");
        let n = self.n;
        let n32 = n as u32;
        let pp = *p;
        {
            let b = self.buf.as_ref().expect("uploaded");
            let a = self.particles();
            let (k0, v0) = (self.dev(&b.keys[0]), self.dev(&b.vals[0]));
            unsafe { self.k.cell_key.launch(&self.stream, n, a, pp, k0, v0) }.map_err(err("broad phase: cell keys"))?;
        }
        let mut src = 0;
        for pass in 0..GPU_SORT.passes(p.n_cells) {
            let shift = pass * GPU_SORT.bits();
            let b = self.buf.as_ref().expect("uploaded");
            let (ki, vi) = (self.dev(&b.keys[src]), self.dev(&b.vals[src]));
            let (ko, vo) = (self.dev(&b.keys[1 - src]), self.dev(&b.vals[1 - src]));
            let counts = self.dev(&b.counts);
            unsafe { self.k.radix_histogram.launch(&self.stream, GPU_SORT.chunks(n), ki, n32, shift, counts) }
                .map_err(err("broad phase: radix histogram"))?;
            self.scan(counts, GPU_SORT.histogram(n), 0)?;
            unsafe {
                self.k.radix_scatter.launch(&self.stream, GPU_SORT.chunks(n), ki, vi, ko, vo, n32, shift, counts)
            }
            .map_err(err("broad phase: radix scatter"))?;
            src = 1 - src;
        }
        self.mark("cell keys and radix sort");
        // Reorder into sorted order, array by array into the free block (`StateLayout`),
        // the ids into the sort's free key buffer; the old history rows go to `prev`.
        let stage = "broad phase: reorder";
        let b = self.buf.as_ref().expect("uploaded");
        let perm = self.dev(&b.vals[src]);
        let mut layout = b.layout;
        for (from, to) in layout.reorder() {
            let (s, d) = (self.state_rows(from), self.state_rows(to));
            unsafe { self.k.gather4.launch(&self.stream, n, perm, s, d, n32) }.map_err(err(stage))?;
        }
        self.copy_dtod(
            self.state_ptr(layout.pos()),
            self.state_ptr(layout.x_ref()),
            n * size_of::<[Real; 4]>(),
            stage,
        )?;
        let (id, spare) = (self.dev(&b.id), self.dev(&b.keys[1 - src]));
        unsafe { self.k.gather1.launch(&self.stream, n, perm, id, spare, n32) }.map_err(err(stage))?;
        let (old, prev) = (self.contacts_view(&b.contacts), self.history_view(&b.prev));
        unsafe { self.k.reorder_history.launch(&self.stream, n, perm, old, prev, pp) }.map_err(err(stage))?;
        let b = self.buf();
        b.layout = layout;
        let b = &mut *b;
        std::mem::swap(&mut b.id, &mut b.keys[1 - src]);
        self.mark("reorder");
        // Cell ranges.
        let cells = p.n_cells as usize;
        if self.buf.as_ref().expect("uploaded").cell_start.len() < cells {
            let cap = cell_capacity(cells);
            let (s, e) = (self.alloc::<u32>(cap)?, self.alloc::<u32>(cap)?);
            let b = self.buf();
            b.cell_start = s;
            b.cell_end = e;
        }
        {
            let stream = self.stream.clone();
            let b = self.buf();
            stream.memset_zeros(&mut b.cell_start.slice_mut(0..cells)).map_err(err("broad phase: clear cells"))?;
            stream.memset_zeros(&mut b.cell_end.slice_mut(0..cells)).map_err(err("broad phase: clear cells"))?;
        }
        {
            let b = self.buf.as_ref().expect("uploaded");
            let (keys, s, e) = (self.dev(&b.keys[src]), self.dev(&b.cell_start), self.dev(&b.cell_end));
            unsafe { self.k.cell_range.launch(&self.stream, n, keys, n32, s, e) }
                .map_err(err("broad phase: cell ranges"))?;
        }
        self.mark("cell ranges");
        self.build(p)?;
        self.mark("neighbour lists");
        Ok(())
    }

    fn list_again(&mut self, p: &StepParams) -> Result<(), Error> {
        self.build(p)
    }

    fn grow_slots(&mut self, old: &StepParams, new: &StepParams) -> Result<(), Error> {
        // Slot-major entries keep their index when slots are added: copy the previous
        // lists' history as it is; the current lists are rebuilt after this.
        let n = self.n;
        let old_len = ArraySizes::new(old, GPU_SORT).history;
        let sizes = ArraySizes::new(new, GPU_SORT);
        let b = self.buf.as_ref().expect("uploaded");
        let g = self.history_set(&sizes)?;
        let stage = "growing neighbour lists";
        self.copy_dtod(self.ptr(&b.prev.count), self.ptr(&g.count), n * 4, stage)?;
        self.copy_dtod(self.ptr(&b.prev.hist), self.ptr(&g.hist), old_len * size_of::<[Real; 4]>(), stage)?;
        self.stream.synchronize().map_err(err(stage))?;
        self.buf().prev = g;
        let c = self.contact_set(&sizes)?;
        self.buf().contacts = c;
        self.pair_table = None;
        Ok(())
    }

    fn force(&mut self, p: &StepParams) -> Result<(), Error> {
        let mut p = *p;
        let rows = 2 * p.n_objects as usize * self.n;
        if object_pass(&p) && self.buf.as_ref().expect("uploaded").object_force.len() >= rows {
            self.objects(&p)?;
            p.flags |= flags::OBJECT_PASS;
        }
        let p = &p;
        if self.force_half(p)? {
            return Ok(());
        }
        let (a, pp, st) = (self.particles(), *p, self.status_ptr());
        let k = &self.k;
        // Sphere scenes without boundary objects take the entries compiled without them.
        let spheres = if p.n_objects > 0 {
            [&k.force_objects_friction_rotation, &k.force_objects_rotation, &k.force_objects_plain]
        } else {
            [&k.force_friction_rotation, &k.force_rotation, &k.force_plain]
        };
        let f = variant(p, [&k.force_poly_friction, &k.force_poly, spheres[0], spheres[1], spheres[2]]);
        unsafe { f.launch(&self.stream, self.n, a, pp, st) }.map_err(err("force"))?;
        Ok(())
    }

    fn update_objects(&mut self, first: usize, rows: &[WallObject]) -> Result<(), Error> {
        // Only the changed rows of GEOM: one `WallObject` per object, one copy on the stream, so
        // it lands between the previous and the next launch.
        let bytes: &[u8] =
            unsafe { std::slice::from_raw_parts(rows.as_ptr().cast::<u8>(), std::mem::size_of_val(rows)) };
        let off = std::mem::offset_of!(Geometry, objects) + first * size_of::<WallObject>();
        let mut sym = self.module.get_global("GEOM", &self.stream).map_err(err("finding GEOM"))?;
        let mut rows_view = sym.slice_mut(off..off + bytes.len());
        self.stream.memcpy_htod(bytes, &mut rows_view).map_err(err("updating objects"))?;
        Ok(())
    }

    fn object_loads(&mut self, p: &StepParams) -> Result<Vec<ObjectLoad>, Error> {
        let stream = self.stream.clone();
        let b = self.buf();
        let rows = stream.clone_dtoh(&b.object_load).map_err(err("reading object loads"))?;
        stream.synchronize().map_err(err("reading object loads"))?;
        Ok(sum_object_loads(&rows, p.n as usize, p.n_objects as usize))
    }

    fn integrate_post(&mut self, p: &StepParams) -> Result<(), Error> {
        if p.integrator != Integrator::VelocityVerlet as u32 {
            return Ok(());
        }
        let (a, pp, st) = (self.particles(), *p, self.status_ptr());
        unsafe { self.k.integrate_post.launch(&self.stream, self.n, a, pp, st) }
            .map_err(err("integrate (second half)"))?;
        Ok(())
    }

    fn save_state(&mut self, p: &StepParams) -> Result<FullState, Error> {
        let stream = self.stream.clone();
        let b = self.buf.as_ref().expect("uploaded");
        let d = |e| err("saving a checkpoint")(e);
        let n = self.n;
        let k = p.slots as usize;
        let mut vec4 = Vec::new();
        for name in FullState::VEC4_NAMES {
            vec4.push(match name {
                "force" => self.read(&b.force, 0..n).map_err(d)?,
                "torque" => self.read(&b.torque, 0..n).map_err(d)?,
                _ => match b.layout.span(name) {
                    Some(r) => self.read(&b.state, r).map_err(d)?,
                    None => vec![IDENTITY; n],
                },
            });
        }
        let c = &b.contacts;
        let (hist_id, hist_xi) = split_history(&self.read(&c.hist, 0..n * k).map_err(d)?);
        let st = FullState {
            vec4,
            id: self.read(&b.id, 0..n).map_err(d)?,
            count: self.read(&c.count, 0..n).map_err(d)?,
            nbr: relayout(&self.read(&c.nbr, 0..n * k).map_err(d)?, p, true),
            hist_id: relayout(&hist_id, p, true),
            hist_xi: relayout(&hist_xi, p, true),
        };
        stream.synchronize().map_err(d)?;
        Ok(st)
    }

    fn load_state(&mut self, p: &StepParams, st: &FullState) -> Result<(), Error> {
        if st.vec4.len() != FullState::VEC4_NAMES.len() {
            return Err(Error::Physics("checkpoint: wrong number of particle arrays".into()));
        }
        let n = self.n;
        let k = p.slots as usize;
        let hist = relayout(&merge_history(&st.hist_id, &st.hist_xi), p, false);
        let nbr = relayout(&st.nbr, p, false);
        let stream = self.stream.clone();
        let b = self.buf.as_mut().expect("uploaded");
        // Into the arrays that `upload` made for the same parameters (a second set would
        // not fit beside the first in a full card); the previous lists need nothing: the
        // next list build writes them before it reads them.
        for (&name, v) in FullState::VEC4_NAMES.iter().zip(&st.vec4) {
            let (dst, range) = match name {
                "force" => (&mut b.force, 0..n),
                "torque" => (&mut b.torque, 0..n),
                _ => match b.layout.span(name) {
                    Some(r) => (&mut b.state, r),
                    None => continue,
                },
            };
            htod(&stream, name, v, dst, range)?;
        }
        htod(&stream, "id", &st.id, &mut b.id, 0..n)?;
        htod(&stream, "count", &st.count, &mut b.contacts.count, 0..n)?;
        htod(&stream, "nbr", &nbr, &mut b.contacts.nbr, 0..n * k)?;
        htod(&stream, "hist", &hist, &mut b.contacts.hist, 0..n * k)?;
        // Every plane evaluated until the next build.
        stream.memset_zeros(&mut b.contacts.far_planes.slice_mut(0..n)).map_err(err("loading a checkpoint"))?;
        stream.synchronize().map_err(err("loading a checkpoint"))?;
        self.pair_table = None;
        Ok(())
    }

    fn halo_pack(&mut self, p: &StepParams, idx: &[u32]) -> Result<Vec<[Real; 4]>, Error> {
        let m = idx.len();
        let arrays = self.halo_scratch(p, idx)?;
        let (hi, hr) = self.halo.as_ref().map(|(i, r)| (self.dev(i), self.dev(r))).expect("scratch made");
        let n32 = m as u32;
        for (a, &src) in arrays.iter().enumerate() {
            let (src, dst) = (src as *const [Real; 4], hr.wrapping_add(a * m));
            unsafe { self.k.gather4.launch(&self.stream, m, hi, src, dst, n32) }.map_err(err("halo: pack"))?;
        }
        let (_, rows) = self.halo.as_ref().expect("scratch made");
        self.read(rows, 0..arrays.len() * m).map_err(err("halo: pack"))
    }

    fn halo_unpack(&mut self, p: &StepParams, idx: &[u32], rows: &[[Real; 4]]) -> Result<(), Error> {
        let m = idx.len();
        if rows.len() != halo_arrays(p) * m {
            return Err(Error::Physics(format!(
                "halo: {} records for {m} ghosts, expected {}",
                rows.len(),
                halo_arrays(p) * m
            )));
        }
        let arrays = self.halo_scratch(p, idx)?;
        if !rows.is_empty() {
            let stream = self.stream.clone();
            let (_, r) = self.halo.as_mut().expect("scratch made");
            stream.memcpy_htod(rows, &mut r.slice_mut(0..rows.len())).map_err(err("halo: unpack"))?;
        }
        let (hi, hr) = self.halo.as_ref().map(|(i, r)| (self.dev(i), self.dev(r))).expect("scratch made");
        let n32 = m as u32;
        for (a, &dst) in arrays.iter().enumerate() {
            let (src, dst) = (hr.wrapping_add(a * m), dst as *mut [Real; 4]);
            unsafe { self.k.scatter4.launch(&self.stream, m, hi, src, dst, n32) }.map_err(err("halo: unpack"))?;
        }
        Ok(())
    }

    fn download(&mut self) -> Result<HostState, Error> {
        let stream = self.stream.clone();
        let n = self.n;
        let b = self.buf.as_ref().expect("uploaded");
        let l = b.layout;
        let d = |e| err("downloading particles")(e);
        let get = |first: usize| self.read(&b.state, first..first + n).map_err(d);
        let out = HostState {
            pos: get(l.pos())?,
            vel: get(l.vel())?,
            omega: get(l.omega())?,
            orient: match l.orient() {
                Some(o) => get(o)?,
                None => vec![IDENTITY; n],
            },
            id: self.read(&b.id, 0..n).map_err(d)?,
            force: self.read(&b.force, 0..n).map_err(d)?,
            torque: self.read(&b.torque, 0..n).map_err(d)?,
        };
        stream.synchronize().map_err(d)?;
        let _ = &self.ctx;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn register_cap_goes_on_force_entries_only() {
        use super::{cap_registers, RegisterCaps};
        let entry = |name: &str| format!(".visible .entry {name}(\n\t.param .u64 a\n)\n{{\n\tret;\n}}\n");
        let ptx = [
            entry("integrate_pre"),
            entry("force_plain"),
            entry("force_poly_friction"),
            entry("pairs_poly_friction"),
            entry("pairs_friction"),
        ]
        .concat();
        let capped = cap_registers(&ptx, RegisterCaps { spheres: Some(64), poly: None, poly_pairs: None });
        assert_eq!(capped.matches(".maxnreg").count(), 1, "{capped}");
        assert!(capped.contains("force_plain(\n\t.param .u64 a\n)\n.maxnreg 64\n{"), "{capped}");
        let all = cap_registers(&ptx, RegisterCaps { spheres: Some(64), poly: Some(128), poly_pairs: Some(80) });
        assert!(all.contains("force_poly_friction(\n\t.param .u64 a\n)\n.maxnreg 128\n{"), "{all}");
        assert!(all.contains("pairs_poly_friction(\n\t.param .u64 a\n)\n.maxnreg 80\n{"), "{all}");
        assert_eq!(all.matches(".maxnreg").count(), 3, "{all}");
        assert_eq!(cap_registers(&ptx, RegisterCaps { spheres: None, poly: None, poly_pairs: None }), ptx);
    }
}
