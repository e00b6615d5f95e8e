//! The step pipeline, driven the same way on every backend.

use std::time::{Duration, Instant};

use blaze_kernels::broad_phase::SortShape;
use blaze_kernels::math::{ordered_to_f32, tag, untag, Real};
use blaze_kernels::objects::WallObject;
use blaze_kernels::params::{flags, StepParams};
use blaze_kernels::status;
use serde::Serialize;

use crate::backend::{ArraySizes, Backend, ObjectLoad, Status};
use crate::checkpoint::{Checkpoint, FullState, SinkRecord, SourceRecord};
use crate::error::Error;
use crate::scene::{Packer, Scene, SplitMix64};
use crate::world::{HostState, World, WorldOptions};

pub use blaze_kernels::status::MAX_OVERLAP_RATIO;

pub(crate) mod schedule;
use schedule::StepHooks;

/// The longest batch of steps run between two status reads (`Simulation::advance`).
const MAX_BATCH: u64 = 256;

/// Wall time spent in each stage (s); on the GPU measured on every 32nd step (with a
/// synchronisation after each stage) and scaled by 32.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageTimes {
    /// Both integration halves, where they run as stages of their own (the CPU runs most
    /// in its force stage's gather, `Stages::force_post_pre`, and times them as `force`).
    pub integrate: f64,
    /// Status reads (device synchronisation, rebuild decision, stability checks).
    pub status: f64,
    /// Bounding box, sort, reorder, cell ranges, neighbour lists.
    pub broad_phase: f64,
    /// Narrow phase and contact forces.
    pub force: f64,
}

/// What one sink has removed so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SinkTally {
    /// Particles removed.
    pub particles: u64,
    /// Their mass (kg), summed in f64 in the order they were removed (by check, then id).
    pub mass_kg: f64,
}

/// What one source has inserted so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SourceTally {
    /// Particles inserted.
    pub inserted: u64,
    /// Their mass (kg), summed in f64 in the order they were inserted.
    pub mass_kg: f64,
    /// Particles due by the last check that found no room yet: carried over to the next.
    pub pending: u64,
    /// State of the source's random stream (positions, then orientations).
    #[serde(skip)]
    pub rng: u64,
}

/// Random tries for one particle of a source before the rest of its batch waits for the
/// next check (the region is full for now).
pub const SOURCE_TRIES: u32 = 200;

/// A running simulation: a world on a backend.
pub struct Simulation {
    pub(crate) backend: Backend,
    /// The scene's world (tables, initial state, masses).
    pub world: World,
    pub(crate) params: StepParams,
    /// Steps done.
    pub step: u64,
    /// Run [`Simulation::advance`] in batches without status reads in between (on by
    /// default on a GPU, where each read waits for the device; the CPU gains nothing).
    pub batching: bool,
    /// Neighbour-list rebuilds done (including the initial one).
    pub rebuilds: u64,
    /// Largest overlap ratio seen in any force stage so far.
    pub max_overlap_ratio: f32,
    times: StageTimes,
    /// Time the stages (see [`StageTimes`]). Off for throughput measurements.
    pub stage_timing: bool,
    /// Stages are timed on every this many steps and scaled: on the GPU each timed stage
    /// ends with a device synchronisation, too costly to pay every step.
    pub stage_sample: u64,
    /// The object rows as the backend has them (pose and activity of the last force stage).
    pub(crate) objects: Vec<WallObject>,
    /// Have every force stage write the particles' loads on the objects, for
    /// [`Simulation::object_loads`] (costs two 16-byte writes per object and particle).
    pub record_object_loads: bool,
    /// Per sink (`world.sinks`): what it has removed.
    pub removed: Vec<SinkTally>,
    /// Ids of the removed particles, in the order they were removed (by check, then id).
    pub removed_ids: Vec<u32>,
    /// Per source (`world.sources`): what it has inserted.
    pub inserted: Vec<SourceTally>,
    /// Id of the next inserted particle: one more than the largest id so far (ids are
    /// never reused, so removed and inserted particles stay apart).
    pub next_id: u32,
}

impl Simulation {
    /// The world on the backend, with `slots` neighbour slots per particle; its particles
    /// are uploaded when `upload` (an empty world uploads nothing: a pour may start empty).
    pub(crate) fn on_backend(
        world: World,
        mut backend: Backend,
        slots: u32,
        upload: bool,
    ) -> Result<Simulation, Error> {
        check_memory(&world, &mut backend, slots)?;
        if upload && !world.state.is_empty() {
            backend.stages().upload(&world)?;
        }
        let mut params = world.params;
        params.slots = slots;
        // A GPU stage is timed with a synchronisation: only every 32nd step.
        let gpu = backend.stages().kind() != "cpu";
        let stage_sample = if gpu { 32 } else { 1 };
        Ok(Simulation {
            backend,
            params,
            step: 0,
            batching: gpu,
            rebuilds: 0,
            max_overlap_ratio: 0.0,
            times: StageTimes::default(),
            stage_timing: true,
            stage_sample,
            objects: world.objects.rows.clone(),
            record_object_loads: false,
            removed: vec![SinkTally::default(); world.sinks.len()],
            removed_ids: Vec::new(),
            inserted: world
                .sources
                .iter()
                .enumerate()
                .map(|(i, s)| SourceTally { rng: s.rng_start(i), ..SourceTally::default() })
                .collect(),
            next_id: world.state.len() as u32,
            world,
        })
    }

    /// Uploads the world, builds the first neighbour lists and computes the first forces.
    pub fn new(world: World, backend: Backend) -> Result<Simulation, Error> {
        let slots = world.params.slots;
        let mut sim = Simulation::on_backend(world, backend, slots, true)?;
        if sim.params.n == 0 {
            return Ok(sim); // the sources will bring the particles
        }
        sim.rebuild_lists()?;
        let p = sim.force_params();
        let b = sim.backend.stages();
        b.reset_status(&[status::MAX_OVERLAP])?;
        b.force(&p)?;
        let st = b.read_status()?;
        sim.check_overlap(&st)?;
        Ok(sim)
    }

    /// Continues a checkpointed run on `backend`: the same bits as if it had never stopped,
    /// whatever the sinks and sources did to the particle count before the checkpoint.
    pub fn resume(ck: &Checkpoint, backend: Backend) -> Result<Simulation, Error> {
        // `Checkpoint::read` has checked this; a checkpoint made in memory has not.
        ck.check().map_err(|what| Error::Physics(format!("checkpoint: {what}")))?;
        let scene = Scene::from_json_str(&ck.header.scene)?;
        let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: ck.header.allow_large_dt })?;
        let h = &ck.header;
        let saved = h.params.to_params((0, 0));
        let n = saved.n as usize;
        if ck.state.id.len() != n {
            return Err(Error::Physics(format!(
                "checkpoint: its header says {n} particles, its arrays hold {}",
                ck.state.id.len()
            )));
        }
        if n != world.state.len() && world.sinks.is_empty() && world.sources.is_empty() {
            return Err(Error::Physics("checkpoint: particle count differs from its scene".into()));
        }
        if h.sinks.len() != world.sinks.len() || h.sources.len() != world.sources.len() {
            return Err(Error::Physics(format!(
                "checkpoint: it records {} sinks and {} sources, its scene has {} and {}",
                h.sinks.len(),
                h.sources.len(),
                world.sinks.len(),
                world.sources.len()
            )));
        }
        check_against_scene(ck, &world)?;
        let mut sim = Simulation::on_backend(world, backend, saved.slots, false)?;
        let mut params = h.params.to_params((saved.n, 1));
        // The mesh table and grids are rebuilt from the scene: their sizes are this
        // build's, whatever the checkpoint's build counted.
        params.n_triangles = sim.params.n_triangles;
        params.n_mesh_cells = sim.params.n_mesh_cells;
        if n > 0 {
            sim.load_full(params, &ck.state)?;
        } else {
            sim.params = params;
        }
        sim.step = h.step;
        sim.rebuilds = h.rebuilds;
        sim.max_overlap_ratio = h.max_overlap_ratio;
        sim.next_id = h.next_id;
        sim.removed = h
            .sinks
            .iter()
            .map(|r| SinkTally { particles: r.particles, mass_kg: f64::from_bits(r.mass_kg_bits) })
            .collect();
        sim.removed_ids = ck.removed_ids.clone();
        sim.inserted = h
            .sources
            .iter()
            .map(|r| SourceTally {
                inserted: r.inserted,
                mass_kg: f64::from_bits(r.mass_kg_bits),
                pending: r.pending,
                rng: r.rng,
            })
            .collect();
        Ok(sim)
    }

    /// The full state, for a checkpoint of `scene` (the scene this world came from).
    pub fn checkpoint(&mut self, scene: &Scene, allow_large_dt: bool, total_steps: u64) -> Result<Checkpoint, Error> {
        let state = if self.params.n == 0 { empty_state() } else { self.backend.stages().save_state(&self.params)? };
        let json = serde_json::to_string(scene).map_err(|e| Error::Physics(format!("checkpoint: scene: {e}")))?;
        let mut ck = Checkpoint::new(
            json,
            allow_large_dt,
            &self.params,
            self.step,
            total_steps,
            self.rebuilds,
            self.max_overlap_ratio,
            state,
        );
        ck.header.next_id = self.next_id;
        ck.header.sinks = self
            .removed
            .iter()
            .map(|t| SinkRecord { particles: t.particles, mass_kg_bits: t.mass_kg.to_bits() })
            .collect();
        ck.header.sources = self
            .inserted
            .iter()
            .map(|t| SourceRecord {
                inserted: t.inserted,
                mass_kg_bits: t.mass_kg.to_bits(),
                pending: t.pending,
                rng: t.rng,
            })
            .collect();
        ck.removed_ids = self.removed_ids.clone();
        Ok(ck)
    }

    /// The backend's kind (`cpu` or `cuda`).
    pub fn backend_kind(&mut self) -> &'static str {
        self.backend.stages().kind()
    }

    /// The device's name.
    pub fn device_name(&mut self) -> String {
        self.backend.stages().device_name()
    }

    /// The backend (for inspection in tests and tools).
    pub fn backend_mut(&mut self) -> &mut Backend {
        &mut self.backend
    }

    /// Device bytes per particle of this run's arrays ([`bytes_per_particle`]).
    pub fn bytes_per_particle(&mut self) -> usize {
        let sort = self.backend.stages().sort_shape();
        bytes_per_particle(&self.params, sort)
    }

    /// Mean listed and touching contacts per particle ([`crate::traffic::ListStats`]).
    pub fn list_stats(&mut self) -> Result<crate::traffic::ListStats, Error> {
        if self.params.n == 0 {
            return Ok(crate::traffic::ListStats::default());
        }
        let full = self.backend.stages().save_state(&self.params)?;
        Ok(crate::traffic::ListStats::of(&full, &self.params))
    }

    /// Launch parameters in force (grid of the last rebuild, list capacity).
    pub fn params(&self) -> &StepParams {
        &self.params
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.params.dt as f64
    }

    /// Stage wall times so far.
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    fn timed<T>(
        &mut self,
        f: impl FnOnce(&mut Self) -> Result<T, Error>,
        slot: fn(&mut StageTimes) -> &mut f64,
    ) -> Result<T, Error> {
        let sampled = self.stage_timing && self.step.is_multiple_of(self.stage_sample);
        let t = Instant::now();
        let r = f(self)?;
        if sampled {
            // The CPU is done when the call returns; a GPU only when synchronised.
            if self.backend_kind() != "cpu" {
                self.backend.stages().read_status()?;
            }
            *slot(&mut self.times) += t.elapsed().as_secs_f64() * self.stage_sample as f64;
        }
        Ok(r)
    }

    /// Runs `f` on a thread of the rayon pool when the backend is the CPU's. Each of a
    /// step's parallel loops then starts on a pool thread, which shares it out and works
    /// on at once; started from another thread, a loop is handed to the pool and back,
    /// tens of microseconds each time (the 512-bead quick box ran five times faster on
    /// the pool, the silo 1.25 times: docs/PERFORMANCE.md). A GPU backend stays on the
    /// thread that owns its context.
    fn on_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        if rayon::current_thread_index().is_none() && self.backend_kind() == "cpu" {
            rayon::scope(|_| f(self))
        } else {
            f(self)
        }
    }

    /// One time step: integrate, rebuild the lists if the skin is used up, forces,
    /// integrate. Stops with [`Error::Unstable`] on NaN or excessive overlap.
    pub fn step(&mut self) -> Result<(), Error> {
        self.on_pool(Self::step_here)
    }

    /// [`Simulation::step`] on this thread.
    fn step_here(&mut self) -> Result<(), Error> {
        schedule::step(self)
    }

    fn read_status(&mut self) -> Result<Status, Error> {
        let t = Instant::now();
        let st = self.backend.stages().read_status()?;
        self.times.status += t.elapsed().as_secs_f64();
        Ok(st)
    }

    /// `n` steps one by one, each force stage but the last also running the next step's
    /// first half (`Stages::force_post_pre`): the same bits as `n` calls of
    /// [`Simulation::step`], with the state read and written once a step fewer on the CPU.
    fn chained(&mut self, n: u64, loads: bool) -> Result<(), Error> {
        if self.params.n == 0 {
            self.step += n; // as `step`: nothing moves
            return Ok(());
        }
        let mut st = schedule::first_half(self)?;
        for j in 0..n {
            self.record_object_loads = loads && j + 1 == n;
            let next_pre = j + 1 < n;
            schedule::finish_step(self, &st, next_pre)?;
            if next_pre {
                st = self.read_status()?;
            }
        }
        Ok(())
    }

    /// Runs `n` steps, the same bits as `n` calls of [`Simulation::step`]: with
    /// [`Simulation::batching`] in batches that read the status once, without it
    /// chained (`Simulation::chained`). With
    /// `record_object_loads`, the last step's loads are recorded.
    pub fn advance(&mut self, n: u64) -> Result<(), Error> {
        self.on_pool(|s| s.advance_here(n))
    }

    /// [`Simulation::advance`] on this thread.
    fn advance_here(&mut self, n: u64) -> Result<(), Error> {
        let end = self.step + n;
        let loads = std::mem::replace(&mut self.record_object_loads, false);
        let r = (|| {
            if !self.batching {
                return self.chained(n, loads);
            }
            while self.step < end {
                let k = self.batch_len(end - self.step);
                if k <= 1 {
                    self.record_object_loads = loads && self.step + 1 == end;
                    self.step()?;
                    self.record_object_loads = false;
                } else {
                    self.batch(k, loads && self.step + k == end)?;
                }
            }
            Ok(())
        })();
        self.record_object_loads = loads;
        r
    }

    /// How many of the next `left` steps to run as one batch (1: a single step).
    fn batch_len(&self, left: u64) -> u64 {
        if self.params.n == 0 {
            return 1;
        }
        let mut k = left.min(MAX_BATCH);
        if self.stage_timing {
            // A timed step runs alone: its stages are synchronised one by one.
            k = k.min((self.stage_sample - self.step % self.stage_sample) % self.stage_sample);
        }
        // The launches after a stop run for nothing: batches about as long as lists last.
        k.min((self.step / self.rebuilds.max(1)).max(8))
    }

    /// `k` steps with no status read in between: the launches queue up on a GPU. The first
    /// event the host acts on (a used-up skin, a non-finite state, an overlap beyond the
    /// guard) stops the batch's later kernels (`blaze_kernels::status`), and the host goes
    /// on from that point as [`Simulation::step`] would have.
    fn batch(&mut self, k: u64, loads_last: bool) -> Result<(), Error> {
        let first = self.step;
        for j in 0..k {
            let mut p = self.params;
            p.flags |= flags::BATCH;
            p.batch_step = j as u32;
            self.step = first + j;
            schedule::batched_step(self, &p, loads_last && j + 1 == k)?;
        }
        let t = Instant::now();
        let b = self.backend.stages();
        let st = b.read_status()?;
        b.reset_status(&[status::STOP])?;
        self.times.status += t.elapsed().as_secs_f64();
        let Some(stop) = st.stopped_at() else {
            // No event: every check the steps would have made passed.
            self.backend.stages().reset_status(&status::STEP_WORDS)?;
            self.max_overlap_ratio = self.max_overlap_ratio.max(st.overlap_ratio());
            self.step = first + k;
            return Ok(());
        };
        // Steps before the event are done; the object rows are those of the batch's last
        // step and `update_objects` sends what differs.
        let j = u64::from(stop / 4);
        self.step = first + j;
        self.record_object_loads = loads_last && j + 1 == k;
        let r = if stop % 4 == status::phase::PRE {
            schedule::finish_step(self, &st, false)
        } else {
            // The overlap guard fired in the force stage: finish the step, and the next
            // one's status check reports it, as step by step.
            let p = self.force_params();
            self.backend.stages().integrate_post(&p)?;
            self.step += 1;
            self.step()
        };
        self.record_object_loads = false;
        r
    }

    /// Launch parameters of a force stage: the stored ones, plus the load output when asked.
    pub(crate) fn force_params(&self) -> StepParams {
        let mut p = self.params;
        if self.record_object_loads && p.n_objects > 0 {
            p.flags |= flags::OBJECT_LOADS;
        }
        p
    }

    /// Poses and activity of the objects at time `t` (s); only changed rows go to the
    /// backend, so still objects cost nothing per step.
    pub(crate) fn update_objects(&mut self, t: f64) -> Result<(), Error> {
        let (mut lo, mut hi) = (usize::MAX, 0);
        for (k, row) in self.objects.iter_mut().enumerate() {
            if row.update(t) {
                lo = lo.min(k);
                hi = k + 1;
            }
        }
        if lo < hi {
            self.backend.stages().update_objects(lo, &self.objects[lo..hi])?;
        }
        Ok(())
    }

    /// The object rows in force (device coordinates; pose and activity of the last force
    /// stage).
    pub fn objects(&self) -> &[WallObject] {
        &self.objects
    }

    /// Force and torque of the particles on each object at the last force stage (needs
    /// [`Simulation::record_object_loads`]; zero otherwise). Torque about the object's
    /// rotation centre in device coordinates (`world.origin` subtracted).
    pub fn object_loads(&mut self) -> Result<Vec<ObjectLoad>, Error> {
        let p = self.params;
        if p.n == 0 {
            return Ok(vec![ObjectLoad::default(); p.n_objects as usize]);
        }
        self.backend.stages().object_loads(&p)
    }

    /// Particles in the simulation now (the scene's, less those removed by sinks, plus
    /// those inserted by sources).
    pub fn particle_count(&self) -> usize {
        self.params.n as usize
    }

    /// Total mass removed by all sinks so far (kg).
    pub fn removed_mass(&self) -> f64 {
        self.removed.iter().map(|t| t.mass_kg).sum()
    }

    /// Total mass inserted by all sources so far (kg).
    pub fn inserted_mass(&self) -> f64 {
        self.inserted.iter().map(|t| t.mass_kg).sum()
    }

    /// Particles inserted by all sources so far; their ids are `world.state.len() ..
    /// next_id`.
    pub fn inserted_count(&self) -> u64 {
        self.inserted.iter().map(|t| t.inserted).sum()
    }

    /// Removes the particles whose centres are in a sink (the first sink, in scene order,
    /// that holds a centre counts it) and returns how many went. The arrays are compacted
    /// on the host: the full state is read back in the backend's order, the rows of the
    /// removed particles dropped (contact history is keyed by partner id, so the rest
    /// keeps its springs), the buffers re-made for the new count and the neighbour lists
    /// rebuilt. The decision reads the device's Real positions only, so every backend that
    /// computes the same bits removes the same particles at the same step. The forces of
    /// the last force stage stay as computed (removed particles are normally in free fall
    /// below an orifice, touching nothing).
    pub fn apply_sinks(&mut self) -> Result<usize, Error> {
        let n = self.params.n as usize;
        if self.world.sinks.is_empty() || n == 0 {
            return Ok(0);
        }
        let st = self.backend.stages().download()?;
        let o = self.world.origin;
        let mut gone: Vec<(u32, usize, usize)> = Vec::new(); // (id, index, sink)
        for i in 0..n {
            let p = st.pos[i];
            let x = [o[0] + f64::from(p[0]), o[1] + f64::from(p[1]), o[2] + f64::from(p[2])];
            if let Some(k) = self.world.sinks.iter().position(|s| s.contains(x)) {
                gone.push((st.id[i], i, k));
            }
        }
        if gone.is_empty() {
            return Ok(0);
        }
        gone.sort_unstable();
        let mut drop = vec![false; n];
        for &(id, i, k) in &gone {
            drop[i] = true;
            let t = &mut self.removed[k];
            t.particles += 1;
            t.mass_kg += self.world.type_mass[st.type_of(i)];
            self.removed_ids.push(id);
        }
        let keep: Vec<usize> = (0..n).filter(|&i| !drop[i]).collect();
        let m = keep.len();
        if m == 0 {
            self.params.n = 0;
            return Ok(gone.len());
        }
        let full = self.backend.stages().save_state(&self.params)?;
        let kept = compact_state(&full, &keep, n, self.params.slots as usize, self.params.wall_rows());
        self.load_full(self.params_for(m), &kept)?;
        self.rebuild_lists()?;
        Ok(gone.len())
    }

    /// Inserts the particles the sources owe by now (see [`crate::scene::Source::scheduled`])
    /// and returns how many went in. Like [`Simulation::apply_sinks`], on the host: the
    /// state is read back in the backend's order, each new particle is placed at a random
    /// centre of its source's region where its bounding sphere overlaps no particle there
    /// (judged from the device's Real positions) nor one placed before it, the rows are
    /// appended (no contact history; velocity the source's, at rest in rotation; a random
    /// orientation for polyhedra), the buffers re-made for the larger count and the
    /// neighbour lists rebuilt. Every backend that computes the same bits inserts the same
    /// particles at the same step. A particle that finds no place in [`SOURCE_TRIES`]
    /// tries ends its source's batch for this check; the rest stays due (`pending`).
    /// Sources are served in scene order; ids continue from [`Simulation::next_id`].
    pub fn apply_sources(&mut self) -> Result<usize, Error> {
        if self.world.sources.is_empty() {
            return Ok(0);
        }
        let t = self.step as f64 * self.world.dt;
        let due: Vec<u64> = self
            .world
            .sources
            .iter()
            .zip(&self.inserted)
            .map(|(s, k)| s.scheduled(t).saturating_sub(k.inserted))
            .collect();
        if due.iter().all(|&d| d == 0) {
            return Ok(0);
        }
        let n = self.params.n as usize;
        let o = self.world.origin;
        let rmax = self.world.type_radius.iter().copied().fold(0.0, f64::max);
        let scene_x = |p: &[Real; 4]| -> [f64; 3] { std::array::from_fn(|d| o[d] + f64::from(p[d])) };
        // Particles that can reach into a region with something due.
        let mut packer = Packer::new(rmax);
        if n > 0 {
            let st = self.backend.stages().download()?;
            for p in &st.pos {
                let x = scene_x(p);
                let r = f64::from(p[3]);
                if self
                    .world
                    .sources
                    .iter()
                    .zip(&due)
                    .any(|(s, &d)| d > 0 && crate::scene::near_box(x, s.min, s.max, r))
                {
                    packer.add(x, r);
                }
            }
        }
        let mut rows: Vec<Fresh> = Vec::new();
        for (k, s) in self.world.sources.iter().enumerate() {
            let ti = self.world.source_types[k];
            let r = self.world.type_radius[ti];
            let lo: [f64; 3] = std::array::from_fn(|d| s.min[d] + r);
            let hi: [f64; 3] = std::array::from_fn(|d| (s.max[d] - r).max(lo[d]));
            let poly = self.world.type_shapes[ti].is_some();
            let tally = &mut self.inserted[k];
            let mut rng = SplitMix64::new(tally.rng);
            for _ in 0..due[k] {
                let mut found = None;
                for _ in 0..SOURCE_TRIES {
                    let x = crate::scene::uniform_in(&mut rng, lo, hi);
                    // The device's Real coordinates, and the scene position they stand for.
                    let xr: [Real; 3] = std::array::from_fn(|d| (x[d] - o[d]) as Real);
                    let xs: [f64; 3] = std::array::from_fn(|d| o[d] + f64::from(xr[d]));
                    if packer.fits(xs, r) {
                        found = Some((xr, xs));
                        break;
                    }
                }
                let Some((xr, xs)) = found else { break };
                packer.add(xs, r);
                let q = if poly {
                    let u: [f64; 3] = std::array::from_fn(|_| crate::scene::unit_interval(&mut rng));
                    crate::scene::rotation_from(u[0], u[1], u[2])
                } else {
                    [1.0, 0.0, 0.0, 0.0]
                };
                let id = self.next_id;
                self.next_id =
                    id.checked_add(1).ok_or_else(|| Error::Physics("sources: particle ids exhausted (2^32)".into()))?;
                let v = s.velocity;
                rows.push(Fresh {
                    pos: [xr[0], xr[1], xr[2], r as Real],
                    vel: [v[0] as Real, v[1] as Real, v[2] as Real, tag(ti as u32)],
                    orient: q.map(|c| c as Real),
                    id,
                });
                tally.inserted += 1;
                tally.mass_kg += self.world.type_mass[ti];
            }
            tally.rng = rng.state();
            tally.pending = s.scheduled(t).saturating_sub(tally.inserted);
        }
        if rows.is_empty() {
            return Ok(0);
        }
        let full = if n > 0 { self.backend.stages().save_state(&self.params)? } else { empty_state() };
        let grown = append_state(&full, &rows, n, self.params.slots as usize, self.params.wall_rows());
        self.load_full(self.params_for(n + rows.len()), &grown)?;
        self.rebuild_lists()?;
        Ok(rows.len())
    }

    /// The launch parameters in force, for `m` particles.
    pub(crate) fn params_for(&self, m: usize) -> StepParams {
        let mut params = self.params;
        params.n = m as u32;
        if params.part_stride == 1 {
            params.slot_stride = m as u32;
        } else {
            params.part_stride = params.slots;
        }
        params
    }

    /// Makes `full` (`params.n` particles, in the backend's order) the whole state: the
    /// world re-made for this count (buffers are allocated for its state's length; the
    /// geometry carries the objects' current poses) and the state loaded into it.
    pub(crate) fn load_full(&mut self, params: StepParams, full: &FullState) -> Result<(), Error> {
        // A copy of the world without its initial particles, which stay as they are.
        let initial = std::mem::take(&mut self.world.state);
        let mut world = self.world.clone();
        self.world.state = initial;
        world.state = HostState {
            pos: full.vec4[0].clone(),
            vel: full.vec4[1].clone(),
            omega: full.vec4[2].clone(),
            orient: full.vec4[9].clone(),
            id: full.id.clone(),
            force: full.vec4[5].clone(),
            torque: full.vec4[6].clone(),
        };
        world.params = params;
        world.geometry.objects[..self.objects.len()].copy_from_slice(&self.objects);
        let b = self.backend.stages();
        b.upload(&world)?;
        b.load_state(&params, full)?;
        self.params = params;
        Ok(())
    }

    /// Checks the state after the last step for NaN and deep overlaps: each step checks
    /// its integration and the force stage before it, so this adds the last force stage.
    /// Waits for the device; `blaze run` calls it before it writes anything.
    pub fn check_state(&mut self) -> Result<(), Error> {
        if self.params.n == 0 {
            return Ok(());
        }
        let now = self.backend.stages().read_status()?;
        self.check_status(&now, self.step)
    }

    /// `step`: the step whose integration the status reports.
    fn check_status(&mut self, st: &Status, step: u64) -> Result<(), Error> {
        if let Some(bad) = st.bad_particle() {
            return Err(non_finite(step, bad, "position or velocity"));
        }
        self.check_overlap(st)
    }

    fn check_overlap(&mut self, st: &Status) -> Result<(), Error> {
        let ratio = st.overlap_ratio();
        self.max_overlap_ratio = self.max_overlap_ratio.max(ratio);
        if st.overlap_too_deep() {
            let state = self.backend.stages().download()?;
            // An overlap past two radii (centres passed each other: no contact force made
            // it) with a particle moving more than half its radius per step: say that,
            // rather than an overlap of 1e28 radii.
            let dt = self.params.dt as f64;
            let per_step = |k: usize| {
                let v = state.vel[k][..3].iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt();
                (v, v * dt / state.pos[k][3] as f64)
            };
            let fastest = (0..state.len()).map(|k| (k, per_step(k))).max_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
            if let Some((k, (v, radii))) = fastest.filter(|f| f.1 .1 > 0.5 && ratio > 2.0) {
                return Err(Error::Unstable(format!(
                    "step {}: particle {} moves {radii:.3e} of its radius per step (speed {v:.3e} m/s, dt = {dt:.4e} s), \
                     too fast for any contact to hold (deepest overlap {ratio:.3e} of a radius); lower its speed or dt",
                    self.step, state.id[k]
                )));
            }
            let k = (0..state.len()).max_by(|&a, &b| state.force[a][3].total_cmp(&state.force[b][3])).unwrap_or(0);
            return Err(too_deep(self.step, state.id[k], ratio));
        }
        Ok(())
    }

    /// Broad phase: bounding box, grid, sort, reorder, neighbour lists (grown if full).
    fn rebuild_lists(&mut self) -> Result<(), Error> {
        let b = self.backend.stages();
        let [x0, y0, z0, x1, y1, z1] = status::BBOX_WORDS;
        b.reset_status(&[x0, y0, z0, x1, y1, z1, status::MAX_NEIGHBOURS])?;
        b.bbox(&self.params)?;
        let st = b.read_status()?;
        let lo: [Real; 3] = st.bbox_min.map(|b| ordered_to_f32(b) as Real);
        let hi: [Real; 3] = st.bbox_max.map(|b| ordered_to_f32(b) as Real);
        if lo.iter().chain(&hi).any(|x| !x.is_finite()) {
            // Caught here rather than a step later from the status: name the particle.
            let s = self.backend.stages().download()?;
            let k = (0..s.len()).find(|&k| s.pos[k][..3].iter().any(|x| !x.is_finite())).unwrap_or(0);
            return Err(non_finite(self.step + 1, s.id.get(k).copied().unwrap_or(0), "position"));
        }
        let grid = Grid::cover(lo, hi, self.world.cell_size(), self.params.n as usize);
        self.rebuild_on(grid)
    }

    /// The broad phase on a given grid: sort, reorder, neighbour lists (grown if full).
    /// A decomposed run ([`crate::decomp`]) passes the grid of all subdomains' particles,
    /// so every subdomain sorts by the cells the single-domain run would use.
    pub(crate) fn rebuild_on(&mut self, grid: Grid) -> Result<(), Error> {
        self.backend.stages().reset_status(&[status::MAX_NEIGHBOURS])?;
        self.params = grid.in_params(&self.params);
        let b = self.backend.stages();
        b.sort_and_list(&self.params)?;
        // Displacements count from the positions just sorted.
        b.reset_status(&status::DISP_WORDS)?;
        let mut needed = b.read_status()?.max_neighbours;
        while needed > self.params.slots {
            let old = self.params;
            self.params.slots = slots_for(needed);
            b.grow_slots(&old, &self.params)?;
            b.reset_status(&[status::MAX_NEIGHBOURS])?;
            b.list_again(&self.params)?;
            needed = b.read_status()?.max_neighbours;
        }
        self.rebuilds += 1;
        Ok(())
    }

    /// The wall time of one neighbour-list rebuild, done now with the device
    /// synchronised before and after (a rebuild is valid at any step: the lists only need
    /// to cover the skin). For benchmarks: what each rebuild costs a run.
    pub fn time_rebuild(&mut self) -> Result<Duration, Error> {
        self.check_state()?;
        let t = Instant::now();
        self.rebuild_lists()?;
        self.backend.stages().read_status()?;
        Ok(t.elapsed())
    }

    /// The current particle state, ordered by particle id, in scene coordinates.
    pub fn state(&mut self) -> Result<HostState, Error> {
        let mut s = self.state_relative()?;
        let o = self.world.origin;
        if o != [0.0; 3] {
            for p in &mut s.pos {
                for d in 0..3 {
                    p[d] = (p[d] as f64 + o[d]) as Real;
                }
            }
        }
        Ok(s)
    }

    /// The current state with positions relative to `world.origin` (the device's Real
    /// coordinates, exact), ordered by particle id.
    pub fn state_relative(&mut self) -> Result<HostState, Error> {
        if self.params.n == 0 {
            return Ok(HostState::default());
        }
        Ok(self.backend.stages().download()?.sorted_by_id())
    }

    /// Runs `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<Duration, Error> {
        let t = Instant::now();
        self.advance(n)?;
        self.check_state()?;
        Ok(t.elapsed())
    }
}

/// The rows `keep` (ascending indices of a state of `n` particles) of a full state:
/// per-particle arrays filtered, wall history (`row * n + i`) re-laid for the new count,
/// contact arrays (particle-major, `slots` per particle) filtered with neighbour indices
/// renumbered (a removed neighbour becomes index 0; the lists are rebuilt before use).
/// Refuses a world whose arrays ([`ArraySizes`], for its peak particle count and at least
/// [`crate::limits::MIN_MODEL_SLOTS`] slots) exceed what the backend has free, before
/// anything is allocated.
fn check_memory(world: &World, backend: &mut Backend, slots: u32) -> Result<(), Error> {
    let b = backend.stages();
    let mut p = world.params;
    p.n = u32::try_from(world.peak_particles()).unwrap_or(u32::MAX);
    p.slots = slots.max(crate::limits::MIN_MODEL_SLOTS);
    let need = ArraySizes::new(&p, b.sort_shape()).bytes() as u64;
    let place = if b.kind() == "cpu" { "host".to_string() } else { b.device_name() };
    crate::limits::check_fits(
        &format!("{}: holding the arrays of {} particles", world.name, p.n),
        need,
        b.free_memory()?,
        &place,
    )
    .map_err(Error::Physics)
}

/// What of a checkpoint depends on its scene, against the world rebuilt from it: the
/// launch parameters the scene fixes, and the type indices in the velocity records (the
/// host's type tables and the kernels index with them).
fn check_against_scene(ck: &Checkpoint, world: &World) -> Result<(), Error> {
    let (saved, now) = (ck.header.params.to_params((0, 0)), &world.params);
    let same = [
        ("planes", saved.n_planes == now.n_planes),
        ("objects", saved.n_objects == now.n_objects),
        ("flags", saved.flags == now.flags),
        ("integrator", saved.integrator == now.integrator),
        ("dt", saved.dt.to_bits() == now.dt.to_bits()),
        ("gravity", saved.gravity.map(Real::to_bits) == now.gravity.map(Real::to_bits)),
    ];
    if let Some((what, _)) = same.iter().find(|(_, ok)| !ok) {
        return Err(Error::Physics(format!(
            "checkpoint: its {what} differ from its scene's; the file is not one blaze wrote, run the scene again"
        )));
    }
    let types = world.type_mass.len() as u32;
    for (name, v) in [("vel", &ck.state.vec4[1]), ("vel_sync", &ck.state.vec4[3])] {
        if let Some(i) = v.iter().position(|r| untag(r[3]) >= types) {
            return Err(Error::Physics(format!(
                "checkpoint: particle {i} has type {} in {name}, its scene has {types} types; the file is not one blaze wrote, run the scene again",
                untag(v[i][3])
            )));
        }
    }
    Ok(())
}

fn compact_state(s: &FullState, keep: &[usize], n: usize, slots: usize, wall_rows: usize) -> FullState {
    let mut new_index = vec![0u32; n];
    for (j, &i) in keep.iter().enumerate() {
        new_index[i] = j as u32;
    }
    let vec4 = s
        .vec4
        .iter()
        .enumerate()
        .map(|(a, v)| {
            if FullState::VEC4_NAMES[a] == "wall_xi" {
                (0..wall_rows).flat_map(|r| keep.iter().map(move |&i| v[r * n + i])).collect()
            } else {
                keep.iter().map(|&i| v[i]).collect()
            }
        })
        .collect();
    let rows =
        |v: &[u32]| -> Vec<u32> { keep.iter().flat_map(|&i| v[i * slots..(i + 1) * slots].iter().copied()).collect() };
    let nbr = keep
        .iter()
        .flat_map(|&i| {
            s.nbr[i * slots..(i + 1) * slots].iter().map(|&j| new_index.get(j as usize).copied().unwrap_or(0))
        })
        .collect();
    debug_assert_eq!(s.id.len(), n);
    FullState {
        vec4,
        id: keep.iter().map(|&i| s.id[i]).collect(),
        count: keep.iter().map(|&i| s.count[i]).collect(),
        nbr,
        hist_id: rows(&s.hist_id),
        hist_xi: keep.iter().flat_map(|&i| s.hist_xi[i * slots..(i + 1) * slots].iter().copied()).collect(),
    }
}

/// A state of no particles (every array present and empty).
fn empty_state() -> FullState {
    FullState { vec4: vec![Vec::new(); FullState::VEC4_NAMES.len()], ..FullState::default() }
}

/// One particle a source inserts: its rows of the state arrays.
struct Fresh {
    pos: [Real; 4],
    vel: [Real; 4],
    orient: [Real; 4],
    id: u32,
}

/// A full state of `n` particles with `rows` appended after them: at rest in rotation,
/// no force of their own yet, the Verlet reference at the centre, no wall springs
/// (`row * n + i` re-laid for the new count), empty contact slots.
fn append_state(s: &FullState, rows: &[Fresh], n: usize, slots: usize, wall_rows: usize) -> FullState {
    let zero = [0.0 as Real; 4];
    let vec4 = s
        .vec4
        .iter()
        .enumerate()
        .map(|(a, v)| match FullState::VEC4_NAMES[a] {
            "wall_xi" => (0..wall_rows)
                .flat_map(|r| v[r * n..(r + 1) * n].iter().copied().chain(rows.iter().map(move |_| zero)))
                .collect(),
            name => v
                .iter()
                .copied()
                .chain(rows.iter().map(|f| match name {
                    "pos" | "x_ref" => f.pos,
                    "vel" | "vel_sync" => f.vel,
                    "orient" => f.orient,
                    _ => zero, // omega, omega_sync, force, torque
                }))
                .collect(),
        })
        .collect();
    let extra = rows.len() * slots;
    FullState {
        vec4,
        id: s.id.iter().copied().chain(rows.iter().map(|f| f.id)).collect(),
        count: s.count.iter().copied().chain(rows.iter().map(|_| 0)).collect(),
        nbr: s.nbr.iter().copied().chain(std::iter::repeat_n(0, extra)).collect(),
        hist_id: s.hist_id.iter().copied().chain(std::iter::repeat_n(u32::MAX, extra)).collect(),
        hist_xi: s.hist_xi.iter().copied().chain(std::iter::repeat_n(zero, extra)).collect(),
    }
}

/// The run stopped at `step`: particle `id` has a non-finite `what`.
pub(crate) fn non_finite(step: u64, id: u32, what: &str) -> Error {
    Error::Unstable(format!(
        "step {step}: particle {id} has a non-finite {what} (the run is unstable; \
         reduce dt, the stiffness or the initial velocities)"
    ))
}

/// The run stopped at `step`: particle `id` overlaps by `ratio` of its radius, beyond the guard.
pub(crate) fn too_deep(step: u64, id: u32, ratio: f32) -> Error {
    if step == 0 {
        // Before any step the time step cannot be the cause: the particle was placed there
        // (the scene checks walls and other particles, not objects).
        return Error::Unstable(format!(
            "step 0: particle {id} starts overlapping a neighbour, wall or object by {ratio:.2} of its radius (limit \
             {MAX_OVERLAP_RATIO}): it was placed inside an object or outside a container; move the fill region, the \
             particle or the object so that it starts clear"
        ));
    }
    Error::Unstable(format!(
        "step {step}: particle {id} overlaps a neighbour or wall by {ratio:.2} of its radius (limit {MAX_OVERLAP_RATIO}); \
         the time step is too large or the contacts too soft for these speeds"
    ))
}

/// The uniform grid of one rebuild.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Lower corner (m).
    pub origin: [Real; 3],
    /// Cell edge (m).
    pub cell: Real,
    /// Cells per axis.
    pub dims: [u32; 3],
}

impl Grid {
    /// The launch parameters `p` with this grid in force (what a rebuild on it sets).
    pub(crate) fn in_params(&self, p: &StepParams) -> StepParams {
        let mut p = *p;
        p.grid_origin = self.origin;
        p.inv_cell = 1.0 / self.cell;
        p.grid_dims = self.dims;
        p.n_cells = self.dims[0] * self.dims[1] * self.dims[2];
        p
    }

    /// Grid over the box `lo..hi` with cells of at least `cell`, coarsened when the box
    /// would need more than `max(4 n, 4096)` cells (a few particles flying far away must
    /// not exhaust memory; coarser cells only lengthen the candidate lists).
    pub fn cover(lo: [Real; 3], hi: [Real; 3], cell: Real, n: usize) -> Grid {
        let cap = (4 * n).max(4096) as f64;
        // A hair over the interaction range, so rounding never puts a neighbour two cells away.
        let mut h = cell as f64 * 1.0001;
        loop {
            let dims: [u32; 3] = std::array::from_fn(|d| {
                let span = ((hi[d] - lo[d]) as f64).max(0.0);
                let span = if span.is_finite() { span } else { 0.0 };
                ((span / h).floor().min((1u64 << 20) as f64) as u64 + 1).min(1 << 20) as u32
            });
            let total = dims.iter().map(|&d| d as f64).product::<f64>();
            if total <= cap {
                return Grid { origin: lo, cell: h as Real, dims };
            }
            h *= (total / cap).cbrt() * 1.01;
        }
    }
}

/// A single domain: its own status, its own lists.
impl StepHooks for Simulation {
    fn sim(&mut self) -> &mut Simulation {
        self
    }

    fn reduce(&mut self, local: Status) -> Result<Status, Error> {
        Ok(local)
    }

    fn check(&mut self, st: &Status, step: u64) -> Result<(), Error> {
        let t = Instant::now();
        let r = self.check_status(st, step);
        self.times.status += t.elapsed().as_secs_f64();
        r
    }

    fn rebuild(&mut self) -> Result<(), Error> {
        self.timed(|s| s.rebuild_lists(), |t| &mut t.broad_phase)
    }

    fn after_step(&mut self) -> Result<(), Error> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_box_and_is_capped() {
        let g = Grid::cover([0.0; 3], [1.0, 2.0, 0.5], 0.1, 10_000);
        // Cells are a hair larger than asked (see `cover`): 1.0 / 0.10001 -> 9 full cells + 1.
        assert_eq!(g.dims, [10, 20, 5]);
        let g = Grid::cover([0.0; 3], [1000.0, 1000.0, 1000.0], 0.01, 10);
        let cells: u64 = g.dims.iter().map(|&d| d as u64).product();
        assert!(cells <= 4096, "{:?}", g.dims);
        assert!(g.cell >= 0.01);
    }
}

/// Neighbour slots for lists of up to `needed` entries: 25% more (at least one), so that
/// a list that grows a little does not grow the arrays again. The first list build of a
/// world starts from no slots and sizes them so from its measured need (a packing
/// estimate would hold four times the six neighbours of a simple-cubic bed); a later
/// list that outgrows them grows them the same way.
pub fn slots_for(needed: u32) -> u32 {
    needed + (needed / 4).max(1)
}

/// Device bytes per particle of all the arrays of the pipeline for the launch parameters
/// `p` (particle count, neighbour slots, grid of the last rebuild) on a backend that
/// sorts in the shape `sort`: the sizes the backends allocate ([`ArraySizes`]), for
/// capacity planning and `blaze bench`.
pub fn bytes_per_particle(p: &StepParams, sort: SortShape) -> usize {
    ArraySizes::new(p, sort).bytes().div_ceil((p.n as usize).max(1))
}

/// How far two runs of the same world ended up apart.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Comparison {
    /// Steps run on each.
    pub steps: u64,
    /// Largest |x_a - x_b| over all particles and axes (m).
    pub max_position_diff: f64,
    /// Largest |v_a - v_b| (m/s).
    pub max_velocity_diff: f64,
    /// Particles whose state differs in any bit.
    pub differing_particles: usize,
    /// Every bit of positions, velocities, angular velocities and orientations equal.
    pub bitwise_equal: bool,
}

/// Compares two states of the same particles (ordered by id).
pub fn compare_states(a: &HostState, b: &HostState, steps: u64) -> Comparison {
    let (mut dx, mut dv, mut differ) = (0.0f64, 0.0f64, 0usize);
    for k in 0..a.len().min(b.len()) {
        let bits = |x: &[Real; 4]| x.map(Real::to_bits);
        if bits(&a.pos[k]) != bits(&b.pos[k])
            || bits(&a.vel[k]) != bits(&b.vel[k])
            || bits(&a.omega[k]) != bits(&b.omega[k])
            || a.orient.get(k).map(bits) != b.orient.get(k).map(bits)
        {
            differ += 1;
        }
        for d in 0..3 {
            dx = dx.max((a.pos[k][d] as f64 - b.pos[k][d] as f64).abs());
            dv = dv.max((a.vel[k][d] as f64 - b.vel[k][d] as f64).abs());
        }
    }
    let differ = differ + a.len().abs_diff(b.len());
    Comparison {
        steps,
        max_position_diff: dx,
        max_velocity_diff: dv,
        differing_particles: differ,
        bitwise_equal: differ == 0,
    }
}

/// Runs `steps` of the same world on two backends and compares the final states.
pub fn compare_backends(world: &World, a: Backend, b: Backend, steps: u64) -> Result<Comparison, Error> {
    let mut sa = Simulation::new(world.clone(), a)?;
    let mut sb = Simulation::new(world.clone(), b)?;
    sa.stage_timing = false;
    sb.stage_timing = false;
    sa.run_steps(steps)?;
    sb.run_steps(steps)?;
    Ok(compare_states(&sa.state()?, &sb.state()?, steps))
}
