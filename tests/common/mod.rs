//! Scene builders shared by the integration tests.
#![allow(dead_code)]

use blaze_dem::scene::Scene;
use blaze_dem::sim::Simulation;
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};

/// A scene from JSON text (panics with the loader's message: tests build valid scenes).
pub fn scene(json: &str) -> Scene {
    Scene::from_json_str(json).unwrap_or_else(|e| panic!("test scene invalid: {e}"))
}

/// A CPU simulation of a scene.
pub fn cpu_sim(s: &Scene) -> Simulation {
    let world = World::from_scene(s, &WorldOptions { allow_large_dt: true }).expect("world");
    Simulation::new(world, Backend::open(DeviceChoice::Cpu, "").expect("cpu")).expect("simulation")
}

/// Two spheres of radius `r` (one material "m", density `rho`) with explicit particles.
pub fn two_body_scene(
    r: f64,
    rho: f64,
    contact: &str,
    dt: f64,
    gravity: [f64; 3],
    walls: &str,
    particles: &str,
    integrator: &str,
) -> Scene {
    scene(&format!(
        r#"{{
        "name": "test", "gravity": {gravity:?}, "dt": {dt:e}, "duration": 1.0, "integrator": "{integrator}",
        "materials": [{{"name": "m", "density": {rho:e}}}, {{"name": "w", "density": 1000.0}}],
        "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r:e}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], {contact}}}, {{"materials": ["m", "w"], {contact}}}],
        "walls": [{walls}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]
    }}"#
    ))
}
