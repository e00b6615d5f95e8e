//! Criterion benchmark of the polyhedron narrow phase (`contact_poly_poly`, the same
//! function the GPU runs): the cost of one pair test against the shape's vertex count
//! (cube 8, icosahedron 12, dodecahedron 20, a 16-sided prism 32), for pairs that touch and
//! for pairs whose bounding spheres overlap but whose shapes do not (the separating-axis
//! test's early exit). Throughput beds mix these in proportions that depend on the shape,
//! so only per-pair costs compare across vertex counts.

use std::hint::black_box;
use std::time::Duration;

use blaze_dem::bench_scenes::polyhedron_bed;
use blaze_dem::{World, WorldOptions};
use blaze_kernels::math::{Quat, Real, Vec3};
use blaze_kernels::narrow_phase::contact_poly_poly;
use blaze_kernels::params::PolyView;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

type Pair = (Vec3, Quat, Vec3, Quat);

/// A fixed stream of pseudo-random numbers in [0, 1) (SplitMix64), so every run tests the
/// same pairs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> Real {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as Real / (1u64 << 53) as Real
    }

    fn quat(&mut self) -> Quat {
        let mut v = || 2.0 * self.next() - 1.0;
        Quat { w: v(), x: v(), y: v(), z: v() }.normalized()
    }
}

/// 256 touching pairs and 256 pairs whose bounding spheres (radius `r`) overlap but whose
/// shapes are apart, centres 1 to 2 r apart in random directions, random orientations.
fn pairs(p: &PolyView, r: Real) -> (Vec<Pair>, Vec<Pair>) {
    let mut rng = Rng(7);
    let (mut touching, mut apart) = (Vec::new(), Vec::new());
    while touching.len() < 256 || apart.len() < 256 {
        let d = Vec3::new(2.0 * rng.next() - 1.0, 2.0 * rng.next() - 1.0, 2.0 * rng.next() - 1.0);
        if d.length_squared() < 1e-6 {
            continue;
        }
        let xb = d * ((1.0 + rng.next()) * r / d.length());
        let pair = (Vec3::ZERO, rng.quat(), xb, rng.quat());
        let bucket = if contact_poly_poly(pair.0, pair.1, p, pair.2, pair.3, p).is_some() { &mut touching } else { &mut apart };
        if bucket.len() < 256 {
            bucket.push(pair);
        }
    }
    (touching, apart)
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
            g.bench_with_input(BenchmarkId::new(kind, format!("{verts}_vertices_{}", shape.split(':').next().unwrap_or(shape))), set, |b, set| {
                b.iter(|| {
                    for &(xa, qa, xb, qb) in set.iter() {
                        black_box(contact_poly_poly(xa, qa, &view, xb, qb, &view));
                    }
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, narrow_phase);
criterion_main!(benches);
