//! Stability guards: dt above the critical step is refused before the run; an unstable
//! run stops with an error naming the step and the particle.

mod common;

use blaze_dem::kernels::math::Real;
use blaze_dem::{World, WorldOptions};

fn fast_pair(dt: f64, v: f64) -> blaze_dem::scene::Scene {
    let contact = r#""stiffness": 1000.0, "restitution": 0.9, "friction": 0.0"#;
    let parts = format!(
        r#"{{"particle_type": "s", "position": [0.0, 0.0, 0.0], "velocity": [{v}, 0, 0]}},
           {{"particle_type": "s", "position": [0.0105, 0.0, 0.0], "velocity": [-{v}, 0, 0]}}"#
    );
    common::two_body_scene(0.005, 2500.0, contact, dt, [0.0; 3], "", &parts, "symplectic_euler")
}

#[test]
fn large_dt_is_refused_with_the_critical_step() {
    let err = World::from_scene(&fast_pair(1e-3, 1.0), &WorldOptions::default()).unwrap_err().to_string();
    assert!(err.starts_with("dt: 0.001 s is above the critical step"), "{err}");
    assert!(err.contains("--allow-large-dt") && err.contains("use dt <="), "{err}");
}

#[test]
fn deep_overlap_stops_the_run_naming_step_and_particle() {
    // 50 m/s into soft springs: the spheres interpenetrate by more than half a radius.
    let mut sim = common::cpu_sim(&fast_pair(1e-5, 50.0));
    let err = (0..2000).find_map(|_| sim.step().err()).expect("the run must be stopped");
    let msg = err.to_string();
    assert!(msg.starts_with("step ") && msg.contains("particle ") && msg.contains("overlaps"), "{msg}");
}

#[test]
fn non_finite_state_stops_the_run() {
    // Velocities at the edge of the float range (f32 or f64): the relative velocity
    // overflows to infinity in the first contact, and the guard must catch the non-finite
    // state in the next step.
    let contact = r#""stiffness": 1.0e4, "restitution": 0.5, "friction": 0.0"#;
    let v = 0.9 * Real::MAX as f64;
    let parts = format!(
        r#"{{"particle_type": "s", "position": [0.0, 0.0, 0.0], "velocity": [{v:e}, 0, 0]}},
           {{"particle_type": "s", "position": [0.00996, 0.0, 0.0], "velocity": [-{v:e}, 0, 0]}}"#
    );
    let s = common::two_body_scene(0.005, 2500.0, contact, 1e-6, [0.0; 3], "", &parts, "symplectic_euler");
    let mut sim = common::cpu_sim(&s);
    let msg = (0..10).find_map(|_| sim.step().err()).expect("must stop").to_string();
    assert!(msg.starts_with("step 1: particle ") && msg.contains("non-finite"), "{msg}");
}
