//! The contact counts behind `blaze bench`'s bytes per particle-step (`traffic`): listed
//! neighbours, touching pairs and touching planes, on a scene where each is known.

mod common;

use blaze_dem::traffic::{sphere_step, ListStats};

/// A four-lane record (16 B in f32, 32 in f64).
const REC: f64 = 4.0 * std::mem::size_of::<blaze_dem::kernels::math::Real>() as f64;

/// Three spheres of 5 mm, no gravity: A slides on the floor; B and C, far above it,
/// overlap by 1% of a radius and slide past each other.
fn scene(friction: f64) -> blaze_dem::scene::Scene {
    let r = 0.005;
    let contact = format!(r#""stiffness": 1e4, "restitution": 0.5, "friction": {friction}"#);
    let walls = r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}"#;
    let parts = format!(
        r#"{{"particle_type": "s", "position": [0, 0, {a}], "velocity": [0.5, 0, 0]}},
           {{"particle_type": "s", "position": [0.05, 0, 0.05], "velocity": [0, 0.2, 0]}},
           {{"particle_type": "s", "position": [{c}, 0, 0.05], "velocity": [0, -0.2, 0]}}"#,
        a = 0.99 * r,
        c = 0.05 + 1.99 * r
    );
    common::two_body_scene(r, 2500.0, &contact, 1e-6, [0.0; 3], walls, &parts, "symplectic_euler")
}

fn stats(friction: f64) -> (ListStats, blaze_dem::kernels::params::StepParams) {
    let mut sim = common::cpu_sim(&scene(friction));
    sim.run_steps(5).unwrap();
    (sim.list_stats().unwrap(), *sim.params())
}

#[test]
fn counts_listed_touching_pairs_and_planes() {
    let (s, p) = stats(0.5);
    // B lists C and C lists B; A lists nobody. Both slots carry a spring, and A's floor.
    assert_eq!(s, ListStats { listed: 2.0 / 3.0, touching: 2.0 / 3.0, touching_planes: 1.0 / 3.0 });
    let b = sphere_step(&p, &s).expect("a sphere scene");
    // Per particle: 12 B of words, pos, vel_sync and omega_sync (48), 20 B per listed
    // slot, 16 per spring written, 32 per touching plane, force and torque (32).
    let want = 12.0 + 3.0 * REC + (4.0 + REC) * s.listed + REC * s.touching + 2.0 * REC * s.touching_planes + 2.0 * REC;
    assert!((b.force - want).abs() < 1e-9, "force stage {} B, want {want}", b.force);
    // integrate_pre (symplectic Euler, rotating): six records read, five written.
    assert_eq!(b.integrate, 11.0 * REC);
}

#[test]
fn a_frictionless_scene_writes_no_springs() {
    let (s, p) = stats(0.0);
    assert_eq!(s, ListStats { listed: 2.0 / 3.0, touching: 0.0, touching_planes: 0.0 });
    // No rotation either: no torque or omega_sync read, no angular velocities stored.
    let b = sphere_step(&p, &s).expect("a sphere scene");
    assert_eq!((b.integrate, b.force), (8.0 * REC, 12.0 + 2.0 * REC + (4.0 + REC) * s.listed + 2.0 * REC));
}
