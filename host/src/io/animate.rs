//! A run's snapshots as an animation: an animated GIF, or a numbered PNG series for a video
//! encoder.
//!
//! [`animate_run`] reads the snapshot list of a run directory (`particles.pvd`, or
//! `snapshots/*.vtu` by step when there is none), renders every `stride`-th snapshot like
//! [`render::render_snapshot_png`] but in memory, with one camera and one colour scale for
//! the whole sequence (the camera framed on the union of all rendered snapshots' spheres and
//! the walls' box; the speed or id colour bar fixed to its range over those snapshots), and
//! writes a looping GIF (colours quantised per frame with NeuQuant) and/or
//! `frame_000000.png`, `frame_000001.png`, ... numbered from 0 without gaps, so that
//!
//! ```sh
//! ffmpeg -framerate 25 -i DIR/frame_%06d.png -pix_fmt yuv420p out.mp4
//! ```
//!
//! makes an MP4 (yuv420p needs even sides: use an even `width` and `height`).
//!
//! Snapshots are read twice (bounds and colour range first, then the frames) unless they fit
//! a memory budget; frames are rendered and encoded a few at a time in parallel, so memory
//! stays bounded for long runs.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use tiny_skia::Pixmap;

use super::render::{self, particle_extent, render_snapshot_pixmap, Camera, ColorBy, RenderOptions};
use super::vtk::read::{self, read_snapshot_vtu, read_walls_vtp, SnapshotData};
use super::{write_atomic, IoError};

/// What [`animate_run`] draws and writes.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimateOptions {
    /// Frame width, pixels (16..=16384; even for yuv420p video).
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// What the sphere colours show.
    pub color: ColorBy,
    /// GIF frame rate, frames per second, in [0.01, 50] (GIF delays are in 1/100 s and
    /// viewers slow down anything under 2/100 s). Unused for a PNG series only.
    pub fps: f64,
    /// Render every `stride`-th snapshot (1 = all), starting with the first.
    pub stride: usize,
    /// `false`: `out` is the GIF file. `true`: `out` is a directory that receives
    /// `frame_%06d.png`, numbered from 0 (stale `frame_NNNNNN.png` beyond the last frame are
    /// removed, so the series stays consecutive).
    pub png_series: bool,
    /// With `png_series`: also write a GIF here, from the same frames (one rendering pass).
    pub also_gif: Option<PathBuf>,
}

impl Default for AnimateOptions {
    fn default() -> Self {
        AnimateOptions {
            width: 640,
            height: 480,
            color: ColorBy::Velocity,
            fps: 20.0,
            stride: 1,
            png_series: false,
            also_gif: None,
        }
    }
}

/// What [`animate_run`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimateReport {
    /// Snapshots the run directory lists.
    pub snapshots: usize,
    /// The `.vtu` of each frame, in frame order.
    pub sources: Vec<PathBuf>,
    /// The GIF written, if any.
    pub gif: Option<PathBuf>,
    /// The PNGs written, in frame order (empty without `png_series`).
    pub pngs: Vec<PathBuf>,
    /// The walls drawn (`RUN_DIR/walls.vtp`), if there were any.
    pub walls: Option<PathBuf>,
    /// The box the camera frames: all rendered snapshots' spheres and the walls' box.
    pub view_box: ([f64; 3], [f64; 3]),
    /// The one camera of every frame.
    pub camera: Camera,
    /// The fixed colour bar (min, max): speed (m/s) or id; `None` for type colouring.
    pub color_range: Option<(f64, f64)>,
}

/// NeuQuant sampling factor (1 best .. 30 fastest); 10 is the gif crate's recommended
/// compromise. Frames are smooth shaded spheres on a flat background: fine at 10.
const GIF_SPEED: i32 = 10;
/// Snapshots kept in memory between the two passes while their arrays fit this.
const KEEP_BYTES: usize = 512 << 20;

/// The GIF encoder over [`write_atomic`]'s temporary file.
type GifEncoder<'a> = gif::Encoder<&'a mut std::io::BufWriter<std::fs::File>>;

/// One snapshot of the run: its file and, from the `.pvd`, its time.
struct Entry {
    path: PathBuf,
    time: Option<f64>,
}

/// Renders the snapshots of `run_dir` as one animation (see the module docs and
/// [`AnimateOptions`]). Errors name the file or directory they are about: a run directory
/// without snapshots, an unreadable snapshot or `walls.vtp`, bad options, a failed write.
pub fn animate_run(run_dir: &Path, out: &Path, opts: &AnimateOptions) -> Result<AnimateReport, IoError> {
    let invalid = |path: &Path, reason: String| IoError::InvalidInput { path: path.to_path_buf(), reason };
    if opts.stride == 0 {
        return Err(invalid(out, "stride must be at least 1".into()));
    }
    let gif_path: Option<&Path> = if opts.png_series { opts.also_gif.as_deref() } else { Some(out) };
    if let Some(g) = gif_path {
        if !(opts.fps.is_finite() && (0.01..=50.0).contains(&opts.fps)) {
            return Err(invalid(g, format!("fps must be in [0.01, 50] (GIF delays are in 1/100 s), got {}", opts.fps)));
        }
        if opts.width > u16::MAX as u32 || opts.height > u16::MAX as u32 {
            return Err(invalid(g, "GIF frames are at most 65535 pixels a side".into()));
        }
    }
    let rop = RenderOptions { width: opts.width, height: opts.height, color: opts.color, camera: None };

    let entries = list_snapshots(run_dir)?;
    let snapshots = entries.len();
    let chosen: Vec<&Entry> = entries.iter().step_by(opts.stride).collect();

    let walls_path = run_dir.join("walls.vtp");
    let walls = if walls_path.is_file() { Some(read_walls_vtp(&walls_path)?) } else { None };
    let (planes, wall_box) = match &walls {
        Some(w) => (w.planes.as_slice(), w.bounds),
        None => (&[][..], None),
    };

    // Pass 1: the union of the spheres' extents and the colour range over the sequence.
    let chunk = (2 * rayon::current_num_threads()).max(4);
    let mut kept: Vec<Option<SnapshotData>> = Vec::with_capacity(chosen.len());
    let mut kept_bytes = 0usize;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut vmax = 0.0f64;
    let (mut id_lo, mut id_hi) = (u32::MAX, 0u32);
    let mut first: Option<SnapshotData> = None;
    for group in chosen.chunks(chunk) {
        let datas: Vec<SnapshotData> = group.par_iter().map(|e| read_entry(e)).collect::<Result<_, _>>()?;
        for d in datas {
            let (a, b) = particle_extent(&d.as_snapshot());
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
            vmax = d
                .vel
                .iter()
                .map(|v| {
                    let (x, y, z) = (v[0] as f64, v[1] as f64, v[2] as f64);
                    (x * x + y * y + z * z).sqrt()
                })
                .filter(|s| s.is_finite())
                .fold(vmax, f64::max);
            for &i in &d.ids {
                id_lo = id_lo.min(i);
                id_hi = id_hi.max(i);
            }
            if first.is_none() {
                first = Some(d.clone());
            }
            let bytes = d.pos.len() * (3 * 16 + 8);
            if kept_bytes + bytes <= KEEP_BYTES {
                kept_bytes += bytes;
                kept.push(Some(d));
            } else {
                kept.push(None);
            }
        }
    }
    // The objects' surfaces at the start frame the view too (a drum around the particles).
    let objects_path = run_dir.join("objects.vtp");
    if objects_path.is_file() {
        for o in read::read_objects_vtp(&objects_path)? {
            for v in o.verts.iter().filter(|v| v.iter().all(|x| x.is_finite())) {
                for k in 0..3 {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
        }
    }
    let has_ext = (0..3).all(|k| lo[k] <= hi[k]);
    let view_box = match (wall_box, has_ext) {
        (Some((a, b)), true) => {
            ([a[0].min(lo[0]), a[1].min(lo[1]), a[2].min(lo[2])], [b[0].max(hi[0]), b[1].max(hi[1]), b[2].max(hi[2])])
        }
        (Some(b), false) => b,
        (None, true) => (lo, hi),
        (None, false) => ([0.0; 3], [1.0; 3]),
    };
    let color_range = match opts.color {
        ColorBy::Velocity => Some((0.0, vmax)),
        ColorBy::Id if id_lo <= id_hi => Some((id_lo as f64, id_hi as f64)),
        ColorBy::Id => Some((0.0, 0.0)),
        ColorBy::Type => None,
    };
    let first = first.expect("list_snapshots returns at least one snapshot");
    let camera = render::fit_camera(view_box.0, view_box.1, &first.as_snapshot(), &rop, color_range);
    let rop = RenderOptions { camera: Some(camera), ..rop };

    // Pass 2: render, encode, write; a chunk of frames at a time.
    let (w, h) = (opts.width, opts.height);
    let render_one = |i: usize| -> Result<Pixmap, IoError> {
        let owned;
        let d = match &kept[i] {
            Some(d) => d,
            None => {
                owned = read_entry(chosen[i])?;
                &owned
            }
        };
        let meshes = render::Meshes::for_snapshot(&chosen[i].path)?;
        render_snapshot_pixmap(&chosen[i].path, &d.as_snapshot(), planes, wall_box, &meshes, &rop, color_range)
    };
    let frame_name = |i: usize| out.join(format!("frame_{i:06}.png"));
    let mut pngs = Vec::new();
    if opts.png_series {
        std::fs::create_dir_all(out).map_err(|source| IoError::CreateDir { path: out.to_path_buf(), source })?;
    }
    let n = chosen.len();
    let mut write_frames = |mut gif: Option<(&Path, &mut GifEncoder)>| -> Result<(), IoError> {
        for start in (0..n).step_by(chunk) {
            let idx: Vec<usize> = (start..(start + chunk).min(n)).collect();
            let pixmaps: Vec<Pixmap> = idx.par_iter().map(|&i| render_one(i)).collect::<Result<_, _>>()?;
            if opts.png_series {
                idx.par_iter().zip(&pixmaps).try_for_each(|(&i, pix)| render::write_png(&frame_name(i), pix))?;
                pngs.extend(idx.iter().map(|&i| frame_name(i)));
            }
            if let Some((path, enc)) = gif.as_mut() {
                let frames: Vec<gif::Frame<'static>> = idx
                    .par_iter()
                    .zip(pixmaps)
                    .map(|(&i, pix)| {
                        let mut rgba = pix.take();
                        let mut f = gif::Frame::from_rgba_speed(w as u16, h as u16, &mut rgba, GIF_SPEED);
                        f.delay = gif_delay(i, opts.fps);
                        f
                    })
                    .collect();
                for f in &frames {
                    enc.write_frame(f).map_err(|e| gif_error(path, e))?;
                }
            }
        }
        Ok(())
    };
    match gif_path {
        Some(path) => write_atomic(path, false, |bw| {
            let mut enc = gif::Encoder::new(bw, w as u16, h as u16, &[]).map_err(|e| gif_error(path, e))?;
            enc.set_repeat(gif::Repeat::Infinite).map_err(|e| gif_error(path, e))?;
            write_frames(Some((path, &mut enc)))?;
            enc.into_inner().map_err(|e| gif_error(path, e))?;
            Ok(())
        })?,
        None => write_frames(None)?,
    }
    if opts.png_series {
        remove_stale_frames(out, n)?;
    }

    Ok(AnimateReport {
        snapshots,
        sources: chosen.iter().map(|e| e.path.clone()).collect(),
        gif: gif_path.map(Path::to_path_buf),
        pngs,
        walls: walls.is_some().then_some(walls_path),
        view_box,
        camera,
        color_range,
    })
}

/// Delay of frame `i` in 1/100 s: the rounded cumulative times' difference, so the average
/// rate is `fps` even where 100 / fps is not whole (30 fps: 3, 3, 4, 3, 3, 4, ...).
fn gif_delay(i: usize, fps: f64) -> u16 {
    let at = |k: usize| (100.0 * k as f64 / fps).round();
    (at(i + 1) - at(i)).clamp(1.0, u16::MAX as f64) as u16
}

fn gif_error(path: &Path, e: gif::EncodingError) -> IoError {
    match e {
        gif::EncodingError::Io(source) => IoError::io(path, source),
        e => IoError::io(path, std::io::Error::other(format!("GIF encoding: {e}"))),
    }
}

fn read_entry(e: &Entry) -> Result<SnapshotData, IoError> {
    let mut d = read_snapshot_vtu(&e.path)?;
    if let Some(t) = e.time {
        d.time = t;
    }
    Ok(d)
}

/// The run's snapshots in time order: the `particles.pvd` entries (sorted by `timestep`,
/// stable), or, without a `.pvd` or with an empty one, `snapshots/*.vtu` by the step in the
/// name (`particles_000500.vtu`; names without one last, by name).
fn list_snapshots(run_dir: &Path) -> Result<Vec<Entry>, IoError> {
    if !run_dir.is_dir() {
        return Err(IoError::InvalidInput {
            path: run_dir.to_path_buf(),
            reason: "not a run directory (no such directory)".into(),
        });
    }
    let pvd = run_dir.join("particles.pvd");
    let mut entries = Vec::new();
    if pvd.is_file() {
        let text = std::fs::read_to_string(&pvd).map_err(|e| IoError::io(&pvd, e))?;
        for line in text.lines().filter(|l| l.contains("<DataSet")) {
            let Some(file) = read::xml_attr(line, "file") else {
                continue;
            };
            let time = read::xml_attr(line, "timestep").and_then(|t| t.parse::<f64>().ok());
            entries.push(Entry { path: run_dir.join(xml_unescape(file)), time });
        }
        entries.sort_by(|a, b| a.time.unwrap_or(f64::INFINITY).total_cmp(&b.time.unwrap_or(f64::INFINITY)));
    }
    if entries.is_empty() {
        let snaps = run_dir.join("snapshots");
        if let Ok(rd) = std::fs::read_dir(&snaps) {
            let mut found: Vec<(u64, String, PathBuf)> = Vec::new();
            for e in rd {
                let p = e.map_err(|e| IoError::io(&snaps, e))?.path();
                let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
                    continue;
                };
                if name.starts_with('.') || !name.ends_with(".vtu") || !p.is_file() {
                    continue;
                }
                let stem = &name[..name.len() - 4];
                let step = stem
                    .rsplit('_')
                    .next()
                    .filter(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
                    .and_then(|d| d.parse().ok())
                    .unwrap_or(u64::MAX);
                found.push((step, name.to_string(), p));
            }
            found.sort();
            entries = found.into_iter().map(|(_, _, path)| Entry { path, time: None }).collect();
        }
    }
    if entries.is_empty() {
        return Err(IoError::InvalidInput {
            path: run_dir.to_path_buf(),
            reason: "no snapshots: no particles.pvd entries and no snapshots/*.vtu".into(),
        });
    }
    Ok(entries)
}

fn xml_unescape(s: &str) -> String {
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

/// Removes `frame_NNNNNN.png` files in `dir` numbered `n` or above (left by a longer earlier
/// series), so the series is exactly frames 0..n.
fn remove_stale_frames(dir: &Path, n: usize) -> Result<(), IoError> {
    let rd = std::fs::read_dir(dir).map_err(|e| IoError::io(dir, e))?;
    for e in rd {
        let p = e.map_err(|e| IoError::io(dir, e))?.path();
        let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let Some(num) = name
            .strip_prefix("frame_")
            .and_then(|s| s.strip_suffix(".png"))
            .filter(|d| d.len() == 6 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok())
        else {
            continue;
        };
        if num >= n {
            std::fs::remove_file(&p).map_err(|e| IoError::io(&p, e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::test_util::TempDir;
    use super::super::{write_walls_vtp, Snapshot, SnapshotSeries};
    use super::*;
    use blaze_kernels::math::Real;

    const LO: [f64; 3] = [0.0; 3];
    const HI: [f64; 3] = [1.0; 3];

    fn box_walls() -> Vec<([f64; 3], [f64; 3])> {
        vec![
            ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            ([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0]),
        ]
    }

    /// A run directory with `k` snapshots of 30 spheres falling (faster each snapshot) and
    /// the box walls.
    fn tiny_run(dir: &Path, k: usize) {
        let mut series = SnapshotSeries::new(dir).unwrap();
        for s in 0..k {
            let mut pos = Vec::new();
            let mut vel = Vec::new();
            for i in 0..30u32 {
                let (a, b, c) = (i % 5, (i / 5) % 3, i / 15);
                let fall = 0.12 * s as Real;
                pos.push([0.15 + 0.17 * a as Real, 0.2 + 0.25 * b as Real, 0.95 + 0.12 * c as Real - fall, 0.06]);
                vel.push([0.0, 0.0, -0.5 * s as Real - 0.01 * i as Real, 0.0]);
            }
            let omega = vec![[0.0 as Real; 4]; 30];
            let ids: Vec<u32> = (0..30).collect();
            let types: Vec<u32> = (0..30).map(|i| i % 2).collect();
            series
                .write(&Snapshot {
                    time: 0.1 * s as f64,
                    step: 100 * s as u64,
                    pos: &pos,
                    vel: &vel,
                    omega: &omega,
                    orient: &[],
                    ids: &ids,
                    types: &types,
                })
                .unwrap();
        }
        write_walls_vtp(&dir.join("walls.vtp"), &box_walls(), LO, HI).unwrap();
    }

    /// Decodes a GIF: (screen width, height, repeat, frames as (delay, RGBA)).
    fn decode(path: &Path) -> (u16, u16, gif::Repeat, Vec<(u16, Vec<u8>)>) {
        let mut o = gif::DecodeOptions::new();
        o.set_color_output(gif::ColorOutput::RGBA);
        let mut d = o.read_info(std::fs::File::open(path).unwrap()).unwrap();
        let (w, h) = (d.width(), d.height());
        let mut frames = Vec::new();
        while let Some(f) = d.read_next_frame().unwrap() {
            assert_eq!((f.width, f.height), (w, h));
            frames.push((f.delay, f.buffer.to_vec()));
        }
        (w, h, d.repeat(), frames)
    }

    #[test]
    fn gif_has_a_frame_per_snapshot_one_camera_and_one_colour_scale() {
        let dir = TempDir::new("anim_gif");
        tiny_run(&dir.0, 4);
        let out = dir.0.join("out").join("anim.gif");
        let opts = AnimateOptions { width: 200, height: 150, ..Default::default() };
        let rep = animate_run(&dir.0, &out, &opts).unwrap();
        assert_eq!(rep.snapshots, 4);
        assert_eq!(rep.sources.len(), 4);
        assert!(rep.sources[3].ends_with("snapshots/particles_000300.vtu"));
        assert_eq!(rep.gif.as_deref(), Some(out.as_path()));
        assert_eq!(rep.walls, Some(dir.0.join("walls.vtp")));
        // Fastest speed over the run: last snapshot, particle 29.
        let (lo, hi) = rep.color_range.unwrap();
        assert_eq!(lo, 0.0);
        assert!((hi - (1.5 + 0.29)).abs() < 1e-5, "{hi}");
        // The view box holds the walls' box and the spheres (which rise above it at first).
        assert_eq!(rep.view_box.0, LO);
        assert!(rep.view_box.1[2] > 1.0 && rep.view_box.1[0] == 1.0);

        let (w, h, repeat, frames) = decode(&out);
        assert_eq!((w, h), (200, 150));
        assert_eq!(repeat, gif::Repeat::Infinite);
        assert_eq!(frames.len(), 4);
        for (k, (delay, px)) in frames.iter().enumerate() {
            assert_eq!(*delay, 5, "20 fps");
            assert_eq!(px.len(), 200 * 150 * 4);
            for other in &frames[k + 1..] {
                assert!(px != &other.1, "frames {k} and a later one are identical");
            }
        }
        let no_tmp = std::fs::read_dir(out.parent().unwrap()).unwrap().count();
        assert_eq!(no_tmp, 1, "only the GIF is left");

        // Stride 2: frames 0 and 2; fps 30 gives delays 3, 3 (then 4).
        let opts = AnimateOptions { stride: 2, fps: 30.0, color: ColorBy::Type, ..opts };
        let rep2 = animate_run(&dir.0, &out, &opts).unwrap();
        assert_eq!(rep2.sources, vec![rep.sources[0].clone(), rep.sources[2].clone()]);
        assert_eq!(rep2.color_range, None);
        let (_, _, _, frames) = decode(&out);
        assert_eq!(frames.len(), 2);
        assert_eq!(gif_delay(0, 30.0) + gif_delay(1, 30.0) + gif_delay(2, 30.0), 10);
    }

    #[test]
    fn png_series_is_consecutive_and_matches_the_gif_frames() {
        let dir = TempDir::new("anim_png");
        tiny_run(&dir.0, 3);
        let frames = dir.0.join("frames");
        std::fs::create_dir_all(&frames).unwrap();
        // Stale frames of a longer earlier series, and an unrelated file.
        std::fs::write(frames.join("frame_000007.png"), b"old").unwrap();
        std::fs::write(frames.join("notes.txt"), b"keep").unwrap();
        let gif = dir.0.join("a.gif");
        let opts = AnimateOptions {
            width: 160,
            height: 120,
            color: ColorBy::Id,
            png_series: true,
            also_gif: Some(gif.clone()),
            ..Default::default()
        };
        let rep = animate_run(&dir.0, &frames, &opts).unwrap();
        assert_eq!(rep.color_range, Some((0.0, 29.0)));
        let mut names: Vec<String> =
            std::fs::read_dir(&frames).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        names.sort();
        assert_eq!(names, ["frame_000000.png", "frame_000001.png", "frame_000002.png", "notes.txt"]);
        assert_eq!(rep.pngs.len(), 3);
        let mut prev: Option<Vec<u8>> = None;
        for (k, p) in rep.pngs.iter().enumerate() {
            assert_eq!(p, &frames.join(format!("frame_{k:06}.png")));
            let pix = Pixmap::load_png(p).unwrap();
            assert_eq!((pix.width(), pix.height()), (160, 120));
            assert!(prev.as_deref() != Some(pix.data()), "frame {k} equals the one before");
            prev = Some(pix.data().to_vec());
        }
        assert_eq!(decode(&gif).3.len(), 3);

        // Without the .pvd: snapshots/*.vtu by step (not by name length or directory order).
        std::fs::remove_file(dir.0.join("particles.pvd")).unwrap();
        std::fs::rename(dir.0.join("snapshots/particles_000200.vtu"), dir.0.join("snapshots/particles_1000.vtu"))
            .unwrap();
        let rep = animate_run(&dir.0, &frames, &AnimateOptions { also_gif: None, ..opts }).unwrap();
        let steps: Vec<String> =
            rep.sources.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(steps, ["particles_000000.vtu", "particles_000100.vtu", "particles_1000.vtu"]);
        assert_eq!(rep.gif, None);
    }

    #[test]
    fn a_run_dir_without_snapshots_is_an_error_naming_it() {
        let dir = TempDir::new("anim_empty");
        std::fs::create_dir_all(dir.0.join("snapshots")).unwrap();
        let out = dir.0.join("a.gif");
        let e = animate_run(&dir.0, &out, &AnimateOptions::default()).unwrap_err();
        assert_eq!(e.path(), dir.0.as_path());
        assert!(e.to_string().contains("no snapshots"), "{e}");
        assert!(!out.exists());
        let missing = dir.0.join("nope");
        let e = animate_run(&missing, &out, &AnimateOptions::default()).unwrap_err();
        assert_eq!(e.path(), missing.as_path());
        // Bad options name the output.
        tiny_run(&dir.0, 1);
        for bad in
            [AnimateOptions { fps: 0.0, ..Default::default() }, AnimateOptions { stride: 0, ..Default::default() }]
        {
            let e = animate_run(&dir.0, &out, &bad).unwrap_err();
            assert_eq!(e.path(), out.as_path(), "{e}");
        }
    }

    #[test]
    #[ignore = "timing: cargo test --release -p blaze-host animate_hundred -- --ignored --nocapture"]
    fn animate_hundred_frames() {
        let dir = TempDir::new("anim_100");
        let mut series = SnapshotSeries::new(&dir.0).unwrap();
        let n = 512usize;
        for s in 0..100u64 {
            let pos: Vec<[Real; 4]> = (0..n)
                .map(|i| {
                    let (a, b, c) = (i % 8, (i / 8) % 8, i / 64);
                    let z = (0.05 + 0.11 * c as Real - 0.004 * s as Real).max(0.05);
                    [0.06 + 0.125 * a as Real, 0.06 + 0.125 * b as Real, z, 0.05]
                })
                .collect();
            let vel: Vec<[Real; 4]> = (0..n).map(|i| [0.0, 0.0, -0.01 * (i % 50) as Real, 0.0]).collect();
            let omega = vec![[0.0 as Real; 4]; n];
            let ids: Vec<u32> = (0..n as u32).collect();
            let types = vec![0u32; n];
            series
                .write(&Snapshot {
                    time: 0.01 * s as f64,
                    step: s * 10,
                    pos: &pos,
                    vel: &vel,
                    omega: &omega,
                    orient: &[],
                    ids: &ids,
                    types: &types,
                })
                .unwrap();
        }
        write_walls_vtp(&dir.0.join("walls.vtp"), &box_walls(), LO, HI).unwrap();
        let out = dir.0.join("a.gif");
        let t = std::time::Instant::now();
        animate_run(&dir.0, &out, &AnimateOptions::default()).unwrap();
        let el = t.elapsed().as_secs_f64();
        let size = std::fs::metadata(&out).unwrap().len();
        eprintln!("100 frames 640x480, 512 spheres: {el:.2} s, {} kB", size / 1000);
        if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
            std::fs::copy(&out, Path::new(&keep).join("hundred.gif")).unwrap();
        }
    }
}
