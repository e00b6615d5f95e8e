//! Batched stepping (`Simulation::advance` with `batching`: how a GPU runs many steps
//! between two status reads) gives the same bits as step by step. The kernels' stop logic
//! (`blaze_kernels::status`) is the same on the CPU, so it is tested here without a GPU:
//! rebuilds inside a batch, object loads of the last step, the second integration half of
//! velocity Verlet, timed steps between batches, and the overlap guard's message. Step by
//! step, the CPU runs each force stage with the next step's first half in one pass
//! (`Stages::force_post_pre`), while a batch runs the stages apart: so these tests also
//! check that the fused pass gives the same bits.

mod common;

use blaze_dem::scene::Scene;
use blaze_dem::sim::{compare_states, Simulation};

/// A CPU simulation, batched or not; `sample`: time every this many steps (0: no timing).
fn sim(s: &Scene, batching: bool, sample: u64) -> Simulation {
    let mut sim = common::cpu_sim(s);
    sim.batching = batching;
    sim.stage_timing = sample > 0;
    sim.stage_sample = sample.max(1);
    sim
}

/// Runs both ways in chunks of `chunk` steps and checks every chunk's bits.
fn same_bits(s: &Scene, chunks: u64, chunk: u64, sample: u64, loads: bool, min_rebuilds: u64) {
    let mut a = sim(s, false, sample);
    let mut b = sim(s, true, sample);
    for c in 0..chunks {
        for x in [&mut a, &mut b] {
            x.record_object_loads = loads;
            x.advance(chunk).unwrap();
        }
        let cmp = compare_states(&a.state().unwrap(), &b.state().unwrap(), a.step);
        assert!(cmp.bitwise_equal, "{} chunk {c}: {cmp:?}", s.name);
        assert_eq!(a.rebuilds, b.rebuilds, "{} chunk {c}: rebuilds", s.name);
        if loads {
            let (la, lb) = (a.object_loads().unwrap(), b.object_loads().unwrap());
            for (x, y) in la.iter().zip(&lb) {
                assert_eq!((x.force, x.torque), (y.force, y.torque), "{} chunk {c}: object loads", s.name);
            }
        }
    }
    a.check_state().unwrap();
    b.check_state().unwrap();
    assert_eq!(a.max_overlap_ratio.to_bits(), b.max_overlap_ratio.to_bits());
    assert!(a.rebuilds >= min_rebuilds, "{}: the test needs rebuilds inside batches ({})", s.name, a.rebuilds);
}

#[test]
fn falling_box_batched_equals_step_by_step() {
    let s = common::edited_scene("box_deposition_quick.json", |_| {});
    same_bits(&s, 6, 250, 0, false, 10);
    // Timed steps (every 7th) run alone between batches.
    same_bits(&s, 3, 200, 7, false, 5);
}

#[test]
fn velocity_verlet_batched_equals_step_by_step() {
    let s = common::edited_scene("box_deposition_quick.json", |v| v["integrator"] = "velocity_verlet".into());
    same_bits(&s, 4, 250, 0, false, 5);
}

#[test]
fn tipping_cubes_batched_equal_step_by_step() {
    // Cubes and spheres landing on rims (from about step 1000) and tipping: torques, turns
    // (`integrate::first_half`) and kicks of every integrator.
    for integrator in ["symplectic_euler", "velocity_verlet", "forward_euler"] {
        let s = common::edited_scene("cubes_on_rims.json", |v| v["integrator"] = integrator.into());
        same_bits(&s, 3, 800, 0, false, 0);
    }
}

#[test]
fn turning_mill_loads_batched_equal_step_by_step() {
    let s = common::scene_file("ball_mill.json");
    same_bits(&s, 4, 300, 0, true, 0);
}

#[test]
fn overlap_guard_stops_a_batch_at_the_same_step_with_the_same_message() {
    // Ten times the time step: the beads hit the floor far too hard.
    let s = common::edited_scene("box_deposition_quick.json", |v| v["dt"] = 2e-3.into());
    let err = |batching| sim(&s, batching, 0).run_steps(2000).map(|_| ()).unwrap_err().to_string();
    let (a, b) = (err(false), err(true));
    assert!(a.contains("overlaps"), "{a}");
    assert_eq!(a, b);
}
