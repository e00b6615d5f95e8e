//! The broad phase finds exactly the pairs a brute-force O(N^2) search finds.

mod common;

use blaze_dem::kernels::math::Real;
use blaze_dem::World;

fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Random non-overlapping polydisperse spheres (radius ratio 4) in a non-cubic box.
fn random_scene(seed: u64, n: usize, skin: f64) -> (String, Vec<([f64; 3], f64)>) {
    moving_scene(seed, n, skin, [0.0; 3], 0.0)
}

/// As [`random_scene`], each sphere moving at `drift` plus a random velocity of up to
/// `spread` (m/s) per axis.
fn moving_scene(seed: u64, n: usize, skin: f64, drift: [f64; 3], spread: f64) -> (String, Vec<([f64; 3], f64)>) {
    let radii = [0.001, 0.002, 0.003, 0.004];
    let size = [0.08, 0.05, 0.12];
    let mut st = seed;
    let mut placed: Vec<([f64; 3], f64)> = Vec::new();
    let mut parts = Vec::new();
    while placed.len() < n {
        let t = (splitmix(&mut st) * 4.0) as usize % 4;
        let r = radii[t];
        let x = [0, 1, 2].map(|d| r + splitmix(&mut st) * (size[d] - 2.0 * r));
        if placed.iter().all(|(y, ry)| (0..3).map(|d| (x[d] - y[d]).powi(2)).sum::<f64>() >= (r + ry).powi(2)) {
            placed.push((x, r));
            let v = drift.map(|c| c + spread * (2.0 * splitmix(&mut st) - 1.0));
            parts.push(format!(
                r#"{{"particle_type": "t{t}", "position": [{}, {}, {}], "velocity": [{}, {}, {}]}}"#,
                x[0], x[1], x[2], v[0], v[1], v[2]
            ));
        }
    }
    let types: Vec<String> = (0..4)
        .map(|t| format!(r#"{{"name": "t{t}", "shape": "sphere", "radius": {}, "material": "m"}}"#, radii[t]))
        .collect();
    let json = format!(
        r#"{{"name": "bp", "gravity": [0, 0, 0], "dt": 1e-5, "duration": 1e-3, "neighbor_skin": {skin},
        "materials": [{{"name": "m", "density": 2500}}],
        "particle_types": [{}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e3, "restitution": 0.5, "friction": 0.3}}],
        "walls": [],
        "fill": [{{"kind": "explicit", "particles": [{}]}}]}}"#,
        types.join(","),
        parts.join(",")
    );
    (json, placed)
}

#[test]
fn neighbour_lists_match_brute_force() {
    for (seed, n, skin) in [(1u64, 300usize, 0.0005), (2, 1200, 0.001), (3, 2000, 0.0002)] {
        let (json, placed) = random_scene(seed, n, skin);
        let mut sim = common::cpu_sim(&common::scene(&json));
        let p = *sim.params();
        let mut got = common::cpu_backend(&mut sim).neighbour_pairs(&p);
        got.sort_unstable();
        // The kernels compare in f32; recompute the same test in f32 for the reference.
        let mut want = Vec::new();
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                let (xi, ri) = placed[i];
                let (xj, rj) = placed[j];
                let d: [f32; 3] = [0, 1, 2].map(|k| xi[k] as f32 - xj[k] as f32);
                let cut = ri as f32 + rj as f32 + skin as f32;
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < cut * cut {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got.len(), want.len(), "seed {seed}: pair count");
        assert_eq!(got, want, "seed {seed}: pairs differ");
        assert!(!want.is_empty());
    }
}

/// Runs a dense cloud drifting at `drift` (m/s), each sphere also at a random velocity of
/// up to `spread` per axis, checking after every step that the contacts the force stage
/// counts equal a brute-force count of touching pairs: the lists, rebuilt only when
/// `status::rebuild_due` says so, never miss one. Returns the rebuilds, and how many the
/// classic test (some particle moved half the skin) would need at least, from the
/// slowest drift.
fn lists_keep_every_touching_pair(drift: [f64; 3], spread: f64) -> (u64, f64) {
    let (n, skin, dt) = (1200, 0.0005, 1e-5);
    let (json, _) = moving_scene(4, n, skin, drift, spread);
    let mut sim = common::cpu_sim(&common::scene(&json));
    let steps = 1500;
    let mut touching_seen = 0;
    for _ in 0..steps {
        sim.run_steps(1).unwrap();
        let s = sim.state().unwrap();
        let mut touching = 0;
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                let (a, b) = (s.pos[i], s.pos[j]);
                // The kernels' test, in their precision.
                let d2: Real = (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum();
                let r = a[3] + b[3];
                touching += (d2 < r * r) as u64;
            }
        }
        assert_eq!(World::contacts(&s), touching, "step {}: contacts found against touching pairs", sim.step);
        touching_seen += touching;
    }
    assert!(touching_seen > 100, "the cloud must collide: {touching_seen} contacts seen");
    let slowest_drift = (0..3).map(|k| (drift[k].abs() - spread).max(0.0).powi(2)).sum::<f64>().sqrt();
    (sim.rebuilds, steps as f64 * slowest_drift * dt / (0.5 * skin))
}

/// Spheres that move together keep their lists: a cloud drifting at 1.2 m/s, its spheres
/// colliding at up to 0.35 m/s relative, misses no contact and rebuilds far less often
/// than the classic test would (every 24 steps at least: no sphere drifts slower than
/// 1.03 m/s, and 0.25 mm / (1.03 m/s * 1e-5 s) = 24).
#[test]
fn a_drifting_cloud_keeps_its_lists_longer_and_every_contact() {
    let (rebuilds, classic) = lists_keep_every_touching_pair([1.0, 0.4, -0.5], 0.1);
    assert!((rebuilds as f64) < 0.75 * classic, "{rebuilds} rebuilds, the classic test needs {classic:.0}");
}

/// Spheres colliding at up to 2 m/s relative, with no drift: pairs close in faster than
/// any sphere moves, so the skin is used up by relative motion before any sphere has moved
/// a skin, and only the displacement box's diagonal keeps the lists whole (without it,
/// this test finds contacts missing).
#[test]
fn fast_relative_motion_rebuilds_in_time() {
    lists_keep_every_touching_pair([0.0; 3], 0.6);
}
