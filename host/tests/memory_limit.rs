//! Limits checked before the work they bound (issue 28): a world whose arrays do not fit
//! the backend's memory is refused before they are allocated, saying how much it needs
//! and how much there is; a polyhedron with too many vertices is refused before its hull
//! is built. One test per binary: it sets the process's memory cap.

use std::time::Instant;

use blaze_host::backend::ArraySizes;
use blaze_host::limits::{MEMORY_ENV, MIN_MODEL_SLOTS};
use blaze_host::scene::Scene;
use blaze_host::scene::SCENE_BYTES_PER_PARTICLE;
use blaze_host::{Backend, DeviceChoice, Simulation, World, WorldOptions};

fn quick() -> String {
    std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/box_deposition_quick.json"),
    )
    .unwrap()
}

#[test]
fn limits_are_checked_before_the_work() {
    // A 100000-sided prism: 200000 vertices, refused at once.
    let mut v: serde_json::Value = serde_json::from_str(&quick()).unwrap();
    v["particle_types"][0]["shape"] = "polyhedron".into();
    v["particle_types"][0]["polyhedron"] = "prism:100000:1:1".into();
    let t = Instant::now();
    let e = Scene::from_json_str(&v.to_string()).unwrap_err().to_string();
    assert!(t.elapsed().as_secs_f64() < 0.5, "took {:?}", t.elapsed());
    assert!(
        e.contains("particle_types[0].polyhedron") && e.contains("200000 vertices; a particle type may have at most"),
        "{e}"
    );

    // Memory: the scene (512 particles) fits the cap, the CPU backend's arrays do not.
    let scene = Scene::from_json_str(&quick()).unwrap();
    let world = World::from_scene(&scene, &WorldOptions::default()).unwrap();
    let mut p = world.params;
    p.n = 512;
    p.slots = MIN_MODEL_SLOTS;
    let backend = Backend::open(DeviceChoice::Cpu).unwrap();
    let arrays = ArraySizes::new(&p, blaze_kernels::broad_phase::CPU_SORT).bytes() as u64;
    let scene_bytes = 512 * SCENE_BYTES_PER_PARTICLE;
    assert!(arrays > scene_bytes + 1024, "the test needs arrays ({arrays} B) larger than the scene ({scene_bytes} B)");
    // The only test of this binary: nothing else reads the environment meanwhile.
    std::env::set_var(MEMORY_ENV, (scene_bytes + 512).to_string());
    let scene = Scene::from_json_str(&quick()).expect("the scene itself fits");
    let world = World::from_scene(&scene, &WorldOptions::default()).unwrap();
    let e = Simulation::new(world, backend).err().expect("arrays over the cap are refused").to_string();
    assert!(
        e.contains("holding the arrays of 512 particles needs about")
            && e.contains("the host has")
            && e.contains("available"),
        "{e}"
    );
    // The scene check: more particles than the cap holds.
    std::env::set_var(MEMORY_ENV, "100k");
    let e = Scene::from_json_str(&quick()).unwrap_err().to_string();
    assert!(
        e.contains("fill: loading 512 particles needs about") && e.contains("the host has 0.1 MiB available"),
        "{e}"
    );
    std::env::set_var(MEMORY_ENV, "lots");
    let e = Scene::from_json_str(&quick()).unwrap_err().to_string();
    assert!(e.contains("BLAZE_MEMORY_AVAILABLE=\"lots\": expected a number of bytes"), "{e}");
    std::env::remove_var(MEMORY_ENV);
}
