//! GPU entry points: each maps the thread index to one call of the shared functions and
//! folds the per-thread report into the status array with exact integer atomics.

use core::arch::asm;
use core::arch::nvptx::{_block_dim_x, _block_idx_x, _thread_idx_x};

use crate::arrays::{ld4, Contacts, History, Particles, Record};
use crate::broad_phase::GPU_SORT;
use crate::lanes::{Fold, Lanes, TILE};
use crate::math::{ordered_bounds, status_bits, Real};
use crate::params::{flags, Geometry, StepParams};
use crate::{broad_phase as bp, force, integrate, status};

// The per-scene tables live in constant memory; the host writes them once per scene.
core::arch::global_asm!(".const .align 16 .b8 GEOM[{size}];", size = const core::mem::size_of::<Geometry>());

#[inline(always)]
fn geom() -> &'static Geometry {
    let p: u64;
    unsafe {
        asm!("cvta.const.u64 {p}, GEOM;", p = out(reg64) p);
        &*(p as *const Geometry)
    }
}

#[inline(always)]
fn tid() -> usize {
    unsafe { (_block_idx_x() as usize) * (_block_dim_x() as usize) + _thread_idx_x() as usize }
}

#[inline(always)]
unsafe fn atomic_max(addr: *mut u32, v: u32) {
    asm!("red.max.u32 [{a}], {v};", a = in(reg64) addr, v = in(reg32) v);
}

#[inline(always)]
unsafe fn atomic_min(addr: *mut u32, v: u32) {
    asm!("red.min.u32 [{a}], {v};", a = in(reg64) addr, v = in(reg32) v);
}

/// Records a batch event (`status::event`): the first one wins.
#[inline(always)]
unsafe fn stop(st: *mut u32, code: Option<u32>) {
    if let Some(c) = code {
        atomic_min(st.add(status::STOP), c);
    }
}

/// The value of lane `lane ^ k` (every lane must take part).
#[inline(always)]
unsafe fn lane_xor(v: u32, k: u32) -> u32 {
    let o: u32;
    asm!("shfl.sync.bfly.b32 {o}, {v}, {k}, 0x1f, 0xffffffff;", o = out(reg32) o, v = in(reg32) v, k = in(reg32) k);
    o
}

/// `v` folded over the 32 lanes of the warp with `f` (every lane must take part). Written
/// out: as a loop over the offsets, the offsets went to local memory.
#[inline(always)]
unsafe fn warp_fold(v: u32, f: fn(u32, u32) -> u32) -> u32 {
    let v = f(v, lane_xor(v, 16));
    let v = f(v, lane_xor(v, 8));
    let v = f(v, lane_xor(v, 4));
    let v = f(v, lane_xor(v, 2));
    f(v, lane_xor(v, 1))
}

/// First half of the step. Every thread of a warp reaches the reductions (the launch
/// covers whole warps); at most one atomic per warp and word.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn integrate_pre(a: Particles, p: StepParams, st: *mut u32) {
    let i = tid();
    let run = i < p.n as usize && !status::stopped(*st.add(status::STOP), &p, status::phase::PRE);
    if run && i == 0 && p.batch_step == 0 {
        // The force stage before the batch ran outside it: its overlap is still unchecked.
        stop(st, status::event(&p, status::phase::PRE, status::overlap_too_deep(*st.add(status::MAX_OVERLAP))));
    }
    let mut w = status::DispWords::NONE;
    if run {
        let r = integrate::integrate_pre(i, &a, &p, geom());
        w = status::DispWords::of(r.disp, r.disp2);
        if !r.finite {
            atomic_min(st.add(status::BAD_PARTICLE), *a.id.add(i));
            stop(st, status::event(&p, status::phase::PRE, true));
        }
    }
    let max2 = warp_fold(w.max2, u32::max);
    let lo = [warp_fold(w.lo[0], u32::min), warp_fold(w.lo[1], u32::min), warp_fold(w.lo[2], u32::min)];
    let hi = [warp_fold(w.hi[0], u32::max), warp_fold(w.hi[1], u32::max), warp_fold(w.hi[2], u32::max)];
    // Seven atomics per warp on one 32-byte sector of the status took 3.5x the
    // integration's time at 1e6 spheres on an H100 (docs/PERFORMANCE.md). So
    // lane k takes word k (constant indices: an index by lane puts the arrays in local
    // memory), and only a warp that moves its word issues the atomic: the words gather
    // since the last build, so after its first step few warps do. Skipping a value the
    // word already passes leaves the same final word.
    let (word, v, is_min) = match _thread_idx_x() % 32 {
        0 => (status::MAX_DISP2, max2, false),
        1 => (status::DISP_MIN, lo[0], true),
        2 => (status::DISP_MIN + 1, lo[1], true),
        3 => (status::DISP_MIN + 2, lo[2], true),
        4 => (status::DISP_MAX, hi[0], false),
        5 => (status::DISP_MAX + 1, hi[1], false),
        6 => (status::DISP_MAX + 2, hi[2], false),
        _ => return,
    };
    let addr = st.add(word);
    let now = core::ptr::read_volatile(addr);
    if is_min && v < now {
        atomic_min(addr, v);
    } else if !is_min && v > now {
        atomic_max(addr, v);
    }
}

/// Second half of the step.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn integrate_post(a: Particles, p: StepParams, st: *const u32) {
    let i = tid();
    if i < p.n as usize && !status::stopped(*st.add(status::STOP), &p, status::phase::POST) {
        integrate::integrate_post(i, &a, &p, geom());
    }
}

/// `true` when a force-stage kernel must not run: an earlier stage stopped the batch, or
/// this step's first half used up the skin. Only the displacements of all particles tell
/// that, so in a batch the force stage's kernels test it, every thread alike on the same
/// words, and record it as the first half's event.
#[inline(always)]
unsafe fn force_stopped(st: *mut u32, p: &StepParams) -> bool {
    if status::stopped(*st.add(status::STOP), p, status::phase::FORCE) {
        return true;
    }
    let due = p.flags & flags::BATCH != 0 && status::rebuild_due(|k| *st.add(k), p.skin);
    if due {
        stop(st, Some(status::stop_code(p.batch_step, status::phase::PRE)));
    }
    due
}

/// Folds a particle's force report into the status: the overlap guard.
#[inline(always)]
unsafe fn report_force(st: *mut u32, p: &StepParams, r: force::ForceReport) {
    let ratio = status_bits(r.max_overlap_ratio);
    atomic_max(st.add(status::MAX_OVERLAP), ratio);
    stop(st, status::event(p, status::phase::FORCE, status::overlap_too_deep(ratio)));
}

/// Contact forces, one entry point per specialisation (see `force::force_particle`); the
/// sphere entries without `objects` are for scenes without boundary objects.
macro_rules! force_entry {
    ($name:ident, $friction:literal, $rotation:literal, $poly:literal, $objects:literal) => {
        /// Contact forces.
        #[no_mangle]
        pub unsafe extern "ptx-kernel" fn $name(a: Particles, p: StepParams, st: *mut u32) {
            let i = tid();
            if i >= p.n as usize || force_stopped(st, &p) {
                return;
            }
            report_force(st, &p, force::force_particle::<$friction, $rotation, $poly, $objects>(i, &a, &p, geom()));
        }
    };
}
force_entry!(force_friction_rotation, true, true, false, false);
force_entry!(force_rotation, false, true, false, false);
force_entry!(force_plain, false, false, false, false);
force_entry!(force_objects_friction_rotation, true, true, false, true);
force_entry!(force_objects_rotation, false, true, false, true);
force_entry!(force_objects_plain, false, false, false, true);
force_entry!(force_poly_friction, true, true, true, true);
force_entry!(force_poly, false, true, true, true);

/// Appends `item` to `list` (its length at `len`) when `keep`, one atomic per warp: the
/// order of the list depends on scheduling, so only order-free work may read it.
#[inline(always)]
unsafe fn append(list: *mut [u32; 2], len: *mut u32, keep: bool, item: [u32; 2]) {
    let (active, ballot, lane, below): (u32, u32, u32, u32);
    asm!("activemask.b32 {m};", m = out(reg32) active);
    asm!(
        "{{ .reg .pred k; setp.ne.u32 k, {keep}, 0; vote.sync.ballot.b32 {b}, k, {m}; }}",
        keep = in(reg32) keep as u32, b = out(reg32) ballot, m = in(reg32) active,
    );
    asm!("mov.u32 {l}, %laneid;", l = out(reg32) lane);
    asm!("mov.u32 {x}, %lanemask_lt;", x = out(reg32) below);
    if ballot == 0 {
        return;
    }
    let leader = ballot.trailing_zeros();
    let mut base = 0u32;
    if lane == leader {
        asm!("atom.add.u32 {o}, [{a}], {v};", o = out(reg32) base, a = in(reg64) len, v = in(reg32) ballot.count_ones());
    }
    let first: u32;
    asm!("shfl.sync.idx.b32 {d}, {s}, {l}, 0x1f, {m};", d = out(reg32) first, s = in(reg32) base, l = in(reg32) leader, m = in(reg32) active);
    if keep {
        *list.add((first + (ballot & below).count_ones()) as usize) = item;
    }
}

/// `TILE` consecutive lanes of a warp that share one pair's contact ([`Lanes`]).
struct Tile {
    lane: u32,
    mask: u32,
}

impl Tile {
    /// This thread's tile (the launch covers whole tiles: blocks are whole warps).
    #[inline(always)]
    unsafe fn new() -> Tile {
        let lane: u32;
        asm!("mov.u32 {l}, %laneid;", l = out(reg32) lane);
        let base = lane & !(TILE as u32 - 1);
        Tile { lane: lane - base, mask: ((1u32 << TILE) - 1) << base }
    }

    /// The word of lane `lane ^ k` of the tile.
    #[inline(always)]
    unsafe fn bfly(&self, w: u32, k: u32) -> u32 {
        let o: u32;
        asm!("shfl.sync.bfly.b32 {o}, {w}, {k}, 0x1f, {m};", o = out(reg32) o, w = in(reg32) w, k = in(reg32) k, m = in(reg32) self.mask);
        o
    }

    /// `true` in every lane when `v` holds in some lane of the tile.
    #[inline(always)]
    unsafe fn any(&self, v: bool) -> bool {
        let out: u32;
        asm!(
            "{{ .reg .pred p, q; setp.ne.u32 p, {v}, 0; vote.sync.any.pred q, p, {m}; selp.u32 {o}, 1, 0, q; }}",
            v = in(reg32) v as u32, m = in(reg32) self.mask, o = out(reg32) out,
        );
        out != 0
    }
}

impl Lanes for Tile {
    #[inline(always)]
    fn fold<T: Fold>(&self, count: usize, mut item: impl FnMut(usize) -> T) -> T {
        const { assert!(TILE == 8, "the butterfly below is written out for 8 lanes") };
        let mut acc = T::EMPTY;
        let mut k = self.lane as usize;
        while k < count {
            acc = acc.join(item(k));
            if acc.done() {
                break;
            }
            k += TILE;
        }
        // Written out: as a loop over the offsets, the offsets went to local memory.
        unsafe {
            acc = acc.join(acc.map_words(&mut |w| self.bfly(w, 4)));
            acc = acc.join(acc.map_words(&mut |w| self.bfly(w, 2)));
            acc.join(acc.map_words(&mut |w| self.bfly(w, 1)))
        }
    }

    #[inline(always)]
    fn leader(&self) -> bool {
        self.lane == 0
    }
}

/// The half evaluation (`force::lead_pair_force`, then `force::gather_pair_forces`): a
/// tile of threads per listed pair, then a thread per particle summing its slots in order, the same
/// bits as the entries above. Polyhedron pairs cost so much and so unevenly that a thread
/// per particle waits for its slowest neighbour; a thread per pair does not. A screen
/// first rejects the pairs that are clearly apart (most of a bed's listed pairs), so that
/// the pair kernel's warps hold only pairs that need the whole test: a warp costs what its
/// dearest pair costs.
macro_rules! half_entries {
    ($screen:ident, $pairs:ident, $gather:ident, $friction:literal, $rotation:literal, $poly:literal) => {
        /// Half evaluation, pass 1a: a thread per pair of `pairs` (`broad_phase::list_lead_pairs`);
        /// those that need the whole test go to `live` (`n_live` starts at zero).
        #[no_mangle]
        pub unsafe extern "ptx-kernel" fn $screen(
            a: Particles,
            p: StepParams,
            r: force::PairResults,
            pairs: *const [u32; 2],
            n_pairs: u32,
            live: *mut [u32; 2],
            n_live: *mut u32,
            st: *mut u32,
        ) {
            let t = tid();
            if t >= n_pairs as usize || force_stopped(st, &p) {
                return;
            }
            let [i, s] = *pairs.add(t);
            let keep = force::lead_pair_screen::<$friction, $poly>(i as usize, s as usize, &a, &p, geom(), &r);
            append(live, n_live, keep, [i, s]);
        }

        /// Half evaluation, pass 1b: a [`Tile`] of `TILE` threads per pair of `live`
        /// (launched for all listed pairs; those beyond `n_live` return at once).
        #[no_mangle]
        pub unsafe extern "ptx-kernel" fn $pairs(
            a: Particles,
            p: StepParams,
            r: force::PairResults,
            live: *const [u32; 2],
            n_live: *const u32,
            st: *mut u32,
        ) {
            let pair = tid() / TILE;
            // A whole tile returns, or none of its lanes.
            if pair >= *n_live as usize {
                return;
            }
            let tile = Tile::new();
            if tile.any(force_stopped(st, &p)) {
                return;
            }
            let [i, s] = *live.add(pair);
            force::lead_pair_force::<$friction, $rotation, $poly, _>(&tile, i as usize, s as usize, &a, &p, geom(), &r);
        }

        /// Half evaluation, pass 2: a particle's pair results, walls and objects.
        #[no_mangle]
        pub unsafe extern "ptx-kernel" fn $gather(a: Particles, p: StepParams, r: force::PairResults, st: *mut u32) {
            let i = tid();
            if i >= p.n as usize || force_stopped(st, &p) {
                return;
            }
            report_force(st, &p, force::gather_pair_forces::<$friction, $rotation, $poly>(i, &a, &p, geom(), &r));
        }
    };
}
half_entries!(screen_poly_friction, pairs_poly_friction, gather_poly_friction, true, true, true);
half_entries!(screen_poly, pairs_poly, gather_poly, false, true, true);

/// The object pass (`force::object_pass`): a thread per particle and object, object-major.
macro_rules! object_entry {
    ($name:ident, $friction:literal, $rotation:literal, $poly:literal) => {
        /// Object forces per particle and object.
        #[no_mangle]
        pub unsafe extern "ptx-kernel" fn $name(a: Particles, p: StepParams, st: *mut u32) {
            let t = tid();
            let n = p.n as usize;
            if n == 0 || t >= n * p.n_objects as usize || force_stopped(st, &p) {
                return;
            }
            force::object_pass::<$friction, $rotation, $poly>(t % n, t / n, &a, &p, geom());
        }
    };
}
object_entry!(objects_friction_rotation, true, true, false);
object_entry!(objects_rotation, false, true, false);
object_entry!(objects_plain, false, false, false);
object_entry!(objects_poly_friction, true, true, true);
object_entry!(objects_poly, false, true, true);

/// Pair table, pass 1: reverse slots and the number of pairs each particle leads
/// (`counts`, scanned next); `one_sided` is raised when a list is not symmetric.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn pair_counts(
    a: Particles,
    p: StepParams,
    rev: *mut u32,
    counts: *mut u32,
    one_sided: *mut u32,
) {
    let i = tid();
    if i < p.n as usize {
        let c = bp::reverse_slots(i, &a, &p, rev);
        if c.is_none() {
            atomic_max(one_sided, 1);
        }
        *counts.add(i) = c.unwrap_or(0);
    }
}

/// Pair table, pass 2: each particle's pairs from its scanned offset; the last particle
/// writes the total.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn pair_list(
    a: Particles,
    p: StepParams,
    offsets: *const u32,
    pairs: *mut [u32; 2],
    total: *mut u32,
) {
    let i = tid();
    let n = p.n as usize;
    if i < n {
        let end = bp::list_lead_pairs(i, &a, &p, *offsets.add(i), pairs);
        if i + 1 == n {
            *total = end;
        }
    }
}

/// Bounding box of the particle centres.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn bbox(a: Particles, n: u32, st: *mut u32) {
    let i = tid();
    if i >= n as usize {
        return;
    }
    let x = ld4(a.pos.add(i));
    for d in 0..3 {
        let (lo, hi) = ordered_bounds(x[d]);
        atomic_min(st.add(status::BBOX_MIN + d), lo);
        atomic_max(st.add(status::BBOX_MAX + d), hi);
    }
}

/// Cell keys.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn cell_key(a: Particles, p: StepParams, keys: *mut u32, vals: *mut u32) {
    let i = tid();
    if i < p.n as usize {
        bp::cell_key(i, &a, &p, keys, vals);
    }
}

/// Radix digit histogram.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn radix_histogram(keys: *const u32, n: u32, shift: u32, counts: *mut u32) {
    let c = tid();
    if c < GPU_SORT.chunks(n as usize) {
        bp::radix_histogram::<{ GPU_SORT.chunk }, { GPU_SORT.radix }>(c, keys, n as usize, shift, counts);
    }
}

/// Radix scatter.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn radix_scatter(
    keys_in: *const u32,
    vals_in: *const u32,
    keys_out: *mut u32,
    vals_out: *mut u32,
    n: u32,
    shift: u32,
    offsets: *const u32,
) {
    let c = tid();
    if c < GPU_SORT.chunks(n as usize) {
        bp::radix_scatter::<{ GPU_SORT.chunk }, { GPU_SORT.radix }>(
            c, keys_in, vals_in, keys_out, vals_out, n as usize, shift, offsets,
        );
    }
}

/// Scan: chunk sums.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn scan_chunk_sum(data: *const u32, n: u32, sums: *mut u32) {
    let c = tid();
    if c < GPU_SORT.chunks(n as usize) {
        bp::scan_chunk_sum::<{ GPU_SORT.chunk }>(c, data, n as usize, sums);
    }
}

/// Scan: in-place exclusive scan of each chunk from its base (`bases[chunk]`, or 0 when
/// `bases` is null: a single chunk).
#[no_mangle]
pub unsafe extern "ptx-kernel" fn scan_chunk_apply(data: *mut u32, n: u32, bases: *const u32) {
    let c = tid();
    if c < GPU_SORT.chunks(n as usize) {
        let base = if bases.is_null() { 0 } else { *bases.add(c) };
        bp::scan_chunk_apply::<{ GPU_SORT.chunk }>(c, data, n as usize, base);
    }
}

/// Reorder into sorted order: one four-lane particle array.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn gather4(perm: *const u32, src: *const [Real; 4], dst: *mut [Real; 4], n: u32) {
    let k = tid();
    if k < n as usize {
        bp::gather(k, perm, src.cast::<Record>(), dst.cast::<Record>());
    }
}

/// Halo refresh of a decomposed run: rows into the ghosts' entries of one four-lane array.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn scatter4(idx: *const u32, src: *const [Real; 4], dst: *mut [Real; 4], n: u32) {
    let k = tid();
    if k < n as usize {
        bp::scatter(k, idx, src.cast::<Record>(), dst.cast::<Record>());
    }
}

/// Reorder into sorted order: one `u32` particle array.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn gather1(perm: *const u32, src: *const u32, dst: *mut u32, n: u32) {
    let k = tid();
    if k < n as usize {
        bp::gather(k, perm, src, dst);
    }
}

/// Reorder into sorted order: the neighbour history rows.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn reorder_history(perm: *const u32, src: Contacts, dst: History, p: StepParams) {
    let k = tid();
    if k < p.n as usize {
        bp::reorder_history(k, perm, &src, &dst, &p);
    }
}

/// Cell start/end.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn cell_range(keys: *const u32, n: u32, start: *mut u32, end: *mut u32) {
    let k = tid();
    if k < n as usize {
        bp::cell_range(k, keys, n as usize, start, end);
    }
}

/// Verlet neighbour lists.
#[no_mangle]
pub unsafe extern "ptx-kernel" fn build_neighbors(
    a: Particles,
    prev: History,
    p: StepParams,
    start: *const u32,
    end: *const u32,
    st: *mut u32,
) {
    let i = tid();
    if i < p.n as usize {
        let c = bp::build_neighbors(i, &a, &prev, &p, geom(), start, end);
        atomic_max(st.add(status::MAX_NEIGHBOURS), c);
    }
}
