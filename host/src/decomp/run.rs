//! `blaze run SCENE --domains K`: a scene as K subdomains, and what the run writes.
//!
//! In one process (no launcher): K threads, each a CPU backend or one GPU, connected by
//! [`super::InProcess`]. Started by `mpirun -np K` (or `srun`): one subdomain per
//! process on its node's GPU `local rank mod GPUs`, connected by NCCL (`nccl` feature).
//! The output is the final state (`snapshots/particles_final.vtu`) and `summary.json`
//! with the per-subdomain counters.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{run_in_process, DecompOptions, DecompStats};
use crate::backend::{Backend, DeviceChoice};
use crate::error::Error;
use crate::io::{self, Snapshot};
use crate::run::{prepare_out_dir, RunOptions};
use crate::scene::Scene;
use crate::world::{World, WorldOptions};
use blaze_kernels::math::Real;

/// What a decomposed run reports in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct DecompSummary {
    /// Scene name.
    pub scene: String,
    /// Particles.
    pub particles: usize,
    /// Steps run.
    pub steps: u64,
    /// Subdomains.
    pub domains: usize,
    /// `cpu` or `cuda`.
    pub backend: String,
    /// Wall time of the stepping (s; the slowest rank).
    pub step_time_s: f64,
    /// particles * steps / step time.
    pub particle_steps_per_s: f64,
    /// Final translational and rotational kinetic energy (J, summed in id order).
    pub kinetic_energy_j: f64,
    /// Final rotational kinetic energy (J).
    pub rotational_energy_j: f64,
    /// Largest overlap ratio over the run.
    pub max_overlap_ratio: f32,
    /// Per subdomain: owned, ghosts, migrations, boundary moves, slab boundaries, times.
    pub subdomains: Vec<DecompStats>,
    /// The final snapshot.
    pub snapshot: PathBuf,
}

/// The backends of `domains` subdomains of one process for `device`: CPU backends, or one
/// GPU each (`auto`: GPUs when there are enough, else the CPU).
pub fn open_backends(device: DeviceChoice, domains: usize) -> Result<Vec<Backend>, Error> {
    let gpus = gpu_count();
    let cuda = match device {
        DeviceChoice::Cpu => false,
        DeviceChoice::Auto => gpus >= domains,
        DeviceChoice::Cuda if gpus >= domains => true,
        DeviceChoice::Cuda if gpus == 0 => {
            return Err(Error::NoGpu(format!(
                "--domains {domains} --device cuda: one GPU per subdomain, and this machine has none; use --device cpu"
            )))
        }
        DeviceChoice::Cuda => {
            return Err(Error::NoGpu(format!(
                "--domains {domains} --device cuda: one GPU per subdomain, and this machine has {gpus}; \
                 use --domains 1 to {gpus}, or --device cpu"
            )))
        }
    };
    (0..domains)
        .map(|i| if cuda { Backend::open_gpu(i) } else { Ok(Backend::Cpu(crate::backend::cpu::CpuBackend::new())) })
        .collect()
}

#[cfg(feature = "cuda")]
fn gpu_count() -> usize {
    if blaze_ptx::PTX.is_empty() {
        0
    } else {
        crate::backend::cuda::device_count()
    }
}

#[cfg(not(feature = "cuda"))]
fn gpu_count() -> usize {
    0
}

/// Runs a scene file as `domains` subdomains and writes the final state and the summary;
/// `None` on the ranks other than 0 of a run started by a launcher (rank 0 writes).
pub fn run_scene(scene_path: &Path, opts: &RunOptions, domains: usize) -> Result<Option<DecompSummary>, Error> {
    let d = DecompOptions::new(domains);
    d.validate()?;
    if let Some((rank, size)) = super::launcher_rank()? {
        if size > 1 {
            return run_launched(scene_path, opts, &d, rank, size);
        }
    }
    let scene = Scene::load(scene_path)?;
    let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: opts.allow_large_dt })?;
    let steps = opts.steps.unwrap_or(world.steps);
    let backends = open_backends(opts.device, domains)?;
    let kind = if matches!(backends.first(), Some(Backend::Cpu(_))) { "cpu" } else { "cuda" };
    prepare_out_dir(&opts.out, opts.force)?;
    let r = in_process(&world, &d, steps, backends)?;
    write_outputs(&scene, &world, opts, &d, kind, steps, r.state, r.stats, r.max_overlap_ratio, r.step_s).map(Some)
}

/// The subdomains of one process: NCCL between GPUs where this build has it, else the
/// in-process channels (the halo records then pass through host memory).
fn in_process(
    world: &World,
    d: &DecompOptions,
    steps: u64,
    backends: Vec<Backend>,
) -> Result<super::DecomposedRun, Error> {
    #[cfg(feature = "nccl")]
    if d.domains > 1 && backends.iter().all(|b| !matches!(b, Backend::Cpu(_))) {
        let ex = super::nccl::NcclExchange::group(&backends)?;
        return super::run_with(world, d, steps, backends, ex);
    }
    run_in_process(world, d, steps, backends)
}

/// The final state and summary of a decomposed run.
#[allow(clippy::too_many_arguments)]
fn write_outputs(
    scene: &Scene,
    world: &World,
    opts: &RunOptions,
    d: &DecompOptions,
    kind: &str,
    steps: u64,
    mut state: crate::world::HostState,
    stats: Vec<DecompStats>,
    max_overlap_ratio: f32,
    step_s: f64,
) -> Result<DecompSummary, Error> {
    let (ke, rot) = world.kinetic_energy(&state);
    let o = world.origin;
    for p in &mut state.pos {
        for k in 0..3 {
            p[k] = (f64::from(p[k]) + o[k]) as Real;
        }
    }
    let dir = opts.out.join("snapshots");
    std::fs::create_dir_all(&dir).map_err(|source| io::IoError::CreateDir { path: dir.clone(), source })?;
    let path = dir.join("particles_final.vtu");
    let types = state.types();
    let time = steps as f64 * world.dt;
    io::write_snapshot_vtu(
        &path,
        &Snapshot {
            time,
            step: steps,
            pos: &state.pos,
            vel: &state.vel,
            omega: &state.omega,
            orient: &state.orient,
            ids: &state.id,
            types: &types,
        },
    )?;
    let n = state.len();
    let s = DecompSummary {
        scene: scene.name.clone(),
        particles: n,
        steps,
        domains: d.domains,
        backend: kind.into(),
        step_time_s: step_s,
        particle_steps_per_s: n as f64 * steps as f64 / step_s.max(1e-12),
        kinetic_energy_j: ke,
        rotational_energy_j: rot,
        max_overlap_ratio,
        subdomains: stats,
        snapshot: path,
    };
    io::write_json_atomic(&opts.out.join("summary.json"), &s)?;
    io::manifest::Manifest::record(&opts.out)?;
    Ok(s)
}

/// One rank of a run started by a launcher: this process's subdomain on its GPU, NCCL
/// between the processes; rank 0 gathers the state and writes the outputs.
#[cfg(feature = "nccl")]
fn run_launched(
    scene_path: &Path,
    opts: &RunOptions,
    d: &DecompOptions,
    rank: usize,
    size: usize,
) -> Result<Option<DecompSummary>, Error> {
    if size != d.domains {
        return Err(Error::Physics(format!(
            "--domains: {} asked, but the launcher started {size} processes; pass --domains {size}",
            d.domains
        )));
    }
    let scene = Scene::load(scene_path)?;
    let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: opts.allow_large_dt })?;
    let steps = opts.steps.unwrap_or(world.steps);
    let gpus = gpu_count();
    if gpus == 0 {
        return Err(Error::NoGpu(format!(
            "rank {rank}: a run started by a launcher needs a GPU per process, and this node has none"
        )));
    }
    let local = super::nccl::local_rank().unwrap_or(rank);
    let backend = Backend::open_gpu(local % gpus)?;
    let ex = super::nccl::NcclExchange::from_launcher(&backend, rank, size)?;
    if rank == 0 {
        prepare_out_dir(&opts.out, opts.force)?;
    }
    let mut sub = super::Subdomain::new(world.clone(), backend, ex, d)?;
    let t = std::time::Instant::now();
    sub.advance(steps)?;
    let step_s = t.elapsed().as_secs_f64();
    match sub.gather_to_root()? {
        (Some(state), stats, ratio) => {
            write_outputs(&scene, &world, opts, d, "cuda", steps, state, stats, ratio, step_s).map(Some)
        }
        (None, ..) => Ok(None),
    }
}

#[cfg(not(feature = "nccl"))]
fn run_launched(
    _: &Path,
    _: &RunOptions,
    _: &DecompOptions,
    rank: usize,
    size: usize,
) -> Result<Option<DecompSummary>, Error> {
    Err(Error::Physics(format!(
        "--domains: this process is rank {rank} of {size} started by a launcher (mpirun/srun), but this build has no \
         NCCL transport between processes; build blaze with `--features nccl`, or run without the launcher \
         (one process drives all subdomains)"
    )))
}
