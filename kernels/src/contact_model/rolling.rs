//! Rolling resistance: a constant directional torque against the relative rotation.

use crate::math::{sqrt, Real, Vec3};

/// The rolling torque on body i (N m) for the relative angular velocity `w_rel` under the
/// normal force `fn_mag`: `roll |F_n|` against `w_rel`, zero without relative rotation.
/// Body j takes the opposite.
#[inline(always)]
pub(crate) fn rolling_torque(w_rel: Vec3, roll: Real, fn_mag: Real) -> Option<Vec3> {
    let w2 = w_rel.length_squared();
    if w2 > 0.0 {
        Some(w_rel * (roll * fn_mag.abs() / sqrt(w2)))
    } else {
        None
    }
}
