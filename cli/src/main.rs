//! `blaze`: run DEM scenes on the GPU or the CPU.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use blaze_dem::run::{resume_run, run_scene, RunOptions};
use blaze_dem::DeviceChoice;
use clap::{Parser, Subcommand};

mod bench;
mod render;
mod shape;
mod stress;

#[derive(Parser)]
#[command(name = "blaze", version, about = "GPU/CPU discrete element method for granular materials")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options shared by `run` and `resume`.
#[derive(clap::Args)]
struct RunArgs {
    /// auto (GPU if present, else CPU), cpu, or cuda.
    #[arg(long, default_value = "auto")]
    device: DeviceChoice,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Run until this step instead of the scene's duration.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Clear an earlier run's output directory first: only the files its manifest
    /// (.blaze-run.json) lists; a directory holding anything else is refused.
    #[arg(long)]
    force: bool,
    /// Do not write particle snapshots (time series and summary only).
    #[arg(long)]
    no_snapshots: bool,
    /// Also draw a PNG frame (frames/frame_NNNNNN.png) every N steps.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    render_every: Option<u64>,
    /// Write DIR/checkpoint.blz every T simulated seconds (Ctrl-C always writes one).
    #[arg(long, value_name = "T")]
    checkpoint_every: Option<f64>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

impl RunArgs {
    fn options(&self, allow_large_dt: bool) -> anyhow::Result<RunOptions> {
        if let Some(t) = self.checkpoint_every {
            if !(t > 0.0 && t.is_finite()) {
                anyhow::bail!("--checkpoint-every: must be a positive number of seconds, got {t}");
            }
        }
        // First Ctrl-C (or SIGTERM): checkpoint and stop cleanly (while loading: stop when
        // the load ends, writing nothing); the second exits at once.
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                eprintln!("\ninterrupted again: exiting without a checkpoint");
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: a run that has started stepping writes a checkpoint and stops; one still loading stops when the load ends (Ctrl-C again to exit at once)");
        })?;
        Ok(RunOptions {
            out: self.out.clone(),
            steps: self.steps,
            device: self.device,
            allow_large_dt,
            progress: !self.quiet,
            force: self.force,
            snapshots: !self.no_snapshots,
            render_every: self.render_every,
            checkpoint_every: self.checkpoint_every,
            stop: Some(stop),
        })
    }
}

fn report(s: &blaze_dem::run::Summary, out: &std::path::Path) {
    println!(
        "{}: {} particles, {} steps ({:.3} s simulated) in {:.2} s on {} [{}, {}]: {:.3e} particle-steps/s; \
         final kinetic energy {:.3e} J, max overlap {:.3} r",
        s.scene,
        if s.particles_final == s.particles {
            s.particles.to_string()
        } else {
            format!("{} -> {}", s.particles, s.particles_final)
        },
        s.steps,
        s.simulated_time_s,
        s.wall_time_s,
        s.device,
        s.backend,
        s.precision,
        s.particle_steps_per_s,
        s.kinetic_energy_j,
        s.max_overlap_ratio
    );
    if let Some(f) = &s.process.inflow {
        println!(
            "sources inserted {} particles ({:.4e} kg); {} at the end{}",
            f.inserted_particles,
            f.inserted_mass_kg,
            s.particles_final,
            if f.shortfall_particles > 0 {
                format!("; {} scheduled particles found no room (regions full)", f.shortfall_particles)
            } else {
                String::new()
            }
        );
    }
    println!("results in {} (open particles.pvd and walls.vtp in ParaView)", out.display());
    if let Some(ck) = &s.checkpoint {
        println!("checkpoint: {} (continue with `blaze resume {}`)", ck.display(), ck.display());
    }
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene and write snapshots (VTK), a time series, plots and summary.json.
    Run {
        /// Scene file (JSON, SI units).
        scene: PathBuf,
        #[command(flatten)]
        run: RunArgs,
        /// Accept a time step above a tenth of the shortest contact time.
        #[arg(long)]
        allow_large_dt: bool,
        /// Split the scene into K slabs along its longest axis: K CPU threads (--device
        /// cpu), K GPUs of this machine, or one per process under `mpirun -np K`. The bits
        /// of a one-domain run; writes the final state and summary.json.
        #[arg(long, value_name = "K", default_value_t = 1)]
        domains: usize,
    },
    /// Continue a run from its checkpoint (same bits as a run that never stopped); into
    /// the checkpoint's own directory it carries that run's snapshots and time series on.
    Resume {
        /// A checkpoint.blz written by `run --checkpoint-every` or by Ctrl-C.
        checkpoint: PathBuf,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Run the validation suite (Chung & Ooi 2011 impact benchmarks, analytic cases);
    /// writes DIR/validation.json and exits with 1 if any case fails.
    Validate {
        /// auto, cpu or cuda.
        #[arg(long, default_value = "auto")]
        device: DeviceChoice,
        /// Output directory.
        #[arg(long, default_value = "validation")]
        out: PathBuf,
    },
    /// Throughput benchmark: particle-steps/s of settled beds of given sizes.
    Bench(bench::BenchCommand),
    /// Run a scene on the CPU and on the GPU and compare the final states.
    Compare {
        /// Scene file.
        scene: PathBuf,
        /// Steps to run on each backend.
        #[arg(long, default_value_t = 1000)]
        steps: u64,
        /// Accept a time step above a tenth of the shortest contact time.
        #[arg(long)]
        allow_large_dt: bool,
    },
    /// Draw a snapshot (.vtu, or a run directory's latest) as a shaded PNG.
    Render(render::RenderArgs),
    /// Animate a run's snapshots: a looping GIF and/or a PNG series for ffmpeg.
    Animate(render::AnimateArgs),
    /// Plot a time series CSV against time, one PNG per column.
    Plot(render::PlotArgs),
    /// Mass properties of a convex polyhedral shape (JSON on stdout); see docs/SHAPES.md.
    Shape(shape::ShapeArgs),
    /// Stability stress tests (dt sweep past the critical step, impacts up to 100 m/s,
    /// 1000:1 stiffness / 4:1 size contrast, elastic-gas energy drift, translation 1 km
    /// away); writes DIR/stress.json and exits with 1 if any case fails.
    Stress(stress::StressArgs),
    /// Print the devices this binary can use.
    Devices,
}

/// `blaze run SCENE --domains K`.
fn run_decomposed(scene: &std::path::Path, run: &RunArgs, allow_large_dt: bool, domains: usize) -> anyhow::Result<()> {
    for (flag, given) in
        [("--render-every", run.render_every.is_some()), ("--checkpoint-every", run.checkpoint_every.is_some())]
    {
        if given {
            anyhow::bail!("{flag}: not available with --domains {domains} (a decomposed run writes its final state and summary.json); use --domains 1");
        }
    }
    let opts = RunOptions {
        out: run.out.clone(),
        steps: run.steps,
        device: run.device,
        allow_large_dt,
        progress: false,
        force: run.force,
        snapshots: !run.no_snapshots,
        render_every: None,
        checkpoint_every: None,
        stop: None,
    };
    let Some(s) = blaze_dem::decomp::run::run_scene(scene, &opts, domains)
        .with_context(|| format!("running {} as {domains} subdomains", scene.display()))?
    else {
        return Ok(()); // a rank other than 0 of a launched run: rank 0 reports
    };
    println!(
        "{}: {} particles, {} steps in {:.2} s as {} subdomains [{}]: {:.3e} particle-steps/s; final kinetic energy {:.3e} J, max overlap {:.3} r",
        s.scene, s.particles, s.steps, s.step_time_s, s.domains, s.backend, s.particle_steps_per_s, s.kinetic_energy_j, s.max_overlap_ratio
    );
    let axis = ["x", "y", "z"][s.subdomains.first().map_or(0, |d| d.axis)];
    let moves = s.subdomains.first().map_or(0, |d| d.boundary_moves);
    println!(
        "slabs along {axis}; boundary moves (load balancing): {moves}; final boundaries {:?} m",
        s.subdomains.first().map(|d| &d.cuts).unwrap_or(&Vec::new())
    );
    for d in &s.subdomains {
        println!(
            "  subdomain {}: {} owned, {} ghosts, {} migrated in, {} rebuilds; repartition {:.2} s, halo {:.2} s",
            d.rank, d.owned, d.ghosts, d.migrated_in, d.rebuilds, d.repartition_s, d.halo_s
        );
    }
    println!("results in {} (final state: {})", opts.out.display(), s.snapshot.display());
    Ok(())
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", chain_message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, `: `-joined, each cause said once: our error types name their
/// source in their own message (for callers that print only the top), so a cause the text
/// already ends with is not repeated.
fn chain_message(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.ends_with(&c) {
            msg = format!("{msg}: {c}");
        }
    }
    msg
}

fn real_main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scene, run, allow_large_dt, domains } => {
            let launched = blaze_dem::decomp::launcher_rank()?.is_some_and(|(_, size)| size > 1);
            if domains != 1 || launched {
                return run_decomposed(&scene, &run, allow_large_dt, domains);
            }
            let opts = run.options(allow_large_dt)?;
            let s = run_scene(&scene, &opts).with_context(|| format!("running {}", scene.display()))?;
            report(&s, &opts.out);
            if s.interrupted {
                std::process::exit(130);
            }
            Ok(())
        }
        Command::Resume { checkpoint, run } => {
            let opts = run.options(false)?;
            let s = resume_run(&checkpoint, &opts).with_context(|| format!("resuming {}", checkpoint.display()))?;
            report(&s, &opts.out);
            if s.interrupted {
                std::process::exit(130);
            }
            Ok(())
        }
        Command::Validate { device, out } => {
            let cases = blaze_dem::validate::run_validation(device)?;
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let path = out.join("validation.json");
            std::fs::write(&path, serde_json::to_string_pretty(&cases)?)
                .with_context(|| format!("writing {}", path.display()))?;
            print!("{}", blaze_dem::validate::table(&cases));
            println!("wrote {}", path.display());
            if cases.iter().any(|c| !c.pass) {
                std::process::exit(1);
            }
            Ok(())
        }
        Command::Bench(cmd) => bench::dispatch(cmd),
        Command::Render(args) => render::run_render(args),
        Command::Animate(args) => render::run_animate(args),
        Command::Plot(args) => render::run_plot(args),
        Command::Shape(args) => shape::run_shape(args),
        Command::Stress(args) => stress::run_stress_cmd(args),
        Command::Compare { scene, steps, allow_large_dt } => {
            let sc = blaze_dem::scene::Scene::load(&scene)?;
            let world = blaze_dem::World::from_scene(&sc, &blaze_dem::WorldOptions { allow_large_dt })?;
            let gpu = blaze_dem::open_backend(DeviceChoice::Cuda)?;
            let cpu = blaze_dem::open_backend(DeviceChoice::Cpu)?;
            let c = blaze_dem::sim::compare_backends(&world, cpu, gpu, steps)?;
            println!("{}", serde_json::to_string_pretty(&c)?);
            println!(
                "cpu vs cuda after {} steps of {}: {} ({} of {} particles differ; max |dx| = {:.3e} m, max |dv| = {:.3e} m/s)",
                c.steps,
                scene.display(),
                if c.bitwise_equal { "bitwise equal" } else { "NOT bitwise equal" },
                c.differing_particles,
                world.state.len(),
                c.max_position_diff,
                c.max_velocity_diff
            );
            Ok(())
        }
        Command::Devices => {
            match blaze_dem::open_backend(DeviceChoice::Cuda) {
                Ok(mut b) => println!("cuda: {}", b.stages().device_name()),
                Err(e) => println!("cuda: unavailable ({e})"),
            }
            let mut cpu = blaze_dem::open_backend(DeviceChoice::Cpu)?;
            println!("cpu: {}", cpu.stages().device_name());
            println!("precision: {} (state and physics; scripts/blaze-f64 runs the f64 build)", blaze_dem::PRECISION);
            Ok(())
        }
    }
}
