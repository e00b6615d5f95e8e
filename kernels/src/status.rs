//! The step status word array: what the host reads back to decide on rebuilds and to
//! catch unstable runs. Every entry is a `u32` combined with an exact integer min or max,
//! so the result does not depend on thread order.
//!
//! **Batches.** A GPU runs many steps between two reads (`flags::BATCH`): the host needs
//! the status only when something happens, so each kernel of a batch tests for the events
//! the host would act on (a neighbour list used up, a non-finite state, an overlap beyond
//! the guard) and records the first one in [`STOP`]. Every later kernel of the batch then
//! returns at once, which leaves the state exactly where the step-by-step path would have
//! stopped to act: the host reads the status at the end of the batch and goes on from there
//! with the same bits.

use crate::math::{ordered_bounds, ordered_to_f32, status_bits, Real, Vec3};
use crate::params::{flags, StepParams};

/// The status words by name: what the host reads back (`#[repr(C)]`, all `u32`, so its
/// layout is the word array the kernels reduce into; the word indices below are its
/// fields' offsets).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Status {
    /// Largest squared displacement since the last neighbour build, over the steps since
    /// (`f32` bits, >= 0).
    pub max_disp2: u32,
    /// Least displacement since the last neighbour build, x y z, over the steps since, as
    /// [`crate::math::f32_to_ordered`] (rounded down): with `disp_max` a box that holds
    /// every particle's displacement at every step since.
    pub disp_min: [u32; 3],
    /// Largest displacement since the last neighbour build, x y z (rounded up).
    pub disp_max: [u32; 3],
    /// Largest overlap / smaller radius of any contact in the last force stage (`f32` bits).
    pub max_overlap: u32,
    /// Lowest global id of a particle with a non-finite position or velocity (`u32::MAX`: none).
    pub bad_particle: u32,
    /// Largest neighbour count found by the last build (may exceed the slot capacity).
    pub max_neighbours: u32,
    /// Bounding box minimum, x y z, as [`crate::math::f32_to_ordered`].
    pub bbox_min: [u32; 3],
    /// Bounding box maximum, x y z, as [`crate::math::f32_to_ordered`].
    pub bbox_max: [u32; 3],
    /// The first event of a batch that needs the host, as [`stop_code`] (`u32::MAX`: none).
    pub stop: u32,
}

/// Index of the status word at byte offset `bytes` of [`Status`].
const fn word(bytes: usize) -> usize {
    bytes / core::mem::size_of::<u32>()
}

/// [`Status::max_disp2`].
pub const MAX_DISP2: usize = word(core::mem::offset_of!(Status, max_disp2));
/// [`Status::disp_min`] (x; y and z follow).
pub const DISP_MIN: usize = word(core::mem::offset_of!(Status, disp_min));
/// [`Status::disp_max`] (x; y and z follow).
pub const DISP_MAX: usize = word(core::mem::offset_of!(Status, disp_max));
/// [`Status::max_overlap`].
pub const MAX_OVERLAP: usize = word(core::mem::offset_of!(Status, max_overlap));
/// [`Status::bad_particle`].
pub const BAD_PARTICLE: usize = word(core::mem::offset_of!(Status, bad_particle));
/// [`Status::max_neighbours`].
pub const MAX_NEIGHBOURS: usize = word(core::mem::offset_of!(Status, max_neighbours));
/// [`Status::bbox_min`] (x; y and z follow).
pub const BBOX_MIN: usize = word(core::mem::offset_of!(Status, bbox_min));
/// [`Status::bbox_max`] (x; y and z follow).
pub const BBOX_MAX: usize = word(core::mem::offset_of!(Status, bbox_max));
/// [`Status::stop`].
pub const STOP: usize = word(core::mem::offset_of!(Status, stop));
/// Length of the status array.
pub const LEN: usize = word(core::mem::size_of::<Status>());

/// The bounding box words ([`Status::bbox_min`], [`Status::bbox_max`]).
pub const BBOX_WORDS: [usize; 6] = [BBOX_MIN, BBOX_MIN + 1, BBOX_MIN + 2, BBOX_MAX, BBOX_MAX + 1, BBOX_MAX + 2];

impl Status {
    /// The status of a stage that wrote nothing (every reduction's identity, [`INIT`]).
    pub const INIT: Status = Status::from_words(INIT);

    /// The status from its word array.
    pub const fn from_words(w: [u32; LEN]) -> Status {
        Status {
            max_disp2: w[MAX_DISP2],
            disp_min: [w[DISP_MIN], w[DISP_MIN + 1], w[DISP_MIN + 2]],
            disp_max: [w[DISP_MAX], w[DISP_MAX + 1], w[DISP_MAX + 2]],
            max_overlap: w[MAX_OVERLAP],
            bad_particle: w[BAD_PARTICLE],
            max_neighbours: w[MAX_NEIGHBOURS],
            bbox_min: [w[BBOX_MIN], w[BBOX_MIN + 1], w[BBOX_MIN + 2]],
            bbox_max: [w[BBOX_MAX], w[BBOX_MAX + 1], w[BBOX_MAX + 2]],
            stop: w[STOP],
        }
    }

    /// The word array (what the kernels reduce into).
    pub const fn words(&self) -> [u32; LEN] {
        let mut w = [0; LEN];
        w[MAX_DISP2] = self.max_disp2;
        let mut d = 0;
        while d < 3 {
            w[DISP_MIN + d] = self.disp_min[d];
            w[DISP_MAX + d] = self.disp_max[d];
            w[BBOX_MIN + d] = self.bbox_min[d];
            w[BBOX_MAX + d] = self.bbox_max[d];
            d += 1;
        }
        w[MAX_OVERLAP] = self.max_overlap;
        w[BAD_PARTICLE] = self.bad_particle;
        w[MAX_NEIGHBOURS] = self.max_neighbours;
        w[STOP] = self.stop;
        w
    }

    /// [`rebuild_due`] on this status.
    pub fn rebuild_due(&self, skin: Real) -> bool {
        let w = self.words();
        rebuild_due(|k| w[k], skin)
    }

    /// The deepest overlap of the last force stage, as a fraction of the smaller radius.
    pub fn overlap_ratio(&self) -> f32 {
        f32::from_bits(self.max_overlap)
    }

    /// The overlap guard ([`overlap_too_deep`]) on this status.
    pub fn overlap_too_deep(&self) -> bool {
        overlap_too_deep(self.max_overlap)
    }

    /// The lowest id of a particle with a non-finite state, if any.
    pub fn bad_particle(&self) -> Option<u32> {
        (self.bad_particle != u32::MAX).then_some(self.bad_particle)
    }

    /// The first event that stopped a batch, as a [`stop_code`], if any.
    pub fn stopped_at(&self) -> Option<u32> {
        (self.stop != INIT[STOP]).then_some(self.stop)
    }
}

/// The displacement words ([`MAX_DISP2`], [`DISP_MIN`], [`DISP_MAX`]): they gather over
/// every step since the last build, which resets them. Gathered rather than per step,
/// they hold the same at a step whether the steps ran one by one or in a batch.
pub const DISP_WORDS: [usize; 7] = [0, 1, 2, 3, 4, 5, 6];

/// What each step reports, which the host resets after reading it.
pub const STEP_WORDS: [usize; 2] = [MAX_OVERLAP, BAD_PARTICLE];

/// Status values before a stage writes them (identity of each reduction).
pub const INIT: [u32; LEN] =
    [0, u32::MAX, u32::MAX, u32::MAX, 0, 0, 0, 0, u32::MAX, 0, u32::MAX, u32::MAX, u32::MAX, 0, 0, 0, u32::MAX];

/// Deepest overlap, as a fraction of the smaller radius, that a run may reach: beyond it
/// the time step or the stiffness is wrong and the run stops with a message.
pub const MAX_OVERLAP_RATIO: f32 = 0.5;

/// The stages of a step that can stop a batch, in step order.
pub mod phase {
    /// First half of the integration (then the host may rebuild the lists).
    pub const PRE: u32 = 0;
    /// Contact forces.
    pub const FORCE: u32 = 1;
    /// Second half of the integration.
    pub const POST: u32 = 2;
}

/// Orders events by step and stage: an exact `min` over them finds the first.
#[inline(always)]
pub fn stop_code(batch_step: u32, phase: u32) -> u32 {
    batch_step * 4 + phase
}

/// `true` when an earlier stage of the batch stopped it: the stage must not run. An event
/// of the stage itself never stops it (its threads run to the end).
#[inline(always)]
pub fn stopped(stop: u32, p: &StepParams, phase: u32) -> bool {
    stop < stop_code(p.batch_step, phase)
}

/// The event (if any) this stage reports in a batch, as a [`stop_code`].
#[inline(always)]
pub fn event(p: &StepParams, phase: u32, happened: bool) -> Option<u32> {
    if happened && p.flags & flags::BATCH != 0 {
        Some(stop_code(p.batch_step, phase))
    } else {
        None
    }
}

/// The rebuild test on the displacement words (`word(k)`: entry `k`): some pair may have
/// closed in by more than the skin since the last build, so that a pair the lists leave
/// out could touch. One function, so the host, a CPU batch and a GPU batch rebuild at the
/// same step.
///
/// Two bounds on how far any two particles have moved relative to each other, either
/// enough: twice the largest displacement (the classic Verlet test), and the diagonal of
/// the box that holds every displacement, which stays small while the particles move
/// together (a falling column, a bed carried along). A particle that has moved more than
/// the skin rebuilds in any case: the lists' skipped walls (`broad_phase::far_planes`)
/// hold only for that long.
#[inline(always)]
pub fn rebuild_due(word: impl Fn(usize) -> u32, skin: Real) -> bool {
    let max2 = f32::from_bits(word(MAX_DISP2)) as Real;
    let half = 0.5 * skin;
    if max2 <= half * half {
        return false;
    }
    let mut diag2 = 0.0;
    for d in 0..3 {
        let e = ordered_to_f32(word(DISP_MAX + d)) as Real - ordered_to_f32(word(DISP_MIN + d)) as Real;
        diag2 += e * e;
    }
    // The box's extent is rounded in f32: the margin keeps the test on the safe side.
    max2 > skin * skin || !(diag2 <= 0.999 * skin * skin)
}

/// A first half's displacements as the words [`MAX_DISP2`], [`DISP_MIN`] and
/// [`DISP_MAX`], each rounded outward, so that a reduction in `f32` still bounds them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DispWords {
    /// [`MAX_DISP2`].
    pub max2: u32,
    /// [`DISP_MIN`], x y z.
    pub lo: [u32; 3],
    /// [`DISP_MAX`], x y z.
    pub hi: [u32; 3],
}

impl DispWords {
    /// No particle: the identity of [`DispWords::merge`].
    pub const NONE: DispWords = DispWords { max2: INIT[MAX_DISP2], lo: [INIT[DISP_MIN]; 3], hi: [INIT[DISP_MAX]; 3] };

    /// One particle's displacement `d` (squared length `d2`).
    #[inline(always)]
    pub fn of(d: Vec3, d2: Real) -> DispWords {
        let (x, y, z) = (ordered_bounds(d.x), ordered_bounds(d.y), ordered_bounds(d.z));
        DispWords { max2: status_bits(d2), lo: [x.0, y.0, z.0], hi: [x.1, y.1, z.1] }
    }

    /// Both particles' words (max and min are exact: any order gives the same).
    #[inline(always)]
    pub fn merge(self, o: DispWords) -> DispWords {
        let m = |f: fn(u32, u32) -> u32, a: [u32; 3], b: [u32; 3]| [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])];
        DispWords { max2: self.max2.max(o.max2), lo: m(u32::min, self.lo, o.lo), hi: m(u32::max, self.hi, o.hi) }
    }

    /// The words merged into the status array `st`.
    #[inline(always)]
    pub fn merge_into(self, st: &mut [u32; LEN]) {
        let w = DispWords {
            max2: st[MAX_DISP2],
            lo: [st[DISP_MIN], st[DISP_MIN + 1], st[DISP_MIN + 2]],
            hi: [st[DISP_MAX], st[DISP_MAX + 1], st[DISP_MAX + 2]],
        }
        .merge(self);
        st[MAX_DISP2] = w.max2;
        st[DISP_MIN..DISP_MIN + 3].copy_from_slice(&w.lo);
        st[DISP_MAX..DISP_MAX + 3].copy_from_slice(&w.hi);
    }
}

/// The overlap guard on [`MAX_OVERLAP`] bits.
#[inline(always)]
pub fn overlap_too_deep(ratio_bits: u32) -> bool {
    f32::from_bits(ratio_bits) > MAX_OVERLAP_RATIO
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The status after particles were displaced by `ds` (m).
    fn words(ds: &[[Real; 3]]) -> [u32; LEN] {
        let mut st = INIT;
        for d in ds {
            let v = Vec3::new(d[0], d[1], d[2]);
            DispWords::of(v, v.length_squared()).merge_into(&mut st);
        }
        st
    }

    fn due(st: [u32; LEN], skin: Real) -> bool {
        rebuild_due(|k| st[k], skin)
    }

    #[test]
    fn the_struct_is_the_word_array() {
        assert_eq!(LEN, 17);
        let w: [u32; LEN] = core::array::from_fn(|k| 100 + k as u32);
        let s = Status::from_words(w);
        assert_eq!(s.words(), w);
        // Field by field where the kernels' word indices put them.
        assert_eq!((s.max_disp2, s.disp_min[2], s.disp_max[0], s.max_overlap), (100, 103, 104, 107));
        assert_eq!((s.bad_particle, s.max_neighbours, s.bbox_min[0], s.bbox_max[2], s.stop), (108, 109, 110, 115, 116));
        assert_eq!(Status::INIT.words(), INIT);
    }

    #[test]
    fn rebuild_test_bounds_relative_motion_and_the_walls_margin() {
        let s = 0.002;
        // Within half a skin: never, whatever the box.
        assert!(!due(words(&[[0.0009, 0.0, 0.0], [-0.0009, 0.0, 0.0]]), s));
        // Moving together by 0.9 skin: every pair keeps its distance.
        assert!(!due(words(&[[0.0018, 0.0, 0.0], [0.0018, 0.0, 0.0], [0.0017, 0.0001, 0.0]]), s));
        // ... but beyond one skin the skipped walls may be reached.
        assert!(due(words(&[[0.0021, 0.0, 0.0], [0.0021, 0.0, 0.0]]), s));
        // Two particles closing in by more than the skin.
        assert!(due(words(&[[0.0012, 0.0, 0.0], [-0.0009, 0.0, 0.0]]), s));
        // One moved 0.6 skin, the other not at all: the classic test would rebuild, but
        // no pair can have closed in by more than 0.6 skin.
        assert!(!due(words(&[[0.0012, 0.0, 0.0], [0.0, 0.0, 0.0]]), s));
        assert!(!due(words(&[]), s));
    }
}
