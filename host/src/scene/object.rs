//! Boundary objects of a scene (`"objects"`): finite polygons, cylinders (drums), cone
//! frustums (hoppers), STL meshes and convex solids (prisms and boxes, closed meshes on the
//! kernel side), each with a material, an optional rotation, a translation velocity and an
//! active window, or attached to another object (`attach_to`: its motion). Turned into
//! kernel rows by `world.rs`.

use serde::Serialize;
use std::path::{Path, PathBuf};

use super::{fv, fv3, SceneError};
use crate::shape::{cross, dot, polygon_area_normal, sub};

/// Most objects a scene may define (they live in device constant memory).
pub use blaze_kernels::objects::MAX_OBJECTS;
/// Most polygon vertices over all polygon objects.
pub use blaze_kernels::objects::MAX_OBJECT_VERTS;
/// Most mesh triangles over all mesh objects. A particle tests only the triangles of its
/// mesh grid cell (`objects::grid`), but the grid is built on the host at load time and
/// its table grows with the triangles: this keeps both small (seconds, megabytes).
pub const MAX_MESH_TRIANGLES: usize = 65_536;

/// Which ends of a cylinder or cone are closed by a flat disc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Caps {
    /// Both ends open (default).
    #[default]
    None,
    /// The end at `base` is closed.
    Start,
    /// The far end (`base + axis * length`) is closed.
    End,
    /// Both ends closed.
    Both,
}

/// The shape of an object, in scene coordinates at `t_on`. JSON: `"kind"` and its fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ObjectShape {
    /// A finite convex planar polygon; particles on the front (the side its
    /// counter-clockwise winding faces), both sides with `two_sided`.
    Polygon {
        /// Corners (m), at least 3, convex, planar, counter-clockwise seen from the front.
        vertices: Vec<[f64; 3]>,
        /// Contacts on both sides (optional; default false).
        #[serde(skip_serializing_if = "std::ops::Not::not")]
        two_sided: bool,
    },
    /// A cylinder holding the particles inside (a drum).
    Cylinder {
        /// Centre of the start end (m).
        base: [f64; 3],
        /// Direction from the start end to the far end (nonzero; normalised).
        axis: [f64; 3],
        /// Length along `axis` (m), > 0.
        length: f64,
        /// Radius (m), > 0.
        radius: f64,
        /// Closed ends (optional; default `"none"`).
        caps: Caps,
    },
    /// A cone frustum holding the particles inside (a hopper: the small end open).
    Cone {
        /// Centre of the start end (m).
        base: [f64; 3],
        /// Direction from the start end to the far end (nonzero; normalised).
        axis: [f64; 3],
        /// Length along `axis` (m), > 0.
        length: f64,
        /// Radius at the start end (m), >= 0.
        radius_start: f64,
        /// Radius at the far end (m), >= 0; not both zero.
        radius_end: f64,
        /// Closed ends (optional; default `"none"`).
        caps: Caps,
    },
    /// A triangle mesh from an STL file; particles on the front of each triangle (its
    /// counter-clockwise winding), both sides with `two_sided`.
    Mesh {
        /// STL file (ASCII or binary); a relative path is relative to the scene file's
        /// directory (to the working directory for a scene given as text).
        file: PathBuf,
        /// Factor applied to the file's coordinates (optional; default 1; 1e-3 for mm).
        scale: f64,
        /// Contacts on both sides (optional; default false).
        #[serde(skip_serializing_if = "std::ops::Not::not")]
        two_sided: bool,
    },
    /// A convex prism: the convex planar polygon `vertices` (either winding) extruded by
    /// the vector `extrude`; a closed solid with particles outside (a lifter bar).
    Prism {
        /// Corners of one end face (m), at least 3, planar and convex.
        vertices: Vec<[f64; 3]>,
        /// The other end face is `vertices` moved by this vector (m); not parallel to the
        /// polygon's plane.
        extrude: [f64; 3],
    },
    /// A box (cuboid): a closed solid with particles outside.
    Box {
        /// Centre (m).
        centre: [f64; 3],
        /// Edge lengths along the box's axes (m), each > 0.
        size: [f64; 3],
        /// Directions of the box's first and second axes (optional; default x and y; the
        /// third is their cross product). Nonzero and perpendicular.
        #[serde(skip_serializing_if = "Option::is_none")]
        axes: Option<[[f64; 3]; 2]>,
    },
}

/// Rotation of an object about a fixed axis at a constant speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotation {
    /// A point of the rotation axis at `t_on` (m); moves with `velocity`.
    pub axis_point: [f64; 3],
    /// Axis direction (nonzero; right-handed rotation for positive `rpm`).
    pub axis: [f64; 3],
    /// Speed in revolutions per minute (finite; negative turns the other way).
    pub rpm: f64,
}

/// One boundary object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Object {
    /// Shape and its parameters.
    #[serde(flatten)]
    pub shape: ObjectShape,
    /// Name used in output columns and plots (optional; default `object<i>`); letters,
    /// digits, `_`, `-`; unique.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Name of a material in `materials`.
    pub material: String,
    /// Name of another object whose motion (rotation, velocity, `t_on`, `t_off`) this one
    /// shares, e.g. lifters turning with their drum (optional). The object then gives none
    /// of those itself; its shape is given as it is at the target's `t_on`. Chains are
    /// followed ([`object_motion`]); cycles are refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attach_to: Option<String>,
    /// Rotation (optional; default none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation: Option<Rotation>,
    /// Translation velocity (m/s; optional; default zero).
    #[serde(skip_serializing_if = "is_zero3")]
    pub velocity: [f64; 3],
    /// Time the object appears (s, >= 0; optional; default 0). The shape is given as it is
    /// at this time.
    #[serde(skip_serializing_if = "is_zero")]
    pub t_on: f64,
    /// Time the object disappears (s, > `t_on`; optional; default never), e.g. a hatch
    /// that opens.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_off: Option<f64>,
}

fn is_zero3(v: &[f64; 3]) -> bool {
    *v == [0.0; 3]
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The motion an object follows: its own, or that of the object it is attached to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectMotion {
    /// Rotation, if any.
    pub rotation: Option<Rotation>,
    /// Translation velocity (m/s).
    pub velocity: [f64; 3],
    /// Time the object appears (s).
    pub t_on: f64,
    /// Time it disappears (s), if ever.
    pub t_off: Option<f64>,
}

/// Index of the object that `name` names: an explicit name, or the default `object<i>`.
fn find_object(objects: &[Object], name: &str) -> Option<usize> {
    objects.iter().enumerate().position(|(j, q)| q.output_name(j) == name)
}

/// The motion of `objects[i]`, following `attach_to` to the object that gives its own.
/// On a validated scene the chain ends; on an unvalidated one a missing target or a cycle
/// ends it at the last object reached (never a panic).
pub fn object_motion(objects: &[Object], i: usize) -> ObjectMotion {
    let mut k = i;
    for _ in 0..objects.len() {
        match objects[k].attach_to.as_deref().and_then(|n| find_object(objects, n)) {
            Some(j) => k = j,
            None => break,
        }
    }
    let o = &objects[k];
    ObjectMotion { rotation: o.rotation, velocity: o.velocity, t_on: o.t_on, t_off: o.t_off }
}

impl Object {
    /// The name in output: `name`, or `object<index>`.
    pub fn output_name(&self, index: usize) -> String {
        self.name.clone().unwrap_or_else(|| format!("object{index}"))
    }

    /// The material name.
    pub fn material(&self) -> &str {
        &self.material
    }

    /// A mesh file path made absolute against `dir` (other kinds unchanged).
    pub(crate) fn resolve_paths(&mut self, dir: &Path) {
        if let ObjectShape::Mesh { file, .. } = &mut self.shape {
            if file.is_relative() {
                *file = dir.join(&*file);
            }
        }
    }
}

type R = Result<(), SceneError>;

fn finite3(path: &str, v: [f64; 3]) -> R {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(SceneError::invalid(format!("{path}[{i}]"), format!("must be finite, got {}", fv(*x))));
        }
    }
    Ok(())
}

fn nonzero3(path: &str, v: [f64; 3]) -> R {
    finite3(path, v)?;
    if v.iter().all(|x| *x == 0.0) {
        return Err(SceneError::invalid(path, format!("must be nonzero, got {}", fv3(v))));
    }
    Ok(())
}

fn positive(path: &str, x: f64) -> R {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(path, format!("must be finite and > 0, got {}", fv(x))))
    }
}

fn non_negative(path: &str, x: f64) -> R {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(path, format!("must be finite and >= 0, got {}", fv(x))))
    }
}

/// Checks a polygon: at least 3 corners, finite, planar and strictly convex with one
/// winding (the kernels' closest-point test assumes all of it).
fn check_polygon(path: &str, v: &[[f64; 3]]) -> R {
    let pv = format!("{path}.vertices");
    if v.len() < 3 {
        return Err(SceneError::invalid(pv, format!("a polygon needs at least 3 vertices, got {}", v.len())));
    }
    for (k, p) in v.iter().enumerate() {
        finite3(&format!("{pv}[{k}]"), *p)?;
    }
    let n = polygon_area_normal(v);
    let size = v.iter().flat_map(|p| sub(*p, v[0])).fold(0.0f64, |m, x| m.max(x.abs()));
    let len = dot(n, n).sqrt();
    if !(len > 1e-12 * size * size) || size == 0.0 {
        return Err(SceneError::invalid(pv, "the vertices enclose no area (collinear or repeated)"));
    }
    let n = n.map(|c| c / len);
    for (k, p) in v.iter().enumerate() {
        let off = dot(sub(*p, v[0]), n);
        if off.abs() > 1e-6 * size {
            return Err(SceneError::invalid(
                format!("{pv}[{k}]"),
                format!("is {} m off the polygon's plane (the polygon must be planar)", fv(off)),
            ));
        }
    }
    for k in 0..v.len() {
        let (a, b, c) = (v[k], v[(k + 1) % v.len()], v[(k + 2) % v.len()]);
        let turn = dot(cross(sub(b, a), sub(c, b)), n);
        if turn < -1e-9 * size * size {
            return Err(SceneError::invalid(
                format!("{pv}[{}]", (k + 1) % v.len()),
                "the polygon turns the other way here: it must be convex, all corners in one (counter-clockwise) order",
            ));
        }
    }
    Ok(())
}

/// `objects[i].attach_to = target`: the target exists and is not `i`, following the chain
/// does not come back to `i`, and `i` gives no motion of its own.
fn check_attachment(objects: &[Object], i: usize, target: &str) -> R {
    let p = format!("objects[{i}]");
    let names: Vec<String> =
        (0..objects.len()).filter(|&j| j != i).map(|j| format!("{:?}", objects[j].output_name(j))).collect();
    let Some(mut k) = find_object(objects, target) else {
        return Err(SceneError::invalid(
            format!("{p}.attach_to"),
            format!(
                "no object is named {target:?} (the other objects: {})",
                if names.is_empty() { "none".into() } else { names.join(", ") }
            ),
        ));
    };
    let mut chain = vec![objects[i].output_name(i)];
    for _ in 0..=objects.len() {
        chain.push(objects[k].output_name(k));
        if k == i {
            return Err(SceneError::invalid(
                format!("{p}.attach_to"),
                format!("attachments form a cycle ({}): one object of it must give its own motion", chain.join(" -> ")),
            ));
        }
        match objects[k].attach_to.as_deref().and_then(|n| find_object(objects, n)) {
            Some(j) => k = j,
            None => break,
        }
    }
    let o = &objects[i];
    let own = [
        ("rotation", o.rotation.is_some()),
        ("velocity", o.velocity != [0.0; 3]),
        ("t_on", o.t_on != 0.0),
        ("t_off", o.t_off.is_some()),
    ];
    if let Some((field, _)) = own.iter().find(|f| f.1) {
        return Err(SceneError::invalid(format!("{p}.{field}"), own_motion_message(target)));
    }
    Ok(())
}

/// Why an attached object may not give `rotation`, `velocity`, `t_on` or `t_off`.
pub(super) fn own_motion_message(target: &str) -> String {
    format!(
        "not allowed together with attach_to ({target:?}): an attached object moves and exists exactly as its \
         target; give the motion on {target:?}, or remove attach_to (an attached object's fields: kind, its shape, \
         material, name, attach_to)"
    )
}

/// Range checks of objects (references to materials are checked by the caller).
pub(super) fn validate_objects(objects: &[Object]) -> R {
    if objects.len() > MAX_OBJECTS {
        return Err(SceneError::invalid(
            "objects",
            format!("at most {MAX_OBJECTS} objects are supported, got {}", objects.len()),
        ));
    }
    let mut n_verts = 0usize;
    for (i, o) in objects.iter().enumerate() {
        let p = format!("objects[{i}]");
        if let Some(name) = &o.name {
            super::sink::check_name(&format!("{p}.name"), name)?;
            if objects[..i]
                .iter()
                .enumerate()
                .any(|(j, q)| q.name.clone().unwrap_or_else(|| format!("object{j}")) == *name)
            {
                return Err(SceneError::invalid(format!("{p}.name"), format!("duplicate object name {name:?}")));
            }
        }
        match &o.shape {
            ObjectShape::Polygon { vertices, .. } => {
                check_polygon(&p, vertices)?;
                n_verts += vertices.len();
            }
            ObjectShape::Cylinder { base, axis, length, radius, .. } => {
                finite3(&format!("{p}.base"), *base)?;
                nonzero3(&format!("{p}.axis"), *axis)?;
                positive(&format!("{p}.length"), *length)?;
                positive(&format!("{p}.radius"), *radius)?;
            }
            ObjectShape::Cone { base, axis, length, radius_start, radius_end, .. } => {
                finite3(&format!("{p}.base"), *base)?;
                nonzero3(&format!("{p}.axis"), *axis)?;
                positive(&format!("{p}.length"), *length)?;
                non_negative(&format!("{p}.radius_start"), *radius_start)?;
                non_negative(&format!("{p}.radius_end"), *radius_end)?;
                if *radius_start == 0.0 && *radius_end == 0.0 {
                    return Err(SceneError::invalid(
                        format!("{p}.radius_end"),
                        "radius_start and radius_end must not both be 0",
                    ));
                }
            }
            ObjectShape::Mesh { file, scale, .. } => {
                positive(&format!("{p}.scale"), *scale)?;
                if file.as_os_str().is_empty() {
                    return Err(SceneError::invalid(format!("{p}.file"), "must not be empty"));
                }
            }
            ObjectShape::Prism { vertices, extrude } => {
                check_polygon(&p, vertices)?;
                nonzero3(&format!("{p}.extrude"), *extrude)?;
                let n = polygon_area_normal(vertices);
                let (nl, el) = (dot(n, n).sqrt(), dot(*extrude, *extrude).sqrt());
                if !(dot(n, *extrude).abs() >= 1e-3 * nl * el) {
                    return Err(SceneError::invalid(
                        format!("{p}.extrude"),
                        format!(
                            "{} lies in the plane of the vertices: it must leave it (the prism would be flat)",
                            fv3(*extrude)
                        ),
                    ));
                }
            }
            ObjectShape::Box { centre, size, axes } => {
                finite3(&format!("{p}.centre"), *centre)?;
                for (k, x) in size.iter().enumerate() {
                    positive(&format!("{p}.size[{k}]"), *x)?;
                }
                if let Some([u, v]) = axes {
                    nonzero3(&format!("{p}.axes[0]"), *u)?;
                    nonzero3(&format!("{p}.axes[1]"), *v)?;
                    let c = dot(*u, *v) / (dot(*u, *u).sqrt() * dot(*v, *v).sqrt());
                    if !(c.abs() <= 1e-6) {
                        return Err(SceneError::invalid(
                            format!("{p}.axes[1]"),
                            format!("must be perpendicular to axes[0] (cosine of the angle {}, at most 1e-6)", fv(c)),
                        ));
                    }
                }
            }
        }
        if let Some(target) = &o.attach_to {
            check_attachment(objects, i, target)?;
        }
        if let Some(r) = &o.rotation {
            finite3(&format!("{p}.rotation.axis_point"), r.axis_point)?;
            nonzero3(&format!("{p}.rotation.axis"), r.axis)?;
            if !r.rpm.is_finite() {
                return Err(SceneError::invalid(
                    format!("{p}.rotation.rpm"),
                    format!("must be finite, got {}", fv(r.rpm)),
                ));
            }
        }
        finite3(&format!("{p}.velocity"), o.velocity)?;
        non_negative(&format!("{p}.t_on"), o.t_on)?;
        if let Some(t_off) = o.t_off {
            if !(t_off.is_finite() && t_off > o.t_on) {
                return Err(SceneError::invalid(
                    format!("{p}.t_off"),
                    format!("must be finite and > t_on = {}, got {}", fv(o.t_on), fv(t_off)),
                ));
            }
        }
    }
    if n_verts > MAX_OBJECT_VERTS {
        return Err(SceneError::invalid(
            "objects",
            format!("at most {MAX_OBJECT_VERTS} polygon vertices over all polygons are supported, got {n_verts}"),
        ));
    }
    Ok(())
}

impl super::Scene {
    /// One-sided polygons that the particles start behind: they act only on their front
    /// (the side their counter-clockwise winding faces), so such a polygon would not hold
    /// the particles it was meant to. `centres`: where particles start (the fills' particles
    /// and the sources' region centres), scene coordinates. One line per polygon, naming it.
    pub fn polygon_notes(&self, centres: &[[f64; 3]]) -> Vec<String> {
        let mut notes = Vec::new();
        for (i, o) in self.objects.iter().enumerate() {
            let ObjectShape::Polygon { vertices: v, two_sided: false } = &o.shape else { continue };
            let n = polygon_area_normal(v);
            let over =
                |p: [f64; 3]| (0..v.len()).all(|k| dot(cross(sub(v[(k + 1) % v.len()], v[k]), sub(p, v[k])), n) >= 0.0);
            let (mut front, mut behind) = (0usize, 0usize);
            for &c in centres.iter().filter(|&&c| over(c)) {
                if dot(sub(c, v[0]), n) >= 0.0 {
                    front += 1;
                } else {
                    behind += 1;
                }
            }
            if behind > 0 && front == 0 {
                notes.push(format!(
                    "objects[{i}]: {behind} particle{} starting over this one-sided polygon {} behind it (its front, \
                     the side its counter-clockwise winding faces, points away), so it will not hold them: list its \
                     vertices in the other order or set \"two_sided\": true",
                    if behind == 1 { "" } else { "s" },
                    if behind == 1 { "is" } else { "are" },
                ));
            }
        }
        notes
    }
}
