//! Criterion benchmarks of the CPU backend: whole steps of a settled bed at several sizes,
//! and each pipeline stage on its own.

use std::time::{Duration, Instant};

use blaze_dem::backend::Stages;
use blaze_dem::bench_scenes::settled_bed;
use blaze_dem::sim::Simulation;
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn settled(n: usize) -> Simulation {
    let world = World::from_scene(&settled_bed(n), &WorldOptions { allow_large_dt: true }).unwrap();
    let mut sim = Simulation::new(world, Backend::open(DeviceChoice::Cpu).unwrap()).unwrap();
    sim.stage_timing = false;
    sim.run_steps(100).unwrap();
    sim
}

fn steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("cpu_step");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    for n in [1_000usize, 8_000, 32_768] {
        let mut sim = settled(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| b.iter(|| sim.step().unwrap()));
    }
    g.finish();
}

fn stages(c: &mut Criterion) {
    let n = 32_768;
    let mut sim = settled(n);
    let p = *sim.params();
    let mut g = c.benchmark_group("cpu_stage");
    g.sample_size(10).measurement_time(Duration::from_secs(3)).throughput(Throughput::Elements(n as u64));
    let mut stage = |name: &str, f: &dyn Fn(&mut dyn Stages)| {
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    f(sim.backend_mut().stages());
                }
                t.elapsed()
            })
        });
    };
    stage("integrate", &|s| s.integrate_pre(&p).unwrap());
    stage("force", &|s| s.force(&p).unwrap());
    stage("broad_phase", &|s| {
        s.bbox(&p).unwrap();
        s.sort_and_list(&p).unwrap();
    });
    g.finish();
}

criterion_group!(benches, steps, stages);
criterion_main!(benches);
