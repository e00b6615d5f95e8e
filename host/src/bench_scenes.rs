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
    let side = (n as f64).cbrt().ceil().max(1.0) as usize;
    let layers = n.div_ceil(side * side);
    let width = side as f64 * d;
    let height = layers as f64 * d;
    let m = |a: &str, b: &str| Interaction {
        materials: [a.into(), b.into()],
        model: ContactModel::Linear,
        rolling_friction: 0.0,
        stiffness: Some(5500.0),
        contact_time: None,
        restitution: 0.4,
        friction: mu,
        tangential_stiffness_ratio: 2.0 / 7.0,
        tangential_damping_ratio: 0.0,
    };
    Scene {
        name: format!("settled_bed_{n}"),
        description: Some("simple-cubic bed of 8 mm spheres resting under gravity".into()),
        gravity: [0.0, 0.0, -9.81],
        dt: 1e-4,
        duration: 1.0,
        output_interval: None,
        integrator: Integrator::SymplecticEuler,
        neighbor_skin: None,
        materials: vec![
            Material { name: "bead".into(), density: 1600.0, youngs_modulus: None, poisson_ratio: None, rigid: false },
            Material { name: "wall".into(), density: 7800.0, youngs_modulus: None, poisson_ratio: None, rigid: false },
        ],
        particle_types: vec![ParticleType { name: "bead".into(), shape: Shape::Sphere, radius: r, material: "bead".into(), polyhedron: None }],
        interactions: vec![m("bead", "bead"), m("bead", "wall")],
        walls: vec![Wall::Box { min: [0.0; 3], max: [width, width, height * 1.5], material: "wall".into() }],
        fill: vec![Fill::Lattice {
            particle_type: "bead".into(),
            count: n as u64,
            min: [0.0; 3],
            max: [width, width, height * 1.0001],
            spacing: Some(d),
            jitter: 0.0,
            seed: 0,
            velocity: [0.0; 3],
            random_orientation: false,
        }],
    }
}

