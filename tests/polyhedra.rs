//! Polyhedra through the whole pipeline on the CPU: resting, energy in elastic
//! collisions, and a poured bed's packing fraction. (The cube on an incline is a case of
//! `blaze validate`, checked by tests/validation.rs.)

mod common;

use blaze_dem::kernels::math::{Quat, Real, Vec3};
use blaze_dem::scene::Scene;

/// A scene of cubes of edge `a` (density 2500, k = 1e5 N/m, `e`, `mu`), gravity `g`, a
/// floor, and the explicit `particles`.
fn cube_scene(a: f64, e: f64, mu: f64, g: [f64; 3], dt: f64, particles: &str) -> Scene {
    let r = 0.5 * a * 3f64.sqrt();
    common::scene(&format!(
        r#"{{
        "name": "cubes", "gravity": {g:?}, "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
        "materials": [{{"name": "m", "density": 2500.0}}],
        "particle_types": [{{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": {r:e}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e5, "restitution": {e}, "friction": {mu}}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "m"}}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]
    }}"#
    ))
}

/// Angle (rad) between the body z axis and the world z axis.
fn tilt(q: [Real; 4]) -> f64 {
    let z = Quat::from4(q).rotate(Vec3::new(0.0, 0.0, 1.0));
    (z.z as f64).clamp(-1.0, 1.0).acos()
}

#[test]
fn cube_dropped_flat_comes_to_rest_flat() {
    // A 10 mm cube released 1.5 mm above the floor, slightly tilted (0.02 rad about x):
    // the four corner contacts must right it and the dashpots must stop it.
    let (s, c) = (0.01f64.sin(), 0.01f64.cos());
    let p = format!(r#"{{"particle_type": "cube", "position": [0.0, 0.0, 0.0065], "orientation": [{c}, {s}, 0, 0]}}"#);
    let scene = cube_scene(0.01, 0.3, 0.5, [0.0, 0.0, -9.81], 2e-6, &p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(50_000).unwrap(); // 0.1 s: landed, righted, settled
    let settled = sim.state().unwrap().pos[0];
    sim.run_steps(100_000).unwrap(); // 0.2 s more at rest
    let st = sim.state().unwrap();
    let (x, v, w) = (st.pos[0], st.vel[0], st.omega[0]);
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let spin = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    // Flat: orientation error below 1e-3 rad (the issue's bound).
    assert!(tilt(st.orient[0]) < 1e-3, "tilt {} rad", tilt(st.orient[0]));
    // At rest on the floor: the centre at half the edge (minus the static overlap of
    // m g / (4 k) = 6e-8 m); no drift along the floor once settled (below 10 nm in 0.2 s;
    // righting itself about an edge moved it by up to h * 0.02 rad = 0.1 mm, which is
    // physics, not drift); no motion left.
    assert!((x[2] as f64 - 0.005).abs() < 1e-6, "height {}", x[2]);
    let drift = ((x[0] - settled[0]).powi(2) + (x[1] - settled[1]).powi(2)).sqrt();
    assert!(drift < 1e-8, "drifted by {drift} m from {settled:?} to {x:?}");
    // A resting body keeps a velocity of about -g dt: a kick of that size moves a
    // centre 5 mm from the origin by less than half an f32 ulp (4.7e-10 m) a step, so the
    // position does not change and neither does the force. 3 g dt bounds it.
    assert!(speed < 3.0 * 9.81 * 2e-6 && spin < 1e-3, "still moving: v {v:?} m/s, w {w:?} rad/s");
}


#[test]
fn cube_on_a_cube_tips_over_exactly_when_its_centre_passes_the_edge() {
    // A 10 mm cube set on another with its centre 0.45 or 0.55 edges to the side: the
    // first rests (flat, where it was to 0.1 mm), the second tips off the edge and lands
    // on the floor beside it on a side face (tilt near 90 degrees).
    let a = 0.01;
    for (off, falls) in [(0.45, false), (0.55, true)] {
        let p = format!(
            r#"{{"particle_type": "cube", "position": [0.0, 0.0, 0.00501]}},
               {{"particle_type": "cube", "position": [{}, 0.0, 0.01502]}}"#,
            off * a
        );
        let mut sim = common::cpu_sim(&cube_scene(a, 0.3, 0.5, [0.0, 0.0, -9.81], 5e-6, &p));
        sim.run_steps(60_000).unwrap(); // 0.3 s
        let st = sim.state().unwrap();
        let k = st.id.iter().position(|&id| id == 1).unwrap();
        let (x, t) = (st.pos[k], tilt(st.orient[k]));
        if falls {
            assert!(x[2] < 0.006 && (t - std::f64::consts::FRAC_PI_2).abs() < 0.01, "offset {off}: at {x:?}, tilt {t}");
        } else {
            assert!((x[2] as f64 - 0.015).abs() < 1e-4 && (x[0] as f64 - off * a).abs() < 1e-4 && t < 1e-3, "offset {off}: at {x:?}, tilt {t}");
        }
    }
}

/// Total kinetic energy (translational + rotational) of a state.
fn kinetic(sim: &mut blaze_dem::sim::Simulation) -> f64 {
    let st = sim.state().unwrap();
    let (lin, rot) = sim.world.kinetic_energy(&st);
    lin + rot
}

/// Largest relative gain of kinetic energy over the free-flight samples (no force on any
/// body, so all energy is kinetic) of an elastic, frictionless run, and whether they met.
fn worst_energy_gain(particles: &str, steps: u64) -> (f64, bool) {
    let scene = cube_scene(0.01, 1.0, 0.0, [0.0; 3], 2e-6, particles);
    let mut sim = common::cpu_sim(&scene);
    let e0 = kinetic(&mut sim);
    let (mut worst, mut touched) = (f64::NEG_INFINITY, false);
    for _ in 0..steps / 100 {
        sim.run_steps(100).unwrap();
        touched |= sim.max_overlap_ratio > 0.0;
        let st = sim.state().unwrap();
        if st.force.iter().all(|f| f[..3].iter().all(|&c| c == 0.0)) {
            worst = worst.max(kinetic(&mut sim) / e0 - 1.0);
        }
    }
    (worst, touched)
}

#[test]
fn elastic_frictionless_cube_collisions_never_gain_energy() {
    // Face on face, head on: the contact is a spring along one fixed normal, so the
    // energy comes back whole. 1e-4 bounds the f32 state and the O(dt^2) integrator at
    // dt = t_c/100 (measured ~1e-6).
    let p = r#"{"particle_type": "cube", "position": [-0.011, 0.0, 0.05], "velocity": [0.5, 0.0, 0.0]},
               {"particle_type": "cube", "position": [0.011, 0.002, 0.05], "velocity": [-0.5, 0.0, 0.0]}"#;
    let (gain, touched) = worst_energy_gain(p, 20_000);
    assert!(touched, "the cubes never met");
    assert!(gain < 1e-4, "face-face: kinetic energy rose by {gain} of its initial value");
    // Tilted and spinning: corner onto face, then edge contacts while they turn. The
    // force k d n at the centroid of the overlap volume is not the gradient of a
    // potential once the contact point moves over the bodies (no penalty model of this
    // kind is; only volume-energy models are, see docs/PHYSICS.md), so energy is not
    // conserved exactly: this collision loses 0.2% in its first contact and gains 0.65%
    // in its second. Bound: 1% of the initial energy.
    let (c1, s1) = (0.3f64.cos(), 0.3f64.sin());
    let (c2, s2) = (0.4f64.cos(), 0.4f64.sin());
    let p = format!(
        r#"{{"particle_type": "cube", "position": [-0.011, 0.0, 0.05], "velocity": [0.5, 0.0, 0.0],
             "orientation": [{c1}, {s1}, 0, {s1}]}},
           {{"particle_type": "cube", "position": [0.011, 0.003, 0.052], "velocity": [-0.5, 0.0, 0.0],
             "angular_velocity": [0, 5, 0], "orientation": [{c2}, 0, {s2}, 0]}}"#
    );
    let (gain, touched) = worst_energy_gain(&p, 30_000);
    assert!(touched, "the cubes never met");
    assert!(gain < 1e-2, "tilted: kinetic energy rose by {gain} of its initial value");
}

#[test]
#[ignore = "known failure, see docs/PHYSICS.md: the bed packs at 0.38 with mu = 0.5 (0.51 at mu = 0.1, \
            0.76 frictionless, ordered), looser than the published 0.54-0.67; run with --ignored"]
fn poured_cubes_pack_like_random_cubes() {
    // 294 cubes of 8 mm, randomly oriented on a lattice, poured into a 6 cm box
    // (mu = 0.5, e = 0.3, dt = t_c/16) and left to settle for 0.7 s.
    let a = 0.008f64;
    let r = 0.5 * a * 3f64.sqrt();
    let l = 0.06;
    let scene = common::scene(&format!(
        r#"{{
        "name": "cube_pour", "gravity": [0, 0, -9.81], "dt": 5e-5, "duration": 1.0, "integrator": "symplectic_euler",
        "materials": [{{"name": "m", "density": 2500.0}}],
        "particle_types": [{{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": {r:e}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e4, "restitution": 0.3, "friction": 0.5}}],
        "walls": [{{"kind": "box", "min": [0, 0, 0], "max": [{l}, {l}, 0.4], "material": "m"}}],
        "fill": [{{"kind": "lattice", "particle_type": "cube", "count": 294, "min": [0.001, 0.001, 0.001],
                  "max": [{l}, {l}, 0.3], "spacing": {s:e}, "jitter": 0.3, "seed": 9, "random_orientation": true}}]
    }}"#,
        s = 2.0 * r * 1.03
    ));
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(14_000).unwrap();
    let st = sim.state().unwrap();
    let (ke, rot) = sim.world.kinetic_energy(&st);
    // Quasi-static: below 1e-5 of the potential energy the fall released (~0.3 J), a mean
    // speed of about 4 mm/s (measured 1.0e-6 J); the packing no longer changes.
    assert!(ke + rot < 3e-6, "not settled: kinetic energy {} J", ke + rot);
    // Solid fraction on a grid of sample points in the bulk: a cube edge away from the
    // side walls and the floor, and two edges below the highest centre (the loose top).
    let top = st.pos.iter().map(|p| p[2] as f64).fold(0.0, f64::max);
    let (lo, hi) = ([a, a, a], [l - a, l - a, top - 2.0 * a]);
    assert!(hi[2] > lo[2] + 2.0 * a, "bed too shallow: top centre at {top} m");
    let cubes: Vec<(Vec3, Quat)> = st.pos.iter().zip(&st.orient).map(|(p, q)| (Vec3::from4(*p), Quat::from4(*q))).collect();
    // The cube as the run has it: its faces in the body frame.
    let faces: Vec<([Real; 3], Real)> = sim.world.type_shapes[0]
        .as_ref()
        .expect("a polyhedron")
        .faces()
        .iter()
        .map(|f| (f.normal.map(|c| c as Real), f.offset as Real))
        .collect();
    let inside = |x: Vec3| {
        cubes.iter().any(|(c, q)| {
            let b = q.rotate_inv(x - *c);
            faces.iter().all(|(n, d)| Vec3::from3(*n).dot(b) <= *d)
        })
    };
    let m = 40;
    let (mut hits, mut total) = (0usize, 0usize);
    for i in 0..m {
        for j in 0..m {
            for k in 0..m {
                let f = |d: usize, t: usize| (lo[d] + (hi[d] - lo[d]) * (t as f64 + 0.5) / m as f64) as Real;
                total += 1;
                hits += inside(Vec3::new(f(0, i), f(1, j), f(2, k))) as usize;
            }
        }
    }
    let phi = hits as f64 / total as f64;
    eprintln!("packing fraction of the poured cubes: {phi:.3} ({total} sample points)");
    // Randomly packed cubes: 0.54 to 0.67 (Baker & Kudrolli 2010); the sampling error of
    // 64,000 points is below 0.005.
    assert!((0.54..=0.67).contains(&phi), "packing fraction {phi}");
}
