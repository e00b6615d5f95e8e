//! Polyhedra through the whole pipeline on the CPU: resting, sliding on an incline,
//! energy in elastic collisions, and a poured bed's packing fraction.

mod common;

use blaze_dem::kernels::math::{Quat, Vec3};
use blaze_dem::scene::Scene;

/// A scene of cubes of edge `a` (density 2500, k = 1e5 N/m, `e`, `mu`), gravity `g`, a
/// floor, and the explicit `particles`.
fn cube_scene(a: f64, e: f64, mu: f64, g: [f64; 3], dt: f64, particles: &str) -> Scene {
    let r = 0.5 * a * 3f64.sqrt();
    common::scene(&format!(
        r#"{{
        "name": "cubes", "gravity": {g:?}, "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
        "materials": [{{"name": "m", "density": 2500.0}}],
        "particle_types": [{{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": {r:e}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e5, "restitution": {e}, "friction": {mu}}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "m"}}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]
    }}"#
    ))
}

/// Angle (rad) between the body z axis and the world z axis.
fn tilt(q: [f32; 4]) -> f64 {
    let z = Quat::from4(q).rotate(Vec3::new(0.0, 0.0, 1.0));
    (z.z as f64).clamp(-1.0, 1.0).acos()
}

#[test]
fn cube_dropped_flat_comes_to_rest_flat() {
    // A 10 mm cube released 1.5 mm above the floor, slightly tilted (0.02 rad about x):
    // the four corner contacts must right it and the dashpots must stop it.
    let (s, c) = (0.01f64.sin(), 0.01f64.cos());
    let p = format!(r#"{{"particle_type": "cube", "position": [0.0, 0.0, 0.0065], "orientation": [{c}, {s}, 0, 0]}}"#);
    let scene = cube_scene(0.01, 0.3, 0.5, [0.0, 0.0, -9.81], 2e-6, &p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(50_000).unwrap(); // 0.1 s: landed, righted, settled
    let settled = sim.state().unwrap().pos[0];
    sim.run_steps(100_000).unwrap(); // 0.2 s more at rest
    let st = sim.state().unwrap();
    let (x, v, w) = (st.pos[0], st.vel[0], st.omega[0]);
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let spin = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    // Flat: orientation error below 1e-3 rad (the issue's bound).
    assert!(tilt(st.orient[0]) < 1e-3, "tilt {} rad", tilt(st.orient[0]));
    // At rest on the floor: the centre at half the edge (minus the static overlap of
    // m g / (4 k) = 6e-8 m); no drift along the floor once settled (below 10 nm in 0.2 s;
    // righting itself about an edge moved it by up to h * 0.02 rad = 0.1 mm, which is
    // physics, not drift); no motion left.
    assert!((x[2] as f64 - 0.005).abs() < 1e-6, "height {}", x[2]);
    let drift = ((x[0] - settled[0]).powi(2) + (x[1] - settled[1]).powi(2)).sqrt();
    assert!(drift < 1e-8, "drifted by {drift} m from {settled:?} to {x:?}");
    // A resting body keeps a velocity of about -g dt: a kick of that size moves a
    // centre 5 mm from the origin by less than half an f32 ulp (4.7e-10 m) a step, so the
    // position does not change and neither does the force. 3 g dt bounds it.
    assert!(speed < 3.0 * 9.81 * 2e-6 && spin < 1e-3, "still moving: v {v:?} m/s, w {w:?} rad/s");
}

