//! Contact force models and the per-particle force gather.
//!
//! Linear spring-dashpot or Hertz-Mindlin normal force (damping from the restitution
//! coefficient, resolved on the host), a Coulomb-capped tangential spring with history, and
//! optional rolling resistance. Each particle sums the forces of its own contacts in
//! neighbour-list order: no scatter, no float atomics.

use crate::arrays::Particles;
use crate::math::{sqrt, Vec3};
use crate::narrow_phase::{contact_sphere_plane, contact_sphere_sphere, Contact};
use crate::params::{model, Geometry, PairParams, StepParams};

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
    /// Torque on i about its centre (N m).
    pub torque: Vec3,
}

/// Spring-dashpot contact (linear or Hertz-Mindlin, per `p.model`) with a Coulomb-capped
/// tangential spring and optional constant rolling resistance.
///
/// `xi` is the tangential spring of this contact (its history): it is rotated into the
/// current tangent plane (keeping its length, so a rolling pair does not lose it), advanced
/// by the tangential relative displacement, and rescaled when the force hits `mu |F_n|`.
/// The normal force is not clamped at zero, so the restitution of an isolated collision is
/// exactly the closed form `exp(-pi zeta / sqrt(1 - zeta^2))`.
#[inline(always)]
pub fn contact_force(
    c: &Contact,
    bi: BodyMotion,
    bj: BodyMotion,
    p: &PairParams,
    xi: &mut Vec3,
    dt: f32,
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
    let in_step = 0.5 + c.depth / (vn.abs() * dt);
    let damp = if in_step < 1.0 { in_step } else { 1.0 };
    // Hertz: stiffness ~ sqrt(depth), damping ~ depth^(1/4) (EDEM form).
    let (kn, gn, kt, gt) = if p.model == model::HERTZ_MINDLIN {
        let s = sqrt(c.depth);
        let q = sqrt(s);
        (p.kn * s, p.gamma_n * q, p.kt * s, p.gamma_t * q)
    } else {
        (p.kn, p.gamma_n, p.kt, p.gamma_t)
    };
    let fn_mag = kn * c.depth - gn * damp * vn;
    let f_normal = n * fn_mag;
    if !friction || p.mu == 0.0 {
        return ContactForce { force: f_normal, torque: Vec3::ZERO };
    }
    let v_t = v_rel - n * vn;
    // Rotate the old spring into the tangent plane, preserving its length.
    let old_len2 = xi.length_squared();
    let mut s = *xi - n * n.dot(*xi);
    let new_len2 = s.length_squared();
    if new_len2 > 0.0 {
        s = s * sqrt(old_len2 / new_len2);
    }
    s += v_t * dt;
    let mut f_t = s * -kt - v_t * (gt * damp);
    let f_t2 = f_t.length_squared();
    let cap = p.mu * fn_mag.abs();
    if f_t2 > cap * cap {
        // Sliding: the force sits on the Coulomb cone, the spring is what would give it.
        f_t = f_t * (cap / sqrt(f_t2));
        if kt > 0.0 {
            s = (f_t + v_t * (gt * damp)) * (-1.0 / kt);
        }
    }
    *xi = s;
    let mut torque = c.arm_i.cross(f_t);
    if p.roll > 0.0 {
        // Constant directional torque against the relative rotation.
        let w_rel = bi.w - bj.w;
        let w2 = w_rel.length_squared();
        if w2 > 0.0 {
            torque -= w_rel * (p.roll * fn_mag.abs() / sqrt(w2));
        }
    }
    ContactForce { force: f_normal + f_t, torque }
}

#[inline(always)]
fn nonzero(h: [f32; 4]) -> bool {
    h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0
}

/// What the force stage reports per particle besides the forces it stores.
#[derive(Clone, Copy, Debug, Default)]
pub struct ForceReport {
    /// Largest overlap / smaller radius over this particle's contacts.
    pub max_overlap_ratio: f32,
}

/// Gathers all contact forces on particle `i` (neighbours, then planes), stores force and
/// torque, and updates the particle's own contact history. Body forces (gravity) are
/// added by the integrator, not here.
///
/// `FRICTION` and `ROTATION` select a specialised variant (the scene's [`crate::params::flags`]):
/// a frictionless scene reads no angular velocities and no history.
///
/// # Safety
/// `i < p.n`, and `a` must describe arrays of the sizes `p` implies.
#[inline(always)]
pub unsafe fn force_particle<const FRICTION: bool, const ROTATION: bool>(
    i: usize,
    a: &Particles,
    p: &StepParams,
    g: &Geometry,
) -> ForceReport {
    let n = p.n as usize;
    let pi = *a.pos.add(i);
    let vi4 = *a.vel_sync.add(i);
    let ti = vi4[3].to_bits();
    let xi_pos = Vec3::from4(pi);
    let ri = pi[3];
    let (friction, rotation) = (FRICTION, ROTATION);
    let bi = BodyMotion {
        v: Vec3::from4(vi4),
        w: if rotation { Vec3::from4(*a.omega_sync.add(i)) } else { Vec3::ZERO },
    };
    let mut force = Vec3::ZERO;
    let mut torque = Vec3::ZERO;
    let mut max_ratio = 0.0f32;

    let cnt = *a.contacts.count.add(i) as usize;
    let cnt = if cnt < p.slots as usize { cnt } else { p.slots as usize };
    for s in 0..cnt {
        let k = p.slot(i, s);
        let j = *a.contacts.nbr.add(k) as usize;
        let pj = *a.pos.add(j);
        let hist = a.contacts.hist_xi.add(k);
        match contact_sphere_sphere(xi_pos, ri, Vec3::from4(pj), pj[3]) {
            Some(c) => {
                let vj4 = *a.vel_sync.add(j);
                let bj = BodyMotion {
                    v: Vec3::from4(vj4),
                    w: if rotation { Vec3::from4(*a.omega_sync.add(j)) } else { Vec3::ZERO },
                };
                let mut spring = Vec3::from4(*hist);
                let f = contact_force(&c, bi, bj, g.pair(ti, vj4[3].to_bits()), &mut spring, p.dt, friction);
                if friction {
                    *hist = spring.to4(0.0);
                }
                force += f.force;
                torque += f.torque;
                let rmin = if ri < pj[3] { ri } else { pj[3] };
                let ratio = c.depth / rmin;
                if ratio > max_ratio {
                    max_ratio = ratio;
                }
            }
            None => {
                // Contact broken (or not yet made): its history starts again from zero.
                // Most listed pairs are apart: write only when there is something to clear.
                if friction && nonzero(*hist) {
                    *hist = [0.0; 4];
                }
            }
        }
    }

    let wall = BodyMotion { v: Vec3::ZERO, w: Vec3::ZERO };
    for w in 0..p.n_planes as usize {
        let hist = a.wall_xi.add(w * n + i);
        let plane = g.plane(w);
        // A centre behind a wall got there by tunnelling (scenes never start so): report
        // it as an overlap of more than a radius, so the overlap guard stops the run even
        // when the sphere is already too far behind the wall to touch it.
        let behind = Vec3::from3(plane.normal).dot(xi_pos) - plane.offset;
        if behind < 0.0 {
            let ratio = 1.0 - behind / ri;
            if ratio > max_ratio {
                max_ratio = ratio;
            }
        }
        match contact_sphere_plane(xi_pos, ri, plane) {
            Some(c) => {
                let mut spring = Vec3::from4(*hist);
                let f = contact_force(&c, bi, wall, g.wall_pair(w, ti), &mut spring, p.dt, friction);
                if friction {
                    *hist = spring.to4(0.0);
                }
                force += f.force;
                torque += f.torque;
                let ratio = c.depth / ri;
                if ratio > max_ratio {
                    max_ratio = ratio;
                }
            }
            None => {
                if friction && nonzero(*hist) {
                    *hist = [0.0; 4];
                }
            }
        }
    }

    *a.force.add(i) = force.to4(max_ratio);
    *a.torque.add(i) = torque.to4(0.0);
    ForceReport { max_overlap_ratio: max_ratio }
}
