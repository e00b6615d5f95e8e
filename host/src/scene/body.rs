//! The rigid body of a particle type: mass, principal moments of inertia and, for a
//! polyhedron, its shape in the body frame (centre of mass at the origin, principal axes
//! along x, y, z), which is what the kernels store.

use super::validate::normal_f32;
use super::{fv, sig, ParticleType, Scene, SceneError, Shape};
use crate::shape::{self, ConvexShape, DEFAULT_TOLERANCE};

/// Mass properties of one particle type.
#[derive(Debug, Clone)]
pub struct TypeBody {
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments of inertia about the centre of mass (kg m^2).
    pub inertia: [f64; 3],
    /// A polyhedron in its body frame, scaled to the type's bounding radius; `None` for a sphere.
    pub shape: Option<ConvexShape>,
}

impl Scene {
    /// The body of particle type `i`: a sphere's closed forms, or the polyhedron's mass
    /// properties integrated over its faces.
    pub fn type_body(&self, i: usize) -> Result<TypeBody, SceneError> {
        let t = &self.particle_types[i];
        let density = self.material_index(&t.material).map(|m| self.materials[m].density).unwrap_or(f64::NAN);
        let field = format!("particle_types[{i}].polyhedron");
        match (t.shape, &t.polyhedron) {
            (Shape::Sphere, None) => {
                let m = density * 4.0 / 3.0 * std::f64::consts::PI * t.radius.powi(3);
                Ok(TypeBody { mass: m, inertia: [0.4 * m * t.radius * t.radius; 3], shape: None })
            }
            (Shape::Sphere, Some(_)) => {
                Err(SceneError::invalid(field, "only a type with \"shape\": \"polyhedron\" takes a polyhedron"))
            }
            (Shape::Polyhedron, None) => Err(SceneError::invalid(
                field,
                "missing: a \"polyhedron\" type needs a shape name (cube, dodecahedron, box:AxBxC, ...) or \
                 {\"vertices\": [...]}",
            )),
            (Shape::Polyhedron, Some(spec)) => {
                let raw = match spec {
                    serde_json::Value::String(name) => shape::named(name, None),
                    v => ConvexShape::from_json_value(v, DEFAULT_TOLERANCE),
                }
                .map_err(|e| SceneError::invalid(field.clone(), e.to_string()))?;
                let (body, _) = raw
                    .scaled_to_bounding_radius(t.radius)
                    .map_err(|e| SceneError::invalid(format!("particle_types[{i}].radius"), e.to_string()))?
                    .centred();
                if body.vertices().len() > shape::MAX_VERTICES {
                    return Err(SceneError::invalid(
                        field,
                        format!(
                            "{} vertices; a particle type may have at most {} (the GPU keeps every shape in \
                             constant memory)",
                            body.vertices().len(),
                            shape::MAX_VERTICES
                        ),
                    ));
                }
                let mp = body.mass_properties(density);
                Ok(TypeBody { mass: mp.mass, inertia: mp.principal_moments, shape: Some(body) })
            }
        }
    }
}

/// Why a type's mass or inertia cannot be used by the kernels, which store `1/m` and `1/I`
/// in single precision: each of `m`, `1/m`, `I_k`, `1/I_k` must be a normal `f32` number
/// (about 1.2e-38 to 3.4e38; computed in f64, then rounded).
pub(super) fn mass_check(i: usize, t: &ParticleType, body: &TypeBody, density: f64) -> Result<(), SceneError> {
    let m = body.mass;
    let what = if body.shape.is_some() { "bounding " } else { "" };
    if !(normal_f32(m) && normal_f32(1.0 / m)) {
        return Err(SceneError::invalid(
            format!("particle_types[{i}]"),
            format!(
                "type {:?} has mass {} kg ({what}radius {} m, density {} kg/m^3 of material {:?}); \
                 the mass and its inverse must lie within the single-precision range 1.2e-38 to 3.4e38 the \
                 kernels compute in",
                t.name,
                fv(sig(m)),
                fv(t.radius),
                fv(density),
                t.material
            ),
        ));
    }
    if let Some(&inertia) = body.inertia.iter().find(|&&x| !(normal_f32(x) && normal_f32(1.0 / x))) {
        return Err(SceneError::invalid(
            format!("particle_types[{i}]"),
            format!(
                "type {:?} has a moment of inertia of {} kg m^2 (mass {} kg, radius {} m); it and its inverse \
                 must lie within the single-precision range 1.2e-38 to 3.4e38 the kernels compute in",
                t.name,
                fv(sig(inertia)),
                fv(sig(m)),
                fv(t.radius)
            ),
        ));
    }
    Ok(())
}
