//! `blaze`: run DEM scenes on the GPU or the CPU.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use blaze_dem::run::{run_scene, RunOptions};
use blaze_dem::DeviceChoice;
use clap::{Parser, Subcommand};

mod bench;
mod render;

#[derive(Parser)]
#[command(name = "blaze", version, about = "GPU/CPU discrete element method for granular materials")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene and write snapshots (VTK), a time series and summary.json.
    Run {
        /// Scene file (JSON, SI units).
        scene: PathBuf,
        /// auto (GPU if present, else CPU), cpu, or cuda.
        #[arg(long, default_value = "auto")]
        device: DeviceChoice,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Run this many steps instead of the scene's duration.
        #[arg(long)]
        steps: Option<u64>,
        /// Accept a time step above a tenth of the shortest contact time.
        #[arg(long)]
        allow_large_dt: bool,
        /// Overwrite a non-empty output directory.
        #[arg(long)]
        force: bool,
        /// Do not write particle snapshots (time series and summary only).
        #[arg(long)]
        no_snapshots: bool,
        /// Also draw a PNG frame (frames/frame_NNNNNN.png) every N steps.
        #[arg(long, value_name = "N")]
        render_every: Option<u64>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Throughput benchmark: particle-steps/s of settled beds of given sizes.
    Bench(bench::BenchArgs),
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
    /// Plot a time series CSV against time, one PNG per column.
    Plot(render::PlotArgs),
    /// Print the devices this binary can use.
    Devices,
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn real_main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scene, device, out, steps, allow_large_dt, force, no_snapshots, render_every, quiet } => {
            let opts = RunOptions {
                out: out.clone(),
                steps,
                device,
                allow_large_dt,
                progress: !quiet,
                force,
                snapshots: !no_snapshots,
                render_every,
            };
            let s = run_scene(&scene, &opts, blaze_dem::PTX).with_context(|| format!("running {}", scene.display()))?;
            println!(
                "{}: {} particles, {} steps ({:.3} s simulated) in {:.2} s on {} [{}]: {:.3e} particle-steps/s; \
                 final kinetic energy {:.3e} J, max overlap {:.3} r",
                s.scene,
                s.particles,
                s.steps,
                s.simulated_time_s,
                s.wall_time_s,
                s.device,
                s.backend,
                s.particle_steps_per_s,
                s.kinetic_energy_j,
                s.max_overlap_ratio
            );
            println!("results in {} (open particles.pvd and walls.vtp in ParaView)", out.display());
            Ok(())
        }
        Command::Bench(args) => bench::run(args),
        Command::Render(args) => render::run_render(args),
        Command::Plot(args) => render::run_plot(args),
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
            Ok(())
        }
    }
}
