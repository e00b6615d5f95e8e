//! `blaze run`: a scene from file to results on disk (snapshots, time series, summary).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::backend::{Backend, DeviceChoice};
use crate::checkpoint::Checkpoint;
use crate::error::Error;
use crate::io::manifest::{Manifest, MANIFEST};
use crate::io::{self, Progress, Snapshot, SnapshotSeries, TimeSeries};
use crate::process::{Monitor, ProcessSummary};
use crate::scene::Scene;
use crate::sim::{Simulation, StageTimes};
use crate::world::{HostState, World, WorldOptions};

/// Options of one run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Run this many steps instead of the scene's duration.
    pub steps: Option<u64>,
    /// Device choice.
    pub device: DeviceChoice,
    /// Accept dt above t_c/10.
    pub allow_large_dt: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// Overwrite an existing output directory.
    pub force: bool,
    /// Write snapshots (VTK) at the scene's output interval.
    pub snapshots: bool,
    /// Draw a PNG frame every this many steps.
    pub render_every: Option<u64>,
    /// Write `checkpoint.blz` every this many simulated seconds.
    pub checkpoint_every: Option<f64>,
    /// Set (by a signal handler) to stop: the run writes a checkpoint and returns.
    pub stop: Option<Arc<AtomicBool>>,
}

/// What a run reports in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// Number of particles at the start.
    pub particles: usize,
    /// Number of particles at the end (sinks and sources change it).
    pub particles_final: usize,
    /// Steps run.
    pub steps: u64,
    /// Time step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub simulated_time_s: f64,
    /// Wall time of the stepping loop, output included (s).
    pub wall_time_s: f64,
    /// particles * steps / wall time of the stepping loop without output.
    pub particle_steps_per_s: f64,
    /// Card name or CPU.
    pub device: String,
    /// `cpu` or `cuda`.
    pub backend: String,
    /// `f32` or `f64` (see [`crate::PRECISION`]).
    pub precision: String,
    /// Final translational kinetic energy (J).
    pub kinetic_energy_j: f64,
    /// Final rotational kinetic energy (J).
    pub rotational_energy_j: f64,
    /// Largest overlap / smaller radius over the run.
    pub max_overlap_ratio: f32,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Neighbour-list capacity at the end.
    pub neighbour_slots: u32,
    /// Shortest contact time of the scene (s) and dt as a fraction of it.
    pub min_contact_time_s: f64,
    /// Per-stage wall-time totals (s).
    pub stage_time_s: StageTimes,
    /// Time spent writing output (s).
    pub output_time_s: f64,
    /// The run was stopped (Ctrl-C) before its last step; `checkpoint` continues it.
    pub interrupted: bool,
    /// The last checkpoint written, if any.
    pub checkpoint: Option<PathBuf>,
    /// Process figures: discharge (sinks), object loads, power per revolution.
    #[serde(flatten)]
    pub process: ProcessSummary,
}

fn snapshot<'a>(s: &'a HostState, types: &'a [u32], time: f64, step: u64) -> Snapshot<'a> {
    Snapshot { time, step, pos: &s.pos, vel: &s.vel, omega: &s.omega, orient: &s.orient, ids: &s.id, types }
}

/// Prepares the output directory: refuses to overwrite unless `force`, and refuses even
/// then unless the directory holds only what an earlier run listed in its manifest
/// ([`Manifest`]), which it then removes, and nothing else. Writes the new run's manifest
/// before anything else, so the directory is known as a run's from the start.
pub fn prepare_out_dir(out: &Path, force: bool) -> Result<(), Error> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Physics(format!("--out: {} is a file, not a directory", out.display())));
    }
    // A directory that cannot be listed counts as in use.
    if out.is_dir() && out.read_dir().map_or(true, |mut d| d.next().is_some()) {
        if !force {
            return Err(Error::Physics(format!(
                "--out: {} exists and is not empty; pass --force to overwrite it, or choose another directory",
                out.display()
            )));
        }
        let Some(manifest) = Manifest::read(out)? else {
            return Err(Error::Physics(format!(
                "--out: {} is not empty and has no {MANIFEST} (the list of files a blaze run wrote), so --force leaves it alone; \
                 empty it yourself or choose another directory",
                out.display()
            )));
        };
        if let Some((path, why)) = manifest.foreign(out)? {
            return Err(Error::Physics(format!(
                "--out: {} is {why}, so --force leaves {} alone; move it away or choose another directory",
                path.display(),
                out.display()
            )));
        }
        manifest.remove_files(out)?;
    }
    std::fs::create_dir_all(out).map_err(|source| io::IoError::CreateDir { path: out.into(), source })?;
    Manifest::record(out)?;
    Ok(())
}

/// Refuses to go on when the stop flag was raised before the first step: a load
/// interrupted has no state worth a checkpoint, and nothing has been written yet.
fn not_stopped(opts: &RunOptions) -> Result<(), Error> {
    if opts.stop.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
        return Err(Error::Physics("interrupted while loading, before the first step: nothing was written".into()));
    }
    Ok(())
}

/// Runs a scene file to completion and writes its outputs.
pub fn run_scene(scene_path: &Path, opts: &RunOptions) -> Result<Summary, Error> {
    let scene = Scene::load(scene_path)?;
    not_stopped(opts)?;
    let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: opts.allow_large_dt })?;
    for note in scene.shape_notes().into_iter().chain(scene.polygon_notes(&start_centres(&scene, &world))) {
        eprintln!("note: {note}");
    }
    not_stopped(opts)?;
    let backend = Backend::open(opts.device.for_scene(
        world.peak_particles(),
        world.params.poly(),
        !world.objects.rows.is_empty(),
    ))?;
    not_stopped(opts)?;
    prepare_out_dir(&opts.out, opts.force)?;
    let steps = opts.steps.unwrap_or(world.steps);
    let sim = Simulation::new(world, backend)?;
    drive(sim, &scene, opts, steps, None)
}

/// Where the particles of a run start (scene coordinates): the fills' particles and the
/// centres of the sources' regions.
fn start_centres(scene: &Scene, world: &World) -> Vec<[f64; 3]> {
    let o = world.origin;
    let fills = world.state.pos.iter().map(|p| [p[0] as f64 + o[0], p[1] as f64 + o[1], p[2] as f64 + o[2]]);
    let sources = scene.sources.iter().map(|s| [0, 1, 2].map(|d| 0.5 * (s.min[d] + s.max[d])));
    fills.chain(sources).collect()
}

/// Continues a checkpointed run to its scene's duration (or `opts.steps` in total) into
/// `opts.out`.
pub fn resume_run(checkpoint: &Path, opts: &RunOptions) -> Result<Summary, Error> {
    let ck = Checkpoint::read(checkpoint)?;
    let poly = ck.header.params.flags() & blaze_kernels::params::flags::POLY != 0;
    let scene = Scene::from_json_str(&ck.header.scene)?;
    // To the scene's duration unless told: the `--steps` of the run that wrote the
    // checkpoint was that run's business.
    let steps = opts.steps.unwrap_or_else(|| scene.steps());
    if steps <= ck.header.step {
        return Err(Error::Physics(format!(
            "{}: the checkpoint is at step {}, {}; pass --steps with a later step",
            checkpoint.display(),
            ck.header.step,
            match opts.steps {
                Some(s) => format!("past --steps {s}"),
                None => format!("at or past the end of its scene ({steps} steps)"),
            }
        )));
    }
    // What the sources have still to insert counts for the device.
    let t_end = steps as f64 * scene.dt;
    let to_come: u64 = scene
        .sources
        .iter()
        .zip(&ck.header.sources)
        .map(|(s, r)| s.scheduled(t_end).saturating_sub(r.inserted))
        .fold(0, u64::saturating_add);
    let backend = Backend::open(opts.device.for_scene(
        ck.state.id.len().saturating_add(to_come as usize),
        poly,
        !scene.objects.is_empty(),
    ))?;
    // Into the checkpoint's own directory the run continues there: nothing is removed,
    // the series are continued from the checkpoint's step. Elsewhere the new directory's
    // series start with what the checkpoint's directory holds before that step.
    let ck_dir = match checkpoint.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    not_stopped(opts)?;
    let in_place = same_dir(&ck_dir, &opts.out);
    if in_place {
        Manifest::record(&opts.out)?;
    } else {
        prepare_out_dir(&opts.out, opts.force)?;
    }
    let sim = Simulation::resume(&ck, backend)?;
    let opts = RunOptions { allow_large_dt: ck.header.allow_large_dt, ..opts.clone() };
    drive(sim, &scene, &opts, steps, Some((&ck_dir, ck.header.step)))
}

/// `true` when both paths name the same existing directory.
fn same_dir(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}

/// The PNG frame of the current state, `frames/frame_NNNNNN.png` (`--render-every`).
#[cfg(feature = "pictures")]
fn write_frame(sim: &mut Simulation, out: &Path, bounds: ([f64; 3], [f64; 3])) -> Result<(), Error> {
    use crate::io::render::{self, RenderOptions};
    let s = sim.state()?;
    let frame = out.join("frames").join(format!("frame_{:06}.png", sim.step));
    if let Some(dir) = frame.parent() {
        std::fs::create_dir_all(dir).map_err(|source| io::IoError::CreateDir { path: dir.into(), source })?;
    }
    let types = s.types();
    let snap = snapshot(&s, &types, sim.time(), sim.step);
    let meshes = render::Meshes {
        faces: render::Meshes::polyhedra_of(&snap, &sim.world.type_shapes),
        objects: render::Meshes::objects_of(&sim.world.objects, sim.objects(), sim.world.origin),
    };
    render::render_snapshot_png(&frame, &snap, &sim.world.planes, Some(bounds), &meshes, &RenderOptions::default())?;
    Ok(())
}

/// [`drive_steps`], with the manifest brought up to date whatever happened.
fn drive(
    sim: Simulation,
    scene: &Scene,
    opts: &RunOptions,
    steps: u64,
    previous: Option<(&Path, u64)>,
) -> Result<Summary, Error> {
    let result = drive_steps(sim, scene, opts, steps, previous);
    let listed = Manifest::record(&opts.out);
    let summary = result?;
    listed?;
    Ok(summary)
}

/// The stepping loop with its outputs; `previous`: the directory and step of the
/// checkpoint a resumed run continues, whose series it carries on.
fn drive_steps(
    mut sim: Simulation,
    scene: &Scene,
    opts: &RunOptions,
    steps: u64,
    previous: Option<(&Path, u64)>,
) -> Result<Summary, Error> {
    #[cfg(not(feature = "pictures"))]
    if opts.render_every.is_some() {
        return Err(Error::Physics(
            "render_every: this build has no pictures (blaze-host's `pictures` feature); build with it or leave \
             render_every unset"
                .into(),
        ));
    }
    let every = sim.world.output_every;
    let ck_every = opts.checkpoint_every.map(|t| ((t / scene.dt).round() as u64).max(1));
    let ck_path = opts.out.join("checkpoint.blz");
    let mut last_ck = None;
    let out = &opts.out;
    let series = match previous {
        Some((dir, step)) => SnapshotSeries::continuing(out, dir, step)?,
        None => SnapshotSeries::new(out)?,
    };
    let mut series = series.with_shapes(sim.world.type_shapes.clone());
    let columns =
        ["time_s", "step", "kinetic_energy_j", "rotational_energy_j", "max_overlap_ratio", "contacts", "rebuilds"];
    let mut ts = match previous {
        Some((dir, step)) => {
            TimeSeries::continuing(&out.join("timeseries.csv"), &columns, &dir.join("timeseries.csv"), step)?
        }
        None => TimeSeries::new(&out.join("timeseries.csv"), &columns)?,
    };
    let mut output_time = 0.0;
    let bounds = bounds_of(&sim.world);
    io::write_walls_vtp(&out.join("walls.vtp"), &sim.world.planes, bounds.0, bounds.1)?;
    // Objects: their surfaces at the start; per snapshot too when some move or switch.
    let objects_change =
        sim.world.objects.any_moving() || sim.world.objects.rows.iter().any(|r| r.t_on > 0.0 || r.t_off.is_finite());
    if !sim.world.objects.rows.is_empty() {
        io::write_objects_vtp(&out.join("objects.vtp"), &sim.world.objects, sim.objects(), sim.world.origin)?;
        if objects_change && opts.snapshots {
            let dir = out.join("objects");
            std::fs::create_dir_all(&dir).map_err(|source| io::IoError::CreateDir { path: dir.clone(), source })?;
        }
    }
    // Records the time series (and a snapshot); returns the state and the time it took.
    let record = |sim: &mut Simulation,
                  ts: &mut TimeSeries,
                  series: &mut SnapshotSeries|
     -> Result<(HostState, f64), Error> {
        let t = Instant::now();
        let s = sim.state()?;
        let (ke, rot) = sim.world.kinetic_energy(&s);
        let contacts = World::contacts(&s) as f64;
        ts.push(&[sim.time(), sim.step as f64, ke, rot, sim.max_overlap_ratio as f64, contacts, sim.rebuilds as f64])?;
        if opts.snapshots {
            series.write(&snapshot(&s, &s.types(), sim.time(), sim.step))?;
            Manifest::record(out)?;
            if objects_change {
                let path = out.join("objects").join(format!("objects_{:06}.vtp", sim.step));
                io::write_objects_vtp(&path, &sim.world.objects, sim.objects(), sim.world.origin)?;
            }
        }
        Ok((s, t.elapsed().as_secs_f64()))
    };
    // Before the clock starts: neither stepping nor part of the run's wall time.
    record(&mut sim, &mut ts, &mut series)?;
    let monitor_every = sim.world.monitor_every;
    let mut monitor = Monitor::new(out, scene, &sim, previous)?;
    monitor.push_discharge(&sim)?;
    let mut particle_steps = 0.0;
    let mut progress = Progress::new(steps, opts.progress);
    let start = Instant::now();
    let mut last = None;
    let mut interrupted = false;
    while sim.step < steps {
        if opts.stop.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            sim.checkpoint(scene, opts.allow_large_dt, steps)?.write(&ck_path)?;
            last_ck = Some(ck_path.clone());
            interrupted = true;
            break;
        }
        // Up to the next step that has something to do (a sample, an output, a frame, a
        // checkpoint): on a GPU those steps run as one batch.
        let until = |k: Option<u64>| k.filter(|&k| k > 0).map_or(u64::MAX, |k| k - sim.step % k);
        let n = (steps - sim.step)
            .min(until(Some(monitor_every)))
            .min(until(Some(every)))
            .min(until(opts.render_every))
            .min(until(ck_every))
            .min(if sim.batching { 256 } else { 16 }); // how often Ctrl-C and progress are looked at
        let sample = (sim.step + n).is_multiple_of(monitor_every) || sim.step + n == steps;
        sim.record_object_loads = sample && monitor.wants_loads();
        particle_steps += (sim.particle_count() as u64 * n) as f64;
        if let Err(e) = sim.advance(n) {
            // Leave what is known on disk: the failing state next to the last good snapshot.
            if let Ok(s) = sim.state() {
                let _ = io::write_snapshot_vtu(
                    &out.join("failed_state.vtu"),
                    &snapshot(&s, &s.types(), sim.time(), sim.step),
                );
            }
            let _ = ts.flush();
            return Err(e);
        }
        if sample {
            if sim.record_object_loads {
                let loads = sim.object_loads()?;
                monitor.push_loads(sim.time(), sim.step, &loads)?;
            }
            sim.apply_sinks()?;
            sim.apply_sources()?;
            monitor.push_discharge(&sim)?;
        }
        if sim.step.is_multiple_of(every) || sim.step == steps {
            // The step's own status is read lazily (see `Simulation::step`): check it before
            // anything of this state reaches the disk.
            if let Err(e) = sim.check_state() {
                let _ = ts.flush();
                return Err(e);
            }
            let (s, t) = record(&mut sim, &mut ts, &mut series)?;
            output_time += t;
            last = Some(s);
        }
        #[cfg(feature = "pictures")]
        if let Some(k) = opts.render_every.filter(|&k| k > 0) {
            if sim.step.is_multiple_of(k) {
                let t = Instant::now();
                write_frame(&mut sim, out, bounds)?;
                output_time += t.elapsed().as_secs_f64();
            }
        }
        if ck_every.is_some_and(|k| sim.step.is_multiple_of(k)) {
            let t = Instant::now();
            sim.checkpoint(scene, opts.allow_large_dt, steps)?.write(&ck_path)?;
            last_ck = Some(ck_path.clone());
            output_time += t.elapsed().as_secs_f64();
        }
        progress.set(sim.step, sim.time());
    }
    progress.finish();
    // The last step's status has not been looked at yet.
    sim.check_state()?;
    // The plots and the process summary are output, like the snapshots: not stepping.
    let t = Instant::now();
    ts.flush()?;
    #[cfg(feature = "pictures")]
    crate::io::plot::plot_timeseries(&out.join("timeseries.csv"), &out.join("plots"), None)?;
    sim.record_object_loads = false;
    let process = monitor.finish(out, &mut sim)?;
    output_time += t.elapsed().as_secs_f64();
    let wall = start.elapsed().as_secs_f64();
    let final_state = match last {
        Some(s) => s,
        None => sim.state()?,
    };
    let (ke, rot) = sim.world.kinetic_energy(&final_state);
    let n = sim.world.state.len();
    let stepping = (wall - output_time).max(1e-9);
    let summary = Summary {
        scene: sim.world.name.clone(),
        particles: n,
        particles_final: sim.particle_count(),
        steps: sim.step,
        dt: sim.params().dt as f64,
        simulated_time_s: sim.time(),
        wall_time_s: wall,
        particle_steps_per_s: particle_steps / stepping,
        device: sim.device_name(),
        backend: sim.backend_kind().to_string(),
        precision: crate::PRECISION.into(),
        kinetic_energy_j: ke,
        rotational_energy_j: rot,
        max_overlap_ratio: sim.max_overlap_ratio,
        rebuilds: sim.rebuilds,
        neighbour_slots: sim.params().slots,
        min_contact_time_s: sim.world.min_contact_time,
        stage_time_s: sim.stage_times(),
        output_time_s: output_time,
        interrupted,
        checkpoint: last_ck,
        process,
    };
    io::write_json_atomic(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// A box that holds the walls' useful part: the particles' initial extent and the sources'
/// regions, grown to the walls that bound it.
fn bounds_of(w: &World) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &w.state.pos {
        for d in 0..3 {
            lo[d] = lo[d].min(w.origin[d] + p[d] as f64 - p[3] as f64);
            hi[d] = hi[d].max(w.origin[d] + p[d] as f64 + p[3] as f64);
        }
    }
    for s in &w.sources {
        for d in 0..3 {
            lo[d] = lo[d].min(s.min[d]);
            hi[d] = hi[d].max(s.max[d]);
        }
    }
    // Axis-aligned planes extend the box to where they are.
    for (pt, n) in &w.planes {
        for d in 0..3 {
            if n[d].abs() > 0.999 {
                lo[d] = lo[d].min(pt[d]);
                hi[d] = hi[d].max(pt[d]);
            }
        }
    }
    (lo, hi)
}
