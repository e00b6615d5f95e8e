//! The force stage skips the planes a particle cannot reach before the next neighbour
//! build (`broad_phase::far_planes`); evaluating every plane every step
//! (`CpuBackend::every_plane`) must give the same bits, through impacts on the walls,
//! rebounds and resting contacts, for spheres and for polyhedra.

mod common;

use blaze_dem::backend::cpu::CpuBackend;
use blaze_dem::scene::Scene;
use blaze_dem::sim::Simulation;
use blaze_dem::Backend;

fn sim(scene: &Scene, cpu: CpuBackend) -> Simulation {
    common::sim_on(scene, Backend::Cpu(cpu))
}

fn skipped(s: &mut Simulation) -> u32 {
    common::cpu_backend(s).far_plane_pairs()
}

/// Runs `steps` in `chunks` both ways, comparing the bits after each chunk; the skipping
/// run must skip at least `min_skipped` plane-particle pairs at the end.
fn skipping_matches_every_plane(scene: &Scene, steps: u64, chunks: u64, min_skipped: u32) {
    let (mut skip, mut every) = (sim(scene, CpuBackend::new()), sim(scene, CpuBackend::every_plane()));
    for c in 0..chunks {
        skip.run_steps(steps / chunks).unwrap();
        every.run_steps(steps / chunks).unwrap();
        common::assert_same_bits(&mut skip, &mut every, &format!("{} after chunk {c}", scene.name));
    }
    assert_eq!(skipped(&mut every), 0, "the reference must evaluate every plane");
    let k = skipped(&mut skip);
    let n = skip.params().n * skip.params().n_planes;
    assert!(k >= min_skipped, "{}: {k} of {n} plane-particle pairs skipped, the test needs {min_skipped}", scene.name);
}

#[test]
fn spheres_falling_into_a_box_have_the_bits_of_every_plane_evaluated() {
    // 512 beads fall onto the floor of a six-plane box and bounce off it and the sides:
    // contacts with the walls are made and broken many times in 6000 steps.
    let scene = common::scene_file("box_deposition_quick.json");
    skipping_matches_every_plane(&scene, 6000, 3, 1000);
}

#[test]
fn cubes_and_spheres_in_a_box_have_the_bits_of_every_plane_evaluated() {
    let scene = common::scene_file("box_deposition_mixed.json");
    skipping_matches_every_plane(&scene, 600, 2, 5000);
}
