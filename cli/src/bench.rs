//! `blaze bench`: throughput of settled frictional beds (particle-steps per second); the
//! bed is [`settled_bed`].

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use blaze_dem::bench_scenes::{polyhedron_bed, settled_bed_with_friction};
use blaze_dem::kernels::params::flags;
use blaze_dem::sim::Simulation;
use blaze_dem::traffic::{self, ListStats, StageBytes};
use blaze_dem::{DeviceChoice, World, WorldOptions};
use clap::Args;
use serde::Serialize;

/// `blaze bench [throughput] ...` or `blaze bench accuracy ...`.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchCommand {
    #[command(subcommand)]
    sub: Option<BenchSub>,
    /// Without a subcommand: the throughput benchmark.
    #[command(flatten)]
    throughput: BenchArgs,
}

#[derive(clap::Subcommand)]
enum BenchSub {
    /// Particle-steps/s of settled beds (the default).
    Throughput(BenchArgs),
    /// Error against run time over dt (t_c/5 to t_c/500) and integrator, on impacts with
    /// exact answers and a settling bed against a fine-dt reference: DIR/accuracy.csv,
    /// orders.json, bed_reference.json, work_precision_CASE.png, convergence_CASE.png.
    /// Run the f64 build (scripts/blaze-f64) into the same DIR to add f64 (both orders
    /// work; scripts/accuracy.sh does both).
    Accuracy {
        /// auto, cpu or cuda.
        #[arg(long, default_value = "auto")]
        device: DeviceChoice,
        /// Output directory.
        #[arg(long, default_value = "accuracy")]
        out: PathBuf,
    },
    /// Write the PTX the CUDA backend loads (its register caps applied) to FILE: ptxas
    /// reports each kernel's registers and spills from it without a GPU
    /// (scripts/kernel-report.sh).
    Kernels {
        /// Output file.
        #[arg(long, default_value = "kernels.ptx")]
        out: PathBuf,
        /// Cap this PTX (another build's kernels) instead of the kernels of this blaze.
        #[arg(long, value_name = "FILE")]
        ptx: Option<PathBuf>,
    },
}

#[cfg(feature = "cuda")]
fn write_kernels(out: &std::path::Path, ptx: Option<&std::path::Path>) -> anyhow::Result<()> {
    let text = match ptx {
        Some(p) => blaze_dem::backend::cuda::with_register_caps(
            &std::fs::read_to_string(p).with_context(|| format!("--ptx: reading {}", p.display()))?,
        )?,
        None => blaze_dem::backend::cuda::loaded_ptx()?,
    };
    std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
    println!("{}: the PTX the CUDA backend loads", out.display());
    Ok(())
}

#[cfg(not(feature = "cuda"))]
fn write_kernels(_: &std::path::Path, _: Option<&std::path::Path>) -> anyhow::Result<()> {
    anyhow::bail!("this blaze was built without the `cuda` feature: it holds no kernels")
}

pub fn dispatch(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd.sub {
        None => run(cmd.throughput),
        Some(BenchSub::Throughput(a)) => run(a),
        Some(BenchSub::Kernels { out, ptx }) => write_kernels(&out, ptx.as_deref()),
        Some(BenchSub::Accuracy { device, out }) => {
            let sweep = blaze_dem::accuracy::run_accuracy(device, &blaze_dem::accuracy::Bed::FULL)?;
            let merged = blaze_dem::accuracy::write_accuracy(&out, &sweep)?;
            let (rows, orders, b) = (&merged.rows, &merged.orders, &merged.bed_reference);
            let m = &b.measure;
            println!(
                "bed reference (velocity Verlet, {}, dt = t_c/{}, {:.1} s): at {} t_c centre of mass {:.6e} m, kinetic energy {:.4e} J; \
                 at {} t_c centre of mass {:.6e} m, kinetic energy {:.3e} J ({:.2e} of the {:.4e} J released)",
                b.precision, b.bed.reference, b.wall_time_s, b.bed.compare_at, m.com_height, m.kinetic_energy, b.bed.duration, m.final_com_height,
                m.final_kinetic_energy, m.final_kinetic_energy / m.released, m.released
            );
            println!(
                "bed divergence floor ({} runs, spheres shifted 1 um, ...): centre of mass {:.2e}, kinetic energy {:.2e}, final centre of mass {:.2e}",
                b.bed.floor_runs, b.floor_com_height, b.floor_kinetic_energy, b.floor_final_com_height
            );
            println!(
                "{:<34} {:<18} {:>4} {:>10} {:>12} {:>10}",
                "case", "integrator", "prec", "t_c/dt", "error", "wall_s"
            );
            for r in rows {
                println!(
                    "{:<34} {:<18} {:>4} {:>10} {:>12.3e} {:>10.3e}",
                    r.case, r.integrator, r.precision, r.steps_per_contact, r.error, r.wall_time_s
                );
            }
            println!("observed order of convergence (t_c/5 to t_c/50):");
            for o in orders {
                println!("  {:<34} {:<18} {} {:.2}", o.case, o.integrator, o.precision, o.order);
            }
            println!("wrote {}", out.display());
            Ok(())
        }
    }
}

#[derive(Args)]
pub struct BenchArgs {
    /// auto, cpu or cuda.
    #[arg(long, default_value = "auto")]
    device: DeviceChoice,
    /// Bed sizes (number of spheres), comma separated; 1e5 style accepted.
    #[arg(long, value_delimiter = ',', default_value = "1e5,1e6,4e6")]
    sizes: Vec<String>,
    /// Steps per timed repeat.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Timed repeats (the median is reported).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    repeats: u64,
    /// Untimed steps before timing (the bed settles into contact).
    #[arg(long, default_value_t = 200)]
    warmup: u64,
    /// A frictionless bed (no tangential history, no rotation).
    #[arg(long)]
    frictionless: bool,
    /// Particle shape: sphere, or a polyhedron name as `blaze shape` takes (cube,
    /// dodecahedron, tetrahedron, octahedron, icosahedron, box:AxBxC, prism:N:R:H).
    #[arg(long, default_value = "sphere")]
    shape: String,
    /// Run the general kernels (friction and rotation stages on) even where the scene
    /// does not need them, to measure what the specialised kernels save.
    #[arg(long)]
    general_kernels: bool,
    /// Write the results as JSON here.
    #[arg(long, default_value = "bench.json")]
    out: PathBuf,
}

#[derive(Serialize)]
struct BenchResult {
    particles: usize,
    shape: String,
    frictionless: bool,
    general_kernels: bool,
    device: String,
    backend: String,
    precision: &'static str,
    steps_per_repeat: u64,
    repeats: Vec<f64>,
    median_s: f64,
    /// From the median repeat.
    particle_steps_per_s: f64,
    /// From all timed steps together: the steady rate, rebuilds included in proportion.
    mean_particle_steps_per_s: f64,
    /// Particles touching at least one neighbour or wall at the end.
    fraction_in_contact: f64,
    neighbour_slots: u32,
    bytes_per_particle: usize,
    rebuilds_during_timing: u64,
    /// Rebuilds in each timed repeat (a repeat with one costs `rebuild_s` more).
    rebuilds_per_repeat: Vec<u64>,
    /// Median wall time of a neighbour-list rebuild, synchronised (five forced rebuilds).
    rebuild_s: f64,
    stage_fraction: serde_json::Value,
    /// Seconds per step of each stage, from the same synchronised run.
    stage_s_per_step: serde_json::Value,
    /// Mean listed neighbours, touching pairs and touching planes per particle at the end.
    contacts: ListStats,
    /// Compulsory bytes per particle-step of the stages every step runs (`traffic`;
    /// sphere beds on a GPU).
    stage_bytes_per_particle_step: Option<StageBytes>,
    /// Those bytes over the stage's time (TB/s).
    stage_bandwidth_tb_s: Option<StageBytes>,
}

fn parse_size(s: &str) -> anyhow::Result<usize> {
    let v: f64 = s.trim().parse().with_context(|| format!("--sizes: not a number: {s:?}"))?;
    if !(1.0..=2e8).contains(&v) {
        anyhow::bail!("--sizes: each size must be in 1..=2e8, got {s}");
    }
    Ok(v.round() as usize)
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let mut results = Vec::new();
    println!(
        "{:>10} {:>12} {:>14} {:>14} {:>10} {:>10} {:>8}  device",
        "particles", "median_s", "p-steps/s", "mean p-st/s", "rebuild_s", "touching", "B/part"
    );
    for s in &args.sizes {
        let n = parse_size(s)?;
        let mu = if args.frictionless { 0.0 } else { 0.4 };
        let scene = if args.shape == "sphere" {
            settled_bed_with_friction(n, mu)
        } else {
            polyhedron_bed(n, mu, &args.shape).with_context(|| format!("--shape {:?}", args.shape))?
        };
        let mut world = World::from_scene(&scene, &WorldOptions { allow_large_dt: true })?;
        if args.general_kernels {
            world.params.flags |= flags::FRICTION | flags::ROTATION;
        }
        let backend = blaze_dem::open_backend(args.device)?;
        let mut sim = Simulation::new(world, backend)?;
        sim.stage_timing = false;
        sim.run_steps(args.warmup)?;
        let before = sim.rebuilds;
        let (mut times, mut rebuilds_per_repeat) = (Vec::new(), Vec::new());
        for _ in 0..args.repeats {
            let r0 = sim.rebuilds;
            times.push(sim.run_steps(args.steps)?.as_secs_f64());
            rebuilds_per_repeat.push(sim.rebuilds - r0);
        }
        let rebuilds = sim.rebuilds - before;
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let mean_rate = (n as u64 * args.steps * times.len() as u64) as f64 / times.iter().sum::<f64>();
        let mut rebuild_times =
            (0..5).map(|_| sim.time_rebuild().map(|t| t.as_secs_f64())).collect::<Result<Vec<_>, _>>()?;
        rebuild_times.sort_by(f64::total_cmp);
        // Stage split from a separate, synchronised run (it costs a sync per stage).
        sim.stage_timing = true;
        sim.stage_sample = 1;
        let t0 = sim.stage_times();
        let start = Instant::now();
        sim.run_steps(args.steps.min(50))?;
        let total = start.elapsed().as_secs_f64();
        let t1 = sim.stage_times();
        let timed_steps = args.steps.min(50) as f64;
        let per_step = |a: f64, b: f64| (b - a) / timed_steps;
        let (integrate_s, force_s) = (per_step(t0.integrate, t1.integrate), per_step(t0.force, t1.force));
        let (status_s, broad_s) = (per_step(t0.status, t1.status), per_step(t0.broad_phase, t1.broad_phase));
        let frac = |x: f64| x * timed_steps / total;
        let stage_fraction = serde_json::json!({
            "integrate": frac(integrate_s), "status": frac(status_s), "broad_phase": frac(broad_s), "force": frac(force_s),
        });
        let stage_s_per_step = serde_json::json!({
            "integrate": integrate_s, "status": status_s, "broad_phase": broad_s, "force": force_s,
        });
        let contacts = sim.list_stats()?;
        // The count is of the GPU's kernels: the CPU evaluates each pair once and folds
        // the integration into the force stage's last pass.
        let gpu = sim.backend_kind() != "cpu";
        let bytes = traffic::sphere_step(sim.params(), &contacts).filter(|_| gpu);
        let tb_s = |b: f64, t: f64| b * n as f64 / t / 1e12;
        let bandwidth =
            bytes.map(|b| StageBytes { integrate: tb_s(b.integrate, integrate_s), force: tb_s(b.force, force_s) });
        let state = sim.state()?;
        // The force stage leaves each particle's largest overlap in force.w.
        let touching = state.force.iter().filter(|f| f[3] > 0.0).count();
        let r = BenchResult {
            particles: n,
            shape: args.shape.clone(),
            frictionless: args.frictionless,
            general_kernels: args.general_kernels,
            device: sim.device_name(),
            backend: sim.backend_kind().into(),
            precision: blaze_dem::PRECISION,
            steps_per_repeat: args.steps,
            repeats: times,
            median_s: median,
            particle_steps_per_s: n as f64 * args.steps as f64 / median,
            mean_particle_steps_per_s: mean_rate,
            fraction_in_contact: touching as f64 / n.max(1) as f64,
            neighbour_slots: sim.params().slots,
            bytes_per_particle: sim.bytes_per_particle(),
            rebuilds_during_timing: rebuilds,
            rebuilds_per_repeat,
            rebuild_s: rebuild_times[2],
            stage_fraction,
            stage_s_per_step,
            contacts,
            stage_bytes_per_particle_step: bytes,
            stage_bandwidth_tb_s: bandwidth,
        };
        println!(
            "{:>10} {:>12.4e} {:>14.4e} {:>14.4e} {:>10.3e} {:>10.2} {:>8}  {} [{}, {}]",
            r.particles,
            r.median_s,
            r.particle_steps_per_s,
            r.mean_particle_steps_per_s,
            r.rebuild_s,
            r.fraction_in_contact,
            r.bytes_per_particle,
            r.device,
            r.backend,
            r.precision
        );
        if let (Some(b), Some(bw)) = (r.stage_bytes_per_particle_step, r.stage_bandwidth_tb_s) {
            println!(
                "{:>10} force {:.0} B/particle-step at {:.2} TB/s, integrate {:.0} B at {:.2} TB/s ({:.2} listed, {:.2} touching per particle)",
                "", b.force, bw.force, b.integrate, bw.integrate, r.contacts.listed, r.contacts.touching
            );
        }
        results.push(r);
    }
    let text = serde_json::to_string_pretty(&results)?;
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
