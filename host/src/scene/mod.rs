//! The scene file model: a JSON description of one DEM simulation (SI units throughout),
//! its validation, and the particle generator that turns the fills into initial states.
//!
//! Loading goes through [`Scene::from_json_str`] / [`Scene::load`], which parse (with the
//! field path named in every parse error) and then [`Scene::validate`]. Every validation
//! failure is a [`SceneError`] whose `Display` reads `field.path: rule, got value`, e.g.
//! `particle_types[0].radius: must be > 0, got -0.004`. No input makes this module panic.
//!
//! Format (fields in the order of [`Scene`]; optional fields may be left out):
//! ```json
//! {
//!   "name": "box_deposition_spheres",
//!   "gravity": [0, 0, -9.81], "dt": 1e-4, "duration": 5.0, "output_interval": 0.05,
//!   "integrator": "symplectic_euler",
//!   "materials": [{"name": "bead", "density": 1600.0}, {"name": "steel", "density": 7800.0}],
//!   "particle_types": [{"name": "bead8", "shape": "sphere", "radius": 0.004, "material": "bead"}],
//!   "interactions": [
//!     {"materials": ["bead", "bead"], "stiffness": 5500.0, "restitution": 0.4, "friction": 0.4},
//!     {"materials": ["bead", "steel"], "contact_time": 1e-3, "restitution": 0.4, "friction": 0.4}],
//!   "walls": [{"kind": "box", "min": [0, 0, 0], "max": [1.28, 1.28, 1.28], "material": "steel"}],
//!   "fill": [{"kind": "lattice", "particle_type": "bead8", "count": 32768,
//!             "min": [0.448, 0.448, 0.02], "max": [0.832, 0.832, 0.404],
//!             "spacing": 0.012, "jitter": 0.2, "seed": 1}]
//! }
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod body;
mod fill;
pub mod object;
mod parse;
pub mod sink;
pub mod source;
pub use body::{pack_polyhedra, TypeBody};
pub(crate) use fill::{near_box, rotation_from, uniform_in, Packer};
pub use fill::{random_rotation, unit_interval, SplitMix64};
pub use object::{object_motion, Caps, Object, ObjectMotion, ObjectShape, Rotation};
pub use sink::{Sink, SinkShape};
pub use source::Source;
#[cfg(test)]
mod tests;
mod validate;

/// Most particles a scene may create (sum over all fills).
pub const MAX_PARTICLES: u64 = 200_000_000;
/// Most particle types a scene may define (they live in device constant memory).
pub const MAX_PARTICLE_TYPES: usize = 8;
/// Most planes after expanding the walls (a box counts as 6).
pub const MAX_PLANES: usize = 32;
/// Largest allowed ratio of the largest to the smallest sphere radius (the broad phase
/// grid cell is sized from the largest sphere).
pub const MAX_SIZE_RATIO: f64 = 4.0;
/// Most time steps a scene may ask for (`round(duration / dt)`).
pub const MAX_STEPS: u64 = 1_000_000_000_000;
/// Largest overlap two particles, or a particle and a wall, may have at the start, as a
/// fraction of the smaller radius: `r_a + r_b - |x_a - x_b| <= 0.01 min(r_a, r_b)` and
/// `r - d <= 0.01 r` for a centre at distance `d` inside a wall.
pub const MAX_INITIAL_OVERLAP: f64 = 0.01;
/// Largest extent of the particles along any axis, in largest diameters (2^40, about 1.1e12).
/// Wider scenes are refused: neither the overlap check's grid nor the f32 kernels can
/// resolve particles that far apart.
pub const MAX_SPAN_DIAMETERS: f64 = 1_099_511_627_776.0;

/// Everything that can go wrong loading or validating a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("cannot read scene file {}: {source}", path.display())]
    Io {
        /// The scene file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid JSON or does not match the format (unknown field, wrong type,
    /// missing field, unknown enum value). `path` is the field path (`""` for the root).
    #[error("{}", join_path(path, message))]
    Parse {
        /// Field path.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range or references something that does not exist.
    /// Displays as `path: message`, e.g. `particle_types[0].radius: must be > 0, got -0.004`.
    #[error("{path}: {message}")]
    Invalid {
        /// Field path.
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl SceneError {
    pub(crate) fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        SceneError::Invalid { path: path.into(), message: message.into() }
    }

    /// The field path the error is about (`""` for I/O errors and root-level parse errors).
    pub fn field_path(&self) -> &str {
        match self {
            SceneError::Io { .. } => "",
            SceneError::Parse { path, .. } | SceneError::Invalid { path, .. } => path,
        }
    }
}

fn join_path(path: &str, message: &str) -> String {
    if path.is_empty() {
        message.to_string()
    } else {
        format!("{path}: {message}")
    }
}

/// Time integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// `x += v dt; v += a dt` (unstable for undamped contacts; for comparison only).
    ForwardEuler,
    /// `v += a dt; x += v dt` (the paper's scheme; the default).
    #[default]
    SymplecticEuler,
    /// Velocity Verlet (kick-drift-kick).
    VelocityVerlet,
}

/// One simulation: physics settings, materials, particle types, contact laws, walls and fills.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// Scene name (non-empty), used to name output.
    pub name: String,
    /// Free text (optional).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Gravitational acceleration, m/s^2, finite (z is up: `[0, 0, -9.81]`).
    pub gravity: [f64; 3],
    /// Time step, s, > 0.
    pub dt: f64,
    /// Simulated time, s, > 0; steps = `round(duration / dt)`, between 1 and [`MAX_STEPS`].
    pub duration: f64,
    /// Simulated time between output snapshots, s, > 0 (optional; default `duration / 50`,
    /// see [`Scene::output_interval_or_default`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output_interval: Option<f64>,
    /// Time integration scheme (optional; default `symplectic_euler`).
    pub integrator: Integrator,
    /// Verlet-list skin distance, m, >= 0 (optional; `None`: the host chooses).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neighbor_skin: Option<f64>,
    /// Materials (at least one; unique names).
    pub materials: Vec<Material>,
    /// Particle types (1 to [`MAX_PARTICLE_TYPES`]; unique names; radius ratio <= 4).
    pub particle_types: Vec<ParticleType>,
    /// Contact laws between material pairs (unordered; every pair needed by the scene,
    /// particle-particle and particle-wall, must be present exactly once).
    pub interactions: Vec<Interaction>,
    /// Static walls (optional; default none; at most [`MAX_PLANES`] planes after expansion).
    pub walls: Vec<Wall>,
    /// Boundary objects: polygons, cylinders, cones, meshes, possibly moving or switching
    /// on and off (optional; default none; at most [`object::MAX_OBJECTS`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<Object>,
    /// Sinks: regions that remove the particles entering them and count their mass
    /// (optional; default none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sinks: Vec<Sink>,
    /// Sources: regions that insert particles at a rate during the run (optional; default
    /// none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sources: Vec<Source>,
    /// Simulated time between sink checks and object-load samples, s, > 0 (optional;
    /// default `output_interval / 10`, see [`Scene::monitor_interval_or_default`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub monitor_interval: Option<f64>,
    /// Particle generators, run in order (total 1 to [`MAX_PARTICLES`] particles; 0 when
    /// the scene has sources).
    pub fill: Vec<Fill>,
}

/// A bulk material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Unique, non-empty name referenced by particle types, walls and interactions.
    pub name: String,
    /// Density, kg/m^3, > 0.
    pub density: f64,
    /// Young's modulus E, Pa, > 0 (needed by Hertz-Mindlin interactions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio nu, in (-1, 0.5) (needed by Hertz-Mindlin interactions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poisson_ratio: Option<f64>,
    /// Infinitely stiff (a rigid wall): contributes no compliance to E* and G*.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rigid: bool,
}

/// Contact law of an interaction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// Linear spring-dashpot (`stiffness` or `contact_time`).
    #[default]
    Linear,
    /// Hertz normal force with Mindlin tangential stiffness, from the materials' E and nu.
    HertzMindlin,
}

/// Particle geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// A sphere of the type's `radius`.
    Sphere,
    /// A convex polyhedron (the type's `polyhedron`), scaled so that its bounding radius
    /// about its centre of mass is the type's `radius`.
    Polyhedron,
}

/// A kind of particle: shape, size and material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleType {
    /// Unique, non-empty name referenced by fills.
    pub name: String,
    /// Shape: `"sphere"` or `"polyhedron"`.
    pub shape: Shape,
    /// Sphere radius, or a polyhedron's bounding radius about its centre of mass, m, > 0.
    pub radius: f64,
    /// Name of a material in `materials`.
    pub material: String,
    /// The polyhedron of a `"polyhedron"` type (and only of one): a name (`"cube"`,
    /// `"dodecahedron"`, `"box:AxBxC"`, `"prism:N:R:H"`, ... as `blaze shape` takes) or an
    /// object `{"vertices": [...], "faces": [...]}` (faces optional: convex hull). Its size
    /// does not matter: it is scaled to `radius`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polyhedron: Option<serde_json::Value>,
}

/// Contact law between two materials (linear spring-dashpot or Hertz-Mindlin), with
/// Coulomb friction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interaction {
    /// The two material names (unordered; may be equal).
    pub materials: [String; 2],
    /// `"linear"` (default) or `"hertz_mindlin"`.
    #[serde(default)]
    pub model: ContactModel,
    /// Rolling friction coefficient mu_r, >= 0 (optional; default 0): a constant torque
    /// mu_r R* |F_n| against the relative rotation.
    #[serde(default)]
    pub rolling_friction: f64,
    /// Normal spring stiffness k_n, N/m, > 0. Linear model: exactly one of `stiffness` and
    /// `contact_time`; Hertz-Mindlin: neither.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Contact duration t_c, s, > 0, from which the host derives k_n per pair of particle
    /// types. Exactly one of `stiffness` and `contact_time`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_time: Option<f64>,
    /// Coefficient of restitution e of an isolated collision, in (0, 1] ([0, 1] for
    /// Hertz-Mindlin with `tensile_dashpot`); sets the normal damping.
    pub restitution: f64,
    /// Coulomb friction coefficient mu, >= 0.
    pub friction: f64,
    /// Linear model only: k_t / k_n, in [0, 1] (optional; default 2/7). Hertz-Mindlin
    /// takes k_t from the materials' shear moduli.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_stiffness_ratio: Option<f64>,
    /// Linear model only: gamma_t / gamma_n, >= 0 (optional; default 0). Hertz-Mindlin
    /// takes gamma_t from the restitution and the shear moduli.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_damping_ratio: Option<f64>,
    /// Let the normal dashpot pull at the end of a contact: the raw viscoelastic force
    /// (LIGGGHTS without `limitForce`). Default false: the normal force is clamped at zero.
    /// The damping is resolved for the choice, so e is the rebound's either way.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tensile_dashpot: bool,
}

impl Interaction {
    /// k_t / k_n of the linear model.
    pub fn stiffness_ratio(&self) -> f64 {
        self.tangential_stiffness_ratio.unwrap_or(2.0 / 7.0)
    }

    /// gamma_t / gamma_n of the linear model.
    pub fn damping_ratio(&self) -> f64 {
        self.tangential_damping_ratio.unwrap_or(0.0)
    }
}

/// A static wall. JSON: an object with `"kind": "plane"` or `"kind": "box"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Wall {
    /// An infinite plane; particles live on the side the normal points to.
    Plane {
        /// A point on the plane, m, finite.
        point: [f64; 3],
        /// Normal pointing into the domain, finite and nonzero (normalised by the loader).
        normal: [f64; 3],
        /// Name of a material in `materials`.
        material: String,
    },
    /// An axis-aligned box holding the particles inside: 6 inward planes.
    Box {
        /// Lower corner, m, finite.
        min: [f64; 3],
        /// Upper corner, m, finite, > `min` on every axis.
        max: [f64; 3],
        /// Name of a material in `materials`.
        material: String,
    },
}

/// A particle generator. JSON: an object with `"kind": "lattice"`, `"random"` or `"explicit"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fill {
    /// The first `count` points of a simple cubic lattice filling the box `min..max`:
    /// points at `min + r + i * spacing` per axis, x fastest, then y, then z; each point
    /// displaced by a uniform random vector in `[-j, j]^3`, `j = jitter * (spacing - 2r) / 2`
    /// (so lattice neighbours never overlap), reproducible bit for bit from `seed`.
    Lattice {
        /// Name of a particle type in `particle_types`.
        particle_type: String,
        /// Number of particles, >= 1 and at most the region's capacity.
        count: u64,
        /// Lower corner of the region, m, finite.
        min: [f64; 3],
        /// Upper corner of the region, m, finite, > `min` on every axis.
        max: [f64; 3],
        /// Lattice spacing, m, >= 2 * radius (optional; default 2.2 * radius).
        #[serde(skip_serializing_if = "Option::is_none")]
        spacing: Option<f64>,
        /// Jitter as a fraction of half the gap `spacing - 2r`, in [0, 1] (optional; default 0.1).
        jitter: f64,
        /// PRNG seed for the jitter (optional; default 0).
        seed: u64,
        /// Initial velocity of every particle, m/s, finite (optional; default zero).
        velocity: [f64; 3],
        /// Polyhedra only: give each particle a random orientation (uniform over
        /// rotations, from `seed`) instead of none (optional; default false).
        random_orientation: bool,
    },
    /// `count` particles at uniformly random centres in the box `min..max` (wholly inside
    /// it), none overlapping another or a particle of an earlier fill: random sequential
    /// addition, reproducible bit for bit from `seed`. Polyhedra are placed by their
    /// bounding spheres, so no overlap is possible whatever their orientation.
    Random {
        /// Name of a particle type in `particle_types`.
        particle_type: String,
        /// Number of particles, >= 1.
        count: u64,
        /// Lower corner of the region, m, finite.
        min: [f64; 3],
        /// Upper corner of the region, m, finite, >= `min + 2 r` on every axis.
        max: [f64; 3],
        /// PRNG seed (optional; default 0).
        seed: u64,
        /// Initial velocity of every particle, m/s, finite (optional; default zero).
        velocity: [f64; 3],
        /// Polyhedra only: a random orientation per particle (optional; default false).
        random_orientation: bool,
    },
    /// Particles listed one by one.
    Explicit {
        /// The particles (at least one).
        particles: Vec<ExplicitParticle>,
    },
}

/// One particle of an explicit fill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplicitParticle {
    /// Name of a particle type in `particle_types`.
    pub particle_type: String,
    /// Centre position, m, finite; inside every wall.
    pub position: [f64; 3],
    /// Velocity, m/s, finite (optional; default zero).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity, rad/s, finite (optional; default zero).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Orientation of a polyhedron as a quaternion `[w, x, y, z]` (body frame: principal
    /// axes; normalised by the loader; optional; default no rotation).
    #[serde(default = "identity_quaternion")]
    pub orientation: [f64; 4],
}

fn identity_quaternion() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

/// Host bytes per particle while a scene is loaded and its world built: the generated
/// particle (the fills' and the overlap check's copies) and the world's state arrays.
pub const SCENE_BYTES_PER_PARTICLE: u64 =
    (2 * size_of::<ParticleInit>() + 6 * size_of::<[blaze_kernels::math::Real; 4]>() + 4) as u64;

/// The host memory that loading `particles` particles takes, against what there is
/// ([`crate::limits::host_available`]), before they are generated.
pub(crate) fn check_memory(particles: u64) -> Result<(), String> {
    let need = particles.saturating_mul(SCENE_BYTES_PER_PARTICLE);
    crate::limits::check_fits(&format!("loading {particles} particles"), need, crate::limits::host_available()?, "host")
}

/// The initial state of one particle, as produced by [`Scene::build_particles`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleInit {
    /// Index into `Scene::particle_types`.
    pub type_index: u32,
    /// Centre position, m.
    pub position: [f64; 3],
    /// Velocity, m/s.
    pub velocity: [f64; 3],
    /// Angular velocity, rad/s.
    pub angular_velocity: [f64; 3],
    /// Orientation `[w, x, y, z]`, unit.
    pub orientation: [f64; 4],
}

/// One wall plane after expansion (see [`Scene::planes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point on the plane, m.
    pub point: [f64; 3],
    /// Unit normal pointing into the domain (particles have `dot(x - point, normal) >= 0`).
    pub normal: [f64; 3],
    /// Index into `Scene::materials`.
    pub material: usize,
    /// Index into `Scene::walls` of the wall this plane came from.
    pub wall_index: usize,
}

impl Scene {
    /// Parses a scene from JSON text and validates it.
    pub fn from_json_str(s: &str) -> Result<Scene, SceneError> {
        let scene = parse::parse(s)?;
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file. An I/O error names the path.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| SceneError::Io { path: path.to_path_buf(), source })?;
        let mut scene = parse::parse(&text)?;
        // Mesh files are relative to the scene file; absolute from here on, so the scene
        // a checkpoint stores finds them from anywhere.
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let dir = if dir.as_os_str().is_empty() { PathBuf::from(".") } else { dir };
        let dir = std::path::absolute(&dir).unwrap_or(dir);
        for o in &mut scene.objects {
            o.resolve_paths(&dir);
        }
        scene.validate()?;
        Ok(scene)
    }

    /// Number of time steps, `round(duration / dt)` (saturating; 0 for a nonsensical scene).
    pub fn steps(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }

    /// Simulated time between snapshots, s: `output_interval`, or `duration / 50` when unset.
    pub fn output_interval_or_default(&self) -> f64 {
        self.output_interval.unwrap_or(self.duration / 50.0)
    }

    /// Simulated time between sink checks and object-load samples (s).
    pub fn monitor_interval_or_default(&self) -> f64 {
        self.monitor_interval.unwrap_or(self.output_interval_or_default() / 10.0)
    }

    /// Index of the material called `name`.
    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }

    /// Index of the particle type called `name`.
    pub fn type_index(&self, name: &str) -> Option<usize> {
        self.particle_types.iter().position(|t| t.name == name)
    }

    /// Material index of particle type `type_index`.
    ///
    /// # Panics
    /// If `type_index` is out of range or the scene was not validated (unknown material).
    pub fn type_material(&self, type_index: usize) -> usize {
        let t = &self.particle_types[type_index];
        self.material_index(&t.material)
            .unwrap_or_else(|| panic!("particle type {:?} has unknown material {:?}", t.name, t.material))
    }

    /// The interaction between materials `mat_a` and `mat_b` (indices; unordered).
    pub fn interaction(&self, mat_a: usize, mat_b: usize) -> Option<&Interaction> {
        self.interactions.iter().find(|it| {
            let a = self.material_index(&it.materials[0]);
            let b = self.material_index(&it.materials[1]);
            (a == Some(mat_a) && b == Some(mat_b)) || (a == Some(mat_b) && b == Some(mat_a))
        })
    }

    /// Total number of particles the fills create (saturating).
    pub fn particle_count(&self) -> u64 {
        self.fill.iter().fold(0u64, |acc, f| {
            acc.saturating_add(match f {
                Fill::Lattice { count, .. } | Fill::Random { count, .. } => *count,
                Fill::Explicit { particles } => particles.len() as u64,
            })
        })
    }

    /// The walls expanded into planes with unit inward normals, in wall order. A box gives
    /// 6 planes in the order -x face (normal +x), +x face (normal -x), -y, +y, -z, +z.
    /// Wall materials that do not exist map to `usize::MAX` (impossible after validation).
    pub fn planes(&self) -> Vec<Plane> {
        let mut out = Vec::new();
        for (wall_index, wall) in self.walls.iter().enumerate() {
            match wall {
                Wall::Plane { point, normal, material } => out.push(Plane {
                    point: *point,
                    normal: unit(*normal),
                    material: self.material_index(material).unwrap_or(usize::MAX),
                    wall_index,
                }),
                Wall::Box { min, max, material } => {
                    let material = self.material_index(material).unwrap_or(usize::MAX);
                    for axis in 0..3 {
                        let mut n = [0.0; 3];
                        n[axis] = 1.0;
                        out.push(Plane { point: *min, normal: n, material, wall_index });
                        n[axis] = -1.0;
                        out.push(Plane { point: *max, normal: n, material, wall_index });
                    }
                }
            }
        }
        out
    }

    /// Validates the scene, then runs every fill in order and returns the particles (with the
    /// same per-particle checks as [`Scene::validate`]).
    pub fn build_particles(&self) -> Result<Vec<ParticleInit>, SceneError> {
        self.validate_structure()?;
        let total = self.particle_count();
        let mut out = Vec::new();
        check_memory(total).map_err(|e| SceneError::invalid("fill", e))?;
        out.try_reserve_exact(total as usize)
            .map_err(|_| SceneError::invalid("fill", format!("cannot allocate memory for {total} particles")))?;
        self.walk_particles(|p| out.push(p))?;
        self.check_overlaps(out.len(), |k| (out[k].position, out[k].type_index), |k| out[k].orientation)?;
        Ok(out)
    }
}

/// `v / |v|`, robust to huge components (scales by the largest component first).
pub(crate) fn unit(v: [f64; 3]) -> [f64; 3] {
    let m = v[0].abs().max(v[1].abs()).max(v[2].abs());
    let s = [v[0] / m, v[1] / m, v[2] / m];
    let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    [s[0] / len, s[1] / len, s[2] / len]
}

/// Formats a number for an error message: plain for moderate magnitudes, else scientific.
pub(crate) fn fv(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Rounds a computed value to 4 significant digits for an error message (so messages show
/// `0.002`, not `0.0020000000000000018`).
pub(crate) fn sig(x: f64) -> f64 {
    format!("{x:.3e}").parse().unwrap_or(x)
}

/// Formats a 3-vector for an error message.
pub(crate) fn fv3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", fv(v[0]), fv(v[1]), fv(v[2]))
}
