//! Checkpoints: the full state of a run (particles in their current order, forces, Verlet
//! reference positions, plane springs, neighbour lists with contact history, grid, counters)
//! so that a resumed run continues with the same bits as one that was never stopped.
//!
//! The particle count may differ from the scene's (sinks removed some, sources inserted
//! some): the header carries the current count, the sinks' tallies and the sources'
//! progress and random state, and the ids of the removed particles follow the arrays.
//!
//! File layout: the magic `BLAZECKP`, the format version (u32 LE), the length of a JSON
//! header (u64 LE), the header (scene and its CRC-32, parameters, counters, sink and
//! source records, array lengths), then the arrays as little-endian floats of the build's
//! precision (`precision` in the header) and `u32`, in header order, then the removed ids
//! (`u32`), then the CRC-32 (u32 LE) of every byte before it. Reading verifies all of
//! these and the consistency of the arrays ([`Checkpoint::check`]): a damaged or edited
//! file is refused with one line, never loaded and never a panic. Written to a temporary
//! file, fsynced and renamed, so a crash mid-write never leaves a broken checkpoint.

use blaze_kernels::math::{tag, untag, Real};
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use blaze_kernels::params::StepParams;
use serde::{Deserialize, Serialize};

use crate::codec::{Reader, Writer};
use crate::error::Error;
use crate::io::IoError;

const MAGIC: &[u8; 8] = b"BLAZECKP";
/// Bumped whenever the layout or the meaning of a field changes; other versions are refused.
pub const FORMAT_VERSION: u32 = 5;

/// Particle and contact arrays in the current particle order. Contact arrays are
/// particle-major (`i * slots + s`) whatever layout the backend uses.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FullState {
    /// Records of 4 floats, in [`FullState::VEC4_NAMES`] order.
    pub vec4: Vec<Vec<[Real; 4]>>,
    /// Global ids.
    pub id: Vec<u32>,
    /// Neighbour counts.
    pub count: Vec<u32>,
    /// Neighbour indices.
    pub nbr: Vec<u32>,
    /// Partner ids of the history slots.
    pub hist_id: Vec<u32>,
    /// Tangential springs of the slots: each pair's as its lower-id partner sees it, the
    /// same in both partners' slots (format 4; before, each slot held its own side's).
    pub hist_xi: Vec<[Real; 4]>,
}

impl FullState {
    /// The per-particle four-lane arrays, in storage order.
    pub const VEC4_NAMES: [&'static str; 10] =
        ["pos", "vel", "omega", "vel_sync", "omega_sync", "force", "torque", "x_ref", "wall_xi", "orient"];
    /// Index of the wall springs in [`FullState::VEC4_NAMES`] (`row * n + i`, not one per
    /// particle).
    pub const WALL_XI: usize = 8;
}

const _: () = assert!(matches!(FullState::VEC4_NAMES[FullState::WALL_XI].as_bytes(), b"wall_xi"));

/// Converts contact arrays between a backend layout (`p.slot`) and particle-major.
pub fn relayout<T: Copy + Default>(v: &[T], p: &StepParams, to_particle_major: bool) -> Vec<T> {
    let (n, k) = (p.n as usize, p.slots as usize);
    let mut out = vec![T::default(); n * k];
    for i in 0..n {
        for s in 0..k {
            let (a, b) = (p.slot(i, s), i * k + s);
            if to_particle_major {
                out[b] = v[a];
            } else {
                out[a] = v[b];
            }
        }
    }
    out
}

/// The backends' history records (`Contacts::hist`: spring, partner id in w) as the
/// checkpoint's partner ids and springs (w = 0), in the same order.
pub(crate) fn split_history(hist: &[[Real; 4]]) -> (Vec<u32>, Vec<[Real; 4]>) {
    hist.iter().map(|h| (untag(h[3]), [h[0], h[1], h[2], 0.0])).unzip()
}

/// The inverse of [`split_history`].
pub(crate) fn merge_history(ids: &[u32], springs: &[[Real; 4]]) -> Vec<[Real; 4]> {
    ids.iter().zip(springs).map(|(&id, x)| [x[0], x[1], x[2], tag(id)]).collect()
}

/// `StepParams` as it goes into the header.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct ParamsRecord {
    n: u32,
    slots: u32,
    n_planes: u32,
    flags: u32,
    dt: Real,
    skin: Real,
    integrator: u32,
    n_cells: u32,
    gravity: [Real; 3],
    inv_cell: Real,
    grid_origin: [Real; 3],
    grid_dims: [u32; 3],
    /// Absent in checkpoints from before boundary objects: none.
    #[serde(default)]
    n_objects: u32,
    #[serde(default)]
    n_triangles: u32,
}

impl ParamsRecord {
    /// The scene's [`blaze_kernels::params::flags`].
    pub fn flags(&self) -> u32 {
        self.flags
    }
}

impl ParamsRecord {
    /// From launch parameters.
    pub fn from_params(p: &StepParams) -> Self {
        ParamsRecord {
            n: p.n,
            slots: p.slots,
            n_planes: p.n_planes,
            flags: p.flags,
            dt: p.dt,
            skin: p.skin,
            integrator: p.integrator,
            n_cells: p.n_cells,
            gravity: p.gravity,
            inv_cell: p.inv_cell,
            grid_origin: p.grid_origin,
            grid_dims: p.grid_dims,
            n_objects: p.n_objects,
            n_triangles: p.n_triangles,
        }
    }
    /// Launch parameters with the given contact layout.
    pub fn to_params(self, layout: (u32, u32)) -> StepParams {
        StepParams {
            n: self.n,
            slots: self.slots,
            n_planes: self.n_planes,
            flags: self.flags,
            dt: self.dt,
            skin: self.skin,
            integrator: self.integrator,
            n_cells: self.n_cells,
            gravity: self.gravity,
            inv_cell: self.inv_cell,
            grid_origin: self.grid_origin,
            slot_stride: layout.0,
            grid_dims: self.grid_dims,
            part_stride: layout.1,
            n_objects: self.n_objects,
            n_triangles: self.n_triangles,
            batch_step: 0,
            // Rebuilt from the scene with the mesh table: the caller sets it.
            n_mesh_cells: 0,
        }
    }
}

/// What one sink has removed (f64 masses as their bits: JSON need not round-trip them).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SinkRecord {
    /// Particles removed.
    pub particles: u64,
    /// `f64::to_bits` of their mass (kg).
    pub mass_kg_bits: u64,
}

/// How far one source has got.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SourceRecord {
    /// Particles inserted.
    pub inserted: u64,
    /// `f64::to_bits` of their mass (kg).
    pub mass_kg_bits: u64,
    /// Particles due at its last check that found no room (carried over).
    pub pending: u64,
    /// State of its random stream.
    pub rng: u64,
}

/// Everything a checkpoint holds besides the arrays.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Header {
    /// The scene, as JSON.
    pub scene: String,
    /// CRC-32 of `scene`, set by [`Checkpoint::new`]: a scene changed after that is
    /// refused on reading.
    pub scene_crc32: u32,
    /// The run accepted a large dt.
    pub allow_large_dt: bool,
    /// Launch parameters.
    pub params: ParamsRecord,
    /// Steps done.
    pub step: u64,
    /// Steps to run in total.
    pub total_steps: u64,
    /// Rebuilds done.
    pub rebuilds: u64,
    /// Largest overlap ratio so far.
    pub max_overlap_ratio: f32,
    /// Float type of the arrays, `f32` or `f64` (absent before the f64 build: `f32`).
    #[serde(default = "single")]
    pub precision: String,
    /// Id the next inserted particle gets (one more than the largest so far).
    pub next_id: u32,
    /// Per sink of the scene, what it has removed.
    pub sinks: Vec<SinkRecord>,
    /// Per source of the scene, its progress.
    pub sources: Vec<SourceRecord>,
    /// Lengths of the arrays that follow.
    lengths: Vec<usize>,
}

/// A checkpoint in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Scene, parameters and counters.
    pub header: Header,
    /// Arrays.
    pub state: FullState,
    /// Ids of the particles the sinks removed, in the order they went.
    pub removed_ids: Vec<u32>,
}

fn single() -> String {
    "f32".into()
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io(IoError::Io { path: path.to_path_buf(), source })
}

/// The CRC-32 of the embedded scene, which the header carries: it names an edited scene
/// as that rather than as a damaged file.
fn scene_crc(scene: &str) -> u32 {
    crc32fast::hash(scene.as_bytes())
}

impl Checkpoint {
    /// Assembles a checkpoint.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: String,
        allow_large_dt: bool,
        p: &StepParams,
        step: u64,
        total_steps: u64,
        rebuilds: u64,
        max_overlap_ratio: f32,
        state: FullState,
    ) -> Self {
        Checkpoint {
            header: Header {
                scene_crc32: scene_crc(&scene),
                scene,
                allow_large_dt,
                params: ParamsRecord::from_params(p),
                step,
                total_steps,
                rebuilds,
                max_overlap_ratio,
                precision: crate::PRECISION.into(),
                next_id: state.id.iter().max().map_or(0, |m| m + 1),
                sinks: Vec::new(),
                sources: Vec::new(),
                lengths: Vec::new(),
            },
            state,
            removed_ids: Vec::new(),
        }
    }

    /// The file's bytes (see the module's layout).
    pub fn to_bytes(&self) -> Result<Vec<u8>, Error> {
        let s = &self.state;
        let mut header = self.header.clone();
        header.lengths = s.vec4.iter().map(Vec::len).collect();
        header.lengths.extend([
            s.id.len(),
            s.count.len(),
            s.nbr.len(),
            s.hist_id.len(),
            s.hist_xi.len(),
            self.removed_ids.len(),
        ]);
        let json = serde_json::to_vec(&header).map_err(|e| Error::Physics(format!("checkpoint header: {e}")))?;
        let mut w = Writer::default();
        w.put_all(MAGIC).put(FORMAT_VERSION).put(json.len() as u64).put_all(&json);
        for v in &s.vec4 {
            w.put_all(v);
        }
        for v in [&s.id, &s.count, &s.nbr, &s.hist_id] {
            w.put_all(v);
        }
        w.put_all(&s.hist_xi).put_all(&self.removed_ids);
        let crc = crc32fast::hash(w.bytes());
        w.put(crc);
        Ok(w.into_bytes())
    }

    /// Writes atomically: temporary file, fsync, rename.
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        let buf = self.to_bytes()?;
        let tmp: PathBuf = path.with_extension("tmp");
        let mut f = File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(&buf).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(io_err(path))?;
        Ok(())
    }

    /// Reads and verifies a checkpoint: its format version, precision, checksum, scene
    /// hash and that every length and index in it fits the particle count (see
    /// [`Checkpoint::check`]), so that what it returns can be loaded without a panic.
    pub fn read(path: &Path) -> Result<Checkpoint, Error> {
        let mut bytes = Vec::new();
        File::open(path).and_then(|mut f| f.read_to_end(&mut bytes)).map_err(io_err(path))?;
        Self::from_bytes(&bytes).map_err(|e| match e {
            ReadError::Damaged(what) => Error::Physics(format!(
                "{}: not a valid blaze checkpoint ({what}); it cannot be resumed: use an earlier checkpoint or run the scene again",
                path.display()
            )),
            ReadError::Refused(what) => Error::Physics(format!("{}: {what}", path.display())),
        })
    }

    /// [`Checkpoint::read`] of bytes in memory.
    pub fn from_bytes(bytes: &[u8]) -> Result<Checkpoint, ReadError> {
        let damaged = |what: &str| ReadError::Damaged(what.to_string());
        let mut c = Reader::new(bytes);
        if c.take(MAGIC.len()) != Some(MAGIC) {
            return Err(damaged("wrong magic bytes"));
        }
        // The version before the checksum: a file of another version is refused as that.
        let version = c.get::<u32>().ok_or_else(|| damaged("truncated"))?;
        if version != FORMAT_VERSION {
            return Err(ReadError::Refused(format!(
                "checkpoint format version {version}, this blaze reads version {FORMAT_VERSION}; \
                 resume it with the blaze version that wrote it"
            )));
        }
        let Some(body_len) = bytes.len().checked_sub(4).filter(|&l| l >= c.position() + 8) else {
            return Err(damaged("truncated"));
        };
        let stored = Reader::new(&bytes[body_len..]).get::<u32>().ok_or_else(|| damaged("truncated"))?;
        if crc32fast::hash(&bytes[..body_len]) != stored {
            return Err(damaged("checksum mismatch: the file is damaged, truncated or has bytes appended"));
        }
        let mut c = Reader::new(&bytes[..body_len]);
        c.take(MAGIC.len() + size_of::<u32>());
        let hlen = c.get::<u64>().and_then(|l| usize::try_from(l).ok()).ok_or_else(|| damaged("truncated"))?;
        let header: Header = serde_json::from_slice(c.take(hlen).ok_or_else(|| damaged("truncated header"))?)
            .map_err(|e| damaged(&format!("header: {e}")))?;
        if header.precision != crate::PRECISION {
            return Err(ReadError::Refused(format!(
                "checkpoint written by an {} build of blaze, this one is {}; resume it with {}",
                header.precision,
                crate::PRECISION,
                if header.precision == "f64" { "a build made with `--features f64`" } else { "a default (f32) build" }
            )));
        }
        if scene_crc(&header.scene) != header.scene_crc32 {
            return Err(damaged("its embedded scene was edited (scene hash mismatch)"));
        }
        let l = &header.lengths;
        let k = FullState::VEC4_NAMES.len();
        if l.len() != k + 6 {
            return Err(damaged("array table"));
        }
        let truncated = || damaged("truncated arrays");
        let mut vec4 = Vec::with_capacity(k);
        for &len in &l[..k] {
            vec4.push(c.get_all::<[Real; 4]>(len).ok_or_else(truncated)?);
        }
        let id = c.get_all(l[k]).ok_or_else(truncated)?;
        let count = c.get_all(l[k + 1]).ok_or_else(truncated)?;
        let nbr = c.get_all(l[k + 2]).ok_or_else(truncated)?;
        let hist_id = c.get_all(l[k + 3]).ok_or_else(truncated)?;
        let hist_xi = c.get_all(l[k + 4]).ok_or_else(truncated)?;
        let removed_ids = c.get_all(l[k + 5]).ok_or_else(truncated)?;
        if c.remaining() != 0 {
            return Err(damaged(&format!("{} bytes after the arrays", c.remaining())));
        }
        let mut header = header;
        header.lengths.clear();
        let ck = Checkpoint { header, state: FullState { vec4, id, count, nbr, hist_id, hist_xi }, removed_ids };
        ck.check().map_err(|what| damaged(&what))?;
        Ok(ck)
    }

    /// That the arrays fit the header's particle count and slots, every neighbour index
    /// points at a particle, ids are unique and below `next_id`, the step is within the
    /// run and the grid's cell count is its dimensions' product: what a backend indexes
    /// with. What depends on the scene (type indices, planes, objects) is checked where
    /// the scene is rebuilt, [`crate::sim::Simulation::resume`].
    pub fn check(&self) -> Result<(), String> {
        let (h, s) = (&self.header, &self.state);
        let p = h.params.to_params((0, 0));
        let n = p.n as usize;
        if h.step > h.total_steps {
            return Err(format!("step {} is beyond the run's {} steps", h.step, h.total_steps));
        }
        let positive = |x: Real| x > 0.0 && x.is_finite();
        if !(positive(p.dt) && positive(p.inv_cell) && p.skin >= 0.0 && p.skin.is_finite()) {
            return Err("dt, skin or cell size out of range".into());
        }
        let cells = p.grid_dims.iter().try_fold(1u64, |a, &d| (d > 0).then(|| a.checked_mul(d as u64)).flatten());
        if cells != Some(p.n_cells as u64) {
            return Err(format!("grid of {:?} cells with {} in all", p.grid_dims, p.n_cells));
        }
        let slots = n.checked_mul(p.slots as usize).ok_or("slot count overflows")?;
        let wall = n.checked_mul(p.wall_rows()).ok_or("wall rows overflow")?;
        if s.vec4.len() != FullState::VEC4_NAMES.len() {
            return Err("wrong number of particle arrays".into());
        }
        for (a, v) in s.vec4.iter().enumerate() {
            let want = if a == FullState::WALL_XI { wall } else { n };
            if v.len() != want {
                return Err(format!("{} holds {} records, {want} expected", FullState::VEC4_NAMES[a], v.len()));
            }
            if let Some(i) = v.iter().position(|r| r[..3].iter().any(|x| !x.is_finite())) {
                return Err(format!("{} of particle {i} is not finite", FullState::VEC4_NAMES[a]));
            }
        }
        if let Some(i) = s.vec4[0].iter().position(|r| !(r[3] > 0.0 && r[3].is_finite())) {
            return Err(format!("radius of particle {i} is not positive"));
        }
        for (name, len, want) in [
            ("id", s.id.len(), n),
            ("count", s.count.len(), n),
            ("nbr", s.nbr.len(), slots),
            ("hist_id", s.hist_id.len(), slots),
            ("hist_xi", s.hist_xi.len(), slots),
        ] {
            if len != want {
                return Err(format!("{name} holds {len} entries, {want} expected"));
            }
        }
        if let Some(k) = s.hist_xi.iter().position(|r| r[..3].iter().any(|x| !x.is_finite())) {
            return Err(format!("contact spring {k} is not finite"));
        }
        for (i, &c) in s.count.iter().enumerate() {
            if c > p.slots {
                return Err(format!("particle {i} has {c} neighbours in {} slots", p.slots));
            }
            let listed = &s.nbr[i * p.slots as usize..][..c as usize];
            if let Some(j) = listed.iter().find(|&&j| j as usize >= n) {
                return Err(format!("particle {i} lists neighbour {j} of {n}"));
            }
        }
        let mut ids: Vec<u32> = s.id.iter().chain(&self.removed_ids).copied().collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("particle id {} appears twice", w[0]));
        }
        if ids.last().is_some_and(|&m| m >= h.next_id) {
            return Err(format!("particle id {} is not below the next id {}", ids[ids.len() - 1], h.next_id));
        }
        Ok(())
    }
}

/// Why bytes are not a checkpoint that can be resumed.
#[derive(Clone, Debug, PartialEq)]
pub enum ReadError {
    /// Damaged or inconsistent (checksum, lengths, indices).
    Damaged(String),
    /// Sound, but of another format version or precision.
    Refused(String),
}
