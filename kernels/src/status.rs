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

use crate::math::Real;
use crate::params::{flags, StepParams};

/// Largest squared displacement since the last neighbour build (`f32` bits, >= 0).
pub const MAX_DISP2: usize = 0;
/// Largest overlap / smaller radius of any contact in the last force stage (`f32` bits).
pub const MAX_OVERLAP: usize = 1;
/// Lowest global id of a particle with a non-finite position or velocity (`u32::MAX`: none).
pub const BAD_PARTICLE: usize = 2;
/// Largest neighbour count found by the last build (may exceed the slot capacity).
pub const MAX_NEIGHBOURS: usize = 3;
/// Bounding box minimum, x y z, as [`crate::math::f32_to_ordered`].
pub const BBOX_MIN: usize = 4;
/// Bounding box maximum, x y z, as [`crate::math::f32_to_ordered`].
pub const BBOX_MAX: usize = 7;
/// The first event of a batch that needs the host, as [`stop_code`] (`u32::MAX`: none).
pub const STOP: usize = 10;
/// Length of the status array.
pub const LEN: usize = 11;

/// Status values before a stage writes them (identity of each reduction).
pub const INIT: [u32; LEN] = [0, 0, u32::MAX, 0, u32::MAX, u32::MAX, u32::MAX, 0, 0, 0, u32::MAX];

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

/// The rebuild test the host applies to [`MAX_DISP2`]: some particle has moved more than
/// half the skin since the last build. One function, so a batch rebuilds at the same
/// step as the step-by-step path.
#[inline(always)]
pub fn rebuild_due(disp2_bits: u32, skin: Real) -> bool {
    let half = 0.5 * skin;
    f32::from_bits(disp2_bits) as Real > half * half
}

/// The overlap guard on [`MAX_OVERLAP`] bits.
#[inline(always)]
pub fn overlap_too_deep(ratio_bits: u32) -> bool {
    f32::from_bits(ratio_bits) > MAX_OVERLAP_RATIO
}
