//! A run interrupted by a checkpoint and resumed gives the same bits as the run that was
//! never stopped, also after sinks removed and sources inserted particles; checkpoints of
//! another format version are refused.

mod common;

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
}

#[test]
#[ignore = "needs a GPU: scripts/gpu-check.sh runs it"]
fn on_a_gpu_resumed_run_is_bitwise_identical() {
    common::gpu();
    resume_on(DeviceChoice::Cuda);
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

#[test]
fn resumed_run_after_removals_and_insertions_is_bitwise_identical() {
    flows_resume_on(DeviceChoice::Cpu);
}

#[test]
#[ignore = "needs a GPU: scripts/gpu-check.sh runs it"]
fn on_a_gpu_resumed_run_after_removals_and_insertions_is_bitwise_identical() {
    common::gpu();
    flows_resume_on(DeviceChoice::Cuda);
}

fn flows_resume_on(device: DeviceChoice) {
    let scene = common::pour_and_drain();
    let mut a = sim_on(device, &scene);
    common::run_with_flows(&mut a, 2400);
    // Interrupted off a check (1410 is not a multiple of 50), written, read, resumed.
    let mut b = sim_on(device, &scene);
    common::run_with_flows(&mut b, 1410);
    assert!(
        !b.removed_ids.is_empty() && b.inserted_count() > 0,
        "{device:?}: the sink and the source must both have acted"
    );
    assert_ne!(b.particle_count(), 200);
    let (removed, inserted, next_id) = (b.removed.clone(), b.inserted.clone(), b.next_id);
    let path = std::env::temp_dir().join(format!("blaze-ck-flows-{}-{device:?}.blz", std::process::id()));
    b.checkpoint(&scene, true, 2400).unwrap().write(&path).unwrap();
    drop(b);
    let ck = Checkpoint::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let mut c = Simulation::resume(&ck, blaze_dem::open_backend(device).unwrap()).unwrap();
    assert_eq!((&c.removed, &c.inserted, c.next_id), (&removed, &inserted, next_id));
    common::run_with_flows(&mut c, 2400);
    let cmp = compare_states(&a.state().unwrap(), &c.state().unwrap(), 2400);
    assert!(cmp.bitwise_equal, "{device:?}: {cmp:?}");
    assert_eq!(a.state().unwrap().id, c.state().unwrap().id);
    assert_eq!(a.removed_ids, c.removed_ids);
    assert_eq!(a.removed, c.removed);
    assert_eq!(a.inserted, c.inserted);
    assert_eq!(a.next_id, c.next_id);
    assert_eq!(a.rebuilds, c.rebuilds);
    eprintln!(
        "{device:?}: resumed pour-and-drain bitwise equal ({} left, {} inserted, {} removed)",
        a.particle_count(),
        a.inserted_count(),
        a.removed_ids.len()
    );
}
