//! Broad phase: uniform grid over the particles' bounding box, stable LSD radix sort of
//! cell keys, reorder, cell ranges, and a Verlet neighbour list built from the 27
//! surrounding cells.
//!
//! The sort and the scan are written as chunk functions: one thread owns `CHUNK`
//! consecutive elements and walks them in order, which makes every pass stable and exact
//! (integer arithmetic only) and lets the CPU run the identical passes over a rayon range.

use crate::arrays::{ld4, st4, Contacts, History, Particles};
use crate::math::{nonzero, tag, untag, Real, Vec3};
use crate::params::{Geometry, StepParams};

/// How a backend splits the radix sort and the scans: elements per thread (`chunk`) and
/// buckets per digit (`radix`, a power of two). A stable sort has one result, so the
/// backends choose apart and still give the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SortShape {
    /// Elements one thread walks in order.
    pub chunk: usize,
    /// Buckets per digit.
    pub radix: usize,
}

/// Long chunks and 8-bit digits: few passes over cache-resident chunks.
pub const CPU_SORT: SortShape = SortShape { chunk: 256, radix: 256 };
/// The GPU's shape: short chunks with 4-bit digits. A GPU thread walks its chunk serially
/// and waits on each load; with the CPU's 256 keys per thread the sort took 1.6-1.7 ms of
/// every rebuild at any size from 1e5 to 1e6 spheres on an H100 (one wave of threads at
/// either size), the main cost of a small bed. With this shape, on an H200,
/// a rebuild took 0.53 ms instead of 1.76 at 1e5 and 1.29 instead of 2.42 at 1e6, but
/// 5.5 instead of 4.8 ms at 4e6, where twice the digit passes cost more than the shorter
/// chunks save (docs/PERFORMANCE.md).
pub const GPU_SORT: SortShape = SHORT_SORT;
/// Chunks of 32 and 4-bit digits (see [`GPU_SORT`]).
pub const SHORT_SORT: SortShape = SortShape { chunk: 32, radix: 16 };

impl SortShape {
    /// Chunks covering `n` elements.
    #[inline(always)]
    pub const fn chunks(self, n: usize) -> usize {
        n.div_ceil(self.chunk)
    }

    /// Entries of the digit histogram of `n` keys.
    pub const fn histogram(self, n: usize) -> usize {
        self.radix * self.chunks(n)
    }

    /// Bits per digit.
    pub const fn bits(self) -> u32 {
        self.radix.trailing_zeros()
    }

    /// Passes needed for keys below `n_cells`.
    pub const fn passes(self, n_cells: u32) -> u32 {
        let bits = 32 - n_cells.saturating_sub(1).leading_zeros();
        let p = bits.div_ceil(self.bits());
        if p > 1 {
            p
        } else {
            1
        }
    }
}

/// Chunk `chunk` of `n` elements in chunks of `CHUNK`.
#[inline(always)]
fn chunk_range<const CHUNK: usize>(chunk: usize, n: usize) -> core::ops::Range<usize> {
    let end = if (chunk + 1) * CHUNK < n { (chunk + 1) * CHUNK } else { n };
    chunk * CHUNK..end
}

#[inline(always)]
fn axis_cell(x: Real, origin: Real, inv_cell: Real, dim: u32) -> u32 {
    let f = (x - origin) * inv_cell;
    // Clamp in float first: identical on both backends for any input, NaN included.
    let max = (dim - 1) as Real;
    let f = if f > 0.0 { f } else { 0.0 };
    let f = if f < max { f } else { max };
    f as u32
}

/// Integer cell coordinates of a point, clamped to the grid.
#[inline(always)]
pub fn cell_coords(x: Vec3, p: &StepParams) -> [u32; 3] {
    [
        axis_cell(x.x, p.grid_origin[0], p.inv_cell, p.grid_dims[0]),
        axis_cell(x.y, p.grid_origin[1], p.inv_cell, p.grid_dims[1]),
        axis_cell(x.z, p.grid_origin[2], p.inv_cell, p.grid_dims[2]),
    ]
}

/// Linear cell index `(cz * ny + cy) * nx + cx`: x varies fastest, correct for any
/// `nx, ny, nz` (the original's hash was only right for `nx == nz`).
#[inline(always)]
pub fn cell_index(c: [u32; 3], dims: [u32; 3]) -> u32 {
    (c[2] * dims[1] + c[1]) * dims[0] + c[0]
}

/// Sort key (cell index) and value (own index) of particle `i`.
///
/// # Safety
/// `i < p.n`; `keys`, `vals` hold `p.n` entries.
#[inline(always)]
pub unsafe fn cell_key(i: usize, a: &Particles, p: &StepParams, keys: *mut u32, vals: *mut u32) {
    let x = Vec3::from4(ld4(a.pos.add(i)));
    *keys.add(i) = cell_index(cell_coords(x, p), p.grid_dims);
    *vals.add(i) = i as u32;
}

/// Radix pass 1: digit histogram of one chunk, written digit-major
/// (`counts[digit * n_chunks + chunk]`) so that an exclusive scan of `counts` gives every
/// (digit, chunk) its first output slot, in stable order.
///
/// # Safety
/// `chunk < n.div_ceil(CHUNK)`; `counts` holds `RADIX * n.div_ceil(CHUNK)` entries.
#[inline(always)]
pub unsafe fn radix_histogram<const CHUNK: usize, const RADIX: usize>(
    chunk: usize,
    keys: *const u32,
    n: usize,
    shift: u32,
    counts: *mut u32,
) {
    let n_chunks = n.div_ceil(CHUNK);
    let mut local = [0u32; RADIX];
    for k in chunk_range::<CHUNK>(chunk, n) {
        let d = ((*keys.add(k) >> shift) as usize) & (RADIX - 1);
        local[d] += 1;
    }
    for (d, c) in local.iter().enumerate() {
        *counts.add(d * n_chunks + chunk) = *c;
    }
}

/// Radix pass 3: moves one chunk's elements to their scanned slots, in order (stable).
///
/// # Safety
/// `offsets` is the exclusive scan of the histogram of `keys_in`; outputs hold `n` entries.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub unsafe fn radix_scatter<const CHUNK: usize, const RADIX: usize>(
    chunk: usize,
    keys_in: *const u32,
    vals_in: *const u32,
    keys_out: *mut u32,
    vals_out: *mut u32,
    n: usize,
    shift: u32,
    offsets: *const u32,
) {
    let n_chunks = n.div_ceil(CHUNK);
    let mut next = [0u32; RADIX];
    for (d, o) in next.iter_mut().enumerate() {
        *o = *offsets.add(d * n_chunks + chunk);
    }
    for k in chunk_range::<CHUNK>(chunk, n) {
        let key = *keys_in.add(k);
        let d = ((key >> shift) as usize) & (RADIX - 1);
        let o = next[d] as usize;
        next[d] += 1;
        *keys_out.add(o) = key;
        *vals_out.add(o) = *vals_in.add(k);
    }
}

/// Scan pass 1: the sum of one chunk.
///
/// # Safety
/// `chunk < n.div_ceil(CHUNK)`; `sums` holds `n.div_ceil(CHUNK)` entries.
#[inline(always)]
pub unsafe fn scan_chunk_sum<const CHUNK: usize>(chunk: usize, data: *const u32, n: usize, sums: *mut u32) {
    let mut s = 0u32;
    for k in chunk_range::<CHUNK>(chunk, n) {
        s += *data.add(k);
    }
    *sums.add(chunk) = s;
}

/// Scan pass 2: exclusive prefix sum of one chunk in place, starting from `base` (the
/// scanned sum of the chunks before it).
///
/// # Safety
/// `chunk < n.div_ceil(CHUNK)`.
#[inline(always)]
pub unsafe fn scan_chunk_apply<const CHUNK: usize>(chunk: usize, data: *mut u32, n: usize, base: u32) {
    let mut run = base;
    for k in chunk_range::<CHUNK>(chunk, n) {
        let v = *data.add(k);
        *data.add(k) = run;
        run += v;
    }
}

/// Moves entry `perm[k]` of `src` to entry `k` of `dst`: one per-particle array of the
/// reorder into sorted order. The backends run it array by array, each into a free buffer
/// of the same size, so one set of particle arrays suffices (no second set to sort into).
///
/// # Safety
/// `k` below the arrays' length; `src` and `dst` do not overlap.
#[inline(always)]
pub unsafe fn gather<T: Copy>(k: usize, perm: *const u32, src: *const T, dst: *mut T) {
    *dst.add(k) = *src.add(*perm.add(k) as usize);
}

/// Moves entry `k` of `src` to entry `idx[k]` of `dst`: the inverse of [`gather`], which
/// writes the rows of a decomposed run's halo refresh into a subdomain's ghost particles
/// (`blaze_host::decomp`).
///
/// # Safety
/// `k` below the length of `idx` and `src`; every `idx` entry below the length of `dst`
/// and distinct (each destination has one writer).
#[inline(always)]
pub unsafe fn scatter<T: Copy>(k: usize, idx: *const u32, src: *const T, dst: *mut T) {
    *dst.add(*idx.add(k) as usize) = *src.add(k);
}

/// Moves the neighbour history rows of particle `perm[k]` of `src` to particle `k` of
/// `dst`, which the neighbour build then reads as the previous list. Without friction
/// there are no springs to carry over: the count only, `dst` holds no rows.
///
/// # Safety
/// `k < p.n`; all arrays sized for `p`.
#[inline(always)]
pub unsafe fn reorder_history(k: usize, perm: *const u32, src: &Contacts, dst: &History, p: &StepParams) {
    let j = *perm.add(k) as usize;
    let cnt = *src.count.add(j);
    *dst.count.add(k) = cnt;
    if !p.friction() {
        return;
    }
    let cnt = if (cnt as usize) < p.slots as usize { cnt as usize } else { p.slots as usize };
    for s in 0..cnt {
        st4(dst.hist.add(p.slot(k, s)), ld4(src.hist.add(p.slot(j, s))));
    }
}

/// Marks where each occupied cell starts and ends in the sorted key array. Cells not
/// marked keep `start == end == 0` (cleared before this pass).
///
/// # Safety
/// `k < n`; `start`, `end` hold `p.n_cells` entries.
#[inline(always)]
pub unsafe fn cell_range(k: usize, keys: *const u32, n: usize, start: *mut u32, end: *mut u32) {
    let key = *keys.add(k);
    if k == 0 || *keys.add(k - 1) != key {
        *start.add(key as usize) = k as u32;
    }
    if k + 1 == n || *keys.add(k + 1) != key {
        *end.add(key as usize) = k as u32 + 1;
    }
}

/// Builds the Verlet list of particle `i` from the 27 cells around it, in a fixed order
/// (cells z, y, x ascending, then sorted index: each row of three cells is one run of
/// the sorted particles), and carries each pair's tangential spring
/// over from `prev` (this particle's previous list, already in the new order) by matching
/// partner ids. Returns the number of neighbours found, which may exceed `p.slots`: the
/// host then grows the list and rebuilds.
///
/// # Safety
/// `i < p.n`; arrays sized for `p`; `prev` rows belong to the same particle order as `a`.
#[inline(always)]
pub unsafe fn build_neighbors(
    i: usize,
    a: &Particles,
    prev: &History,
    p: &StepParams,
    g: &Geometry,
    cell_start: *const u32,
    cell_end: *const u32,
) -> u32 {
    let slots = p.slots as usize;
    let pi = ld4(a.pos.add(i));
    let xi = Vec3::from4(pi);
    let c = cell_coords(xi, p);
    let prev_cnt = *prev.count.add(i) as usize;
    // Without friction every spring is zero, and `prev` holds no rows.
    let prev_cnt = if !p.friction() {
        0
    } else if prev_cnt < slots {
        prev_cnt
    } else {
        slots
    };
    let mut count = 0usize;
    for dz in 0..3u32 {
        let z = c[2] + dz;
        if z == 0 || z > p.grid_dims[2] {
            continue;
        }
        for dy in 0..3u32 {
            let y = c[1] + dy;
            if y == 0 || y > p.grid_dims[1] {
                continue;
            }
            // The row's (up to) three cells are consecutive in the sorted order, so their
            // particles are one run: from the first occupied cell's start to the last's end.
            let x0 = if c[0] == 0 { 0 } else { c[0] - 1 };
            let x1 = if c[0] + 1 < p.grid_dims[0] { c[0] + 1 } else { p.grid_dims[0] - 1 };
            let row = cell_index([0, y - 1, z - 1], p.grid_dims) as usize;
            let (mut s, mut e) = (u32::MAX, 0);
            for x in x0..=x1 {
                let end = *cell_end.add(row + x as usize);
                if end != 0 {
                    s = s.min(*cell_start.add(row + x as usize));
                    e = end;
                }
            }
            for j in s as usize..e as usize {
                if j == i {
                    continue;
                }
                let pj = ld4(a.pos.add(j));
                let cut = pi[3] + pj[3] + p.skin;
                if (xi - Vec3::from4(pj)).length_squared() >= cut * cut {
                    continue;
                }
                if count < slots {
                    let k = p.slot(i, count);
                    let gid = *a.id.add(j);
                    let mut hist = [0.0, 0.0, 0.0, tag(gid)];
                    for s2 in 0..prev_cnt {
                        let h = ld4(prev.hist.add(p.slot(i, s2)));
                        if untag(h[3]) == gid {
                            hist = h;
                            break;
                        }
                    }
                    *a.contacts.nbr.add(k) = j as u32;
                    st4(a.contacts.hist.add(k), hist);
                }
                count += 1;
            }
        }
    }
    *a.contacts.count.add(i) = count as u32;
    *a.contacts.far_planes.add(i) = far_planes(i, a, p, g);
    count as u32
}

/// The planes particle `i` cannot touch before the next build, as bits: those more than
/// twice the skin beyond its radius (plus a rounding margin) with a zero spring. Until the
/// next build the particle moves at most one skin from where it is now (the rebuild test,
/// `status::rebuild_due`, has that bound), so such a plane stays out of contact and its
/// spring stays zero: skipping it gives the same bits as evaluating it.
/// A box's particles mostly touch none of its walls, whose springs the force stage would
/// otherwise read every step.
///
/// # Safety
/// As [`build_neighbors`].
#[inline(always)]
pub unsafe fn far_planes(i: usize, a: &Particles, p: &StepParams, g: &Geometry) -> u32 {
    let pi = ld4(a.pos.add(i));
    let x = Vec3::from4(pi);
    let n = p.n as usize;
    let mut far = 0u32;
    for w in 0..p.n_planes as usize {
        let plane = g.plane(w);
        let gap = Vec3::from3(plane.normal).dot(x) - plane.offset - pi[3];
        let margin = 2.0 * p.skin + 1e-5 * (plane.offset.abs() + x.x.abs() + x.y.abs() + x.z.abs() + pi[3]);
        if gap > margin && !nonzero(ld4(a.wall_xi.add(w * n + i))) {
            far |= 1 << w;
        }
    }
    far
}

/// The reverse-slot table of particle `i` for the half force evaluation: for each slot
/// whose partner `j` has the higher id (a pair `i` leads), the slot of `j` that lists `i`.
/// A list built by [`build_neighbors`] is in ascending neighbour index, so a binary search
/// finds it. Returns the number of pairs `i` leads, or `None` when some partner does not
/// list `i` (an unsorted or one-sided list): the caller then evaluates every pair from
/// both sides.
///
/// # Safety
/// `i < p.n`; `rev` holds an entry for every slot of `p`.
#[inline(always)]
pub unsafe fn reverse_slots(i: usize, a: &Particles, p: &StepParams, rev: *mut u32) -> Option<u32> {
    let c = &a.contacts;
    let slots = p.slots as usize;
    let listed = |j: usize| (*c.count.add(j) as usize).min(slots);
    let key = *a.id.add(i);
    let mut leads = 0;
    for s in 0..listed(i) {
        let k = p.slot(i, s);
        if key > untag(ld4(c.hist.add(k))[3]) {
            continue;
        }
        let j = *c.nbr.add(k) as usize;
        let (mut lo, mut hi) = (0, listed(j));
        while lo < hi {
            let mid = (lo + hi) / 2;
            if (*c.nbr.add(p.slot(j, mid)) as usize) < i {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        if lo == listed(j) || *c.nbr.add(p.slot(j, lo)) as usize != i {
            return None;
        }
        *rev.add(k) = p.slot(j, lo) as u32;
        leads += 1;
    }
    Some(leads)
}

/// Writes the pairs `i` leads, as (i, slot), to `pairs[first..]` and returns the index
/// after the last: the GPU's pair list, one thread per pair, so that one particle's many
/// contacts do not hold up a warp.
///
/// # Safety
/// As [`reverse_slots`]; `pairs` has room for the pairs from `first` on.
#[inline(always)]
pub unsafe fn list_lead_pairs(i: usize, a: &Particles, p: &StepParams, first: u32, pairs: *mut [u32; 2]) -> u32 {
    let c = &a.contacts;
    let key = *a.id.add(i);
    let mut t = first as usize;
    for s in 0..(*c.count.add(i) as usize).min(p.slots as usize) {
        if key <= untag(ld4(c.hist.add(p.slot(i, s)))[3]) {
            *pairs.add(t) = [i as u32, s as u32];
            t += 1;
        }
    }
    t as u32
}
