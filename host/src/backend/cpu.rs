//! The CPU backend: every stage is a rayon loop over the shared kernel functions.

use blaze_kernels::arrays::{Contacts, History, Particles};
use blaze_kernels::broad_phase::{self as bp, SortShape, CPU_SORT};
use blaze_kernels::force::{ForceReport, PairResults};
use blaze_kernels::lanes::Serial;
use blaze_kernels::math::{ordered_bounds, status_bits, Real};
use blaze_kernels::objects::{MeshTriangle, WallObject};
use blaze_kernels::params::{flags, Geometry, StepParams};
use blaze_kernels::status::{phase, DispWords};
use blaze_kernels::{force, integrate, status};
use rayon::prelude::*;

use super::{
    cell_capacity, halo_arrays, sum_object_loads, ArraySizes, ObjectLoad, Stages, StateLayout, Status, IDENTITY,
};
use crate::checkpoint::{merge_history, relayout, split_history, FullState};
use crate::error::Error;
use crate::world::{HostState, World};

/// A raw pointer that may cross threads: every index is written by one thread only.
#[derive(Clone, Copy)]
struct P<T>(*mut T);
unsafe impl<T> Send for P<T> {}
unsafe impl<T> Sync for P<T> {}
impl<T> P<T> {
    // A method, so closures capture the Send wrapper rather than the bare pointer field.
    fn get(self) -> *mut T {
        self.0
    }
}

/// Particles per rayon task, the least the pool splits a loop into.
const BLOCK: usize = 64;

/// Loops up to this long, called from outside the pool, run on the calling thread:
/// handing a loop to the pool from there costs tens of microseconds (the caller wakes a
/// worker and sleeps until the loop is done), more than a few blocks of particles take.
/// A simulation steps on a pool thread (`Simulation::on_pool`), where even small loops
/// gain from being shared out; a subdomain's thread of a decomposed run does not.
const SERIAL: usize = 4 * BLOCK;

/// `true` when a loop of `n` particles is better run on the calling thread.
fn serial(n: usize) -> bool {
    n <= SERIAL && rayon::current_thread_index().is_none()
}

/// Block `b` of `BLOCK` particles of `0..n`.
fn block(n: usize, b: usize) -> std::ops::Range<usize> {
    b * BLOCK..n.min(b * BLOCK + BLOCK)
}

/// Runs `f(i)` for `i in 0..n` on the rayon pool, a task per block of `BLOCK` particles,
/// each built for the best instructions this CPU has ([`isa::widest`]). Callers mark `f`
/// `#[inline(always)]`, as `isa::widest` needs.
fn par(n: usize, f: impl Fn(usize) + Sync + Send) {
    let run = |b| {
        isa::widest(
            #[inline(always)]
            || {
                // The closure is there for its attribute: `f` inlined into the widest build.
                #[allow(clippy::redundant_closure)]
                block(n, b).for_each(
                    #[inline(always)]
                    |i| f(i),
                )
            },
        )
    };
    let blocks = 0..n.div_ceil(BLOCK);
    if serial(n) {
        return blocks.for_each(run);
    }
    blocks.into_par_iter().for_each(run);
}

/// `f(i)` for `i in 0..n` folded with `merge` (`none`: its identity), a task per block of
/// particles, each folded in turn: a task per particle handed each report back through
/// memory, which cost as much as the reports' own work once they grew to a dozen words.
/// `f` is `#[inline(always)]`, as for [`par`].
fn par_fold<T: Copy + Send + Sync>(
    n: usize,
    none: T,
    f: impl Fn(usize) -> T + Sync + Send,
    merge: impl Fn(T, T) -> T + Sync + Send,
) -> T {
    let fold = |b| {
        isa::widest(
            #[inline(always)]
            || {
                block(n, b).fold(
                    none,
                    #[inline(always)]
                    |acc, i| merge(acc, f(i)),
                )
            },
        )
    };
    let blocks = 0..n.div_ceil(BLOCK);
    if serial(n) {
        return blocks.map(fold).fold(none, &merge);
    }
    blocks.into_par_iter().map(fold).reduce(|| none, &merge)
}

/// Which instructions the CPU backend's loops are compiled for. The binary is built for
/// the baseline of its target (x86-64: SSE2), so that it runs on any CPU; each loop is
/// built a second time for AVX-512 and takes that where the CPU has it, found at run time.
/// The kernels' arithmetic is IEEE-exact and never fused (Rust contracts no multiply-add
/// on its own), so both give the same bits: only the speed differs.
pub mod isa {
    use std::sync::atomic::{AtomicU8, Ordering};

    const UNKNOWN: u8 = 0;
    const BASELINE: u8 = 1;
    const AVX512: u8 = 2;
    static LEVEL: AtomicU8 = AtomicU8::new(UNKNOWN);

    /// `true` when the loops run their AVX-512 build: the CPU has it, and neither
    /// [`force_baseline`] nor `BLAZE_CPU_ISA=baseline` in the environment said otherwise
    /// (`auto`, the default, takes AVX-512 where there is one).
    pub fn avx512() -> bool {
        match LEVEL.load(Ordering::Relaxed) {
            UNKNOWN => {
                let asked = std::env::var("BLAZE_CPU_ISA").unwrap_or_default();
                if !matches!(asked.as_str(), "" | "auto" | "baseline") {
                    eprintln!("warning: BLAZE_CPU_ISA={asked:?} is not one of auto, baseline; using auto");
                }
                let on = detected() && asked != "baseline";
                LEVEL.store(if on { AVX512 } else { BASELINE }, Ordering::Relaxed);
                on
            }
            l => l == AVX512,
        }
    }

    /// Runs the loops on the baseline build (`true`) or, where the CPU has it, the AVX-512
    /// one (`false`): for comparing the two.
    pub fn force_baseline(baseline: bool) {
        LEVEL.store(if baseline || !detected() { BASELINE } else { AVX512 }, Ordering::Relaxed);
    }

    /// A short name of the build the loops run, for reports.
    pub fn name() -> &'static str {
        if avx512() {
            "AVX-512"
        } else {
            "baseline"
        }
    }

    /// Every feature `on_avx512` is built with, so that it runs only where all are there.
    #[cfg(target_arch = "x86_64")]
    fn detected() -> bool {
        macro_rules! all {
            ($($f:tt),*) => { $(std::arch::is_x86_feature_detected!($f))&&* };
        }
        all!("avx512f", "avx512vl", "avx512bw", "avx512dq", "avx2", "fma", "bmi1", "bmi2", "lzcnt", "popcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    fn detected() -> bool {
        false
    }

    /// `f()`, compiled for AVX-512 when [`avx512`] says so. That build is made only where
    /// `f` is inlined into `on_avx512`, so `f` and every closure it calls on the way to
    /// the kernels are `#[inline(always)]`; without it LLVM kept the large loop bodies
    /// out of line, built for the baseline (an 8% loss, seen as `on_avx512` copies of
    /// 2 KB instead of 13-28 KB in `nm -S`).
    #[inline(always)]
    pub fn widest<R>(f: impl FnOnce() -> R) -> R {
        #[cfg(target_arch = "x86_64")]
        if avx512() {
            // SAFETY: the CPU has every feature enabled (`detected`).
            return unsafe { on_avx512(f) };
        }
        f()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn on_avx512<R>(f: impl FnOnce() -> R) -> R {
        f()
    }
}

/// Runs a force stage `f(i)` for `i in 0..n`; the largest overlap ratio as status bits.
fn max_overlap(n: usize, f: impl Fn(usize) -> ForceReport + Sync + Send) -> u32 {
    par_fold(
        n,
        0,
        #[inline(always)]
        |i| status_bits(f(i).max_overlap_ratio),
        u32::max,
    )
}

/// A neighbour list with its history (`Contacts`).
#[derive(Default)]
struct ContactSet {
    count: Vec<u32>,
    nbr: Vec<u32>,
    hist: Vec<[Real; 4]>,
    far_planes: Vec<u32>,
}

impl ContactSet {
    fn new(s: &ArraySizes) -> Self {
        ContactSet {
            count: vec![0; s.counts],
            nbr: vec![0; s.slots],
            hist: vec![[0.0; 4]; s.slots],
            far_planes: vec![0; s.counts],
        }
    }
    fn view(&mut self) -> Contacts {
        Contacts {
            count: self.count.as_mut_ptr(),
            nbr: self.nbr.as_mut_ptr(),
            hist: self.hist.as_mut_ptr(),
            far_planes: self.far_planes.as_mut_ptr(),
        }
    }
}

/// The previous list's history rows, in the new particle order (`History`).
#[derive(Default)]
struct HistorySet {
    count: Vec<u32>,
    hist: Vec<[Real; 4]>,
}

impl HistorySet {
    fn new(s: &ArraySizes) -> Self {
        HistorySet { count: vec![0; s.counts], hist: vec![[0.0; 4]; s.history] }
    }
    fn view(&mut self) -> History {
        History { count: self.count.as_mut_ptr(), hist: self.hist.as_mut_ptr() }
    }
    /// The same rows with more slots per particle, moved to the layout of `new`.
    fn regrown(&self, old: &StepParams, new: &StepParams) -> HistorySet {
        let n = old.n as usize;
        let mut g = HistorySet::new(&ArraySizes::new(new, CPU_SORT));
        g.count.copy_from_slice(&self.count);
        if !new.friction() {
            return g; // no springs, no rows
        }
        for i in 0..n {
            for s in 0..(self.count[i].min(old.slots)) as usize {
                g.hist[new.slot(i, s)] = self.hist[old.slot(i, s)];
            }
        }
        g
    }
}

/// The CPU backend.
pub struct CpuBackend {
    geometry: Box<Geometry>,
    /// The four-lane particle arrays, laid out by `layout`.
    state: Vec<[Real; 4]>,
    layout: StateLayout,
    id: Vec<u32>,
    force: Vec<[Real; 4]>,
    torque: Vec<[Real; 4]>,
    contacts: ContactSet,
    prev: HistorySet,
    keys: [Vec<u32>; 2],
    vals: [Vec<u32>; 2],
    counts: Vec<u32>,
    levels: Vec<Vec<u32>>,
    cell_start: Vec<u32>,
    cell_end: Vec<u32>,
    status: [u32; status::LEN],
    triangles: Vec<MeshTriangle>,
    mesh_cells: Vec<u32>,
    object_load: Vec<[Real; 4]>,
    /// The object pass's results, when it runs (`with_object_pass`).
    object_force: Vec<[Real; 4]>,
    /// Object forces as their own pass (`force::object_pass`), as the GPU runs them in
    /// small scenes: for tests that it gives the same bits.
    object_pass: bool,
    /// Each particle pair evaluated once (the default), or by both partners as on the GPU.
    half_pairs: bool,
    /// Per-slot pair results and the reverse-slot table of the half evaluation.
    pair_touch: Vec<u8>,
    pair_force: Vec<[Real; 4]>,
    pair_torque: Vec<[Real; 4]>,
    rev: Vec<u32>,
    /// The pairs pass 1 evaluates, as (particle, slot) (`broad_phase::list_lead_pairs`), and
    /// per particle its number of them, then its offset into the list.
    lead_pairs: Vec<[u32; 2]>,
    lead_offsets: Vec<u32>,
    /// `None` until the table is built for the current lists, then whether it is complete
    /// (if not, those lists take the full evaluation).
    rev_complete: Option<bool>,
    half_stages: u64,
    /// Every plane evaluated for every particle (no far-plane skipping): for tests.
    every_plane: bool,
}

impl Default for CpuBackend {
    fn default() -> Self {
        Self::new()
    }
}

impl CpuBackend {
    /// A backend with no scene loaded.
    pub fn new() -> Self {
        CpuBackend {
            geometry: Box::new(Geometry::EMPTY),
            state: Vec::new(),
            layout: StateLayout::default(),
            id: Vec::new(),
            force: Vec::new(),
            torque: Vec::new(),
            contacts: Default::default(),
            prev: Default::default(),
            keys: Default::default(),
            vals: Default::default(),
            counts: Vec::new(),
            levels: Vec::new(),
            cell_start: Vec::new(),
            cell_end: Vec::new(),
            status: status::INIT,
            triangles: Vec::new(),
            mesh_cells: Vec::new(),
            object_load: Vec::new(),
            object_force: Vec::new(),
            object_pass: false,
            // BLAZE_FULL_PAIRS (set to anything): evaluate every pair from both partners, as
            // the GPU does; for measuring what the half evaluation gains on a scene.
            half_pairs: std::env::var_os("BLAZE_FULL_PAIRS").is_none(),
            pair_touch: Vec::new(),
            pair_force: Vec::new(),
            pair_torque: Vec::new(),
            rev: Vec::new(),
            lead_pairs: Vec::new(),
            lead_offsets: Vec::new(),
            rev_complete: None,
            half_stages: 0,
            every_plane: false,
        }
    }

    /// Records a batch event as the GPU's `red.min` does.
    fn stop(&mut self, code: Option<u32>) {
        if let Some(c) = code {
            self.status[status::STOP] = self.status[status::STOP].min(c);
        }
    }

    /// A backend that evaluates every particle pair from both partners, as the GPU does:
    /// the reference that the half evaluation must match bit for bit.
    pub fn full_pairs() -> Self {
        CpuBackend { half_pairs: false, ..Self::new() }
    }

    /// A backend that runs the object forces as their own pass, a task per particle and
    /// object, as the GPU does in small scenes.
    pub fn with_object_pass() -> Self {
        CpuBackend { object_pass: true, ..Self::new() }
    }

    /// A backend that evaluates every plane for every particle, as before far planes were
    /// skipped (`broad_phase::far_planes`): the reference that skipping must match.
    pub fn every_plane() -> Self {
        CpuBackend { every_plane: true, ..Self::new() }
    }

    /// Plane-particle pairs the force stage skips under the current lists.
    pub fn far_plane_pairs(&self) -> u32 {
        self.contacts.far_planes.iter().map(|m| m.count_ones()).sum()
    }

    /// Force stages run with the half evaluation so far (tests check that it ran).
    pub fn half_stages(&self) -> u64 {
        self.half_stages
    }

    fn particles(&mut self) -> Particles {
        let (l, s) = (self.layout, self.state.as_mut_ptr());
        // In bounds: the layout's records are the length of `state`.
        unsafe {
            Particles {
                pos: s.add(l.pos()),
                vel: s.add(l.vel()),
                omega: s.add(l.omega()),
                vel_sync: s.add(l.vel_sync()),
                omega_sync: s.add(l.omega_sync()),
                orient: l.orient().map_or(std::ptr::null_mut(), |o| s.add(o)),
                force: self.force.as_mut_ptr(),
                torque: self.torque.as_mut_ptr(),
                x_ref: s.add(l.x_ref()),
                id: self.id.as_mut_ptr(),
                wall_xi: s.add(l.wall_xi()),
                triangles: self.triangles.as_ptr(),
                mesh_cells: self.mesh_cells.as_ptr(),
                object_load: self.object_load.as_mut_ptr(),
                object_force: self.object_force.as_mut_ptr(),
                contacts: self.contacts.view(),
            }
        }
    }

    /// Halo array `a` ([`halo_arrays`] order: pos, vel, omega, force, torque, orient).
    fn halo_array(&mut self, a: usize) -> &mut [[Real; 4]] {
        let (l, n) = (self.layout, self.id.len());
        let first = match a {
            3 => return &mut self.force[..],
            4 => return &mut self.torque[..],
            0 => l.pos(),
            1 => l.vel(),
            2 => l.omega(),
            _ => l.orient().expect("orient is a halo array only in scenes with polyhedra"),
        };
        &mut self.state[first..first + n]
    }

    /// Bytes of the arrays that the GPU backend holds too (not the half evaluation's
    /// extra tables), summed from the allocated vectors: what [`ArraySizes::bytes`] models.
    pub fn array_bytes(&self) -> usize {
        fn b<T>(v: &[T]) -> usize {
            std::mem::size_of_val(v)
        }
        b(&self.state)
            + b(&self.id)
            + b(&self.force)
            + b(&self.torque)
            + b(&self.contacts.count)
            + b(&self.contacts.nbr)
            + b(&self.contacts.hist)
            + b(&self.contacts.far_planes)
            + b(&self.prev.count)
            + b(&self.prev.hist)
            + self.keys.iter().chain(&self.vals).map(|v| b(v)).sum::<usize>()
            + b(&self.counts)
            + self.levels.iter().map(|v| b(v)).sum::<usize>()
            + b(&self.cell_start)
            + b(&self.cell_end)
            + b(&self.object_load)
    }

    /// Exclusive scan of `data` in place, level by level in chunks of `C` (`levels`: the
    /// chunk sums of each level, [`scan_level_sizes`]); the GPU runs the same passes.
    fn scan_in<const C: usize>(levels: &mut [Vec<u32>], data: &mut [u32]) {
        let m = data.len();
        let d = P(data.as_mut_ptr());
        if m <= C {
            unsafe { bp::scan_chunk_apply::<C>(0, d.get(), m, 0) };
            return;
        }
        let (sums, rest) = levels.split_first_mut().expect("scan levels sized for the data");
        let nc = m.div_ceil(C);
        let s = P(sums.as_mut_ptr());
        par(
            nc,
            #[inline(always)]
            |c| unsafe { bp::scan_chunk_sum::<C>(c, d.get(), m, s.get()) },
        );
        Self::scan_in::<C>(rest, &mut sums[..nc]);
        let s = P(sums.as_mut_ptr());
        par(
            nc,
            #[inline(always)]
            |c| unsafe { bp::scan_chunk_apply::<C>(c, d.get(), m, *s.get().add(c)) },
        );
    }

    /// The current neighbour pairs as (id, id), for checking the broad phase.
    pub fn neighbour_pairs(&self, p: &StepParams) -> Vec<(u32, u32)> {
        let n = p.n as usize;
        let id = &self.id;
        let mut out = Vec::new();
        for i in 0..n {
            for s in 0..(self.contacts.count[i] as usize).min(p.slots as usize) {
                out.push((id[i], id[self.contacts.nbr[p.slot(i, s)] as usize]));
            }
        }
        out
    }

    fn build(&mut self, p: &StepParams) {
        let a = self.particles();
        let prev = self.prev.view();
        let g = &*self.geometry;
        let (s, e) = (P(self.cell_start.as_mut_ptr()), P(self.cell_end.as_mut_ptr()));
        let max = par_fold(
            p.n as usize,
            0,
            #[inline(always)]
            |i| unsafe { bp::build_neighbors(i, &a, &prev, p, g, s.get(), e.get()) },
            u32::max,
        );
        self.status[status::MAX_NEIGHBOURS] = self.status[status::MAX_NEIGHBOURS].max(max);
        if self.every_plane {
            self.contacts.far_planes.fill(0);
        }
        self.rev_complete = None;
    }

    /// Builds the reverse-slot table and the list of lead pairs once per list; whether the
    /// half evaluation may run. Pass 1 runs over that list, a task per pair, as the GPU's
    /// pair kernels do, instead of reading every slot's partner id to skip the half the
    /// partner leads (the silo a few percent faster, the LIGGGHTS box the same).
    fn reverse_table(&mut self, p: &StepParams) -> bool {
        if let Some(ok) = self.rev_complete {
            return ok;
        }
        let (n, len) = (p.n as usize, p.n as usize * p.slots as usize);
        if self.rev.len() != len {
            self.rev = vec![0; len];
            self.pair_touch = vec![0; len];
            self.pair_force = vec![[0.0; 4]; len];
            self.pair_torque = vec![[0.0; 4]; len];
        }
        self.lead_offsets.resize(n, 0);
        let a = self.particles();
        let (rev, counts) = (P(self.rev.as_mut_ptr()), P(self.lead_offsets.as_mut_ptr()));
        let one_sided = par_fold(
            n,
            false,
            #[inline(always)]
            |i| unsafe {
                let c = bp::reverse_slots(i, &a, p, rev.get());
                *counts.get().add(i) = c.unwrap_or(0);
                c.is_none()
            },
            |x, y| x | y,
        );
        self.rev_complete = Some(!one_sided);
        if one_sided {
            return false;
        }
        let mut total = 0;
        for c in &mut self.lead_offsets {
            (*c, total) = (total, total + *c);
        }
        self.lead_pairs.resize(total as usize, [0; 2]);
        let (offsets, pairs) = (P(self.lead_offsets.as_mut_ptr()), P(self.lead_pairs.as_mut_ptr()));
        par(
            n,
            #[inline(always)]
            |i| unsafe {
                bp::list_lead_pairs(i, &a, p, *offsets.get().add(i), pairs.get());
            },
        );
        true
    }

    /// One force-stage variant: the object pass first when it is on, then pairs once each
    /// (two passes) when `half`, else from both sides; the largest overlap ratio as status
    /// bits. With `post_pre` (and `half`), the second pass also runs this step's second
    /// half and the next step's first half (`integrate::integrate_post_pre`) and returns
    /// its report.
    fn force_variant<const FRICTION: bool, const ROTATION: bool, const POLY: bool>(
        &mut self,
        p: &StepParams,
        half: bool,
        post_pre: bool,
    ) -> (u32, Option<PreWords>) {
        let a = self.particles();
        let g = &*self.geometry;
        let n = p.n as usize;
        let mut with_pass = *p;
        if self.object_pass && p.n_objects > 0 {
            par(
                n * p.n_objects as usize,
                #[inline(always)]
                |k| unsafe { force::object_pass::<FRICTION, ROTATION, POLY>(k % n, k / n, &a, p, g) },
            );
            with_pass.flags |= flags::OBJECT_PASS;
        }
        let p = &with_pass;
        if !half {
            return (
                max_overlap(
                    n,
                    #[inline(always)]
                    |i| unsafe { force::force_particle::<FRICTION, ROTATION, POLY, true>(i, &a, p, g) },
                ),
                None,
            );
        }
        let r = PairResults {
            touch: self.pair_touch.as_mut_ptr(),
            force: self.pair_force.as_mut_ptr(),
            torque: self.pair_torque.as_mut_ptr(),
            rev: self.rev.as_ptr(),
        };
        let pairs = P(self.lead_pairs.as_mut_ptr());
        par(
            self.lead_pairs.len(),
            #[inline(always)]
            |t| unsafe {
                let [i, s] = *pairs.get().add(t);
                if force::lead_pair_screen::<FRICTION, POLY>(i as usize, s as usize, &a, p, g, &r) {
                    force::lead_pair_force::<FRICTION, ROTATION, POLY, _>(
                        &Serial, i as usize, s as usize, &a, p, g, &r,
                    );
                }
            },
        );
        if !post_pre {
            return (
                max_overlap(
                    n,
                    #[inline(always)]
                    |i| unsafe { force::gather_pair_forces::<FRICTION, ROTATION, POLY>(i, &a, p, g, &r) },
                ),
                None,
            );
        }
        // The gather reads no other particle's state, so each particle may move on as
        // soon as its force is summed.
        let (overlap, pre) = par_fold(
            n,
            (0, NO_PRE_EVENT),
            #[inline(always)]
            |i| unsafe {
                let f = force::gather_pair_forces::<FRICTION, ROTATION, POLY>(i, &a, p, g, &r);
                let r = integrate::integrate_post_pre(i, &a, p, g, f.force, f.torque);
                (status_bits(f.max_overlap_ratio), pre_words(i, &a, r))
            },
            |x, y| (x.0.max(y.0), merge_pre(x.1, y.1)),
        );
        (overlap, Some(pre))
    }

    /// The force stage, and with `post_pre` also this step's second half and the next
    /// step's first half, fused into the gather where the half evaluation runs.
    fn force_stage(&mut self, p: &StepParams, post_pre: bool) -> Result<(), Error> {
        if status::stopped(self.status[status::STOP], p, phase::FORCE) {
            return Ok(());
        }
        let half = self.half_pairs && self.reverse_table(p);
        self.half_stages += half as u64;
        // In a batch the first half reports events of its own (`integrate_pre`).
        let fuse = post_pre && half && p.flags & flags::BATCH == 0;
        let (max, pre) = match (p.poly(), p.friction(), p.rotation()) {
            (true, true, _) => self.force_variant::<true, true, true>(p, half, fuse),
            (true, false, _) => self.force_variant::<false, true, true>(p, half, fuse),
            (false, true, _) => self.force_variant::<true, true, false>(p, half, fuse),
            (false, false, true) => self.force_variant::<false, true, false>(p, half, fuse),
            (false, false, false) => self.force_variant::<false, false, false>(p, half, fuse),
        };
        self.status[status::MAX_OVERLAP] = self.status[status::MAX_OVERLAP].max(max);
        self.stop(status::event(p, phase::FORCE, status::overlap_too_deep(max)));
        match pre {
            Some(words) => self.record_pre(p, words, false),
            None if post_pre => {
                self.integrate_post(p)?;
                self.integrate_pre(p)?;
            }
            None => {}
        }
        Ok(())
    }

    /// A first half's report into the status; `pending`: an overlap beyond the guard
    /// from the step before, which a batch stops at.
    fn record_pre(&mut self, p: &StepParams, (disp, bad): PreWords, pending: bool) {
        let st = &mut self.status;
        disp.merge_into(st);
        st[status::BAD_PARTICLE] = st[status::BAD_PARTICLE].min(bad);
        let due = status::rebuild_due(|k| st[k], p.skin);
        self.stop(status::event(p, phase::PRE, pending || bad != u32::MAX || due));
    }
}

/// A first half's report as status words: the displacements and the id of a particle
/// gone non-finite (`u32::MAX`: none).
type PreWords = (DispWords, u32);
const NO_PRE_EVENT: PreWords = (DispWords::NONE, u32::MAX);

unsafe fn pre_words(i: usize, a: &Particles, r: integrate::IntegrateReport) -> PreWords {
    (DispWords::of(r.disp, r.disp2), if r.finite { u32::MAX } else { *a.id.add(i) })
}

fn merge_pre(x: PreWords, y: PreWords) -> PreWords {
    (x.0.merge(y.0), x.1.min(y.1))
}

/// Stable LSD radix sort of `keys[0][..n]` (all below `n_cells`) carrying `vals[0]`, in
/// chunks of `CHUNK` with `RADIX` buckets per digit (the CPU's [`CPU_SORT`], or another
/// shape in the tests): per digit a chunk histogram, an exclusive scan and a stable
/// scatter, the same passes the GPU runs. Returns which of the two buffers holds the result.
fn radix_sort<const CHUNK: usize, const RADIX: usize>(
    keys: &mut [Vec<u32>; 2],
    vals: &mut [Vec<u32>; 2],
    counts: &mut [u32],
    levels: &mut [Vec<u32>],
    n: usize,
    n_cells: u32,
) -> usize {
    let shape = SortShape { chunk: CHUNK, radix: RADIX };
    let mut src = 0;
    for pass in 0..shape.passes(n_cells) {
        let shift = pass * shape.bits();
        let (ki, vi) = (P(keys[src].as_mut_ptr()), P(vals[src].as_mut_ptr()));
        let (ko, vo) = (P(keys[1 - src].as_mut_ptr()), P(vals[1 - src].as_mut_ptr()));
        let c = P(counts.as_mut_ptr());
        par(
            shape.chunks(n),
            #[inline(always)]
            |ch| unsafe { bp::radix_histogram::<CHUNK, RADIX>(ch, ki.get(), n, shift, c.get()) },
        );
        CpuBackend::scan_in::<CHUNK>(levels, &mut counts[..shape.histogram(n)]);
        par(
            shape.chunks(n),
            #[inline(always)]
            |ch| unsafe {
                bp::radix_scatter::<CHUNK, RADIX>(ch, ki.get(), vi.get(), ko.get(), vo.get(), n, shift, c.get())
            },
        );
        src = 1 - src;
    }
    src
}

/// Number of scan levels (and their sizes) for `m` elements in chunks of `s.chunk`.
pub(crate) fn scan_level_sizes(s: SortShape, mut m: usize) -> Vec<usize> {
    let mut sizes = Vec::new();
    while m > s.chunk {
        m = s.chunks(m);
        sizes.push(m);
    }
    sizes
}

impl Stages for CpuBackend {
    fn kind(&self) -> &'static str {
        "cpu"
    }

    fn free_memory(&self) -> Result<Option<u64>, Error> {
        crate::limits::host_available().map_err(Error::Physics)
    }

    fn sort_shape(&self) -> SortShape {
        CPU_SORT
    }

    fn device_name(&self) -> String {
        format!("CPU ({} threads, {})", rayon::current_num_threads(), isa::name())
    }

    fn upload(&mut self, w: &World) -> Result<(), Error> {
        let n = w.state.len();
        let p = StepParams { n: n as u32, ..w.params };
        let sizes = ArraySizes::new(&p, CPU_SORT);
        *self.geometry = w.geometry;
        self.triangles = w.objects.triangles.clone();
        self.mesh_cells = w.objects.cells.clone();
        self.object_load = vec![[0.0; 4]; sizes.object_load];
        self.object_force = if self.object_pass { self.object_load.clone() } else { Vec::new() };
        self.layout = StateLayout::new(n, &p);
        self.state = vec![[0.0; 4]; sizes.state];
        for (first, v) in self.layout.initial(&w.state) {
            self.state[first..first + n].copy_from_slice(v);
        }
        self.id = w.state.id.clone();
        self.force = vec![[0.0; 4]; sizes.particles];
        self.torque = vec![[0.0; 4]; sizes.particles];
        self.contacts = ContactSet::new(&sizes);
        self.prev = HistorySet::new(&sizes);
        self.keys = [vec![0; sizes.sort], vec![0; sizes.sort]];
        self.vals = [vec![0; sizes.sort], vec![0; sizes.sort]];
        self.counts = vec![0; sizes.histogram];
        self.levels = sizes.scan_levels.iter().map(|&m| vec![0; m]).collect();
        self.cell_start = vec![0; sizes.cells];
        self.cell_end = vec![0; sizes.cells];
        self.status = status::INIT;
        self.rev_complete = None;
        Ok(())
    }

    fn reset_status(&mut self, entries: &[usize]) -> Result<(), Error> {
        for &e in entries {
            self.status[e] = status::INIT[e];
        }
        Ok(())
    }

    fn read_status(&mut self) -> Result<Status, Error> {
        Ok(Status::from_words(self.status))
    }

    fn integrate_pre(&mut self, p: &StepParams) -> Result<(), Error> {
        if status::stopped(self.status[status::STOP], p, phase::PRE) {
            return Ok(());
        }
        let pending = p.batch_step == 0 && status::overlap_too_deep(self.status[status::MAX_OVERLAP]);
        let a = self.particles();
        let g = &*self.geometry;
        let words = par_fold(
            p.n as usize,
            NO_PRE_EVENT,
            #[inline(always)]
            |i| unsafe { pre_words(i, &a, integrate::integrate_pre(i, &a, p, g)) },
            merge_pre,
        );
        self.record_pre(p, words, pending);
        Ok(())
    }

    fn bbox(&mut self, p: &StepParams) -> Result<(), Error> {
        let first = self.layout.pos();
        let pos = &self.state[first..first + p.n as usize];
        let (lo, hi) = pos
            .par_iter()
            .map(|x| {
                let b = [ordered_bounds(x[0]), ordered_bounds(x[1]), ordered_bounds(x[2])];
                ([b[0].0, b[1].0, b[2].0], [b[0].1, b[1].1, b[2].1])
            })
            .reduce(
                || ([u32::MAX; 3], [0; 3]),
                |a, b| {
                    (
                        [a.0[0].min(b.0[0]), a.0[1].min(b.0[1]), a.0[2].min(b.0[2])],
                        [a.1[0].max(b.1[0]), a.1[1].max(b.1[1]), a.1[2].max(b.1[2])],
                    )
                },
            );
        for d in 0..3 {
            let st = &mut self.status;
            st[status::BBOX_MIN + d] = st[status::BBOX_MIN + d].min(lo[d]);
            st[status::BBOX_MAX + d] = st[status::BBOX_MAX + d].max(hi[d]);
        }
        Ok(())
    }

    fn sort_and_list(&mut self, p: &StepParams) -> Result<(), Error> {
        let n = p.n as usize;
        // Cell keys, then the stable LSD radix sort (histogram, scan, scatter per digit).
        let a = self.particles();
        let (k0, v0) = (P(self.keys[0].as_mut_ptr()), P(self.vals[0].as_mut_ptr()));
        par(
            n,
            #[inline(always)]
            |i| unsafe { bp::cell_key(i, &a, p, k0.get(), v0.get()) },
        );
        let src = radix_sort::<{ CPU_SORT.chunk }, { CPU_SORT.radix }>(
            &mut self.keys,
            &mut self.vals,
            &mut self.counts,
            &mut self.levels,
            n,
            p.n_cells,
        );
        // Reorder into sorted order, array by array into the free block (`StateLayout`),
        // the ids into the sort's free key buffer; the old history rows go to `prev`.
        let perm = P(self.vals[src].as_mut_ptr());
        let st = P(self.state.as_mut_ptr());
        for (from, to) in self.layout.reorder() {
            par(
                n,
                #[inline(always)]
                |k| unsafe { bp::gather(k, perm.get(), st.get().add(from), st.get().add(to)) },
            );
        }
        let (pos, x_ref) = (self.layout.pos(), self.layout.x_ref());
        self.state.copy_within(pos..pos + n, x_ref);
        let (id, spare) = (P(self.id.as_mut_ptr()), P(self.keys[1 - src].as_mut_ptr()));
        par(
            n,
            #[inline(always)]
            |k| unsafe { bp::gather(k, perm.get(), id.get(), spare.get()) },
        );
        std::mem::swap(&mut self.id, &mut self.keys[1 - src]);
        let (old, prev) = (self.contacts.view(), self.prev.view());
        par(
            n,
            #[inline(always)]
            |k| unsafe { bp::reorder_history(k, perm.get(), &old, &prev, p) },
        );
        // Cell ranges over the sorted keys.
        let cells = p.n_cells as usize;
        if self.cell_start.len() < cells {
            let cap = cell_capacity(cells);
            self.cell_start = vec![0; cap];
            self.cell_end = vec![0; cap];
        }
        self.cell_start[..cells].fill(0);
        self.cell_end[..cells].fill(0);
        let keys = P(self.keys[src].as_mut_ptr());
        let (s, e) = (P(self.cell_start.as_mut_ptr()), P(self.cell_end.as_mut_ptr()));
        par(
            n,
            #[inline(always)]
            |k| unsafe { bp::cell_range(k, keys.get(), n, s.get(), e.get()) },
        );
        self.build(p);
        Ok(())
    }

    fn list_again(&mut self, p: &StepParams) -> Result<(), Error> {
        self.build(p);
        Ok(())
    }

    fn grow_slots(&mut self, old: &StepParams, new: &StepParams) -> Result<(), Error> {
        self.prev = self.prev.regrown(old, new);
        self.contacts = ContactSet::new(&ArraySizes::new(new, CPU_SORT));
        Ok(())
    }

    fn force(&mut self, p: &StepParams) -> Result<(), Error> {
        self.force_stage(p, false)
    }

    fn force_post_pre(&mut self, p: &StepParams) -> Result<(), Error> {
        self.force_stage(p, true)
    }

    fn update_objects(&mut self, first: usize, rows: &[WallObject]) -> Result<(), Error> {
        self.geometry.objects[first..first + rows.len()].copy_from_slice(rows);
        Ok(())
    }

    fn object_loads(&mut self, p: &StepParams) -> Result<Vec<ObjectLoad>, Error> {
        Ok(sum_object_loads(&self.object_load, p.n as usize, p.n_objects as usize))
    }

    fn integrate_post(&mut self, p: &StepParams) -> Result<(), Error> {
        if p.integrator != blaze_kernels::params::Integrator::VelocityVerlet as u32
            || status::stopped(self.status[status::STOP], p, phase::POST)
        {
            return Ok(());
        }
        let a = self.particles();
        let g = &*self.geometry;
        par(
            p.n as usize,
            #[inline(always)]
            |i| unsafe { integrate::integrate_post(i, &a, p, g) },
        );
        Ok(())
    }

    fn save_state(&mut self, p: &StepParams) -> Result<FullState, Error> {
        let n = p.n as usize;
        let vec4 = FullState::VEC4_NAMES
            .iter()
            .map(|&name| match name {
                "force" => self.force.clone(),
                "torque" => self.torque.clone(),
                _ => self.layout.span(name).map_or_else(|| vec![IDENTITY; n], |r| self.state[r].to_vec()),
            })
            .collect();
        let c = &self.contacts;
        let (hist_id, hist_xi) = split_history(&c.hist);
        Ok(FullState {
            vec4,
            id: self.id.clone(),
            count: c.count.clone(),
            nbr: relayout(&c.nbr, p, true),
            hist_id: relayout(&hist_id, p, true),
            hist_xi: relayout(&hist_xi, p, true),
        })
    }

    fn load_state(&mut self, p: &StepParams, st: &FullState) -> Result<(), Error> {
        if st.vec4.len() != FullState::VEC4_NAMES.len() {
            return Err(Error::Physics("checkpoint: wrong number of particle arrays".into()));
        }
        for (&name, v) in FullState::VEC4_NAMES.iter().zip(&st.vec4) {
            let dst = match name {
                "force" => &mut self.force[..],
                "torque" => &mut self.torque[..],
                _ => match self.layout.span(name) {
                    Some(r) => &mut self.state[r],
                    None => continue,
                },
            };
            if dst.len() != v.len() {
                return Err(Error::Physics(format!(
                    "checkpoint: {name} holds {} records, expected {}",
                    v.len(),
                    dst.len()
                )));
            }
            dst.copy_from_slice(v);
        }
        self.id = st.id.clone();
        // The previous lists (made by `upload`) need nothing: the next list build writes
        // them before it reads them.
        self.contacts = ContactSet {
            count: st.count.clone(),
            nbr: relayout(&st.nbr, p, false),
            hist: relayout(&merge_history(&st.hist_id, &st.hist_xi), p, false),
            far_planes: vec![0; st.count.len()],
        };
        self.rev_complete = None;
        Ok(())
    }

    fn halo_pack(&mut self, p: &StepParams, idx: &[u32]) -> Result<Vec<[Real; 4]>, Error> {
        let mut out = Vec::with_capacity(halo_arrays(p) * idx.len());
        for a in 0..halo_arrays(p) {
            let src = self.halo_array(a);
            out.extend(idx.iter().map(|&i| src[i as usize]));
        }
        Ok(out)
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
        for a in 0..halo_arrays(p) {
            let dst = self.halo_array(a);
            for (k, &i) in idx.iter().enumerate() {
                dst[i as usize] = rows[a * m + k];
            }
        }
        Ok(())
    }

    fn download(&mut self) -> Result<HostState, Error> {
        let n = self.id.len();
        let l = self.layout;
        let get = |first: usize| self.state[first..first + n].to_vec();
        Ok(HostState {
            pos: get(l.pos()),
            vel: get(l.vel()),
            omega: get(l.omega()),
            orient: l.orient().map_or_else(|| vec![IDENTITY; n], get),
            id: self.id.clone(),
            force: self.force.clone(),
            torque: self.torque.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use blaze_kernels::broad_phase::SHORT_SORT;

    /// SplitMix64: a fixed, portable sequence for test data.
    fn splitmix(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    #[test]
    fn radix_sort_is_a_stable_sort() {
        let mut seed = 7;
        for &(n, n_cells) in
            &[(1usize, 1u32), (255, 3), (256, 1000), (5000, 70_000), (70_001, 1 << 24), (3000, u32::MAX)]
        {
            let k0: Vec<u32> = (0..n).map(|_| (splitmix(&mut seed) % n_cells as u64) as u32).collect();
            let mut expect: Vec<u32> = (0..n as u32).collect();
            expect.sort_by_key(|&i| k0[i as usize]); // std's sort_by_key is stable
                                                     // Long and short chunks give the one stable order.
            for shape in [CPU_SORT, SHORT_SORT] {
                let mut keys = [k0.clone(), vec![0; n]];
                let mut vals = [(0..n as u32).collect(), vec![0; n]];
                let mut counts = vec![0; shape.histogram(n)];
                let mut levels: Vec<Vec<u32>> =
                    scan_level_sizes(shape, counts.len()).into_iter().map(|m| vec![0; m]).collect();
                let src = if shape == CPU_SORT {
                    radix_sort::<{ CPU_SORT.chunk }, { CPU_SORT.radix }>(
                        &mut keys,
                        &mut vals,
                        &mut counts,
                        &mut levels,
                        n,
                        n_cells,
                    )
                } else {
                    radix_sort::<{ SHORT_SORT.chunk }, { SHORT_SORT.radix }>(
                        &mut keys,
                        &mut vals,
                        &mut counts,
                        &mut levels,
                        n,
                        n_cells,
                    )
                };
                assert_eq!(vals[src], expect, "n = {n}, cells = {n_cells}, {shape:?}");
                assert!(keys[src].windows(2).all(|w| w[0] <= w[1]));
            }
        }
    }

    #[test]
    fn scan_matches_prefix_sum() {
        for &m in &[1usize, 32, 33, 256, 257, 1024, 1025, 65_536, 65_537, 300_000] {
            let data: Vec<u32> = (0..m as u32).map(|i| i % 7).collect();
            for shape in [CPU_SORT, SHORT_SORT] {
                let mut d = data.clone();
                let mut levels: Vec<Vec<u32>> = scan_level_sizes(shape, m).into_iter().map(|s| vec![0; s]).collect();
                if shape == CPU_SORT {
                    CpuBackend::scan_in::<{ CPU_SORT.chunk }>(&mut levels, &mut d);
                } else {
                    CpuBackend::scan_in::<{ SHORT_SORT.chunk }>(&mut levels, &mut d);
                }
                let mut run = 0;
                for k in 0..m {
                    assert_eq!(d[k], run, "m = {m}, k = {k}, {shape:?}");
                    run += data[k];
                }
            }
        }
    }
}
