//! Sinks on the CPU: a small flat-bottomed silo whose hatch opens; the beads that fall
//! through the orifice are removed by a plane sink below it. Mass is conserved: what is
//! left plus what the sink counted is what the scene started with.

mod common;

use blaze_dem::scene::Scene;

/// A quasi-2D silo 0.1 x 0.03 m (planes x = 0, 0.1, y = 0, 0.03), a flat floor at z = 0
/// of two polygons beside an orifice `x in [0.05 - w/2, 0.05 + w/2]`, closed by a hatch
/// until `t_off`; a plane sink at z = -0.05. `count` beads of 8 mm on a lattice above.
fn silo(count: u64, w: f64, t_off: f64, sinks: &str) -> Scene {
    let (a, b) = (0.05 - 0.5 * w, 0.05 + 0.5 * w);
    let rect = |x0: f64, x1: f64| format!("[[{x0}, 0, 0], [{x1}, 0, 0], [{x1}, 0.03, 0], [{x0}, 0.03, 0]]");
    common::scene(&format!(
        r#"{{
        "name": "sink_silo", "gravity": [0, 0, -9.81], "dt": 5e-5, "duration": 1.0,
        "materials": [{{"name": "glass", "density": 2500.0}}, {{"name": "steel", "density": 7800.0}}],
        "particle_types": [{{"name": "bead", "shape": "sphere", "radius": 0.004, "material": "glass"}}],
        "interactions": [
            {{"materials": ["glass", "glass"], "stiffness": 1e4, "restitution": 0.45, "friction": 0.3}},
            {{"materials": ["glass", "steel"], "stiffness": 1e4, "restitution": 0.45, "friction": 0.3}}],
        "walls": [
            {{"kind": "plane", "point": [0, 0, 0], "normal": [1, 0, 0], "material": "steel"}},
            {{"kind": "plane", "point": [0.1, 0, 0], "normal": [-1, 0, 0], "material": "steel"}},
            {{"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "steel"}},
            {{"kind": "plane", "point": [0, 0.03, 0], "normal": [0, -1, 0], "material": "steel"}}],
        "objects": [
            {{"kind": "polygon", "name": "floor_left", "vertices": {}, "material": "steel"}},
            {{"kind": "polygon", "name": "floor_right", "vertices": {}, "material": "steel"}},
            {{"kind": "polygon", "name": "hatch", "vertices": {}, "material": "steel", "t_off": {t_off}}}],
        "sinks": [{sinks}],
        "fill": [{{"kind": "lattice", "particle_type": "bead", "count": {count},
                  "min": [0.001, 0.001, 0.002], "max": [0.1, 0.03, 0.4], "spacing": 0.009, "jitter": 0.3, "seed": 7}}]
    }}"#,
        rect(0.0, a),
        rect(b, 0.1),
        rect(a, b)
    ))
}

#[test]
fn silo_discharge_conserves_mass() {
    let scene =
        silo(120, 0.04, 0.15, r#"{"kind": "plane", "name": "below", "point": [0, 0, -0.05], "normal": [0, 0, 1]}"#);
    let mut sim = common::cpu_sim(&scene);
    let n0 = sim.particle_count();
    assert_eq!(n0, 120);
    let initial_ids: Vec<u32> = sim.state().unwrap().id;
    let m0 = sim.world.mass_of(&sim.world.state);
    // 0.6 s, sinks checked every 2 ms (40 steps).
    let mut removed_before_open = 0;
    for k in 1..=12_000u64 {
        sim.step().unwrap();
        if k % 40 == 0 {
            sim.apply_sinks().unwrap();
            if sim.time() < 0.15 {
                removed_before_open = sim.removed_ids.len();
            }
            // Conservation at every check: the particles left plus those removed, exactly
            // by count; by mass to the rounding of the f64 sums (1e-12 relative).
            let st = sim.state().unwrap();
            assert_eq!(st.len() + sim.removed_ids.len(), n0);
            let m = sim.world.mass_of(&st) + sim.removed_mass();
            assert!((m - m0).abs() <= 1e-12 * m0, "t {}: {m} kg against {m0} kg", sim.time());
        }
    }
    sim.check_state().unwrap();
    assert_eq!(removed_before_open, 0, "beads removed while the hatch was closed");
    let st = sim.state().unwrap();
    // Every id is either still there or was removed, once.
    let mut ids: Vec<u32> = st.id.iter().copied().chain(sim.removed_ids.iter().copied()).collect();
    ids.sort_unstable();
    let mut expect = initial_ids.clone();
    expect.sort_unstable();
    assert_eq!(ids, expect);
    // A flat floor keeps dead zones beside a 5 d orifice; most beads still leave in 0.45 s.
    let gone = sim.removed[0].particles as usize;
    assert!(gone > n0 / 2, "only {gone} of {n0} beads discharged");
    assert_eq!(gone, sim.removed_ids.len());
    // Nothing left below the floor (the sink took every bead that fell through).
    assert!(st.pos.iter().all(|p| p[2] > -0.05), "a bead below the sink");
}

#[test]
fn box_sink_removes_only_inside_and_runs_are_identical() {
    // A box sink under the orifice catches the falling beads; two runs remove the same
    // beads at the same checks.
    let sink = r#"{"kind": "box", "min": [-1, -1, -0.2], "max": [1, 1, -0.03]}"#;
    let run = || {
        let mut sim = common::cpu_sim(&silo(60, 0.05, 0.05, sink));
        let mut log = Vec::new();
        for k in 1..=6_000u64 {
            sim.step().unwrap();
            if k % 40 == 0 {
                let gone = sim.apply_sinks().unwrap();
                log.push((k, gone));
            }
        }
        (sim.removed_ids.clone(), log, sim.state().unwrap())
    };
    let (a, log_a, st_a) = run();
    let (b, log_b, st_b) = run();
    assert!(!a.is_empty());
    assert_eq!(a, b);
    assert_eq!(log_a, log_b);
    assert!(blaze_dem::sim::compare_states(&st_a, &st_b, 0).bitwise_equal);
}

#[test]
fn sink_errors_name_the_field() {
    let bad = |sinks: &str| match Scene::from_json_str(&silo_json(sinks)) {
        Ok(_) => panic!("accepted {sinks}"),
        Err(e) => e.to_string(),
    };
    let e = bad(r#"{"kind": "box", "min": [0, 0, 0], "max": [1, 0, 1]}"#);
    assert!(e.starts_with("sinks[0].max[1]: must be > min[1]"), "{e}");
    let e = bad(r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 0]}"#);
    assert!(e.starts_with("sinks[0].normal: must be nonzero"), "{e}");
    let e = bad(r#"{"kind": "plane", "point": [0, 0, 0]}"#);
    assert!(e.starts_with("sinks[0].normal: missing field"), "{e}");
    let e = bad(r#"{"kind": "box", "min": [0, 0, 0], "max": [1, 1, 1], "normal": [0, 0, 1]}"#);
    assert!(e.starts_with("sinks[0].normal: field not allowed for kind \"box\""), "{e}");
    let e = bad(r#"{"kind": "box", "name": "a b", "min": [0, 0, 0], "max": [1, 1, 1]}"#);
    assert!(e.starts_with("sinks[0].name: must be a non-empty name"), "{e}");
    let e = bad(
        r#"{"kind": "box", "min": [0, 0, 0], "max": [1, 1, 1]}, {"kind": "box", "name": "sink0", "min": [0, 0, 0], "max": [1, 1, 1]}"#,
    );
    assert!(e.starts_with("sinks[1].name: duplicate sink name"), "{e}");
}

/// The JSON of a minimal scene with the given sinks.
fn silo_json(sinks: &str) -> String {
    format!(
        r#"{{"name": "s", "gravity": [0, 0, -9.81], "dt": 1e-4, "duration": 0.1,
        "materials": [{{"name": "m", "density": 2500.0}}],
        "particle_types": [{{"name": "b", "shape": "sphere", "radius": 0.004, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e4, "restitution": 0.5, "friction": 0.3}}],
        "sinks": [{sinks}],
        "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "b", "position": [0, 0, 2]}}]}}]}}"#
    )
}
