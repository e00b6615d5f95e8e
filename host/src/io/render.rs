//! Pictures of a particle snapshot without a GPU or a display: a shaded PNG.
//!
//! Spheres are projected with a perspective camera and drawn far to near (painter's
//! algorithm) as anti-aliased discs with Lambert + ambient shading (and a faint highlight),
//! written straight into the pixel buffer, so a million spheres take about a second. Walls are
//! drawn as translucent polygons, the planes clipped to the bounding box: the walls behind the
//! particles (the camera is on their inner side) filled lightly under the spheres, the ones in
//! front only outlined over them. Polyhedral particles ([`Meshes::faces`]) are rasterised as
//! flat-shaded polygons into a depth buffer that the sphere discs then test per pixel, so
//! spheres and polyhedra occlude each other correctly. Boundary objects ([`Meshes::objects`])
//! are drawn like the walls: translucent, with their outline, the part behind the particles
//! under them and the part in front over them. A legend (colour bar with min/max, or type
//! swatches) and a title line (time, step, counts) are drawn with the `font8x8` bitmap font.
//!
//! The files it pictures are read back by [`crate::io::vtk::read`].

use crate::shape::polygon_area_normal;
use blaze_kernels::math::Real;
use std::io::Write as _;
use std::path::Path;
use std::str::FromStr;

use rayon::prelude::*;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use super::vtk::read::{
    find_objects_vtp, find_polyhedra_vtp, read_objects_vtp, read_polyhedra_vtp, ObjectPolygon, ParticleFace,
};
use super::{clip_plane_to_box, write_atomic, IoError, Snapshot};

/// What the sphere colours show.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColorBy {
    /// Speed |v| (m/s), colour bar from 0 to the largest speed.
    #[default]
    Velocity,
    /// Particle type index, one colour per type.
    Type,
    /// Global particle id, colour bar from the smallest to the largest id.
    Id,
}

impl FromStr for ColorBy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "velocity" | "speed" => Ok(ColorBy::Velocity),
            "type" => Ok(ColorBy::Type),
            "id" => Ok(ColorBy::Id),
            _ => Err(format!("unknown colouring `{s}`: expected velocity, type or id")),
        }
    }
}

/// A perspective camera (SI units, world coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: [f64; 3],
    /// The point at the image centre.
    pub target: [f64; 3],
    /// Which way is up (need not be perpendicular to the view direction, must not be parallel).
    pub up: [f64; 3],
    /// Vertical field of view, degrees (0, 180).
    pub fov_deg: f64,
}

/// Image size, colouring and camera for [`render_snapshot_png`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// What the colours show.
    pub color: ColorBy,
    /// The camera; `None` fits one to the scene (oblique view, z up).
    pub camera: Option<Camera>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { width: 1280, height: 960, color: ColorBy::Velocity, camera: None }
    }
}

/// Default camera's vertical field of view (degrees).
const DEFAULT_FOV_DEG: f64 = 30.0;
/// Default view direction (from the scene centre towards the eye): front-right, above.
const DEFAULT_VIEW_DIR: [f64; 3] = [0.62, -1.0, 0.72];
/// Background (light grey-blue).
const BACKGROUND: [u8; 3] = [246, 247, 250];
const TEXT: [u8; 3] = [30, 32, 38];
/// Largest image side accepted.
const MAX_SIDE: u32 = 16384;

/// Renders `snap` to a PNG at `path` (written atomically; the parent directory is created).
///
/// `walls` are planes `(point, inward unit normal)`, drawn clipped to `bounds` (min, max
/// corners); `bounds` also frames the default camera together with the particles' extent.
/// With `bounds = None` the particles' extent is used (and walls are clipped to it).
/// `meshes` are the polyhedral particles' faces (drawn instead of those particles' discs)
/// and the boundary objects' polygons ([`Meshes::for_snapshot`] reads them for a snapshot
/// file; `Meshes::default()` for none).
/// Errors name `path`: mismatched snapshot arrays, a bad size or camera, a failed write.
pub fn render_snapshot_png(
    path: &Path,
    snap: &Snapshot,
    walls: &[([f64; 3], [f64; 3])],
    bounds: Option<([f64; 3], [f64; 3])>,
    meshes: &Meshes,
    opts: &RenderOptions,
) -> Result<(), IoError> {
    let pix = render_snapshot_pixmap(path, snap, walls, bounds, meshes, opts, None)?;
    write_png(path, &pix)
}

/// Encodes `pix` and writes it to `path` atomically.
pub(crate) fn write_png(path: &Path, pix: &Pixmap) -> Result<(), IoError> {
    let bytes = pix.encode_png().map_err(|e| IoError::io(path, std::io::Error::other(format!("PNG encoding: {e}"))))?;
    write_atomic(path, false, |w| w.write_all(&bytes).map_err(|e| IoError::io(path, e)))
}

// ---------------------------------------------------------------------------------------------
// Small vector helpers.

use super::vtk::read::{finite3, normalize};
use crate::shape::{cross, dot, norm, sub};

/// Camera basis and pinhole projection onto the image.
struct View {
    eye: [f64; 3],
    right: [f64; 3],
    up: [f64; 3],
    fwd: [f64; 3],
    focal: f64,
    cx: f64,
    cy: f64,
    near: f64,
}

impl View {
    fn new(cam: &Camera, w: u32, h: u32, near: f64) -> Result<View, String> {
        if !finite3(cam.eye) || !finite3(cam.target) || !finite3(cam.up) {
            return Err(format!("camera {cam:?} is not finite"));
        }
        if !(cam.fov_deg > 0.0 && cam.fov_deg < 180.0) {
            return Err(format!("camera fov_deg must be in (0, 180), got {}", cam.fov_deg));
        }
        let f = sub(cam.target, cam.eye);
        if norm(f) == 0.0 {
            return Err("camera eye and target coincide".into());
        }
        let fwd = normalize(f);
        let r = cross(fwd, cam.up);
        if norm(cam.up) == 0.0 || norm(r) <= 1e-9 * norm(cam.up) {
            return Err("camera up is zero or parallel to the view direction".into());
        }
        let right = normalize(r);
        let up = cross(right, fwd);
        let focal = 0.5 * h as f64 / (0.5 * cam.fov_deg.to_radians()).tan();
        Ok(View { eye: cam.eye, right, up, fwd, focal, cx: 0.5 * w as f64, cy: 0.5 * h as f64, near })
    }

    /// Camera coordinates (right, up, depth along the view direction).
    fn cam(&self, p: [f64; 3]) -> [f64; 3] {
        let d = sub(p, self.eye);
        [dot(d, self.right), dot(d, self.up), dot(d, self.fwd)]
    }

    /// Pixel coordinates (x right, y down) and depth, or `None` behind the near plane.
    fn project(&self, p: [f64; 3]) -> Option<(f64, f64, f64)> {
        let c = self.cam(p);
        if c[2] <= self.near {
            return None;
        }
        let s = self.focal / c[2];
        Some((self.cx + c[0] * s, self.cy - c[1] * s, c[2]))
    }
}

impl Camera {
    /// A camera looking at the box `[lo, hi]` from the front-right and above (z up), at the
    /// distance where the whole box fits in the image of `width` x `height` pixels, leaving
    /// `margin_x` pixels free on the left and right and `margin_y` on the top and bottom.
    pub fn fit(lo: [f64; 3], hi: [f64; 3], width: u32, height: u32, margin_x: u32, margin_y: u32) -> Camera {
        let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
        let diag = norm(sub(hi, lo)).max(1e-9);
        let dir = normalize(DEFAULT_VIEW_DIR);
        let up = [0.0, 0.0, 1.0];
        let fwd = [-dir[0], -dir[1], -dir[2]];
        let right = normalize(cross(fwd, up));
        let cup = cross(right, fwd);
        let tan_v = (0.5 * DEFAULT_FOV_DEG.to_radians()).tan();
        let focal = 0.5 * height as f64 / tan_v;
        let half_w = (0.5 * width as f64 - margin_x as f64).max(0.2 * width as f64);
        let half_h = (0.5 * height as f64 - margin_y as f64).max(0.2 * height as f64);
        let (tx, ty) = (half_w / focal, half_h / focal);
        // Corner at camera coordinates (a_r, a_u, dist + a_f) fits when |a_r| <= tx (dist + a_f)
        // and |a_u| <= ty (dist + a_f).
        let mut dist: f64 = 0.6 * diag;
        for i in 0..8 {
            let p = [
                if i & 1 == 1 { hi[0] } else { lo[0] },
                if i & 2 == 2 { hi[1] } else { lo[1] },
                if i & 4 == 4 { hi[2] } else { lo[2] },
            ];
            let d = sub(p, c);
            let (ar, au, af) = (dot(d, right), dot(d, cup), dot(d, fwd));
            dist = dist.max(ar.abs() / tx - af).max(au.abs() / ty - af);
        }
        let dist = 1.04 * dist;
        Camera {
            eye: [c[0] + dist * dir[0], c[1] + dist * dir[1], c[2] + dist * dir[2]],
            target: c,
            up,
            fov_deg: DEFAULT_FOV_DEG,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Colours.

/// Google's Turbo colour map (polynomial fit), `t` in [0, 1].
fn turbo(t: f64) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0);
    let r =
        0.13572138 + x * (4.61539260 + x * (-42.66032258 + x * (132.13108234 + x * (-152.94239396 + x * 59.28637943))));
    let g = 0.09140261 + x * (2.19418839 + x * (4.84296658 + x * (-14.18503333 + x * (4.27729857 + x * 2.82956604))));
    let b =
        0.10667330 + x * (12.64194608 + x * (-60.58204836 + x * (110.36276771 + x * (-89.90310912 + x * 27.34824973))));
    let q = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [q(r), q(g), q(b)]
}

/// The colour bar's map: Turbo without its near-black and dark-red ends, so slow particles
/// are blue, fast ones red, both still readable under shading.
pub(crate) fn colormap(t: f64) -> [u8; 3] {
    turbo(0.08 + 0.86 * t.clamp(0.0, 1.0))
}

/// Tableau 10: one colour per particle type (repeating after ten).
const TYPE_PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

fn type_color(t: u32) -> [u8; 3] {
    TYPE_PALETTE[t as usize % TYPE_PALETTE.len()]
}

fn speed(v: [Real; 4]) -> f64 {
    let (x, y, z) = (v[0] as f64, v[1] as f64, v[2] as f64);
    (x * x + y * y + z * z).sqrt()
}

/// Formats a legend / tick value compactly: 4 significant digits, exponent form outside
/// [1e-3, 1e5).
pub(crate) fn fmt_value(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.2e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Text with the font8x8 bitmap font (ASCII), straight into an opaque pixmap.

/// Width in pixels of `text` at `scale` (8 x 8 glyphs).
pub(crate) fn text_width(text: &str, scale: u32) -> i32 {
    (text.chars().count() as u32 * 8 * scale) as i32
}

/// Draws `text` with its top-left corner at (x, y), each font pixel a `scale` x `scale` block.
/// The pixmap must be opaque (it is written as straight RGBA).
pub(crate) fn draw_text(pix: &mut Pixmap, x: i32, y: i32, scale: u32, text: &str, rgb: [u8; 3]) {
    let (w, h) = (pix.width() as i32, pix.height() as i32);
    let s = scale.max(1) as i32;
    let data = pix.data_mut();
    for (k, ch) in text.chars().enumerate() {
        let code = ch as usize;
        let glyph =
            if code < 128 { font8x8::legacy::BASIC_LEGACY[code] } else { font8x8::legacy::BASIC_LEGACY[b'?' as usize] };
        let gx = x + k as i32 * 8 * s;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..s {
                    let py = y + row as i32 * s + dy;
                    if py < 0 || py >= h {
                        continue;
                    }
                    for dx in 0..s {
                        let px = gx + col * s + dx;
                        if px < 0 || px >= w {
                            continue;
                        }
                        let i = 4 * (py as usize * w as usize + px as usize);
                        data[i..i + 4].copy_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
                    }
                }
            }
        }
    }
}

/// A tiny-skia paint of one colour with alpha in [0, 1].
pub(crate) fn paint(rgb: [u8; 3], alpha: f32) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(rgb[0], rgb[1], rgb[2], (alpha.clamp(0.0, 1.0) * 255.0).round() as u8));
    p.anti_alias = true;
    p
}

pub(crate) fn fill_rect(pix: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, rgb: [u8; 3], alpha: f32) {
    if let Some(r) = Rect::from_xywh(x, y, w, h) {
        pix.fill_rect(r, &paint(rgb, alpha), Transform::identity(), None);
    }
}

pub(crate) fn stroke_rect(pix: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, rgb: [u8; 3], width: f32) {
    if let Some(r) = Rect::from_xywh(x, y, w, h) {
        let path = PathBuilder::from_rect(r);
        let stroke = Stroke { width, ..Stroke::default() };
        pix.stroke_path(&path, &paint(rgb, 1.0), &stroke, Transform::identity(), None);
    }
}

/// Text scale for an image: 8 px glyphs up to 480 px height, then one step per 480 px.
fn text_scale(w: u32, h: u32) -> u32 {
    ((w.min(h * 4 / 3) as f64 / 640.0).round() as u32).max(1)
}

// ---------------------------------------------------------------------------------------------
// Rendering.

/// One projected sphere: depth (for sorting), centre and radius in pixels, base colour.
#[derive(Clone, Copy)]
struct Disc {
    depth: f32,
    x: f32,
    y: f32,
    r: f32,
    /// Radius in scene units (the depth of the sphere's front surface is `depth - zr nz`).
    zr: f32,
    rgb: [u8; 3],
}

/// The legend's content.
enum Legend {
    Bar { label: String, min: f64, max: f64 },
    Types(Vec<(u32, usize)>),
}

impl Legend {
    /// Width and height in pixels at text scale `s`.
    fn size(&self, s: u32) -> (i32, i32) {
        let ch = 8 * s as i32;
        let pad = ch;
        match self {
            Legend::Bar { label, min, max } => {
                let bar_w = 2 * ch;
                let lw = text_width(&fmt_value(*max), s).max(text_width(&fmt_value(*min), s));
                let w = text_width(label, s).max(bar_w + ch / 2 + lw);
                (w + 2 * pad, 12 * ch + ch + 2 * pad + ch / 2)
            }
            Legend::Types(types) => {
                let w = types
                    .iter()
                    .map(|(t, c)| text_width(&format!("{t}  ({c})"), s) + 2 * ch)
                    .max()
                    .unwrap_or(0)
                    .max(text_width("type (count)", s));
                (w + 2 * pad, (types.len() as i32 + 1) * (ch * 3 / 2) + 2 * pad)
            }
        }
    }
}

/// Renders to a pixmap (opaque), without polyhedra or objects; errors name `path`.
#[cfg(test)]
pub(crate) fn render_pixmap(
    path: &Path,
    snap: &Snapshot,
    walls: &[([f64; 3], [f64; 3])],
    bounds: Option<([f64; 3], [f64; 3])>,
    opts: &RenderOptions,
) -> Result<Pixmap, IoError> {
    render_snapshot_pixmap(path, snap, walls, bounds, &Meshes::default(), opts, None)
}

/// The legend and the per-particle colours of `snap` under `color`. `range` fixes the colour
/// bar's (min, max) for [`ColorBy::Velocity`] and [`ColorBy::Id`] (values outside are clamped
/// to its ends); `None` takes it from the snapshot (0 to the largest speed, smallest to
/// largest id).
fn legend_and_colors(snap: &Snapshot, color: ColorBy, range: Option<(f64, f64)>) -> (Legend, Vec<[u8; 3]>) {
    match color {
        ColorBy::Velocity => {
            let (lo, hi) = range.unwrap_or_else(|| {
                let vmax = snap.vel.par_iter().map(|&v| speed(v)).filter(|s| s.is_finite()).reduce(|| 0.0, f64::max);
                (0.0, vmax)
            });
            let inv = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
            let cols = snap.vel.par_iter().map(|&v| colormap((speed(v) - lo) * inv)).collect();
            (Legend::Bar { label: "speed (m/s)".into(), min: lo, max: hi }, cols)
        }
        ColorBy::Id => {
            let (lo, hi) = range.unwrap_or_else(|| {
                let lo = snap.ids.par_iter().copied().min().unwrap_or(0);
                let hi = snap.ids.par_iter().copied().max().unwrap_or(0);
                (lo as f64, hi as f64)
            });
            let span = if hi > lo { hi - lo } else { 1.0 };
            let cols = snap.ids.par_iter().map(|&i| colormap((i as f64 - lo) / span)).collect();
            (Legend::Bar { label: "id".into(), min: lo, max: hi }, cols)
        }
        ColorBy::Type => {
            let mut counts = std::collections::BTreeMap::<u32, usize>::new();
            for &t in snap.types {
                *counts.entry(t).or_default() += 1;
            }
            let cols = snap.types.par_iter().map(|&t| type_color(t)).collect();
            (Legend::Types(counts.into_iter().collect()), cols)
        }
    }
}

/// Title bar height (pixels) at text scale `s`.
fn title_height(s: u32) -> i32 {
    3 * 8 * s as i32
}

/// The default camera for the box `scene`, leaving room for `legend` and the title.
fn fit_with_legend(scene: ([f64; 3], [f64; 3]), w: u32, h: u32, legend: &Legend) -> Camera {
    let s = text_scale(w, h);
    let ch = 8 * s as i32;
    let (leg_w, _) = legend.size(s);
    Camera::fit(scene.0, scene.1, w, h, (leg_w + ch).min(w as i32 / 4) as u32, (title_height(s) + ch / 2) as u32)
}

/// The camera [`render_snapshot_pixmap`] fits when `opts.camera` is `None`, but framing the
/// box `[lo, hi]` (instead of the walls' box and this snapshot's particles), with room for
/// the legend `snap` gets under `opts.color` and `color_range`. For a sequence of frames:
/// fit once to the union of all snapshots' bounds and pass it as `opts.camera`.
pub fn fit_camera(
    lo: [f64; 3],
    hi: [f64; 3],
    snap: &Snapshot,
    opts: &RenderOptions,
    color_range: Option<(f64, f64)>,
) -> Camera {
    let (legend, _) = legend_and_colors(snap, opts.color, color_range);
    fit_with_legend((lo, hi), opts.width, opts.height, &legend)
}

/// Renders `snap` into an opaque pixmap (straight RGBA, alpha 255), as
/// [`render_snapshot_png`] writes it. `color_range` fixes the colour bar's (min, max) for
/// [`ColorBy::Velocity`] and [`ColorBy::Id`] (ignored for [`ColorBy::Type`]), so frames of a
/// sequence are comparable; `None` takes it from the snapshot. `path` only names the errors
/// (mismatched snapshot arrays, a bad size, camera or colour range).
pub fn render_snapshot_pixmap(
    path: &Path,
    snap: &Snapshot,
    walls: &[([f64; 3], [f64; 3])],
    bounds: Option<([f64; 3], [f64; 3])>,
    meshes: &Meshes,
    opts: &RenderOptions,
    color_range: Option<(f64, f64)>,
) -> Result<Pixmap, IoError> {
    let invalid = |reason: String| IoError::InvalidInput { path: path.to_path_buf(), reason };
    let n = snap.check(path)?;
    let (w, h) = (opts.width, opts.height);
    if w < 16 || h < 16 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(invalid(format!("image size {w} x {h}: each side must be in 16..={MAX_SIDE} pixels")));
    }
    if let Some((lo, hi)) = color_range {
        if !lo.is_finite() || !hi.is_finite() || hi < lo {
            return Err(invalid(format!("colour range ({lo}, {hi}) is not a finite interval")));
        }
    }
    if let Some((lo, hi)) = bounds {
        if !finite3(lo) || !finite3(hi) || (0..3).any(|k| hi[k] < lo[k]) {
            return Err(invalid(format!("bounds min {lo:?} / max {hi:?} are not a finite box")));
        }
    }
    for (i, &(p, nrm)) in walls.iter().enumerate() {
        if !finite3(p) || !finite3(nrm) || norm(nrm) == 0.0 {
            return Err(invalid(format!("wall {i}: point {p:?} / normal {nrm:?} do not define a plane")));
        }
    }

    // Particles' extent (finite ones only).
    let ext = particle_extent(snap);
    let has_ext = (0..3).all(|k| ext.0[k] <= ext.1[k]);
    let wall_box = match (bounds, has_ext) {
        (Some(b), _) => b,
        (None, true) => ext,
        (None, false) => ([0.0; 3], [1.0; 3]),
    };
    let mut scene = wall_box;
    if has_ext {
        for k in 0..3 {
            scene.0[k] = scene.0[k].min(ext.0[k]);
            scene.1[k] = scene.1[k].max(ext.1[k]);
        }
    }
    for v in meshes.vertices().filter(|v| finite3(**v)) {
        for k in 0..3 {
            scene.0[k] = scene.0[k].min(v[k]);
            scene.1[k] = scene.1[k].max(v[k]);
        }
    }
    let diag = norm(sub(scene.1, scene.0)).max(1e-9);

    // Colours and legend.
    let (legend, colors) = legend_and_colors(snap, opts.color, color_range);

    let s = text_scale(w, h);
    let ch = 8 * s as i32;
    let (leg_w, leg_h) = legend.size(s);
    let title_h = title_height(s);
    let cam = match opts.camera {
        Some(c) => c,
        None => fit_with_legend(scene, w, h, &legend),
    };
    let view = View::new(&cam, w, h, 1e-6 * diag).map_err(invalid)?;

    let mut pix = Pixmap::new(w, h).ok_or_else(|| invalid(format!("cannot allocate a {w} x {h} image")))?;
    pix.fill(Color::from_rgba8(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 255));

    // Walls: clipped polygons, split into behind (camera on the inner side) and in front.
    let line_w = (1.0 + 0.6 * s as f32).min(4.0);
    let mut back = Vec::new();
    let mut front = Vec::new();
    for &(p, nrm) in walls {
        let poly = clip_plane_to_box(p, nrm, wall_box.0, wall_box.1);
        let pts: Option<Vec<(f32, f32)>> =
            poly.iter().map(|&q| view.project(q).map(|(x, y, _)| (x as f32, y as f32))).collect();
        let Some(pts) = pts else { continue };
        if pts.len() < 3 {
            continue;
        }
        let mut pb = PathBuilder::new();
        pb.move_to(pts[0].0, pts[0].1);
        for q in &pts[1..] {
            pb.line_to(q.0, q.1);
        }
        pb.close();
        let Some(path) = pb.finish() else { continue };
        if dot(nrm, sub(cam.eye, p)) > 0.0 {
            back.push(path);
        } else {
            front.push(path);
        }
    }
    let wall_rgb = [70, 90, 125];
    let stroke = Stroke { width: line_w, ..Stroke::default() };
    for path in &back {
        pix.fill_path(path, &paint(wall_rgb, 0.09), FillRule::Winding, Transform::identity(), None);
        pix.stroke_path(path, &paint(wall_rgb, 0.55), &stroke, Transform::identity(), None);
    }

    // Objects behind the particles.
    let objects = ObjectLayers::new(&meshes.objects, &view, &cam, snap);
    objects.draw(&mut pix, false, line_w);

    // Polyhedra: flat-shaded faces into a depth buffer the spheres then test against.
    let by_id: std::collections::HashMap<u32, usize> =
        if meshes.faces.is_empty() { Default::default() } else { (0..n).map(|i| (snap.ids[i], i)).collect() };
    let mut is_poly = vec![false; if meshes.faces.is_empty() { 0 } else { n }];
    let mut poly_ids = std::collections::BTreeSet::new();
    let mut zbuf = Vec::new();
    if !meshes.faces.is_empty() {
        zbuf = vec![f32::INFINITY; w as usize * h as usize];
        let data = pix.data_mut();
        for f in &meshes.faces {
            poly_ids.insert(f.id);
            let rgb = match by_id.get(&f.id) {
                Some(&i) => {
                    is_poly[i] = true;
                    colors[i]
                }
                None => legend_color(&legend, opts.color, f),
            };
            draw_face(data, &mut zbuf, w as usize, h as usize, &view, &f.verts, rgb);
        }
    }

    // Spheres: project (parallel), sort far to near, draw.
    let (wf, hf) = (w as f32, h as f32);
    let mut discs: Vec<Disc> = (0..n)
        .into_par_iter()
        .filter_map(|i| {
            let p = snap.pos[i];
            if !p.iter().all(|x| x.is_finite()) || is_poly.get(i) == Some(&true) {
                return None;
            }
            let (x, y, z) = view.project([p[0] as f64, p[1] as f64, p[2] as f64])?;
            let r = (view.focal * p[3].abs() as f64 / z) as f32;
            let (x, y) = (x as f32, y as f32);
            let rr = r + 1.0;
            if x + rr < 0.0 || y + rr < 0.0 || x - rr > wf || y - rr > hf {
                return None;
            }
            Some(Disc { depth: z as f32, x, y, r, zr: p[3].abs() as f32, rgb: colors[i] })
        })
        .collect();
    discs.par_sort_by(|a, b| b.depth.total_cmp(&a.depth));
    {
        let data = pix.data_mut();
        let zb = (!zbuf.is_empty()).then_some(zbuf.as_slice());
        for d in &discs {
            draw_disc(data, zb, w as usize, h as usize, d);
        }
    }
    objects.draw(&mut pix, true, line_w);

    for path in &front {
        pix.fill_path(path, &paint(wall_rgb, 0.03), FillRule::Winding, Transform::identity(), None);
        pix.stroke_path(path, &paint(wall_rgb, 0.45), &stroke, Transform::identity(), None);
    }

    // Title and legend.
    let mut title = String::new();
    if snap.time.is_finite() {
        title.push_str(&format!("t = {} s   ", fmt_value(snap.time)));
    }
    let n_poly = poly_ids.len();
    if n_poly == 0 {
        title.push_str(&format!("step {}   {} spheres", snap.step, n));
    } else {
        let n_sph = n.saturating_sub(is_poly.iter().filter(|&&b| b).count());
        title.push_str(&format!("step {}   {n_sph} spheres, {n_poly} polyhedra", snap.step));
    }
    fill_rect(&mut pix, 0.0, 0.0, wf, title_h as f32, [255, 255, 255], 0.6);
    draw_text(&mut pix, ch, ch, s, &title, TEXT);
    draw_legend(&mut pix, &legend, s, w as i32 - leg_w - ch / 2, title_h + ch / 2, leg_w, leg_h);
    Ok(pix)
}

/// The (min, max) corners of the finite particles' spheres (centre -/+ radius); inverted
/// (min > max) when there are none.
pub(crate) fn particle_extent(snap: &Snapshot) -> ([f64; 3], [f64; 3]) {
    snap.pos
        .par_iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .fold(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(mut lo, mut hi), p| {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k] as f64 - p[3].abs() as f64);
                    hi[k] = hi[k].max(p[k] as f64 + p[3].abs() as f64);
                }
                (lo, hi)
            },
        )
        .reduce(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |a, b| {
                let mut r = a;
                for k in 0..3 {
                    r.0[k] = a.0[k].min(b.0[k]);
                    r.1[k] = a.1[k].max(b.1[k]);
                }
                r
            },
        )
}

/// Draws one shaded, anti-aliased disc into straight RGBA `data` (opaque).
/// With `zbuf` (per pixel, the depth of the nearest polygon), pixels where the sphere's
/// surface lies behind a polygon are left alone.
fn draw_disc(data: &mut [u8], zbuf: Option<&[f32]>, w: usize, h: usize, d: &Disc) {
    const L: [f32; 3] = LIGHT;
    // Blinn half vector of L and the view direction (0, 0, 1).
    const HV: [f32; 3] = [-0.2754, 0.3672, 0.8882];
    let r = d.r.max(0.6);
    let reach = r + 0.5;
    let x0 = ((d.x - reach).floor().max(0.0)) as usize;
    let y0 = ((d.y - reach).floor().max(0.0)) as usize;
    let x1 = ((d.x + reach).ceil().min(w as f32 - 1.0)).max(0.0) as usize;
    let y1 = ((d.y + reach).ceil().min(h as f32 - 1.0)).max(0.0) as usize;
    if x0 > x1 || y0 > y1 {
        return;
    }
    let inv_r = 1.0 / r;
    let base = [d.rgb[0] as f32, d.rgb[1] as f32, d.rgb[2] as f32];
    for py in y0..=y1 {
        let dy = py as f32 + 0.5 - d.y;
        let row = py * w;
        for px in x0..=x1 {
            let dx = px as f32 + 0.5 - d.x;
            let d2 = dx * dx + dy * dy;
            if d2 >= reach * reach {
                continue;
            }
            let dist = d2.sqrt();
            let cov = (reach - dist).min(1.0);
            let nx = dx * inv_r;
            let ny = -dy * inv_r;
            let rho2 = (nx * nx + ny * ny).min(1.0);
            let nz = (1.0 - rho2).sqrt();
            if let Some(zb) = zbuf {
                if d.depth - d.zr * nz >= zb[row + px] {
                    continue;
                }
            }
            let lam = (nx * L[0] + ny * L[1] + nz * L[2]).max(0.0);
            let nh = (nx * HV[0] + ny * HV[1] + nz * HV[2]).max(0.0);
            let nh2 = nh * nh;
            let nh4 = nh2 * nh2;
            let nh8 = nh4 * nh4;
            let spec = 0.22 * 255.0 * nh8 * nh8 * nh8;
            let shade = 0.30 + 0.70 * lam;
            let i = 4 * (row + px);
            let px_ = &mut data[i..i + 3];
            for k in 0..3 {
                let c = (base[k] * shade + spec).min(255.0);
                let v = cov * c + (1.0 - cov) * px_[k] as f32;
                px_[k] = v.round() as u8;
            }
        }
    }
}

/// Light from the upper left, towards the scene (camera coordinates: right, up, to-viewer).
const LIGHT: [f32; 3] = [-0.4915, 0.6554, 0.5735];

// ---------------------------------------------------------------------------------------------
// Polygon meshes: polyhedral particles and boundary objects.

/// What is drawn with a snapshot besides its spheres: polyhedral particles as flat-shaded
/// faces (depth-tested against the spheres; the particle's own entry in the snapshot is not
/// drawn as a disc) and boundary objects as translucent, outlined surfaces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Meshes {
    /// Faces of polyhedral particles.
    pub faces: Vec<ParticleFace>,
    /// Polygons of boundary objects.
    pub objects: Vec<ObjectPolygon>,
}

impl Meshes {
    /// The polyhedra and objects that belong to the snapshot file `snapshot`
    /// ([`find_polyhedra_vtp`], [`find_objects_vtp`]); empty when a run wrote none.
    /// Errors (an unreadable file) name the file.
    pub fn for_snapshot(snapshot: &Path) -> Result<Meshes, IoError> {
        let faces = match find_polyhedra_vtp(snapshot) {
            Some(p) => read_polyhedra_vtp(&p)?,
            None => Vec::new(),
        };
        let objects = match find_objects_vtp(snapshot) {
            Some(p) => read_objects_vtp(&p)?,
            None => Vec::new(),
        };
        Ok(Meshes { faces, objects })
    }

    /// The faces of the polyhedral particles of `snap` (`shapes[type]`, body frame, `None`
    /// for spheres) at their poses, as [`super::write_polyhedra_vtp`] writes them.
    pub fn polyhedra_of(snap: &Snapshot, shapes: &[Option<crate::shape::ConvexShape>]) -> Vec<ParticleFace> {
        use blaze_kernels::math::{Quat, Vec3};
        let mut out = Vec::new();
        let n = snap.pos.len().min(snap.types.len()).min(snap.ids.len()).min(snap.vel.len());
        for i in 0..n {
            let Some(Some(shape)) = shapes.get(snap.types[i] as usize) else {
                continue;
            };
            let q = snap.orient.get(i).map(|q| Quat::from4(*q)).unwrap_or(Quat::IDENTITY);
            let x = Vec3::from4(snap.pos[i]);
            let verts: Vec<[f64; 3]> = shape
                .vertices()
                .iter()
                .map(|p| {
                    let v = x + q.rotate(Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real));
                    [v.x as f64, v.y as f64, v.z as f64]
                })
                .collect();
            let v = snap.vel[i];
            for f in shape.faces() {
                out.push(ParticleFace {
                    id: snap.ids[i],
                    ty: snap.types[i],
                    vel: [v[0] as f64, v[1] as f64, v[2] as f64],
                    verts: f.vertices.iter().map(|&k| verts[k]).collect(),
                });
            }
        }
        out
    }

    /// The active objects' surfaces in their current pose (`rows`), as
    /// [`super::write_objects_vtp`] writes them.
    pub fn objects_of(
        table: &crate::objects::ObjectTable,
        rows: &[blaze_kernels::objects::WallObject],
        origin: [f64; 3],
    ) -> Vec<ObjectPolygon> {
        let mut posed = table.clone();
        posed.rows = rows.to_vec();
        let mut out = Vec::new();
        for (o, row) in rows.iter().enumerate() {
            if !row.active() {
                continue;
            }
            let (pts, polys) = posed.surface(o, origin, 48);
            for poly in polys {
                out.push(ObjectPolygon { object: o as i32, verts: poly.iter().map(|&k| pts[k]).collect() });
            }
        }
        out
    }

    pub(crate) fn vertices(&self) -> impl Iterator<Item = &[f64; 3]> {
        self.faces.iter().flat_map(|f| f.verts.iter()).chain(self.objects.iter().flat_map(|o| o.verts.iter()))
    }
}

/// The colour `legend` gives a polyhedron that is not in the snapshot (by its own velocity,
/// type or id).
fn legend_color(legend: &Legend, color: ColorBy, f: &ParticleFace) -> [u8; 3] {
    let on_bar = |x: f64| match legend {
        Legend::Bar { min, max, .. } if max > min => colormap((x - min) / (max - min)),
        _ => colormap(0.0),
    };
    match color {
        ColorBy::Type => type_color(f.ty),
        ColorBy::Id => on_bar(f.id as f64),
        ColorBy::Velocity => on_bar(norm(f.vel)),
    }
}

/// Rasterises one convex polygon (scene coordinates) into straight RGBA `data` with a depth
/// test against `zbuf` (depth along the view direction per pixel, updated): flat Lambert +
/// ambient shading from its normal (lit from whichever side faces the camera), the pixels
/// within 0.75 px of its edges darkened to outline it. Polygons crossing the near plane are
/// skipped.
fn draw_face(data: &mut [u8], zbuf: &mut [f32], w: usize, h: usize, view: &View, verts: &[[f64; 3]], rgb: [u8; 3]) {
    if verts.len() < 3 || !verts.iter().all(|v| finite3(*v)) {
        return;
    }
    let cv: Vec<[f64; 3]> = verts.iter().map(|&v| view.cam(v)).collect();
    if cv.iter().any(|c| c[2] <= view.near) {
        return;
    }
    let nn = polygon_area_normal(&cv);
    if norm(nn) == 0.0 {
        return;
    }
    let mut nrm = normalize(nn);
    // Face the camera (at the origin of camera coordinates).
    if dot(nrm, cv[0]) > 0.0 {
        nrm = [-nrm[0], -nrm[1], -nrm[2]];
    }
    let lam = (nrm[0] as f32 * LIGHT[0] + nrm[1] as f32 * LIGHT[1] - nrm[2] as f32 * LIGHT[2]).max(0.0);
    let shade = 0.30 + 0.70 * lam;
    let face = rgb.map(|c| (c as f32 * shade).round().min(255.0) as u8);
    let edge = rgb.map(|c| (c as f32 * shade * 0.72).round().min(255.0) as u8);
    let pts: Vec<(f64, f64)> =
        cv.iter().map(|c| (view.cx + c[0] * view.focal / c[2], view.cy - c[1] * view.focal / c[2])).collect();
    let m = pts.len();
    let mut area = 0.0;
    for i in 0..m {
        let (a, b) = (pts[i], pts[(i + 1) % m]);
        area += a.0 * b.1 - b.0 * a.1;
    }
    if area == 0.0 {
        return;
    }
    let sgn = area.signum();
    // Edge lines a x + b y + c >= 0 inside, (a, b) unit.
    let edges: Vec<(f64, f64, f64)> = (0..m)
        .filter_map(|i| {
            let (p, q) = (pts[i], pts[(i + 1) % m]);
            let (a, b) = (-(q.1 - p.1) * sgn, (q.0 - p.0) * sgn);
            let l = (a * a + b * b).sqrt();
            (l > 0.0).then(|| (a / l, b / l, -(a * p.0 + b * p.1) / l))
        })
        .collect();
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in &pts {
        x0 = x0.min(p.0);
        y0 = y0.min(p.1);
        x1 = x1.max(p.0);
        y1 = y1.max(p.1);
    }
    let xa = x0.floor().max(0.0) as usize;
    let ya = y0.floor().max(0.0) as usize;
    let xb = (x1.ceil().min(w as f64 - 1.0)).max(-1.0);
    let yb = (y1.ceil().min(h as f64 - 1.0)).max(-1.0);
    if xb < 0.0 || yb < 0.0 || (xa as f64) > xb || (ya as f64) > yb {
        return;
    }
    let (xb, yb) = (xb as usize, yb as usize);
    // Depth along the ray through a pixel: the plane n.X = d0 met by X = t (dx, dy, 1).
    let d0 = dot(nrm, cv[0]);
    let mean_depth = cv.iter().map(|c| c[2]).sum::<f64>() / m as f64;
    for py in ya..=yb {
        let fy = py as f64 + 0.5;
        let dy = (view.cy - fy) / view.focal;
        for px in xa..=xb {
            let fx = px as f64 + 0.5;
            let mut dmin = f64::INFINITY;
            for &(a, b, c) in &edges {
                dmin = dmin.min(a * fx + b * fy + c);
            }
            if dmin < 0.0 {
                continue;
            }
            let dx = (fx - view.cx) / view.focal;
            let den = nrm[0] * dx + nrm[1] * dy + nrm[2];
            let t = d0 / den;
            let z = if t.is_finite() && t > 0.0 { t } else { mean_depth } as f32;
            let k = py * w + px;
            if z >= zbuf[k] {
                continue;
            }
            zbuf[k] = z;
            let c = if dmin < 0.75 { edge } else { face };
            data[4 * k..4 * k + 3].copy_from_slice(&c);
        }
    }
}

/// Objects' polygons projected and split like the walls: those behind the particles (the
/// camera and the particles' centre on the same side of the polygon's plane) and those in
/// front, each as one filled path, with the outline edges (boundary, feature and silhouette
/// edges of each object) of each kind.
struct ObjectLayers {
    /// (fill, outline) for behind (0) and in front (1).
    layers: [(Option<tiny_skia::Path>, Option<tiny_skia::Path>); 2],
}

impl ObjectLayers {
    const RGB: [u8; 3] = [96, 72, 140];

    fn new(polys: &[ObjectPolygon], view: &View, cam: &Camera, snap: &Snapshot) -> ObjectLayers {
        let mut out = ObjectLayers { layers: [(None, None), (None, None)] };
        if polys.is_empty() {
            return out;
        }
        // The particles' centre; without particles, the objects' vertex mean.
        let mean = |it: &mut dyn Iterator<Item = [f64; 3]>| {
            let (mut acc, mut k) = ([0.0; 3], 0usize);
            for p in it.filter(|p| finite3(*p)) {
                for q in 0..3 {
                    acc[q] += p[q];
                }
                k += 1;
            }
            (k > 0).then(|| acc.map(|a| a / k as f64))
        };
        let reference = mean(&mut snap.pos.iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]))
            .or_else(|| mean(&mut polys.iter().flat_map(|p| p.verts.iter().copied())))
            .unwrap_or([0.0; 3]);
        // Per object: vertex mean (to orient normals outwards for silhouettes).
        let mut centres = std::collections::HashMap::<i32, ([f64; 3], usize)>::new();
        for p in polys {
            let e = centres.entry(p.object).or_insert(([0.0; 3], 0));
            for v in p.verts.iter().filter(|v| finite3(**v)) {
                for q in 0..3 {
                    e.0[q] += v[q];
                }
                e.1 += 1;
            }
        }
        let mut pbs = [PathBuilder::new(), PathBuilder::new()];
        let mut ebs = [PathBuilder::new(), PathBuilder::new()];
        // Edge key (object, sorted endpoint bits) -> (faces seen, first face normal, front?, toward camera?)
        type Key = (i32, [u64; 6]);
        let mut edge_map = std::collections::HashMap::<Key, (usize, [f64; 3], bool, bool, [f64; 3], [f64; 3])>::new();
        let mut order: Vec<Key> = Vec::new();
        for p in polys {
            if p.verts.len() < 2 || !p.verts.iter().all(|v| finite3(*v)) {
                continue;
            }
            let nn = polygon_area_normal(&p.verts);
            let c = p.verts.iter().fold([0.0; 3], |a, v| [a[0] + v[0], a[1] + v[1], a[2] + v[2]]);
            let c = c.map(|x| x / p.verts.len() as f64);
            let (nrm, front, toward) = if norm(nn) > 0.0 {
                let mut nrm = normalize(nn);
                let (sc, sk) = centres[&p.object];
                let oc = sc.map(|x| x / sk.max(1) as f64);
                if dot(nrm, sub(c, oc)) < 0.0 {
                    nrm = nrm.map(|x| -x);
                }
                let s_cam = dot(nrm, sub(cam.eye, c));
                let s_ref = dot(nrm, sub(reference, c));
                (nrm, s_cam * s_ref < 0.0, s_cam > 0.0)
            } else {
                ([0.0; 3], true, true)
            };
            let pts: Option<Vec<(f32, f32)>> =
                p.verts.iter().map(|&q| view.project(q).map(|(x, y, _)| (x as f32, y as f32))).collect();
            let Some(mut pts) = pts else { continue };
            if pts.len() >= 3 {
                let mut area = 0.0f32;
                for i in 0..pts.len() {
                    let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                    area += a.0 * b.1 - b.0 * a.1;
                }
                if area < 0.0 {
                    pts.reverse();
                }
                let pb = &mut pbs[front as usize];
                pb.move_to(pts[0].0, pts[0].1);
                for q in &pts[1..] {
                    pb.line_to(q.0, q.1);
                }
                pb.close();
            }
            let m = p.verts.len();
            for i in 0..m {
                let (a, b) = (p.verts[i], p.verts[(i + 1) % m]);
                let (ka, kb) = (a.map(f64::to_bits), b.map(f64::to_bits));
                let (lo, hi) = if ka <= kb { (ka, kb) } else { (kb, ka) };
                let key = (p.object, [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]]);
                match edge_map.get_mut(&key) {
                    Some(e) => {
                        e.0 += 1;
                        let feature = e.1 != [0.0; 3] && nrm != [0.0; 3] && dot(e.1, nrm) < 0.94;
                        let silhouette = e.3 != toward;
                        // Drawn: mark it as a boundary-like edge (count 1) when it should show.
                        if feature || silhouette {
                            e.0 = 1;
                        }
                        e.2 |= front;
                    }
                    None => {
                        order.push(key);
                        edge_map.insert(key, (1, nrm, front, toward, a, b));
                    }
                }
            }
        }
        for key in &order {
            let (count, _, front, _, a, b) = edge_map[key];
            if count != 1 {
                continue;
            }
            let (Some(pa), Some(pb)) = (view.project(a), view.project(b)) else {
                continue;
            };
            let eb = &mut ebs[front as usize];
            eb.move_to(pa.0 as f32, pa.1 as f32);
            eb.line_to(pb.0 as f32, pb.1 as f32);
        }
        for (k, (pb, eb)) in pbs.into_iter().zip(ebs).enumerate() {
            out.layers[k] = (pb.finish(), eb.finish());
        }
        out
    }

    /// Draws the layer behind the particles (`front = false`) or in front of them.
    fn draw(&self, pix: &mut Pixmap, front: bool, line_w: f32) {
        let (fill, edges) = &self.layers[front as usize];
        let (fa, ea) = if front { (0.06, 0.6) } else { (0.10, 0.45) };
        if let Some(path) = fill {
            pix.fill_path(path, &paint(Self::RGB, fa), FillRule::Winding, Transform::identity(), None);
        }
        if let Some(path) = edges {
            let stroke = Stroke { width: line_w, ..Stroke::default() };
            pix.stroke_path(path, &paint(Self::RGB, ea), &stroke, Transform::identity(), None);
        }
    }
}

fn draw_legend(pix: &mut Pixmap, legend: &Legend, s: u32, x: i32, y: i32, lw: i32, lh: i32) {
    let ch = 8 * s as i32;
    let pad = ch;
    fill_rect(pix, x as f32, y as f32, lw as f32, lh as f32, [255, 255, 255], 0.82);
    stroke_rect(pix, x as f32 + 0.5, y as f32 + 0.5, lw as f32 - 1.0, lh as f32 - 1.0, [200, 204, 212], 1.0);
    let (x, y) = (x + pad, y + pad);
    match legend {
        Legend::Bar { label, min, max } => {
            draw_text(pix, x, y, s, label, TEXT);
            let bar_w = 2 * ch;
            let bar_h = 12 * ch;
            let by = y + ch + ch / 2;
            for j in 0..bar_h {
                let t = 1.0 - (j as f64 + 0.5) / bar_h as f64;
                fill_rect(pix, x as f32, (by + j) as f32, bar_w as f32, 1.0, colormap(t), 1.0);
            }
            stroke_rect(
                pix,
                x as f32 + 0.5,
                by as f32 + 0.5,
                bar_w as f32 - 1.0,
                bar_h as f32 - 1.0,
                [90, 94, 104],
                1.0,
            );
            let tx = x + bar_w + ch / 2;
            draw_text(pix, tx, by, s, &fmt_value(*max), TEXT);
            draw_text(pix, tx, by + bar_h - ch, s, &fmt_value(*min), TEXT);
        }
        Legend::Types(types) => {
            draw_text(pix, x, y, s, "type (count)", TEXT);
            let step = ch * 3 / 2;
            for (k, (t, c)) in types.iter().enumerate() {
                let ty = y + (k as i32 + 1) * step;
                fill_rect(pix, x as f32, ty as f32, ch as f32, ch as f32, type_color(*t), 1.0);
                draw_text(pix, x + 2 * ch, ty, s, &format!("{t}  ({c})"), TEXT);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::TempDir;
    use super::super::vtk::read::*;
    use super::super::{write_snapshot_vtu, write_walls_vtp};
    use super::*;

    /// 50 spheres on a jittered grid in a unit box, slow, ids 0..49, two types.
    fn fifty() -> SnapshotData {
        let mut d = SnapshotData { time: 0.25, step: 2500, ..Default::default() };
        for i in 0..50u32 {
            let (a, b, c) = (i % 5, (i / 5) % 5, i / 25);
            let r = 0.05 + 0.01 * (i % 3) as Real;
            d.pos.push([0.15 + 0.17 * a as Real, 0.15 + 0.17 * b as Real, 0.1 + 0.12 * c as Real, r]);
            d.vel.push([0.01 * (i % 7) as Real, 0.0, -0.02, 0.0]);
            d.omega.push([0.0; 4]);
            d.ids.push(i);
            d.types.push(i % 2);
        }
        d
    }

    fn box_walls() -> Vec<([f64; 3], [f64; 3])> {
        vec![
            ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            ([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0]),
        ]
    }

    const UNIT: ([f64; 3], [f64; 3]) = ([0.0; 3], [1.0; 3]);

    fn variance(p: &Pixmap) -> f64 {
        let px = p.pixels();
        let lum: Vec<f64> =
            px.iter().map(|c| 0.299 * c.red() as f64 + 0.587 * c.green() as f64 + 0.114 * c.blue() as f64).collect();
        let m = lum.iter().sum::<f64>() / lum.len() as f64;
        lum.iter().map(|l| (l - m) * (l - m)).sum::<f64>() / lum.len() as f64
    }

    #[test]
    fn fifty_spheres_render_to_a_png_of_the_requested_size() {
        let dir = TempDir::new("render");
        let d = fifty();
        for (color, name) in [(ColorBy::Velocity, "v.png"), (ColorBy::Type, "t.png"), (ColorBy::Id, "i.png")] {
            let path = dir.0.join("pics").join(name);
            let opts = RenderOptions { width: 640, height: 480, color, camera: None };
            render_snapshot_png(&path, &d.as_snapshot(), &box_walls(), Some(UNIT), &Meshes::default(), &opts).unwrap();
            let back = Pixmap::load_png(&path).expect("decodes");
            assert_eq!((back.width(), back.height()), (640, 480));
            let var = variance(&back);
            assert!(var > 100.0, "{name}: image looks blank (variance {var})");
            if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
                std::fs::copy(&path, Path::new(&keep).join(name)).unwrap();
            }
        }
    }

    /// One big sphere at the camera target, among small ones: the centre pixel shows its
    /// colour (blue for type 0; red for the fastest sphere under velocity colouring).
    #[test]
    fn sphere_at_the_target_colours_the_centre_pixel() {
        let mut d = fifty();
        d.pos.push([0.5, 0.5, 0.5, 0.1]);
        d.vel.push([0.0, 0.0, -3.0, 0.0]); // the fastest
        d.omega.push([0.0; 4]);
        d.ids.push(50);
        d.types.push(0);
        for t in d.types.iter_mut().take(50) {
            *t = 1;
        }
        let cam = Camera { eye: [0.5, -2.0, 0.5], target: [0.5, 0.5, 0.5], up: [0.0, 0.0, 1.0], fov_deg: 30.0 };
        let path = Path::new("unused.png");
        let mut opts = RenderOptions { width: 320, height: 240, color: ColorBy::Type, camera: Some(cam) };
        let pix = render_pixmap(path, &d.as_snapshot(), &[], None, &opts).unwrap();
        let c = pix.pixel(160, 120).unwrap();
        assert!(c.blue() > c.red() + 40 && c.blue() > c.green() + 20, "type 0 should be blue: {c:?}");

        opts.color = ColorBy::Velocity;
        let pix = render_pixmap(path, &d.as_snapshot(), &[], None, &opts).unwrap();
        let c = pix.pixel(160, 120).unwrap();
        assert!(c.red() > c.blue() + 60 && c.red() > c.green(), "fastest should be red: {c:?}");
        // A corner shows the background.
        let bg = pix.pixel(2, h_minus(&pix, 3)).unwrap();
        assert_eq!((bg.red(), bg.green(), bg.blue()), (BACKGROUND[0], BACKGROUND[1], BACKGROUND[2]));
    }

    fn h_minus(p: &Pixmap, k: u32) -> u32 {
        p.height() - k
    }

    #[test]
    fn bad_inputs_name_the_file() {
        let d = fifty();
        let path = Path::new("/nonexistent-dir-for-test/x.png");
        let opts = RenderOptions { width: 4, ..Default::default() };
        let e = render_snapshot_png(path, &d.as_snapshot(), &[], None, &Meshes::default(), &opts).unwrap_err();
        assert_eq!(e.path(), path);
        assert!(e.to_string().contains("image size"), "{e}");
        let cam = Camera { eye: [0.0; 3], target: [0.0; 3], up: [0.0, 0.0, 1.0], fov_deg: 30.0 };
        let opts = RenderOptions { camera: Some(cam), ..Default::default() };
        let e = render_snapshot_png(path, &d.as_snapshot(), &[], None, &Meshes::default(), &opts).unwrap_err();
        assert!(e.to_string().contains("coincide"), "{e}");
        let mut short = d.as_snapshot();
        short.ids = &d.ids[..3];
        let e =
            render_snapshot_png(path, &short, &[], None, &Meshes::default(), &RenderOptions::default()).unwrap_err();
        assert!(matches!(e, IoError::InvalidSnapshot { .. }), "{e}");
    }

    #[test]
    fn empty_snapshot_renders() {
        let d = SnapshotData::default();
        let pix =
            render_pixmap(Path::new("e.png"), &d.as_snapshot(), &box_walls(), Some(UNIT), &RenderOptions::default())
                .unwrap();
        assert_eq!(pix.width(), 1280);
    }

    #[test]
    fn vtu_and_vtp_read_back() {
        let dir = TempDir::new("renderio");
        let d = fifty();
        let vtu = dir.0.join("snapshots").join("particles_002500.vtu");
        write_snapshot_vtu(&vtu, &d.as_snapshot()).unwrap();
        std::fs::write(
            dir.0.join("particles.pvd"),
            "<VTKFile>\n  <Collection>\n    <DataSet timestep=\"0.25\" group=\"\" part=\"0\" file=\"snapshots/particles_002500.vtu\"/>\n  </Collection>\n</VTKFile>\n",
        )
        .unwrap();
        write_walls_vtp(&dir.0.join("walls.vtp"), &box_walls(), UNIT.0, UNIT.1).unwrap();

        let back = read_snapshot_vtu(&vtu).unwrap();
        assert_eq!(back, d);
        let wp = find_walls_vtp(&vtu).unwrap();
        assert_eq!(wp, dir.0.join("walls.vtp"));
        let walls = read_walls_vtp(&wp).unwrap();
        assert_eq!(walls.bounds, Some(UNIT));
        assert_eq!(walls.planes.len(), 5);
        for ((p0, n0), (p, n)) in box_walls().iter().zip(&walls.planes) {
            assert_eq!(n0, n);
            // The point lies on the original plane.
            assert!(dot(*n, sub(*p, *p0)).abs() < 1e-12);
        }
        // Rendering what was read back gives the same picture as rendering the original.
        let opts = RenderOptions { width: 200, height: 150, ..Default::default() };
        let a = render_pixmap(&vtu, &d.as_snapshot(), &box_walls(), Some(UNIT), &opts).unwrap();
        let b = render_pixmap(&vtu, &back.as_snapshot(), &walls.planes, walls.bounds, &opts).unwrap();
        assert!(a.data() == b.data());

        let e = read_snapshot_vtu(&dir.0.join("walls.vtp")).unwrap_err();
        assert!(e.to_string().contains("walls.vtp"), "{e}");
        let e = read_snapshot_vtu(&dir.0.join("missing.vtu")).unwrap_err();
        assert!(e.to_string().contains("missing.vtu"), "{e}");
    }

    // ---- polyhedra and objects -----------------------------------------------------------

    const ORANGE_TYPE: u32 = 1; // type_color(1) = [255, 127, 14]

    /// One cube of edge 0.2 (type 1, id 7) at the centre of the unit box, seen obliquely.
    fn one_cube() -> (SnapshotData, Vec<Option<crate::shape::ConvexShape>>, Camera) {
        let d = SnapshotData {
            time: 0.5,
            step: 10,
            pos: vec![[0.5, 0.5, 0.5, 0.1 * (3 as Real).sqrt()]],
            vel: vec![[0.0, 0.0, -1.0, 0.0]],
            omega: vec![[0.0; 4]],
            ids: vec![7],
            types: vec![ORANGE_TYPE],
        };
        let shapes = vec![None, Some(crate::shape::ConvexShape::cube(0.2).unwrap())];
        let cam = Camera { eye: [1.6, -1.4, 1.5], target: [0.5, 0.5, 0.5], up: [0.0, 0.0, 1.0], fov_deg: 30.0 };
        (d, shapes, cam)
    }

    fn opts_for(cam: Camera) -> RenderOptions {
        RenderOptions { width: 320, height: 240, color: ColorBy::Type, camera: Some(cam) }
    }

    /// The picture of the polyhedra (and spheres) of `d` seen by `cam`, without walls.
    fn render_shapes(d: &SnapshotData, shapes: &[Option<crate::shape::ConvexShape>], cam: Camera) -> tiny_skia::Pixmap {
        let snap = d.as_snapshot();
        let meshes = Meshes { faces: Meshes::polyhedra_of(&snap, shapes), objects: Vec::new() };
        render_snapshot_pixmap(Path::new("x.png"), &snap, &[], None, &meshes, &opts_for(cam), None).unwrap()
    }

    fn is_bg(c: tiny_skia::PremultipliedColorU8) -> bool {
        (c.red(), c.green(), c.blue()) == (BACKGROUND[0], BACKGROUND[1], BACKGROUND[2])
    }
    fn orange(c: tiny_skia::PremultipliedColorU8) -> bool {
        c.red() as i32 > c.blue() as i32 + 60 && c.red() > c.green()
    }
    fn blue(c: tiny_skia::PremultipliedColorU8) -> bool {
        c.blue() as i32 > c.red() as i32 + 40
    }

    /// The picture area away from the title bar and the legend (top right).
    fn scene_area(x: u32, y: u32) -> bool {
        x < 190 && y > 30
    }

    /// A cube's faces cover its projection (in its colour) and nothing else: outside the box
    /// around its projected corners every pixel is background, so its entry in the snapshot
    /// (a sphere of its bounding radius) is not drawn as a disc as well.
    #[test]
    fn one_cube_renders_in_its_colour_where_it_projects_and_nowhere_else() {
        let (d, shapes, cam) = one_cube();
        let snap = d.as_snapshot();
        let opts = opts_for(cam);
        let meshes = Meshes { faces: Meshes::polyhedra_of(&snap, &shapes), objects: Vec::new() };
        assert_eq!(meshes.faces.len(), 6);
        let path = Path::new("cube.png");
        let pix = render_snapshot_pixmap(path, &snap, &[], None, &meshes, &opts, None).unwrap();
        if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
            pix.save_png(Path::new(&keep).join("cube.png")).unwrap();
        }
        let view = View::new(&cam, 320, 240, 1e-6).unwrap();
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for f in &meshes.faces {
            for &v in &f.verts {
                let (x, y, _) = view.project(v).unwrap();
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
        assert!(x1 - x0 > 20.0 && y1 - y0 > 20.0, "cube projects to {x0}..{x1} x {y0}..{y1}");
        let (mut inside, mut coloured) = (0, 0);
        for y in 0..240 {
            for x in 0..320 {
                let c = pix.pixel(x, y).unwrap();
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let in_box = fx >= x0 - 1.0 && fx <= x1 + 1.0 && fy >= y0 - 1.0 && fy <= y1 + 1.0;
                if in_box {
                    inside += 1;
                    coloured += orange(c) as usize;
                } else if scene_area(x, y) {
                    assert!(is_bg(c), "pixel ({x}, {y}) outside the cube's box is {c:?}");
                }
            }
        }
        // A cube's outline (a hexagon here) fills well over half of its bounding box.
        assert!(coloured * 2 > inside, "{coloured} of {inside} pixels in the cube's box are orange");
        let c = pix.pixel(160, 120).unwrap();
        assert!(orange(c), "centre pixel {c:?}");

        // The same snapshot without the polyhedra: its disc reaches past the cube's box.
        let disc = render_snapshot_pixmap(path, &snap, &[], None, &Meshes::default(), &opts, None).unwrap();
        let outside = (0..240u32)
            .flat_map(|y| (0..320u32).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                scene_area(x, y) && !(fx >= x0 - 1.0 && fx <= x1 + 1.0 && fy >= y0 - 1.0 && fy <= y1 + 1.0)
            })
            .filter(|&(x, y)| !is_bg(disc.pixel(x, y).unwrap()))
            .count();
        assert!(outside > 20, "the bounding-sphere disc should show outside the cube's box");
    }

    /// A small sphere between the camera and the cube hides the cube at the centre pixel; the
    /// same sphere behind the cube is hidden entirely.
    #[test]
    fn sphere_in_front_of_a_cube_hides_it_and_behind_it_is_hidden() {
        let (mut d, shapes, cam) = one_cube();
        let dir = normalize(sub(cam.eye, cam.target));
        for (sign, front) in [(1.0, true), (-1.0, false)] {
            let c = [0.5 + sign * 0.4 * dir[0], 0.5 + sign * 0.4 * dir[1], 0.5 + sign * 0.4 * dir[2]];
            d.pos.truncate(1);
            d.vel.truncate(1);
            d.omega.truncate(1);
            d.ids.truncate(1);
            d.types.truncate(1);
            d.pos.push([c[0] as Real, c[1] as Real, c[2] as Real, 0.05]);
            d.vel.push([0.0; 4]);
            d.omega.push([0.0; 4]);
            d.ids.push(3);
            d.types.push(0); // blue
            let pix = render_shapes(&d, &shapes, cam);
            let centre = pix.pixel(160, 120).unwrap();
            let blues = (0..240u32)
                .flat_map(|y| (0..320u32).map(move |x| (x, y)))
                .filter(|&(x, y)| scene_area(x, y) && blue(pix.pixel(x, y).unwrap()))
                .count();
            if front {
                assert!(blue(centre), "sphere in front: centre pixel {centre:?}");
                // Around the sphere the cube still shows.
                assert!(orange(pix.pixel(160, 120 + 25).unwrap()) || orange(pix.pixel(160 + 25, 120).unwrap()));
                assert!(blues > 50, "{blues} blue pixels");
            } else {
                assert!(orange(centre), "sphere behind: centre pixel {centre:?}");
                assert_eq!(blues, 0, "the sphere behind the cube shows");
            }
        }
    }

    /// A sphere half sunk into a cube face: the depth test is per pixel, so part of the disc
    /// shows and part is hidden.
    #[test]
    fn sphere_cutting_a_cube_face_is_partly_hidden() {
        let (mut d, shapes, _) = one_cube();
        let cam = Camera { eye: [0.5, -2.0, 0.5], target: [0.5, 0.5, 0.5], up: [0.0, 0.0, 1.0], fov_deg: 30.0 };
        // Centred on the front face (y = 0.4) towards its top edge.
        d.pos.push([0.5, 0.4, 0.55, 0.03]);
        d.vel.push([0.0; 4]);
        d.omega.push([0.0; 4]);
        d.ids.push(3);
        d.types.push(0);
        let pix = render_shapes(&d, &shapes, cam);
        let view = View::new(&cam, 320, 240, 1e-6).unwrap();
        let (x, y, _) = view.project([0.5, 0.4, 0.55]).unwrap();
        // The half in front of the face shows as a disc (blue) over the cube (orange).
        assert!(blue(pix.pixel(x as u32, y as u32).unwrap()));
        assert!(orange(pix.pixel(x as u32 + 12, y as u32).unwrap()));
    }

    /// An object polygon (a plate under the particles) is drawn; a sphere inside a drum
    /// (an open cylinder of object polygons) stays visible through its near side.
    #[test]
    fn object_polygons_are_drawn_and_see_through() {
        let mut d = fifty();
        d.pos.truncate(1);
        d.vel.truncate(1);
        d.omega.truncate(1);
        d.ids.truncate(1);
        d.types.truncate(1);
        d.pos[0] = [0.5, 0.5, 0.5, 0.12];
        d.types[0] = 0;
        let cam = Camera { eye: [1.8, -1.6, 1.6], target: [0.5, 0.5, 0.4], up: [0.0, 0.0, 1.0], fov_deg: 35.0 };
        let plate = ObjectPolygon {
            object: 0,
            verts: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
        };
        let snap = d.as_snapshot();
        let opts = opts_for(cam);
        let view = View::new(&cam, 320, 240, 1e-6).unwrap();
        let path = Path::new("o.png");
        let none = render_snapshot_pixmap(path, &snap, &[], None, &Meshes::default(), &opts, None).unwrap();
        let meshes = Meshes { faces: Vec::new(), objects: vec![plate] };
        let pix = render_snapshot_pixmap(path, &snap, &[], None, &meshes, &opts, None).unwrap();
        if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
            pix.save_png(Path::new(&keep).join("plate.png")).unwrap();
        }
        // Inside the plate's projection, away from the sphere: tinted; without it, background.
        let (x, y, _) = view.project([0.85, 0.15, 0.0]).unwrap();
        let (x, y) = (x as u32, y as u32);
        assert!(is_bg(none.pixel(x, y).unwrap()));
        let c = pix.pixel(x, y).unwrap();
        assert!(!is_bg(c) && c.red() < BACKGROUND[0], "plate pixel {c:?}");
        // Its outline: the projected corner is drawn dark.
        let (cx, cy, _) = view.project([1.0, 0.0, 0.0]).unwrap();
        let c = pix.pixel(cx as u32, cy as u32).unwrap();
        assert!((c.red() as i32) < BACKGROUND[0] as i32 - 40, "plate corner {c:?}");
        // Far from it: background.
        assert!(is_bg(pix.pixel(3, 236).unwrap()));

        // A drum of 32 facets (radius 0.3, axis x) around the sphere.
        let n = 32;
        let mut drum = Vec::new();
        for k in 0..n {
            let (a0, a1) = (
                2.0 * std::f64::consts::PI * k as f64 / n as f64,
                2.0 * std::f64::consts::PI * ((k + 1) % n) as f64 / n as f64,
            );
            let p = |x: f64, a: f64| [x, 0.5 + 0.3 * a.cos(), 0.5 + 0.3 * a.sin()];
            drum.push(ObjectPolygon { object: 1, verts: vec![p(0.2, a0), p(0.2, a1), p(0.8, a1), p(0.8, a0)] });
        }
        let meshes = Meshes { faces: Vec::new(), objects: drum };
        let pix = render_snapshot_pixmap(path, &snap, &[], None, &meshes, &opts, None).unwrap();
        if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
            pix.save_png(Path::new(&keep).join("drum.png")).unwrap();
        }
        let (x, y, _) = view.project([0.5, 0.5, 0.5]).unwrap();
        let c = pix.pixel(x as u32, y as u32).unwrap();
        assert!(blue(c), "sphere inside the drum: {c:?}");
        // The drum changes the picture beyond the sphere (its surface and outline).
        let changed = (0..240u32)
            .flat_map(|y| (0..320u32).map(move |x| (x, y)))
            .filter(|&(x, y)| scene_area(x, y) && pix.pixel(x, y) != none.pixel(x, y))
            .count();
        assert!(changed > 2000, "{changed} pixels changed by the drum");
    }

    /// A run directory's polyhedra and objects files are found and read back; rendering what
    /// was read gives the same picture as rendering the snapshot's shapes directly.
    #[test]
    fn polyhedra_and_objects_files_are_found_and_read_back() {
        let dir = TempDir::new("renderpoly");
        let (mut d, shapes, cam) = one_cube();
        d.omega[0] = [0.0, 0.0, 2.0, 0.0];
        let vtu = dir.0.join("snapshots").join("particles_000010.vtu");
        write_snapshot_vtu(&vtu, &d.as_snapshot()).unwrap();
        assert_eq!(find_polyhedra_vtp(&vtu), None);
        let vtp = dir.0.join("snapshots").join("polyhedra_000010.vtp");
        super::super::write_polyhedra_vtp(&vtp, &d.as_snapshot(), &shapes).unwrap();
        assert_eq!(find_polyhedra_vtp(&vtu), Some(vtp.clone()));
        let faces = read_polyhedra_vtp(&vtp).unwrap();
        assert_eq!(faces.len(), 6);
        for f in &faces {
            assert_eq!((f.id, f.ty, f.verts.len()), (7, ORANGE_TYPE, 4));
            // Mean of v + w x r over the cube's corners: v.
            for k in 0..3 {
                assert!((f.vel[k] - d.vel[0][k] as f64).abs() < 1e-6, "{:?}", f.vel);
            }
        }
        let direct = Meshes { faces: Meshes::polyhedra_of(&d.as_snapshot(), &shapes), objects: Vec::new() };
        let back = Meshes::for_snapshot(&vtu).unwrap();
        assert_eq!(back.faces.len(), 6);
        assert!(back.objects.is_empty());
        let opts = opts_for(cam);
        let a = render_snapshot_pixmap(&vtu, &d.as_snapshot(), &[], None, &direct, &opts, None).unwrap();
        let b = render_snapshot_pixmap(&vtu, &d.as_snapshot(), &[], None, &back, &opts, None).unwrap();
        assert!(a.data() == b.data());

        // Objects: the per-step file wins over objects.vtp; other steps fall back to it.
        assert_eq!(find_objects_vtp(&vtu), None);
        std::fs::write(dir.0.join("objects.vtp"), "").unwrap();
        assert_eq!(find_objects_vtp(&vtu), Some(dir.0.join("objects.vtp")));
        std::fs::create_dir_all(dir.0.join("objects")).unwrap();
        let per_step = dir.0.join("objects").join("objects_000010.vtp");
        std::fs::write(&per_step, "").unwrap();
        assert_eq!(find_objects_vtp(&vtu), Some(per_step.clone()));
        let other = dir.0.join("snapshots").join("particles_000020.vtu");
        assert_eq!(find_objects_vtp(&other), Some(dir.0.join("objects.vtp")));
        let e = Meshes::for_snapshot(&vtu).unwrap_err();
        assert!(e.to_string().contains("objects_000010.vtp"), "{e}");
    }

    #[test]
    #[ignore = "timing: cargo test --release -p blaze-host render_million -- --ignored"]
    fn render_million() {
        let n = 1_000_000usize;
        let side = 100usize;
        let mut d = SnapshotData::default();
        for i in 0..n {
            let (a, b, c) = (i % side, (i / side) % side, i / (side * side));
            d.pos.push([0.01 * a as Real + 0.005, 0.01 * b as Real + 0.005, 0.01 * c as Real + 0.005, 0.005]);
            d.vel.push([0.0, 0.0, -(c as Real) * 0.01, 0.0]);
            d.omega.push([0.0; 4]);
            d.ids.push(i as u32);
            d.types.push((i % 3) as u32);
        }
        let dir = TempDir::new("million");
        let path = dir.0.join("m.png");
        let t = std::time::Instant::now();
        render_snapshot_png(
            &path,
            &d.as_snapshot(),
            &box_walls(),
            Some(UNIT),
            &Meshes::default(),
            &RenderOptions::default(),
        )
        .unwrap();
        let el = t.elapsed().as_secs_f64();
        eprintln!("1e6 spheres, 1280x960: {el:.2} s");
        if let Ok(keep) = std::env::var("BLAZE_KEEP_RENDER") {
            std::fs::copy(&path, Path::new(&keep).join("million.png")).unwrap();
        }
        assert!(el < 10.0);
    }
}
