//! CPU/GPU parity: the same scene on both backends, bit for bit (the GPU runs its steps in
//! batches, the CPU one by one). Needs a GPU: ignored without one, run by
//! `scripts/gpu-check.sh`.

mod common;

use std::path::Path;

use blaze_dem::scene::Scene;
use blaze_dem::{DeviceChoice, World, WorldOptions};

fn parity(scene: &str, steps: u64) {
    let gpu = common::gpu();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::load(&root.join("scenes").join(scene)).unwrap();
    let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: true }).unwrap();
    let cpu = blaze_dem::open_backend(DeviceChoice::Cpu).unwrap();
    let c = blaze_dem::sim::compare_backends(&world, cpu, gpu, steps).unwrap();
    eprintln!("parity of {} after {steps} steps: {c:?}", scene.name);
    assert!(c.bitwise_equal, "{c:?}");
}

#[test]
#[ignore = "needs a GPU: scripts/gpu-check.sh runs it"]
fn cpu_and_gpu_agree_on_the_quick_box() {
    parity("box_deposition_quick.json", 1000);
}

#[test]
#[ignore = "needs a GPU: scripts/gpu-check.sh runs it"]
fn cpu_and_gpu_agree_on_spheres_and_cubes() {
    parity("box_deposition_mixed.json", 300);
}
