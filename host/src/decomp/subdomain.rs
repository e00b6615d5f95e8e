//! One rank of a decomposed run: a [`Simulation`] over the particles it owns and its
//! ghosts, stepped with the single domain's pipeline, with every decision that the single
//! domain takes from all particles (rebuild, grid, stability checks) reduced over ranks.

use std::collections::BTreeMap;
use std::time::Instant;

use blaze_kernels::broad_phase::{cell_coords, cell_index};
use blaze_kernels::math::{ordered_bounds, ordered_to_f32, Real, Vec3};
use blaze_kernels::params::StepParams;
use blaze_kernels::status;
use serde::Serialize;

use super::exchange::{Exchange, InProcess};
use super::halo::{ghost_ranks, HaloPlan};
use super::migrate::{assemble, Record};
use super::{balanced_layers, imbalanced, owner, slab_counts, DecompOptions, Slabs};
use crate::backend::{Backend, Status};
use crate::checkpoint::FullState;
use crate::codec::{Reader, Writer};
use crate::error::Error;
use crate::sim::schedule::{self, StepHooks};
use crate::sim::{non_finite, too_deep, Grid, Simulation};
use crate::world::{HostState, World};

/// What one rank has done so far (the counters the CLI prints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct DecompStats {
    /// This rank.
    pub rank: usize,
    /// Decomposition axis (0 x, 1 y, 2 z).
    pub axis: usize,
    /// Particles it owns now.
    pub owned: usize,
    /// Ghosts it holds now.
    pub ghosts: usize,
    /// Particles that arrived owned from another rank, summed over rebuilds.
    pub migrated_in: u64,
    /// Rebuilds at which load balancing moved a slab boundary (the same on every rank).
    pub boundary_moves: u64,
    /// Neighbour-list rebuilds (with re-partitioning), the initial one included.
    pub rebuilds: u64,
    /// Slab boundaries now (m, scene coordinates along the axis).
    pub cuts: Vec<f64>,
    /// Halo records sent per step now.
    pub halo_records: usize,
    /// Wall time of re-partitioning (s): bounding box, records, exchange, reload, lists.
    pub repartition_s: f64,
    /// Wall time of the halo refreshes (s).
    pub halo_s: f64,
}

/// One rank of a decomposed run.
pub struct Subdomain<E: Exchange> {
    /// The pipeline over this rank's particles (owned and ghosts, in the single domain's
    /// order of them).
    pub sim: Simulation,
    ex: E,
    opts: DecompOptions,
    slabs: Slabs,
    /// Layer boundaries on the grid of the last rebuild.
    bounds: Vec<u32>,
    owned: Vec<bool>,
    layer: Vec<u32>,
    tag: Vec<u64>,
    plan: HaloPlan,
    /// Particles of the whole run.
    total: usize,
    /// Counters.
    pub stats: DecompStats,
    /// The deepest overlap of the last reduced status, as [`Subdomain::deepest_owned`]
    /// over all ranks.
    deepest: u64,
}

/// Cell key and layer along `axis` of a centre on the grid of `p`.
fn cell_of(x: &[Real; 4], p: &StepParams, axis: usize) -> (u32, u32) {
    let c = cell_coords(Vec3::from4(*x), p);
    (cell_index(c, p.grid_dims), c[axis])
}

/// The bounding box of centres as the backends' `bbox` stage reduces it (ordered bits).
fn bbox_bits(pos: &[[Real; 4]]) -> ([u32; 3], [u32; 3]) {
    let (mut lo, mut hi) = ([u32::MAX; 3], [0u32; 3]);
    for x in pos {
        for d in 0..3 {
            let (a, b) = ordered_bounds(x[d]);
            lo[d] = lo[d].min(a);
            hi[d] = hi[d].max(b);
        }
    }
    (lo, hi)
}

/// An initial full state of the world's particles (what `Stages::upload` makes of them):
/// Verlet reference and synchronous velocities from the state, no forces, no springs.
fn initial_state(w: &World) -> FullState {
    let s = &w.state;
    let n = s.len();
    let zero = vec![[0.0 as Real; 4]; n];
    let vec4 = FullState::VEC4_NAMES
        .iter()
        .map(|&name| match name {
            "pos" | "x_ref" => s.pos.clone(),
            "vel" | "vel_sync" => s.vel.clone(),
            "omega" | "omega_sync" => s.omega.clone(),
            "orient" => s.orient.clone(),
            "wall_xi" => vec![[0.0; 4]; n * w.params.wall_rows()],
            _ => zero.clone(), // force, torque
        })
        .collect();
    FullState { vec4, id: s.id.clone(), count: vec![0; n], nbr: Vec::new(), hist_id: Vec::new(), hist_xi: Vec::new() }
}

impl<E: Exchange> Subdomain<E> {
    /// This rank's part of `world` on `backend`: the first grid from all particles, the
    /// slabs, this rank's owned particles and ghosts, their lists and first forces, and
    /// the ghosts refreshed. Every rank holds the scene, so none is sent.
    pub fn new(mut world: World, backend: Backend, ex: E, opts: &DecompOptions) -> Result<Self, Error> {
        opts.validate()?;
        if ex.size() != opts.domains {
            return Err(Error::Physics(format!(
                "--domains: {} asked, but the launcher started {} ranks",
                opts.domains,
                ex.size()
            )));
        }
        if !world.sinks.is_empty() || !world.sources.is_empty() {
            return Err(Error::Physics(
                "--domains: scenes with sinks or sources run on one domain only (they re-make the particle arrays on the host); use --domains 1".into(),
            ));
        }
        let total = world.state.len();
        if total == 0 {
            return Err(Error::Physics(
                "--domains: the scene starts without particles; a decomposed run needs some".into(),
            ));
        }
        let full = initial_state(&world);
        world.state = HostState::default();
        let (lo, hi) = bbox_bits(&full.vec4[0]);
        let grid = global_grid(lo, hi, &world, total)?;
        let span = |d: usize| ordered_to_f32(hi[d]) - ordered_to_f32(lo[d]);
        // The longest axis (the first of equals).
        let axis = (0..3).fold(0, |a, d| if span(d) > span(a) { d } else { a });
        let p = grid.in_params(&world.params);
        let mut recs: Vec<Record> = (0..total)
            .map(|i| {
                let mut r = Record::from_state(&full, i, total, 0);
                (r.key, r.layer) = cell_of(&full.vec4[0][i], &p, axis);
                r.tag = u64::from(full.id[i]);
                r
            })
            .collect();
        let mut hist = vec![0u64; grid.dims[axis] as usize];
        recs.iter().for_each(|r| hist[r.layer as usize] += 1);
        let k = opts.domains;
        let dims = grid.dims[axis];
        let bounds = match &opts.initial_cuts {
            Some(f) => {
                let mut b = vec![0u32];
                b.extend(f.iter().map(|&x| (x * f64::from(dims)).round() as u32));
                b.push(dims);
                for s in 1..b.len() {
                    b[s] = b[s].max(b[s - 1]);
                }
                b
            }
            None => balanced_layers(&hist, k),
        };
        let slabs = Slabs::from_layers(axis, &bounds, &grid);
        let rank = ex.rank();
        let width = opts.halo_layers;
        recs.retain_mut(|r| {
            r.owned = owner(&bounds, r.layer) == rank;
            r.owned || ghost_ranks(&bounds, r.layer, width).contains(&rank)
        });
        let sim = Simulation::on_backend(world, backend, 0, false)?;
        let mut d = Subdomain {
            sim,
            ex,
            opts: opts.clone(),
            slabs,
            bounds,
            owned: Vec::new(),
            layer: Vec::new(),
            tag: Vec::new(),
            plan: HaloPlan::default(),
            total,
            stats: DecompStats { rank, axis, ..DecompStats::default() },
            deepest: 0,
        };
        d.install(recs, grid)?;
        // The first forces, as `Simulation::new`.
        let n = d.sim.params.n;
        let mut st = Status::INIT;
        if n > 0 {
            let p = d.sim.force_params();
            let b = d.sim.backend.stages();
            b.reset_status(&[status::MAX_OVERLAP])?;
            b.force(&p)?;
            st = b.read_status()?;
        }
        let g = d.global_status(&st)?;
        d.check_global(&g, 0)?;
        d.refresh()?;
        Ok(d)
    }

    /// Makes `recs` this rank's particles on `grid`: laid out in the single domain's order,
    /// loaded, lists built; tags, ghost plan and counters updated.
    fn install(&mut self, recs: Vec<Record>, grid: Grid) -> Result<(), Error> {
        let slots = recs.iter().map(|r| r.hist.len()).max().unwrap_or(0).max(self.sim.params.slots as usize);
        let (recs, full, tags) = assemble(recs, slots);
        let m = recs.len();
        self.owned = recs.iter().map(|r| r.owned).collect();
        self.layer = recs.iter().map(|r| r.layer).collect();
        self.tag = tags;
        self.plan =
            HaloPlan::new(self.ex.rank(), &full.id, &self.layer, &self.owned, &self.bounds, self.opts.halo_layers);
        self.sim.params.slots = slots as u32;
        let params = grid.in_params(&self.sim.params_for(m));
        if m > 0 {
            self.sim.load_full(params, &full)?;
            self.sim.rebuild_on(grid)?;
        } else {
            self.sim.params = params;
        }
        self.stats.owned = self.owned.iter().filter(|&&o| o).count();
        self.stats.ghosts = self.plan.ghosts();
        self.stats.halo_records = self.plan.sent(&self.sim.params);
        self.stats.rebuilds += 1;
        let o = self.sim.world.origin[self.slabs.axis];
        self.stats.cuts = self.slabs.cuts.iter().map(|c| c + o).collect();
        Ok(())
    }

    /// The status words the single domain would read: displacement (largest, and its
    /// box) and overlap maxima, the lowest bad id, over all ranks (ghosts hold their
    /// owners' bits, so they change none), and the id of the particle with the deepest
    /// overlap.
    /// Keeps the deepest overlap's id for [`Self::check_global`].
    fn global_status(&mut self, st: &Status) -> Result<Status, Error> {
        let deepest = if st.overlap_too_deep() { self.deepest_owned()? } else { 0 };
        // One max-reduction: a minimum as the maximum of its complement.
        let [x, y, z] = st.disp_max;
        let [a, b, c] = st.disp_min.map(|w| u32::MAX - w);
        let mut v: Vec<u64> =
            [st.max_disp2, st.max_overlap, x, y, z, u32::MAX - st.bad_particle, a, b, c].map(u64::from).to_vec();
        v.push(deepest);
        self.ex.max_u64(&mut v)?;
        let w = |k: usize| v[k] as u32;
        let g = Status {
            max_disp2: w(0),
            max_overlap: w(1),
            disp_max: [w(2), w(3), w(4)],
            bad_particle: u32::MAX - w(5),
            disp_min: [u32::MAX - w(6), u32::MAX - w(7), u32::MAX - w(8)],
            ..*st
        };
        self.deepest = v[v.len() - 1];
        Ok(g)
    }

    /// (ratio as f32 bits << 32 | !id) of this rank's owned particle with the deepest
    /// overlap (a non-negative f32's bits order as the value).
    fn deepest_owned(&mut self) -> Result<u64, Error> {
        let s = self.sim.backend.stages().download()?;
        Ok((0..s.len())
            .filter(|&k| self.owned[k])
            .map(|k| u64::from(ratio_f32(s.force[k][3]).to_bits()) << 32 | u64::from(u32::MAX - s.id[k]))
            .max()
            .unwrap_or(0))
    }

    /// The single domain's checks on a reduced status ([`Self::global_status`]); `step`:
    /// the step it reports.
    fn check_global(&mut self, g: &Status, step: u64) -> Result<(), Error> {
        let deepest = self.deepest;
        if let Some(bad) = g.bad_particle() {
            return Err(non_finite(step, bad, "position or velocity"));
        }
        let ratio = g.overlap_ratio();
        self.sim.max_overlap_ratio = self.sim.max_overlap_ratio.max(ratio);
        if g.overlap_too_deep() {
            return Err(too_deep(self.sim.step, u32::MAX - (deepest as u32), ratio));
        }
        Ok(())
    }

    fn refresh(&mut self) -> Result<(), Error> {
        let t = Instant::now();
        let p = self.sim.params;
        if p.n > 0 || !self.plan.send.is_empty() {
            self.plan.refresh(self.sim.backend.stages(), &p, &mut self.ex)?;
        }
        self.stats.halo_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// One time step, the single domain's ([`crate::sim::schedule`]): the status reduced
    /// over the ranks, a re-partition for a rebuild, the halo refreshed after.
    pub fn step(&mut self) -> Result<(), Error> {
        schedule::step(self)
    }

    /// `n` steps.
    pub fn advance(&mut self, n: u64) -> Result<(), Error> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// The rebuild of a decomposed run: the global grid, load balancing, every owned
    /// particle sent to its (new) owner and to the ranks that hold it as a ghost, and the
    /// received particles installed in the single domain's order.
    fn repartition(&mut self) -> Result<(), Error> {
        let t = Instant::now();
        let mut p = self.sim.params;
        let n = p.n as usize;
        let b = self.sim.backend.stages();
        let mut lohi = [u32::MAX; 3].map(u64::from).into_iter().chain([0u64; 3]).collect::<Vec<_>>();
        let full = if n > 0 {
            b.reset_status(&status::BBOX_WORDS)?;
            b.bbox(&p)?;
            let st = b.read_status()?;
            for (k, w) in st.bbox_min.into_iter().chain(st.bbox_max).enumerate() {
                lohi[k] = u64::from(w);
            }
            b.save_state(&p)?
        } else {
            FullState::default()
        };
        // min(lo) as max(!lo): one reduction.
        for v in &mut lohi[..3] {
            *v = u64::from(u32::MAX) - *v;
        }
        self.ex.max_u64(&mut lohi)?;
        let lo = [0, 1, 2].map(|d| u32::MAX - lohi[d] as u32);
        let hi = [0, 1, 2].map(|d| lohi[3 + d] as u32);
        let grid = global_grid(lo, hi, &self.sim.world, self.total).map_err(|e| match e {
            Error::Unstable(m) => Error::Unstable(format!("step {}: {m}", self.sim.step + 1)),
            e => e,
        })?;
        p = grid.in_params(&p);
        let axis = self.slabs.axis;
        let slots = p.slots as usize;
        let mut mine: Vec<Record> = Vec::new();
        for i in (0..n).filter(|&i| self.owned[i]) {
            let mut r = Record::from_state(&full, i, n, slots);
            (r.key, r.layer) = cell_of(&full.vec4[0][i], &p, axis);
            r.tag = self.tag[i];
            mine.push(r);
        }
        // Load balance on the counts per layer of the new grid.
        let mut hist = vec![0u64; grid.dims[axis] as usize];
        mine.iter().for_each(|r| hist[r.layer as usize] += 1);
        self.ex.sum_u64(&mut hist)?;
        let k = self.ex.size();
        let mut bounds = self.slabs.layers(&grid);
        if imbalanced(&slab_counts(&hist, &bounds), self.opts.balance_tolerance) {
            let balanced = balanced_layers(&hist, k);
            if balanced != bounds {
                bounds = balanced;
                self.slabs = Slabs::from_layers(axis, &bounds, &grid);
                self.stats.boundary_moves += 1;
            }
        }
        // Each owned particle to its owner and to the ranks that hold it as a ghost.
        let rank = self.ex.rank();
        let mut out = vec![Writer::default(); k];
        for r in &mut mine {
            let o = owner(&bounds, r.layer);
            r.owned = true;
            r.encode(&mut out[o]);
            r.owned = false;
            for q in ghost_ranks(&bounds, r.layer, self.opts.halo_layers) {
                r.encode(&mut out[q]);
            }
        }
        drop(mine);
        let got = self.ex.all_to_all(out.into_iter().map(Writer::into_bytes).collect())?;
        let mut recs = Vec::new();
        for (q, msg) in got.iter().enumerate() {
            let rs = Record::decode_all(msg)?;
            if q != rank {
                self.stats.migrated_in += rs.iter().filter(|r| r.owned).count() as u64;
            }
            recs.extend(rs);
        }
        self.bounds = bounds;
        self.install(recs, grid)?;
        self.stats.repartition_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// All particles' state on rank 0 (ordered by id; `None` on the others), every rank's
    /// counters, and the largest overlap ratio of the run: the end of a run of one
    /// subdomain per process.
    pub fn gather_to_root(&mut self) -> Result<(Option<HostState>, Vec<DecompStats>, f32), Error> {
        let (h, _) = self.owned_state()?;
        let k = self.ex.size();
        let mut msg = Writer::default();
        let stats =
            serde_json::to_vec(&self.stats).map_err(|e| Error::Physics(format!("decomposition: counters: {e}")))?;
        msg.put(stats.len() as u64).put_all(&stats);
        for i in 0..h.len() {
            msg.put(h.id[i]).put_all(&[h.pos[i], h.vel[i], h.omega[i], h.orient[i], h.force[i], h.torque[i]]);
        }
        let mut out = vec![Vec::new(); k];
        out[0] = msg.into_bytes();
        let got = self.ex.all_to_all(out)?;
        let mut ratio = [u64::from(self.sim.max_overlap_ratio.to_bits())];
        self.ex.max_u64(&mut ratio)?;
        let ratio = f32::from_bits(ratio[0] as u32);
        if self.ex.rank() != 0 {
            return Ok((None, vec![self.stats.clone()], ratio));
        }
        let bad = || Error::Physics("decomposition: a final-state message is truncated".into());
        let mut all = HostState::default();
        let mut stats = Vec::new();
        for m in &got {
            let mut r = Reader::new(m);
            let len = r.get::<u64>().and_then(|l| usize::try_from(l).ok()).ok_or_else(bad)?;
            stats.push(
                serde_json::from_slice::<DecompStats>(r.take(len).ok_or_else(bad)?)
                    .map_err(|e| Error::Physics(format!("decomposition: counters: {e}")))?,
            );
            while r.remaining() > 0 {
                all.id.push(r.get::<u32>().ok_or_else(bad)?);
                let [pos, vel, omega, orient, force, torque] = r.get::<[[Real; 4]; 6]>().ok_or_else(bad)?;
                all.pos.push(pos);
                all.vel.push(vel);
                all.omega.push(omega);
                all.orient.push(orient);
                all.force.push(force);
                all.torque.push(torque);
            }
        }
        Ok((Some(all.sorted_by_id()), stats, ratio))
    }

    /// This rank's owned particles: their state (current order) and full state rows.
    pub fn owned_state(&mut self) -> Result<(HostState, FullState), Error> {
        let p = self.sim.params;
        if p.n == 0 {
            return Ok((HostState::default(), FullState::default()));
        }
        let b = self.sim.backend.stages();
        let s = b.download()?;
        let full = b.save_state(&p)?;
        let keep: Vec<usize> = (0..s.len()).filter(|&k| self.owned[k]).collect();
        let pick = |v: &[[Real; 4]]| keep.iter().map(|&k| v[k]).collect::<Vec<_>>();
        let host = HostState {
            pos: pick(&s.pos),
            vel: pick(&s.vel),
            omega: pick(&s.omega),
            orient: pick(&s.orient),
            id: keep.iter().map(|&k| s.id[k]).collect(),
            force: pick(&s.force),
            torque: pick(&s.torque),
        };
        let slots = p.slots as usize;
        // The contact rows with neighbour indices as partner ids (meaningful off this rank).
        let mut owned_full = FullState { vec4: Vec::new(), id: host.id.clone(), ..FullState::default() };
        for &k in &keep {
            let c = (full.count[k] as usize).min(slots);
            owned_full.count.push(c as u32);
            for s2 in 0..slots {
                let live = s2 < c;
                owned_full.nbr.push(if live { full.id[full.nbr[k * slots + s2] as usize] } else { u32::MAX });
                owned_full.hist_id.push(if live { full.hist_id[k * slots + s2] } else { u32::MAX });
                owned_full.hist_xi.push(if live { full.hist_xi[k * slots + s2] } else { [0.0; 4] });
            }
        }
        let n = s.len();
        for (a, v) in full.vec4.iter().enumerate() {
            owned_full.vec4.push(if FullState::VEC4_NAMES[a] == "wall_xi" {
                let rows = v.len() / n.max(1);
                (0..rows).flat_map(|r| keep.iter().map(move |&k| v[r * n + k])).collect()
            } else {
                pick(v)
            });
        }
        Ok((host, owned_full))
    }
}

/// An overlap ratio as f32 (the status words' precision in either build).
#[allow(clippy::unnecessary_cast)] // Real is f32 or f64 by feature
fn ratio_f32(x: Real) -> f32 {
    x as f32
}

/// The grid of a rebuild from the reduced bounding-box bits, as `Simulation::rebuild`.
fn global_grid(lo: [u32; 3], hi: [u32; 3], world: &World, total: usize) -> Result<Grid, Error> {
    let lo: [Real; 3] = lo.map(|b| ordered_to_f32(b) as Real);
    let hi: [Real; 3] = hi.map(|b| ordered_to_f32(b) as Real);
    if lo.iter().chain(&hi).any(|x| !x.is_finite()) {
        return Err(Error::Unstable(
            "a particle has a non-finite position (the run is unstable; reduce dt, the stiffness or the initial velocities)".into(),
        ));
    }
    Ok(Grid::cover(lo, hi, world.cell_size(), total))
}

/// Per particle id, its contact rows as (partner id, spring bits), in slot order: the
/// history of a full state whose `nbr` holds partner ids (as [`Subdomain::owned_state`]
/// gives) or indices (`by_index`, as a single-domain backend's `save_state` gives).
pub fn contacts_by_id(s: &FullState, by_index: bool) -> BTreeMap<u32, Vec<(u32, u32, [u64; 4])>> {
    let n = s.id.len();
    let slots = s.nbr.len().checked_div(n).unwrap_or(0);
    (0..n)
        .map(|i| {
            let c = (s.count[i] as usize).min(slots);
            let rows = (0..c)
                .map(|k| {
                    let j = s.nbr[i * slots + k];
                    let partner = if by_index { s.id[j as usize] } else { j };
                    (partner, s.hist_id[i * slots + k], s.hist_xi[i * slots + k].map(|x| x.to_bits() as u64))
                })
                .collect();
            (s.id[i], rows)
        })
        .collect()
}

/// A decomposed run of one process: the owned particles of all ranks together.
pub struct DecomposedRun {
    /// All particles, ordered by id.
    pub state: HostState,
    /// All particles' full-state rows (ordered by id; `nbr` holds partner ids).
    pub full: FullState,
    /// Per rank, its counters.
    pub stats: Vec<DecompStats>,
    /// Largest overlap ratio seen.
    pub max_overlap_ratio: f32,
    /// Wall time of the stepping (s), set-up excluded.
    pub step_s: f64,
}

/// Runs `world` for `steps` steps as `backends.len()` subdomains of one process, a thread
/// each connected by [`InProcess`]; the first error of any rank (by rank) is returned.
pub fn run_in_process(
    world: &World,
    opts: &DecompOptions,
    steps: u64,
    backends: Vec<Backend>,
) -> Result<DecomposedRun, Error> {
    opts.validate()?;
    run_with(world, opts, steps, backends, InProcess::group(opts.domains))
}

/// As [`run_in_process`] with the given transport, rank `k` on `backends[k]` with
/// `exchanges[k]`.
pub fn run_with<E: Exchange>(
    world: &World,
    opts: &DecompOptions,
    steps: u64,
    backends: Vec<Backend>,
    exchanges: Vec<E>,
) -> Result<DecomposedRun, Error> {
    opts.validate()?;
    if backends.len() != opts.domains || exchanges.len() != opts.domains {
        return Err(Error::Physics(format!(
            "--domains: {} subdomains need as many backends, got {}",
            opts.domains,
            backends.len()
        )));
    }
    type Out = (HostState, FullState, DecompStats, f32, f64);
    let results: Vec<Result<Out, Error>> = std::thread::scope(|s| {
        let handles: Vec<_> = exchanges
            .into_iter()
            .zip(backends)
            .map(|(ex, backend)| {
                let world = world.clone();
                s.spawn(move || -> Result<Out, Error> {
                    let mut d = Subdomain::new(world, backend, ex, opts)?;
                    let t = Instant::now();
                    d.advance(steps)?;
                    let step_s = t.elapsed().as_secs_f64();
                    let (h, f) = d.owned_state()?;
                    Ok((h, f, d.stats.clone(), d.sim.max_overlap_ratio, step_s))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| Err(Error::Physics("decomposition: a subdomain thread panicked".into())))
            })
            .collect()
    });
    // A rank that failed first makes the others fail with "stopped": report the cause.
    let mut outs = Vec::new();
    let mut first_err = None;
    for r in results {
        match r {
            Ok(o) => outs.push(o),
            Err(e) => {
                let secondary = e.to_string().contains("(see its error)");
                if first_err.as_ref().is_none_or(|(sec, _)| *sec && !secondary) {
                    first_err = Some((secondary, e));
                }
            }
        }
    }
    if let Some((_, e)) = first_err {
        return Err(e);
    }
    let mut all: Vec<(u32, usize, usize)> = Vec::new(); // (id, rank, index)
    for (r, o) in outs.iter().enumerate() {
        all.extend(o.0.id.iter().enumerate().map(|(k, &id)| (id, r, k)));
    }
    all.sort_unstable();
    let total = world.state.len();
    if all.len() != total || all.windows(2).any(|w| w[0].0 == w[1].0) {
        return Err(Error::Physics(format!(
            "decomposition: the ranks own {} particles, the scene has {total}",
            all.len()
        )));
    }
    let pick = |f: fn(&HostState) -> &Vec<[Real; 4]>| all.iter().map(|&(_, r, k)| f(&outs[r].0)[k]).collect::<Vec<_>>();
    let state = HostState {
        pos: pick(|s| &s.pos),
        vel: pick(|s| &s.vel),
        omega: pick(|s| &s.omega),
        orient: pick(|s| &s.orient),
        id: all.iter().map(|a| a.0).collect(),
        force: pick(|s| &s.force),
        torque: pick(|s| &s.torque),
    };
    let full = merge_full(&outs.iter().map(|o| &o.1).collect::<Vec<_>>(), &all);
    Ok(DecomposedRun {
        state,
        full,
        stats: outs.iter().map(|o| o.2.clone()).collect(),
        max_overlap_ratio: outs.iter().map(|o| o.3).fold(0.0, f32::max),
        step_s: outs.iter().map(|o| o.4).fold(0.0, f64::max),
    })
}

/// The owned full states of all ranks as one, rows in the order `all` (id, rank, index).
fn merge_full(parts: &[&FullState], all: &[(u32, usize, usize)]) -> FullState {
    let slots = parts.iter().map(|s| if s.id.is_empty() { 0 } else { s.nbr.len() / s.id.len() }).max().unwrap_or(0);
    let mut f = FullState { vec4: vec![Vec::new(); FullState::VEC4_NAMES.len()], ..FullState::default() };
    let wall = FullState::WALL_XI;
    let rows = parts.iter().find(|s| !s.id.is_empty()).map_or(0, |s| s.vec4[wall].len() / s.id.len());
    for &(id, r, k) in all {
        let s = parts[r];
        let sl = s.nbr.len() / s.id.len();
        f.id.push(id);
        f.count.push(s.count[k]);
        for a in 0..FullState::VEC4_NAMES.len() {
            if a != wall {
                f.vec4[a].push(s.vec4[a][k]);
            }
        }
        for x in 0..slots {
            let live = x < sl;
            f.nbr.push(if live { s.nbr[k * sl + x] } else { u32::MAX });
            f.hist_id.push(if live { s.hist_id[k * sl + x] } else { u32::MAX });
            f.hist_xi.push(if live { s.hist_xi[k * sl + x] } else { [0.0; 4] });
        }
    }
    f.vec4[wall] = (0..rows)
        .flat_map(|row| all.iter().map(move |&(_, r, k)| parts[r].vec4[wall][row * parts[r].id.len() + k]))
        .collect();
    f
}

/// A subdomain steps as the single domain, with the status over all ranks.
impl<E: Exchange> StepHooks for Subdomain<E> {
    fn sim(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    fn reduce(&mut self, local: Status) -> Result<Status, Error> {
        self.global_status(&local)
    }

    fn check(&mut self, st: &Status, step: u64) -> Result<(), Error> {
        self.check_global(st, step)
    }

    fn rebuild(&mut self) -> Result<(), Error> {
        self.repartition()
    }

    fn after_step(&mut self) -> Result<(), Error> {
        self.refresh()
    }
}
