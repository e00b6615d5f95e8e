//! Criterion benchmark of the polyhedron narrow phase as the force stage runs it on both
//! backends (the screen `poly_poly_apart`, then `contact_poly_poly`): the cost of one pair test against the shape's vertex count
//! (cube 8, icosahedron 12, dodecahedron 20, a 16-sided prism 32), for pairs that touch and
//! for pairs whose bounding spheres overlap but whose shapes do not (the separating-axis
//! test's early exit). Throughput beds mix these in proportions that depend on the shape,
//! so only per-pair costs compare across vertex counts.
//!
//! `settled_cubes` takes its pairs from a bed of 3,000 cubes after 400 steps (the settled
//! bed of the GPU benchmark, at a CPU size): resting face contacts between nearly aligned
//! cubes, and the many listed neighbours that do not touch.

use std::hint::black_box;
use std::time::Duration;

use blaze_dem::bench_scenes::polyhedron_bed;
use blaze_dem::scene::{random_rotation, unit_interval, SplitMix64};
use blaze_dem::sim::Simulation;
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};
use blaze_kernels::math::{Quat, Real, Vec3};
use blaze_kernels::narrow_phase::{contact_poly_poly, poly_poly_apart, Contact};
use blaze_kernels::params::PolyView;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

type Pair = (Vec3, Quat, Vec3, Quat);

/// 256 touching pairs and 256 pairs whose bounding spheres (radius `r`) overlap but whose
/// shapes are apart, centres 1 to 2 r apart in random directions, random orientations.
fn pairs(p: &PolyView, r: Real) -> (Vec<Pair>, Vec<Pair>) {
    // A fixed stream, so every run tests the same pairs.
    let mut rng = SplitMix64::new(7);
    let mut u = || unit_interval(&mut rng) as Real;
    let (mut touching, mut apart) = (Vec::new(), Vec::new());
    for k in 0.. {
        if touching.len() >= 256 && apart.len() >= 256 {
            break;
        }
        let d = Vec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0);
        if d.length_squared() < 1e-6 {
            continue;
        }
        let xb = d * ((1.0 + u()) * r / d.length());
        let q = |j: u64| Quat::from4(random_rotation(11, 2 * k + j).map(|c| c as Real));
        let pair = (Vec3::ZERO, q(0), xb, q(1));
        let bucket =
            if contact_poly_poly(pair.0, pair.1, p, pair.2, pair.3, p).is_some() { &mut touching } else { &mut apart };
        if bucket.len() < 256 {
            bucket.push(pair);
        }
    }
    (touching, apart)
}

/// What the force stage runs on a listed pair of two polyhedra of shape `p` (past the
/// bounding spheres): the screen, then the full test on what it lets through.
fn screened(p: &PolyView, &(xa, qa, xb, qb): &Pair) -> Option<Contact> {
    if poly_poly_apart(xa, qa, p, xb, qb, p) {
        return None;
    }
    contact_poly_poly(xa, qa, p, xb, qb, p)
}

fn narrow_phase(c: &mut Criterion) {
    let mut g = c.benchmark_group("contact_poly_poly");
    g.sample_size(20).measurement_time(Duration::from_secs(2));
    for shape in ["cube", "icosahedron", "dodecahedron", "prism:16:1:1"] {
        let scene = polyhedron_bed(1, 0.5, shape).expect("built-in shape");
        let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: true }).expect("world");
        let view = world.geometry.poly(0);
        let r = world.geometry.ptype(0).radius;
        let (touching, apart) = pairs(&view, r);
        let verts = view.verts.len();
        for (kind, set) in [("touching", &touching), ("apart", &apart)] {
            g.throughput(Throughput::Elements(set.len() as u64));
            g.bench_with_input(
                BenchmarkId::new(kind, format!("{verts}_vertices_{}", shape.split(':').next().unwrap_or(shape))),
                set,
                |b, set| {
                    b.iter(|| {
                        for pair in set.iter() {
                            black_box(screened(&view, pair));
                        }
                    })
                },
            );
        }
    }
    g.finish();
}

/// Touching and apart pairs (bounding spheres overlapping) of a settled cube bed.
fn settled_pairs() -> (World, Vec<Pair>, Vec<Pair>) {
    let scene = polyhedron_bed(3000, 0.5, "cube").expect("built-in shape");
    let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: true }).expect("world");
    let mut sim = Simulation::new(world.clone(), Backend::open(DeviceChoice::Cpu).expect("cpu")).expect("simulation");
    sim.run_steps(400).expect("settling");
    let st = sim.state().expect("state");
    let (view, r) = (world.geometry.poly(0), world.geometry.ptype(0).radius);
    let (mut touching, mut apart) = (Vec::new(), Vec::new());
    for i in 0..st.len() {
        for j in i + 1..st.len() {
            let (xa, xb) = (Vec3::from4(st.pos[i]), Vec3::from4(st.pos[j]));
            if (xa - xb).length_squared() < 4.0 * r * r {
                let pair = (xa, Quat::from4(st.orient[i]), xb, Quat::from4(st.orient[j]));
                let bucket = if contact_poly_poly(pair.0, pair.1, &view, pair.2, pair.3, &view).is_some() {
                    &mut touching
                } else {
                    &mut apart
                };
                bucket.push(pair);
            }
        }
    }
    (world, touching, apart)
}

fn settled_cubes(c: &mut Criterion) {
    let (world, touching, apart) = settled_pairs();
    let view = world.geometry.poly(0);
    let mut g = c.benchmark_group("contact_poly_poly_settled_cubes");
    g.sample_size(20).measurement_time(Duration::from_secs(2));
    for (kind, set) in [("touching", &touching), ("apart", &apart)] {
        g.throughput(Throughput::Elements(set.len() as u64));
        g.bench_with_input(BenchmarkId::new(kind, set.len()), set, |b, set| {
            b.iter(|| {
                for pair in set.iter() {
                    black_box(screened(&view, pair));
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, narrow_phase, settled_cubes);
criterion_main!(benches);
