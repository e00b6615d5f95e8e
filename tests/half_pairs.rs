//! The CPU evaluates each particle pair once and hands the partner the flipped result;
//! evaluating every pair from both partners (`CpuBackend::full_pairs`, what the GPU
//! runs) must give the same bits: state, forces, torques and contact history.

mod common;

use blaze_dem::backend::cpu::CpuBackend;
use blaze_dem::checkpoint::Checkpoint;
use blaze_dem::scene::Scene;
use blaze_dem::sim::Simulation;
use blaze_dem::Backend;

fn sim(scene: &Scene, cpu: CpuBackend) -> Simulation {
    common::sim_on(scene, Backend::Cpu(cpu))
}

fn half_stages(s: &mut Simulation) -> u64 {
    common::cpu_backend(s).half_stages()
}

/// Contacts now (pairs and walls), from the torque's w lane.
fn contacts(s: &mut Simulation) -> f64 {
    s.state().unwrap().torque.iter().map(|t| f64::from(t[3])).sum()
}

/// Runs `steps` both ways and compares; at the end at least `min_contacts` touch.
fn half_matches_full(scene: &Scene, steps: u64, min_contacts: f64) {
    let (mut half, mut full) = (sim(scene, CpuBackend::new()), sim(scene, CpuBackend::full_pairs()));
    half.run_steps(steps).unwrap();
    full.run_steps(steps).unwrap();
    common::assert_same_bits(&mut half, &mut full, &scene.name);
    assert_eq!(half_stages(&mut half), steps + 1, "every force stage should take the half evaluation");
    let c = contacts(&mut half);
    assert!(c >= min_contacts, "{}: {c} contacts, the test needs {min_contacts}", scene.name);
    assert!(half.rebuilds > 10, "{}: only {} rebuilds, the test should cover re-sorting", scene.name, half.rebuilds);
}

/// The quick box after its beads have landed and piled (0.25 s).
#[test]
fn frictional_box_with_history_and_rebuilds() {
    half_matches_full(&common::scene_file("box_deposition_quick.json"), 5000, 400.0);
}

#[test]
fn frictionless_box() {
    let s = common::edited_scene("box_deposition_quick.json", |v| {
        for i in v["interactions"].as_array_mut().unwrap() {
            i["friction"] = 0.0.into();
        }
    });
    half_matches_full(&s, 5000, 300.0);
}

#[test]
fn rolling_resistance() {
    let s =
        common::edited_scene("box_deposition_quick.json", |v| v["interactions"][0]["rolling_friction"] = 0.02.into());
    half_matches_full(&s, 5000, 400.0);
}

/// 8 mm beads landing on 16 mm ones (0.2 s).
#[test]
fn polydisperse_box() {
    half_matches_full(&common::scene_file("box_deposition_polydisperse.json"), 2000, 2000.0);
}

/// Cubes and spheres from interleaved lattices, thrown onto the floor under strong gravity:
/// a pile with lasting sphere-cube and cube-cube contacts. The pile is still forming until
/// about step 4,500 (70-100 contacts from step 2,000, depending on rounding: f32 and f64
/// differ); by step 6,000 about 200.
#[test]
fn spheres_and_cubes_in_contact() {
    let s = common::edited_scene("box_deposition_mixed.json", |v| {
        v["gravity"] = serde_json::json!([0.0, 0.0, -100.0]);
        v["walls"][0]["max"] = serde_json::json!([0.08, 0.08, 0.2]);
        let fill = v["fill"].as_array_mut().unwrap();
        for (f, lo) in fill.iter_mut().zip([0.0, 0.00625]) {
            f["count"] = 125.into();
            f["spacing"] = 0.0125.into();
            f["min"] = serde_json::json!([0.005 + lo, 0.005 + lo, 0.005 + lo]);
            f["max"] = serde_json::json!([0.075 + lo, 0.075 + lo, 0.075 + lo]);
            f["velocity"] = serde_json::json!([0.0, 0.0, -1.0]);
        }
    });
    half_matches_full(&s, 6000, 150.0);
}

/// Removals by a sink and insertions by a source (few contacts: this checks that the
/// lists and slot tables stay consistent as the particle count changes).
#[test]
fn with_sinks_and_sources() {
    let s = common::pour_and_drain();
    let (mut half, mut full) = (sim(&s, CpuBackend::new()), sim(&s, CpuBackend::full_pairs()));
    common::run_with_flows(&mut half, 1400);
    common::run_with_flows(&mut full, 1400);
    common::assert_same_bits(&mut half, &mut full, "pour and drain");
    assert_eq!(half_stages(&mut half), 1401);
    assert!(half.removed_mass() > 0.0 && half.inserted_count() > 0);
}

/// A half run checkpointed and resumed ends where a full run that never stopped does.
#[test]
fn resumed_half_run_matches_the_full_run() {
    let s = common::scene_file("box_deposition_quick.json");
    let mut full = sim(&s, CpuBackend::full_pairs());
    full.run_steps(5000).unwrap();
    let mut half = sim(&s, CpuBackend::new());
    half.run_steps(3500).unwrap();
    let path = std::env::temp_dir().join(format!("blaze-half-{}.blz", std::process::id()));
    half.checkpoint(&s, true, 5000).unwrap().write(&path).unwrap();
    let ck = Checkpoint::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let mut resumed = Simulation::resume(&ck, Backend::Cpu(CpuBackend::new())).unwrap();
    resumed.run_steps(1500).unwrap();
    common::assert_same_bits(&mut resumed, &mut full, "resumed");
    assert_eq!(half_stages(&mut resumed), 1500);
    assert!(contacts(&mut resumed) > 400.0);
}
