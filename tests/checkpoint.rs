//! A run interrupted by a checkpoint and resumed gives the same bits as the run that was
//! never stopped, also after sinks removed and sources inserted particles; checkpoints of
//! another format version are refused.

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

/// 200 beads on a floor (a polygon that goes at 20 ms) over a plane sink, and a source
/// above pouring 3000 beads/s for 0.1 s: by 70 ms both the sink and the source have acted.
fn pour_and_drain() -> Scene {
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
fn run_with_flows(sim: &mut Simulation, until: u64) {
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

#[test]
fn resumed_run_after_removals_and_insertions_is_bitwise_identical() {
    flows_resume_on(DeviceChoice::Cpu);
    if blaze_dem::open_backend(DeviceChoice::Cuda).is_ok() {
        flows_resume_on(DeviceChoice::Cuda);
    } else {
        eprintln!("GPU part skipped: no GPU");
    }
}

fn flows_resume_on(device: DeviceChoice) {
    let scene = pour_and_drain();
    let mut a = sim_on(device, &scene);
    run_with_flows(&mut a, 2400);
    // Interrupted off a check (1410 is not a multiple of 50), written, read, resumed.
    let mut b = sim_on(device, &scene);
    run_with_flows(&mut b, 1410);
    assert!(!b.removed_ids.is_empty() && b.inserted_count() > 0, "{device:?}: the sink and the source must both have acted");
    assert_ne!(b.particle_count(), 200);
    let (removed, inserted, next_id) = (b.removed.clone(), b.inserted.clone(), b.next_id);
    let path = std::env::temp_dir().join(format!("blaze-ck-flows-{}-{device:?}.blz", std::process::id()));
    b.checkpoint(&scene, true, 2400).unwrap().write(&path).unwrap();
    drop(b);
    let ck = Checkpoint::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let mut c = Simulation::resume(&ck, blaze_dem::open_backend(device).unwrap()).unwrap();
    assert_eq!((&c.removed, &c.inserted, c.next_id), (&removed, &inserted, next_id));
    run_with_flows(&mut c, 2400);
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
