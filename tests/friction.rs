//! Coulomb friction with a tangential spring: capped at mu |F_n|, and the classic sliding
//! sphere that turns to pure rolling at t = 2 v0 / (7 mu g) with v = 5/7 v0.

mod common;

use blaze_dem::kernels::contact_model::{contact_force, BodyMotion};
use blaze_dem::kernels::math::Vec3;
use blaze_dem::kernels::narrow_phase::Contact;
use blaze_dem::kernels::params::PairParams;

#[test]
fn tangential_force_is_capped_at_mu_fn() {
    let c = Contact {
        normal: Vec3::new(0.0, 0.0, 1.0),
        depth: 1e-4,
        arm_i: Vec3::new(0.0, 0.0, -0.005),
        arm_j: Vec3::ZERO,
    };
    let p = PairParams { kn: 1e4, gamma_n: 0.0, kt: 3e3, gamma_t: 0.0, mu: 0.3, ..PairParams::NONE };
    let slide = BodyMotion { v: Vec3::new(2.0, 1.0, 0.0), w: Vec3::ZERO };
    let still = BodyMotion { v: Vec3::ZERO, w: Vec3::ZERO };
    let mut spring = Vec3::ZERO;
    let fn_mag = 1e4 * 1e-4;
    for step in 0..200 {
        let f = contact_force(&c, slide, still, &p, &mut spring, 1e-5, true);
        let ft = Vec3::new(f.force.x, f.force.y, 0.0).length();
        // Relative tolerance 1e-6: f32 rounding of the rescale, nothing physical.
        assert!(ft <= 0.3 * fn_mag * (1.0 + 1e-6), "step {step}: |Ft| = {ft}");
        if step > 50 {
            assert!((ft - 0.3 * fn_mag).abs() < 1e-6, "sliding: |Ft| = {ft} should sit on the cap");
            // The force opposes the sliding direction.
            assert!(f.force.x < 0.0 && f.force.y < 0.0);
        }
    }
    // A stuck contact (no sliding velocity) builds no force from nothing.
    let mut s2 = Vec3::ZERO;
    let f = contact_force(&c, still, still, &p, &mut s2, 1e-5, true);
    assert_eq!((f.force.x, f.force.y), (0.0, 0.0));
}

#[test]
fn sliding_sphere_starts_rolling_at_the_analytic_time() {
    let (r, rho, k, mu, g, v0): (f64, f64, f64, f64, f64, f64) = (0.005, 2500.0, 1.0e5, 0.3, 9.81, 1.0);
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let settle = m * g / k; // static overlap under gravity
    let contact =
        format!(r#""stiffness": {k:e}, "restitution": 0.5, "friction": {mu}, "tangential_stiffness_ratio": 0.2857"#);
    let walls = r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}"#;
    let parts =
        format!(r#"{{"particle_type": "s", "position": [0.0, 0.0, {}], "velocity": [{v0}, 0, 0]}}"#, r - settle);
    let dt = 1e-5;
    let s = common::two_body_scene(r, rho, &contact, dt, [0.0, 0.0, -g], walls, &parts, "symplectic_euler");
    let mut sim = common::cpu_sim(&s);
    let t_roll = 2.0 * v0 / (7.0 * mu * g);
    let mut t_found = None;
    for step in 1..=((2.0 * t_roll / dt) as usize) {
        sim.step().expect("stable");
        let st = sim.state().unwrap();
        // Slip velocity of the contact point: v - w x r (w about y for motion along +x).
        let slip = st.vel[0][0] as f64 - st.omega[0][1] as f64 * r;
        if t_found.is_none() && slip.abs() < 1e-3 * v0 {
            t_found = Some(step as f64 * dt);
        }
    }
    let st = sim.state().unwrap();
    eprintln!("rolling at {t_found:?} s, analytic {t_roll} s, v = {} m/s", st.vel[0][0]);
    let t = t_found.expect("the sphere never reached pure rolling");
    // 1% of the analytic values (the issue's tolerance).
    assert!((t - t_roll).abs() < 0.01 * t_roll, "rolling at t = {t}, analytic {t_roll}");
    let v = st.vel[0][0] as f64;
    assert!((v - 5.0 / 7.0 * v0).abs() < 0.01 * 5.0 / 7.0 * v0, "rolling speed {v}, analytic {}", 5.0 / 7.0 * v0);
}
