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

use crate::arrays::{ld4, st4, Particles};
use crate::math::{sqrt, Quat, Real, Vec3};
use crate::params::{shape, Geometry, Integrator, StepParams};

/// What the first half of the step reports per particle.
#[derive(Clone, Copy, Debug, Default)]
pub struct IntegrateReport {
    /// Displacement from the position at the last neighbour build.
    pub disp: Vec3,
    /// Its square length.
    pub disp2: Real,
    /// `false` when position or velocity became NaN or infinite.
    pub finite: bool,
}

/// Linear and angular acceleration (world frame) of particle `i` under the contact
/// `force` and `torque` the force stage summed, and its orientation when it is a
/// polyhedron (whose inverse inertia is a tensor in the body frame).
#[inline(always)]
unsafe fn accelerations(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    force: Vec3,
    torque: Vec3,
) -> (Vec3, Vec3, Option<Quat>) {
    let t = g.ptype(a.ptype(i));
    let lin = force * t.inv_mass + Vec3::from3(p.gravity);
    if !p.rotation() {
        return (lin, Vec3::ZERO, None);
    }
    let inv_i = Vec3::from3(t.inv_inertia);
    if p.poly() && t.shape == shape::POLYHEDRON {
        let q = Quat::from4(ld4(a.orient.add(i)));
        (lin, q.rotate(q.rotate_inv(torque).mul_elem(inv_i)), Some(q))
    } else {
        (lin, torque.mul_elem(inv_i), None)
    }
}

/// The force and torque the force stage stored for particle `i`.
#[inline(always)]
unsafe fn stored_loads(i: usize, a: &Particles) -> (Vec3, Vec3) {
    (Vec3::from4(ld4(a.force.add(i))), Vec3::from4(ld4(a.torque.add(i))))
}

/// First half of the step for particle `i`: moves it to the next position.
///
/// # Safety
/// `i < p.n`, and `a` must describe arrays of the sizes `p` implies.
#[inline(always)]
pub unsafe fn integrate_pre(i: usize, a: &Particles, p: &StepParams, g: &Geometry) -> IntegrateReport {
    let (force, torque) = stored_loads(i, a);
    first_half(
        i,
        a,
        p,
        g,
        accelerations(i, a, p, g, force, torque),
        ld4(a.vel.add(i)),
        Vec3::from4(ld4(a.omega.add(i))),
    )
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
    let (force, torque) = stored_loads(i, a);
    let (acc, alpha, _) = accelerations(i, a, p, g, force, torque);
    let (v4, w) = closing_kick(p, acc, alpha, ld4(a.vel.add(i)), Vec3::from4(ld4(a.omega.add(i))));
    st4(a.vel.add(i), v4);
    if p.rotation() {
        st4(a.omega.add(i), w.to4(0.0));
    }
}

/// [`integrate_post`] then the next step's [`integrate_pre`] for particle `i`, from the
/// `force` and `torque` that the force stage has just summed (and stored): the same
/// operations on the same values, so the same bits, without storing the velocities and
/// loading them and the loads again in between. For a backend whose force stage ends in a
/// pass per particle that reads no other particle's state (the CPU's gather), so that
/// moving a particle there cannot change another's forces.
///
/// # Safety
/// As [`integrate_pre`].
#[inline(always)]
pub unsafe fn integrate_post_pre(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    force: Vec3,
    torque: Vec3,
) -> IntegrateReport {
    let acc = accelerations(i, a, p, g, force, torque);
    let (mut v4, mut w) = (ld4(a.vel.add(i)), Vec3::from4(ld4(a.omega.add(i))));
    if p.integrator == Integrator::VelocityVerlet as u32 {
        (v4, w) = closing_kick(p, acc.0, acc.1, v4, w);
    }
    first_half(i, a, p, g, acc, v4, w)
}

/// The closing half kick of velocity Verlet: velocity `v4` (its tag kept) and angular
/// velocity `w` after it.
#[inline(always)]
fn closing_kick(p: &StepParams, acc: Vec3, alpha: Vec3, v4: [Real; 4], w: Vec3) -> ([Real; 4], Vec3) {
    let h = 0.5 * p.dt;
    let w = if p.rotation() { w + alpha * h } else { w };
    ((Vec3::from4(v4) + acc * h).to4(v4[3]), w)
}

/// What [`integrate_pre`] does once the accelerations and the velocities (`v4` with its
/// tag, `w`) are at hand: kick, drift, turn, store, and the report.
#[inline(always)]
unsafe fn first_half(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
    (acc, alpha, orient): (Vec3, Vec3, Option<Quat>),
    v4: [Real; 4],
    mut w: Vec3,
) -> IntegrateReport {
    let dt = p.dt;
    let p4 = ld4(a.pos.add(i));
    let mut x = Vec3::from4(p4);
    let mut v = Vec3::from4(v4);
    let h = 0.5 * dt;
    let (vs, mut ws);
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
    if let Some(mut q) = orient {
        // The torque kick above is linear in the angular velocity, so it can be taken in
        // the world frame; what is left is the torque-free turn of the body over dt, with
        // its gyroscopic term, in the body frame. (Forward Euler turns the body with the
        // kicked angular velocity too: explicit rotation of an asymmetric body is unstable.)
        let t = g.ptype(a.ptype(i));
        let inv_i = Vec3::from3(t.inv_inertia);
        let inertia = Vec3::new(1.0 / inv_i.x, 1.0 / inv_i.y, 1.0 / inv_i.z);
        let mut l = q.rotate_inv(w).mul_elem(inertia);
        free_rotation(&mut q, &mut l, inertia, dt);
        let turned = q.rotate(l.mul_elem(inv_i));
        ws += turned - w;
        w = turned;
        st4(a.orient.add(i), q.to4());
    }
    st4(a.pos.add(i), x.to4(p4[3]));
    st4(a.vel.add(i), v.to4(v4[3]));
    st4(a.vel_sync.add(i), vs.to4(v4[3]));
    if p.rotation() {
        st4(a.omega.add(i), w.to4(0.0));
        st4(a.omega_sync.add(i), ws.to4(0.0));
    }
    let d = x - Vec3::from4(ld4(a.x_ref.add(i)));
    IntegrateReport { disp: d, disp2: d.length_squared(), finite: x.is_finite() & v.is_finite() & w.is_finite() }
}

/// One step of a rigid body's rotation: Euler's equations in the body frame, gyroscopic
/// term included, by the splitting of Dullweber, Leimkuhler & McLachlan (1997).
///
/// The free rotation is split into rotations of the body angular momentum `l` about each
/// principal axis (`X(h/2) Y(h/2) Z(h) Y(h/2) X(h/2)`, symmetric, so second order and
/// time-reversible), and the torque enters as two half kicks around it. Each axis rotation
/// uses the Cayley form (angle `2 atan(a/2)` for `a = l_k / I_k h`): exactly orthogonal
/// with `+ - * / sqrt` only, so it is the same bits on the CPU and the GPU, keeps `|l|` to
/// rounding and each `l_k^2 / I_k` term exactly, and bounds the energy error by O(h^2).
///
/// `q`: orientation (body -> world); `l`: angular momentum in the body (principal) frame;
/// `inertia`: principal moments; `torque`: world frame.
#[inline(always)]
pub fn rotate_rigid_body(q: &mut Quat, l: &mut Vec3, inertia: Vec3, torque: Vec3, dt: Real) {
    let h = 0.5 * dt;
    *l += q.rotate_inv(torque) * h;
    free_rotation(q, l, inertia, dt);
    *l += q.rotate_inv(torque) * h;
}

/// The torque-free part of [`rotate_rigid_body`]: `X(h/2) Y(h/2) Z(h) Y(h/2) X(h/2)`.
#[inline(always)]
pub fn free_rotation(q: &mut Quat, l: &mut Vec3, inertia: Vec3, dt: Real) {
    let h = 0.5 * dt;
    axis_rotation(q, l, 0, inertia.x, h);
    axis_rotation(q, l, 1, inertia.y, h);
    axis_rotation(q, l, 2, inertia.z, dt);
    axis_rotation(q, l, 1, inertia.y, h);
    axis_rotation(q, l, 0, inertia.x, h);
    *q = q.normalized();
}

/// Free rotation about principal axis `k` for time `t`: the body turns by `+phi` about
/// the axis, so `l` (constant in the world) turns by `-phi` in the body frame.
#[inline(always)]
fn axis_rotation(q: &mut Quat, l: &mut Vec3, k: usize, inertia_k: Real, t: Real) {
    let lk = if k == 0 {
        l.x
    } else if k == 1 {
        l.y
    } else {
        l.z
    };
    let s = 0.5 * lk / inertia_k * t; // tan(phi / 2)
    let d = 1.0 + s * s;
    let (c2, s2) = ((1.0 - s * s) / d, 2.0 * s / d); // cos phi, sin phi
    let r = 1.0 / sqrt(d);
    let (ch, sh) = (r, s * r); // cos(phi/2), sin(phi/2)
                               // The other two components, in cyclic order after k.
    let (a, b) = if k == 0 {
        (l.y, l.z)
    } else if k == 1 {
        (l.z, l.x)
    } else {
        (l.x, l.y)
    };
    let (na, nb) = (c2 * a + s2 * b, c2 * b - s2 * a);
    let dq = if k == 0 {
        l.y = na;
        l.z = nb;
        Quat { w: ch, x: sh, y: 0.0, z: 0.0 }
    } else if k == 1 {
        l.z = na;
        l.x = nb;
        Quat { w: ch, x: 0.0, y: sh, z: 0.0 }
    } else {
        l.x = na;
        l.y = nb;
        Quat { w: ch, x: 0.0, y: 0.0, z: sh }
    };
    *q = *q * dq;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Largest relative energy and world angular-momentum errors over 100 turns of a
    /// torque-free asymmetric body (moments 1, 2, 3, spun mostly about the unstable middle
    /// axis, so it tumbles), at `steps_per_turn`.
    fn free_body_errors(steps_per_turn: Real) -> (Real, Real) {
        let inertia = Vec3::new(1.0, 2.0, 3.0);
        let w0 = Vec3::new(1.0, 0.4, 0.3);
        let mut l = w0.mul_elem(inertia);
        let mut q = Quat::IDENTITY;
        let energy = |l: Vec3| 0.5 * (l.x * l.x / inertia.x + l.y * l.y / inertia.y + l.z * l.z / inertia.z);
        let (e0, lw0) = (energy(l), q.rotate(l));
        let dt = 2.0 * crate::math::consts::PI / steps_per_turn;
        let (mut worst_e, mut worst_l) = (0.0 as Real, 0.0 as Real);
        for _ in 0..(100.0 * steps_per_turn) as usize {
            rotate_rigid_body(&mut q, &mut l, inertia, Vec3::ZERO, dt);
            worst_e = worst_e.max(((energy(l) - e0) / e0).abs());
            worst_l = worst_l.max((q.rotate(l) - lw0).length() / lw0.length());
        }
        (worst_e, worst_l)
    }

    #[test]
    fn torque_free_asymmetric_body_conserves_energy_and_momentum() {
        for steps_per_turn in [50.0, 100.0, 200.0, 400.0] {
            let (e, l) = free_body_errors(steps_per_turn);
            // The splitting's own energy error is bounded (symplectic) at O((w dt)^2), at
            // most 1.6e-2 at 50 steps a turn but far smaller on this orbit; world angular
            // momentum is conserved by every substep. What the Real state adds is rounding
            // of about 1e-8 a step: 2e-4 over the 2e4 steps of 100 turns at 200 a turn, as
            // measured (2.6e-4 energy, 1.8e-4 momentum). 1e-3 bounds both for up to 4e4 steps.
            assert!(e < 1e-3, "{steps_per_turn} steps a turn: energy error {e}");
            assert!(l < 1e-3, "{steps_per_turn} steps a turn: angular momentum error {l}");
        }
    }

    #[test]
    fn constant_torque_spins_up_linearly() {
        // About a principal axis: L grows as torque * t, the body turns by L t / (2 I).
        let (mut q, mut l) = (Quat::IDENTITY, Vec3::ZERO);
        let inertia = Vec3::new(2.0, 2.0, 2.0);
        for _ in 0..1000 {
            rotate_rigid_body(&mut q, &mut l, inertia, Vec3::new(0.0, 0.0, 1.0), 1e-3);
        }
        // 2000 half kicks of 5e-4 summed in Real: ~1e-5 of rounding expected, 1e-4 allowed.
        assert!((l.z - 1.0).abs() < 1e-4, "L_z {}", l.z);
        // Angle turned: integral of t / I = t^2 / (2 I) = 0.25 rad; q.z = sin(angle/2).
        let angle = 2.0 * q.z.atan2(q.w);
        assert!((angle - 0.25).abs() < 1e-3, "angle {angle}");
    }
}
