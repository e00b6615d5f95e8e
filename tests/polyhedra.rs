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
            assert!(
                (x[2] as f64 - 0.015).abs() < 1e-4 && (x[0] as f64 - off * a).abs() < 1e-4 && t < 1e-3,
                "offset {off}: at {x:?}, tilt {t}"
            );
        }
    }
}

/// Total kinetic energy (translational + rotational) of a state.
/// Two dodecahedra of the benchmark bed (`blaze bench --shape dodecahedron`) at the step
/// where a 2e4 bed first went non-finite (step 1442, particles 3945 and 4729; the GPU's
/// 1e5 bed at the same step): one just touches the other from below, and the region of
/// overlap is a sliver whose volume (7e-40, a denormal float) made the contact point NaN.
/// The states are the exact f32 values of that run.
#[test]
fn dodecahedra_at_first_touch_get_a_finite_contact_point() {
    let sim = common::cpu_sim(&blaze_dem::bench_scenes::polyhedron_bed(8, 0.4, "dodecahedron").unwrap());
    let view = sim.world.geometry.poly(0);
    let (xa, qa) = ([0.23618078, 0.0049502533, 0.050616633, 0.00495], [1.0, -7.3381896e-5, 6.801332e-5, -2.4891291e-5]);
    let (xb, qb) = ([0.23618078, 0.00495, 0.059864856, 0.00495], [1.0, -5.5199547e-7, 8.584674e-7, -3.2598794e-7]);
    let c = blaze_dem::kernels::narrow_phase::contact_poly_poly(
        Vec3::from4(xa),
        Quat::from4(qa),
        &view,
        Vec3::from4(xb),
        Quat::from4(qb),
        &view,
    )
    .expect("the two touch");
    assert!(c.depth > 0.0 && c.depth < 1e-9, "depth {}", c.depth);
    assert!(c.normal.is_finite() && c.arm_i.is_finite() && c.arm_j.is_finite(), "{c:?}");
    // The point lies between the two centres, where they meet.
    let z = xa[2] + c.arm_i.z;
    assert!(z > xa[2] && z < xb[2], "contact at z = {z}, centres at {} and {}", xa[2], xb[2]);
}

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

/// A cube (10 mm) on a cube resting on a floor, gravity tilted by `theta_deg`; cube-cube
/// friction `mu`, cube-floor friction 1 (so the lower cube holds). Returns the upper cube's
/// mean acceleration along the slope and the lower cube's displacement over 0.03 s.
fn cube_on_cube(theta_deg: f64, mu: f64) -> (f64, f64, f64) {
    let (th, g, dt) = (theta_deg.to_radians(), 9.81, 5e-6);
    let scene = common::scene(&format!(
        r#"{{"name": "slide", "gravity": [{}, 0, {}], "dt": {dt:e}, "duration": 1.0, "integrator": "symplectic_euler",
        "materials": [{{"name": "m", "density": 2500}}, {{"name": "w", "density": 2500}}],
        "particle_types": [{{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": {}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e5, "restitution": 0.3, "friction": {mu}}},
                         {{"materials": ["m", "w"], "stiffness": 1e5, "restitution": 0.3, "friction": 1.0}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}}],
        "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "cube", "position": [0, 0, 0.005]}},
                 {{"particle_type": "cube", "position": [-0.003, 0.001, 0.015]}}]}}]}}"#,
        g * th.sin(),
        -g * th.cos(),
        0.005 * 3f64.sqrt()
    ));
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(1_000).unwrap(); // 5 ms: the contacts load
    let s0 = sim.state().unwrap();
    sim.run_steps(6_000).unwrap(); // 30 ms: the upper cube stays on the lower one's face
    let s1 = sim.state().unwrap();
    let at = |s: &blaze_dem::world::HostState, id: u32| s.id.iter().position(|&i| i == id).unwrap();
    let a = (s1.vel[at(&s1, 1)][0] - s0.vel[at(&s0, 1)][0]) as f64 / 0.03;
    let top = (s1.pos[at(&s1, 1)][0] - s0.pos[at(&s0, 1)][0]) as f64;
    let bottom = (s1.pos[at(&s1, 0)][0] - s0.pos[at(&s0, 0)][0]) as f64;
    (a, top, bottom)
}

#[test]
fn cube_slides_on_a_cube_face_as_on_an_incline() {
    // The poly-poly contact (one spring-dashpot at the overlap's centroid) must give the
    // same Coulomb friction as the plane: below the friction angle (tan 10 < 0.3) the upper
    // cube holds (the spring stretches by m g sin / k_t ~ 0.2 um; 5 um bounds the creep),
    // above it (25 and 35 degrees) it slides with a = g (sin - mu cos) (2%, as the plane
    // case; measured 0.02% and 0.4%). The lower cube stays put (5 um; its floor spring takes up
    // the change of load as the upper cube slides, measured 1.1 um).
    let mu = 0.3;
    let (_, creep, _) = cube_on_cube(10.0, mu);
    assert!(creep.abs() < 5e-6, "10 degrees: the upper cube crept by {creep} m");
    for th in [25.0f64, 35.0] {
        let (a, _, bottom) = cube_on_cube(th, mu);
        let r = th.to_radians();
        let expect = 9.81 * (r.sin() - mu * r.cos());
        assert!((a / expect - 1.0).abs() < 0.02, "{th} degrees: a = {a} m/s^2, expected {expect}");
        assert!(bottom.abs() < 5e-6, "{th} degrees: the lower cube moved by {bottom} m");
    }
}

/// What a pour is made of.
#[derive(Clone, Copy, PartialEq)]
enum Grain {
    /// 8 mm cubes, randomly oriented.
    Cube,
    /// Spheres of the cube's volume (radius 0.620 a): same mass, same contact time.
    Sphere,
}

/// How the grains come in.
#[derive(Clone, Copy, PartialEq)]
enum Feed {
    /// All at once: a jittered lattice column 30 cm tall (spacing 1.78 edges) that falls as
    /// a block, so the whole bed lands within about 0.1 s (some 3000 grains/s).
    Column,
    /// A rain: a source 25-30 cm up inserts them at random places at 500 grains/s (over
    /// 0.59 s), so each lands, at about 2 m/s, on a bed mostly at rest.
    Rain,
}

/// 294 grains poured into a 6 cm box (7.5 cube edges; `wide` times that across with
/// `wide`^2 as many grains, as deep), fed by `feed` from 25-30 cm up
/// (mu = 0.5, e = 0.3, k = 1e4 N/m, dt = 5e-5 s = t_c/16, symplectic Euler), left to settle
/// (0.7 s in all for the column, 1.3 s for the rain, whose last grain lands at about 0.85
/// s). Returns how far the grains of the bulk (centre below the sampled region's top plus
/// an edge) that moved by more than 1% of an edge over the last 0.1 s, and the solid
/// fraction of the bulk:
/// a 40^3 grid of sample points one cube edge a away from the side walls and the floor,
/// up to the median height of the centres (half the bed; the free surface and the heap of
/// grains along the walls stay out: bounding the region by the highest centre, as before,
/// took in a surface 2-3 edges deep of cubes held up by the walls).
fn pour(grain: Grain, feed: Feed, wide: u32, seed: u32) -> (f64, f64) {
    let a = 0.008f64;
    let r = 0.5 * a * 3f64.sqrt();
    let rs = a * (3.0 / (4.0 * std::f64::consts::PI)).powf(1.0 / 3.0);
    let l = 0.06 * wide as f64;
    // The same bed depth and, for the rain, the same flux per floor area in a wider box.
    let (n, rate) = (294 * wide * wide, 500 * wide * wide);
    let shape = match grain {
        Grain::Cube => format!(r#""shape": "polyhedron", "polyhedron": "cube", "radius": {r:e}"#),
        Grain::Sphere => format!(r#""shape": "sphere", "radius": {rs:e}"#),
    };
    let fill = match feed {
        Feed::Column => format!(
            r#""fill": [{{"kind": "lattice", "particle_type": "g", "count": {n}, "min": [0.001, 0.001, 0.001],
                  "max": [{l}, {l}, 0.3], "spacing": {s:e}, "jitter": 0.3, "seed": {seed}, "random_orientation": {ro}}}]"#,
            s = 2.0 * r * 1.03,
            ro = grain == Grain::Cube
        ),
        Feed::Rain => format!(
            r#""monitor_interval": 0.005, "fill": [],
               "sources": [{{"particle_type": "g", "rate": {rate}, "count": {n}, "seed": {seed}, "min": [0, 0, 0.25], "max": [{l}, {l}, 0.3]}}]"#
        ),
    };
    let scene = common::scene(&format!(
        r#"{{
        "name": "pour", "gravity": [0, 0, -9.81], "dt": 5e-5, "duration": 2.0, "integrator": "symplectic_euler",
        "materials": [{{"name": "m", "density": 2500.0}}],
        "particle_types": [{{"name": "g", {shape}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e4, "restitution": 0.3, "friction": 0.5}}],
        "walls": [{{"kind": "box", "min": [0, 0, 0], "max": [{l}, {l}, 0.4], "material": "m"}}],
        {fill}
    }}"#
    ));
    let mut sim = common::cpu_sim(&scene);
    // The source acts when the run's driver calls it: every monitor interval (100 steps).
    let run = |sim: &mut blaze_dem::sim::Simulation, steps: u64| match feed {
        Feed::Column => sim.run_steps(steps).map(|_| ()).unwrap(),
        Feed::Rain => {
            for _ in 0..steps / 100 {
                sim.run_steps(100).unwrap();
                sim.apply_sources().unwrap();
            }
        }
    };
    run(&mut sim, if feed == Feed::Rain { 24_000 } else { 12_000 });
    let before = sim.state().unwrap();
    assert_eq!(before.pos.len(), n as usize, "all grains in");
    run(&mut sim, 2_000);
    let st = sim.state().unwrap();
    let mut z: Vec<Real> = st.pos.iter().map(|p| p[2]).collect();
    z.sort_by(Real::total_cmp);
    let half = z[z.len() / 2] as f64;
    let (lo, hi) = ([a, a, a], [l - a, l - a, half]);
    assert!(hi[2] > lo[2] + 2.0 * a, "bed too shallow: median centre at {half} m");
    let (mut moved, mut bulk) = (0usize, 0usize);
    for (k, p) in st.pos.iter().enumerate() {
        let j = before.id.iter().position(|&id| id == st.id[k]).expect("same grains");
        let q = before.pos[j];
        if (p[2] as f64) < half + a {
            bulk += 1;
            moved += ((0..3).map(|d| ((p[d] - q[d]) as f64).powi(2)).sum::<f64>().sqrt() > 0.01 * a) as usize;
        }
    }
    let moved = moved as f64 / bulk as f64;
    let bodies: Vec<(Vec3, Quat)> =
        st.pos.iter().zip(&st.orient).map(|(p, q)| (Vec3::from4(*p), Quat::from4(*q))).collect();
    // The cube as the run has it: its faces in the body frame.
    let faces: Vec<([Real; 3], Real)> = match grain {
        Grain::Cube => sim.world.type_shapes[0]
            .as_ref()
            .expect("a polyhedron")
            .faces()
            .iter()
            .map(|f| (f.normal.map(|c| c as Real), f.offset as Real))
            .collect(),
        Grain::Sphere => Vec::new(),
    };
    let rs2 = (rs * rs) as Real;
    let inside = |x: Vec3| {
        bodies.iter().any(|(c, q)| match grain {
            Grain::Cube => {
                let b = q.rotate_inv(x - *c);
                faces.iter().all(|(n, d)| Vec3::from3(*n).dot(b) <= *d)
            }
            Grain::Sphere => (x - *c).length_squared() <= rs2,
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
    (moved, hits as f64 / total as f64)
}

#[test]
fn poured_spheres_pack_like_random_frictional_spheres() {
    // The control for the cube pour below: the same box, count, mass, contact, steps and
    // sampling with spheres (2.6 s). Poured frictional spheres (mu = 0.5) sit between
    // random loose packing (0.55, Onoda & Liniger 1990; 0.54 at infinite friction, Song,
    // Wang & Makse 2008) and what packings of spheres reach at mu = 0.5 (about 0.57-0.60),
    // well below random close packing (0.64). The bulk of this small pour samples about 100
    // grains, so one pour scatters by about +-0.02 around that range: two realisations
    // (the f32 and the f64 build follow different trajectories) gave 0.556 and 0.535.
    let (moved, phi) = pour(Grain::Sphere, Feed::Column, 1, 9);
    eprintln!("packing fraction of the poured spheres: {phi:.3} ({:.1}% of the bulk moved in 0.1 s)", 100.0 * moved);
    // The bulk is static: at most 5% of its grains (rattlers, loose in their cages) moved
    // by 1% of an edge over the last 0.1 s; a few grains on the surface still roll.
    assert!(moved <= 0.05, "not settled: {moved} of the bulk moved");
    assert!((0.53..=0.62).contains(&phi), "packing fraction {phi}");
}

#[test]
fn poured_cubes_pack_like_random_cubes() {
    // Issue 3: cubes poured into a box pack inside the published range for randomly packed
    // cubes, 0.54 (the loosest stable packing, plastic dice fluidised and left to settle)
    // to 0.67 (the densest, vibrated), Baker & Kudrolli 2010. Poured as a rain from 25-30
    // cm (each cube lands at about 2 m/s on a bed mostly at rest), mu = 0.5, into a 12 cm
    // box (15 edges): about 400 grains in the sampled bulk. 0.593 (f32), 0.578 (the f64
    // build, another trajectory); 2-2.5 min on one core. The 6 cm box below samples a
    // quarter of that, with more of the looser band along the walls, and one pour there
    // scatters by about +-0.02 around the lower bound. The sampling error of 64,000 points
    // is below 0.005. How the grains land matters: the collapsing column of the sphere
    // control leaves these cubes at 0.45 (see below and docs/PHYSICS.md).
    let (moved, phi) = pour(Grain::Cube, Feed::Rain, 2, 9);
    eprintln!(
        "packing fraction of the poured cubes, 12 cm box: {phi:.3} ({:.1}% of the bulk moved in 0.1 s)",
        100.0 * moved
    );
    assert!(moved <= 0.05, "not settled: {moved} of the bulk moved");
    assert!((0.54..=0.67).contains(&phi), "packing fraction {phi}");
}

#[test]
#[ignore = "the small version of poured_cubes_pack_like_random_cubes (294 cubes, 20 s): one pour scatters by \
            +-0.02 around the lower bound; run with --ignored"]
fn poured_cubes_in_a_small_box() {
    // As above in a 6 cm box (7.5 edges), a quarter of the grains at a quarter of the rate.
    // Seeds 9 and 10 of the source gave 0.570 and 0.553 (f32), 0.527 and 0.540 (f64),
    // earlier code 0.568, 0.549, 0.588; other rates 0.550 (250/s), 0.551 (1000/s), 0.553
    // (2000/s), half the step 0.541. The same pour of spheres: 0.574. The bound allows that
    // scatter below the published 0.54.
    let (moved, phi) = pour(Grain::Cube, Feed::Rain, 1, 9);
    eprintln!(
        "packing fraction of the poured cubes, 6 cm box: {phi:.3} ({:.1}% of the bulk moved in 0.1 s)",
        100.0 * moved
    );
    assert!(moved <= 0.05, "not settled: {moved} of the bulk moved");
    assert!((0.52..=0.67).contains(&phi), "packing fraction {phi}");
}

#[test]
#[ignore = "protocol dependence (docs/PHYSICS.md, known limits): one minute on one core; run with --ignored"]
fn a_collapsing_column_packs_cubes_looser_than_a_rain() {
    // The lattice column of the sphere control starts on the floor: its lower cubes drop a
    // few centimetres onto each other and the bed forms as one crowd. Sharp cubes at mu =
    // 0.5 then jam far looser (0.45-0.46 over three seeds, 0.48 in a box twice as wide)
    // than poured as a rain (0.55-0.59); spheres barely notice (0.556 against 0.574). A
    // gentle, crowded deposition of frictional cubes packs below the loosest stable packing
    // Baker & Kudrolli found for plastic dice (0.54): see docs/PHYSICS.md. Bound: the
    // column at least 0.05 looser than the rain.
    let (_, column) = pour(Grain::Cube, Feed::Column, 1, 9);
    let (_, rain) = pour(Grain::Cube, Feed::Rain, 1, 9);
    eprintln!("packing fraction of the cubes: column {column:.3}, rain {rain:.3}");
    assert!(column < rain - 0.05, "column {column}, rain {rain}");
}

/// A scene of 10 mm cubes (type "cube") and 40 mm cubes (type "block"), density 2500,
/// k = 1e5 N/m, e = 0.3, friction `mu` everywhere, a floor at z = 0, velocity Verlet.
fn two_size_scene(mu: f64, dt: f64, particles: &str) -> Scene {
    let r = |a: f64| 0.5 * a * 3f64.sqrt();
    common::scene(&format!(
        r#"{{
        "name": "cubes", "gravity": [0, 0, -9.81], "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
        "materials": [{{"name": "m", "density": 2500.0}}],
        "particle_types": [{{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": {:e}, "material": "m"}},
                           {{"name": "block", "shape": "polyhedron", "polyhedron": "cube", "radius": {:e}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e5, "restitution": 0.3, "friction": {mu}}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "m"}}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]
    }}"#,
        r(0.01),
        r(0.04)
    ))
}

#[test]
fn resting_cubes_touch_at_the_static_overlap_and_not_at_a_distance() {
    // No false contact at a distance, no spurious repulsion: a cube on a cube sinks into it
    // by m g / k (one spring for the pair), the lower cube into the floor by 2 m g / (4 k)
    // (four vertex springs), so the upper centre rests at 1.5 a - 3 m g / (2 k) (3.7e-7 m
    // below 15 mm); a third cube beside the lower one, 2 um away, stays 2 um away.
    let a = 0.01f64;
    let m = 2500.0 * a.powi(3);
    let p = format!(
        r#"{{"particle_type": "cube", "position": [0.0, 0.0, 0.005]}},
           {{"particle_type": "cube", "position": [0.0, 0.0, 0.015]}},
           {{"particle_type": "cube", "position": [{}, 0.0, 0.005]}}"#,
        a + 2e-6
    );
    let mut sim = common::cpu_sim(&two_size_scene(0.5, 1e-5, &p));
    sim.run_steps(20_000).unwrap(); // 0.2 s: the dashpots have stopped the settling
    let st = sim.state().unwrap();
    let at = |id: u32| st.pos[st.id.iter().position(|&i| i == id).unwrap()];
    let (low, top, side) = (at(0), at(1), at(2));
    let sink = 1.5 * a - top[2] as f64;
    let expect = 1.5 * m * 9.81 / 1e5;
    // Bound: 3%. In f32 a body can come to rest with a velocity left that moves it by less
    // than half an ulp a step (ulp / (2 dt) = 4.7e-5 m/s near 15 mm at dt = 1e-5 s), and the
    // dashpot then adds gamma v, here about 2% of m g (at dt = 2e-6 s it is 8%: the sink is
    // 4% deeper). Positions near 15 mm resolve 1e-9 m, 0.3% of the sink.
    assert!((sink / expect - 1.0).abs() < 0.03, "upper cube sank {sink} m, expected {expect} m");
    let gap = (side[0] - low[0]) as f64 - a;
    assert!((gap - 2e-6).abs() < 2e-8, "side-by-side gap {gap} m, placed 2e-6 m");
    assert!((low[0] as f64).abs() < 1e-8 && (top[0] as f64).abs() < 1e-8, "pushed sideways: {low:?} {top:?}");
}

/// Time (s) for a 10 mm cube released from rest on one bottom edge, tilted `theta0`
/// about y, to fall back to a tilt of `theta1`; on the floor, or on the top face of a
/// 40 mm block resting on the floor.
fn fall_time(on_block: bool, theta0: f64, theta1: f64) -> f64 {
    let a = 0.01f64;
    let dt = 2e-6;
    let base = if on_block { 0.04 } else { 0.0 };
    // Rotation by theta0 about y: the +x bottom edge is lowest, the centre (a/2) (sin + cos)
    // above it; 0.1 um of overlap so the edge is loaded from the first step.
    let (c, s) = ((0.5 * theta0).cos(), (0.5 * theta0).sin());
    let z = base + 0.5 * a * (theta0.sin() + theta0.cos()) - 1e-7;
    let block = if on_block { r#"{"particle_type": "block", "position": [0.0, 0.0, 0.02]}, "# } else { "" };
    let p =
        format!(r#"{block}{{"particle_type": "cube", "position": [0.0, 0.0, {z}], "orientation": [{c}, 0, {s}, 0]}}"#);
    let mut sim = common::cpu_sim(&two_size_scene(1.0, dt, &p));
    let id = if on_block { 1 } else { 0 };
    let mut prev = (0.0f64, theta0);
    for step in 1..=100_000u64 {
        sim.run_steps(10).unwrap();
        let st = sim.state().unwrap();
        let k = st.id.iter().position(|&i| i == id).unwrap();
        let t = (step * 10) as f64 * dt;
        let th = tilt(st.orient[k]);
        if th < theta1 {
            return prev.0 + (t - prev.0) * (prev.1 - theta1) / (prev.1 - th);
        }
        prev = (t, th);
    }
    panic!("never fell flat");
}

#[test]
fn tilted_cube_falls_onto_a_cube_face_as_a_rigid_body_about_its_edge() {
    // No spurious resistance to rotation in a poly-poly edge-on-face contact: a cube
    // tilted by 0.3 rad on one edge (friction 1: the edge does not slip) rotates about it as
    // a rigid body, theta'' = -(3 g / 4 a) (cos theta - sin theta) (I = 2/3 m a^2 about the
    // edge), on a 40 mm block's face as on the floor (vertex springs). Time to reach
    // 0.02 rad: within 2% of that (f64 RK4) in both.
    let (a, g, th0, th1) = (0.01f64, 9.81f64, 0.3f64, 0.02f64);
    let f = |th: f64| -(3.0 * g / (4.0 * a)) * (th.cos() - th.sin());
    let (mut th, mut w, mut t, h) = (th0, 0.0f64, 0.0f64, 1e-6);
    while th > th1 {
        let (k1t, k1w) = (w, f(th));
        let (k2t, k2w) = (w + 0.5 * h * k1w, f(th + 0.5 * h * k1t));
        let (k3t, k3w) = (w + 0.5 * h * k2w, f(th + 0.5 * h * k2t));
        let (k4t, k4w) = (w + h * k3w, f(th + h * k3t));
        th += h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
        w += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        t += h;
    }
    for on_block in [false, true] {
        let got = fall_time(on_block, th0, th1);
        eprintln!("fall time on {}: {got:.5} s, rigid body {t:.5} s", if on_block { "a block" } else { "the floor" });
        assert!((got / t - 1.0).abs() < 0.02, "on block {on_block}: fell in {got} s, rigid body {t} s");
    }
}
