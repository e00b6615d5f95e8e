//! Normal damping from the coefficient of restitution: the dashpot constant that gives an
//! isolated binary collision the restitution a scene asks for.
//!
//! Both models reduce to one dimensionless equation for the overlap `x(t)` (unit impact
//! speed, unit stiffness and mass): linear `x'' = -x - 2 zeta x'`, Hertz-Mindlin (EDEM's
//! damping, `gamma_n = g sqrt(k_n m*)` times `depth^(1/4)`) `x'' = -x^(3/2) - g x^(1/4) x'`.
//! The restitution depends on `zeta` or `g` alone, not on the speed, mass or stiffness.
//!
//! With the raw viscoelastic force (the dashpot may pull) a collision ends when the overlap
//! is zero, and the classic closed forms hold: `zeta = -ln e / sqrt(pi^2 + ln^2 e)`, and for
//! Hertz `g = -sqrt(5) beta`, `beta = ln e / sqrt(ln^2 e + pi^2)` (EDEM; the solver below
//! reproduces it to 1e-5, a test shows). With the normal force clamped at zero (the
//! default) the bodies part earlier, when the force reaches zero, with more speed: for the
//! linear model the closed form is Schwager & Poeschel (2007, Granular Matter 9:465), for
//! Hertz the equation is integrated (RK4, f64). Either is inverted by bisection.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Mutex, OnceLock};

/// Restitution and duration (in units of `1/omega_0`, `omega_0 = sqrt(k/m*)`) of a linear
/// spring-dashpot collision with damping ratio `zeta`; the force clamped at zero unless
/// `tension`.
pub fn linear_restitution(zeta: f64, tension: bool) -> (f64, f64) {
    if tension {
        if zeta >= 1.0 {
            // Critically or over-damped: the overlap never returns to zero.
            return (0.0, f64::INFINITY);
        }
        let wd = (1.0 - zeta * zeta).sqrt();
        return ((-zeta * PI / wd).exp(), PI / wd);
    }
    if zeta < 1.0 {
        // x = e^(-zeta t) sin(w t) / w; the force x + 2 zeta x' is zero at w t = pi - theta,
        // where the speed is exactly e^(-zeta t).
        let w = (1.0 - zeta * zeta).sqrt();
        let t = (PI - (2.0 * zeta * w).atan2(1.0 - 2.0 * zeta * zeta)) / w;
        ((-zeta * t).exp(), t)
    } else {
        // Over-damped: x = (e^(l1 t) - e^(l2 t)) / (2 W); at zero force x' = -x / (2 zeta).
        let big_w = (zeta * zeta - 1.0).sqrt().max(1e-9);
        let (l1, l2) = (-zeta + big_w, -zeta - big_w);
        let t = ((1.0 + 2.0 * zeta * l2) / (1.0 + 2.0 * zeta * l1)).ln() / (2.0 * big_w);
        let x = ((l1 * t).exp() - (l2 * t).exp()) / (2.0 * big_w);
        (x / (2.0 * zeta), t)
    }
}

/// The damping ratio `zeta = gamma_n / (2 sqrt(k m*))` that gives restitution `e` in
/// (0, 1], and the collision's duration in units of `1/omega_0`.
pub fn linear_damping(e: f64, tension: bool) -> (f64, f64) {
    if tension {
        let ln_e = e.ln();
        let zeta = -ln_e / (PI * PI + ln_e * ln_e).sqrt();
        return (zeta, PI / (1.0 - zeta * zeta).sqrt());
    }
    let zeta = invert(e, |z| linear_restitution(z, false).0);
    (zeta, linear_restitution(zeta, false).1)
}

/// Restitution of a Hertz-Mindlin collision with dimensionless damping `g`, by integrating
/// `x'' = -x^(3/2) - g x^(1/4) x'` from `x = 0, x' = 1` until the force (clamped) or the
/// overlap (`tension`) is zero.
pub fn hertz_restitution(g: f64, tension: bool) -> f64 {
    let force = |x: f64, v: f64| {
        let x = x.max(0.0);
        x * x.sqrt() + g * x.sqrt().sqrt() * v
    };
    let acc = |x: f64, v: f64| -force(x, v);
    let (mut x, mut v, mut t) = (0.0f64, 1.0f64, 0.0f64);
    // x^(1/4) is not smooth at the start: small steps there, then 1e-3 (the collision
    // lasts about 3.2; the result is within 1e-5 of its converged value, see the tests).
    while t < 1e4 {
        let h = if t < 1e-3 {
            1e-6
        } else if t < 2e-2 {
            1e-5
        } else {
            1e-3
        };
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        t += h;
        // The end, interpolated linearly within the step.
        let (before, after) = if tension { (x, xn) } else { (force(x, v), force(xn, vn)) };
        if t > 1e-3 && after <= 0.0 {
            let a = if before > after { before / (before - after) } else { 1.0 };
            return -(v + a * (vn - v));
        }
        x = xn;
        v = vn;
    }
    0.0
}

/// The dimensionless damping `g = gamma_n / sqrt(k_n m*)` of the Hertz-Mindlin model (its
/// depth^(1/4) coefficient) that gives restitution `e` (in (0, 1], or [0, 1] with `tension`).
pub fn hertz_damping(e: f64, tension: bool) -> f64 {
    if tension {
        // beta -> -1 as e -> 0 (ln e -> -inf).
        let beta = if e > 0.0 {
            let ln_e = e.ln();
            ln_e / (ln_e * ln_e + PI * PI).sqrt()
        } else {
            -1.0
        };
        return -(5.0f64).sqrt() * beta;
    }
    // A scene's pairs share a few restitutions; each solve takes milliseconds.
    static SOLVED: OnceLock<Mutex<HashMap<u64, f64>>> = OnceLock::new();
    let cache = SOLVED.get_or_init(Default::default);
    if let Some(&g) = cache.lock().unwrap_or_else(|p| p.into_inner()).get(&e.to_bits()) {
        return g;
    }
    let g = invert(e, |g| hertz_restitution(g, false));
    cache.lock().unwrap_or_else(|p| p.into_inner()).insert(e.to_bits(), g);
    g
}

/// The damping `d >= 0` with `restitution(d) = e`, for a restitution falling from 1 at
/// `d = 0` towards 0: bisection to 1e-12 of the bracket.
fn invert(e: f64, restitution: impl Fn(f64) -> f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let mut hi = 1.0;
    while restitution(hi) > e && hi < 1e6 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RK4 of the linear equation, ending at zero force or zero overlap: the closed forms
    /// checked against an independent integration.
    fn linear_by_integration(zeta: f64, tension: bool) -> f64 {
        let h = 1e-5;
        let (mut x, mut v) = (0.0f64, 1.0f64);
        let acc = |x: f64, v: f64| -x - 2.0 * zeta * v;
        for step in 0..10_000_000 {
            let (k1x, k1v) = (v, acc(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            let end = if tension { x <= 0.0 } else { x + 2.0 * zeta * v <= 0.0 };
            if step > 0 && end {
                return -v;
            }
        }
        panic!("no end");
    }

    #[test]
    fn linear_closed_forms_match_an_integration() {
        for zeta in [0.05, 0.3, 0.7, 0.9, 1.5, 3.0] {
            let (e, _) = linear_restitution(zeta, false);
            // 1e-4: the integration's step (1e-5) in the end time, times the deceleration.
            assert!((e - linear_by_integration(zeta, false)).abs() < 1e-4, "zeta {zeta}");
            if zeta < 1.0 {
                let (e, _) = linear_restitution(zeta, true);
                assert!((e - linear_by_integration(zeta, true)).abs() < 1e-4, "zeta {zeta}");
            }
        }
    }

    #[test]
    fn damping_round_trips_over_the_range() {
        for i in 1..=19 {
            let e = 0.05 * i as f64;
            for tension in [false, true] {
                let (zeta, tau) = linear_damping(e, tension);
                let (back, tau2) = linear_restitution(zeta, tension);
                assert!((back - e).abs() < 1e-9, "linear e {e} tension {tension}: {back}");
                assert!((tau - tau2).abs() < 1e-9);
                let g = hertz_damping(e, tension);
                let back = hertz_restitution(g, tension);
                // 1e-5: the integration's error at its step of 1e-3 (with tension it converges
                // to EDEM's closed form as the step shrinks: 2.6e-6 at e = 0.1, 1.3e-7 at 2e-4).
                assert!((back - e).abs() < 1e-5, "hertz e {e} tension {tension}: g {g} gives {back}");
            }
        }
    }

    #[test]
    fn the_clamp_needs_more_damping_for_the_same_restitution() {
        // Without the dashpot's pull at the end of a contact the bodies leave faster.
        for e in [0.1, 0.5, 0.9] {
            assert!(linear_damping(e, false).0 > linear_damping(e, true).0);
            assert!(hertz_damping(e, false) > hertz_damping(e, true));
        }
    }
}
