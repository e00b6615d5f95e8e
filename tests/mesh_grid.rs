//! The mesh broad phase (docs/OBJECTS.md#mesh-broad-phase) against the full loop: a
//! particle that tests only the triangles and edge rows listed for its grid cell gets
//! bitwise the same trajectory as one that tests every triangle of the mesh (a grid of one
//! cell), for spheres and cubes, in a rotating tessellated drum and on a translating bumpy
//! floor. Meshes are generated here and written as binary STL with `stl_io`.

mod common;

use std::f64::consts::PI;
use std::path::PathBuf;

use blaze_dem::scene::Scene;
use blaze_dem::sim::{compare_states, Simulation};
use blaze_dem::world::HostState;
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};

type Tri = [[f64; 3]; 3];

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn normal(t: &Tri) -> [f64; 3] {
    let (u, v) = (sub(t[1], t[0]), sub(t[2], t[0]));
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

/// `t` wound so that its front faces `dir` (a direction or, with `towards`, a point).
fn facing(t: Tri, dir: [f64; 3], towards: bool) -> Tri {
    let d = if towards { sub(dir, t[0]) } else { dir };
    let n = normal(&t);
    if n[0] * d[0] + n[1] * d[1] + n[2] * d[2] >= 0.0 {
        t
    } else {
        [t[0], t[2], t[1]]
    }
}

/// Writes `tris` as a binary STL file in the temporary directory.
fn write_stl(name: &str, tris: &[Tri]) -> PathBuf {
    let mesh: Vec<stl_io::Triangle> = tris
        .iter()
        .map(|t| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0; 3]),
            vertices: t.map(|c| stl_io::Vertex::new(c.map(|x| x as f32))),
        })
        .collect();
    let path = std::env::temp_dir().join(format!("blaze-{}-{name}.stl", std::process::id()));
    let mut f = std::fs::File::create(&path).unwrap();
    stl_io::write_stl(&mut f, mesh.iter()).unwrap();
    path
}

/// A closed drum of radius `r` from y = 0 to y = `len`, `around` facets round and `along`
/// rings long, with fan end caps, all facing inwards.
pub fn drum_mesh(r: f64, len: f64, around: usize, along: usize) -> Vec<Tri> {
    let inside = [0.0, 0.5 * len, 0.0];
    let p = |k: usize, y: f64| {
        let a = 2.0 * PI * k as f64 / around as f64;
        [r * a.cos(), y, r * a.sin()]
    };
    let mut t = Vec::new();
    for j in 0..along {
        let (y0, y1) = (len * j as f64 / along as f64, len * (j + 1) as f64 / along as f64);
        for k in 0..around {
            t.push(facing([p(k, y0), p(k + 1, y0), p(k + 1, y1)], inside, true));
            t.push(facing([p(k, y0), p(k + 1, y1), p(k, y1)], inside, true));
        }
    }
    for y in [0.0, len] {
        for k in 0..around {
            t.push(facing([[0.0, y, 0.0], p(k, y), p(k + 1, y)], inside, true));
        }
    }
    t
}

/// The height field z = `amp` sin(2 pi x / `wave`) sin(2 pi y / `wave`) over
/// [-`half`, `half`]^2, `n` x `n` squares of two triangles, front +z.
pub fn bumpy_floor(half: f64, n: usize, amp: f64, wave: f64) -> Vec<Tri> {
    let p = |i: usize, j: usize| {
        let (x, y) = (-half + 2.0 * half * i as f64 / n as f64, -half + 2.0 * half * j as f64 / n as f64);
        [x, y, amp * (2.0 * PI * x / wave).sin() * (2.0 * PI * y / wave).sin()]
    };
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            t.push(facing([p(i, j), p(i + 1, j), p(i + 1, j + 1)], [0.0, 0.0, 1.0], false));
            t.push(facing([p(i, j), p(i + 1, j + 1), p(i, j + 1)], [0.0, 0.0, 1.0], false));
        }
    }
    t
}

const SPHERE: &str = r#"{"name": "s", "shape": "sphere", "radius": 0.003, "material": "m"}"#;
/// A 5 mm cube (bounding radius 0.0025 sqrt(3)).
const CUBE: &str =
    r#"{"name": "c", "shape": "polyhedron", "polyhedron": "cube", "radius": 4.330127018922193e-3, "material": "m"}"#;

/// A scene with the particle types `types`, one mesh object (`mesh`: file and motion
/// fields) and the lattice `fills`, friction on, gravity -z.
fn mesh_scene(types: &str, mesh: &str, fills: &str) -> Scene {
    let contact = r#""stiffness": 1e4, "restitution": 0.5, "friction": 0.4"#;
    common::scene(&format!(
        r#"{{
        "name": "mesh_grid", "gravity": [0, 0, -9.81], "dt": 1e-5, "duration": 1.0, "integrator": "velocity_verlet",
        "materials": [{{"name": "m", "density": 2500.0}}, {{"name": "w", "density": 7800.0}}],
        "particle_types": [{types}],
        "interactions": [{{"materials": ["m", "m"], {contact}}}, {{"materials": ["m", "w"], {contact}}}],
        "objects": [{{"kind": "mesh", "material": "w", {mesh}}}],
        "fill": [{fills}]
    }}"#
    ))
}

fn lattice(ptype: &str, count: usize, min: [f64; 3], max: [f64; 3], spacing: f64) -> String {
    format!(
        r#"{{"kind": "lattice", "particle_type": "{ptype}", "count": {count}, "min": {min:?}, "max": {max:?},
            "spacing": {spacing:e}, "jitter": 0.3, "seed": 7, "velocity": [0, 0, -0.5]}}"#
    )
}

/// Runs `steps` steps (with the full loop when `full`) and returns the state by id and the
/// largest force the particles put on the mesh, sampled every 100 steps.
fn run(scene: &Scene, steps: u64, full: bool) -> (HostState, f64) {
    let mut world = World::from_scene(scene, &WorldOptions { allow_large_dt: true }).expect("world");
    if full {
        world.set_mesh_grid_cells(1).unwrap();
    }
    let mut sim = Simulation::new(world, Backend::open(DeviceChoice::Cpu).expect("cpu")).expect("simulation");
    sim.record_object_loads = true;
    let mut load = 0.0f64;
    for _ in 0..steps / 100 {
        sim.run_steps(100).unwrap();
        let f = sim.object_loads().unwrap()[0].force;
        load = load.max((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
    }
    (sim.state().unwrap().sorted_by_id(), load)
}

fn digest(s: &HostState) -> u64 {
    let mut h = 0xcbf29ce484222325u64;
    let mut eat = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x100000001b3);
    };
    for k in 0..s.len() {
        for v in [s.pos[k], s.vel[k], s.omega[k], s.orient[k]] {
            for c in v {
                eat(c.to_bits() as u64);
            }
        }
    }
    h
}

/// The three cases: (name, scene, steps, mesh file to remove). `tag` keeps the files of
/// tests running at once apart.
fn cases(tag: &str) -> Vec<(&'static str, Scene, u64, PathBuf)> {
    let drum = write_stl(&format!("{tag}-drum"), &drum_mesh(0.06, 0.04, 96, 8));
    let floor = write_stl(&format!("{tag}-floor"), &bumpy_floor(0.05, 40, 0.001, 0.02));
    let turning = |f: &PathBuf| {
        format!(
            r#""file": {:?}, "rotation": {{"axis_point": [0, 0, 0], "axis": [0, 1, 0], "rpm": 60}}"#,
            f.to_str().unwrap()
        )
    };
    let sliding = format!(r#""file": {:?}, "two_sided": true, "velocity": [0.05, 0, 0]"#, floor.to_str().unwrap());
    vec![
        (
            "spheres in a turning drum",
            mesh_scene(
                SPHERE,
                &turning(&drum),
                &lattice("s", 60, [-0.025, 0.002, -0.05], [0.025, 0.038, -0.03], 0.0075),
            ),
            3000,
            drum.clone(),
        ),
        (
            "cubes in a turning drum",
            mesh_scene(
                CUBE,
                &turning(&drum),
                &lattice("c", 24, [-0.025, 0.002, -0.05], [0.025, 0.038, -0.025], 0.0095),
            ),
            1500,
            drum,
        ),
        (
            "spheres and cubes on a sliding two-sided floor",
            mesh_scene(
                &format!("{SPHERE}, {CUBE}"),
                &sliding,
                &format!(
                    "{}, {}",
                    lattice("s", 32, [-0.03, -0.03, 0.002], [0.0, 0.03, 0.012], 0.0075),
                    lattice("c", 18, [0.0, -0.03, 0.003], [0.03, 0.03, 0.014], 0.0095)
                ),
            ),
            1500,
            floor,
        ),
    ]
}

#[test]
fn broad_phase_gives_the_bits_of_the_full_loop() {
    let cases = cases("bits");
    for (name, scene, steps, _) in &cases {
        let (name, steps) = (*name, *steps);
        let t = std::time::Instant::now();
        let (grid, load) = run(scene, steps, false);
        let t_grid = t.elapsed().as_secs_f64();
        let (full, load_full) = run(scene, steps, true);
        println!(
            "{name}: digest {:016x}, largest mesh load {load:.4e} N; {t_grid:.2} s with the grid, {:.2} s with the full loop",
            digest(&grid),
            t.elapsed().as_secs_f64() - t_grid
        );
        // The mesh carried the particles (not a test of nothing) ...
        assert!(load > 0.1, "{name}: largest mesh load {load} N");
        // ... and the grid changed no bit.
        let c = compare_states(&grid, &full, steps);
        assert!(c.bitwise_equal, "{name}: {c:?}");
        assert_eq!(load.to_bits(), load_full.to_bits(), "{name}");
    }
    for (_, _, _, file) in &cases {
        let _ = std::fs::remove_file(file);
    }
}

/// Time per step of 1024 spheres on a bumpy floor of 10,082 triangles, with the grid and
/// with the full loop (docs/OBJECTS.md#mesh-broad-phase has the numbers). Ignored by default
/// (the full loop takes a while); run with
/// `cargo test --release --test mesh_grid -- --ignored --nocapture`.
#[test]
#[ignore]
fn speed_up_on_a_ten_thousand_triangle_mesh() {
    let floor = write_stl("grid-speed", &bumpy_floor(0.12, 71, 0.0005, 0.02));
    let mesh = format!(r#""file": {:?}"#, floor.to_str().unwrap());
    // One layer on the bumps (centres 3.2 mm up, the tops 0.5 mm high: those over a top
    // touch it), moving down onto them.
    let fill = r#"{"kind": "lattice", "particle_type": "s", "count": 1024, "min": [-0.12, -0.12, 0.0002],
        "max": [0.12, 0.12, 0.0064], "spacing": 0.0075, "jitter": 0.0, "velocity": [0, 0, -0.1]}"#;
    let scene = mesh_scene(SPHERE, &mesh, fill);
    let time = |full: bool, steps: u64| {
        let t = std::time::Instant::now();
        let mut world = World::from_scene(&scene, &WorldOptions { allow_large_dt: true }).expect("world");
        if full {
            world.set_mesh_grid_cells(1).unwrap();
        }
        let row = world.objects.rows[0];
        println!(
            "world (mesh of {} triangles and {} edge rows) built in {:.2} s",
            row.count,
            row.edges,
            t.elapsed().as_secs_f64()
        );
        let (dims, bytes) = (row.grid_dims, 4 * world.objects.cells.len());
        let mut sim = Simulation::new(world, Backend::open(DeviceChoice::Cpu).expect("cpu")).expect("simulation");
        sim.stage_timing = false;
        let t = std::time::Instant::now();
        sim.run_steps(steps).unwrap();
        let per_step = t.elapsed().as_secs_f64() / steps as f64;
        sim.record_object_loads = true;
        sim.run_steps(1).unwrap();
        let load = sim.object_loads().unwrap()[0].force[2];
        println!(
            "{}: {:.3} ms per step ({steps} steps; grid {dims:?}, table {:.2} MB; mesh load {load:.3} N)",
            if full { "full loop" } else { "grid" },
            1e3 * per_step,
            bytes as f64 / 1e6
        );
        (per_step, sim.state().unwrap().sorted_by_id())
    };
    let steps = 200;
    let (t_grid, s_grid) = time(false, steps);
    let (t_full, s_full) = time(true, steps);
    let _ = std::fs::remove_file(&floor);
    println!("speed-up {:.1}x", t_full / t_grid);
    assert!(compare_states(&s_grid, &s_full, steps + 1).bitwise_equal);
    assert!(t_full > 5.0 * t_grid, "grid {t_grid} s, full loop {t_full} s per step");
}

/// The three cases on the CPU and the GPU: the grid lookup and lists run in the same
/// kernels on both, so the backends agree as on scenes without meshes (bit for bit, after
/// 500 steps).
#[test]
#[ignore = "needs a GPU: scripts/gpu-check.sh runs it"]
fn cpu_and_gpu_agree_on_the_mesh_cases() {
    let cases = cases("parity");
    for (name, scene, _, _) in &cases {
        let gpu = common::gpu();
        let world = World::from_scene(scene, &WorldOptions { allow_large_dt: true }).expect("world");
        let cpu = blaze_dem::open_backend(DeviceChoice::Cpu).unwrap();
        let c = blaze_dem::sim::compare_backends(&world, cpu, gpu, 500).unwrap();
        eprintln!("{name}: CPU/GPU after 500 steps: {c:?}");
        assert!(c.bitwise_equal, "{name}: {c:?}");
    }
    for (_, _, _, file) in &cases {
        let _ = std::fs::remove_file(file);
    }
}
