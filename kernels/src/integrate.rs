//! Time integration, split around the force stage.
//!
//! A step is `integrate_pre` -> (broad phase if needed) -> force -> `integrate_post`.
//! Forward and symplectic Euler do all their work in `integrate_pre` with the forces of
//! the current state; velocity Verlet kicks half a step, drifts, and kicks the other
//! half with the new forces in `integrate_post`. Gravity is added here, not in the force
//! stage, so resting contacts are the only forces stored.
//!
//! In the symplectic schemes the stored velocity lags the positions by half a step (it is
//! the leapfrog velocity). The dashpots and friction need the velocity at the time of the
//! positions, so `integrate_pre` also stores `v + a dt/2` (the predictor of the modified
//! velocity Verlet of Groot & Warren): without it the damping acts half a step late and an
//! isolated collision at dt = t_c/100 comes out 1-2% more elastic than its restitution.

use crate::arrays::Particles;
use crate::math::Vec3;
use crate::params::{Geometry, Integrator, StepParams};

/// What the first half of the step reports per particle.
#[derive(Clone, Copy, Debug, Default)]
pub struct IntegrateReport {
    /// Squared distance from the position at the last neighbour build.
    pub disp2: f32,
    /// `false` when position or velocity became NaN or infinite.
    pub finite: bool,
    /// Squared speed after the update.
    pub speed2: f32,
}

#[inline(always)]
unsafe fn accelerations(i: usize, a: &Particles, p: &StepParams, g: &Geometry) -> (Vec3, Vec3) {
    let t = g.ptype(a.ptype(i));
    let lin = Vec3::from4(*a.force.add(i)) * t.inv_mass + Vec3::from3(p.gravity);
    let ang = if p.rotation() { Vec3::from4(*a.torque.add(i)) * t.inv_inertia } else { Vec3::ZERO };
    (lin, ang)
}

/// First half of the step for particle `i`: moves it to the next position.
///
/// # Safety
/// `i < p.n`, and `a` must describe arrays of the sizes `p` implies.
#[inline(always)]
pub unsafe fn integrate_pre(i: usize, a: &Particles, p: &StepParams, g: &Geometry) -> IntegrateReport {
    let dt = p.dt;
    let (acc, alpha) = accelerations(i, a, p, g);
    let p4 = *a.pos.add(i);
    let v4 = *a.vel.add(i);
    let mut x = Vec3::from4(p4);
    let mut v = Vec3::from4(v4);
    let mut w = Vec3::from4(*a.omega.add(i));
    let h = 0.5 * dt;
    let (vs, ws);
    if p.integrator == Integrator::ForwardEuler as u32 {
        x += v * dt;
        v += acc * dt;
        w += alpha * dt;
        (vs, ws) = (v, w);
    } else {
        let kick = if p.integrator == Integrator::SymplecticEuler as u32 { dt } else { h };
        v += acc * kick;
        w += alpha * kick;
        x += v * dt;
        (vs, ws) = (v + acc * h, w + alpha * h);
    }
    *a.pos.add(i) = x.to4(p4[3]);
    *a.vel.add(i) = v.to4(v4[3]);
    *a.vel_sync.add(i) = vs.to4(v4[3]);
    if p.rotation() {
        *a.omega.add(i) = w.to4(0.0);
        *a.omega_sync.add(i) = ws.to4(0.0);
    }
    let d = x - Vec3::from4(*a.x_ref.add(i));
    IntegrateReport {
        disp2: d.length_squared(),
        finite: x.is_finite() & v.is_finite() & w.is_finite(),
        speed2: v.length_squared(),
    }
}

/// Second half of the step (velocity Verlet only): the closing half kick.
///
/// # Safety
/// As [`integrate_pre`].
#[inline(always)]
pub unsafe fn integrate_post(i: usize, a: &Particles, p: &StepParams, g: &Geometry) {
    if p.integrator != Integrator::VelocityVerlet as u32 {
        return;
    }
    let h = 0.5 * p.dt;
    let (acc, alpha) = accelerations(i, a, p, g);
    let v4 = *a.vel.add(i);
    *a.vel.add(i) = (Vec3::from4(v4) + acc * h).to4(v4[3]);
    if p.rotation() {
        *a.omega.add(i) = (Vec3::from4(*a.omega.add(i)) + alpha * h).to4(0.0);
    }
}
