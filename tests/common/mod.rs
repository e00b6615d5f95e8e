//! Scene builders shared by the integration tests.
#![allow(dead_code)]

use blaze_dem::scene::Scene;
use blaze_dem::sim::Simulation;
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};

/// The CUDA backend, for the tests that are `#[ignore]`d without a GPU and run by
/// `scripts/gpu-check.sh` with `--include-ignored`: a missing GPU there is a failure.
pub fn gpu() -> Backend {
    blaze_dem::open_backend(DeviceChoice::Cuda).unwrap_or_else(|e| {
        panic!("this test needs a GPU (without one it is ignored; run it with --ignored on a GPU): {e}")
    })
}

/// A scene from JSON text (panics with the loader's message: tests build valid scenes).
pub fn scene(json: &str) -> Scene {
    Scene::from_json_str(json).unwrap_or_else(|e| panic!("test scene invalid: {e}"))
}

/// A scene of `scenes/` (mesh files resolved next to it).
pub fn scene_file(name: &str) -> Scene {
    Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)).unwrap()
}

/// A scene of `scenes/` with its JSON edited first (for scenes without mesh files: the
/// text has no directory to resolve them from).
pub fn edited_scene(name: &str, edit: impl Fn(&mut serde_json::Value)) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut v);
    Scene::from_json_str(&v.to_string()).unwrap()
}

/// Every array of the full state (in the backends' order), bit for bit.
pub fn assert_same_bits(a: &mut Simulation, b: &mut Simulation, what: &str) {
    let (pa, pb) = (*a.params(), *b.params());
    let sa = a.backend_mut().stages().save_state(&pa).unwrap();
    let sb = b.backend_mut().stages().save_state(&pb).unwrap();
    let bits = |v: &[[blaze_dem::kernels::math::Real; 4]]| v.iter().map(|x| x.map(|c| c.to_bits())).collect::<Vec<_>>();
    for (k, (x, y)) in sa.vec4.iter().zip(&sb.vec4).enumerate() {
        assert!(bits(x) == bits(y), "{what}: {} differs", blaze_dem::checkpoint::FullState::VEC4_NAMES[k]);
    }
    assert_eq!(
        (&sa.id, &sa.count, &sa.nbr, &sa.hist_id),
        (&sb.id, &sb.count, &sb.nbr, &sb.hist_id),
        "{what}: lists differ"
    );
    assert!(bits(&sa.hist_xi) == bits(&sb.hist_xi), "{what}: contact springs differ");
}

/// A CPU simulation of a scene.
pub fn cpu_sim(s: &Scene) -> Simulation {
    sim_on(s, Backend::open(DeviceChoice::Cpu).expect("cpu"))
}

/// The CPU backend of a CPU run (for the accessors tests read).
pub fn cpu_backend(s: &mut Simulation) -> &mut blaze_dem::backend::cpu::CpuBackend {
    match s.backend_mut() {
        Backend::Cpu(b) => b,
        #[allow(unreachable_patterns)]
        _ => unreachable!("a CPU run"),
    }
}

/// A simulation of a scene on `backend` (a CPU backend with a test option, say).
pub fn sim_on(s: &Scene, backend: Backend) -> Simulation {
    let world = World::from_scene(s, &WorldOptions { allow_large_dt: true }).expect("world");
    Simulation::new(world, backend).expect("simulation")
}

/// Two spheres of radius `r` (one material "m", density `rho`) with explicit particles.
#[allow(clippy::too_many_arguments)]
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

/// 200 beads on a floor (a polygon that goes at 20 ms) over a plane sink, and a source
/// above pouring 3000 beads/s for 0.1 s: by 70 ms both the sink and the source have acted.
pub fn pour_and_drain() -> Scene {
    Scene::from_json_str(
        r#"{
        "name": "pour_and_drain", "gravity": [0, 0, -9.81], "dt": 5e-5, "duration": 0.12, "monitor_interval": 0.0025,
        "materials": [{"name": "glass", "density": 2500.0}, {"name": "steel", "density": 7800.0}],
        "particle_types": [{"name": "bead", "shape": "sphere", "radius": 0.004, "material": "glass"}],
        "interactions": [
            {"materials": ["glass", "glass"], "stiffness": 1e4, "restitution": 0.45, "friction": 0.3},
            {"materials": ["glass", "steel"], "stiffness": 1e4, "restitution": 0.45, "friction": 0.3}],
        "walls": [
            {"kind": "plane", "point": [0, 0, 0], "normal": [1, 0, 0], "material": "steel"},
            {"kind": "plane", "point": [0.1, 0, 0], "normal": [-1, 0, 0], "material": "steel"},
            {"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "steel"},
            {"kind": "plane", "point": [0, 0.1, 0], "normal": [0, -1, 0], "material": "steel"}],
        "objects": [{"kind": "polygon", "name": "floor", "vertices": [[0, 0, 0.1], [0.1, 0, 0.1], [0.1, 0.1, 0.1], [0, 0.1, 0.1]],
                     "material": "steel", "t_off": 0.02}],
        "sinks": [{"kind": "plane", "name": "below", "point": [0, 0, 0.095], "normal": [0, 0, 1]}],
        "sources": [{"particle_type": "bead", "rate": 3000, "min": [0.01, 0.01, 0.2], "max": [0.09, 0.09, 0.26], "t_end": 0.1, "seed": 2}],
        "fill": [{"kind": "random", "particle_type": "bead", "count": 200, "min": [0, 0, 0.1], "max": [0.1, 0.1, 0.16], "seed": 4}]
    }"#,
    )
    .unwrap()
}

/// Steps to `until`, with the sinks and then the sources applied every `monitor_every` steps.
pub fn run_with_flows(sim: &mut Simulation, until: u64) {
    let every = sim.world.monitor_every;
    while sim.step < until {
        sim.step().unwrap();
        if sim.step.is_multiple_of(every) {
            sim.apply_sinks().unwrap();
            sim.apply_sources().unwrap();
        }
    }
    sim.check_state().unwrap();
}
