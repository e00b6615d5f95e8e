//! JSON -> [`Scene`]. Walls and fills are read through flat intermediate structs (a `kind`
//! plus every field as optional) rather than serde's internally tagged enums, because
//! those buffer their content and lose the field path of errors inside them.
//!
//! Every object of the format is read through [`Obj`], which asks for a JSON object: serde's
//! derived structs would also take an array of the field values in declaration order, and
//! their "expected struct XRepr" messages would name internal types.

use super::object::{Caps, Object, ObjectShape, Rotation};
use super::sink::{Sink, SinkShape};
use super::source::Source;
use super::{ExplicitParticle, Fill, Integrator, Interaction, Material, ParticleType, Scene, SceneError, Wall};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use serde_path_to_error::Segment;
use std::fmt;
use std::marker::PhantomData;

/// A `T` that must be written as a JSON object (not as an array of its fields).
struct Obj<T>(T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Obj<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Obj<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Obj<T>, A::Error> {
                T::deserialize(de::value::MapAccessDeserializer::new(map)).map(Obj)
            }
        }
        d.deserialize_map(V(PhantomData))
    }
}

fn objs<T>(v: Vec<Obj<T>>) -> Vec<T> {
    v.into_iter().map(|o| o.0).collect()
}

/// The field path of a parse error: field names joined by `.`, indices as `[i]`. It stops
/// before a key that is not a field name of the format (`[a-z_][a-z0-9_]*`; such a key can
/// only be an unknown field, which the message names) and before a place the parser could
/// not name (inside an unfinished key).
fn field_path(path: &serde_path_to_error::Path) -> String {
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key }
                if key.chars().next().is_some_and(|c| c.is_ascii_lowercase() || c == '_')
                    && key.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_') =>
            {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            _ => break,
        }
    }
    out
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneRepr {
    name: String,
    #[serde(default)]
    description: Option<String>,
    gravity: [f64; 3],
    dt: f64,
    duration: f64,
    #[serde(default)]
    output_interval: Option<f64>,
    #[serde(default)]
    integrator: Integrator,
    #[serde(default)]
    neighbor_skin: Option<f64>,
    materials: Vec<Obj<Material>>,
    particle_types: Vec<Obj<ParticleType>>,
    interactions: Vec<Obj<Interaction>>,
    #[serde(default)]
    walls: Vec<Obj<WallRepr>>,
    #[serde(default)]
    objects: Vec<Obj<ObjectRepr>>,
    #[serde(default)]
    sinks: Vec<Obj<SinkRepr>>,
    #[serde(default)]
    sources: Vec<Obj<Source>>,
    #[serde(default)]
    monitor_interval: Option<f64>,
    fill: Vec<Obj<FillRepr>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum SinkKind {
    Box,
    Plane,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SinkRepr {
    kind: SinkKind,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    min: Option<[f64; 3]>,
    #[serde(default)]
    max: Option<[f64; 3]>,
    #[serde(default)]
    point: Option<[f64; 3]>,
    #[serde(default)]
    normal: Option<[f64; 3]>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum ObjectKind {
    Polygon,
    Cylinder,
    Cone,
    Mesh,
    Prism,
    Box,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectRepr {
    kind: ObjectKind,
    #[serde(default)]
    name: Option<String>,
    material: String,
    #[serde(default)]
    vertices: Option<Vec<[f64; 3]>>,
    #[serde(default)]
    two_sided: Option<bool>,
    #[serde(default)]
    base: Option<[f64; 3]>,
    #[serde(default)]
    axis: Option<[f64; 3]>,
    #[serde(default)]
    length: Option<f64>,
    #[serde(default)]
    radius: Option<f64>,
    #[serde(default)]
    radius_start: Option<f64>,
    #[serde(default)]
    radius_end: Option<f64>,
    #[serde(default)]
    caps: Option<Caps>,
    #[serde(default)]
    file: Option<std::path::PathBuf>,
    #[serde(default)]
    scale: Option<f64>,
    #[serde(default)]
    extrude: Option<[f64; 3]>,
    #[serde(default)]
    centre: Option<[f64; 3]>,
    #[serde(default)]
    size: Option<[f64; 3]>,
    #[serde(default)]
    axes: Option<[[f64; 3]; 2]>,
    #[serde(default)]
    attach_to: Option<String>,
    #[serde(default)]
    rotation: Option<Obj<Rotation>>,
    #[serde(default)]
    velocity: Option<[f64; 3]>,
    #[serde(default)]
    t_on: Option<f64>,
    #[serde(default)]
    t_off: Option<f64>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum WallKind {
    Plane,
    Box,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WallRepr {
    kind: WallKind,
    #[serde(default)]
    point: Option<[f64; 3]>,
    #[serde(default)]
    normal: Option<[f64; 3]>,
    #[serde(default)]
    min: Option<[f64; 3]>,
    #[serde(default)]
    max: Option<[f64; 3]>,
    material: String,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum FillKind {
    Lattice,
    Random,
    Explicit,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FillRepr {
    kind: FillKind,
    #[serde(default)]
    particle_type: Option<String>,
    #[serde(default)]
    count: Option<u64>,
    #[serde(default)]
    min: Option<[f64; 3]>,
    #[serde(default)]
    max: Option<[f64; 3]>,
    #[serde(default)]
    spacing: Option<f64>,
    #[serde(default)]
    jitter: Option<f64>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default)]
    velocity: Option<[f64; 3]>,
    #[serde(default)]
    random_orientation: Option<bool>,
    #[serde(default)]
    particles: Option<Vec<Obj<ExplicitParticle>>>,
}

/// Escapes control characters (a newline in an unknown key, say) so that every message
/// stays on one line.
fn one_line(s: String) -> String {
    if !s.chars().any(char::is_control) {
        return s;
    }
    s.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

/// serde's "invalid type: floating point `1000000000000.0`, expected u64 at ..." for a
/// count written as `1e12`, said as what to write instead; other messages as they are.
fn integer_hint(message: String) -> String {
    let Some(rest) = message.strip_prefix("invalid type: floating point `") else {
        return message;
    };
    let Some((value, tail)) = rest.split_once('`') else {
        return message;
    };
    let Some(at) = tail
        .strip_prefix(", expected u64")
        .or_else(|| tail.strip_prefix(", expected u32"))
        .or_else(|| tail.strip_prefix(", expected usize"))
    else {
        return message;
    };
    match value.parse::<f64>() {
        Ok(x) if x.fract() == 0.0 && x.abs() < 1e21 => {
            format!("must be an integer: write {x:.0} (digits only, no decimal point or exponent), got {value}{at}")
        }
        _ => format!("must be an integer, got {value}{at}"),
    }
}

/// Parses without validating. A UTF-8 byte order mark at the start is skipped.
pub(super) fn parse(s: &str) -> Result<Scene, SceneError> {
    let s = s.strip_prefix('\u{feff}').unwrap_or(s);
    if s.trim().is_empty() {
        return Err(SceneError::Parse {
            path: String::new(),
            message:
                "the scene is empty; write it as a JSON object of its fields (see docs/SCENES.md), at line 1 column 0"
                    .into(),
        });
    }
    let mut de = serde_json::Deserializer::from_str(s);
    let Obj(repr): Obj<SceneRepr> = serde_path_to_error::deserialize(&mut de).map_err(|e| SceneError::Parse {
        path: field_path(e.path()),
        message: one_line(integer_hint(e.into_inner().to_string())),
    })?;
    de.end().map_err(|e| SceneError::Parse { path: String::new(), message: e.to_string() })?;

    let walls = repr.walls.into_iter().enumerate().map(|(i, w)| wall(i, w.0)).collect::<Result<Vec<_>, _>>()?;
    let objects = repr.objects.into_iter().enumerate().map(|(i, o)| object(i, o.0)).collect::<Result<Vec<_>, _>>()?;
    let sinks = repr.sinks.into_iter().enumerate().map(|(i, k)| sink(i, k.0)).collect::<Result<Vec<_>, _>>()?;
    let fill = repr.fill.into_iter().enumerate().map(|(i, f)| fill(i, f.0)).collect::<Result<Vec<_>, _>>()?;
    Ok(Scene {
        name: repr.name,
        description: repr.description,
        gravity: repr.gravity,
        dt: repr.dt,
        duration: repr.duration,
        output_interval: repr.output_interval,
        integrator: repr.integrator,
        neighbor_skin: repr.neighbor_skin,
        materials: objs(repr.materials),
        particle_types: objs(repr.particle_types),
        interactions: objs(repr.interactions),
        walls,
        objects,
        sinks,
        sources: objs(repr.sources),
        monitor_interval: repr.monitor_interval,
        fill,
    })
}

fn sink(i: usize, k: SinkRepr) -> Result<Sink, SceneError> {
    let path = format!("sinks[{i}]");
    let given = [
        ("min", k.min.is_some()),
        ("max", k.max.is_some()),
        ("point", k.point.is_some()),
        ("normal", k.normal.is_some()),
    ];
    let shape = match k.kind {
        SinkKind::Box => {
            check_fields(&path, "box", &given, &["min", "max"], &["name"])?;
            SinkShape::Box { min: k.min.unwrap_or_default(), max: k.max.unwrap_or_default() }
        }
        SinkKind::Plane => {
            check_fields(&path, "plane", &given, &["point", "normal"], &["name"])?;
            let n = k.normal.unwrap_or_default();
            // Left as given when zero or not finite: validation names it.
            let normal =
                if n.iter().all(|x| x.is_finite()) && n.iter().any(|x| *x != 0.0) { super::unit(n) } else { n };
            SinkShape::Plane { point: k.point.unwrap_or_default(), normal }
        }
    };
    Ok(Sink { name: k.name, shape })
}

/// Checks that exactly the fields of `kind` are given: `given` lists (field, present),
/// `required` and `optional` the fields of this kind.
fn check_fields(
    path: &str,
    kind: &str,
    given: &[(&str, bool)],
    required: &[&str],
    optional: &[&str],
) -> Result<(), SceneError> {
    for &(field, present) in given {
        let allowed = required.contains(&field) || optional.contains(&field);
        if present && !allowed {
            let mut list: Vec<&str> = vec!["kind"];
            list.extend_from_slice(required);
            list.extend_from_slice(optional);
            return Err(SceneError::Parse {
                path: format!("{path}.{field}"),
                message: format!("field not allowed for kind \"{kind}\" (its fields: {})", list.join(", ")),
            });
        }
        if !present && required.contains(&field) {
            return Err(SceneError::Parse {
                path: format!("{path}.{field}"),
                message: format!("missing field, required for kind \"{kind}\""),
            });
        }
    }
    Ok(())
}

fn wall(i: usize, w: WallRepr) -> Result<Wall, SceneError> {
    let path = format!("walls[{i}]");
    let given = [
        ("point", w.point.is_some()),
        ("normal", w.normal.is_some()),
        ("min", w.min.is_some()),
        ("max", w.max.is_some()),
    ];
    Ok(match w.kind {
        WallKind::Plane => {
            check_fields(&path, "plane", &given, &["point", "normal", "material"], &[])?;
            Wall::Plane {
                point: w.point.unwrap_or_default(),
                normal: w.normal.unwrap_or_default(),
                material: w.material,
            }
        }
        WallKind::Box => {
            check_fields(&path, "box", &given, &["min", "max", "material"], &[])?;
            Wall::Box { min: w.min.unwrap_or_default(), max: w.max.unwrap_or_default(), material: w.material }
        }
    })
}

fn fill(i: usize, f: FillRepr) -> Result<Fill, SceneError> {
    let path = format!("fill[{i}]");
    let given = [
        ("particle_type", f.particle_type.is_some()),
        ("count", f.count.is_some()),
        ("min", f.min.is_some()),
        ("max", f.max.is_some()),
        ("spacing", f.spacing.is_some()),
        ("jitter", f.jitter.is_some()),
        ("seed", f.seed.is_some()),
        ("velocity", f.velocity.is_some()),
        ("random_orientation", f.random_orientation.is_some()),
        ("particles", f.particles.is_some()),
    ];
    Ok(match f.kind {
        FillKind::Lattice => {
            check_fields(
                &path,
                "lattice",
                &given,
                &["particle_type", "count", "min", "max"],
                &["spacing", "jitter", "seed", "velocity", "random_orientation"],
            )?;
            Fill::Lattice {
                particle_type: f.particle_type.unwrap_or_default(),
                count: f.count.unwrap_or_default(),
                min: f.min.unwrap_or_default(),
                max: f.max.unwrap_or_default(),
                spacing: f.spacing,
                jitter: f.jitter.unwrap_or(0.1),
                seed: f.seed.unwrap_or(0),
                velocity: f.velocity.unwrap_or_default(),
                random_orientation: f.random_orientation.unwrap_or(false),
            }
        }
        FillKind::Random => {
            check_fields(
                &path,
                "random",
                &given,
                &["particle_type", "count", "min", "max"],
                &["seed", "velocity", "random_orientation"],
            )?;
            Fill::Random {
                particle_type: f.particle_type.unwrap_or_default(),
                count: f.count.unwrap_or_default(),
                min: f.min.unwrap_or_default(),
                max: f.max.unwrap_or_default(),
                seed: f.seed.unwrap_or(0),
                velocity: f.velocity.unwrap_or_default(),
                random_orientation: f.random_orientation.unwrap_or(false),
            }
        }
        FillKind::Explicit => {
            check_fields(&path, "explicit", &given, &["particles"], &[])?;
            Fill::Explicit { particles: objs(f.particles.unwrap_or_default()) }
        }
    })
}

fn object(i: usize, o: ObjectRepr) -> Result<Object, SceneError> {
    let path = format!("objects[{i}]");
    let given = [
        ("vertices", o.vertices.is_some()),
        ("two_sided", o.two_sided.is_some()),
        ("base", o.base.is_some()),
        ("axis", o.axis.is_some()),
        ("length", o.length.is_some()),
        ("radius", o.radius.is_some()),
        ("radius_start", o.radius_start.is_some()),
        ("radius_end", o.radius_end.is_some()),
        ("caps", o.caps.is_some()),
        ("file", o.file.is_some()),
        ("scale", o.scale.is_some()),
        ("extrude", o.extrude.is_some()),
        ("centre", o.centre.is_some()),
        ("size", o.size.is_some()),
        ("axes", o.axes.is_some()),
    ];
    // An attached object moves as its target: none of its own motion.
    if let Some(target) = &o.attach_to {
        let own = [
            ("rotation", o.rotation.is_some()),
            ("velocity", o.velocity.is_some()),
            ("t_on", o.t_on.is_some()),
            ("t_off", o.t_off.is_some()),
        ];
        if let Some((field, _)) = own.iter().find(|f| f.1) {
            return Err(SceneError::Parse {
                path: format!("{path}.{field}"),
                message: super::object::own_motion_message(target),
            });
        }
    }
    // Every kind takes these.
    let common = ["name", "attach_to", "rotation", "velocity", "t_on", "t_off"];
    let opt = |extra: &[&'static str]| -> Vec<&'static str> { extra.iter().chain(common.iter()).copied().collect() };
    let shape = match o.kind {
        ObjectKind::Polygon => {
            check_fields(&path, "polygon", &given, &["vertices", "material"], &opt(&["two_sided"]))?;
            ObjectShape::Polygon { vertices: o.vertices.unwrap_or_default(), two_sided: o.two_sided.unwrap_or(false) }
        }
        ObjectKind::Cylinder => {
            check_fields(
                &path,
                "cylinder",
                &given,
                &["base", "axis", "length", "radius", "material"],
                &opt(&["caps"]),
            )?;
            ObjectShape::Cylinder {
                base: o.base.unwrap_or_default(),
                axis: o.axis.unwrap_or_default(),
                length: o.length.unwrap_or_default(),
                radius: o.radius.unwrap_or_default(),
                caps: o.caps.unwrap_or_default(),
            }
        }
        ObjectKind::Cone => {
            check_fields(
                &path,
                "cone",
                &given,
                &["base", "axis", "length", "radius_start", "radius_end", "material"],
                &opt(&["caps"]),
            )?;
            ObjectShape::Cone {
                base: o.base.unwrap_or_default(),
                axis: o.axis.unwrap_or_default(),
                length: o.length.unwrap_or_default(),
                radius_start: o.radius_start.unwrap_or_default(),
                radius_end: o.radius_end.unwrap_or_default(),
                caps: o.caps.unwrap_or_default(),
            }
        }
        ObjectKind::Mesh => {
            check_fields(&path, "mesh", &given, &["file", "material"], &opt(&["scale", "two_sided"]))?;
            ObjectShape::Mesh {
                file: o.file.unwrap_or_default(),
                scale: o.scale.unwrap_or(1.0),
                two_sided: o.two_sided.unwrap_or(false),
            }
        }
        ObjectKind::Prism => {
            check_fields(&path, "prism", &given, &["vertices", "extrude", "material"], &common)?;
            ObjectShape::Prism { vertices: o.vertices.unwrap_or_default(), extrude: o.extrude.unwrap_or_default() }
        }
        ObjectKind::Box => {
            check_fields(&path, "box", &given, &["centre", "size", "material"], &opt(&["axes"]))?;
            ObjectShape::Box { centre: o.centre.unwrap_or_default(), size: o.size.unwrap_or_default(), axes: o.axes }
        }
    };
    Ok(Object {
        shape,
        name: o.name,
        attach_to: o.attach_to,
        material: o.material,
        rotation: o.rotation.map(|r| r.0),
        velocity: o.velocity.unwrap_or_default(),
        t_on: o.t_on.unwrap_or(0.0),
        t_off: o.t_off,
    })
}
