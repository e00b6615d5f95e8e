//! Contact models: the force and torque of one contact from its geometry and the bodies'
//! motion, composed of a normal law ([`normal`]), a tangential law ([`tangential`]) and
//! rolling resistance ([`rolling`]), one file each; `crate::force` decides which contacts
//! a particle has and sums them.

pub(crate) mod normal;
pub(crate) mod rolling;
pub(crate) mod tangential;

use crate::math::{Real, Vec3};
use crate::narrow_phase::Contact;
use crate::params::PairParams;
use normal::{coefficients, dashpot_fraction, normal_force};
use rolling::rolling_torque;
use tangential::{spring_growth, tangential_force};

/// Motion of one body at a contact.
#[derive(Clone, Copy, Debug)]
pub struct BodyMotion {
    /// Linear velocity of the centre.
    pub v: Vec3,
    /// Angular velocity.
    pub w: Vec3,
}

/// Force and torque on body i from one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Force on i (N).
    pub force: Vec3,
    /// Torque on i about its centre from the tangential force and rolling resistance
    /// (N m). The normal force's own torque is zero for a sphere (its lever arm lies along
    /// the normal); for a polyhedron it is `arm_i x normal * normal_force`, which the caller adds.
    pub torque: Vec3,
    /// The same torque on the other body (about its centre, from `-force` at `arm_j`), so
    /// that one evaluation serves both partners of a particle pair.
    pub torque_j: Vec3,
    /// Normal force along `Contact::normal` (N; negative when the dashpot pulls).
    pub normal_force: Real,
}

/// Spring-dashpot contact (linear or Hertz-Mindlin, per `p.model`) with a Coulomb-capped
/// tangential spring and optional constant rolling resistance.
///
/// The normal force is clamped at zero unless `p.tension()`: a dashpot that pulls
/// the bodies together at the end of a contact is not a contact force, and a friction cap
/// built on it would act through the pull. The host resolves the damping for the clamped
/// force, so an isolated collision still rebounds with the scene's restitution
/// (`damping.rs` in the host).
///
/// `xi` is the tangential spring of this contact (its history), advanced by
/// [`tangential::tangential_force`].
#[inline(always)]
pub fn contact_force(
    c: &Contact,
    bi: BodyMotion,
    bj: BodyMotion,
    p: &PairParams,
    xi: &mut Vec3,
    dt: Real,
    friction: bool,
) -> ContactForce {
    let n = c.normal;
    // Velocity of i's contact point relative to j's.
    let v_rel = (bi.v + bi.w.cross(c.arm_i)) - (bj.v + bj.w.cross(c.arm_j));
    let vn = v_rel.dot(n);
    // The dashpot switches on and off with the contact, mid-step. A kick with the force at
    // time t stands for the interval t +- dt/2 (leapfrog), of which the bodies overlap
    // dt/2 + depth/|vn| in the first and last step of a contact: the dashpot acts for that
    // part only. Without this, the restitution of an isolated collision at dt = t_c/100
    // depends on the step phase by up to +-2%; the continuous model is unchanged.
    let damp = dashpot_fraction(c.depth, vn, dt);
    let (kn, gn, kt, gt) = coefficients(p, c.depth);
    let fn_mag = normal_force(kn, gn, c.depth, damp, vn, p.tension());
    let f_normal = n * fn_mag;
    if !friction || p.mu == 0.0 {
        return ContactForce { force: f_normal, torque: Vec3::ZERO, torque_j: Vec3::ZERO, normal_force: fn_mag };
    }
    let growth = spring_growth(p, c.depth, vn, dt);
    let f_t = tangential_force(n, v_rel, vn, fn_mag, kt, gt * damp, p.mu, growth, xi, dt);
    let mut torque = c.arm_i.cross(f_t);
    let mut torque_j = c.arm_j.cross(-f_t);
    if p.roll > 0.0 {
        if let Some(roll) = rolling_torque(bi.w - bj.w, p.roll, fn_mag) {
            torque -= roll;
            torque_j += roll;
        }
    }
    ContactForce { force: f_normal + f_t, torque, torque_j, normal_force: fn_mag }
}
