//! The CPU backend's loops run an AVX-512 build where the CPU has one and a baseline
//! build elsewhere (`backend::cpu::isa`): both must give the same bits, in every stage.
//! One test in its own binary: the choice is process-wide.

mod common;

use blaze_dem::backend::cpu::{isa, CpuBackend};
use blaze_dem::scene::Scene;
use blaze_dem::Backend;

fn same_bits_on_both_builds(scene: &Scene, steps: u64) {
    let run = |baseline: bool| {
        isa::force_baseline(baseline);
        let mut s = common::sim_on(scene, Backend::Cpu(CpuBackend::new()));
        s.run_steps(steps).unwrap();
        s
    };
    let mut base = run(true);
    assert_eq!(isa::name(), "baseline");
    let mut wide = run(false);
    common::assert_same_bits(&mut base, &mut wide, &scene.name);
    let touching: f64 = wide.state().unwrap().torque.iter().map(|t| f64::from(t[3])).sum();
    assert!(touching > 300.0, "{}: {touching} contacts, the test needs a pile", scene.name);
}

#[test]
fn avx512_and_baseline_builds_agree() {
    if isa::name() != "AVX-512" {
        eprintln!("this CPU has no AVX-512: only the baseline build can run here");
    }
    // Friction with history, rolling resistance, rebuilds; then the Hertz-Mindlin model
    // (its stiffness and damping vary with the overlap).
    let rolling =
        common::edited_scene("box_deposition_quick.json", |v| v["interactions"][0]["rolling_friction"] = 0.02.into());
    same_bits_on_both_builds(&rolling, 5000);
    let hertz = common::edited_scene("box_deposition_quick.json", |v| {
        for m in v["materials"].as_array_mut().unwrap() {
            m["youngs_modulus"] = 5e6.into();
            m["poisson_ratio"] = 0.3.into();
        }
        for i in v["interactions"].as_array_mut().unwrap() {
            i.as_object_mut().unwrap().remove("stiffness");
            i["model"] = "hertz_mindlin".into();
        }
    });
    same_bits_on_both_builds(&hertz, 5000);
}
