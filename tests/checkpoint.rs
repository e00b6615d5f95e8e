//! A run interrupted by a checkpoint and resumed gives the same bits as the run that was
//! never stopped; checkpoints of another format version are refused.

use std::path::Path;

use blaze_dem::checkpoint::Checkpoint;
use blaze_dem::scene::Scene;
use blaze_dem::sim::{compare_states, Simulation};
use blaze_dem::DeviceChoice;

fn quick() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/box_deposition_quick.json")).unwrap()
}

fn sim_on(device: DeviceChoice, scene: &Scene) -> Simulation {
    let world = blaze_dem::World::from_scene(scene, &blaze_dem::WorldOptions::default()).unwrap();
    Simulation::new(world, blaze_dem::open_backend(device).unwrap()).unwrap()
}

#[test]
fn resumed_run_is_bitwise_identical() {
    resume_on(DeviceChoice::Cpu);
    if blaze_dem::open_backend(DeviceChoice::Cuda).is_ok() {
        resume_on(DeviceChoice::Cuda);
    } else {
        eprintln!("GPU part skipped: no GPU");
    }
}

fn resume_on(device: DeviceChoice) {
    let scene = quick();
    // Uninterrupted: 2400 steps (the bed falls, lists are rebuilt many times).
    let mut a = sim_on(device, &scene);
    a.run_steps(2400).unwrap();
    // Interrupted at 1100, written to disk, read back, resumed on a fresh backend.
    let mut b = sim_on(device, &scene);
    b.run_steps(1100).unwrap();
    let path = std::env::temp_dir().join(format!("blaze-ck-{}-{device:?}.blz", std::process::id()));
    b.checkpoint(&scene, true, 2400).unwrap().write(&path).unwrap();
    drop(b);
    let ck = Checkpoint::read(&path).unwrap();
    assert_eq!(ck.header.step, 1100);
    let mut c = Simulation::resume(&ck, blaze_dem::open_backend(device).unwrap()).unwrap();
    c.run_steps(1300).unwrap();
    let cmp = compare_states(&a.state().unwrap(), &c.state().unwrap(), 2400);
    assert!(cmp.bitwise_equal, "{device:?}: {cmp:?}");
    eprintln!("{device:?}: resumed run bitwise equal to the uninterrupted one");
    assert_eq!(a.rebuilds, c.rebuilds);
    // Refuse another format version, clearly.
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[8] = bytes[8].wrapping_add(1);
    std::fs::write(&path, &bytes).unwrap();
    let err = Checkpoint::read(&path).unwrap_err().to_string();
    assert!(err.contains("checkpoint format version") && err.contains("this blaze reads version"), "{err}");
    std::fs::write(&path, b"not a checkpoint").unwrap();
    assert!(Checkpoint::read(&path).unwrap_err().to_string().contains("not a valid blaze checkpoint"));
    let _ = std::fs::remove_file(&path);
}
