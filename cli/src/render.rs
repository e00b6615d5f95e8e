//! `blaze render` (a snapshot to a shaded PNG) and `blaze plot` (a time series to PNG plots).
//! Both run without a GPU or a display.

use std::path::{Path, PathBuf};

use anyhow::Context;
use blaze_dem::io::plot::plot_timeseries;
use blaze_dem::io::render::{
    find_walls_vtp, read_snapshot_vtu, read_walls_vtp, render_snapshot_png, ColorBy, RenderOptions,
};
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
    /// snapshots/particles_*.vtu is drawn).
    pub snapshot: PathBuf,
    /// Output PNG [default: the snapshot's path with .png].
    #[arg(long)]
    pub out: Option<PathBuf>,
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
    let entries = std::fs::read_dir(&snaps).with_context(|| {
        format!(
            "{} is a directory without a snapshots/ folder",
            dir.display()
        )
    })?;
    let mut best: Option<(u64, PathBuf)> = None;
    for e in entries {
        let p = e
            .with_context(|| format!("reading {}", snaps.display()))?
            .path();
        let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let Some(step) = name
            .strip_prefix("particles_")
            .and_then(|s| s.strip_suffix(".vtu"))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(b, _)| step > *b) {
            best = Some((step, p));
        }
    }
    best.map(|(_, p)| p)
        .with_context(|| format!("no particles_*.vtu in {}", snaps.display()))
}

/// `blaze render`: prints the PNG's path.
pub fn run_render(args: RenderArgs) -> anyhow::Result<()> {
    let vtu = if args.snapshot.is_dir() {
        latest_snapshot(&args.snapshot)?
    } else {
        args.snapshot.clone()
    };
    let snap = read_snapshot_vtu(&vtu)?;
    let walls_path = if args.no_walls {
        None
    } else {
        args.walls.clone().or_else(|| find_walls_vtp(&vtu))
    };
    let walls = match &walls_path {
        Some(p) => Some(read_walls_vtp(p)?),
        None => None,
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| vtu.with_extension("png"));
    let opts = RenderOptions {
        width: args.width,
        height: args.height,
        color: args.color.into(),
        camera: None,
    };
    let (planes, bounds) = match &walls {
        Some(w) => (w.planes.as_slice(), Some(w.bounds)),
        None => (&[][..], None),
    };
    render_snapshot_png(&out, &snap.as_snapshot(), planes, bounds, &opts)?;
    println!("{}", out.display());
    Ok(())
}

/// `blaze plot`: prints the paths of the PNGs written.
pub fn run_plot(args: PlotArgs) -> anyhow::Result<()> {
    let out = args.out.clone().unwrap_or_else(|| {
        let dir = args.csv.parent().unwrap_or(Path::new(""));
        dir.join("plots")
    });
    let cols: Option<Vec<&str>> = args.columns.as_ref().map(|c| {
        c.iter()
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
            .collect()
    });
    let files = plot_timeseries(&args.csv, &out, cols.as_deref())?;
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
