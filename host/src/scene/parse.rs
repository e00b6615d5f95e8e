//! JSON -> [`Scene`]. Walls and fills are read through flat intermediate structs (a `kind`
//! plus every field as optional) rather than serde's internally tagged enums, because
//! those buffer their content and lose the field path of errors inside them.

use super::{
    ExplicitParticle, Fill, Integrator, Interaction, Material, ParticleType, Scene, SceneError,
    Wall,
};
use serde::Deserialize;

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
    materials: Vec<Material>,
    particle_types: Vec<ParticleType>,
    interactions: Vec<Interaction>,
    #[serde(default)]
    walls: Vec<WallRepr>,
    fill: Vec<FillRepr>,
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
    particles: Option<Vec<ExplicitParticle>>,
}

/// Parses without validating.
pub(super) fn parse(s: &str) -> Result<Scene, SceneError> {
    let mut de = serde_json::Deserializer::from_str(s);
    let repr: SceneRepr = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        SceneError::Parse {
            path,
            message: e.into_inner().to_string(),
        }
    })?;
    de.end().map_err(|e| SceneError::Parse {
        path: String::new(),
        message: e.to_string(),
    })?;

    let walls = repr
        .walls
        .into_iter()
        .enumerate()
        .map(|(i, w)| wall(i, w))
        .collect::<Result<Vec<_>, _>>()?;
    let fill = repr
        .fill
        .into_iter()
        .enumerate()
        .map(|(i, f)| fill(i, f))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Scene {
        name: repr.name,
        description: repr.description,
        gravity: repr.gravity,
        dt: repr.dt,
        duration: repr.duration,
        output_interval: repr.output_interval,
        integrator: repr.integrator,
        neighbor_skin: repr.neighbor_skin,
        materials: repr.materials,
        particle_types: repr.particle_types,
        interactions: repr.interactions,
        walls,
        fill,
    })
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
                message: format!(
                    "field not allowed for kind \"{kind}\" (its fields: {})",
                    list.join(", ")
                ),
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
            check_fields(
                &path,
                "plane",
                &given,
                &["point", "normal", "material"],
                &[],
            )?;
            Wall::Plane {
                point: w.point.unwrap_or_default(),
                normal: w.normal.unwrap_or_default(),
                material: w.material,
            }
        }
        WallKind::Box => {
            check_fields(&path, "box", &given, &["min", "max", "material"], &[])?;
            Wall::Box {
                min: w.min.unwrap_or_default(),
                max: w.max.unwrap_or_default(),
                material: w.material,
            }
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
        ("particles", f.particles.is_some()),
    ];
    Ok(match f.kind {
        FillKind::Lattice => {
            check_fields(
                &path,
                "lattice",
                &given,
                &["particle_type", "count", "min", "max"],
                &["spacing", "jitter", "seed", "velocity"],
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
            }
        }
        FillKind::Explicit => {
            check_fields(&path, "explicit", &given, &["particles"], &[])?;
            Fill::Explicit {
                particles: f.particles.unwrap_or_default(),
            }
        }
    })
}
