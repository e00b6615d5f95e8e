//! Checkpoints: the full state of a run (particles in their current order, forces, Verlet
//! reference positions, plane springs, neighbour lists with contact history, grid, counters)
//! so that a resumed run continues with the same bits as one that was never stopped.
//!
//! The particle count may differ from the scene's (sinks removed some, sources inserted
//! some): the header carries the current count, the sinks' tallies and the sources'
//! progress and random state, and the ids of the removed particles follow the arrays.
//!
//! File layout: the magic `BLAZECKP`, the format version (u32 LE), the length of a JSON
//! header (u64 LE), the header (scene, parameters, counters, sink and source records,
//! array lengths), then the arrays as little-endian floats of the build's precision
//! (`precision` in the header) and `u32`, in header order, then the removed ids (`u32`).
//! Written to a temporary file,
//! fsynced and renamed, so a crash mid-write never leaves a broken checkpoint.

use blaze_kernels::math::{tag, untag, Real};
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use blaze_kernels::params::StepParams;
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::io::IoError;

const MAGIC: &[u8; 8] = b"BLAZECKP";
/// Bumped whenever the layout or the meaning of a field changes; other versions are refused.
pub const FORMAT_VERSION: u32 = 4;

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

const R: usize = size_of::<Real>();

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io(IoError::Io { path: path.to_path_buf(), source })
}

impl Checkpoint {
    /// Assembles a checkpoint.
    #[allow(clippy::too_many_arguments)]
    pub fn new(scene: String, allow_large_dt: bool, p: &StepParams, step: u64, total_steps: u64, rebuilds: u64, max_overlap_ratio: f32, state: FullState) -> Self {
        Checkpoint {
            header: Header {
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

    /// Writes atomically: temporary file, fsync, rename.
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        let s = &self.state;
        let mut header = self.header.clone();
        header.lengths = s.vec4.iter().map(Vec::len).collect();
        header.lengths.extend([s.id.len(), s.count.len(), s.nbr.len(), s.hist_id.len(), s.hist_xi.len(), self.removed_ids.len()]);
        let json = serde_json::to_vec(&header).map_err(|e| Error::Physics(format!("checkpoint header: {e}")))?;
        let mut buf = Vec::with_capacity(json.len() + 64);
        buf.extend_from_slice(MAGIC);
        buf.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        buf.extend_from_slice(&(json.len() as u64).to_le_bytes());
        buf.extend_from_slice(&json);
        let put4 = |buf: &mut Vec<u8>, v: &[[Real; 4]]| v.iter().flatten().for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
        let putu = |buf: &mut Vec<u8>, v: &[u32]| v.iter().for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
        for v in &s.vec4 {
            put4(&mut buf, v);
        }
        for v in [&s.id, &s.count, &s.nbr, &s.hist_id] {
            putu(&mut buf, v);
        }
        put4(&mut buf, &s.hist_xi);
        putu(&mut buf, &self.removed_ids);
        let tmp: PathBuf = path.with_extension("tmp");
        let mut f = File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(&buf).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(io_err(path))?;
        Ok(())
    }

    /// Reads a checkpoint; refuses other format versions with a clear message.
    pub fn read(path: &Path) -> Result<Checkpoint, Error> {
        let mut bytes = Vec::new();
        File::open(path).and_then(|mut f| f.read_to_end(&mut bytes)).map_err(io_err(path))?;
        let bad = |what: &str| Error::Physics(format!("{}: not a valid blaze checkpoint ({what})", path.display()));
        if bytes.len() < 20 || &bytes[..8] != MAGIC {
            return Err(bad("wrong magic bytes"));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(Error::Physics(format!(
                "{}: checkpoint format version {version}, this blaze reads version {FORMAT_VERSION}; \
                 resume it with the blaze version that wrote it",
                path.display()
            )));
        }
        let hlen = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes")) as usize;
        let body = bytes.get(20..).ok_or_else(|| bad("truncated"))?;
        let header: Header = serde_json::from_slice(body.get(..hlen).ok_or_else(|| bad("truncated header"))?)
            .map_err(|e| bad(&format!("header: {e}")))?;
        if header.precision != crate::PRECISION {
            return Err(Error::Physics(format!(
                "{}: checkpoint written by an {} build of blaze, this one is {}; resume it with {}",
                path.display(),
                header.precision,
                crate::PRECISION,
                if header.precision == "f64" { "a build made with `--features f64`" } else { "a default (f32) build" }
            )));
        }
        let mut at = hlen;
        let l = &header.lengths;
        if l.len() != FullState::VEC4_NAMES.len() + 6 {
            return Err(bad("array table"));
        }
        let mut take = |bytes_len: usize| -> Result<&[u8], Error> {
            let s = body.get(at..at + bytes_len).ok_or_else(|| bad("truncated arrays"))?;
            at += bytes_len;
            Ok(s)
        };
        let f4 = |b: &[u8]| -> Vec<[Real; 4]> {
            b.chunks_exact(4 * R)
                .map(|c| std::array::from_fn(|k| Real::from_le_bytes(c[R * k..R * (k + 1)].try_into().expect("one float"))))
                .collect()
        };
        let u = |b: &[u8]| -> Vec<u32> { b.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes"))).collect() };
        let mut vec4 = Vec::new();
        for &len in &l[..FullState::VEC4_NAMES.len()] {
            vec4.push(f4(take(len * 4 * R)?));
        }
        let k = FullState::VEC4_NAMES.len();
        let id = u(take(l[k] * 4)?);
        let count = u(take(l[k + 1] * 4)?);
        let nbr = u(take(l[k + 2] * 4)?);
        let hist_id = u(take(l[k + 3] * 4)?);
        let hist_xi = f4(take(l[k + 4] * 4 * R)?);
        let removed_ids = u(take(l[k + 5] * 4)?);
        let mut header = header;
        header.lengths.clear();
        Ok(Checkpoint { header, state: FullState { vec4, id, count, nbr, hist_id, hist_xi }, removed_ids })
    }
}
