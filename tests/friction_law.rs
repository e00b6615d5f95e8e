//! Laws that must hold everywhere, tried on random contacts: the friction force stays in
//! the Coulomb cone and never does positive work, the normal force never pulls (unless the
//! scene asks for the raw viscoelastic force), and a two-body collision never ends with
//! more energy than it began with.

mod common;

use blaze_dem::kernels::contact_model::{contact_force, BodyMotion};
use blaze_dem::kernels::math::{Real, Vec3};
use blaze_dem::kernels::narrow_phase::Contact;
use blaze_dem::kernels::params::PairParams;
use blaze_dem::scene::{ContactModel, Interaction};
use blaze_dem::world::{resolve_pair, HertzPair};
use proptest::prelude::*;

/// A contact's constants as a scene would resolve them: two 5 mm glass-like spheres.
fn pair(hertz: bool, e: f64, mu: f64, tension: bool) -> PairParams {
    let it = Interaction {
        materials: ["m".into(), "m".into()],
        model: if hertz { ContactModel::HertzMindlin } else { ContactModel::Linear },
        rolling_friction: 0.0,
        stiffness: (!hertz).then_some(1e5),
        contact_time: None,
        restitution: e,
        friction: mu,
        tangential_stiffness_ratio: None,
        tangential_damping_ratio: (!hertz).then_some(0.5),
        tensile_dashpot: tension,
    };
    let m_eff = 0.5 * 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.005f64.powi(3);
    let h = HertzPair { e_eff: 3e10, g_eff: 1.2e10, r_eff: 0.0025, rayleigh_time: 1.0 };
    resolve_pair(&it, m_eff, hertz.then_some(h)).params
}

/// The tangential spring's stiffness at `depth` (Hertz-Mindlin: k_t sqrt(depth)).
fn kt(p: &PairParams, hertz: bool, depth: Real) -> f64 {
    if hertz {
        p.kt as f64 * (depth as f64).sqrt()
    } else {
        p.kt as f64
    }
}

/// One step of a contact history: normal relative speed (m/s, < 0 approaching),
/// tangential velocity, spin of body i, and a tilt of the normal.
type Step = (f64, [f64; 2], [f64; 3], [f64; 2]);

#[derive(Debug, Clone)]
struct History {
    hertz: bool,
    e: f64,
    mu: f64,
    tension: bool,
    steps: Vec<Step>,
}

fn history() -> impl Strategy<Value = History> {
    (
        any::<bool>(),
        0.05f64..=1.0,
        0.0f64..1.5,
        any::<bool>(),
        prop::collection::vec(
            (
                -0.05f64..0.05,
                prop::array::uniform2(-0.2f64..0.2),
                prop::array::uniform3(-50.0f64..50.0),
                prop::array::uniform2(-0.02f64..0.02),
            ),
            10..150,
        ),
    )
        .prop_map(|(hertz, e, mu, tension, steps)| History { hertz, e, mu, tension, steps })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Over random loading, unloading, sliding and reversal histories: |F_t| <= mu |F_n|;
    /// F_n >= 0 without tension; and per step the work the tangential force does on the
    /// bodies plus the change of the spring's energy (1/2 k_t |xi|^2) is never positive.
    #[test]
    fn friction_stays_in_the_cone_and_does_no_positive_work(h in history()) {
        let p = pair(h.hertz, h.e, h.mu, h.tension);
        let dt: Real = 1e-5;
        let mut depth: Real = 2e-6;
        let mut n = Vec3::new(0.0, 0.0, 1.0);
        let mut xi = Vec3::ZERO;
        let mut energy = 0.0f64;
        for (k, &(vn, vt, w, tilt)) in h.steps.iter().enumerate() {
            // The depth follows the normal speed, as the integrator makes it.
            let next = depth - vn as Real * dt;
            if next <= 0.0 {
                break;
            }
            depth = next;
            let tilted = n + Vec3::new(tilt[0] as Real, tilt[1] as Real, 0.0);
            n = tilted * (1.0 / tilted.length());
            let c = Contact { normal: n, depth, arm_i: n * -0.005, arm_j: n * 0.005 };
            let w_i = Vec3::new(w[0] as Real, w[1] as Real, w[2] as Real);
            // Body j at rest; body i's centre moves so that the contact point has the
            // normal speed vn plus a tangential part.
            let spin_part = w_i.cross(c.arm_i);
            let t1 = if n.x.abs() < 0.9 { Vec3::new(1.0, 0.0, 0.0) } else { Vec3::new(0.0, 1.0, 0.0) };
            let e1 = (t1 - n * n.dot(t1)) * (1.0 / (t1 - n * n.dot(t1)).length());
            let e2 = n.cross(e1);
            let v_point = n * vn as Real + e1 * vt[0] as Real + e2 * vt[1] as Real;
            let bi = BodyMotion { v: v_point - spin_part, w: w_i };
            let bj = BodyMotion { v: Vec3::ZERO, w: Vec3::ZERO };
            let xi_before = xi;
            let f = contact_force(&c, bi, bj, &p, &mut xi, dt, true);
            // F_t as the force minus its normal part carries the f32 rounding of F_n.
            let f_t = f.force - n * f.normal_force;
            let fn_abs = (f.normal_force as f64).abs();
            let rounding = 1e-6 * fn_abs;
            let cap = h.mu * fn_abs;
            let ft = f_t.length() as f64;
            prop_assert!(ft <= cap * (1.0 + 1e-5) + rounding, "step {k}: |F_t| {ft} > mu |F_n| {cap}");
            if !h.tension {
                prop_assert!(f.normal_force >= 0.0, "step {k}: tensile normal force {}", f.normal_force);
            }
            // Work on the bodies over the step, at the contact point's tangential velocity.
            let v_rel = (bi.v + bi.w.cross(c.arm_i)) - (bj.v + bj.w.cross(c.arm_j));
            let v_t = v_rel - n * v_rel.dot(n);
            let work = f_t.dot(v_t) as f64 * dt as f64;
            let energy_after = 0.5 * kt(&p, h.hertz, depth) * (xi.length() as f64).powi(2);
            let gain = work + energy_after - energy;
            let scale = energy + energy_after + work.abs();
            let tol = 2e-5 * scale + rounding * v_t.length() as f64 * dt as f64;
            prop_assert!(gain <= tol, "step {k}: friction gained {gain:e} J (scale {scale:e}), xi {xi_before:?} -> {xi:?}");
            energy = energy_after;
        }
    }
}

/// Translational and rotational kinetic energy of the two spheres (radius `r`, mass `m`).
fn kinetic(st: &blaze_dem::world::HostState, m: f64, r: f64) -> f64 {
    let inertia = 0.4 * m * r * r;
    (0..st.len())
        .map(|i| {
            let v2: f64 = (0..3).map(|k| (st.vel[i][k] as f64).powi(2)).sum();
            let w2: f64 = (0..3).map(|k| (st.omega[i][k] as f64).powi(2)).sum();
            0.5 * m * v2 + 0.5 * inertia * w2
        })
        .sum()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Two spheres collide obliquely with random spins, both models, e from 0.05 to 1,
    /// mu from 0 to 1, no gravity: the kinetic energy after is at most the energy before,
    /// plus 1e-3 of it for the integrator (an elastic frictionless collision at
    /// dt = t_c/400 returns within 2e-4 in these scenes).
    #[test]
    fn a_collision_never_gains_energy(
        hertz in any::<bool>(),
        e in 0.05f64..=1.0,
        mu in 0.0f64..1.0,
        vn in 0.1f64..2.0,
        vt in prop::array::uniform2(-2.0f64..2.0),
        w in prop::array::uniform3(-400.0f64..400.0),
        w1 in prop::array::uniform3(-400.0f64..400.0),
    ) {
        let (r, rho) = (0.005, 2500.0);
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let law = if hertz {
            format!(r#""model": "hertz_mindlin", "restitution": {e}, "friction": {mu}"#)
        } else {
            format!(r#""stiffness": 1e4, "restitution": {e}, "friction": {mu}"#)
        };
        // Contact time of the stiffer (slower) end of the range, for the step.
        let tc = if hertz {
            let e_eff = 1e8 / (2.0 * (1.0 - 0.09));
            2.9433 * (15.0 * (m / 2.0) * vn * vn / (16.0 * e_eff * (r / 2.0f64).sqrt())).powf(0.4) / vn
        } else {
            std::f64::consts::PI * (m / 2.0 / 1e4).sqrt()
        };
        let dt = tc / 400.0;
        let json = format!(
            r#"{{"name": "pair", "gravity": [0, 0, 0], "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
            "materials": [{{"name": "m", "density": {rho}, "youngs_modulus": 1e8, "poisson_ratio": 0.3}}],
            "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r}, "material": "m"}}],
            "interactions": [{{"materials": ["m", "m"], {law}}}],
            "fill": [{{"kind": "explicit", "particles": [
                {{"particle_type": "s", "position": [0, 0, 0], "velocity": [{vn}, {}, {}], "angular_velocity": {w:?}}},
                {{"particle_type": "s", "position": [{}, 0, 0], "angular_velocity": {w1:?}}}]}}]}}"#,
            vt[0], vt[1], 2.0 * r + 1e-6
        );
        let s = common::scene(&json);
        let mut sim = common::cpu_sim(&s);
        let before = kinetic(&sim.state().unwrap(), m, r);
        let mut touched = false;
        for _ in 0..40_000 {
            sim.step().expect("stable");
            let st = sim.state().unwrap();
            let d: f64 = (0..3).map(|k| (st.pos[1][k] as f64 - st.pos[0][k] as f64).powi(2)).sum::<f64>().sqrt();
            if d < 2.0 * r {
                touched = true;
            } else if touched {
                let after = kinetic(&st, m, r);
                prop_assert!(after <= before * (1.0 + 1e-3), "gained energy: {before:e} -> {after:e} J");
                return Ok(());
            }
        }
        prop_assert!(false, "the collision did not end (touched: {touched})");
    }
}
