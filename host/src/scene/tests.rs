use super::fill::{Lattice, SplitMix64};
use super::*;
use serde_json::{json, Value};

fn base() -> Value {
    json!({
        "name": "test_box",
        "description": "unit test scene",
        "gravity": [0.0, 0.0, -9.81],
        "dt": 1e-4,
        "duration": 0.5,
        "output_interval": 0.05,
        "integrator": "velocity_verlet",
        "neighbor_skin": 0.0008,
        "materials": [{"name": "bead", "density": 1600.0}, {"name": "steel_wall", "density": 7800.0}],
        "particle_types": [{"name": "bead8", "shape": "sphere", "radius": 0.004, "material": "bead"}],
        "interactions": [
            {"materials": ["bead", "bead"], "stiffness": 5500.0, "restitution": 0.4, "friction": 0.4,
             "tangential_stiffness_ratio": 0.2857, "tangential_damping_ratio": 0.0},
            {"materials": ["steel_wall", "bead"], "contact_time": 1e-3, "restitution": 0.4, "friction": 0.4}
        ],
        "walls": [
            {"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 2], "material": "steel_wall"},
            {"kind": "box", "min": [0, 0, 0], "max": [0.12, 0.12, 0.3], "material": "steel_wall"}
        ],
        "fill": [
            {"kind": "lattice", "particle_type": "bead8", "count": 64, "min": [0.01, 0.01, 0.1],
             "max": [0.11, 0.11, 0.2], "spacing": 0.012, "jitter": 0.2, "seed": 1},
            {"kind": "explicit", "particles": [
                {"particle_type": "bead8", "position": [0.06, 0.06, 0.25], "velocity": [0, 0, -1]}]}
        ]
    })
}

fn load(v: &Value) -> Result<Scene, SceneError> {
    Scene::from_json_str(&v.to_string())
}

fn err(v: &Value) -> String {
    match load(v) {
        Ok(_) => panic!("expected an error for {v}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn good_scene_parses() {
    let s = load(&base()).unwrap();
    assert_eq!(s.name, "test_box");
    assert_eq!(s.integrator, Integrator::VelocityVerlet);
    assert_eq!(s.steps(), 5000);
    assert_eq!(s.material_index("steel_wall"), Some(1));
    assert_eq!(s.type_material(0), 0);
    assert_eq!(s.interaction(1, 0).unwrap().contact_time, Some(1e-3));
    assert_eq!(s.interaction(0, 1), s.interaction(1, 0));
    assert_eq!(s.interaction(1, 1), None);
    // defaults
    let it = s.interaction(0, 1).unwrap();
    assert_eq!(it.stiffness_ratio(), 2.0 / 7.0);
    assert_eq!(it.damping_ratio(), 0.0);
    assert!(!it.tensile_dashpot);
    let planes = s.planes();
    assert_eq!(planes.len(), 7);
    assert_eq!(planes[0].normal, [0.0, 0.0, 1.0]);
    assert_eq!(planes[0].material, 1);
    assert!(planes[1..].iter().all(|p| p.wall_index == 1));
    let ps = s.build_particles().unwrap();
    assert_eq!(ps.len(), 65);
    assert_eq!(ps[64].velocity, [0.0, 0.0, -1.0]);
    assert_eq!(s.particle_count(), 65);
}

#[test]
fn defaults_apply() {
    let mut v = base();
    let o = v.as_object_mut().unwrap();
    for k in ["description", "output_interval", "integrator", "neighbor_skin", "walls"] {
        o.remove(k);
    }
    v["fill"][0] = json!({"kind": "lattice", "particle_type": "bead8", "count": 8,
                          "min": [0, 0, 0], "max": [1, 1, 1]});
    let s = load(&v).unwrap();
    assert_eq!(s.integrator, Integrator::SymplecticEuler);
    assert_eq!(s.output_interval, None);
    assert_eq!(s.output_interval_or_default(), 0.01);
    assert!(s.walls.is_empty());
    match &s.fill[0] {
        Fill::Lattice { spacing, jitter, seed, velocity, .. } => {
            assert_eq!((*spacing, *jitter, *seed, *velocity), (None, 0.1, 0, [0.0; 3]));
        }
        _ => panic!(),
    }
    let ps = s.build_particles().unwrap();
    assert!((ps[1].position[0] - ps[0].position[0] - 2.2 * 0.004).abs() < 2.0 * 0.1 * 0.0004 + 1e-12);
}

#[test]
fn negative_radius_message_exact() {
    let mut v = base();
    v["particle_types"][0]["radius"] = json!(-0.004);
    let e = load(&v).unwrap_err();
    assert_eq!(e.to_string(), "particle_types[0].radius: must be > 0, got -0.004");
    assert_eq!(e.field_path(), "particle_types[0].radius");
}

#[test]
fn unknown_field_named_with_path() {
    let mut v = base();
    v["particle_types"][0]["colour"] = json!("red");
    let e = err(&v);
    assert!(e.starts_with("particle_types[0]"), "{e}");
    assert!(e.contains("unknown field `colour`"), "{e}");

    let mut v = base();
    v["gravty"] = json!([0, 0, 0]);
    let e = err(&v);
    assert!(e.contains("unknown field `gravty`"), "{e}");

    let mut v = base();
    v["fill"][1]["particles"][0]["spin"] = json!([0, 0, 0]);
    let e = err(&v);
    assert!(e.starts_with("fill[1].particles[0]"), "{e}");
    assert!(e.contains("`spin`"), "{e}");

    let mut v = base();
    v["walls"][0]["radius"] = json!(1.0);
    let e = err(&v);
    assert!(e.starts_with("walls[0]") && e.contains("`radius`"), "{e}");
}

#[test]
fn wrong_type_and_fields_of_other_kind() {
    let mut v = base();
    v["fill"][1]["particles"][0]["position"][2] = json!("high");
    let e = err(&v);
    assert!(e.starts_with("fill[1].particles[0].position[2]: invalid type"), "{e}");

    let mut v = base();
    v["walls"][0]["min"] = json!([0, 0, 0]);
    assert_eq!(
        err(&v),
        "walls[0].min: field not allowed for kind \"plane\" (its fields: kind, point, normal, material)"
    );
    let mut v = base();
    v["walls"][1].as_object_mut().unwrap().remove("max");
    assert_eq!(err(&v), "walls[1].max: missing field, required for kind \"box\"");
    let mut v = base();
    v["fill"][1]["count"] = json!(3);
    assert!(err(&v).starts_with("fill[1].count: field not allowed for kind \"explicit\""));
    let mut v = base();
    v["walls"][0]["kind"] = json!("sphere");
    let e = err(&v);
    assert!(e.starts_with("walls[0].kind") && e.contains("`plane`") && e.contains("`box`"), "{e}");
}

#[test]
fn unknown_shape_lists_allowed() {
    let mut v = base();
    v["particle_types"][0]["shape"] = json!("cube");
    let e = err(&v);
    assert!(e.starts_with("particle_types[0].shape"), "{e}");
    assert!(e.contains("unknown variant `cube`, expected `sphere`"), "{e}");
    let mut v = base();
    v["integrator"] = json!("rk4");
    let e = err(&v);
    assert!(e.starts_with("integrator") && e.contains("`symplectic_euler`"), "{e}");
}

#[test]
fn unknown_references() {
    let mut v = base();
    v["particle_types"][0]["material"] = json!("glass");
    assert_eq!(
        err(&v),
        "particle_types[0].material: unknown material \"glass\", allowed values: \"bead\", \"steel_wall\""
    );
    let mut v = base();
    v["interactions"][1]["materials"][0] = json!("steel");
    assert!(err(&v).starts_with("interactions[1].materials[0]: unknown material \"steel\""));
    let mut v = base();
    v["walls"][1]["material"] = json!("x");
    assert!(err(&v).starts_with("walls[1].material: unknown material \"x\""));
    let mut v = base();
    v["fill"][0]["particle_type"] = json!("bead9");
    assert_eq!(err(&v), "fill[0].particle_type: unknown particle type \"bead9\", allowed values: \"bead8\"");
    let mut v = base();
    v["fill"][1]["particles"][0]["particle_type"] = json!("bead9");
    assert!(err(&v).starts_with("fill[1].particles[0].particle_type: unknown particle type"));
}

#[test]
fn stiffness_xor_contact_time() {
    let mut v = base();
    v["interactions"][1]["stiffness"] = json!(100.0);
    assert_eq!(err(&v), "interactions[1]: give exactly one of \"stiffness\" (N/m) and \"contact_time\" (s), got both");
    let mut v = base();
    v["interactions"][0].as_object_mut().unwrap().remove("stiffness");
    assert!(err(&v).starts_with("interactions[0]: give exactly one") && err(&v).ends_with("got neither"));
    let mut v = base();
    v["interactions"][1]["contact_time"] = json!(0.0);
    assert_eq!(err(&v), "interactions[1].contact_time: must be > 0, got 0");
}

#[test]
fn interaction_ranges() {
    let mut v = base();
    v["interactions"][0]["restitution"] = json!(1.5);
    assert_eq!(err(&v), "interactions[0].restitution: must be in [0.01, 1], got 1.5");
    v["interactions"][0]["restitution"] = json!(0.0);
    assert!(err(&v).starts_with("interactions[0].restitution: must be in [0.01, 1], got 0 (below 0.01"), "{}", err(&v));
    v["interactions"][0]["tensile_dashpot"] = json!(true);
    assert_eq!(err(&v), "interactions[0].restitution: must be in (0, 1], got 0");
    v["interactions"][0]["restitution"] = json!(0.005);
    load(&v).unwrap();
    v["interactions"][0]["tensile_dashpot"] = json!(false);
    v["interactions"][0]["restitution"] = json!(1.0);
    load(&v).unwrap();
    v["interactions"][0]["friction"] = json!(-0.1);
    assert_eq!(err(&v), "interactions[0].friction: must be >= 0, got -0.1");
    v["interactions"][0]["friction"] = json!(0.1);
    v["interactions"][0]["tangential_stiffness_ratio"] = json!(1.01);
    assert_eq!(err(&v), "interactions[0].tangential_stiffness_ratio: must be in [0, 1], got 1.01");
}

#[test]
fn duplicate_and_missing_pairs() {
    let mut v = base();
    v["interactions"][1]["materials"] = json!(["bead", "bead"]);
    assert_eq!(
        err(&v),
        "interactions[1].materials: duplicate pair [\"bead\", \"bead\"], already given by interactions[0]"
    );
    let mut v = base();
    v["interactions"].as_array_mut().unwrap().remove(1);
    assert_eq!(
        err(&v),
        "interactions: missing entry for materials [\"bead\", \"steel_wall\"], needed by particle_types[0] and walls[0]"
    );
    let mut v = base();
    v["interactions"].as_array_mut().unwrap().remove(0);
    assert!(err(&v).contains("[\"bead\", \"bead\"], needed by particle_types[0] and particle_types[0]"));
    let mut v = base();
    v["materials"][1]["name"] = json!("bead");
    assert_eq!(err(&v), "materials[1].name: duplicate name \"bead\", already used by materials[0]");
}

#[test]
fn lattice_overflow_names_count_and_capacity() {
    let mut v = base();
    v["fill"][0]["count"] = json!(1000);
    // x, y: (0.1 - 0.008) / 0.012 = 7.67 -> 8 points; z: same -> 8 x 8 x 8 = 512
    assert_eq!(
        err(&v),
        "fill[0].count: the region holds at most 512 particles (8 x 8 x 8 at spacing 0.012 m), got 1000"
    );
    v["fill"][0]["count"] = json!(512);
    assert_eq!(load(&v).unwrap().build_particles().unwrap().len(), 513);
}

#[test]
fn exact_fit_is_not_lost_to_rounding() {
    // 32 points at 0.012 with r = 0.004 need exactly 0.008 + 31 * 0.012 = 0.38
    assert_eq!(fill::axis_capacity(0.38, 0.004, 0.012), 32);
    assert_eq!(fill::axis_capacity(0.832 - 0.448, 0.004, 0.012), 32);
    assert_eq!(fill::axis_capacity(0.007, 0.004, 0.012), 0);
    assert_eq!(fill::axis_capacity(f64::NAN, 0.004, 0.012), 0);
    assert_eq!(fill::axis_capacity(1e300, 0.004, 1e-300), 1_000_000_000_001);
}

#[test]
fn splitmix_golden() {
    // reference values of SplitMix64 from state 0
    let mut g = SplitMix64::new(0);
    assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
    assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    assert_eq!(g.next_u64(), 0x06C4_5D18_8009_454F);
    let mut g = SplitMix64::new(12345);
    for n in 0..10 {
        assert_eq!(g.next_u64(), SplitMix64::at(12345, n));
    }
    assert_eq!(fill::symmetric_unit(0), -1.0);
    assert!(fill::symmetric_unit(u64::MAX) < 1.0);
}

fn lattice_scene(seed: u64, jitter: f64) -> Scene {
    let mut v = base();
    v["fill"] = json!([{"kind": "lattice", "particle_type": "bead8", "count": 216,
        "min": [0.0, 0.0, 0.0], "max": [0.1, 0.1, 0.1], "spacing": 0.0096, "jitter": jitter, "seed": seed}]);
    v["walls"] = json!([]);
    load(&v).unwrap()
}

#[test]
fn jitter_deterministic_and_non_overlapping() {
    let a = lattice_scene(7, 1.0).build_particles().unwrap();
    let b = lattice_scene(7, 1.0).build_particles().unwrap();
    let c = lattice_scene(8, 1.0).build_particles().unwrap();
    let bits = |ps: &[ParticleInit]| -> Vec<u64> { ps.iter().flat_map(|p| p.position.map(f64::to_bits)).collect() };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    let zero = lattice_scene(7, 0.0).build_particles().unwrap();
    assert_eq!(zero[0].position, [0.004, 0.004, 0.004]);
    assert_eq!(zero[1].position, [0.004 + 0.0096, 0.004, 0.004]); // x fastest
    assert_eq!(zero[10].position[1], 0.004 + 0.0096); // nx = 10
    let j = 1.0 * (0.0096 - 0.008) / 2.0;
    let mut moved = 0;
    for (p, q) in a.iter().zip(&zero) {
        for k in 0..3 {
            let d = (p.position[k] - q.position[k]).abs();
            assert!(d <= j * (1.0 + 1e-12));
            if d > 0.0 {
                moved += 1;
            }
        }
    }
    assert!(moved > 600);
    for i in 0..a.len() {
        for k in i + 1..a.len() {
            let d: f64 = (0..3).map(|m| (a[i].position[m] - a[k].position[m]).powi(2)).sum::<f64>().sqrt();
            assert!(d >= 2.0 * 0.004 - 1e-12, "overlap between {i} and {k}: {d}");
        }
    }
    // pinned bits of the first jittered coordinate: changes here break reproducibility
    let lat = Lattice::new([0.0; 3], [0.1; 3], 0.004, Some(0.0096), 1.0, 7);
    assert_eq!(lat.point(0)[0].to_bits(), a[0].position[0].to_bits());
    let expected = 0.004 + j * fill::symmetric_unit(SplitMix64::at(7, 0));
    assert_eq!(a[0].position[0].to_bits(), expected.to_bits());
}

#[test]
fn box_expands_to_six_unit_inward_planes() {
    let mut v = base();
    v["walls"] = json!([{"kind": "box", "min": [-1, 2, 0], "max": [3, 5, 0.5], "material": "steel_wall"}]);
    v["fill"] = json!([{"kind": "explicit", "particles": [{"particle_type": "bead8", "position": [1, 3, 0.25]}]}]);
    let s = load(&v).unwrap();
    let planes = s.planes();
    assert_eq!(planes.len(), 6);
    let centre = [1.0, 3.5, 0.25];
    let mut axes = [0; 3];
    for p in &planes {
        let len: f64 = p.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert_eq!(len, 1.0);
        let d: f64 = (0..3).map(|k| (centre[k] - p.point[k]) * p.normal[k]).sum();
        assert!(d > 0.0, "{p:?} does not point inward");
        let axis = p.normal.iter().position(|x| *x != 0.0).unwrap();
        axes[axis] += 1;
        assert_eq!((p.material, p.wall_index), (1, 0));
    }
    assert_eq!(axes, [2, 2, 2]);
}

#[test]
fn plane_normal_normalised_and_nonzero() {
    let mut v = base();
    v["walls"][0]["normal"] = json!([1e300, 0, 1e300]);
    let s = load(&v).unwrap();
    let n = s.planes()[0].normal;
    assert!((n[0] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15 && n[1] == 0.0);
    v["walls"][0]["normal"] = json!([0, 0, 0]);
    assert_eq!(err(&v), "walls[0].normal: must be nonzero, got [0, 0, 0]");
    let mut v = base();
    v["walls"][1]["max"] = json!([0.12, 0.0, 0.3]);
    assert_eq!(err(&v), "walls[1].max: must be > min on every axis, got max [0.12, 0, 0.3] with min [0, 0, 0]");
}

#[test]
fn particles_outside_walls_rejected() {
    let mut v = base();
    v["fill"][1]["particles"][0]["position"] = json!([0.06, 0.5, 0.05]);
    assert_eq!(
        err(&v),
        "fill[1].particles[0].position: centre [0.06, 0.5, 0.05] is outside walls[1] (box [0, 0, 0] .. [0.12, 0.12, 0.3])"
    );
    let mut v = base();
    v["walls"][0]["point"] = json!([0, 0, 0.15]);
    let e = err(&v);
    assert!(e.starts_with("fill[0]: lattice particle 0 (centre ["), "{e}");
    assert!(e.ends_with("is behind walls[0] (plane through [0, 0, 0.15] with inward normal [0, 0, 1])"), "{e}");
}

#[test]
fn size_ratio_and_limits() {
    let mut v = base();
    v["particle_types"] = json!([
        {"name": "small", "shape": "sphere", "radius": 0.001, "material": "bead"},
        {"name": "bead8", "shape": "sphere", "radius": 0.0041, "material": "bead"}]);
    let e = err(&v);
    assert!(
        e.starts_with(
            "particle_types[1].radius: size ratio largest / smallest radius = 0.0041 / 0.001 (particle_types[0]) = 4.1"
        ),
        "{e}"
    );
    assert!(e.ends_with(", must be <= 4"), "{e}");
    v["particle_types"][1]["radius"] = json!(0.004);
    load(&v).unwrap();

    let mut v = base();
    let types: Vec<Value> = (0..9)
        .map(|i| json!({"name": format!("t{i}"), "shape": "sphere", "radius": 0.004, "material": "bead"}))
        .collect();
    v["particle_types"] = Value::Array(types);
    assert_eq!(err(&v), "particle_types: at most 8 particle types are supported, got 9");

    let mut v = base();
    let walls: Vec<Value> = (0..6)
        .map(|_| json!({"kind": "box", "min": [0, 0, 0], "max": [0.12, 0.12, 0.3], "material": "steel_wall"}))
        .collect();
    v["walls"] = Value::Array(walls);
    assert_eq!(err(&v), "walls: at most 32 planes are supported after expansion (a box counts as 6), got 36");
}

#[test]
fn counts_and_empty_arrays() {
    let mut v = base();
    v["fill"][0]["count"] = json!(300_000_000u64);
    assert_eq!(err(&v), "fill[0].count: must be <= 200000000 (the particle limit), got 300000000");
    v["fill"][0]["count"] = json!(u64::MAX);
    assert!(err(&v).starts_with("fill[0].count: must be <="));
    v["fill"][0]["count"] = json!(0);
    assert_eq!(err(&v), "fill[0].count: must be >= 1, got 0");
    v["fill"][0]["count"] = json!(-1);
    assert!(err(&v).starts_with("fill[0].count: invalid value"));
    let mut v = base();
    v["fill"] = json!([]);
    assert_eq!(err(&v), "fill: total particle count must be > 0, got 0");
    v["fill"] = json!([{"kind": "explicit", "particles": []}]);
    assert_eq!(err(&v), "fill[0].particles: must not be empty");
    let mut v = base();
    v["materials"] = json!([]);
    assert_eq!(err(&v), "materials: must not be empty");
    let mut v = base();
    v["particle_types"] = json!([]);
    assert_eq!(err(&v), "particle_types: must not be empty");
    // the total over fills is capped as well
    let mut v = base();
    let big = json!({"kind": "lattice", "particle_type": "bead8", "count": 150_000_000u64,
                     "min": [0, 0, 0], "max": [100, 100, 100], "spacing": 0.008});
    v["fill"] = json!([big.clone(), big]);
    v["walls"] = json!([]);
    assert_eq!(err(&v), "fill: total particle count must be <= 200000000, got 300000000");
}

#[test]
fn non_finite_values_rejected_without_panic() {
    let mut s = load(&base()).unwrap();
    s.particle_types[0].radius = f64::NAN;
    assert_eq!(s.validate().unwrap_err().to_string(), "particle_types[0].radius: must be finite, got NaN");
    assert!(s.build_particles().is_err());
    let mut s = load(&base()).unwrap();
    s.gravity[2] = f64::NEG_INFINITY;
    assert_eq!(s.validate().unwrap_err().to_string(), "gravity[2]: must be finite, got -inf");
    let mut s = load(&base()).unwrap();
    if let Fill::Explicit { particles } = &mut s.fill[1] {
        particles[0].velocity[0] = f64::NAN;
    }
    assert_eq!(s.validate().unwrap_err().to_string(), "fill[1].particles[0].velocity[0]: must be finite, got NaN");
    let mut s = load(&base()).unwrap();
    s.dt = 1e-30;
    assert!(s.validate().unwrap_err().to_string().starts_with("duration: round(duration / dt) must be between 1 and"));
    let mut s = load(&base()).unwrap();
    s.dt = f64::NAN;
    assert_eq!(s.steps(), 0);
    assert_eq!(s.validate().unwrap_err().to_string(), "dt: must be finite, got NaN");
    let mut s = load(&base()).unwrap();
    s.output_interval = Some(-1.0);
    assert_eq!(s.validate().unwrap_err().to_string(), "output_interval: must be > 0, got -1");
    s.output_interval = None;
    s.neighbor_skin = Some(-1e-9);
    assert_eq!(s.validate().unwrap_err().to_string(), "neighbor_skin: must be >= 0, got -1e-9");
}

#[test]
fn garbage_never_panics() {
    let inputs = [
        "",
        "{",
        "[]",
        "null",
        "42",
        "{}",
        "\"x\"",
        "{\"name\": 1}",
        "{\"name\":\"a\",\"gravity\":[0,0],\"dt\":1,\"duration\":1}",
        "{\"name\":\"a\",\"gravity\":[0,0,1e999],\"dt\":1,\"duration\":1}",
        "{\"name\":\"a\",\"gravity\":[0,0,NaN],\"dt\":1,\"duration\":1}",
    ];
    for s in inputs {
        assert!(Scene::from_json_str(s).is_err(), "{s}");
    }
    let trailing = format!("{} x", base());
    let e = Scene::from_json_str(&trailing).unwrap_err().to_string();
    assert!(e.contains("trailing"), "{e}");
    let e = Scene::from_json_str("{\"name\":\"a\",\"gravity\":[0,0],\"dt\":1}").unwrap_err();
    assert!(e.to_string().starts_with("gravity: invalid length 2"), "{e}");
    let e = Scene::load(std::path::Path::new("/nonexistent/scene.json")).unwrap_err();
    assert!(e.to_string().starts_with("cannot read scene file /nonexistent/scene.json: "), "{e}");
}

#[test]
fn serialize_round_trips() {
    let s = load(&base()).unwrap();
    let text = serde_json::to_string_pretty(&s).unwrap();
    let t = Scene::from_json_str(&text).unwrap();
    assert_eq!(s, t);
}

#[test]
fn shipped_scenes_validate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    entries.sort();
    for path in entries {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        scene.validate().unwrap();
        let ps = scene.build_particles().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(ps.len() as u64, scene.particle_count());
        // A pour starts empty: its sources bring the particles.
        assert!(!ps.is_empty() || !scene.sources.is_empty());
        n += 1;
    }
    assert!(n >= 4, "expected the shipped scenes in {}", dir.display());
}

// --- physically meaningless scenes (issue 8): overlaps, walls, masses, extent

/// `base()` with its explicit fill replaced by `particles` (JSON list) and the box kept.
fn with_explicit(particles: Value) -> Value {
    let mut v = base();
    v["fill"][1]["particles"] = particles;
    v
}

#[test]
fn overlapping_particles_rejected_naming_both() {
    let v = with_explicit(json!([
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.25]},
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.257]}]));
    assert_eq!(
        err(&v),
        "fill[1].particles[1].position: centre [0.06, 0.06, 0.257] overlaps fill[1].particles[0] \
         (centre [0.06, 0.06, 0.25]) by 0.001 m = 25% of the smaller radius 0.004 m \
         (at most 1% is allowed at the start)"
    );
    // build_particles refuses it as well (it does not go through validate())
    let mut s = load(&base()).unwrap();
    if let Fill::Explicit { particles } = &mut s.fill[1] {
        let mut q = particles[0].clone();
        q.position[2] += 0.007;
        particles.push(q);
    }
    assert!(s
        .build_particles()
        .unwrap_err()
        .to_string()
        .starts_with("fill[1].particles[1].position: centre [0.06, 0.06, 0.257] overlaps fill[1].particles[0]"));
    // the tolerance: 1% of the smaller radius (0.04 mm here)
    let v = with_explicit(json!([
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.25]},
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.25796]}]));
    load(&v).unwrap(); // 0.5%
    let v = with_explicit(json!([
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.25]},
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.2579]}]));
    assert!(err(&v).contains("by 0.0001 m = 2.5% of the smaller radius"), "{}", err(&v));
    // touching spheres are fine, so is an exact-fit lattice (spacing = 2r, no jitter)
    let v = with_explicit(json!([
        {"particle_type": "bead8", "position": [0.06, 0.06, 0.25]},
        {"particle_type": "bead8", "position": [0.06, 0.068, 0.25]}]));
    load(&v).unwrap();
    let mut v = base();
    v["fill"][0]["spacing"] = json!(0.008);
    v["fill"][0]["jitter"] = json!(0.0);
    load(&v).unwrap();
}

#[test]
fn overlapping_fills_rejected_with_the_lowest_pair() {
    // the same lattice twice: fill[0] particle 0 sits exactly on fill[2] particle 0
    let mut v = base();
    let lattice = v["fill"][0].clone();
    v["fill"].as_array_mut().unwrap().push(lattice);
    let s = load(&base()).unwrap();
    let p0 = s.build_particles().unwrap()[0].position;
    assert_eq!(
        err(&v),
        format!(
            "fill[2]: lattice particle 0 (centre {c}) overlaps fill[0] lattice particle 0 \
             (centre {c}) by 0.008 m = 200% of the smaller radius 0.004 m \
             (at most 1% is allowed at the start)",
            c = fv3(p0)
        )
    );
    // an explicit particle dropped into a lattice, two sizes: the smaller radius counts
    let mut v = base();
    v["particle_types"] = json!([
        {"name": "bead8", "shape": "sphere", "radius": 0.004, "material": "bead"},
        {"name": "bead2", "shape": "sphere", "radius": 0.002, "material": "bead"}]);
    v["fill"][1]["particles"] = json!([{"particle_type": "bead2",
        "position": [p0[0] + 0.005, p0[1], p0[2]]}]);
    let e = err(&v);
    assert!(
        e.starts_with("fill[1].particles[0].position: centre [")
            && e.contains(&format!(
                "overlaps fill[0] lattice particle 0 (centre {}) by 0.001 m = 50% of the smaller radius 0.002 m",
                fv3(p0)
            )),
        "{e}"
    );
}

#[test]
fn overlap_check_is_linear() {
    // 200,000 spheres in two abutting lattice fills plus an explicit one, near them (a
    // compact grid: dense cell table) or 1 m away (a sparse grid: hashed cells). Measured
    // 0.05 s and 0.16 s in release on one core; the bound only catches an O(n^2) check.
    for (far, grid) in [([0.25, 0.25, 1.01], "dense"), ([-1.0, -1.0, -1.0], "hashed")] {
        let mut v = base();
        v["walls"] = json!([]);
        v["fill"] = json!([
            {"kind": "lattice", "particle_type": "bead8", "count": 100_000, "min": [0, 0, 0],
             "max": [0.5, 0.5, 0.5], "spacing": 0.0088, "jitter": 1.0, "seed": 3},
            {"kind": "lattice", "particle_type": "bead8", "count": 100_000, "min": [0, 0, 0.5],
             "max": [0.5, 0.5, 1.0], "spacing": 0.0088, "jitter": 1.0, "seed": 4},
            {"kind": "explicit", "particles": [{"particle_type": "bead8", "position": far}]}]);
        let t = std::time::Instant::now();
        let s = load(&v).unwrap();
        let t_load = t.elapsed().as_secs_f64();
        let ps = s.build_particles().unwrap();
        assert_eq!(ps.len(), 200_001);
        let t = std::time::Instant::now();
        s.check_overlaps(ps.len(), |k| (ps[k].position, ps[k].type_index), |k| ps[k].orientation).unwrap();
        let dt = t.elapsed().as_secs_f64();
        eprintln!("overlap check of 200,001 particles ({grid} grid): {dt:.3} s, whole load {t_load:.3} s");
        assert!(dt < 2.0, "overlap check took {dt} s");
    }
    // a pile of 20,000 particles on one spot is refused at once, not after n^2 tests
    let pile: Vec<Value> =
        (0..20_000).map(|_| json!({"particle_type": "bead8", "position": [0.06, 0.06, 0.25]})).collect();
    let v = with_explicit(Value::Array(pile));
    let t = std::time::Instant::now();
    assert!(err(&v).starts_with("fill[1].particles[1].position: centre [0.06, 0.06, 0.25] overlaps fill[1].particles[0] (centre [0.06, 0.06, 0.25]) by 0.008 m = 200%"));
    assert!(t.elapsed().as_secs_f64() < 2.0);
}

#[test]
fn particles_spread_too_far_rejected() {
    let mut v = with_explicit(json!([
        {"particle_type": "bead8", "position": [0.0, 0.0, 0.0]},
        {"particle_type": "bead8", "position": [1e11, 0.0, 0.0]}]));
    v["walls"] = json!([]);
    v["fill"].as_array_mut().unwrap().remove(0);
    assert_eq!(
        err(&v),
        "fill: the particles span 100000000000 m along x (fill[0].particles[0] at 0, \
         fill[0].particles[1] at 100000000000), more than 2^40 (1.1e12) times the largest \
         diameter 0.008 m; particles this far apart cannot be resolved in single precision"
    );
    v["fill"][0]["particles"][1]["position"][0] = json!(1e9);
    load(&v).unwrap();
}

#[test]
fn positions_outside_f32_rejected() {
    let mut v = with_explicit(json!([{"particle_type": "bead8", "position": [1e39, 0.06, 0.25]}]));
    v["walls"] = json!([]);
    assert_eq!(
        err(&v),
        "fill[1].particles[0].position: centre [1e39, 0.06, 0.25] is not representable: every \
         coordinate must be finite and within the single-precision range |x| <= 3.4028235e38 \
         the kernels compute in"
    );
    // a lattice whose region overflows f64 used to emit an infinite centre without walls
    let mut v = base();
    v["walls"] = json!([]);
    v["fill"] = json!([{"kind": "lattice", "particle_type": "bead8", "count": 8,
        "min": [-1.7e308, 0, 0], "max": [1.7e308, 1, 1], "spacing": 1e308, "jitter": 0.0}]);
    let e = err(&v);
    assert!(e.starts_with("fill[0]: lattice particle 0 (centre [-1.7e308, 0.004, 0.004]) is not representable"), "{e}");
    let mut s = load(&base()).unwrap();
    s.walls.clear();
    s.fill = vec![Fill::Lattice {
        particle_type: "bead8".into(),
        count: 8,
        min: [-1.7e308, 0.0, 0.0],
        max: [1.7e308, 1.0, 1.0],
        spacing: Some(1e308),
        jitter: 0.0,
        seed: 0,
        velocity: [0.0; 3],
        random_orientation: false,
    }];
    assert!(s.build_particles().is_err());
}

#[test]
fn particles_reaching_into_walls_rejected() {
    let v = with_explicit(json!([{"particle_type": "bead8", "position": [0.06, 0.06, 0.299]}]));
    assert_eq!(
        err(&v),
        "fill[1].particles[0].position: centre [0.06, 0.06, 0.299] reaches into walls[1] \
         (box [0, 0, 0] .. [0.12, 0.12, 0.3]) by 0.003 m = 75% of its radius 0.004 m \
         (at most 1% is allowed at the start)"
    );
    let mut v = base();
    v["fill"].as_array_mut().unwrap().remove(0);
    v["walls"][0]["point"] = json!([0, 0, 0.2475]);
    assert_eq!(
        err(&v),
        "fill[0].particles[0].position: centre [0.06, 0.06, 0.25] reaches into walls[0] \
         (plane through [0, 0, 0.2475] with inward normal [0, 0, 1]) by 0.0015 m = 37.5% of its \
         radius 0.004 m (at most 1% is allowed at the start)"
    );
    // touching the wall, or 0.5% into it, is fine
    for z in [0.296, 0.29602] {
        load(&with_explicit(json!([{"particle_type": "bead8", "position": [0.06, 0.06, z]}]))).unwrap();
    }
    // a lattice filling its box exactly (particles touching the walls)
    let mut v = base();
    v["fill"][0] = json!({"kind": "lattice", "particle_type": "bead8", "count": 100,
        "min": [0, 0, 0], "max": [0.12, 0.12, 0.2], "spacing": 0.008, "jitter": 0.0});
    load(&v).unwrap();
}

#[test]
fn unusable_masses_rejected_naming_the_type() {
    let mut v = base();
    v["materials"][0]["density"] = json!(1e-300);
    assert_eq!(
        err(&v),
        "particle_types[0]: type \"bead8\" has mass 2.681e-307 kg (radius 0.004 m, density 1e-300 \
         kg/m^3 of material \"bead\"); the mass and its inverse must lie within the single-precision \
         range 1.2e-38 to 3.4e38 the kernels compute in"
    );
    let mut v = base();
    v["particle_types"][0]["radius"] = json!(1e13);
    v["fill"] = json!([{"kind": "explicit", "particles": [{"particle_type": "bead8", "position": [0, 0, 0]}]}]);
    v["walls"] = json!([]);
    assert!(
        err(&v).starts_with("particle_types[0]: type \"bead8\" has mass 6.702e42 kg (radius 10000000000000 m"),
        "{}",
        err(&v)
    );
    let mut v = base();
    v["particle_types"][0]["radius"] = json!(1e-9);
    assert_eq!(
        err(&v),
        "particle_types[0]: type \"bead8\" has moment of inertia 2.681e-42 kg m^2 (2/5 m r^2 with \
         mass 6.702e-24 kg, radius 1e-9 m); it and its inverse must lie within the single-precision \
         range 1.2e-38 to 3.4e38 the kernels compute in"
    );
    // small but usable: a 10 micron sphere
    let mut v = base();
    v["particle_types"][0]["radius"] = json!(1e-5);
    v["fill"] =
        json!([{"kind": "explicit", "particles": [{"particle_type": "bead8", "position": [0.06, 0.06, 0.25]}]}]);
    load(&v).unwrap();
}

#[test]
fn empty_scene_rejected() {
    let mut v = base();
    v["fill"] = json!([]);
    assert_eq!(err(&v), "fill: total particle count must be > 0, got 0");
    v.as_object_mut().unwrap().remove("fill");
    assert!(err(&v).starts_with("missing field `fill`"), "{}", err(&v));
}

#[test]
fn overlap_check_matches_brute_force() {
    // random two-size spheres, compact (dense grid) and spread out (hashed cells): the
    // check must report exactly the lowest pair that the O(n^2) search finds
    let mut st = 99u64;
    let mut rnd = || {
        st = st.wrapping_add(0x9E37_79B9_7F4A_7C15);
        fill::symmetric_unit(SplitMix64::at(st, 0)) * 0.5 + 0.5
    };
    let radii: [f64; 2] = [0.004, 0.002];
    let mut hits = 0;
    for case in 0..60 {
        let n = 2 + (rnd() * 300.0) as usize;
        let size = if case % 3 == 0 { 1e4 } else { 0.05 + rnd() * 0.3 };
        let mut v = base();
        v["walls"] = json!([]);
        v["particle_types"] = json!([
            {"name": "bead8", "shape": "sphere", "radius": radii[0], "material": "bead"},
            {"name": "bead4", "shape": "sphere", "radius": radii[1], "material": "bead"}]);
        let mut ps = Vec::new();
        for _ in 0..n {
            let t = (rnd() * 2.0) as usize % 2;
            let x = [rnd() * size, rnd() * size, rnd() * 0.05];
            ps.push((x, t));
        }
        let list: Vec<Value> = ps
            .iter()
            .map(|(x, t)| {
                let name = ["bead8", "bead4"][*t];
                json!({"particle_type": name, "position": x})
            })
            .collect();
        v["fill"] = json!([{"kind": "explicit", "particles": list}]);
        let mut want = None;
        'outer: for a in 0..n {
            for b in a + 1..n {
                let (ra, rb) = (radii[ps[a].1], radii[ps[b].1]);
                let d2: f64 = (0..3).map(|m| (ps[a].0[m] - ps[b].0[m]).powi(2)).sum();
                let limit = ra + rb - MAX_INITIAL_OVERLAP * ra.min(rb);
                if d2 < limit * limit {
                    want = Some((a, b));
                    break 'outer;
                }
            }
        }
        match (load(&v), want) {
            (Ok(_), None) => {}
            (Err(e), Some((a, b))) => {
                hits += 1;
                let e = e.to_string();
                assert!(
                    e.starts_with(&format!("fill[0].particles[{b}].position: "))
                        && e.contains(&format!(" overlaps fill[0].particles[{a}] (centre")),
                    "case {case}: expected particles {a} and {b}: {e}"
                );
            }
            (got, want) => panic!("case {case}: got {got:?}, brute force {want:?}"),
        }
    }
    assert!(hits > 10 && hits < 55, "{hits} of 60 cases overlap: make the test discriminate");
}

/// The base scene with one object of each analytic kind.
fn with_objects() -> Value {
    let mut v = base();
    v["objects"] = json!([
        {"kind": "polygon", "vertices": [[0, 0, 0.05], [0.12, 0, 0.05], [0.12, 0.12, 0.05], [0, 0.12, 0.05]],
         "material": "steel_wall", "t_off": 0.5},
        {"kind": "cylinder", "base": [0.06, 0, 0.15], "axis": [0, 1, 0], "length": 0.12, "radius": 0.2,
         "caps": "both", "material": "steel_wall",
         "rotation": {"axis_point": [0.06, 0, 0.15], "axis": [0, 1, 0], "rpm": 30}},
        {"kind": "cone", "base": [0.06, 0.06, 0.3], "axis": [0, 0, -1], "length": 0.2, "radius_start": 0.3,
         "radius_end": 0.01, "material": "steel_wall", "velocity": [0, 0, 0.1], "t_on": 0.1}
    ]);
    v
}

#[test]
fn objects_parse_and_round_trip() {
    let s = load(&with_objects()).unwrap();
    assert_eq!(s.objects.len(), 3);
    assert_eq!(s.objects[1].rotation.unwrap().rpm, 30.0);
    assert!(matches!(s.objects[1].shape, ObjectShape::Cylinder { caps: Caps::Both, .. }));
    assert_eq!(s.objects[0].t_off, Some(0.5));
    assert_eq!(s.objects[2].t_on, 0.1);
    // Checkpoints store the scene as JSON and parse it back.
    let back = Scene::from_json_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
}

#[test]
fn object_errors_name_the_field() {
    let mut v = with_objects();
    v["objects"][0]["radius"] = json!(1.0);
    assert_eq!(
        err(&v),
        "objects[0].radius: field not allowed for kind \"polygon\" (its fields: kind, vertices, material, two_sided, \
         name, attach_to, rotation, velocity, t_on, t_off)"
    );
    let mut v = with_objects();
    v["objects"][1].as_object_mut().unwrap().remove("radius");
    assert_eq!(err(&v), "objects[1].radius: missing field, required for kind \"cylinder\"");
    let mut v = with_objects();
    v["objects"][1]["rotation"]["rmp"] = json!(3);
    assert!(err(&v).starts_with("objects[1].rotation.rmp: unknown field `rmp`"), "{}", err(&v));
    let mut v = with_objects();
    v["objects"][1]["radius"] = json!(-0.2);
    assert_eq!(err(&v), "objects[1].radius: must be finite and > 0, got -0.2");
    let mut v = with_objects();
    v["objects"][0]["t_off"] = json!(0.0);
    assert_eq!(err(&v), "objects[0].t_off: must be finite and > t_on = 0, got 0");
    let mut v = with_objects();
    v["objects"][2]["material"] = json!("rubber");
    assert!(err(&v).starts_with("objects[2].material: "), "{}", err(&v));
    // A notched square (not convex: the corner at vertex 2 turns the other way), a bow-tie
    // (no net area) and a bent polygon (not planar).
    let mut v = with_objects();
    v["objects"][0]["vertices"] =
        json!([[0, 0, 0.05], [0.12, 0, 0.05], [0.06, 0.03, 0.05], [0.12, 0.12, 0.05], [0, 0.12, 0.05]]);
    assert!(err(&v).starts_with("objects[0].vertices[2]: the polygon turns the other way"), "{}", err(&v));
    let mut v = with_objects();
    v["objects"][0]["vertices"] = json!([[0, 0, 0.05], [0.12, 0.12, 0.05], [0.12, 0, 0.05], [0, 0.12, 0.05]]);
    assert!(err(&v).starts_with("objects[0].vertices: the vertices enclose no area"), "{}", err(&v));
    let mut v = with_objects();
    v["objects"][0]["vertices"][2][2] = json!(0.06);
    assert!(err(&v).contains("off the polygon's plane"), "{}", err(&v));
    let mut v = with_objects();
    v["objects"][1]["rotation"]["axis"] = json!([0, 0, 0]);
    assert_eq!(err(&v), "objects[1].rotation.axis: must be nonzero, got [0, 0, 0]");
}

/// `with_objects` plus a box and a prism attached to the cylinder (default name "object1").
fn with_attached() -> Value {
    let mut v = with_objects();
    let objects = v["objects"].as_array_mut().unwrap();
    objects.push(json!({"kind": "box", "name": "lifter", "centre": [0.06, 0.06, -0.03], "size": [0.02, 0.12, 0.02],
                        "material": "steel_wall", "attach_to": "object1"}));
    objects.push(json!({"kind": "prism", "vertices": [[0, 0, 0], [0.02, 0, 0], [0, 0, 0.02]], "extrude": [0, 0.1, 0],
                        "material": "steel_wall", "attach_to": "lifter"}));
    v
}

#[test]
fn attached_objects_move_as_their_target() {
    let s = load(&with_attached()).unwrap();
    assert!(matches!(s.objects[3].shape, ObjectShape::Box { axes: None, .. }));
    assert_eq!(s.objects[4].attach_to.as_deref(), Some("lifter"));
    // Their own fields stay empty; the motion is the cylinder's, through the chain.
    assert!(s.objects[4].rotation.is_none());
    let drum = object_motion(&s.objects, 1);
    assert_eq!(drum.rotation.unwrap().rpm, 30.0);
    assert_eq!(object_motion(&s.objects, 3), drum);
    assert_eq!(object_motion(&s.objects, 4), drum);
    // Round trip (checkpoints): an attached object is written without motion fields.
    let text = serde_json::to_string(&s).unwrap();
    assert_eq!(Scene::from_json_str(&text).unwrap(), s);
}

#[test]
fn attachment_and_solid_errors_name_the_field() {
    let mut v = with_attached();
    v["objects"][3]["attach_to"] = json!("drum");
    assert_eq!(
        err(&v),
        "objects[3].attach_to: no object is named \"drum\" (the other objects: \"object0\", \"object1\", \"object2\", \"object4\")"
    );
    let mut v = with_attached();
    v["objects"][3]["attach_to"] = json!("lifter");
    assert!(err(&v).starts_with("objects[3].attach_to: attachments form a cycle (lifter -> lifter)"), "{}", err(&v));
    let mut v = with_attached();
    v["objects"][3]["attach_to"] = json!("object4");
    assert!(
        err(&v).starts_with("objects[3].attach_to: attachments form a cycle (lifter -> object4 -> lifter)"),
        "{}",
        err(&v)
    );
    // Own motion next to attach_to: named, with what is allowed instead.
    let mut v = with_attached();
    v["objects"][3]["velocity"] = json!([0, 0, 0]);
    assert!(
        err(&v).starts_with("objects[3].velocity: not allowed together with attach_to (\"object1\")"),
        "{}",
        err(&v)
    );
    assert!(err(&v).contains("give the motion on \"object1\", or remove attach_to"), "{}", err(&v));
    let mut v = with_attached();
    v["objects"][4]["rotation"] = json!({"axis_point": [0, 0, 0], "axis": [0, 1, 0], "rpm": 3});
    assert!(err(&v).starts_with("objects[4].rotation: not allowed together with attach_to"), "{}", err(&v));
    // The same for a scene built in code.
    let mut s = load(&with_attached()).unwrap();
    s.objects[3].t_on = 0.2;
    assert!(s.validate().unwrap_err().to_string().starts_with("objects[3].t_on: not allowed together with attach_to"));
    // Solids.
    let mut v = with_attached();
    v["objects"][3]["axes"] = json!([[1, 0, 0], [1, 1, 0]]);
    assert!(err(&v).starts_with("objects[3].axes[1]: must be perpendicular to axes[0]"), "{}", err(&v));
    let mut v = with_attached();
    v["objects"][3]["size"][1] = json!(0);
    assert_eq!(err(&v), "objects[3].size[1]: must be finite and > 0, got 0");
    let mut v = with_attached();
    v["objects"][4]["extrude"] = json!([0.1, 0, 0.1]);
    assert!(err(&v).starts_with("objects[4].extrude: [0.1, 0, 0.1] lies in the plane of the vertices"), "{}", err(&v));
    let mut v = with_attached();
    v["objects"][4]["two_sided"] = json!(true);
    assert!(err(&v).starts_with("objects[4].two_sided: field not allowed for kind \"prism\""), "{}", err(&v));
}

#[test]
fn hertz_mindlin_refuses_the_ratios_it_would_ignore() {
    let mut v = base();
    for m in v["materials"].as_array_mut().unwrap() {
        m["youngs_modulus"] = json!(1e8);
        m["poisson_ratio"] = json!(0.3);
    }
    for it in v["interactions"].as_array_mut().unwrap() {
        let o = it.as_object_mut().unwrap();
        o.remove("stiffness");
        o.remove("contact_time");
        o.remove("tangential_stiffness_ratio");
        o.remove("tangential_damping_ratio");
        o.insert("model".into(), json!("hertz_mindlin"));
    }
    load(&v).unwrap();
    for field in ["tangential_stiffness_ratio", "tangential_damping_ratio"] {
        let mut w = v.clone();
        w["interactions"][1][field] = json!(0.5);
        let e = err(&w);
        assert!(
            e.starts_with(&format!("interactions[1].{field}: model \"hertz_mindlin\" takes"))
                && e.contains("remove it"),
            "{e}"
        );
    }
    // The plastic limit only with the raw force.
    v["interactions"][0]["restitution"] = json!(0.0);
    assert!(err(&v).starts_with("interactions[0].restitution: must be in [0.01, 1], got 0"));
    v["interactions"][0]["tensile_dashpot"] = json!(true);
    load(&v).unwrap();
}

#[test]
fn loader_says_what_it_changed_or_what_will_not_work() {
    // A floor wound clockwise seen from above faces down: particles above it are behind.
    let mut v = with_objects();
    let floor = json!([[0, 0, 0.05], [0.12, 0, 0.05], [0.12, 0.12, 0.05], [0, 0.12, 0.05]]);
    v["objects"][0]["vertices"] = floor.clone();
    let s = load(&v).unwrap();
    let above = [[0.06, 0.06, 0.1], [0.03, 0.09, 0.2]];
    assert!(s.polygon_notes(&above).is_empty());
    let mut v = with_objects();
    let mut cw = floor.as_array().unwrap().clone();
    cw.reverse();
    v["objects"][0]["vertices"] = json!(cw);
    let s = load(&v).unwrap();
    let notes = s.polygon_notes(&above);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("objects[0]: 2 particles starting over this one-sided polygon are behind it"),
        "{}",
        notes[0]
    );
    // Two-sided, or nobody over it: nothing to say.
    assert!(s.polygon_notes(&[[0.5, 0.5, 0.1]]).is_empty());
    v["objects"][0]["two_sided"] = json!(true);
    assert!(load(&v).unwrap().polygon_notes(&above).is_empty());
    // A polyhedron listed with a point inside its hull: the hull is used, and said.
    let mut v = base();
    v["particle_types"][0] = json!({"name": "bead8", "shape": "polyhedron", "radius": 0.004, "material": "bead",
        "polyhedron": {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.1, 0.1, 0.1]]}});
    let notes = load(&v).unwrap().shape_notes();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("particle_types[0].polyhedron.vertices[4]: 1 of the 5 listed points is not a corner"),
        "{}",
        notes[0]
    );
    // A list too long for any hull the GPU takes is refused before the hull is built.
    let max = super::body::MAX_LISTED_POINTS;
    let many: Vec<Value> = (0..=max).map(|i| json!([i, i * i, i * i * i])).collect();
    v["particle_types"][0]["polyhedron"] = json!({"vertices": many});
    assert!(
        err(&v).starts_with(&format!(
            "particle_types[0].polyhedron.vertices: {} points listed; list at most {max}",
            max + 1
        )),
        "{}",
        err(&v)
    );
}
