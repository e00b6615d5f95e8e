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
    let parts =
        format!(r#"{{"particle_type": "s", "position": [0.0, 0.0, {z}], "velocity": [0, 0, -{v}]}}"#, z = r + gap);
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

/// Rebound / incident speed of a sphere (5 mm, 2500 kg/m^3, 0.5 m/s) on a plane with the
/// contact law `law` (JSON fields), at `steps` steps per contact time `tc`.
fn wall_rebound(law: &str, tc: f64, steps: f64) -> f64 {
    let (r, v) = (0.005, 0.5);
    let json = format!(
        r#"{{"name": "rebound", "gravity": [0, 0, 0], "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
        "materials": [{{"name": "m", "density": 2500, "youngs_modulus": 1e8, "poisson_ratio": 0.3}},
                      {{"name": "w", "density": 1000, "rigid": true}}],
        "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], {law}}}, {{"materials": ["m", "w"], {law}}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}}],
        "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "s", "position": [0, 0, {z}], "velocity": [0, 0, -{v}]}}]}}]}}"#,
        dt = tc / steps,
        z = r + 1e-6
    );
    let mut sim = common::cpu_sim(&common::scene(&json));
    for _ in 0..(20.0 * steps) as usize {
        sim.step().expect("stable");
        let st = sim.state().unwrap();
        if st.pos[0][2] as f64 > r && st.vel[0][2] > 0.0 {
            return st.vel[0][2] as f64 / v;
        }
    }
    panic!("no rebound with {law}");
}

/// The damping resolved from e gives that e back within 0.5% over e = 0.05 .. 0.95, for
/// both models, with the normal force clamped (the default) and with the raw
/// viscoelastic force, at 2,000 steps per contact (what remains is the integrator's).
#[test]
fn damping_map_gives_the_restitution_within_half_a_percent() {
    let m = 2500.0 * 4.0 / 3.0 * PI * 0.005f64.powi(3);
    // Hertz: the elastic contact time at 0.5 m/s on a rigid plane, E* = E / (1 - nu^2).
    let e_eff = 1e8 / (1.0 - 0.09);
    let d = (15.0 * m * 0.25 / (16.0 * e_eff * 0.005f64.sqrt())).powf(0.4);
    let tc_hertz = 2.9433 * d / 0.5;
    let mut worst: f64 = 0.0;
    for i in 0..10 {
        let e = 0.05 + 0.1 * i as f64;
        for tension in [false, true] {
            let t = if tension { r#", "tensile_dashpot": true"# } else { "" };
            let lin = wall_rebound(
                &format!(r#""stiffness": 1e3, "restitution": {e}, "friction": 0{t}"#),
                contact_time(m, 1e3, e),
                2000.0,
            );
            let hz = wall_rebound(
                &format!(r#""model": "hertz_mindlin", "restitution": {e}, "friction": 0{t}"#),
                tc_hertz,
                2000.0,
            );
            for (what, got) in [("linear", lin), ("hertz_mindlin", hz)] {
                worst = worst.max((got - e).abs() / e);
                assert!((got - e).abs() <= 0.005 * e, "{what}, e = {e}, tension {tension}: measured {got}");
            }
        }
    }
    eprintln!("largest relative error of e: {worst:.2e}");
}
