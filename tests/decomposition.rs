//! A decomposed run (K subdomains on CPU threads of one process, `blaze_dem::decomp`)
//! gives the single-domain run's bits: every particle's position, velocities, force,
//! torque, wall springs and its contact list (partners in slot order, with their springs),
//! compared by particle id after the run.
//!
//! Bitwise, not within a tolerance, because nothing that decides a particle's arithmetic
//! differs: the grid is the global one (the bounding box is reduced exactly), the order
//! inside each cell is the single domain's (carried by each particle's tag from rebuild to
//! rebuild), so each particle sums its contacts in the same order; rebuilds happen at the
//! same steps (the displacement maximum is reduced); ghosts hold their owners' bits. So
//! the scenes run long enough for the particles to migrate, the slabs to be rebalanced and
//! contacts with history to form, and a single differing bit fails the test.
//!
//! That the comparison can fail: with no halo (`halo_layers = 0`) the particles next to a
//! slab boundary miss their partners across it and the run differs; with a wider halo
//! than needed it does not (more ghosts, same bits).

mod common;

use std::collections::BTreeMap;

use blaze_dem::checkpoint::FullState;
use blaze_dem::decomp::{contacts_by_id, run_in_process, DecompOptions, DecomposedRun};
use blaze_dem::kernels::math::Real;
use blaze_dem::scene::Scene;
use blaze_dem::sim::{compare_states, Simulation};
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};

/// The quick box scene as a tall column (5 x 5 lattice layers, 0.25 m): 512 spheres with
/// friction and history fall through every slab boundary along z and pile up on the floor.
fn column() -> Scene {
    common::edited_scene("box_deposition_quick.json", |v| {
        v["fill"][0]["min"] = serde_json::json!([0.03, 0.03, 0.02]);
        v["fill"][0]["max"] = serde_json::json!([0.09, 0.09, 0.29]);
    })
}

fn world(s: &Scene) -> World {
    World::from_scene(s, &WorldOptions { allow_large_dt: true }).unwrap()
}

/// Per particle id: its rows of the per-particle arrays (wall springs included) as bits.
fn rows_by_id(s: &FullState) -> BTreeMap<u32, Vec<[u64; 4]>> {
    let n = s.id.len();
    (0..n)
        .map(|i| {
            let mut rows = Vec::new();
            for (a, v) in s.vec4.iter().enumerate() {
                let per = if FullState::VEC4_NAMES[a] == "wall_xi" { v.len() / n } else { 1 };
                rows.extend((0..per).map(|r| v[r * n + i].map(|c: Real| c.to_bits() as u64)));
            }
            (s.id[i], rows)
        })
        .collect()
}

/// Contact slots whose tangential spring is not zero: contacts with history.
fn loaded_springs(s: &FullState) -> usize {
    contacts_by_id(s, true).values().flatten().filter(|(_, _, x)| x[..3].iter().any(|&b| b != 0)).count()
}

/// The single-domain run: its state by id and its full state.
fn single(w: &World, steps: u64) -> (blaze_dem::world::HostState, FullState, u64) {
    let mut sim = Simulation::new(w.clone(), Backend::open(DeviceChoice::Cpu).unwrap()).unwrap();
    sim.stage_timing = false;
    sim.run_steps(steps).unwrap();
    let p = *sim.params();
    let full = sim.backend_mut().stages().save_state(&p).unwrap();
    (sim.state_relative().unwrap(), full, sim.rebuilds)
}

fn decomposed(w: &World, opts: &DecompOptions, steps: u64) -> DecomposedRun {
    let backends = (0..opts.domains).map(|_| Backend::open(DeviceChoice::Cpu).unwrap()).collect();
    run_in_process(w, opts, steps, backends).unwrap()
}

/// Whether the decomposed run has the single run's bits everywhere; the first difference.
fn same_bits(single: &(blaze_dem::world::HostState, FullState, u64), d: &DecomposedRun) -> Result<(), String> {
    let cmp = compare_states(&single.0, &d.state, 0);
    if !cmp.bitwise_equal {
        return Err(format!("states differ: {cmp:?}"));
    }
    let (a, b) = (rows_by_id(&single.1), rows_by_id(&d.full));
    if let Some(id) = a.keys().find(|id| a.get(id) != b.get(id)) {
        return Err(format!("particle {id}: its state arrays differ"));
    }
    let (a, b) = (contacts_by_id(&single.1, true), contacts_by_id(&d.full, false));
    if let Some(id) = a.keys().find(|id| a.get(id) != b.get(id)) {
        return Err(format!("particle {id}: its contact list differs: {:?} vs {:?}", a.get(id), b.get(id)));
    }
    Ok(())
}

#[test]
fn column_of_spheres_decomposed_in_2_and_3_slabs_has_the_single_domain_bits() {
    let w = world(&column());
    let steps = 3000;
    let t = std::time::Instant::now();
    let one = single(&w, steps);
    eprintln!("single domain: {steps} steps in {:.2} s, {} rebuilds", t.elapsed().as_secs_f64(), one.2);
    let springs = loaded_springs(&one.1);
    eprintln!("{springs} loaded springs");
    assert!(springs > 100, "the bed has formed contacts with history: {springs} loaded springs");
    for k in [2, 3] {
        let t = std::time::Instant::now();
        let d = decomposed(&w, &DecompOptions::new(k), steps);
        eprintln!("{k} slabs: {:.2} s, stats {:#?}", t.elapsed().as_secs_f64(), d.stats);
        same_bits(&one, &d).unwrap_or_else(|e| panic!("{k} slabs: {e}"));
        assert_eq!(d.stats[0].axis, 2, "a column is decomposed along z");
        assert!(d.stats.iter().all(|s| s.ghosts > 0), "every slab has ghosts");
        assert!(d.stats.iter().map(|s| s.migrated_in).sum::<u64>() > 0, "particles fell across slab boundaries");
        assert_eq!(d.stats[0].rebuilds, one.2, "rebuilt at the same steps");
    }
}

#[test]
fn uneven_slabs_are_rebalanced_and_particles_migrate_with_their_history() {
    let w = world(&column());
    let steps = 3000;
    let one = single(&w, steps);
    let mut opts = DecompOptions::new(3);
    // Nearly everything in the top slab at the start.
    opts.initial_cuts = Some(vec![0.1, 0.2]);
    let t = std::time::Instant::now();
    let d = decomposed(&w, &opts, steps);
    eprintln!("uneven 3 slabs: {:.2} s, stats {:#?}", t.elapsed().as_secs_f64(), d.stats);
    same_bits(&one, &d).unwrap();
    assert!(d.stats[0].boundary_moves > 0, "load balancing moved the boundaries");
    assert!(d.stats.iter().all(|s| s.boundary_moves == d.stats[0].boundary_moves), "every rank moved them together");
    let migrated: u64 = d.stats.iter().map(|s| s.migrated_in).sum();
    assert!(migrated > 100, "the rebalance moved particles between ranks: {migrated}");
    let owned: Vec<usize> = d.stats.iter().map(|s| s.owned).collect();
    let max = *owned.iter().max().unwrap() as f64;
    assert!(max <= 1.5 * 512.0 / 3.0, "counts balanced at the end: {owned:?}");
}

#[test]
fn no_halo_breaks_the_bits_and_a_wider_halo_keeps_them() {
    let w = world(&column());
    let steps = 3000;
    let one = single(&w, steps);
    let mut opts = DecompOptions::new(2);
    opts.halo_layers = 0;
    let backends = (0..2).map(|_| Backend::open(DeviceChoice::Cpu).unwrap()).collect();
    // Particles at the boundary miss their partners across it: they pass into each other
    // until the overlap guard stops the run, or the run ends with other bits.
    match run_in_process(&w, &opts, steps, backends) {
        Ok(d) => {
            assert!(d.stats.iter().all(|s| s.ghosts == 0));
            let e = same_bits(&one, &d).expect_err("without ghosts the particles at the boundary miss partners");
            eprintln!("no halo: {e}");
        }
        Err(e) => {
            assert!(e.to_string().contains("overlaps a neighbour"), "{e}");
            eprintln!("no halo: {e}");
        }
    }
    opts.halo_layers = 2;
    let d2 = decomposed(&w, &opts, steps);
    same_bits(&one, &d2).unwrap();
    let wide: usize = d2.stats.iter().map(|s| s.ghosts).sum();
    let d1 = decomposed(&w, &DecompOptions::new(2), steps);
    let narrow: usize = d1.stats.iter().map(|s| s.ghosts).sum();
    assert!(wide > narrow, "two layers hold more ghosts than one: {wide} vs {narrow}");
}

#[test]
fn ball_mill_with_drum_and_lifters_decomposed_has_the_single_domain_bits() {
    // Spheres among boundary objects (a turning drum, prism lifters attached to it): the
    // objects exist on every rank and are moved by time on each.
    let w = world(&common::scene_file("ball_mill.json"));
    let steps = 1500;
    let one = single(&w, steps);
    let mut opts = DecompOptions::new(3);
    opts.initial_cuts = Some(vec![0.3, 0.5]);
    let t = std::time::Instant::now();
    let d = decomposed(&w, &opts, steps);
    eprintln!("mill, 3 slabs: {:.2} s, stats {:#?}", t.elapsed().as_secs_f64(), d.stats);
    same_bits(&one, &d).unwrap();
    assert!(d.stats.iter().all(|s| s.owned > 0));
}

/// Cubes (random orientations) under spheres, thrown down a narrow box at 2 m/s, velocity
/// Verlet: orientations travel in the halo, and the second integration half runs before
/// the refresh.
fn cubes_and_spheres() -> Scene {
    common::scene(
        r#"{
        "name": "mixed_column", "gravity": [0, 0, -9.81], "dt": 1e-5, "duration": 0.05, "integrator": "velocity_verlet",
        "materials": [{"name": "grain", "density": 1250.0}, {"name": "steel", "density": 7800.0}],
        "particle_types": [
            {"name": "sphere", "shape": "sphere", "radius": 0.004, "material": "grain"},
            {"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": 0.00495, "material": "grain"}],
        "interactions": [
            {"materials": ["grain", "grain"], "stiffness": 3.2e5, "restitution": 0.4, "friction": 0.4},
            {"materials": ["grain", "steel"], "stiffness": 3.2e5, "restitution": 0.4, "friction": 0.4}],
        "walls": [{"kind": "box", "min": [0, 0, 0], "max": [0.06, 0.06, 0.3], "material": "steel"}],
        "fill": [
            {"kind": "lattice", "particle_type": "cube", "count": 99, "min": [0.008, 0.008, 0.008], "max": [0.052, 0.052, 0.14],
             "spacing": 0.012, "jitter": 0.05, "seed": 4, "random_orientation": true, "velocity": [0.0, 0.0, -2.0]},
            {"kind": "lattice", "particle_type": "sphere", "count": 99, "min": [0.008, 0.008, 0.15], "max": [0.052, 0.052, 0.29],
             "spacing": 0.012, "jitter": 0.0, "seed": 5, "velocity": [0.0, 0.0, -2.0]}]
    }"#,
    )
}

#[test]
fn cubes_and_spheres_with_velocity_verlet_decomposed_have_the_single_domain_bits() {
    let w = world(&cubes_and_spheres());
    let steps = 4000;
    let t = std::time::Instant::now();
    let one = single(&w, steps);
    let springs = loaded_springs(&one.1);
    eprintln!(
        "mixed column, one domain: {:.2} s, {} rebuilds, {springs} loaded springs",
        t.elapsed().as_secs_f64(),
        one.2
    );
    assert!(springs > 20, "the pile has formed contacts with history: {springs}");
    let t = std::time::Instant::now();
    let d = decomposed(&w, &DecompOptions::new(3), steps);
    eprintln!("mixed column, 3 slabs: {:.2} s, stats {:#?}", t.elapsed().as_secs_f64(), d.stats);
    same_bits(&one, &d).unwrap();
    assert_eq!(d.stats[0].axis, 2);
    assert!(d.stats.iter().map(|s| s.migrated_in).sum::<u64>() > 0 || d.stats[0].boundary_moves > 0);
}

/// The CUDA halo pack and unpack (`gather4`/`scatter4` over ghost indices) and the
/// re-partitioning through a GPU backend's state: three subdomains sharing GPU 0 against
/// the CPU's single domain (CPU and GPU give the same bits).
#[test]
#[ignore = "needs a GPU: scripts/gpu-check.sh runs it"]
fn on_a_gpu_three_subdomains_sharing_it_have_the_single_domain_bits() {
    if let Err(e) = Backend::open_gpu(0) {
        panic!("this test needs a GPU (without one it is ignored): {e}");
    }
    let w = world(&column());
    let steps = 3000;
    let one = single(&w, steps);
    let mut opts = DecompOptions::new(3);
    opts.initial_cuts = Some(vec![0.1, 0.2]);
    let backends = (0..3).map(|_| Backend::open_gpu(0).unwrap()).collect();
    let d = run_in_process(&w, &opts, steps, backends).unwrap();
    same_bits(&one, &d).unwrap();
    assert!(d.stats[0].boundary_moves > 0);
}

#[test]
fn bad_domain_counts_are_refused_with_the_flag_named() {
    let w = world(&column());
    let e = run_in_process(&w, &DecompOptions::new(0), 1, Vec::new()).err().unwrap().to_string();
    assert!(e.contains("--domains") && e.contains("1 to"), "{e}");
    let backends = vec![Backend::open(DeviceChoice::Cpu).unwrap()];
    let e = run_in_process(&w, &DecompOptions::new(2), 1, backends).err().unwrap().to_string();
    assert!(e.contains("--domains"), "{e}");
    let pour = world(&common::pour_and_drain());
    let backends = (0..2).map(|_| Backend::open(DeviceChoice::Cpu).unwrap()).collect();
    let e = run_in_process(&pour, &DecompOptions::new(2), 1, backends).err().unwrap().to_string();
    assert!(e.contains("sinks or sources"), "{e}");
}
