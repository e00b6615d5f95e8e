//! CPU/GPU parity: the same scene on both backends. Runs when a GPU is present and says
//! it was skipped otherwise. The goal is bitwise equality; the tolerance below is what the
//! test enforces meanwhile (1e-5 m after 1000 steps of the quick box).

use std::path::Path;

use blaze_dem::scene::Scene;
use blaze_dem::{DeviceChoice, World, WorldOptions};

#[test]
fn cpu_and_gpu_agree_on_the_quick_box() {
    let gpu = match blaze_dem::open_backend(DeviceChoice::Cuda) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("skipped: no GPU ({e})");
            return;
        }
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::load(&root.join("scenes/box_deposition_quick.json")).unwrap();
    let world = World::from_scene(&scene, &WorldOptions::default()).unwrap();
    let cpu = blaze_dem::open_backend(DeviceChoice::Cpu).unwrap();
    let c = blaze_dem::sim::compare_backends(&world, cpu, gpu, 1000).unwrap();
    eprintln!("parity after 1000 steps: {c:?}");
    assert!(c.max_position_diff < 1e-5, "{c:?}");
}
