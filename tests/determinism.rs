//! The same scene gives the same bits: on every run, and whatever the thread count.

mod common;

use std::path::Path;

use blaze_dem::scene::Scene;

fn quick_state(threads: usize, steps: u64) -> blaze_dem::world::HostState {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::load(&root.join("scenes/box_deposition_quick.json")).unwrap();
        let mut sim = common::cpu_sim(&scene);
        sim.run_steps(steps).unwrap();
        sim.state().unwrap()
    })
}

#[test]
fn two_runs_are_bitwise_equal() {
    let a = quick_state(2, 3000);
    let b = quick_state(2, 3000);
    let c = quick_state(1, 3000);
    let cmp = blaze_dem::sim::compare_states(&a, &b, 3000);
    assert!(cmp.bitwise_equal, "{cmp:?}");
    let cmp = blaze_dem::sim::compare_states(&a, &c, 3000);
    assert!(cmp.bitwise_equal, "1 thread vs 2: {cmp:?}");
}
