//! Beverloo's law for a flat-bottomed silo: W = C rho_b sqrt(g) (D - k d)^(5/2). A small
//! 3D silo (0.1 x 0.1 m, 2,000 beads of 8 mm) discharges through square orifices of
//! 4, 5 and 6 bead diameters; C and k are fitted from W^(2/5), which is linear in D.
//! Ignored by default (about a minute of CPU per orifice on 2 cores):
//! `cargo test --release --test beverloo -- --ignored --nocapture`.

mod common;

use blaze_dem::process::fit_line;

const W: f64 = 0.1;
const D_BEAD: f64 = 0.008;
const RHO: f64 = 2500.0;
const N: u64 = 2000;

/// The silo with a square orifice of side `side` centred in its floor (z = 0).
fn silo(side: f64) -> blaze_dem::scene::Scene {
    let (a, b) = (0.5 * (W - side), 0.5 * (W + side));
    let rect = |x0: f64, x1: f64, y0: f64, y1: f64| format!("[[{x0}, {y0}, 0], [{x1}, {y0}, 0], [{x1}, {y1}, 0], [{x0}, {y1}, 0]]");
    let poly = |v: String, extra: &str| format!(r#"{{"kind": "polygon", "vertices": {v}, "material": "steel"{extra}}}"#);
    let objects = [
        poly(rect(0.0, a, 0.0, W), ""),
        poly(rect(b, W, 0.0, W), ""),
        poly(rect(a, b, 0.0, a), ""),
        poly(rect(a, b, b, W), ""),
        poly(rect(a, b, a, b), r#", "t_off": 0.35"#),
    ]
    .join(", ");
    common::scene(&format!(
        r#"{{
        "name": "beverloo", "gravity": [0, 0, -9.81], "dt": 4e-5, "duration": 2.0,
        "materials": [{{"name": "glass", "density": {RHO}}}, {{"name": "steel", "density": 7800.0}}],
        "particle_types": [{{"name": "bead", "shape": "sphere", "radius": {}, "material": "glass"}}],
        "interactions": [
            {{"materials": ["glass", "glass"], "stiffness": 2e4, "restitution": 0.45, "friction": 0.3}},
            {{"materials": ["glass", "steel"], "stiffness": 2e4, "restitution": 0.45, "friction": 0.3}}],
        "walls": [
            {{"kind": "plane", "point": [0, 0, 0], "normal": [1, 0, 0], "material": "steel"}},
            {{"kind": "plane", "point": [{W}, 0, 0], "normal": [-1, 0, 0], "material": "steel"}},
            {{"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "steel"}},
            {{"kind": "plane", "point": [0, {W}, 0], "normal": [0, -1, 0], "material": "steel"}}],
        "objects": [{objects}],
        "sinks": [{{"kind": "plane", "point": [0, 0, -0.05], "normal": [0, 0, 1]}}],
        "fill": [{{"kind": "lattice", "particle_type": "bead", "count": {N},
                  "min": [0.001, 0.001, 0.002], "max": [{W}, {W}, 1.0], "spacing": 0.0088, "jitter": 0.3, "seed": 3}}]
    }}"#,
        0.5 * D_BEAD
    ))
}

/// Mass flow rate (kg/s) while 10% to 40% of the beads have left (the bed is still
/// higher than the orifice is wide), and the bulk density of the settled bed (kg/m^3).
fn discharge(side: f64) -> (f64, f64) {
    let mut sim = common::cpu_sim(&silo(side));
    let m0 = sim.world.mass_of(&sim.world.state);
    let every = 50; // sinks every 2 ms
    let mut rho_b = 0.0;
    let mut pts = Vec::new();
    for k in 1..=50_000u64 {
        sim.step().unwrap();
        if k == 8_500 {
            // t = 0.34 s, settled, hatch still shut: solid fraction of the slab 1-5 cm up.
            let st = sim.state().unwrap();
            let inside = st.pos.iter().filter(|p| p[2] > 0.01 && p[2] < 0.05).count() as f64;
            let v = std::f64::consts::PI / 6.0 * D_BEAD.powi(3);
            rho_b = RHO * inside * v / (W * W * 0.04);
        }
        if k % every == 0 {
            sim.apply_sinks().unwrap();
            let m = sim.removed_mass();
            if m >= 0.1 * m0 && m <= 0.4 * m0 {
                pts.push((sim.time(), m));
            }
            if m > 0.4 * m0 {
                break;
            }
        }
    }
    let fit = fit_line(&pts).unwrap_or_else(|| panic!("orifice {side} m: too few samples in the steady window ({})", pts.len()));
    (fit.rate_kg_s, rho_b)
}

#[test]
#[ignore = "about a minute of CPU per orifice; run with --ignored"]
fn beverloo_fit_of_three_orifices() {
    let sides = [4.0 * D_BEAD, 5.0 * D_BEAD, 6.0 * D_BEAD];
    let runs: Vec<(f64, f64)> = sides.iter().map(|&s| discharge(s)).collect();
    let rho_b = runs.iter().map(|r| r.1).sum::<f64>() / runs.len() as f64;
    // W^(2/5) = (C rho_b sqrt g)^(2/5) (D - k d): a line in D, slope s, intercept -s k d.
    let pts: Vec<(f64, f64)> = sides.iter().zip(&runs).map(|(&d, r)| (d, r.0.powf(0.4))).collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let intercept = my - slope * mx;
    let c = slope.powf(2.5) / (rho_b * 9.81f64.sqrt());
    let k = -intercept / slope / D_BEAD;
    for (s, r) in sides.iter().zip(&runs) {
        println!("orifice {:.3} m: W = {:.4} kg/s", s, r.0);
    }
    println!("rho_b = {rho_b:.0} kg/m^3, C = {c:.3}, k = {k:.2} (literature: C ~0.58, k ~1.4)");
    // Wide bounds: three small orifices in a small silo, square rather than round (the
    // law's D is a diameter), one run each.
    assert!(runs.windows(2).all(|w| w[1].0 > w[0].0), "flow must grow with the orifice: {runs:?}");
    assert!((0.3..1.0).contains(&c), "C = {c}");
    assert!((0.5..3.0).contains(&k), "k = {k}");
}
