//! `blaze render` (a snapshot to a shaded PNG), `blaze animate` (a run's snapshots to an
//! animated GIF and/or a PNG series) and `blaze plot` (a time series to PNG plots). All run
//! without a GPU or a display.

use std::path::{Path, PathBuf};

use anyhow::Context;
use blaze_dem::io::animate::{animate_run, AnimateOptions};
use blaze_dem::io::plot::plot_timeseries;
use blaze_dem::io::render::{render_snapshot_png, ColorBy, Meshes, RenderOptions};
use blaze_dem::io::vtk::read::{find_walls_vtp, read_snapshot_vtu, read_walls_vtp};
use clap::{Args, ValueEnum};

/// What the sphere colours show.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorArg {
    /// Speed |v| (m/s), 0 to the largest.
    Velocity,
    /// Particle type.
    Type,
    /// Particle id.
    Id,
}

impl From<ColorArg> for ColorBy {
    fn from(c: ColorArg) -> Self {
        match c {
            ColorArg::Velocity => ColorBy::Velocity,
            ColorArg::Type => ColorBy::Type,
            ColorArg::Id => ColorBy::Id,
        }
    }
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Snapshot (.vtu) written by `blaze run`, or a run directory (its latest
    /// snapshots/particles_*.vtu is drawn). Polyhedra (snapshots/polyhedra_<step>.vtp) and
    /// objects (objects.vtp, objects/objects_<step>.vtp) of the same run are drawn too.
    pub snapshot: PathBuf,
    /// Output PNG, a name ending in .png [default: the snapshot's path with .png].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the output PNG when it exists.
    #[arg(long)]
    pub force: bool,
    /// What the colours show.
    #[arg(long, value_enum, default_value_t = ColorArg::Velocity)]
    pub color: ColorArg,
    /// Image width (pixels).
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    /// Image height (pixels).
    #[arg(long, default_value_t = 960)]
    pub height: u32,
    /// Walls (.vtp) to draw [default: walls.vtp next to the snapshot or one directory up].
    #[arg(long, conflicts_with = "no_walls")]
    pub walls: Option<PathBuf>,
    /// Do not draw the walls.
    #[arg(long)]
    pub no_walls: bool,
}

#[derive(Args, Debug)]
pub struct AnimateArgs {
    /// Run directory written by `blaze run` (its particles.pvd, or snapshots/*.vtu by step).
    pub run_dir: PathBuf,
    /// Output GIF [default: RUN_DIR/anim.gif; none when only --png-series is given].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// GIF frame rate (frames per second, 0.01 to 50).
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
    /// Use every N-th snapshot.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub stride: u64,
    /// Frame width (pixels; even for yuv420p video).
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Frame height (pixels; even for yuv420p video).
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// What the colours show (one scale for the whole run).
    #[arg(long, value_enum, default_value_t = ColorArg::Velocity)]
    pub color: ColorArg,
    /// Also (or, without --out, only) write DIR/frame_000000.png, frame_000001.png, ... for
    /// `ffmpeg -framerate 25 -i DIR/frame_%06d.png -pix_fmt yuv420p out.mp4`.
    #[arg(long, value_name = "DIR")]
    pub png_series: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// Time series CSV (timeseries.csv written by `blaze run`).
    pub csv: PathBuf,
    /// Output directory for the PNGs [default: `plots` next to the CSV].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Columns to plot, comma separated [default: all but time_s and step].
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
}

/// The latest `snapshots/particles_*.vtu` (highest step) of a run directory.
fn latest_snapshot(dir: &Path) -> anyhow::Result<PathBuf> {
    let snaps = dir.join("snapshots");
    let entries = std::fs::read_dir(&snaps)
        .with_context(|| format!("{} is a directory without a snapshots/ folder", dir.display()))?;
    let mut best: Option<(u64, PathBuf)> = None;
    for e in entries {
        let p = e.with_context(|| format!("reading {}", snaps.display()))?.path();
        let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let Some(step) =
            name.strip_prefix("particles_").and_then(|s| s.strip_suffix(".vtu")).and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(b, _)| step > *b) {
            best = Some((step, p));
        }
    }
    best.map(|(_, p)| p).with_context(|| format!("no particles_*.vtu in {}", snaps.display()))
}

/// Refuses an output that is not a `.png` name, or one that exists unless `force`: the
/// picture must not replace a file of another kind, or one the user did not mean to lose.
fn check_png_out(out: &Path, force: bool) -> anyhow::Result<()> {
    if !out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        anyhow::bail!("--out: {} does not end in .png; give the picture a .png name", out.display());
    }
    if out.is_dir() {
        anyhow::bail!("--out: {} is a directory; give a .png file name", out.display());
    }
    if out.exists() && !force {
        anyhow::bail!("--out: {} exists; pass --force to replace it, or choose another name", out.display());
    }
    Ok(())
}

/// `blaze render`: prints the PNG's path.
pub fn run_render(args: RenderArgs) -> anyhow::Result<()> {
    if let Some(out) = &args.out {
        check_png_out(out, args.force)?;
    }
    let vtu = if args.snapshot.is_dir() { latest_snapshot(&args.snapshot)? } else { args.snapshot.clone() };
    let snap = read_snapshot_vtu(&vtu)?;
    let walls_path = if args.no_walls { None } else { args.walls.clone().or_else(|| find_walls_vtp(&vtu)) };
    let walls = match &walls_path {
        Some(p) => Some(read_walls_vtp(p)?),
        None => None,
    };
    let out = args.out.clone().unwrap_or_else(|| vtu.with_extension("png"));
    check_png_out(&out, args.force)?;
    let opts = RenderOptions { width: args.width, height: args.height, color: args.color.into(), camera: None };
    let (planes, bounds) = match &walls {
        Some(w) => (w.planes.as_slice(), w.bounds),
        None => (&[][..], None),
    };
    // Polyhedra (snapshots/polyhedra_<step>.vtp) and objects (objects.vtp or
    // objects/objects_<step>.vtp) of the same run, when it wrote them.
    let meshes = Meshes::for_snapshot(&vtu)?;
    render_snapshot_png(&out, &snap.as_snapshot(), planes, bounds, &meshes, &opts)?;
    println!("{}", out.display());
    Ok(())
}

/// `blaze animate`: prints the GIF's path and/or the PNG series' pattern (with the ffmpeg
/// line that makes it an MP4).
pub fn run_animate(args: AnimateArgs) -> anyhow::Result<()> {
    let gif = match (&args.out, &args.png_series) {
        (Some(out), _) => Some(out.clone()),
        (None, Some(_)) => None,
        (None, None) => Some(args.run_dir.join("anim.gif")),
    };
    let mut opts = AnimateOptions {
        width: args.width,
        height: args.height,
        color: args.color.into(),
        fps: args.fps,
        stride: usize::try_from(args.stride).unwrap_or(usize::MAX),
        png_series: false,
        also_gif: None,
    };
    let out = match &args.png_series {
        Some(dir) => {
            opts.png_series = true;
            opts.also_gif = gif;
            dir.clone()
        }
        None => gif.expect("a GIF when there is no PNG series"),
    };
    // The error names the file or directory it is about.
    let rep = animate_run(&args.run_dir, &out, &opts)?;
    let frames = rep.sources.len();
    if let Some(g) = &rep.gif {
        println!("{}  ({frames} frames at {} fps)", g.display(), args.fps);
    }
    if opts.png_series {
        let pattern = out.join("frame_%06d.png");
        println!("{}  ({frames} frames)", pattern.display());
        eprintln!("MP4: ffmpeg -framerate {} -i {} -pix_fmt yuv420p out.mp4", args.fps, pattern.display());
    }
    Ok(())
}

/// `blaze plot`: prints the paths of the PNGs written.
pub fn run_plot(args: PlotArgs) -> anyhow::Result<()> {
    let out = args.out.clone().unwrap_or_else(|| {
        let dir = args.csv.parent().unwrap_or(Path::new(""));
        dir.join("plots")
    });
    let cols: Option<Vec<&str>> =
        args.columns.as_ref().map(|c| c.iter().map(|s| s.trim()).filter(|s| !s.is_empty()).collect());
    let files = plot_timeseries(&args.csv, &out, cols.as_deref())?;
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
