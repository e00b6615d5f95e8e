//! Beverloo's law for a flat-bottomed cylindrical silo with a circular orifice:
//! `W = C rho_b sqrt(g) (D - k d)^(5/2)` (Beverloo, Leniger & van de Velde 1961; the form
//! for circular orifices; Nedderman, *Statics and kinematics of granular materials*, 1992,
//! gives C = 0.58 +- 0.05 and k about 1.4, "between 1 and 2" for spheres, up to about 3 in
//! later work).
//!
//! Geometry: a cylinder of 0.16 m diameter (20 bead diameters, 2.5 times the widest
//! orifice), open at both ends, on a flat floor with a circular hole of diameter D in its
//! centre. The floor is a cone object from radius D/2 to the cylinder's radius over 10 um of
//! height (a slope of about 2e-4: flat for the beads), so the orifice is a true circle whose
//! rim acts as an edge (docs/OBJECTS.md). 8,700 glass beads of d = 8 mm (k = 2e4 N/m, e =
//! 0.45, mu = 0.3, dt = 4e-5 s = t_c/10) are placed at random (solid fraction 0.35) and
//! poured once onto a closed floor (a plane); the bulk density rho_b is measured in the
//! settled bed, away from the wall, the floor and the free surface. Each orifice run starts
//! from the settled positions (bit for bit) at rest with the floor opened; the beads leave through a
//! plane sink 2.5 d below the floor.
//!
//! The mass flow rate is a least-squares line through the discharged mass, sampled every
//! 2 ms, from t = 0.2 s (the first beads reach the sink after about 0.07 s) until the bed,
//! taken as a flat bed of the same mass at rho_b, is `BED_MIN` = 2.5 orifice diameters tall
//! (or t = 0.8 s): the rate is measured only while the bed is well above the orifice.
//! Then C and k come from W^(2/5), which is linear in D. Orifices 5, 6, 7 and 8 d: at 4 d
//! the flow stops and restarts (transient arches; R^2 of the discharge line 0.988).
//!
//! Ignored by default (about 6 minutes on one core): `scripts/beverloo.sh` runs it and
//! prints the table; or `RAYON_NUM_THREADS=1 cargo test --release --no-default-features
//! --test beverloo -- --ignored --nocapture`. `BEVERLOO_RATIOS=5,6,7,8` picks the orifices
//! (in bead diameters), `BEVERLOO_DT` the time step, `BEVERLOO_SILO_R` the silo radius (m),
//! `BEVERLOO_N` the bead count (for sensitivity runs; the bounds below are for the
//! defaults). Lines starting `BEVERLOO|` are the machine-readable table.

mod common;

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::time::Instant;

use blaze_dem::kernels::math::Real;
use blaze_dem::process::fit_line;
use blaze_dem::sim::Simulation;
use blaze_dem::world::HostState;
use blaze_dem::{Backend, DeviceChoice, World, WorldOptions};

/// Bead diameter (m) and density (kg/m^3).
const D_BEAD: f64 = 0.008;
const RHO: f64 = 2500.0;
/// Silo radius (m): 10 bead diameters, 2.5 times the widest orifice (8 d; Beverloo's law
/// holds in silos wider than about 2.5 orifice diameters). `BEVERLOO_SILO_R` overrides it.
fn r_silo() -> f64 {
    env_f64("BEVERLOO_SILO_R", 0.08)
}
/// Height of the floor's cone (m): 10 um over 3-5 cm of radius.
const FLOOR_RISE: f64 = 1e-5;
/// Beads poured: a settled bed about 24 d tall, so that the widest orifice's window ends
/// at 2.5 D. `BEVERLOO_N` overrides it.
fn n_beads() -> usize {
    env_f64("BEVERLOO_N", 8700.0) as usize
}
const G: f64 = 9.81;
/// The flow rate is fitted while the bed (mass left / (rho_b pi R^2)) is at least this many
/// orifice diameters tall.
const BED_MIN: f64 = 2.5;
/// The window's time limits (s after opening).
const T_START: f64 = 0.2;
const T_MAX: f64 = 0.8;
/// Sinks are checked every this many steps.
const SINK_EVERY: u64 = 50;

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .map(|s| s.parse().unwrap_or_else(|_| panic!("{name}: a number, got {s}")))
        .unwrap_or(default)
}

fn dt() -> f64 {
    env_f64("BEVERLOO_DT", 4e-5)
}

fn ratios() -> Vec<f64> {
    std::env::var("BEVERLOO_RATIOS")
        .ok()
        .map(|s| s.split(',').map(|x| x.trim().parse().expect("BEVERLOO_RATIOS: numbers")).collect())
        .unwrap_or_else(|| vec![5.0, 6.0, 7.0, 8.0])
}

/// The scene's common part: materials, contact laws (k = 2e4 N/m, e = 0.45, mu = 0.3), the
/// silo's cylinder, plus `floor` (walls and objects JSON) and the particles.
fn scene(name: &str, duration: f64, walls: &str, floor: &str, sinks: &str, particles: &str) -> blaze_dem::scene::Scene {
    let h = 0.60;
    common::scene(&format!(
        r#"{{
        "name": "{name}", "gravity": [0, 0, -{G}], "dt": {dt:e}, "duration": {duration},
        "materials": [{{"name": "glass", "density": {RHO}}}, {{"name": "steel", "density": 7800.0}}],
        "particle_types": [{{"name": "bead", "shape": "sphere", "radius": {r}, "material": "glass"}}],
        "interactions": [
            {{"materials": ["glass", "glass"], "stiffness": 2e4, "restitution": 0.45, "friction": 0.3}},
            {{"materials": ["glass", "steel"], "stiffness": 2e4, "restitution": 0.45, "friction": 0.3}}],
        "walls": [{walls}],
        "objects": [
            {{"kind": "cylinder", "name": "silo", "base": [0, 0, 0], "axis": [0, 0, 1], "length": {h}, "radius": {rs},
              "material": "steel"}}{floor}],
        "sinks": [{sinks}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]
    }}"#,
        dt = dt(),
        r = 0.5 * D_BEAD,
        rs = r_silo()
    ))
}

/// `N` centres placed at random, without overlap, in the cylinder at a solid fraction of
/// 0.35 (random sequential addition, seeded): a lattice would pour into a partly ordered
/// packing (a staggered square lattice gave a solid fraction of 0.70, above random close
/// packing).
fn pour_positions() -> Vec<[f64; 3]> {
    let r = 0.5 * D_BEAD;
    let rc = r_silo() - r - 0.001;
    let n = n_beads();
    let v_bead = PI / 6.0 * D_BEAD.powi(3);
    let height = n_beads() as f64 * v_bead / (0.35 * PI * rc * rc);
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    // A hash grid of cell d: overlap candidates are in the 27 cells around.
    let cell = |p: [f64; 3]| {
        [((p[0] + r_silo()) / D_BEAD) as i64, ((p[1] + r_silo()) / D_BEAD) as i64, (p[2] / D_BEAD) as i64]
    };
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = std::collections::HashMap::new();
    let mut out: Vec<[f64; 3]> = Vec::with_capacity(n_beads());
    while out.len() < n {
        let p = [rc * (2.0 * rnd() - 1.0), rc * (2.0 * rnd() - 1.0), r + 0.001 + height * rnd()];
        if p[0] * p[0] + p[1] * p[1] > rc * rc {
            continue;
        }
        let c = cell(p);
        let mut free = true;
        'cells: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &j in grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]).map_or(&[][..], |v| &v[..]) {
                        let q = out[j];
                        if (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
                            < (1.02 * D_BEAD).powi(2)
                        {
                            free = false;
                            break 'cells;
                        }
                    }
                }
            }
        }
        if free {
            grid.entry(c).or_default().push(out.len());
            out.push(p);
        }
    }
    out
}

fn particles_json(pos: &[[f64; 3]]) -> String {
    let mut s = String::with_capacity(pos.len() * 80);
    for (i, p) in pos.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        write!(s, r#"{{"particle_type": "bead", "position": [{:?}, {:?}, {:?}]}}"#, p[0], p[1], p[2]).unwrap();
    }
    s
}

fn mean_speed(st: &HostState) -> f64 {
    st.vel.iter().map(|v| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt()).sum::<f64>() / st.vel.len() as f64
}

/// The settled bed: positions, the bulk density (kg/m^3) and the bed height (m).
struct Bed {
    /// The poured (random, non-overlapping) positions, which make a valid scene.
    pour: Vec<[f64; 3]>,
    /// The settled positions, by particle id, as the device holds them.
    settled: Vec<[Real; 4]>,
    rho_b: f64,
    height: f64,
    settle_s: f64,
    wall_s: f64,
}

/// Pours the beads onto a closed floor (a plane at z = 0) and lets them settle: at least
/// 0.7 s and until the mean speed is below 1 mm/s (at most 1.5 s). The bulk density is
/// the solid fraction of the region 2 d from the wall, 4 d above the floor (the layered base) and 3 d below
/// the highest bead (centres counted: unbiased for a region inside the bed).
fn settle() -> Bed {
    let t0 = Instant::now();
    let floor = r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "steel"}"#;
    let pour = pour_positions();
    let mut sim = common::cpu_sim(&scene("beverloo_pour", 1.5, floor, "", "", &particles_json(&pour)));
    let every = (0.05 / dt()).round() as u64;
    let st = loop {
        sim.run_steps(every).unwrap();
        let st = sim.state().unwrap();
        let v = mean_speed(&st);
        if sim.time() >= 0.7 && v < 1e-3 {
            break st;
        }
        assert!(sim.time() < 1.5, "the bed did not settle in 1.5 s (mean speed {v} m/s)");
    };
    let pos: Vec<[f64; 3]> = st.pos.iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect();
    let z_top = pos.iter().map(|p| p[2]).fold(0.0, f64::max);
    let (z0, z1, rr) = (4.0 * D_BEAD, z_top - 3.0 * D_BEAD, r_silo() - 2.0 * D_BEAD);
    assert!(z1 - z0 >= 2.0 * D_BEAD, "the bed (top bead at {z_top} m) is too shallow to measure rho_b in");
    let inside =
        pos.iter().filter(|p| p[2] > z0 && p[2] < z1 && (p[0] * p[0] + p[1] * p[1]).sqrt() < rr).count() as f64;
    let v_bead = PI / 6.0 * D_BEAD.powi(3);
    let rho_b = RHO * inside * v_bead / (PI * rr * rr * (z1 - z0));
    // The solid fraction in slabs 2 d thick (same radius): the region should be a plateau.
    let profile: Vec<String> = (0..)
        .map(|i| (i as f64 * 2.0 * D_BEAD, (i + 1) as f64 * 2.0 * D_BEAD))
        .take_while(|s| s.1 <= z_top)
        .map(|(a, b)| {
            let n =
                pos.iter().filter(|p| p[2] > a && p[2] <= b && (p[0] * p[0] + p[1] * p[1]).sqrt() < rr).count() as f64;
            format!("{:.3}", n * v_bead / (PI * rr * rr * (b - a)))
        })
        .collect();
    println!(
        "solid fraction in 2 d slabs from the floor up (r < R - 2 d): {}; top bead at {z_top:.3} m",
        profile.join(" ")
    );
    let mass = n_beads() as f64 * RHO * v_bead;
    let mut settled = vec![[0.0; 4]; st.pos.len()];
    for (p, &id) in st.pos.iter().zip(&st.id) {
        settled[id as usize] = *p;
    }
    Bed {
        height: mass / (rho_b * PI * r_silo() * r_silo()),
        pour,
        settled,
        rho_b,
        settle_s: sim.time(),
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

/// One orifice's discharge.
#[derive(Debug)]
struct Run {
    d: f64,
    rate: f64,
    r2: f64,
    t0: f64,
    t1: f64,
    samples: usize,
    /// Rates (kg/s) fitted over the first and second halves of the window.
    halves: (f64, f64),
    /// Bed height (flat, at rho_b) at the window's end (m).
    bed_end: f64,
    wall_s: f64,
}

fn discharge(bed: &Bed, d: f64) -> Run {
    let t_wall = Instant::now();
    let floor = format!(
        r#", {{"kind": "cone", "name": "floor", "base": [0, 0, 0], "axis": [0, 0, 1], "length": {FLOOR_RISE},
              "radius_start": {}, "radius_end": {}, "material": "steel"}}"#,
        0.5 * d,
        r_silo()
    );
    let sink =
        format!(r#"{{"kind": "plane", "name": "out", "point": [0, 0, {}], "normal": [0, 0, 1]}}"#, -2.5 * D_BEAD);
    // The scene is made with the poured positions; the world then takes the settled ones
    // (settled beads overlap by up to about 1% of r under the bed's weight, more than a
    // scene's initial particles may).
    let sc = scene("beverloo", T_MAX + 0.05, "", &floor, &sink, &particles_json(&bed.pour));
    let mut world = World::from_scene(&sc, &WorldOptions { allow_large_dt: true }).expect("world");
    assert_eq!(world.origin, [0.0; 3]);
    world.state.pos.copy_from_slice(&bed.settled);
    let mut sim = Simulation::new(world, Backend::open(DeviceChoice::Cpu).expect("cpu")).expect("simulation");
    let m0 = sim.world.mass_of(&sim.world.state);
    let area = PI * r_silo() * r_silo();
    let mut pts = Vec::new();
    let mut bed_end = bed.height;
    loop {
        sim.run_steps(SINK_EVERY).unwrap();
        sim.apply_sinks().unwrap();
        let (t, m) = (sim.time(), sim.removed_mass());
        let h = (m0 - m) / (bed.rho_b * area);
        if t >= T_START {
            pts.push((t, m));
            bed_end = h;
        }
        if t >= T_MAX || h <= BED_MIN * d {
            break;
        }
    }
    let fit = fit_line(&pts).unwrap_or_else(|| panic!("orifice {d} m: too few samples in the window ({})", pts.len()));
    let half = pts.len() / 2;
    let halves = (
        fit_line(&pts[..half]).map_or(f64::NAN, |f| f.rate_kg_s),
        fit_line(&pts[half..]).map_or(f64::NAN, |f| f.rate_kg_s),
    );
    Run {
        d,
        rate: fit.rate_kg_s,
        r2: fit.r_squared,
        t0: fit.t_start_s,
        t1: fit.t_end_s,
        samples: fit.samples,
        halves,
        bed_end,
        wall_s: t_wall.elapsed().as_secs_f64(),
    }
}

/// Least squares `y = a + b x`: (a, b, R^2).
fn line(pts: &[(f64, f64)]) -> (f64, f64, f64) {
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    let b = sxy / sxx;
    (my - b * mx, b, sxy * sxy / (sxx * syy))
}

#[test]
#[ignore = "about 6 min on one core (scripts/beverloo.sh); measured 2026-12-13: C = 0.50, k = 1.35, R^2 = 0.999"]
fn beverloo_circular_orifices() {
    let t_all = Instant::now();
    let bed = settle();
    println!(
        "settled: {} beads, rho_b = {:.0} kg/m^3 (solid fraction {:.3}), bed {:.3} m = {:.1} d tall, after {:.2} s simulated, {:.0} s wall",
        n_beads(),
        bed.rho_b,
        bed.rho_b / RHO,
        bed.height,
        bed.height / D_BEAD,
        bed.settle_s,
        bed.wall_s
    );
    println!(
        "BEVERLOO|settle|rho_b_kg_m3={:.1}|bed_m={:.4}|settle_s={:.2}|wall_s={:.1}",
        bed.rho_b, bed.height, bed.settle_s, bed.wall_s
    );
    let runs: Vec<Run> = ratios().iter().map(|&q| discharge(&bed, q * D_BEAD)).collect();
    for r in &runs {
        println!(
            "orifice D = {:.1} d = {:.3} m: W = {:.4} kg/s (fit {:.3}-{:.3} s, {} samples, R^2 {:.4}; halves {:.4} / {:.4} kg/s; bed at the end {:.3} m = {:.1} D), {:.0} s wall",
            r.d / D_BEAD,
            r.d,
            r.rate,
            r.t0,
            r.t1,
            r.samples,
            r.r2,
            r.halves.0,
            r.halves.1,
            r.bed_end,
            r.bed_end / r.d,
            r.wall_s
        );
        println!(
            "BEVERLOO|orifice|d_over_bead={:.2}|d_m={:.4}|w_kg_s={:.5}|t0_s={:.3}|t1_s={:.3}|samples={}|r2={:.5}|w_first_half={:.5}|w_second_half={:.5}|bed_end_m={:.4}|wall_s={:.1}",
            r.d / D_BEAD,
            r.d,
            r.rate,
            r.t0,
            r.t1,
            r.samples,
            r.r2,
            r.halves.0,
            r.halves.1,
            r.bed_end,
            r.wall_s
        );
    }
    // W^(2/5) = (C rho_b sqrt g)^(2/5) (D - k d): a line in D, slope b, intercept a = -b k d.
    let pts: Vec<(f64, f64)> = runs.iter().map(|r| (r.d, r.rate.powf(0.4))).collect();
    let (a, b, r2) = line(&pts);
    let c = b.powf(2.5) / (bed.rho_b * G.sqrt());
    let k = -a / b / D_BEAD;
    let wall = t_all.elapsed().as_secs_f64();
    println!("fit of W^(2/5) against D: C = {c:.3}, k = {k:.2}, R^2 = {r2:.4} (literature: C 0.58 +- 0.05, k about 1.4, 1 to 3); {wall:.0} s wall in all");
    println!("BEVERLOO|fit|c={c:.4}|k={k:.3}|r2={r2:.5}|rho_b_kg_m3={:.1}|wall_s={wall:.1}", bed.rho_b);

    // Physical checks, bounds from the literature, not from this run:
    // * each run a steady flow: the discharged mass a line in time (R^2 >= 0.99) with the
    //   two halves of the window within 15% of each other (Beverloo's premise: the rate
    //   does not depend on the head while the bed is well above the orifice);
    // * the law's form: W^(2/5) linear in D with R^2 >= 0.99 (Beverloo et al. fitted their
    //   data to a few per cent);
    // * k in 1 to 3 and C in 0.4 to 0.8 (Nedderman 0.58 +- 0.05; DEM studies of frictional
    //   spheres report 0.5 to 0.7) with rho_b measured in the settled bed.
    for r in &runs {
        assert!(r.r2 >= 0.99, "orifice {} m: the discharge is not steady (R^2 {})", r.d, r.r2);
        let rel = (r.halves.0 - r.halves.1).abs() / r.rate;
        assert!(
            rel <= 0.15,
            "orifice {} m: the two halves of the window differ by {:.0}% ({:?})",
            r.d,
            100.0 * rel,
            r.halves
        );
    }
    assert!(runs.windows(2).all(|w| w[1].rate > w[0].rate), "flow must grow with the orifice: {runs:?}");
    assert!(r2 >= 0.99, "W^(2/5) against D: R^2 = {r2}");
    assert!((1.0..=3.0).contains(&k), "k = {k} (literature 1 to 3)");
    assert!((0.4..=0.8).contains(&c), "C = {c} (literature 0.4 to 0.8)");
}
