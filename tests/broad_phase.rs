//! The broad phase finds exactly the pairs a brute-force O(N^2) search finds.

mod common;


fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Random non-overlapping polydisperse spheres (radius ratio 4) in a non-cubic box.
fn random_scene(seed: u64, n: usize, skin: f64) -> (String, Vec<([f64; 3], f64)>) {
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
            parts.push(format!(r#"{{"particle_type": "t{t}", "position": [{}, {}, {}]}}"#, x[0], x[1], x[2]));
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
