//! On a GPU small scenes compute the object forces in their own pass, a thread per
//! particle and object (`force::object_pass`), which the force stage then adds in object
//! order. That must give the bits of computing them in the force stage: state, forces,
//! history and the loads on the objects. The CPU runs the same functions both ways.

mod common;

use blaze_dem::backend::cpu::CpuBackend;
use blaze_dem::scene::Scene;
use blaze_dem::sim::Simulation;
use blaze_dem::Backend;

fn sim(scene: &Scene, cpu: CpuBackend) -> Simulation {
    common::sim_on(scene, Backend::Cpu(cpu))
}

/// `steps` both ways, the object loads of the last step recorded and compared; at least
/// `min_loaded` objects must carry load, so the test covers contacts.
fn pass_matches_inline(scene: &Scene, steps: u64, min_loaded: usize) {
    let (mut pass, mut inline) = (sim(scene, CpuBackend::with_object_pass()), sim(scene, CpuBackend::new()));
    for s in [&mut pass, &mut inline] {
        s.run_steps(steps - 1).unwrap();
        s.record_object_loads = true;
        s.run_steps(1).unwrap();
    }
    common::assert_same_bits(&mut pass, &mut inline, &scene.name);
    let (lp, li) = (pass.object_loads().unwrap(), inline.object_loads().unwrap());
    let bits = |l: &[blaze_dem::backend::ObjectLoad]| {
        l.iter().map(|x| (x.force.map(f64::to_bits), x.torque.map(f64::to_bits))).collect::<Vec<_>>()
    };
    assert_eq!(bits(&lp), bits(&li), "{}: object loads differ", scene.name);
    let touched = lp.iter().filter(|l| l.force.iter().any(|f| *f != 0.0)).count();
    assert!(touched >= min_loaded, "{}: {touched} objects carry load, the test needs {min_loaded}", scene.name);
}

/// Balls against the turning drum and its eight attached prism lifters.
#[test]
fn ball_mill() {
    pass_matches_inline(&common::scene_file("ball_mill.json"), 30000, 3);
}

/// Cubes against cylinder and cone rims and an attached box lifter (polyhedra).
#[test]
fn cubes_on_rims() {
    pass_matches_inline(&common::scene_file("cubes_on_rims.json"), 5000, 1);
}
