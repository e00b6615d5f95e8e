//! Plots of a CSV time series (as written by [`super::TimeSeries`]): one PNG per column
//! against `time_s`, with axes, ticks, grid and labels, drawn with `tiny-skia` and the
//! `font8x8` bitmap font (no system fonts needed).
//!
//! The y axis is logarithmic when the column has no negative values, its positive values
//! span more than two decades (kinetic energy of a settling bed) and it is not a running
//! total; zeros are then left out of the line, and the plot says so.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use tiny_skia::{Color, PathBuilder, Pixmap, Stroke, Transform};

use super::render::{draw_text, fill_rect, paint, stroke_rect, text_width, write_png};
use super::IoError;

/// Plot image width, pixels.
pub const PLOT_WIDTH: u32 = 1200;
/// Plot image height, pixels.
pub const PLOT_HEIGHT: u32 = 750;
/// Text scale of the plots (16 px glyphs).
const SCALE: u32 = 2;

/// A CSV table read by [`read_csv`]: column names and, per column, its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names from the header row.
    pub columns: Vec<String>,
    /// `data[c][r]`: value of column `c` in row `r`.
    pub data: Vec<Vec<f64>>,
}

impl Table {
    /// The values of column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().position(|c| c == name).map(|i| self.data[i].as_slice())
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }
}

/// Splits one CSV line into fields (double-quoted fields may hold commas and `""`).
fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if cur.is_empty() => quoted = true,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Reads a CSV file: a header row of column names, then rows of numbers (`NaN` and `inf`
/// accepted). Blank lines are skipped. Errors name `path`: a row with the wrong number of
/// values ([`IoError::RowLength`]), a value that is not a number, an empty file.
pub fn read_csv(path: &Path) -> Result<Table, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    let invalid = |reason: String| IoError::InvalidInput { path: path.to_path_buf(), reason };
    let mut lines =
        text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r'))).filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| invalid("empty file: no header row".into()))?;
    let columns: Vec<String> = split_csv(header).into_iter().map(|s| s.trim().to_string()).collect();
    let mut data = vec![Vec::new(); columns.len()];
    for (lineno, line) in lines {
        let fields = split_csv(line);
        if fields.len() != columns.len() {
            return Err(IoError::RowLength { path: path.to_path_buf(), expected: columns.len(), got: fields.len() });
        }
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f.trim().parse().map_err(|_| {
                invalid(format!("line {lineno}, column `{}`: `{}` is not a number", columns[c], f.trim()))
            })?;
            data[c].push(v);
        }
    }
    Ok(Table { columns, data })
}

/// Writes `out_dir/COLUMN.png` for each chosen column of the time series `csv`, plotted
/// against `time_s`, and returns the paths written. `columns: None` plots every column but
/// `time_s` and `step`. `out_dir` is created when missing.
///
/// Errors name the CSV (bad rows, no `time_s` column, an unknown column, no data rows) or the
/// PNG that could not be written.
pub fn plot_timeseries(csv: &Path, out_dir: &Path, columns: Option<&[&str]>) -> Result<Vec<PathBuf>, IoError> {
    let table = read_csv(csv)?;
    let invalid = |reason: String| IoError::InvalidInput { path: csv.to_path_buf(), reason };
    let time = table
        .column("time_s")
        .ok_or_else(|| invalid(format!("no `time_s` column (columns: {})", table.columns.join(", "))))?;
    if table.rows() == 0 {
        return Err(invalid("no data rows".into()));
    }
    let chosen: Vec<&str> = match columns {
        Some(cs) => {
            for c in cs {
                if table.column(c).is_none() {
                    return Err(invalid(format!("no column `{c}` (columns: {})", table.columns.join(", "))));
                }
            }
            cs.to_vec()
        }
        None => table.columns.iter().map(String::as_str).filter(|c| *c != "time_s" && *c != "step").collect(),
    };
    std::fs::create_dir_all(out_dir).map_err(|source| IoError::CreateDir { path: out_dir.to_path_buf(), source })?;
    // The plots side by side: a mill's run ends with 63 of them (force, torque and power
    // of each object), which one after another took 0.48 s on this 2-core machine after
    // 2,000 steps, against 0.18 s on both cores (the same files).
    chosen
        .par_iter()
        .map(|&name| {
            let y = table.column(name).expect("checked above");
            let path = out_dir.join(format!("{}.png", file_stem(name)));
            write_png(&path, &plot_xy(&path, time, y, "time_s", name)?)?;
            Ok(path)
        })
        .collect()
}

/// A file-name-safe version of a column name.
fn file_stem(name: &str) -> String {
    let s: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    if s.is_empty() || s.starts_with('.') {
        format!("column{s}")
    } else {
        s
    }
}

/// 1, 2 or 5 times a power of ten, near `range / target`.
fn nice_step(range: f64, target: f64) -> f64 {
    let raw = range / target;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let nice = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// A tick label: plain decimals to the step's precision, or exponent form for very large or
/// small magnitudes.
fn fmt_tick(v: f64, step: f64, max_abs: f64) -> String {
    if v.abs() < step * 1e-6 {
        return "0".into();
    }
    let sd = step.log10().floor() as i32;
    if !(1e-3..1e5).contains(&max_abs) {
        let e = max_abs.log10().floor() as i32;
        let prec = (e - sd).clamp(0, 6) as usize;
        format!("{v:.prec$e}")
    } else {
        let decimals = (-sd).clamp(0, 8) as usize;
        format!("{v:.decimals$}")
    }
}

/// An axis: the range shown, major ticks with labels, minor ticks.
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    major: Vec<(f64, Option<String>)>,
    minor: Vec<f64>,
}

impl Axis {
    /// Position in [0, 1] along the axis.
    fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// Linear axis over the finite values `lo..hi`; `round_out` widens it to whole ticks.
    fn linear(mut lo: f64, mut hi: f64, round_out: bool) -> Axis {
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        if hi <= lo {
            let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            lo -= d;
            hi += d;
        }
        let step = nice_step(hi - lo, 6.0);
        if round_out {
            lo = (lo / step).floor() * step;
            hi = (hi / step).ceil() * step;
        }
        let max_abs = lo.abs().max(hi.abs());
        let k0 = (lo / step - 1e-9).ceil() as i64;
        let k1 = (hi / step + 1e-9).floor() as i64;
        let major = (k0..=k1)
            .map(|k| {
                let v = k as f64 * step;
                (v, Some(fmt_tick(v, step, max_abs)))
            })
            .collect();
        Axis { lo, hi, log: false, major, minor: Vec::new() }
    }

    /// Log axis over positive `lo..hi`, widened to whole decades.
    fn log(lo: f64, hi: f64) -> Axis {
        let k0 = lo.log10().floor() as i32;
        let mut k1 = hi.log10().ceil() as i32;
        if k1 <= k0 {
            k1 = k0 + 1;
        }
        let decades = k1 - k0;
        let every = ((decades + 9) / 10).max(1);
        let major = (k0..=k1)
            .map(|k| {
                let label = ((k - k0) % every == 0).then(|| format!("1e{k}"));
                (10f64.powi(k), label)
            })
            .collect();
        let minor = if decades <= 6 {
            (k0..k1).flat_map(|k| (2..10).map(move |m| m as f64 * 10f64.powi(k))).collect()
        } else {
            Vec::new()
        };
        Axis { lo: 10f64.powi(k0), hi: 10f64.powi(k1), log: true, major, minor }
    }
}

fn finite_range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
}

/// Draws `y` against `x` (same length) into a new pixmap; `path` names errors.
fn plot_xy(path: &Path, x: &[f64], y: &[f64], xlabel: &str, ylabel: &str) -> Result<Pixmap, IoError> {
    plot_lines(path, &[("", x, y)], xlabel, ylabel, false)
}

/// One line of a plot: legend label, x values, y values.
pub type Series<'a> = (&'a str, &'a [f64], &'a [f64]);

/// Writes a log-log plot of several series (a work-precision diagram, say) to `path`.
pub fn plot_loglog(path: &Path, series: &[Series], xlabel: &str, ylabel: &str) -> Result<(), IoError> {
    let pix = plot_lines(path, series, xlabel, ylabel, true)?;
    write_png(path, &pix)
}

/// Distinct colours for up to 15 lines (the accuracy sweep's 5 cases x 3 integrators).
const PALETTE: [[u8; 3]; 15] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [23, 190, 207],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [0, 0, 128],
    [0, 100, 0],
    [128, 0, 0],
    [255, 215, 0],
    [0, 0, 0],
];

/// Whether the y axis is logarithmic (see [`plot_lines`]). A running total (discharged
/// mass, rebuilds) reads best on a linear axis, even when it starts from one particle's mass.
fn log_y(series: &[Series], x_log: bool) -> bool {
    let all_y = || series.iter().flat_map(|s| s.2.iter().copied());
    let (ylo, _) = finite_range(all_y());
    let (plo, phi) = finite_range(all_y().filter(|v| *v > 0.0));
    let cumulative = series.iter().all(|s| s.2.windows(2).all(|w| !(w[1] < w[0])));
    (x_log && plo.is_finite()) || (!cumulative && ylo >= 0.0 && plo.is_finite() && phi > 100.0 * plo)
}

/// Draws each series `(label, x, y)` into a new pixmap; `path` names errors. The y axis is
/// logarithmic when the values are positive, span more than two decades and do not only
/// grow; the x axis when `x_log` (positive values only are shown then).
fn plot_lines(path: &Path, series: &[Series], xlabel: &str, ylabel: &str, x_log: bool) -> Result<Pixmap, IoError> {
    let (w, h) = (PLOT_WIDTH, PLOT_HEIGHT);
    let mut pix = Pixmap::new(w, h).ok_or_else(|| IoError::InvalidInput {
        path: path.to_path_buf(),
        reason: "cannot allocate the image".into(),
    })?;
    pix.fill(Color::WHITE);
    let s = SCALE;
    let ch = 8 * s as i32;

    let all_x = || series.iter().flat_map(|s| s.1.iter().copied());
    let all_y = || series.iter().flat_map(|s| s.2.iter().copied());
    let xa = if x_log {
        let (lo, hi) = finite_range(all_x().filter(|v| *v > 0.0));
        if lo.is_finite() {
            Axis::log(lo, hi)
        } else {
            Axis::log(1.0, 10.0)
        }
    } else {
        let (xlo, xhi) = finite_range(all_x());
        Axis::linear(xlo, xhi, false)
    };
    let (ylo, yhi) = finite_range(all_y());
    let (plo, phi) = finite_range(all_y().filter(|v| *v > 0.0));
    let log = log_y(series, x_log);
    let ya = if log { Axis::log(plo, phi) } else { Axis::linear(ylo, yhi, true) };
    let skipped = log && all_y().any(|v| v.is_finite() && v <= 0.0);

    // Layout.
    let ylabel_w = ya.major.iter().filter_map(|(_, l)| l.as_ref().map(|l| text_width(l, s))).max().unwrap_or(0);
    let left = ch + ylabel_w + ch;
    let top = 4 * ch;
    let right = 3 * ch;
    let bottom = 5 * ch;
    let (px0, py0) = (left as f32, top as f32);
    let (pw, ph) = ((w as i32 - left - right) as f32, (h as i32 - top - bottom) as f32);
    let to_px = |xv: f64| px0 + (xa.frac(xv) as f32) * pw;
    let to_py = |yv: f64| py0 + ph - (ya.frac(yv) as f32) * ph;

    let grid = [226, 229, 236];
    let axis_rgb = [60, 64, 72];
    let text = [30, 32, 38];
    let line_w = 1.0 + 0.5 * s as f32;
    // Grid and ticks.
    for &(v, ref label) in &xa.major {
        let gx = to_px(v);
        fill_rect(&mut pix, gx - 0.5, py0, 1.0, ph, grid, 1.0);
        fill_rect(&mut pix, gx - 0.75, py0 + ph, 1.5, ch as f32 * 0.5, axis_rgb, 1.0);
        if let Some(l) = label {
            let tx = gx as i32 - text_width(l, s) / 2;
            draw_text(&mut pix, tx, (py0 + ph) as i32 + ch * 3 / 4, s, l, text);
        }
    }
    for &v in &ya.minor {
        let gy = to_py(v);
        fill_rect(&mut pix, px0, gy - 0.5, pw, 1.0, [242, 243, 247], 1.0);
        fill_rect(&mut pix, px0 - ch as f32 * 0.3, gy - 0.5, ch as f32 * 0.3, 1.0, axis_rgb, 1.0);
    }
    for &(v, ref label) in &ya.major {
        let gy = to_py(v);
        fill_rect(&mut pix, px0, gy - 0.5, pw, 1.0, grid, 1.0);
        fill_rect(&mut pix, px0 - ch as f32 * 0.5, gy - 0.75, ch as f32 * 0.5, 1.5, axis_rgb, 1.0);
        if let Some(l) = label {
            let tx = left - ch * 3 / 4 - text_width(l, s);
            draw_text(&mut pix, tx, gy as i32 - ch / 2, s, l, text);
        }
    }

    // The data: per series a polyline broken at values that cannot be shown.
    let mut count = 0usize;
    for (k, &(label, x, y)) in series.iter().enumerate() {
        let data_rgb = PALETTE[k % PALETTE.len()];
        let shown = |i: usize| x[i].is_finite() && y[i].is_finite() && (!log || y[i] > 0.0) && (!x_log || x[i] > 0.0);
        let mut pb = PathBuilder::new();
        let mut pen_down = false;
        let mut n_shown = 0usize;
        for i in 0..x.len().min(y.len()) {
            if !shown(i) {
                pen_down = false;
                continue;
            }
            let (qx, qy) = (to_px(x[i]), to_py(y[i]));
            if pen_down {
                pb.line_to(qx, qy);
            } else {
                pb.move_to(qx, qy);
                pen_down = true;
            }
            n_shown += 1;
        }
        count += n_shown;
        if let Some(p) = pb.finish() {
            let stroke = Stroke { width: line_w, line_join: tiny_skia::LineJoin::Round, ..Stroke::default() };
            pix.stroke_path(&p, &paint(data_rgb, 1.0), &stroke, Transform::identity(), None);
        }
        if n_shown <= 60 {
            for i in (0..x.len().min(y.len())).filter(|&i| shown(i)) {
                if let Some(c) = PathBuilder::from_circle(to_px(x[i]), to_py(y[i]), 0.3 * ch as f32) {
                    pix.fill_path(&c, &paint(data_rgb, 1.0), tiny_skia::FillRule::Winding, Transform::identity(), None);
                }
            }
        }
        if !label.is_empty() {
            // Legend, top right inside the plot.
            let ly = py0 as i32 + ch / 2 + k as i32 * (ch * 3 / 2);
            let lx = (px0 + pw) as i32 - text_width(label, s) - 3 * ch;
            fill_rect(
                &mut pix,
                (lx - 2 * ch) as f32,
                (ly + ch / 2) as f32 - 1.0,
                (1.5 * ch as f32).max(4.0),
                2.0 + line_w,
                data_rgb,
                1.0,
            );
            draw_text(&mut pix, lx, ly, s, label, text);
        }
    }
    stroke_rect(&mut pix, px0, py0, pw, ph, axis_rgb, 1.5);

    // Labels.
    draw_text(&mut pix, left, ch * 3 / 2, s, ylabel, text);
    let mut note = String::new();
    if log {
        note.push_str("log scale");
        if skipped {
            note.push_str(", values <= 0 not shown");
        }
    }
    if count == 0 {
        note = "no values to show".into();
    }
    if !note.is_empty() {
        let nx = left + text_width(ylabel, s) + 2 * ch;
        draw_text(&mut pix, nx, ch * 3 / 2, s, &format!("({note})"), [110, 114, 124]);
    }
    let xl_w = text_width(xlabel, s);
    draw_text(&mut pix, (px0 + 0.5 * pw) as i32 - xl_w / 2, h as i32 - ch * 2, s, xlabel, text);
    Ok(pix)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::TempDir;
    use super::super::TimeSeries;
    use super::*;

    fn write_series(path: &Path, rows: usize) {
        let mut ts =
            TimeSeries::new(path, &["time_s", "step", "kinetic_energy_j", "max_overlap_ratio", "rebuilds"]).unwrap();
        for i in 0..rows {
            let t = i as f64 * 0.01;
            let ke = if i == 0 { 0.0 } else { 5.0 * (-(t * 8.0)).exp() * t.min(0.1) };
            ts.push(&[t, (i * 100) as f64, ke, 0.01 * (t * 3.0).sin().abs(), (i / 4) as f64]).unwrap();
        }
        ts.flush().unwrap();
    }

    #[test]
    fn series_plots_decode() {
        let dir = TempDir::new("plot");
        let csv = dir.0.join("timeseries.csv");
        write_series(&csv, 120);
        let out = dir.0.join("plots");
        let files = plot_timeseries(&csv, &out, None).unwrap();
        let names: Vec<String> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(names, ["kinetic_energy_j.png", "max_overlap_ratio.png", "rebuilds.png"]);
        for f in &files {
            let p = Pixmap::load_png(f).expect("decodes");
            assert_eq!((p.width(), p.height()), (PLOT_WIDTH, PLOT_HEIGHT));
            // Some of the data colour is there.
            let blue = p.pixels().iter().filter(|c| c.blue() > 150 && c.red() < 80).count();
            assert!(blue > 200, "{f:?}: line missing ({blue} px)");
        }
        if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
            for f in &files {
                std::fs::copy(f, Path::new(&keep).join(f.file_name().unwrap())).unwrap();
            }
        }
        let one = plot_timeseries(&csv, &out, Some(&["step"])).unwrap();
        assert_eq!(one, vec![out.join("step.png")]);
    }

    #[test]
    fn kinetic_energy_gets_a_log_axis() {
        let y = [0.0, 1e-1, 1e-3, 1e-6];
        let (plo, phi) = finite_range(y.iter().copied().filter(|v| *v > 0.0));
        let a = Axis::log(plo, phi);
        assert_eq!((a.lo, a.hi), (1e-6, 1e-1));
        assert_eq!(a.major.len(), 6);
        assert_eq!(a.major[0].1.as_deref(), Some("1e-6"));
        let l = Axis::linear(0.013, 0.087, true);
        assert!(l.lo <= 0.013 && l.hi >= 0.087);
        assert_eq!(l.major.first().unwrap().1.as_deref(), Some("0.01"));
        assert_eq!(l.major.last().unwrap().1.as_deref(), Some("0.09"));
    }

    #[test]
    fn decays_get_a_log_axis_and_running_totals_a_linear_one() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let ke: Series = ("ke", &t, &[0.0, 1e-1, 1e-3, 1e-6]);
        let discharged: Series = ("kg", &t, &[0.0, 2.7e-3, 0.5, 1.26]);
        assert!(log_y(&[ke], false));
        assert!(!log_y(&[discharged], false));
    }

    #[test]
    fn single_row_plots() {
        let dir = TempDir::new("plot1");
        let csv = dir.0.join("t.csv");
        write_series(&csv, 1);
        let files = plot_timeseries(&csv, &dir.0, Some(&["rebuilds"])).unwrap();
        Pixmap::load_png(&files[0]).unwrap();
    }

    #[test]
    fn bad_csv_errors_name_the_file() {
        let dir = TempDir::new("plotbad");
        let csv = dir.0.join("bad.csv");
        std::fs::write(&csv, "time_s,kinetic_energy_j\n0,1\n0.1\n").unwrap();
        let e = plot_timeseries(&csv, &dir.0, None).unwrap_err();
        assert!(matches!(e, IoError::RowLength { expected: 2, got: 1, .. }), "{e}");
        assert!(e.to_string().contains("bad.csv"), "{e}");

        std::fs::write(&csv, "time_s,kinetic_energy_j\n0,1\n0.1,x\n").unwrap();
        let e = plot_timeseries(&csv, &dir.0, None).unwrap_err();
        assert!(e.to_string().contains("bad.csv") && e.to_string().contains("line 3"), "{e}");

        std::fs::write(&csv, "time_s,kinetic_energy_j\n0,1\n").unwrap();
        let e = plot_timeseries(&csv, &dir.0, Some(&["energy"])).unwrap_err();
        assert!(e.to_string().contains("bad.csv") && e.to_string().contains("`energy`"), "{e}");

        std::fs::write(&csv, "t,kinetic_energy_j\n0,1\n").unwrap();
        let e = plot_timeseries(&csv, &dir.0, None).unwrap_err();
        assert!(e.to_string().contains("time_s"), "{e}");

        let missing = dir.0.join("nope.csv");
        let e = plot_timeseries(&missing, &dir.0, None).unwrap_err();
        assert_eq!(e.path(), missing.as_path());
        // Nothing was written.
        assert!(!dir.0.join("kinetic_energy_j.png").exists());
    }

    #[test]
    fn quoted_header_fields_split() {
        assert_eq!(split_csv("time_s,\"a,b\",\"q\"\"x\""), ["time_s", "a,b", "q\"x"]);
    }
}
