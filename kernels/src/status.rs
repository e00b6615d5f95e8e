//! The step status word array: what the host reads back to decide on rebuilds and to
//! catch unstable runs. Every entry is a `u32` combined with an exact integer min or max,
//! so the result does not depend on thread order.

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
/// Length of the status array.
pub const LEN: usize = 10;

/// Status values before a stage writes them (identity of each reduction).
pub const INIT: [u32; LEN] = [0, 0, u32::MAX, 0, u32::MAX, u32::MAX, u32::MAX, 0, 0, 0];
