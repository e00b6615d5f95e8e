//! The linear spring-dashpot model reproduces the scene's restitution coefficient.
//!
//! Tolerance: 1% of e at dt = t_c/100 (the foundation issue's requirement). Without a
//! normal-force clamp the continuous model gives e exactly, so what remains is the
//! integrator's O(dt) error.

mod common;

use std::f64::consts::PI;

fn contact_time(m_eff: f64, k: f64, e: f64) -> f64 {
    let ln = e.ln();
    let zeta = -ln / (PI * PI + ln * ln).sqrt();
    PI / ((k / m_eff) * (1.0 - zeta * zeta)).sqrt()
}

fn sphere_sphere_restitution(e: f64, integrator: &str, gap: f64) -> f64 {
    let (r, rho, k, v) = (0.005, 2500.0, 1.0e4, 0.5);
    let m = rho * 4.0 / 3.0 * PI * r * r * r;
    let dt = contact_time(m / 2.0, k, e) / 100.0;
    let contact = format!(r#""stiffness": {k:e}, "restitution": {e}, "friction": 0.0"#);
    let parts = format!(
        r#"{{"particle_type": "s", "position": [0.0, 0.0, 0.0], "velocity": [{v}, 0, 0]}},
           {{"particle_type": "s", "position": [{x}, 0.0, 0.0], "velocity": [-{v}, 0, 0]}}"#,
        x = 2.0 * r + gap
    );
    let s = common::two_body_scene(r, rho, &contact, dt, [0.0; 3], "", &parts, integrator);
    let mut sim = common::cpu_sim(&s);
    let mut touched = false;
    for _ in 0..20_000 {
        sim.step().expect("stable");
        let st = sim.state().unwrap();
        let gap = (st.pos[1][0] - st.pos[0][0]) as f64 - 2.0 * r;
        touched |= gap < 0.0;
        if touched && gap > 1e-5 {
            let rel = (st.vel[1][0] - st.vel[0][0]) as f64;
            return rel / (2.0 * v);
        }
    }
    panic!("spheres never separated");
}

fn sphere_wall_restitution(e: f64, integrator: &str, gap: f64) -> f64 {
    let (r, rho, k, v) = (0.005, 2500.0, 1.0e4, 0.5);
    let m = rho * 4.0 / 3.0 * PI * r * r * r;
    let dt = contact_time(m, k, e) / 100.0;
    let contact = format!(r#""stiffness": {k:e}, "restitution": {e}, "friction": 0.0"#);
    let walls = r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}"#;
    let parts = format!(r#"{{"particle_type": "s", "position": [0.0, 0.0, {z}], "velocity": [0, 0, -{v}]}}"#, z = r + gap);
    let s = common::two_body_scene(r, rho, &contact, dt, [0.0; 3], walls, &parts, integrator);
    let mut sim = common::cpu_sim(&s);
    for _ in 0..20_000 {
        sim.step().expect("stable");
        let st = sim.state().unwrap();
        if st.pos[0][2] as f64 > r + 1e-5 && st.vel[0][2] > 0.0 {
            return st.vel[0][2] as f64 / v;
        }
    }
    panic!("sphere never rebounded");
}

/// Initial gaps that put the first contact at different points of a time step.
const GAPS: [f64; 4] = [2.0e-4, 2.13e-4, 2.27e-4, 2.41e-4];

/// `measure(e, integrator, gap)` within 1% of e for every e, symplectic integrator and gap.
fn assert_within_one_percent(measure: fn(f64, &str, f64) -> f64) {
    for &e in &[0.3, 0.4, 0.5, 0.9] {
        for integ in ["symplectic_euler", "velocity_verlet"] {
            for gap in GAPS {
                let got = measure(e, integ, gap);
                assert!((got - e).abs() <= 0.01 * e, "e = {e}, {integ}, gap {gap}: measured {got}");
            }
        }
    }
}

#[test]
fn sphere_sphere_restitution_within_one_percent() {
    assert_within_one_percent(sphere_sphere_restitution);
}

#[test]
fn sphere_wall_restitution_within_one_percent() {
    assert_within_one_percent(sphere_wall_restitution);
}

#[test]
fn forward_euler_gains_energy_in_an_elastic_contact() {
    // The paper's integrator: e ~ exp(pi^2 / (2 n)) > 1 for n = t_c/dt steps per contact.
    let got = sphere_sphere_restitution(1.0, "forward_euler", GAPS[0]);
    let predicted = (PI * PI / 200.0).exp();
    assert!(got > 1.0, "forward Euler should gain energy, got e = {got}");
    assert!((got - predicted).abs() < 0.01, "e = {got}, predicted {predicted}");
}
