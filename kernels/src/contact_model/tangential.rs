//! The tangential force: a Coulomb-capped spring with history and a dashpot, as an
//! elastic-plastic return map.

use crate::math::{sqrt, Real, Vec3};
use crate::params::PairParams;

/// `k_t(before) / k_t(now)` while a Hertz-Mindlin contact is being loaded, else 1: the
/// factor that keeps the stored spring's force as `k_t` grows ([`tangential_force`]). The
/// depth a step ago is `depth + vn dt` (`vn < 0` while approaching).
#[inline(always)]
pub(crate) fn spring_growth(p: &PairParams, depth: Real, vn: Real, dt: Real) -> Real {
    if !p.hertz() || vn >= 0.0 || depth <= 0.0 {
        return 1.0;
    }
    let before = depth + vn * dt;
    if before <= 0.0 {
        0.0
    } else {
        sqrt(before / depth)
    }
}

/// The Coulomb-capped tangential spring-dashpot. Returns the force on i and advances the
/// spring `xi` (a displacement, m; the force is `-k_t xi`).
///
/// An elastic-plastic return map (Cundall & Strack 1979; the shear dashpot acting only
/// while the contact sticks, as in Itasca PFC's linear model): the old spring is rotated
/// into the tangent plane of `n` (keeping its length, so a rolling pair does not lose it)
/// and advanced by the tangential displacement `v_t dt`. If the spring alone would exceed
/// `mu F_n`, the contact slides: the spring is brought back onto the Coulomb cone along
/// its own direction and the force is the spring's, with no dashpot; the slip (the part
/// of the trial spring removed) is along the trial spring, so the friction force opposes
/// it. Otherwise it sticks and the dashpot acts, but only as far as the total stays in the
/// cone. Either way the friction does no positive work: what the bodies gain is at most
/// what the spring gives back. Under Hertz-Mindlin `k_t` grows with the contact: the old
/// spring is first scaled by `growth` = k_t(before)/k_t(now) <= 1 so that its force does
/// not grow without a displacement (incremental loading, Mindlin & Deresiewicz; Thornton,
/// Cummins & Cleary 2011), while unloading lets the force shrink with `k_t`. The spring's
/// energy thus never rises with the contact's size. The LIGGGHTS/LAMMPS convention this
/// replaces capped the sum of spring and dashpot and stored the difference in the spring,
/// which under Hertz-Mindlin let the spring push along the slip (docs/PHYSICS.md).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn tangential_force(
    n: Vec3,
    v_rel: Vec3,
    vn: Real,
    fn_mag: Real,
    kt: Real,
    gt: Real,
    mu: Real,
    growth: Real,
    xi: &mut Vec3,
    dt: Real,
) -> Vec3 {
    let v_t = v_rel - n * vn;
    // Rotate the old spring into the tangent plane, preserving its length.
    let old_len2 = xi.length_squared();
    let mut s = *xi - n * n.dot(*xi);
    let new_len2 = s.length_squared();
    if new_len2 > 0.0 {
        s = s * (growth * sqrt(old_len2 / new_len2));
    }
    s += v_t * dt;
    let f_s = s * -kt;
    let fs2 = f_s.length_squared();
    let cap = mu * fn_mag.abs();
    if fs2 > cap * cap {
        // Sliding: the spring alone onto the cone.
        let r = cap / sqrt(fs2);
        *xi = s * r;
        return f_s * r;
    }
    *xi = s;
    let f = f_s - v_t * gt;
    if f.length_squared() <= cap * cap {
        return f;
    }
    // The dashpot's part from the sum, so that v_t and gt need not stay live.
    dashpot_within_cone(f_s, f - f_s, cap)
}

/// `f_s + a f_d` for the largest `a` in [0, 1] with `|f_s + a f_d| = cap`, given
/// `|f_s| <= cap < |f_s + f_d|`: the root of `a^2 |f_d|^2 + 2 a (f_s . f_d) + |f_s|^2 -
/// cap^2 = 0` in its stable form. Rare: a sticking contact whose dashpot would break the
/// cone.
#[inline(always)]
fn dashpot_within_cone(f_s: Vec3, f_d: Vec3, cap: Real) -> Vec3 {
    let a2 = f_d.length_squared();
    let b = f_s.dot(f_d);
    let c = f_s.length_squared() - cap * cap;
    let disc = sqrt(nonneg(b * b - a2 * c));
    let a = if b >= 0.0 {
        let den = b + disc;
        if den > 0.0 {
            -c / den
        } else {
            0.0
        }
    } else {
        (disc - b) / a2
    };
    f_s + f_d * a
}

#[inline(always)]
fn nonneg(x: Real) -> Real {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}
