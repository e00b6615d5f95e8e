//! From a validated scene to what the kernels need: the constant tables ([`Geometry`]),
//! the launch parameters ([`StepParams`]) and the initial particle arrays.
//!
//! Contact constants are resolved here, in f64, per pair of particle types (and per type
//! and plane), so kernels only multiply and add. This is also where the time step is
//! checked against the contact time of the stiffest, lightest pair.

use std::f64::consts::PI;

use blaze_kernels::math::{tag, untag, Quat, Real, Vec3};
use blaze_kernels::params::{
    flags, model, shape as kshape, Geometry, Integrator as KIntegrator, PairParams, Plane as KPlane, StepParams,
    TypeParams, MAX_PLANES, MAX_TYPES,
};

use crate::damping;
use crate::error::Error;
use crate::objects::ObjectTable;
use crate::scene::{pack_polyhedra, ContactModel, Integrator, Interaction, Material, Scene, Shape, Sink, Source};
use crate::shape::ConvexShape;

/// Particle arrays on the host, in the device layout (see `blaze_kernels::arrays`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HostState {
    /// x, y, z, radius.
    pub pos: Vec<[Real; 4]>,
    /// vx, vy, vz, type index (`blaze_kernels::math::tag`).
    pub vel: Vec<[Real; 4]>,
    /// Angular velocity.
    pub omega: Vec<[Real; 4]>,
    /// Orientation quaternion `[w, x, y, z]` (body -> world; identity for spheres).
    pub orient: Vec<[Real; 4]>,
    /// Global ids.
    pub id: Vec<u32>,
    /// Contact force of the last force stage, w = largest overlap / radius (empty in an
    /// initial state).
    pub force: Vec<[Real; 4]>,
    /// Contact torque of the last force stage, w = the particle's contacts with particle
    /// pairs counted a half (empty in an initial state).
    pub torque: Vec<[Real; 4]>,
}

impl HostState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// `true` when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Type index of each particle.
    pub fn types(&self) -> Vec<u32> {
        (0..self.len()).map(|k| self.type_of(k) as u32).collect()
    }
    /// Type index of particle `k`.
    pub fn type_of(&self, k: usize) -> usize {
        untag(self.vel[k][3]) as usize
    }
    /// The same state ordered by particle id, so runs can be compared element by element
    /// whatever order the broad phase left the particles in.
    pub fn sorted_by_id(&self) -> HostState {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&k| self.id[k]);
        HostState {
            pos: order.iter().map(|&k| self.pos[k]).collect(),
            vel: order.iter().map(|&k| self.vel[k]).collect(),
            omega: order.iter().map(|&k| self.omega[k]).collect(),
            orient: order.iter().map(|&k| self.orient[k]).collect(),
            id: order.iter().map(|&k| self.id[k]).collect(),
            force: if self.force.is_empty() { Vec::new() } else { order.iter().map(|&k| self.force[k]).collect() },
            torque: if self.torque.is_empty() { Vec::new() } else { order.iter().map(|&k| self.torque[k]).collect() },
        }
    }
}

/// Choices made outside the scene file.
#[derive(Clone, Debug, Default)]
pub struct WorldOptions {
    /// Accept a time step above a tenth of the shortest contact time.
    pub allow_large_dt: bool,
}

/// Contact constants of one pair, with the contact time they imply.
#[derive(Clone, Copy, Debug)]
pub struct ResolvedPair {
    /// Kernel constants.
    pub params: PairParams,
    /// Duration of an isolated collision (s).
    pub contact_time: f64,
}

/// Elastic constants of a Hertz-Mindlin pair.
#[derive(Clone, Copy, Debug)]
pub struct HertzPair {
    /// Effective Young's modulus E* (Pa).
    pub e_eff: f64,
    /// Effective shear modulus G* (Pa).
    pub g_eff: f64,
    /// Effective radius R* (m).
    pub r_eff: f64,
    /// Rayleigh time of the smaller particle of the pair (s).
    pub rayleigh_time: f64,
}

impl HertzPair {
    /// E*, G* from two materials (a rigid one adds no compliance) and R* from two radii
    /// (`None`: a plane).
    pub fn new(a: &Material, b: &Material, ra: f64, rb: Option<f64>) -> HertzPair {
        // Compliances (1 - nu^2)/E and 2 (2 - nu)(1 + nu)/E; zero for a rigid material.
        let compliance = |m: &Material| -> (f64, f64) {
            match (m.rigid, m.youngs_modulus, m.poisson_ratio) {
                (false, Some(e), Some(nu)) => ((1.0 - nu * nu) / e, 2.0 * (2.0 - nu) * (1.0 + nu) / e),
                _ => (0.0, 0.0),
            }
        };
        let (ca, cb) = (compliance(a), compliance(b));
        // Rayleigh time of a sphere of radius r of material m (infinite when rigid).
        let rayleigh = |m: &Material, r: f64| -> f64 {
            match (m.rigid, m.youngs_modulus, m.poisson_ratio) {
                (false, Some(e), Some(nu)) => {
                    PI * r * (m.density * 2.0 * (1.0 + nu) / e).sqrt() / (0.1631 * nu + 0.8766)
                }
                _ => f64::INFINITY,
            }
        };
        let (r_eff, rayleigh_time) = match rb {
            Some(rb) => (ra * rb / (ra + rb), rayleigh(a, ra).min(rayleigh(b, rb))),
            None => (ra, rayleigh(a, ra)),
        };
        HertzPair { e_eff: 1.0 / (ca.0 + cb.0), g_eff: 1.0 / (ca.1 + cb.1), r_eff, rayleigh_time }
    }
}

/// Records a pair a scene can form: any friction turns the friction stage on, and the
/// shortest contact time (with the pair's `label`) sets the time-step guard.
fn note(
    r: &ResolvedPair,
    label: impl FnOnce() -> String,
    friction: &mut bool,
    min_tc: &mut f64,
    stiffest: &mut String,
) {
    *friction |= r.params.mu > 0.0 && r.params.kt > 0.0;
    if r.contact_time < *min_tc {
        *min_tc = r.contact_time;
        *stiffest = label();
    }
}

/// Resolves an interaction for a pair of effective mass `m_eff` (and, for Hertz-Mindlin,
/// its elastic constants).
///
/// The normal damping gives an isolated collision the scene's restitution, for the normal
/// force clamped at zero or, with `tensile_dashpot`, the raw viscoelastic one
/// ([`crate::damping`]). Linear: `gamma_n = 2 zeta sqrt(m* k)`; with a contact time
/// instead of a stiffness, `k = m* (pi / t_c)^2 / (1 - zeta_raw^2)`, so that the raw model's
/// damped half-period is exactly `t_c` (`zeta_raw` its damping for e);
/// `gamma_t = tangential_damping_ratio * gamma_n`. Hertz-Mindlin (EDEM): `k_n = 4/3 E* sqrt(R* d)`, `gamma_n = g sqrt(k_n m*)`
/// times `d^(1/4)`, `k_t = 8 G* sqrt(R* d)`, `gamma_t = g sqrt(k_t m* / 1.5)` times
/// `d^(1/4)` (EDEM's `2 sqrt(5/6) beta sqrt(S m*)` for both, `S_n = 1.5 k_n`); the depth
/// factors are applied in the kernel. The returned contact time of a Hertz pair is 0.4 of
/// its Rayleigh time x 10, so that the common "dt <= t_c/10" test reads "dt <= 0.4 T_R".
pub fn resolve_pair(it: &Interaction, m_eff: f64, hertz: Option<HertzPair>) -> ResolvedPair {
    let mu = it.friction as Real;
    let roll_radius = hertz.map(|h| h.r_eff);
    let tension = if it.tensile_dashpot { model::TENSION } else { 0 };
    if let (ContactModel::HertzMindlin, Some(h)) = (it.model, hertz) {
        let g = damping::hertz_damping(it.restitution, it.tensile_dashpot);
        let sr = h.r_eff.sqrt();
        let (kn, kt) = (4.0 / 3.0 * h.e_eff * sr, 8.0 * h.g_eff * sr);
        let params = PairParams {
            kn: kn as Real,
            gamma_n: (g * (kn * m_eff).sqrt()) as Real,
            kt: kt as Real,
            gamma_t: (g * (kt * m_eff / 1.5).sqrt()) as Real,
            mu,
            model: model::HERTZ_MINDLIN | tension,
            roll: (it.rolling_friction * h.r_eff) as Real,
            _pad: 0.0,
        };
        return ResolvedPair { params, contact_time: 4.0 * h.rayleigh_time };
    }
    let (zeta, _) = damping::linear_damping(it.restitution, it.tensile_dashpot);
    // The contact time is the classic one, the half-period of the raw model's damped
    // oscillation, whichever force the scene uses: it sets k from a contact_time and the
    // time-step guard as it always has (the clamped force's overlap lasts within 1.5% of
    // it for e >= 0.3).
    let (_, half_period) = damping::linear_damping(it.restitution, true);
    let kn = match (it.stiffness, it.contact_time) {
        (Some(k), _) => k,
        (None, Some(tc)) => m_eff * (half_period / tc).powi(2),
        (None, None) => unreachable!("scene validation requires stiffness or contact_time"),
    };
    let gamma_n = 2.0 * zeta * (m_eff * kn).sqrt();
    let contact_time = half_period / (kn / m_eff).sqrt();
    ResolvedPair {
        params: PairParams {
            kn: kn as Real,
            gamma_n: gamma_n as Real,
            kt: (it.stiffness_ratio() * kn) as Real,
            gamma_t: (it.damping_ratio() * gamma_n) as Real,
            mu,
            roll: (it.rolling_friction * roll_radius.unwrap_or(0.0)) as Real,
            model: model::LINEAR | tension,
            ..PairParams::NONE
        },
        contact_time,
    }
}

/// Everything needed to start a run.
#[derive(Clone, Debug)]
pub struct World {
    /// Scene name.
    pub name: String,
    /// Constant tables.
    pub geometry: Geometry,
    /// Launch parameters (grid fields are filled in by each rebuild).
    pub params: StepParams,
    /// Initial particles, ordered by id.
    pub state: HostState,
    /// Planes as (point, unit inward normal), for output.
    pub planes: Vec<([f64; 3], [f64; 3])>,
    /// Boundary objects (device coordinates), posed for t = 0; their rows are also in
    /// `geometry.objects`.
    pub objects: ObjectTable,
    /// Where the device coordinates are centred (m): positions on the device are
    /// `x - origin` in Real, so a scene 1 km from the origin keeps the resolution it has
    /// at the origin. Zero for scenes near the origin.
    pub origin: [f64; 3],
    /// Mass of each particle type (kg).
    pub type_mass: Vec<f64>,
    /// Principal moments of inertia of each particle type (kg m^2).
    pub type_inertia: Vec<[f64; 3]>,
    /// Each polyhedral type's shape in its body frame (`None` for spheres).
    pub type_shapes: Vec<Option<ConvexShape>>,
    /// Largest and smallest radius (m).
    pub radius_range: (Real, Real),
    /// Shortest contact time over all pairs the scene can form (s).
    pub min_contact_time: f64,
    /// Steps to run.
    pub steps: u64,
    /// Steps between snapshots.
    pub output_every: u64,
    /// Steps between sink checks and object-load samples (`monitor_interval`).
    pub monitor_every: u64,
    /// The scene's sinks (scene coordinates).
    pub sinks: Vec<Sink>,
    /// Output name of each sink (`sink<i>` unless named).
    pub sink_names: Vec<String>,
    /// The scene's sources (scene coordinates).
    pub sources: Vec<Source>,
    /// Particle type index of each source.
    pub source_types: Vec<usize>,
    /// Output name of each source (`source<i>` unless named).
    pub source_names: Vec<String>,
    /// Radius of each particle type (m; a polyhedron's bounding radius).
    pub type_radius: Vec<f64>,
    /// The scene's time step in f64 (s): the sources' schedule is computed from it.
    pub dt: f64,
    /// Output name of each object (`object<i>` unless named).
    pub object_names: Vec<String>,
}

impl World {
    /// Builds the world of a validated scene.
    pub fn from_scene(scene: &Scene, opts: &WorldOptions) -> Result<World, Error> {
        // Validates as `Scene::validate` does (the same checks in the same order) while it
        // builds the particles: once, not twice, for a scene of 1e8 particles.
        let particles = scene.build_particles()?;
        let planes = scene.planes();
        if scene.particle_types.len() > MAX_TYPES || planes.len() > MAX_PLANES {
            return Err(Error::Physics(format!(
                "at most {MAX_TYPES} particle types and {MAX_PLANES} planes are supported, got {} and {}",
                scene.particle_types.len(),
                planes.len()
            )));
        }
        let mut geometry = Geometry::EMPTY;
        let mut type_mass = Vec::new();
        let mut type_inertia = Vec::new();
        let mut type_shapes = Vec::new();
        let bodies = scene.type_bodies()?;
        pack_polyhedra(&mut geometry, &bodies)?;
        for (t, (pt, body)) in scene.particle_types.iter().zip(bodies).enumerate() {
            type_mass.push(body.mass);
            type_inertia.push(body.inertia);
            geometry.types[t] = TypeParams {
                radius: pt.radius as Real,
                inv_mass: (1.0 / body.mass) as Real,
                shape: if body.shape.is_some() { kshape::POLYHEDRON } else { kshape::SPHERE },
                _pad: 0.0,
                inv_inertia: body.inertia.map(|i| (1.0 / i) as Real),
                _pad2: 0.0,
            };
            type_shapes.push(body.shape);
        }
        let poly = scene.particle_types.iter().any(|t| t.shape == Shape::Polyhedron);
        // Only pairs the scene can form count for the time-step check.
        let mut present = vec![false; scene.particle_types.len()];
        for p in &particles {
            present[p.type_index as usize] = true;
        }
        // Sources bring their types in later: they count from the start.
        let source_types: Vec<usize> = scene
            .sources
            .iter()
            .map(|s| {
                scene
                    .type_index(&s.particle_type)
                    .ok_or_else(|| Error::Physics(format!("sources: unknown particle type {:?}", s.particle_type)))
            })
            .collect::<Result<_, _>>()?;
        for &t in &source_types {
            present[t] = true;
        }
        let mut min_tc = f64::INFINITY;
        let mut stiffest = String::new();
        let mut friction = false;
        let missing = |a: usize, b: usize| {
            Error::Physics(format!(
                "interactions: no entry for materials [\"{}\", \"{}\"]",
                scene.materials[a].name, scene.materials[b].name
            ))
        };
        for a in 0..scene.particle_types.len() {
            for b in 0..scene.particle_types.len() {
                let (ma, mb) = (scene.type_material(a), scene.type_material(b));
                let it = match scene.interaction(ma, mb) {
                    Some(it) => it,
                    None if present[a] && present[b] => return Err(missing(ma, mb)),
                    None => continue,
                };
                let m_eff = type_mass[a] * type_mass[b] / (type_mass[a] + type_mass[b]);
                let (pa, pb) = (&scene.particle_types[a], &scene.particle_types[b]);
                let h = HertzPair::new(&scene.materials[ma], &scene.materials[mb], pa.radius, Some(pb.radius));
                let r = resolve_pair(it, m_eff, Some(h));
                geometry.pairs[a * MAX_TYPES + b] = r.params;
                if present[a] && present[b] {
                    note(
                        &r,
                        || format!("{} - {}", scene.particle_types[a].name, scene.particle_types[b].name),
                        &mut friction,
                        &mut min_tc,
                        &mut stiffest,
                    );
                }
            }
            for (w, plane) in planes.iter().enumerate() {
                let ma = scene.type_material(a);
                let it = match scene.interaction(ma, plane.material) {
                    Some(it) => it,
                    None if present[a] => return Err(missing(ma, plane.material)),
                    None => continue,
                };
                let h = HertzPair::new(
                    &scene.materials[ma],
                    &scene.materials[plane.material],
                    scene.particle_types[a].radius,
                    None,
                );
                let r = resolve_pair(it, type_mass[a], Some(h));
                geometry.wall_pairs[w * MAX_TYPES + a] = r.params;
                if present[a] {
                    note(
                        &r,
                        || format!("{} - wall {}", scene.particle_types[a].name, plane.wall_index),
                        &mut friction,
                        &mut min_tc,
                        &mut stiffest,
                    );
                }
            }
            for (o, obj) in scene.objects.iter().enumerate() {
                let ma = scene.type_material(a);
                let Some(mo) = scene.material_index(obj.material()) else { continue };
                let it = match scene.interaction(ma, mo) {
                    Some(it) => it,
                    None if present[a] => return Err(missing(ma, mo)),
                    None => continue,
                };
                // Objects are walls: the particle's own mass and radius (as for planes).
                let h =
                    HertzPair::new(&scene.materials[ma], &scene.materials[mo], scene.particle_types[a].radius, None);
                let r = resolve_pair(it, type_mass[a], Some(h));
                geometry.object_pairs[o * MAX_TYPES + a] = r.params;
                if present[a] {
                    note(
                        &r,
                        || format!("{} - object {o}", scene.particle_types[a].name),
                        &mut friction,
                        &mut min_tc,
                        &mut stiffest,
                    );
                }
            }
        }
        // Source regions count for the origin (a pour may start empty).
        let region_corners: Vec<[f64; 3]> = scene.sources.iter().flat_map(|s| [s.min, s.max]).collect();
        let origin = device_origin(
            particles.iter().map(|p| p.position).chain(region_corners),
            2.0 * scene.particle_types.iter().map(|t| t.radius).fold(0.0, f64::max),
        );
        for (w, plane) in planes.iter().enumerate() {
            let n = plane.normal;
            let q: [f64; 3] = std::array::from_fn(|d| plane.point[d] - origin[d]);
            geometry.planes[w] = KPlane {
                normal: [n[0] as Real, n[1] as Real, n[2] as Real],
                offset: (n[0] * q[0] + n[1] * q[1] + n[2] * q[2]) as Real,
            };
        }
        // The mesh grids list what a particle of any type the run can hold may touch: a
        // sphere reaches its radius, a polyhedron twice its bounding radius (a vertex up to
        // r from the centre is tested up to r behind a face).
        let reach = (0..scene.particle_types.len())
            .filter(|&t| present[t])
            .map(|t| {
                let pt = &scene.particle_types[t];
                if pt.shape == Shape::Polyhedron {
                    2.0 * pt.radius
                } else {
                    pt.radius
                }
            })
            .fold(0.0, f64::max);
        let objects = ObjectTable::build(scene, origin, reach)?;
        geometry.objects[..objects.rows.len()].copy_from_slice(&objects.rows);
        geometry.object_verts[..objects.verts.len()].copy_from_slice(&objects.verts);
        if min_tc.is_finite() && scene.dt > min_tc / 10.0 && !opts.allow_large_dt {
            return Err(Error::Physics(format!(
                "dt: {} s is above the critical step t_c/10 = {:.3e} s (contact time t_c = {:.3e} s of the \
                 stiffest, lightest pair: {stiffest}{}); use dt <= {:.2e} s (t_c/50 = {:.2e} s is common), or pass \
                 --allow-large-dt to run anyway",
                scene.dt,
                min_tc / 10.0,
                min_tc,
                if scene.interactions.iter().any(|i| i.model == ContactModel::HertzMindlin) {
                    "; for Hertz-Mindlin pairs t_c stands for 4 Rayleigh times, so the limit is 0.4 T_R"
                } else {
                    ""
                },
                // Rounded down to the three digits shown, so the dt suggested passes.
                {
                    let unit = 10f64.powf((min_tc / 10.0).log10().floor() - 2.0);
                    ((min_tc / 10.0) / unit).floor() * unit
                },
                min_tc / 50.0
            )));
        }

        let radii: Vec<Real> = scene.particle_types.iter().map(|t| t.radius as Real).collect();
        let (mut rmax, mut rmin) = (0.0 as Real, Real::INFINITY);
        for t in (0..radii.len()).filter(|&t| present[t]) {
            rmax = rmax.max(radii[t]);
            rmin = rmin.min(radii[t]);
        }
        let skin = scene.neighbor_skin.map(|s| s as Real).unwrap_or(0.2 * rmin);
        let state = HostState {
            pos: particles
                .iter()
                .map(|p| {
                    let x: [f64; 3] = std::array::from_fn(|d| p.position[d] - origin[d]);
                    [x[0] as Real, x[1] as Real, x[2] as Real, radii[p.type_index as usize]]
                })
                .collect(),
            vel: particles
                .iter()
                .map(|p| {
                    let v = p.velocity;
                    [v[0] as Real, v[1] as Real, v[2] as Real, tag(p.type_index)]
                })
                .collect(),
            omega: particles
                .iter()
                .map(|p| {
                    let w = p.angular_velocity;
                    [w[0] as Real, w[1] as Real, w[2] as Real, 0.0]
                })
                .collect(),
            // A sphere's orientation never enters the physics: in scenes without polyhedra
            // the backends store none and report the identity.
            orient: particles
                .iter()
                .map(|p| if poly { p.orientation.map(|c| c as Real) } else { [1.0, 0.0, 0.0, 0.0] })
                .collect(),
            id: (0..particles.len() as u32).collect(),
            force: Vec::new(),
            torque: Vec::new(),
        };
        let integrator = match scene.integrator {
            Integrator::ForwardEuler => KIntegrator::ForwardEuler,
            Integrator::SymplecticEuler => KIntegrator::SymplecticEuler,
            Integrator::VelocityVerlet => KIntegrator::VelocityVerlet,
        };
        let g = scene.gravity;
        let params = StepParams {
            n: state.len() as u32,
            // Sized by the first list build from its need (`sim::slots_for`).
            slots: 0,
            n_planes: planes.len() as u32,
            // Without friction no contact with a sphere makes a torque: rotation can be
            // skipped whole. A polyhedron's normal forces have lever arms.
            flags: if friction { flags::FRICTION | flags::ROTATION } else { 0 }
                | if poly { flags::POLY | flags::ROTATION } else { 0 }
                | if state.omega.iter().any(|w| w[..3].iter().any(|&c| c != 0.0)) { flags::ROTATION } else { 0 },
            dt: scene.dt as Real,
            skin,
            integrator: integrator as u32,
            n_cells: 1,
            gravity: [g[0] as Real, g[1] as Real, g[2] as Real],
            inv_cell: 1.0,
            grid_origin: [0.0; 3],
            // Slot-major on both backends (measured faster on the CPU too).
            slot_stride: state.len() as u32,
            grid_dims: [1, 1, 1],
            part_stride: 1,
            n_objects: objects.rows.len() as u32,
            n_triangles: objects.triangles.len() as u32,
            batch_step: 0,
            n_mesh_cells: objects.cells.len() as u32,
        };
        let steps = scene.steps();
        let interval = scene.output_interval.unwrap_or(scene.duration / 50.0);
        let output_every = ((interval / scene.dt).round() as u64).clamp(1, steps.max(1));
        let monitor_every = ((scene.monitor_interval_or_default() / scene.dt).round() as u64).clamp(1, steps.max(1));
        Ok(World {
            name: scene.name.clone(),
            geometry,
            params,
            state,
            planes: planes.iter().map(|p| (p.point, p.normal)).collect(),
            objects,
            origin,
            type_mass,
            type_inertia,
            type_shapes,
            radius_range: (rmax, rmin),
            min_contact_time: min_tc,
            steps,
            output_every,
            monitor_every,
            sinks: scene.sinks.clone(),
            sink_names: scene
                .sinks
                .iter()
                .enumerate()
                .map(|(i, k)| k.name.clone().unwrap_or_else(|| format!("sink{i}")))
                .collect(),
            sources: scene.sources.clone(),
            source_types,
            source_names: scene.sources.iter().enumerate().map(|(i, s)| s.output_name(i)).collect(),
            type_radius: scene.particle_types.iter().map(|t| t.radius).collect(),
            dt: scene.dt,
            object_names: scene.objects.iter().enumerate().map(|(i, o)| o.output_name(i)).collect(),
        })
    }

    /// Most particles the run may hold at once: the initial ones plus every one the
    /// sources are scheduled to insert over `steps` (for choosing a device).
    pub fn peak_particles(&self) -> usize {
        let t = self.steps as f64 * self.dt;
        let inserted: u64 = self.sources.iter().map(|s| s.scheduled(t)).fold(0, u64::saturating_add);
        self.state.len().saturating_add(inserted as usize)
    }

    /// Rebuilds the mesh grids with at most `max_cells` cells each
    /// ([`ObjectTable::build_grids`]; 1: every particle tests every triangle, the full loop,
    /// for comparing and measuring the mesh broad phase).
    pub fn set_mesh_grid_cells(&mut self, max_cells: usize) -> Result<(), Error> {
        self.objects.build_grids(max_cells)?;
        self.geometry.objects[..self.objects.rows.len()].copy_from_slice(&self.objects.rows);
        self.params.n_mesh_cells = self.objects.cells.len() as u32;
        Ok(())
    }

    /// Total mass of the particles of a state (kg), summed in f64 in state order.
    pub fn mass_of(&self, s: &HostState) -> f64 {
        s.vel.iter().map(|v| self.type_mass[untag(v[3]) as usize]).sum()
    }

    /// Cell edge: the largest interaction distance, so 27 cells hold every neighbour.
    pub fn cell_size(&self) -> Real {
        2.0 * self.radius_range.0 + self.params.skin
    }

    /// Number of contacts (particle-particle, particle-wall and particle-object) in the
    /// last force stage of a state.
    pub fn contacts(s: &HostState) -> u64 {
        s.torque.iter().map(|t| t[3] as f64).sum::<f64>().round() as u64
    }

    /// Kinetic energy (translational, rotational) of a state (J), summed in f64.
    pub fn kinetic_energy(&self, s: &HostState) -> (f64, f64) {
        let (mut lin, mut rot) = (0.0, 0.0);
        for k in 0..s.len() {
            let t = s.type_of(k);
            let v2: f64 = s.vel[k][..3].iter().map(|&c| (c as f64) * (c as f64)).sum();
            // The angular velocity in the body (principal) frame.
            let w = Quat::from4(s.orient[k]).rotate_inv(Vec3::from4(s.omega[k]));
            let i = self.type_inertia[t];
            lin += 0.5 * self.type_mass[t] * v2;
            rot += 0.5 * (i[0] * (w.x as f64).powi(2) + i[1] * (w.y as f64).powi(2) + i[2] * (w.z as f64).powi(2));
        }
        (lin, rot)
    }
}

/// The device-coordinate origin: zero for a scene near the origin (within 8 of its own
/// extents), else its centre rounded to a multiple of its extent, so that the same scene
/// translated by a multiple of that extent gets the same Real coordinates.
fn device_origin(points: impl Iterator<Item = [f64; 3]>, min_extent: f64) -> [f64; 3] {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let extent = (0..3).map(|d| hi[d] - lo[d]).fold(min_extent, f64::max).max(f64::MIN_POSITIVE);
    std::array::from_fn(|d| {
        let c = 0.5 * (lo[d] + hi[d]);
        if !c.is_finite() || c.abs() <= 8.0 * extent {
            0.0
        } else {
            (c / extent).round() * extent
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interaction(e: f64, k: Option<f64>, tc: Option<f64>) -> Interaction {
        Interaction {
            materials: ["a".into(), "a".into()],
            model: ContactModel::Linear,
            rolling_friction: 0.0,
            stiffness: k,
            contact_time: tc,
            restitution: e,
            friction: 0.0,
            tangential_stiffness_ratio: None,
            tangential_damping_ratio: None,
            tensile_dashpot: true,
        }
    }

    #[test]
    fn contact_time_round_trips() {
        // Stiffness from a contact time must give back that contact time.
        let r = resolve_pair(&interaction(0.4, None, Some(1e-3)), 2e-4, None);
        assert!((r.contact_time - 1e-3).abs() < 1e-15);
        // And the damping ratio of e = 0.4 is 0.2800 (closed form).
        let zeta = r.params.gamma_n as f64 / (2.0 * (2e-4 * r.params.kn as f64).sqrt());
        assert!((zeta - 0.27999).abs() < 1e-4, "zeta {zeta}");
    }

    #[test]
    fn elastic_pair_has_no_damping() {
        let r = resolve_pair(&interaction(1.0, Some(5500.0), None), 1e-3, None);
        assert_eq!(r.params.gamma_n, 0.0);
        assert!((r.contact_time - PI / (5500.0f64 / 1e-3).sqrt()).abs() < 1e-12);
    }
}
