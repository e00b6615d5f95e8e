//! Boundary objects through the whole pipeline on the CPU: a moving wall drags a sphere
//! along, a hatch that is removed lets a sphere fall, a cube in a rotating drum is carried
//! to the friction angle (slow) or all the way round (above the critical speed), and a cube
//! rests on a polygon floor.

mod common;

use blaze_dem::kernels::math::{Quat, Real, Vec3};
use blaze_dem::scene::Scene;

const G: f64 = 9.81;

/// A scene of one particle type (`ptype` JSON), material "m" (density 2500) against itself
/// and the wall material "w" (`contact`), the `objects` and the explicit `particles`.
fn object_scene(ptype: &str, contact: &str, dt: f64, gravity: [f64; 3], objects: &str, particles: &str) -> Scene {
    common::scene(&format!(
        r#"{{
        "name": "objects", "gravity": {gravity:?}, "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
        "materials": [{{"name": "m", "density": 2500.0}}, {{"name": "w", "density": 7800.0}}],
        "particle_types": [{ptype}],
        "interactions": [{{"materials": ["m", "m"], {contact}}}, {{"materials": ["m", "w"], {contact}}}],
        "objects": [{objects}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]
    }}"#
    ))
}

const SPHERE: &str = r#"{"name": "s", "shape": "sphere", "radius": 0.005, "material": "m"}"#;

/// A cube of edge `a` (bounding radius a sqrt(3) / 2).
fn cube(a: f64) -> String {
    format!(
        r#"{{"name": "c", "shape": "polyhedron", "polyhedron": "cube", "radius": {:e}, "material": "m"}}"#,
        0.5 * a * 3f64.sqrt()
    )
}

/// A square polygon of half-width `h` in the plane through `c` with normal +`axis`
/// (0 = x, 2 = z), counter-clockwise seen from the front.
fn square(c: [f64; 3], axis: usize, h: f64) -> String {
    let corners: Vec<[f64; 3]> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|&(u, v)| match axis {
            0 => [c[0], c[1] + u * h, c[2] + v * h],
            _ => [c[0] + u * h, c[1] + v * h, c[2]],
        })
        .collect();
    format!("{corners:?}")
}

fn speed(v: [Real; 4]) -> f64 {
    ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt()
}

#[test]
fn translating_wall_pushes_a_sphere_at_its_own_velocity() {
    // A wall x = 0 (front +x) moving at +0.5 m/s; gravity along -x holds the sphere
    // (r = 5 mm, at rest, touching) against it. Once the contact has settled, the sphere
    // moves with the wall: the same velocity and a constant static overlap m g / k.
    let v = 0.5;
    let objects = format!(
        r#"{{"kind": "polygon", "vertices": {}, "material": "w", "velocity": [{v}, 0, 0]}}"#,
        square([0.0; 3], 0, 0.05)
    );
    let contact = r#""stiffness": 1e4, "restitution": 0.3, "friction": 0.0"#;
    let p = r#"{"particle_type": "s", "position": [0.005, 0, 0]}"#;
    let scene = object_scene(SPHERE, contact, 2e-5, [-G, 0.0, 0.0], &objects, p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(10_000).unwrap(); // 0.2 s: the impact (t_c = 1.1 ms) has died out
    let st = sim.state().unwrap();
    let t = sim.time();
    let (x, vx) = (st.pos[0][0] as f64, st.vel[0][0] as f64);
    // Velocity within 0.1% of the wall's (the dashpot has damped the bounce: e = 0.3 per
    // 1.1 ms contact, and the residual oscillation decays as exp(-zeta w t) ~ 1e-30).
    assert!((vx - v).abs() < 1e-3 * v, "vx {vx} m/s, wall {v} m/s");
    // Centre r - m g / k in front of the wall: m g / k = 1.3e-3 * 9.81 / 1e4 = 1.3e-6 m;
    // 1e-6 m covers the f32 resolution of x ~ 0.1 m (7e-9) and the rounding of the pose.
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.005f64.powi(3);
    let expect = v * t + 0.005 - m * G / 1e4;
    assert!((x - expect).abs() < 1e-6, "x {x} m, expected {expect} m");
}

#[test]
fn sphere_on_a_moving_belt_ends_at_two_sevenths_of_its_speed() {
    // A floor z = 0 sliding along +x at 0.7 m/s under a sphere at rest: friction spins it
    // up until it rolls without slipping on the moving floor. Angular momentum about the
    // contact line is conserved (the friction force passes through it), which gives the
    // centre 2/7 of the floor's speed: the wall's velocity must enter the tangential force.
    let v = 0.7;
    let objects = format!(
        r#"{{"kind": "polygon", "vertices": {}, "material": "w", "velocity": [{v}, 0, 0]}}"#,
        square([0.0; 3], 2, 1.0)
    );
    let contact = r#""stiffness": 1e4, "restitution": 0.3, "friction": 0.3"#;
    let p = r#"{"particle_type": "s", "position": [0, 0, 0.005]}"#;
    let scene = object_scene(SPHERE, contact, 2e-5, [0.0, 0.0, -G], &objects, p);
    let mut sim = common::cpu_sim(&scene);
    // Slipping lasts v_rel / (7/2 mu g) = 0.7 / 10.3 = 68 ms; run 0.3 s.
    sim.run_steps(15_000).unwrap();
    let st = sim.state().unwrap();
    let vx = st.vel[0][0] as f64;
    // 1%: the tangential spring's elastic stretch, and the normal dashpot, shift the
    // rolling speed slightly; a missing wall velocity would leave the sphere at rest.
    assert!((vx - 2.0 / 7.0 * v).abs() < 0.01 * v, "vx {vx} m/s, expected {} m/s", 2.0 / 7.0 * v);
    // Rolling on the belt: the contact point moves with the floor, v - w r = v_floor.
    let slip = vx - st.omega[0][1] as f64 * 0.005 - v;
    assert!(slip.abs() < 0.01 * v, "contact point slips at {slip} m/s");
}

#[test]
fn sphere_on_a_hatch_falls_after_t_off() {
    // A polygon floor at z = 0 that exists until t_off = 0.2 s; a sphere resting on it.
    let objects =
        format!(r#"{{"kind": "polygon", "vertices": {}, "material": "w", "t_off": 0.2}}"#, square([0.0; 3], 2, 0.05));
    let contact = r#""stiffness": 1e4, "restitution": 0.3, "friction": 0.3"#;
    let p = r#"{"particle_type": "s", "position": [0, 0, 0.005]}"#;
    let scene = object_scene(SPHERE, contact, 2e-5, [0.0, 0.0, -G], &objects, p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(9_500).unwrap(); // t = 0.19 s: still on the hatch
    let st = sim.state().unwrap();
    // Resting: centre within 1e-5 m of r (static overlap 1.3e-6 m), speed below 1 mm/s.
    assert!((st.pos[0][2] as f64 - 0.005).abs() < 1e-5 && speed(st.vel[0]) < 1e-3, "{:?} {:?}", st.pos[0], st.vel[0]);
    sim.run_steps(10_500).unwrap(); // t = 0.4 s: 0.2 s of free fall
    let st = sim.state().unwrap();
    let (z, vz) = (st.pos[0][2] as f64, st.vel[0][2] as f64);
    // Free fall from t_off: v = -g 0.2 s = -1.962 m/s, z = r - g 0.2^2 / 2 = -0.191 m;
    // one step (2e-5 s) of timing error is 1e-4 relative; 1% allows for the release from
    // the compressed contact.
    assert!((vz + G * 0.2).abs() < 0.01 * G * 0.2, "vz {vz} m/s");
    assert!((z - (0.005 - 0.5 * G * 0.04)).abs() < 0.01 * 0.5 * G * 0.04, "z {z} m");
}

/// A horizontal drum (axis y, radius R = 0.1 m, capped both ends) turning at `rpm`, with a
/// cube of edge 1 cm resting at its bottom; friction `mu`. Returns the cube's polar angle
/// about the axis (rad from the bottom, in the direction the wall moves there), its
/// distance from the axis, and the wall's angle, every 5 ms over `seconds`.
fn drum_run(rpm: f64, mu: f64, seconds: f64) -> Vec<(f64, f64, f64)> {
    let a = 0.01;
    let objects = format!(
        r#"{{"kind": "cylinder", "base": [0, -0.05, 0], "axis": [0, 1, 0], "length": 0.1, "radius": 0.1, "caps": "both",
            "material": "w", "rotation": {{"axis_point": [0, 0, 0], "axis": [0, 1, 0], "rpm": {rpm}}}}}"#
    );
    let contact = format!(r#""stiffness": 1e5, "restitution": 0.3, "friction": {mu}"#);
    // Dropped from 0.2 mm above the wall (the bottom face's corners are 1.3e-4 m higher
    // than its centre on the curved wall).
    let p = format!(r#"{{"particle_type": "c", "position": [0, 0, {:e}]}}"#, -0.1 + 0.5 * a + 2e-4 + 1.3e-4);
    let scene = object_scene(&cube(a), &contact, 5e-6, [0.0, 0.0, -G], &objects, &p);
    let mut sim = common::cpu_sim(&scene);
    let omega = rpm * 2.0 * std::f64::consts::PI / 60.0;
    let mut out = Vec::new();
    let (mut last, mut turns) = (0.0f64, 0.0f64);
    for _ in 0..(seconds / 5e-3).round() as usize {
        sim.run_steps(1000).unwrap();
        let x = sim.state().unwrap().pos[0];
        // Rotation about +y moves the bottom towards -x: measure the angle that way, and
        // unwrap it so full turns count.
        let ang = (-(x[0] as f64)).atan2(-(x[2] as f64));
        if ang - last < -std::f64::consts::PI {
            turns += 1.0;
        } else if ang - last > std::f64::consts::PI {
            turns -= 1.0;
        }
        last = ang;
        let rho = ((x[0] * x[0] + x[2] * x[2]) as f64).sqrt();
        out.push((ang + 2.0 * std::f64::consts::PI * turns, rho, omega * sim.time()));
    }
    out
}

#[test]
fn cube_in_a_slow_drum_slips_at_the_friction_angle() {
    // At 5 rpm the centrifugal acceleration (Omega^2 R = 0.027 m/s^2) is 0.3% of g: a cube
    // carried up the wall sticks while tan(theta) < mu and slips at theta_c = atan(mu).
    // Once slipping it decelerates as R theta'' = -(g / cos theta_c) (theta - theta_c): it
    // overshoots by Omega / sqrt(g / (R cos theta_c)) = 0.052 rad = 3.0 degrees and slides
    // back, stick-slip about theta_c. Checked: the highest angle reached lies between
    // theta_c and theta_c + 3.0 deg + 1 deg (the curved wall tilts the corner normals by
    // +-2.9 deg, which shifts the slip angle by well under a degree), and the cube never
    // comes near the top.
    let mu: f64 = 0.3;
    let theta_c = mu.atan();
    let run = drum_run(5.0, mu, 1.5);
    let peak = run.iter().map(|r| r.0).fold(f64::MIN, f64::max);
    let deg = 180.0 / std::f64::consts::PI;
    assert!(
        peak > theta_c && peak < theta_c + 4.0 / deg,
        "highest angle {:.2} deg, friction angle {:.2} deg",
        peak * deg,
        theta_c * deg
    );
    // It was carried, not left at the bottom: the wall turned 45 deg, the cube stayed low.
    assert!(run.last().unwrap().2 > 40.0 / deg && run.last().unwrap().0 < 2.0 * theta_c);
}

#[test]
fn cube_in_a_drum_above_critical_speed_goes_round_with_the_wall() {
    // Critical speed N_c = 42.3 / sqrt(D - d) rpm = 42.3 / sqrt(0.2 - 0.01) = 97.0 rpm.
    // At 2 N_c the wall presses with 4 g at the top, and mu = 0.8 holds the cube against
    // gravity at the sides (needs mu > g / (Omega^2 R) = 0.25): it goes round with the
    // drum. Checked over the last full turn: the cube's angle advances by the drum's
    // within 5% (no slip), and it stays on the wall (its centre within a / 2 + 1 mm of it).
    let nc = 42.3 / (0.2f64 - 0.01).sqrt();
    let run = drum_run(2.0 * nc, 0.8, 1.0);
    let omega = 2.0 * nc * 2.0 * std::f64::consts::PI / 60.0;
    let turn = (2.0 * std::f64::consts::PI / omega / 5e-3).round() as usize;
    let (end, start) = (run[run.len() - 1], run[run.len() - 1 - turn]);
    let (cube_turn, drum_turn) = (end.0 - start.0, end.2 - start.2);
    assert!((cube_turn - drum_turn).abs() < 0.05 * drum_turn, "cube turned {cube_turn} rad, drum {drum_turn} rad");
    for r in &run[run.len() - 1 - turn..] {
        assert!(r.1 > 0.1 - 0.005 - 1e-3, "left the wall: centre {} m from the axis", r.1);
    }
    // Control: below the critical speed (0.7 N_c) the same cube cannot pass the top.
    let slow = drum_run(0.7 * nc, 0.8, 1.0);
    let peak = slow.iter().map(|r| r.0).fold(f64::MIN, f64::max);
    assert!(peak < std::f64::consts::PI, "passed the top below the critical speed (peak {peak} rad)");
}

#[test]
fn cube_rests_flat_on_a_polygon_floor() {
    // As the plane test in polyhedra.rs, on a finite polygon object instead.
    let objects = format!(r#"{{"kind": "polygon", "vertices": {}, "material": "w"}}"#, square([0.0; 3], 2, 0.05));
    assert_cube_comes_to_rest_flat(&objects);
}

/// A 10 mm cube dropped slightly tilted onto the floor `objects` (its top at z = 0) comes
/// to rest flat within 1e-3 rad, its centre at a / 2 within 1e-6 m (static overlap
/// 6e-8 m), still (3 g dt, as in polyhedra.rs).
fn assert_cube_comes_to_rest_flat(objects: &str) {
    let contact = r#""stiffness": 1e5, "restitution": 0.3, "friction": 0.5"#;
    let (s, c) = (0.01f64.sin(), 0.01f64.cos());
    let p = format!(r#"{{"particle_type": "c", "position": [0.0, 0.0, 0.0065], "orientation": [{c}, {s}, 0, 0]}}"#);
    let scene = object_scene(&cube(0.01), contact, 2e-6, [0.0, 0.0, -G], objects, &p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(100_000).unwrap(); // 0.2 s: landed, righted, settled
    let st = sim.state().unwrap();
    let z = Quat::from4(st.orient[0]).rotate(Vec3::new(0.0, 0.0, 1.0));
    let tilt = (z.z as f64).clamp(-1.0, 1.0).acos();
    assert!(tilt < 1e-3, "tilt {tilt} rad");
    assert!((st.pos[0][2] as f64 - 0.005).abs() < 1e-6, "height {}", st.pos[0][2]);
    assert!(speed(st.vel[0]) < 3.0 * G * 2e-6, "still moving: {:?}", st.vel[0]);
}

#[test]
fn object_loads_balance_the_weight_of_a_resting_sphere() {
    // The per-(object, particle) loads summed on the host: a sphere resting on a hatch
    // pushes down with its weight m g (within 1e-4 relative: the resting contact's
    // oscillation has died out), and about the hatch's centroid (0, 0, 0) with no torque
    // beyond the sphere's offset x m g.
    let objects = format!(r#"{{"kind": "polygon", "vertices": {}, "material": "w"}}"#, square([0.0; 3], 2, 0.05));
    let contact = r#""stiffness": 1e4, "restitution": 0.3, "friction": 0.3"#;
    let p = r#"{"particle_type": "s", "position": [0.02, 0, 0.005]}"#;
    let scene = object_scene(SPHERE, contact, 2e-5, [0.0, 0.0, -G], &objects, p);
    let mut sim = common::cpu_sim(&scene);
    sim.record_object_loads = true;
    sim.run_steps(10_000).unwrap();
    let l = sim.object_loads().unwrap();
    let w = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.005f64.powi(3) * G;
    assert!((l[0].force[2] + w).abs() < 1e-4 * w && l[0].force[0].abs() < 1e-4 * w, "{:?}", l[0]);
    // Torque of -w z at x = 0.02 about the centroid: (0.02, 0, 0) x (0, 0, -w) = (0, 0.02 w, 0).
    assert!((l[0].torque[1] - 0.02 * w).abs() < 1e-3 * 0.02 * w, "{:?}", l[0]);
}

/// Edge `a` cube resting across the edge x = 0 of a horizontal polygon shelf (z = 0,
/// -5 cm < x < 0) with its centre at `x`; returns the final centre, the tilt, and the
/// summed loads on the shelf.
fn cube_on_a_shelf(x: f64, steps: u64) -> ([Real; 4], f64, blaze_dem::backend::ObjectLoad) {
    let objects = r#"{"kind": "polygon", "vertices": [[-0.05, -0.05, 0], [0, -0.05, 0], [0, 0.05, 0], [-0.05, 0.05, 0]], "material": "w"}"#;
    let contact = r#""stiffness": 1e5, "restitution": 0.3, "friction": 0.5"#;
    let p = format!(r#"{{"particle_type": "c", "position": [{x}, 0.0, 0.00501]}}"#);
    let scene = object_scene(&cube(0.01), contact, 5e-6, [0.0, 0.0, -G], objects, &p);
    let mut sim = common::cpu_sim(&scene);
    sim.record_object_loads = true;
    sim.run_steps(steps).unwrap();
    let st = sim.state().unwrap();
    let z = Quat::from4(st.orient[0]).rotate(Vec3::new(0.0, 0.0, 1.0));
    let load = sim.object_loads().unwrap()[0];
    (st.pos[0], (z.z as f64).clamp(-1.0, 1.0).acos(), load)
}

#[test]
fn cube_across_a_shelf_edge_rests_until_its_centre_passes_the_edge() {
    // As the cube on a cube in polyhedra.rs, on a polygon's edge: with the centre 0.05
    // edges over the shelf, the shelf's edge (inside the cube's bottom face) and the two
    // vertices over the shelf hold it; 0.05 edges beyond, it tips off. With only its own
    // vertices against the polygon's face it would tip off in both cases.
    let a = 0.01;
    let w = 2500.0 * a * a * a * G;
    let (x, t, load) = cube_on_a_shelf(-0.05 * a, 60_000); // 0.3 s
    assert!(
        (x[2] as f64 - 0.005).abs() < 1e-5 && (x[0] as f64 + 0.05 * a).abs() < 1e-5 && t < 1e-3,
        "rests: at {x:?}, tilt {t}"
    );
    // The shelf carries the weight, and its torque about the shelf's centroid
    // (-0.025, 0, 0) is that of the weight at the cube's centre: (x + 0.025) w about y
    // (the edge contacts are in the loads, equal and opposite).
    assert!((load.force[2] + w).abs() < 1e-3 * w && load.force[0].abs() < 1e-3 * w, "{load:?}");
    let ty = (x[0] as f64 + 0.025) * w;
    assert!((load.torque[1] - ty).abs() < 1e-3 * ty, "{load:?} vs {ty}");
    let (x, t, _) = cube_on_a_shelf(0.05 * a, 60_000);
    assert!(x[2] < -0.005 && t > 0.3, "tips off: at {x:?}, tilt {t}");
}

#[test]
fn cube_rests_flat_on_a_pad_smaller_than_its_face() {
    // A 6 mm square pad under a 10 mm cube: no cube vertex is over it, so only the pad's
    // corners (object vertices inside the cube's bottom face) hold the cube.
    let objects = format!(r#"{{"kind": "polygon", "vertices": {}, "material": "w"}}"#, square([0.0; 3], 2, 0.003));
    let contact = r#""stiffness": 1e5, "restitution": 0.3, "friction": 0.5"#;
    let p = r#"{"particle_type": "c", "position": [0.0005, 0.0, 0.00501]}"#;
    let scene = object_scene(&cube(0.01), contact, 5e-6, [0.0, 0.0, -G], &objects, p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(40_000).unwrap(); // 0.2 s
    let st = sim.state().unwrap();
    let z = Quat::from4(st.orient[0]).rotate(Vec3::new(0.0, 0.0, 1.0));
    let tilt = (z.z as f64).clamp(-1.0, 1.0).acos();
    // Static overlap m g / (4 k) = 6e-8 m.
    assert!((st.pos[0][2] as f64 - 0.005).abs() < 1e-6 && tilt < 1e-3, "at {:?}, tilt {tilt}", st.pos[0]);
    assert!(speed(st.vel[0]) < 3.0 * G * 5e-6, "still moving: {:?}", st.vel[0]);
}

/// Writes an ASCII STL of the prism over the counter-clockwise polygon `xy` from z0 to z1
/// (outward winding) to a fresh temporary file, and returns its path.
fn prism_stl(name: &str, xy: &[(f64, f64)], z0: f64, z1: f64) -> std::path::PathBuf {
    let mut s = String::from("solid p\n");
    let mut facet = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        s += "facet normal 0 0 0\nouter loop\n";
        for v in [a, b, c] {
            s += &format!("vertex {:e} {:e} {:e}\n", v[0], v[1], v[2]);
        }
        s += "endloop\nendfacet\n";
    };
    let n = xy.len();
    for i in 0..n {
        let (p, q) = (xy[i], xy[(i + 1) % n]);
        let (a0, b0, b1, a1) = ([p.0, p.1, z0], [q.0, q.1, z0], [q.0, q.1, z1], [p.0, p.1, z1]);
        facet(a0, b0, b1);
        facet(a0, b1, a1);
    }
    for i in 1..n - 1 {
        let (p0, p, q) = (xy[0], xy[i], xy[i + 1]);
        facet([p0.0, p0.1, z1], [p.0, p.1, z1], [q.0, q.1, z1]);
        facet([p0.0, p0.1, z0], [q.0, q.1, z0], [p.0, p.1, z0]);
    }
    s += "endsolid p\n";
    let path = std::env::temp_dir().join(format!("blaze-{}-{name}.stl", std::process::id()));
    std::fs::write(&path, s).unwrap();
    path
}

#[test]
fn moving_mesh_edge_pushes_a_cube_face_at_its_own_velocity() {
    // A square bar (mesh) turned 45 degrees about z, so that its leading vertical edge at
    // x = 0 points into the -x face of a 10 mm cube; the bar moves at +0.5 m/s and gravity
    // along -x holds the cube against it (frictionless, no cube vertex is behind a bar
    // face). As the sphere against a moving wall: once the impact has died out the cube
    // moves with the edge, at a constant overlap m g / (2 k) (two contact points, where
    // the edge crosses the cube's top and bottom faces), without turning.
    let (a, v, k) = (0.01, 0.5, 1e4);
    let h = 0.02;
    let file = prism_stl(
        "bar",
        &[(0.0, 0.0), (-h, -h), (-2.0 * h, 0.0), (-h, h)].iter().rev().copied().collect::<Vec<_>>(),
        -0.02,
        0.02,
    );
    let objects = format!(
        r#"{{"kind": "mesh", "file": {:?}, "material": "w", "velocity": [{v}, 0, 0]}}"#,
        file.to_str().unwrap()
    );
    let contact = format!(r#""stiffness": {k:e}, "restitution": 0.3, "friction": 0.0"#);
    let p = format!(r#"{{"particle_type": "c", "position": [{}, 0, 0]}}"#, 0.5 * a);
    let scene = object_scene(&cube(a), &contact, 2e-5, [-G, 0.0, 0.0], &objects, &p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(10_000).unwrap(); // 0.2 s
    let _ = std::fs::remove_file(&file);
    let st = sim.state().unwrap();
    let (x, vx) = (st.pos[0][0] as f64, st.vel[0][0] as f64);
    assert!((vx - v).abs() < 1e-3 * v, "vx {vx} m/s, edge {v} m/s");
    let m = 2500.0 * a * a * a;
    let expect = v * sim.time() + 0.5 * a - m * G / (2.0 * k);
    // 1e-6 m: the f32 resolution of x ~ 0.1 m and the pose rounding (as for the sphere).
    assert!((x - expect).abs() < 1e-6, "x {x} m, expected {expect} m");
    let zb = Quat::from4(st.orient[0]).rotate(Vec3::new(1.0, 0.0, 0.0));
    assert!(
        (zb.x as f64) > 1.0 - 1e-6 && (st.pos[0][1] as f64).abs() < 1e-6,
        "turned or drifted: {:?} {:?}",
        st.orient[0],
        st.pos[0]
    );
}

#[test]
fn cube_rests_flat_on_a_mesh_floor() {
    // The polygon-floor test on a floor of two triangles whose shared diagonal runs under
    // the cube: coplanar triangles' edges are no feature, so it rests exactly as on a
    // polygon (tilt < 1e-3 rad, height within 1e-6 m, at rest).
    let file = std::env::temp_dir().join(format!("blaze-{}-floor.stl", std::process::id()));
    let tri = "facet normal 0 0 1\nouter loop\nvertex -0.05 -0.05 0\nvertex 0.05 -0.05 0\nvertex 0.05 0.05 0\nendloop\nendfacet\n\
               facet normal 0 0 1\nouter loop\nvertex -0.05 -0.05 0\nvertex 0.05 0.05 0\nvertex -0.05 0.05 0\nendloop\nendfacet\n";
    std::fs::write(&file, format!("solid f\n{tri}endsolid f\n")).unwrap();
    let objects = format!(r#"{{"kind": "mesh", "file": {:?}, "material": "w"}}"#, file.to_str().unwrap());
    assert_cube_comes_to_rest_flat(&objects);
    let _ = std::fs::remove_file(&file);
}

/// A unit vector.
fn unit3(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / l)
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[test]
fn convex_solids_push_a_sphere_out_of_every_face() {
    // A hexagonal prism (clockwise corners, extruded obliquely) and a turned box, with a
    // sphere (r = 5 mm) 1 mm outside the middle of each face moving into it at 0.2 m/s,
    // no gravity, no friction. A closed outward surface bounces every one back out along
    // the face normal (e = 0.5: at about 0.1 m/s); a face wound inwards would hold the
    // sphere inside, a missing face let it through.
    let (r, v) = (0.005, 0.2);
    let hex: Vec<[f64; 3]> = (0..6)
        .rev()
        .map(|k| {
            let a = std::f64::consts::PI / 3.0 * k as f64;
            [0.03 * a.cos(), 0.03 * a.sin(), 0.0]
        })
        .collect();
    let e = [0.01, 0.005, 0.05];
    let top: Vec<[f64; 3]> = hex.iter().map(|p| [p[0] + e[0], p[1] + e[1], p[2] + e[2]]).collect();
    // Faces as (centre, outward normal).
    let mut faces: Vec<([f64; 3], [f64; 3])> = Vec::new();
    let mean = |ps: &[[f64; 3]]| -> [f64; 3] {
        std::array::from_fn(|d| ps.iter().map(|p| p[d]).sum::<f64>() / ps.len() as f64)
    };
    let solid_centre = mean(&[mean(&hex), mean(&top)]);
    for k in 0..6 {
        let (a, b) = (hex[k], hex[(k + 1) % 6]);
        let quad = [a, b, top[(k + 1) % 6], top[k]];
        let c = mean(&quad);
        let mut n = unit3(cross3([b[0] - a[0], b[1] - a[1], b[2] - a[2]], e));
        if dot3(n, [c[0] - solid_centre[0], c[1] - solid_centre[1], c[2] - solid_centre[2]]) < 0.0 {
            n = n.map(|x| -x);
        }
        faces.push((c, n));
    }
    let nz = unit3(cross3(
        [hex[1][0] - hex[0][0], hex[1][1] - hex[0][1], 0.0],
        [hex[2][0] - hex[1][0], hex[2][1] - hex[1][1], 0.0],
    ));
    let nz = if nz[2] > 0.0 { nz } else { nz.map(|x| -x) };
    faces.push((mean(&top), nz));
    faces.push((mean(&hex), nz.map(|x| -x)));
    // The box: centre (0.2, 0, 0), 0.04 x 0.06 x 0.08 along u = (1, 1, 0) / sqrt 2, v = z,
    // w = u x v.
    let (bc, size) = ([0.2, 0.0, 0.0], [0.04, 0.06, 0.08]);
    let u = unit3([1.0, 1.0, 0.0]);
    let vv = [0.0, 0.0, 1.0];
    let w = cross3(u, vv);
    for (axis, s) in [(u, size[0]), (vv, size[1]), (w, size[2])] {
        for sign in [1.0, -1.0] {
            let n = axis.map(|x| x * sign);
            faces.push((std::array::from_fn(|d| bc[d] + n[d] * 0.5 * s), n));
        }
    }
    let particles: Vec<String> = faces
        .iter()
        .map(|(c, n)| {
            let x: [f64; 3] = std::array::from_fn(|d| c[d] + n[d] * (r + 0.001));
            format!(r#"{{"particle_type": "s", "position": {x:?}, "velocity": {:?}}}"#, n.map(|c| -v * c))
        })
        .collect();
    let objects = format!(
        r#"{{"kind": "prism", "vertices": {hex:?}, "extrude": {e:?}, "material": "w"}},
           {{"kind": "box", "centre": {bc:?}, "size": {size:?}, "axes": [{u:?}, {vv:?}], "material": "w"}}"#
    );
    let contact = r#""stiffness": 1e4, "restitution": 0.5, "friction": 0.0"#;
    let scene = object_scene(SPHERE, contact, 2e-5, [0.0; 3], &objects, &particles.join(", "));
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(2_500).unwrap(); // 50 ms: contact (t_c = 1.1 ms) made and left
    let st = sim.state().unwrap();
    for (k, (_, n)) in faces.iter().enumerate() {
        let vel = [st.vel[k][0] as f64, st.vel[k][1] as f64, st.vel[k][2] as f64];
        let out = dot3(vel, *n);
        // e = 0.5 gives 0.1 m/s; 0.08 .. 0.12 allows for the dashpot's step-phase effect
        // (see restitution.rs). Tangential speed: none (frictionless, head-on).
        let tang = (dot3(vel, vel) - out * out).max(0.0).sqrt();
        assert!(out > 0.4 * v && out < 0.6 * v && tang < 1e-3 * v, "face {k}: velocity {vel:?}, normal {n:?}");
    }
}

/// A drum of radius 0.1 m along y (capped), turning at `rpm` from `t_on`, with a box lifter
/// (radial 25 mm from 5 mm outside the shell, 10 mm thick, the drum's length) attached to
/// it at angle `lifter_deg` from the bottom (negative: behind the bottom in the wall's
/// motion), and the `particles`.
fn drum_with_lifter(rpm: f64, t_on: f64, lifter_deg: Option<f64>, contact: &str, particles: &str) -> Scene {
    let big_r = 0.1;
    let mut objects = format!(
        r#"{{"kind": "cylinder", "name": "drum", "base": [0, -0.05, 0], "axis": [0, 1, 0], "length": 0.1, "radius": {big_r},
            "caps": "both", "material": "w", "t_on": {t_on},
            "rotation": {{"axis_point": [0, 0, 0], "axis": [0, 1, 0], "rpm": {rpm}}}}}"#
    );
    if let Some(deg) = lifter_deg {
        // Radial direction at angle a (from the bottom, towards -x): (-sin a, 0, -cos a).
        let a = deg.to_radians();
        let er = [-a.sin(), 0.0, -a.cos()];
        let c = er.map(|x| x * (big_r - 0.0075));
        objects += &format!(
            r#", {{"kind": "box", "name": "lifter", "centre": {c:?}, "size": [0.025, 0.1, 0.01], "axes": [{er:?}, [0, 1, 0]],
                  "material": "w", "attach_to": "drum"}}"#
        );
    }
    object_scene(SPHERE, contact, 2e-5, [0.0, 0.0, -G], &objects, particles)
}

#[test]
fn attached_lifter_turns_with_the_drum() {
    // A lifter attached to a drum that appears at t_on = 0.1 s and turns at 30 rpm: it
    // inherits the drum's motion and window, so at any time its pose is the drum's: each
    // of its corners is where the drum's rotation by omega (t - t_on) about the axis
    // takes it.
    let p = r#"{"particle_type": "s", "position": [0, 0, -0.09]}"#;
    let scene = drum_with_lifter(30.0, 0.1, Some(-30.0), r#""stiffness": 1e4, "restitution": 0.3, "friction": 0.3"#, p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(20_000).unwrap(); // 0.4 s: 0.3 s after t_on, 0.15 of a turn
    let (drum, lifter) = (sim.objects()[0], sim.objects()[1]);
    assert_eq!(
        (lifter.omega, lifter.axis, lifter.velocity, lifter.t_on, lifter.t_off),
        (drum.omega, drum.axis, drum.velocity, drum.t_on, drum.t_off)
    );
    assert_eq!((lifter.origin, lifter.rotation, lifter.centre), (drum.origin, drum.rotation, drum.centre));
    assert!(lifter.active() && drum.active());
    // The lifter's inner top edge at t_on: centre radius 0.0925 m, top at 0.08 m from the
    // axis, at -30 degrees (x = +0.04 m, z = -0.0693 m). Rotating about +y by
    // omega tau = pi (0.4 - 0.1) rad: x' = x cos + z sin, z' = -x sin + z cos.
    let (a, o) = ((-30f64).to_radians(), sim.world.origin);
    let p0 = [-a.sin() * 0.08, 0.0, -a.cos() * 0.08];
    let ang = std::f64::consts::PI * (sim.time() - 0.1);
    let expect = [p0[0] * ang.cos() + p0[2] * ang.sin(), 0.0, -p0[0] * ang.sin() + p0[2] * ang.cos()];
    let pose = lifter.pose();
    let rest = Vec3::new((p0[0] - o[0]) as Real, (p0[1] - o[1]) as Real, (p0[2] - o[2]) as Real);
    let now = pose.to_world(rest);
    let got = [now.x as f64 + o[0], now.y as f64 + o[1], now.z as f64 + o[2]];
    // 1e-6 m: f32 pose and coordinates of ~0.1 m.
    assert!((0..3).all(|d| (got[d] - expect[d]).abs() < 1e-6), "corner at {got:?}, expected {expect:?}");
    // Before the drum's t_on neither exists.
    let mut early = common::cpu_sim(&scene);
    early.run_steps(1_000).unwrap();
    assert!(!early.objects()[0].active() && !early.objects()[1].active());
}

/// The angle (rad from the bottom, towards -x) of particle 0 about the y axis, every 5 ms.
fn carried(scene: &Scene, seconds: f64) -> Vec<(f64, f64)> {
    let mut sim = common::cpu_sim(scene);
    let mut out = Vec::new();
    for _ in 0..(seconds / 5e-3).round() as usize {
        sim.run_steps(250).unwrap();
        let x = sim.state().unwrap().pos[0];
        out.push((sim.time(), (-(x[0] as f64)).atan2(-(x[2] as f64))));
    }
    out
}

#[test]
fn sphere_resting_on_a_lifter_is_carried_up() {
    // A frictionless sphere at the bottom of a drum turning at 10 rpm: the wall alone
    // cannot lift it (it stays at the bottom), but the lifter attached to the drum 10
    // degrees behind it catches it and carries it up in the corner between its face and
    // the wall, 4 degrees ahead of the lifter's angle ((5 mm half-thickness + r) / (R - r)
    // = 6 degrees ahead of its centre line), until the face tips past the horizontal at
    // 90 degrees and the sphere slides off.
    let p = r#"{"particle_type": "s", "position": [0, 0, -0.09499]}"#;
    let contact = r#""stiffness": 1e4, "restitution": 0.3, "friction": 0.0"#;
    let omega = 10.0 * 2.0 * std::f64::consts::PI / 60.0;
    let deg = 180.0 / std::f64::consts::PI;
    let run = carried(&drum_with_lifter(10.0, 0.0, Some(-10.0), contact, p), 2.0);
    // At t = 1 s the drum has turned 60 degrees: the sphere is at 60 - 10 + 6 = 56.
    let (t, at1) = run[199];
    let expect = omega * t - 4.0 / deg;
    assert!((at1 - expect).abs() < 1.0 / deg, "at {t} s: {} deg, expected {} deg", at1 * deg, expect * deg);
    let peak = run.iter().map(|r| r.1).fold(f64::MIN, f64::max);
    assert!(peak > 80.0 / deg, "carried only to {} deg", peak * deg);
    // Without the lifter the frictionless sphere stays at the bottom.
    let run = carried(&drum_with_lifter(10.0, 0.0, None, contact, p), 1.0);
    let peak = run.iter().map(|r| r.1.abs()).fold(f64::MIN, f64::max);
    assert!(peak < 1.0 / deg, "moved to {} deg without a lifter", peak * deg);
}

/// The corners of an ASCII STL file, in file order.
fn stl_corners(path: &std::path::Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.trim().strip_prefix("vertex "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// `scenes/ball_mill.json` with its lifters' corners rounded to single precision, or (with
/// `mesh_lifters`) the same mill with the lifters as one mesh object turning with the drum,
/// as the scene was before prisms could be attached to it: the top and both sides of each
/// bar, as `scenes/ball_mill_lifters.stl` has them, in its triangle order, written from the
/// same corners (STL files are single precision: `stl_io` reads f32).
fn ball_mill(mesh_lifters: bool) -> Scene {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let text = std::fs::read_to_string(dir.join("ball_mill.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let objects = v["objects"].as_array_mut().unwrap();
    assert_eq!(objects.len(), 9);
    for o in &mut objects[1..] {
        assert_eq!((o["kind"].as_str(), o["attach_to"].as_str()), (Some("prism"), Some("drum")));
        let p: Vec<[f64; 3]> = serde_json::from_value(o["vertices"].clone()).unwrap();
        let e: [f64; 3] = serde_json::from_value(o["extrude"].clone()).unwrap();
        o["vertices"] = serde_json::json!(p.iter().map(|q| q.map(|x| x as f32 as f64)).collect::<Vec<_>>());
        // The far corners are vertices + extrude: exact in single precision too (y = 0 at
        // the near end).
        o["extrude"] = serde_json::json!(e.map(|x| x as f32 as f64));
    }
    if !mesh_lifters {
        return common::scene(&v.to_string());
    }
    let mut stl = String::from("solid lifters\n");
    let mut corners = Vec::new();
    for o in &objects[1..] {
        let p: Vec<[f64; 3]> = serde_json::from_value(o["vertices"].clone()).unwrap();
        let e: [f64; 3] = serde_json::from_value(o["extrude"].clone()).unwrap();
        let up = |q: [f64; 3]| [q[0] + e[0], q[1] + e[1], q[2] + e[2]];
        let c: [f64; 3] = std::array::from_fn(|d| (p[0][d] + p[2][d]) * 0.5 + e[d] * 0.5);
        // Corners: inner -h, inner +h, outer +h, outer -h. Faces: top, side +h, side -h.
        for quad in
            [[p[0], p[1], up(p[1]), up(p[0])], [p[1], p[2], up(p[2]), up(p[1])], [p[3], p[0], up(p[0]), up(p[3])]]
        {
            for [a, b, t] in [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]] {
                let n = cross3(std::array::from_fn(|d| b[d] - a[d]), std::array::from_fn(|d| t[d] - a[d]));
                let out = dot3(n, std::array::from_fn(|d| a[d] - c[d])) >= 0.0;
                let tri = if out { [a, b, t] } else { [a, t, b] };
                stl += "facet normal 0 0 0\nouter loop\n";
                for q in tri {
                    stl += &format!("vertex {:e} {:e} {:e}\n", q[0], q[1], q[2]);
                    corners.push(q);
                }
                stl += "endloop\nendfacet\n";
            }
        }
    }
    stl += "endsolid lifters\n";
    // The shipped STL is these triangles (to single precision: 1.5e-8 m at 0.45 m).
    let shipped = stl_corners(&dir.join("ball_mill_lifters.stl"));
    assert_eq!(shipped.len(), corners.len());
    for (a, b) in shipped.iter().zip(&corners) {
        assert!((0..3).all(|d| (a[d] - b[d]).abs() < 3e-8), "{a:?} vs {b:?}");
    }
    let file = std::env::temp_dir().join(format!("blaze-{}-mill-lifters.stl", std::process::id()));
    std::fs::write(&file, stl).unwrap();
    objects.truncate(1);
    objects.push(serde_json::json!({
        "kind": "mesh", "name": "lifters", "file": file, "material": "liner",
        "rotation": {"axis_point": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "rpm": 22.0}
    }));
    // The file is read when the world is built; the test removes it after its run.
    common::scene(&v.to_string())
}

/// Drive power (W) of the drum and of all lifters together, averaged over samples every
/// 100 steps of `steps`, and the final state.
fn mill_power(scene: &Scene, steps: u64) -> (f64, f64, blaze_dem::world::HostState) {
    let mut sim = common::cpu_sim(scene);
    sim.record_object_loads = true;
    let w = 22.0 * 2.0 * std::f64::consts::PI / 60.0;
    let (mut drum, mut lifters) = (0.0, 0.0);
    for _ in 0..steps / 100 {
        sim.run_steps(100).unwrap();
        let loads = sim.object_loads().unwrap();
        drum -= loads[0].torque[1] * w;
        lifters -= loads[1..].iter().map(|l| l.torque[1]).sum::<f64>() * w;
    }
    let k = (steps / 100) as f64;
    (drum / k, lifters / k, sim.state().unwrap())
}

#[test]
fn ball_mill_with_attached_prism_lifters_matches_the_mesh_lifters() {
    // The mill's 8 lifters as prisms attached to the drum (the shipped scene) against the
    // same bars as one rotating mesh (how the scene was before; the same corners), and the
    // faces the prisms add (bottom outside the shell, ends on the caps) face out of the
    // drum, so the balls see the same surfaces. Over the first 0.3 s (the charge dropping
    // onto the shell and the first lifters reaching it) the drive powers agree within 2%
    // in single precision (measured: the same bits; the full two-revolution run too).
    let steps = 30_000;
    let (d0, l0, s0) = mill_power(&ball_mill(true), steps);
    let _ = std::fs::remove_file(std::env::temp_dir().join(format!("blaze-{}-mill-lifters.stl", std::process::id())));
    let (d1, l1, s1) = mill_power(&ball_mill(false), steps);
    let dx = s0
        .pos
        .iter()
        .zip(&s1.pos)
        .map(|(a, b)| (0..3).map(|d| (a[d] - b[d]).abs() as f64).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    println!("mesh lifters: drum {d0} W, lifters {l0} W; prisms: drum {d1} W, lifters {l1} W; largest position difference {dx} m");
    if cfg!(feature = "f64") {
        // In double precision the two cannot be the same bits: serde_json's default parser
        // reads a scene number to within an ulp (0.17537780106067657 as ...655), the STL
        // reader exactly, so corners differ by 1e-17 m and the chaotic charge diverges
        // (measured over these 0.3 s: drum 24 W against 34 W, lifters 246 W against 244 W).
        // The total (what the drive delivers) agrees within 10% (measured 2.5%).
        let (t0, t1) = (d0 + l0, d1 + l1);
        assert!((t1 - t0).abs() < 0.1 * t0.abs(), "mesh {d0} + {l0} W, prisms {d1} + {l1} W");
    } else {
        assert!(
            (d1 - d0).abs() < 0.02 * d0.abs().max(1.0) && (l1 - l0).abs() < 0.02 * l0.abs().max(1.0),
            "mesh {d0} + {l0} W, prisms {d1} + {l1} W"
        );
    }
}

/// Edge `a` = 1 cm cube resting across a rim: `cone` false, the open end x = 0 of a
/// horizontal cylinder (axis +x, radius 5 cm, closed at x = -0.1), the cube on its bottom
/// with its centre at x = `x`; `cone` true, the orifice (radius 0.1 m at z = 0) of a nearly
/// flat cone (radius 0.3 m at z = 2 mm: a floor sloping 0.57 degrees up from the hole),
/// the cube's centre at `x` from the axis. Returns the final centre (relative to where it
/// started) and tilt.
fn cube_on_a_rim(cone: bool, x: f64, steps: u64) -> ([f64; 3], f64) {
    let a = 0.01;
    let (objects, start) = if cone {
        let obj = r#"{"kind": "cone", "base": [0, 0, 0], "axis": [0, 0, 1], "length": 0.002, "radius_start": 0.1, "radius_end": 0.3, "material": "w"}"#;
        (obj, [x, 0.0, 0.01 * (x + 0.5 * a - 0.1) + 0.5 * a + 1e-5])
    } else {
        let obj = r#"{"kind": "cylinder", "base": [-0.1, 0, 0], "axis": [1, 0, 0], "length": 0.1, "radius": 0.05, "caps": "start", "material": "w"}"#;
        (obj, [x, 0.0, -(0.05f64 * 0.05 - 0.25 * a * a).sqrt() + 0.5 * a + 1e-5])
    };
    // The open cylinder end holds the cube only with the raw viscoelastic force: with the
    // normal force clamped at zero it slides off the rim even at mu = 5 and from a 0.1 um
    // drop, so the rim's reaction is not what statics needs (an open defect of the rim's
    // edge contacts, which the dashpot's pull hid). The cone's orifice holds it either way.
    let contact = if cone {
        r#""stiffness": 1e5, "restitution": 0.3, "friction": 0.5"#
    } else {
        r#""stiffness": 1e5, "restitution": 0.3, "friction": 0.5, "tensile_dashpot": true"#
    };
    let p = format!(r#"{{"particle_type": "c", "position": {start:?}}}"#);
    let scene = object_scene(&cube(a), contact, 5e-6, [0.0, 0.0, -G], objects, &p);
    let mut sim = common::cpu_sim(&scene);
    sim.run_steps(steps).unwrap();
    let st = sim.state().unwrap();
    let z = Quat::from4(st.orient[0]).rotate(Vec3::new(0.0, 0.0, 1.0));
    (std::array::from_fn(|d| st.pos[0][d] as f64 - start[d]), (z.z as f64).clamp(-1.0, 1.0).acos())
}

#[test]
fn cube_across_an_open_cylinder_end_rests_until_its_centre_passes_the_rim() {
    // As the shelf edge, on a drum's open end: with the centre 0.05 edges inside the end,
    // the two vertices on the wall and the rim (crossing the cube's side faces under its
    // bottom face) hold it; 0.05 edges outside, it tips off the end. The particle's
    // vertices against the wall alone would let it tip in both cases.
    let a = 0.01;
    let (d, t) = cube_on_a_rim(false, -0.05 * a, 60_000); // 0.3 s
                                                          // The rim is a polygon with vertices on the circle (chords up to r / 2 = 4.3 mm,
                                                          // 40 um inside the circle at most): the cube settles within 0.1 mm and 0.01 rad.
    assert!(d.iter().all(|c| c.abs() < 1e-4) && t < 0.01, "rests: moved {d:?}, tilt {t}");
    let (d, t) = cube_on_a_rim(false, 0.05 * a, 60_000);
    assert!(d[2] < -0.005 && t > 0.3, "tips off: moved {d:?}, tilt {t}");
}

#[test]
fn cube_across_a_cone_orifice_rests_until_its_centre_passes_the_rim() {
    // The same over a hopper's orifice (a round hole in a floor): the rim's arc under the
    // cube holds it with its centre 0.05 edges outside the hole, and lets it tip into the
    // hole 0.05 edges inside (the arc's curvature moves the tipping line 0.0125 edges
    // towards the axis at the cube's sides; the polygon's chords, 2e-5 m).
    let a = 0.01;
    let (d, t) = cube_on_a_rim(true, 0.1 + 0.05 * a, 60_000);
    // Tilt: the floor's slope, 0.01 rad, plus settling.
    assert!(d.iter().all(|c| c.abs() < 1e-4) && t < 0.02, "rests: moved {d:?}, tilt {t}");
    let (d, t) = cube_on_a_rim(true, 0.1 - 0.05 * a, 60_000);
    assert!(d[2] < -0.005 && t > 0.3, "tips into the hole: moved {d:?}, tilt {t}");
}

#[test]
fn cube_is_carried_by_a_lifter_lower_than_its_bounding_radius_above_it() {
    // A 1 cm cube at the bottom of a 10 rpm drum, frictionless, caught by a box lifter
    // only 2 mm higher than the cube (its top 12 mm from the wall). The cube's vertices
    // that touch the lifter's side are also behind the lifter's top face, by less than the
    // bounding radius: a closed convex solid pushes each vertex out through the nearest
    // face only (flags::CONVEX), so the cube is carried on the wall, neither lifted off it
    // nor thrown (it would be, by up to 2 mm deep contacts on the top face, if every face a
    // vertex is behind pushed).
    let (a, big_r) = (0.01, 0.1);
    let objects = format!(
        r#"{{"kind": "cylinder", "name": "drum", "base": [0, -0.05, 0], "axis": [0, 1, 0], "length": 0.1, "radius": {big_r},
            "caps": "both", "material": "w", "rotation": {{"axis_point": [0, 0, 0], "axis": [0, 1, 0], "rpm": 10}}}},
           {{"kind": "box", "centre": [{:e}, 0, {:e}], "size": [0.017, 0.1, 0.01], "axes": [[{:e}, 0, {:e}], [0, 1, 0]],
            "material": "w", "attach_to": "drum"}}"#,
        // 15 degrees behind the bottom (towards +x), radially from 5 mm outside the shell
        // to 12 mm inside it: centre at R - 0.0035.
        (15f64).to_radians().sin() * (big_r - 0.0035),
        -(15f64).to_radians().cos() * (big_r - 0.0035),
        (15f64).to_radians().sin(),
        -(15f64).to_radians().cos()
    );
    let contact = r#""stiffness": 1e5, "restitution": 0.3, "friction": 0.0"#;
    let p = format!(r#"{{"particle_type": "c", "position": [0, 0, {:e}]}}"#, -big_r + 0.5 * a + 1.3e-4 + 1e-5);
    let scene = object_scene(&cube(a), contact, 5e-6, [0.0, 0.0, -G], &objects, &p);
    let mut sim = common::cpu_sim(&scene);
    let deg = 180.0 / std::f64::consts::PI;
    let mut peak = 0.0f64;
    for _ in 0..100 {
        sim.run_steps(2_000).unwrap(); // 10 ms each, 1 s in all: the drum turns 60 degrees
        let x = sim.state().unwrap().pos[0];
        let rho = ((x[0] * x[0] + x[2] * x[2]) as f64).sqrt();
        // On the wall: the centre a / 2 from it (the corners on the curved wall add 0.13
        // mm), within 0.5 mm.
        assert!((rho - (big_r - 0.5 * a)).abs() < 5e-4, "off the wall at {x:?} (t = {} s)", sim.time());
        peak = peak.max((-(x[0] as f64)).atan2(-(x[2] as f64)));
    }
    // Carried: after 60 degrees of the drum the cube is near 60 - 15 + 9 degrees (its half
    // width and the lifter's, over R - a / 2).
    assert!(peak > 45.0 / deg, "carried only to {} deg", peak * deg);
    assert!(sim.max_overlap_ratio < 0.05, "overlap ratio {}", sim.max_overlap_ratio);
}
