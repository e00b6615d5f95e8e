//! The normal force: a linear or Hertz-Mindlin spring with a dashpot, clamped at zero
//! unless the pair allows tension.

use crate::math::{sqrt, Real};
use crate::params::PairParams;

/// The part of the step a contact's dashpot acts in (see [`super::contact_force`]).
#[inline(always)]
pub(crate) fn dashpot_fraction(depth: Real, vn: Real, dt: Real) -> Real {
    // Most contacts last many steps: then depth > |vn| dt / 2 by a wide margin and the
    // fraction is 1 without the division (0.6 leaves room for its rounding).
    if depth > 0.6 * (vn.abs() * dt) {
        return 1.0;
    }
    let in_step = 0.5 + depth / (vn.abs() * dt);
    if in_step < 1.0 {
        in_step
    } else {
        1.0
    }
}

/// `(k_n, gamma_n, k_t, gamma_t)` at `depth`. Hertz: stiffness ~ sqrt(depth), damping ~
/// depth^(1/4) (EDEM form).
#[inline(always)]
pub(crate) fn coefficients(p: &PairParams, depth: Real) -> (Real, Real, Real, Real) {
    if p.hertz() {
        let s = sqrt(depth);
        let q = sqrt(s);
        (p.kn * s, p.gamma_n * q, p.kt * s, p.gamma_t * q)
    } else {
        (p.kn, p.gamma_n, p.kt, p.gamma_t)
    }
}

/// The normal force along the contact normal (N): spring `kn` at `depth`, dashpot `gn`
/// acting for the fraction `damp` of the step against the normal velocity `vn`, clamped at
/// zero unless `tension` (a dashpot that pulls the bodies together at the end of a contact
/// is not a contact force).
#[inline(always)]
pub(crate) fn normal_force(kn: Real, gn: Real, depth: Real, damp: Real, vn: Real, tension: bool) -> Real {
    let mut fn_mag = kn * depth - gn * damp * vn;
    if fn_mag < 0.0 && !tension {
        fn_mag = 0.0;
    }
    fn_mag
}
