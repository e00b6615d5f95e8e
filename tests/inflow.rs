//! The particle count changing during a run, on the CPU: the random packing fill, sources
//! that pour particles in at a rate, and the bookkeeping with sinks (initial + inserted =
//! in the domain + removed, exactly by id).

mod common;

use blaze_dem::scene::Scene;
use blaze_dem::sim::Simulation;
use blaze_dem::world::HostState;

const R: f64 = 0.004;

/// A scene of 8 mm glass beads (and 1 cm cubes) in `walls`, JSON fields spliced in.
fn scene_json(walls: &str, fill: &str, sources: &str, sinks: &str, extra: &str) -> String {
    format!(
        r#"{{
        "name": "inflow", "gravity": [0, 0, -9.81], "dt": 5e-5, "duration": 0.2, "monitor_interval": 0.005 {extra},
        "materials": [{{"name": "glass", "density": 2500.0}}, {{"name": "steel", "density": 7800.0}}],
        "particle_types": [
            {{"name": "bead", "shape": "sphere", "radius": {R}, "material": "glass"}},
            {{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": 0.005, "material": "glass"}}],
        "interactions": [
            {{"materials": ["glass", "glass"], "stiffness": 1e4, "restitution": 0.45, "friction": 0.3}},
            {{"materials": ["glass", "steel"], "stiffness": 1e4, "restitution": 0.45, "friction": 0.3}}],
        "walls": [{walls}],
        "sinks": [{sinks}],
        "sources": [{sources}],
        "fill": [{fill}]
    }}"#
    )
}

const BOX: &str = r#"{"kind": "box", "min": [0, 0, 0], "max": [0.1, 0.1, 0.3], "material": "steel"}"#;
/// Side walls only: what falls leaves through the bottom.
const SIDES: &str = r#"{"kind": "plane", "point": [0, 0, 0], "normal": [1, 0, 0], "material": "steel"},
    {"kind": "plane", "point": [0.1, 0, 0], "normal": [-1, 0, 0], "material": "steel"},
    {"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "steel"},
    {"kind": "plane", "point": [0, 0.1, 0], "normal": [0, -1, 0], "material": "steel"}"#;

fn err(json: &str) -> String {
    match Scene::from_json_str(json) {
        Ok(_) => panic!("accepted a bad scene"),
        Err(e) => e.to_string(),
    }
}

/// Every pair of spheres (centre, radius) apart: `|x_a - x_b| >= r_a + r_b` (less `tol`).
fn assert_apart(pts: &[([f64; 3], f64)], tol: f64) {
    assert_new_apart(pts, pts.len(), tol);
}

/// The last `new` spheres apart from every other (the others may touch: they move).
fn assert_new_apart(pts: &[([f64; 3], f64)], new: usize, tol: f64) {
    for (a, (xa, ra)) in pts.iter().enumerate().skip(pts.len() - new) {
        for (xb, rb) in &pts[..a] {
            let d = (0..3).map(|k| (xa[k] - xb[k]).powi(2)).sum::<f64>().sqrt();
            assert!(d >= ra + rb - tol, "spheres at {xa:?} and {xb:?} overlap: {d} < {}", ra + rb);
        }
    }
}

fn spheres(st: &HostState) -> Vec<([f64; 3], f64)> {
    st.pos.iter().map(|p| ([p[0] as f64, p[1] as f64, p[2] as f64], p[3] as f64)).collect()
}

#[test]
fn random_fill_has_no_overlaps_and_is_reproducible() {
    // A lattice at the bottom, a random fill over it and into it, in a box.
    let fill = |seed: u64| {
        format!(
            r#"{{"kind": "lattice", "particle_type": "bead", "count": 100, "min": [0, 0, 0], "max": [0.1, 0.1, 0.05], "spacing": 0.0095, "jitter": 0}},
               {{"kind": "random", "particle_type": "bead", "count": 1500, "min": [0, 0, 0.02], "max": [0.1, 0.1, 0.22],
                 "seed": {seed}, "velocity": [0, 0, -0.5]}}"#
        )
    };
    let build = |seed: u64| common::scene(&scene_json(BOX, &fill(seed), "", "", "")).build_particles().unwrap();
    let a = build(3);
    assert_eq!(a.len(), 1600);
    let pts: Vec<([f64; 3], f64)> = a.iter().map(|p| (p.position, R)).collect();
    assert_apart(&pts, 0.0);
    for p in &a[100..] {
        assert!(
            (0..3).all(|k| p.position[k] >= [0.0, 0.0, 0.02][k] + R && p.position[k] <= [0.1, 0.1, 0.22][k] - R),
            "{p:?}"
        );
        assert_eq!(p.velocity, [0.0, 0.0, -0.5]);
    }
    // Bit for bit from the seed; another seed, other places.
    let bits = |v: &[blaze_dem::scene::ParticleInit]| -> Vec<u64> {
        v.iter().flat_map(|p| p.position.map(f64::to_bits)).collect()
    };
    assert_eq!(bits(&a), bits(&build(3)));
    assert_ne!(bits(&a[100..]), bits(&build(4)[100..]));

    // Polyhedra by their bounding spheres, turned at random.
    let cubes = r#"{"kind": "random", "particle_type": "cube", "count": 300, "min": [0, 0, 0], "max": [0.1, 0.1, 0.15], "seed": 9, "random_orientation": true}"#;
    let c = common::scene(&scene_json(BOX, cubes, "", "", "")).build_particles().unwrap();
    assert_apart(&c.iter().map(|p| (p.position, 0.005)).collect::<Vec<_>>(), 0.0);
    assert!(c.iter().all(|p| (p.orientation.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12));
    assert!(c.iter().filter(|p| p.orientation == [1.0, 0.0, 0.0, 0.0]).count() == 0);
}

#[test]
fn fill_and_source_errors_name_the_field() {
    let random = |count: u64, min: &str, max: &str, more: &str| {
        scene_json(
            BOX,
            &format!(
                r#"{{"kind": "random", "particle_type": "bead", "count": {count}, "min": {min}, "max": {max} {more}}}"#
            ),
            "",
            "",
            "",
        )
    };
    // Beyond what random packing can reach: refused at once.
    let e = err(&random(5000, "[0, 0, 0]", "[0.1, 0.1, 0.1]", ""));
    assert!(e.starts_with("fill[0].count: 5000 bounding spheres") && e.contains("random packing jams"), "{e}");
    // Below that limit but jammed (a monolayer jams at 55% of its area): a bounded search
    // that says how many it placed.
    let e = err(&random(113, "[0, 0, 0.1]", "[0.1, 0.1, 0.108]", ""));
    assert!(e.starts_with("fill[0].count: placed ") && e.contains(" of 113 particles"), "{e}");
    let e = err(&random(10, "[0, 0, 0]", "[0.1, 0.1, 0.1]", r#", "spacing": 0.01"#));
    assert!(e.starts_with("fill[0].spacing: field not allowed for kind \"random\""), "{e}");
    let e = err(&random(10, "[0, 0, 0]", "[0.1, 0.1, 0.005]", ""));
    assert!(e.starts_with("fill[0].max[2]: the region must be at least 2 * radius"), "{e}");
    let e = err(&random(10, "[0, 0, 0]", "[0.1, 0.1, 0.1]", r#", "random_orientation": true"#));
    assert!(e.starts_with("fill[0].random_orientation: applies to polyhedra only"), "{e}");
    let e = err(&random(0, "[0, 0, 0]", "[0.1, 0.1, 0.1]", ""));
    assert!(e.starts_with("fill[0].count: must be >= 1"), "{e}");
    // A random fill that would reach out of the walls.
    let e = err(&random(10, "[0, 0, 0.25]", "[0.1, 0.1, 0.4]", ""));
    assert!(e.starts_with("fill[0]: random particle ") && e.contains("walls[0]"), "{e}");

    let source = |fields: &str| scene_json(BOX, "", &format!("{{{fields}}}"), "", "");
    let ok = r#""particle_type": "bead", "min": [0.01, 0.01, 0.2], "max": [0.09, 0.09, 0.28]"#;
    let e = err(&source(&format!(r#"{ok}, "rate": 0"#)));
    assert!(e.starts_with("sources[0].rate: must be > 0, got 0"), "{e}");
    let e = err(&source(&format!(r#"{ok}, "rate": -5"#)));
    assert!(e.starts_with("sources[0].rate: must be > 0"), "{e}");
    let e = err(&source(r#""particle_type": "bead", "rate": 10, "min": [0.01, 0.01, 0.2], "max": [0.09, 0.09, 0.35]"#));
    assert!(e.starts_with("sources[0]: the region") && e.contains("is outside walls[0]"), "{e}");
    let e =
        err(&source(r#""particle_type": "bead", "rate": 10, "min": [0.01, 0.01, 0.2], "max": [0.09, 0.015, 0.28]"#));
    assert!(e.starts_with("sources[0].max[1]: the region must be at least 2 * radius"), "{e}");
    let e = err(&source(&format!(r#"{ok}, "rate": 10, "t_start": 0.1, "t_end": 0.05"#)));
    assert!(e.starts_with("sources[0].t_end: must be > t_start = 0.1 s"), "{e}");
    let e = err(&source(&format!(r#"{ok}, "rate": 10, "t_start": 0.5"#)));
    assert!(e.starts_with("sources[0].t_start: must be < duration"), "{e}");
    let e = err(&source(&format!(r#"{ok}, "rate": 10, "count": 0"#)));
    assert!(e.starts_with("sources[0].count: must be >= 1"), "{e}");
    let e =
        err(&source(r#""particle_type": "grain", "rate": 10, "min": [0.01, 0.01, 0.2], "max": [0.09, 0.09, 0.28]"#));
    assert!(
        e.starts_with("sources[0].particle_type: unknown particle type \"grain\", allowed values: \"bead\", \"cube\""),
        "{e}"
    );
    let e = err(&source(&format!(r#"{ok}, "rate": 10, "colour": 1"#)));
    assert!(e.starts_with("sources[0].colour: unknown field"), "{e}");
    let e = err(&source(r#""particle_type": "bead", "min": [0.01, 0.01, 0.2], "max": [0.09, 0.09, 0.28]"#));
    assert!(e.starts_with("sources[0]: missing field `rate`"), "{e}");
    let e = err(&source(&format!(r#"{ok}, "rate": 1e12"#)));
    assert!(e.starts_with("sources[0].rate: the fills and sources would make"), "{e}");
    let e = err(&source(&format!(r#"{ok}, "rate": 10, "name": "a b""#)));
    assert!(e.starts_with("sources[0].name: must be a non-empty name"), "{e}");
    // An empty start needs a source.
    let e = err(&scene_json(BOX, "", "", "", ""));
    assert!(e.starts_with("fill: total particle count must be > 0"), "{e}");
}

/// Steps to `until`, applying the sinks and then the sources at every check (every
/// `monitor_every` steps), calling `at_check` after each.
fn run_checks(sim: &mut Simulation, until: u64, mut at_check: impl FnMut(&mut Simulation, usize, usize)) {
    let every = sim.world.monitor_every;
    while sim.step < until {
        sim.step().unwrap();
        if sim.step.is_multiple_of(every) {
            let gone = sim.apply_sinks().unwrap();
            let came = sim.apply_sources().unwrap();
            at_check(sim, gone, came);
        }
    }
    sim.check_state().unwrap();
}

#[test]
fn source_inserts_the_scheduled_count_at_the_checks() {
    // An empty box; 2000 beads/s from 10 ms to 60 ms: 100 beads, 10 per 5 ms check.
    let src = r#"{"name": "hopper", "particle_type": "bead", "rate": 2000, "min": [0.01, 0.01, 0.2], "max": [0.09, 0.09, 0.28],
                  "t_start": 0.01, "t_end": 0.06, "velocity": [0, 0, -0.5], "seed": 5}"#;
    let scene = common::scene(&scene_json(BOX, "", src, "", ""));
    let mut sim = common::cpu_sim(&scene);
    assert_eq!(sim.particle_count(), 0);
    assert_eq!(sim.world.monitor_every, 100);
    let lo = [0.01 + R, 0.01 + R, 0.2 + R];
    let hi = [0.09 - R, 0.09 - R, 0.28 - R];
    let mut log = Vec::new();
    run_checks(&mut sim, 2000, |sim, _, came| {
        let t = sim.step as f64 * 5e-5;
        // 10 per check from the one after 10 ms.
        let expect = (sim.step.min(1200).saturating_sub(200) / 100) * 10;
        assert_eq!(sim.inserted[0].inserted, expect, "t {t}");
        assert_eq!(sim.inserted[0].pending, 0);
        assert_eq!(sim.particle_count() as u64, expect);
        let st = sim.state().unwrap();
        // Ids 0, 1, 2, ... in insertion order; the new ones in the region, none overlapping.
        assert_eq!(st.id, (0..expect as u32).collect::<Vec<_>>());
        for p in &st.pos[st.len() - came..] {
            assert!((0..3).all(|k| p[k] as f64 >= lo[k] - 1e-6 && p[k] as f64 <= hi[k] + 1e-6), "{p:?}");
        }
        assert_new_apart(&spheres(&st), came, 1e-6);
        log.push((sim.step, came));
    });
    // Nothing before 10 ms (nor at it), 10 per check up to 60 ms, nothing after.
    let at = |step: u64| log.iter().find(|l| l.0 == step).unwrap().1;
    assert_eq!((at(100), at(200), at(300), at(1200), at(1300)), (0, 0, 10, 10, 0));
    assert_eq!(sim.inserted_count(), 100);
    assert_eq!(sim.next_id, 100);
    assert!((sim.inserted_mass() - 100.0 * sim.world.type_mass[0]).abs() < 1e-15);
    // The beads are falling or have landed, all inside the box.
    let st = sim.state().unwrap();
    assert!(st.pos.iter().all(|p| p[2] > 0.0 && p[2] < 0.3));
}

#[test]
fn inserted_plus_initial_is_left_plus_removed_by_id() {
    // 100 beads start falling; a source above adds 2000/s for 0.1 s; a plane sink below
    // takes what falls out. Checked at every check, exactly by id and to the f64 rounding
    // by mass.
    let fill = r#"{"kind": "random", "particle_type": "bead", "count": 100, "min": [0, 0, 0.08], "max": [0.1, 0.1, 0.16], "seed": 1}"#;
    let src = r#"{"particle_type": "bead", "rate": 2000, "min": [0, 0, 0.2], "max": [0.1, 0.1, 0.28], "t_end": 0.1}"#;
    let sink = r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}"#;
    let scene = common::scene(&scene_json(SIDES, fill, src, sink, ""));
    let mut sim = common::cpu_sim(&scene);
    let n0 = sim.particle_count() as u32;
    assert_eq!(n0, 100);
    let m0 = sim.world.mass_of(&sim.world.state);
    let mut both = false;
    run_checks(&mut sim, 5000, |sim, gone, came| {
        let st = sim.state().unwrap();
        let mut ids: Vec<u32> = st.id.iter().chain(&sim.removed_ids).copied().collect();
        ids.sort_unstable();
        assert_eq!(ids, (0..sim.next_id).collect::<Vec<_>>(), "t {}", sim.time());
        assert_eq!(sim.next_id as u64, n0 as u64 + sim.inserted_count());
        let m = sim.world.mass_of(&st) + sim.removed_mass();
        let expect = m0 + sim.inserted_mass();
        assert!((m - expect).abs() <= 1e-12 * expect, "t {}: {m} kg against {expect} kg", sim.time());
        both |= gone > 0 && sim.inserted_count() > 0 && came == 0;
    });
    assert_eq!(sim.inserted_count(), 200);
    assert!(sim.removed[0].particles > 100, "only {} removed", sim.removed[0].particles);
    assert!(both);
}

#[test]
fn a_full_region_carries_the_rest_over_and_the_summary_reports_it() {
    // A 2 cm region holds a handful of beads: 5000/s for 20 ms cannot all go in at once.
    let src = r#"{"name": "spout", "particle_type": "bead", "rate": 5000, "min": [0.04, 0.04, 0.2], "max": [0.06, 0.06, 0.22],
                  "t_end": 0.02, "velocity": [0, 0, -2]}"#;
    let json = scene_json(BOX, "", src, "", ", \"output_interval\": 0.01");
    let scene = common::scene(&json);
    let mut sim = common::cpu_sim(&scene);
    let mut first = None;
    run_checks(&mut sim, 4000, |sim, _, came| {
        if first.is_none() {
            first = Some(sim.inserted[0]);
        }
        // Ids are in insertion order: the newest are last.
        assert_new_apart(&spheres(&sim.state().unwrap()), came, 1e-6);
    });
    let first = first.unwrap();
    assert!(first.inserted > 0 && first.inserted < 25 && first.pending == 25 - first.inserted, "{first:?}");
    // The beads leave the region at 2 m/s: the backlog drains after t_end.
    assert_eq!(sim.inserted[0].inserted, 100, "{:?}", sim.inserted[0]);
    assert_eq!(sim.inserted[0].pending, 0);

    // `blaze run` for 30 ms: the summary names the shortfall.
    let dir = std::env::temp_dir().join(format!("blaze-inflow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("spout.json");
    std::fs::write(&path, &json).unwrap();
    let opts = blaze_dem::run::RunOptions {
        out: dir.join("out"),
        steps: Some(600),
        device: blaze_dem::DeviceChoice::Cpu,
        allow_large_dt: true,
        progress: false,
        force: true,
        snapshots: false,
        render_every: None,
        checkpoint_every: None,
        stop: None,
    };
    let s = blaze_dem::run::run_scene(&path, &opts).unwrap();
    let f = s.process.inflow.as_ref().unwrap();
    assert_eq!(f.sources[0].name, "spout");
    assert_eq!(f.sources[0].scheduled, 100);
    assert!(f.shortfall_particles > 0 && f.shortfall_particles == 100 - f.inserted_particles, "{f:?}");
    assert_eq!(s.particles, 0);
    assert_eq!(s.particles_final as u64, f.inserted_particles);
    let text = std::fs::read_to_string(dir.join("out/summary.json")).unwrap();
    assert!(text.contains("\"shortfall_particles\""), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
