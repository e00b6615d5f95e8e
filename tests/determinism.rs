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

/// The quick box moved 1 km along x and up 250 m: positions live relative to a device
/// origin, so the far copy runs on the same f32 numbers as the original.
#[test]
fn translated_scene_runs_the_same() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenes/box_deposition_quick.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let shift = [1000.0, 0.0, 250.0];
    let add = |a: &mut serde_json::Value| {
        for d in 0..3 {
            a[d] = serde_json::json!(a[d].as_f64().unwrap() + shift[d]);
        }
    };
    add(&mut v["walls"][0]["min"]);
    add(&mut v["walls"][0]["max"]);
    add(&mut v["fill"][0]["min"]);
    add(&mut v["fill"][0]["max"]);
    let far = Scene::from_json_str(&v.to_string()).unwrap();
    let near = Scene::load(&root.join("scenes/box_deposition_quick.json")).unwrap();
    let (mut a, mut b) = (common::cpu_sim(&near), common::cpu_sim(&far));
    assert_eq!(a.world.origin, [0.0; 3]);
    assert!(b.world.origin[0] > 900.0, "origin {:?}", b.world.origin);
    a.run_steps(2000).unwrap();
    b.run_steps(2000).unwrap();
    let (sa, sb) = (a.state_relative().unwrap(), b.state_relative().unwrap());
    // Same relative coordinates up to the lattice's f64 rounding of the shifted region:
    // 1e-6 m after 2000 steps of falling and colliding (an 8 mm bead overlaps ~1e-4 m).
    let mut worst = 0.0f64;
    for k in 0..sa.len() {
        for d in 0..3 {
            let shift_rel = (b.world.origin[d] - a.world.origin[d]) - shift[d];
            worst = worst.max((sb.pos[k][d] as f64 - sa.pos[k][d] as f64 + shift_rel).abs());
        }
    }
    assert!(worst < 1e-6, "max position difference {worst} m");
}
