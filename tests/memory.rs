//! The memory model (`sim::bytes_per_particle`, `backend::ArraySizes`) against what a
//! backend really allocates, and the capacity target of issue 6: 150 million spheres of
//! the settled bed in one 80 GB card.

mod common;

use blaze_dem::backend::cpu::CpuBackend;
use blaze_dem::backend::ArraySizes;
use blaze_dem::bench_scenes::{polyhedron_bed, settled_bed, settled_bed_with_friction};
use blaze_dem::kernels::broad_phase::{CPU_SORT, GPU_SORT};
use blaze_dem::kernels::math::Real;
use blaze_dem::scene::Scene;
use blaze_dem::sim::{bytes_per_particle, Grid, Simulation};
use blaze_dem::{Backend, World, WorldOptions};

fn run(scene: &Scene, steps: u64) -> Simulation {
    let world = World::from_scene(scene, &WorldOptions { allow_large_dt: true }).unwrap();
    let mut sim = Simulation::new(world, Backend::Cpu(CpuBackend::new())).unwrap();
    sim.run_steps(steps).unwrap();
    sim
}

fn allocated(sim: &mut Simulation) -> usize {
    common::cpu_backend(sim).array_bytes()
}

#[test]
fn model_is_what_the_cpu_backend_allocates() {
    let scenes = [
        ("settled bed", settled_bed(3000)),
        ("frictionless bed", settled_bed_with_friction(3000, 0.0)),
        ("cube bed", polyhedron_bed(300, 0.4, "cube").unwrap()),
        ("ball mill (objects)", common::scene_file("ball_mill.json")),
        ("silo (objects, sink)", common::scene_file("silo_90.json")),
    ];
    for (what, scene) in scenes {
        let mut sim = run(&scene, 200);
        let p = *sim.params();
        assert_eq!(allocated(&mut sim), ArraySizes::new(&p, CPU_SORT).bytes(), "{what}");
        assert!(p.slots > 0, "{what}: the first build sized the lists");
    }
}

#[test]
fn settled_bed_lists_are_sized_from_their_need() {
    // Six lattice neighbours within the cut-off: 25% more, rounded down, is seven slots.
    let sim = run(&settled_bed(4096), 50);
    assert_eq!(sim.params().slots, 7);
}

/// Bytes per particle of the settled bed (friction coefficient `mu`) at 1.5e8 spheres:
/// 532 x 532 lattice columns of 530 layers at 8 mm (`bench_scenes::lattice_bed`), with
/// the slots of a small bed and the grid a rebuild would lay over the big one.
fn bed_of_150_million(mu: f64) -> usize {
    let sim = run(&settled_bed_with_friction(4096, mu), 50);
    let n: u32 = 150_000_000;
    let (side, layers) = (532.0, 530.0);
    let (r, d) = (0.004 as Real, 0.008 as Real);
    let lo = [r; 3];
    let hi = [r + (side - 1.0) * d, r + (side - 1.0) * d, r + (layers - 1.0) * d];
    assert!(side * side * layers >= n as Real);
    let grid = Grid::cover(lo, hi, sim.world.cell_size(), n as usize);
    let mut p = *sim.params();
    p.n = n;
    p.slot_stride = n;
    p.n_cells = grid.dims.iter().product();
    bytes_per_particle(&p, GPU_SORT)
}

#[test]
#[cfg_attr(feature = "f64", ignore = "the target is for the f32 build (f64: 964 bytes per particle)")]
fn settled_bed_of_150_million_spheres_fits_in_80_gb() {
    // An H100 80 GB card leaves about 78 GiB to the arrays.
    let card = 78.0 * 1024f64.powi(3);
    for (mu, most) in [(0.4, 520), (0.0, 410)] {
        let per = bed_of_150_million(mu);
        let total = per as f64 * 1.5e8;
        assert!(per <= most, "mu {mu}: {per} bytes per particle");
        assert!(total <= card, "mu {mu}: {total:.3e} bytes");
        eprintln!(
            "settled bed, mu {mu}: {per} B/particle, 1.5e8 spheres in {:.1} GiB, at most {:.3e} in 78 GiB",
            total / 1024f64.powi(3),
            card / per as f64
        );
    }
}
