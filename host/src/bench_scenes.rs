//! Scenes built in code for benchmarks and tests.

use crate::scene::{ContactModel, Fill, Integrator, Interaction, Material, ParticleType, Scene, Shape, Wall};

/// A settled frictional bed of `n` spheres: a simple-cubic lattice of 8 mm spheres (the
/// paper's deposition material: k = 5500 N/m, e = 0.4, mu = 0.4, dt = 1e-4 s) standing on
/// the floor of a box. After a few hundred steps every sphere sits in contact with its
/// lattice neighbours under gravity, with tangential history, as in a settled bed.
pub fn settled_bed(n: usize) -> Scene {
    settled_bed_with_friction(n, 0.4)
}

/// [`settled_bed`] with another friction coefficient (0: a frictionless bed).
pub fn settled_bed_with_friction(n: usize, mu: f64) -> Scene {
    let r = 0.004;
    let d = 2.0 * r;
    lattice_bed(n, mu, r, d, 5500.0, 1600.0, 1e-4, None)
}

/// A bed of `n` polyhedra (`shape`: a name `blaze shape` takes, e.g. `cube`,
/// `dodecahedron`) of the paper's polyhedral benchmark material (bounding radius
/// 4.95 mm, 1250 kg/m^3, k = 3.2e5 N/m, e = 0.4), unrotated in a simple-cubic lattice at
/// the spacing of their bounding boxes: cubes stand face on face in contact at once, other
/// shapes settle onto each other in the warm-up. dt = 5e-6 s, not the paper's 1e-5 s: that
/// is above the guard's t_c/10 (7.9e-6 s for cubes), and a cube stack 60 or more layers
/// tall (8 or more wide) goes unstable at it after about 480 steps (docs/PHYSICS.md).
pub fn polyhedron_bed(n: usize, mu: f64, shape: &str) -> Result<Scene, crate::shape::ShapeError> {
    let r = 0.00495;
    let s = crate::shape::named(shape, None)?.scaled_to_bounding_radius(r)?.centred().0;
    let extent = (0..3)
        .map(|a| {
            let (lo, hi) =
                s.vertices().iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v[a]), h.max(v[a])));
            hi - lo
        })
        .fold(0.0, f64::max);
    Ok(lattice_bed(n, mu, r, extent * (1.0 + 1e-4), 3.2e5, 1250.0, 5e-6, Some(shape)))
}

#[allow(clippy::too_many_arguments)]
fn lattice_bed(n: usize, mu: f64, r: f64, d: f64, k: f64, density: f64, dt: f64, poly: Option<&str>) -> Scene {
    let side = (n as f64).cbrt().ceil().max(1.0) as usize;
    let layers = n.div_ceil(side * side);
    let width = side as f64 * d;
    let height = layers as f64 * d;
    // Lattice points sit a bounding radius r inside the region; a polyhedron's box is
    // smaller (d < 2r): widen the region by the difference and lower it by half of it, so
    // the bottom layer stands on the floor. Zero for spheres.
    let pad = 2.0 * r - d;
    let m = |a: &str, b: &str| Interaction {
        materials: [a.into(), b.into()],
        model: ContactModel::Linear,
        rolling_friction: 0.0,
        stiffness: Some(k),
        contact_time: None,
        restitution: 0.4,
        friction: mu,
        tangential_stiffness_ratio: None,
        tangential_damping_ratio: None,
        tensile_dashpot: false,
    };
    Scene {
        name: format!("settled_bed_{n}"),
        description: Some(format!("simple-cubic bed of {} resting under gravity", poly.unwrap_or("spheres"))),
        gravity: [0.0, 0.0, -9.81],
        dt,
        duration: 1.0,
        output_interval: None,
        integrator: Integrator::SymplecticEuler,
        neighbor_skin: None,
        materials: vec![
            Material { name: "bead".into(), density, youngs_modulus: None, poisson_ratio: None, rigid: false },
            Material { name: "wall".into(), density: 7800.0, youngs_modulus: None, poisson_ratio: None, rigid: false },
        ],
        particle_types: vec![ParticleType {
            name: "bead".into(),
            shape: if poly.is_some() { Shape::Polyhedron } else { Shape::Sphere },
            radius: r,
            material: "bead".into(),
            polyhedron: poly.map(|p| p.into()),
        }],
        interactions: vec![m("bead", "bead"), m("bead", "wall")],
        walls: vec![Wall::Box {
            min: [0.0; 3],
            max: [width + pad, width + pad, height * 1.5],
            material: "wall".into(),
        }],
        objects: Vec::new(),
        sinks: Vec::new(),
        sources: Vec::new(),
        monitor_interval: None,
        fill: vec![Fill::Lattice {
            particle_type: "bead".into(),
            count: n as u64,
            min: [0.0, 0.0, -pad / 2.0],
            max: [width + pad, width + pad, height * 1.0001 + pad],
            spacing: Some(d),
            jitter: 0.0,
            seed: 0,
            velocity: [0.0; 3],
            random_orientation: false,
        }],
    }
}
