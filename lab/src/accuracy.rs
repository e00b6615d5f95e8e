//! `blaze bench accuracy`: error against run time over the time step and the integrator,
//! on reference problems with exact answers (a work-precision diagram).
//!
//! Cases: the elastic glass impact of Chung & Ooi test 1 (Hertz, e = 1: the rebound speed
//! must equal the impact speed), a linear spring-dashpot sphere-wall impact (e = 0.5:
//! the rebound ratio must equal e exactly in the continuous model), and a settling bed
//! against a fine-dt velocity Verlet run of the same scene (no exact answer exists: the
//! bed is compared in bulk quantities, see [`Bed`]). The time step runs from t_c/5 to
//! t_c/500, in this build's precision ([`blaze_host::PRECISION`]). A sweep of the other
//! precision (the `f64` build, `scripts/blaze-f64`) written to the same folder joins it:
//! the table and the plots then cover both, and the bed rows of both are measured against
//! the f64 reference.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::validate::{
    hertz_closed_form, hertz_scene_with, impact, mass, sphere_floor_overlap, sphere_pair_overlap, GLASS,
};
use blaze_host::backend::{Backend, DeviceChoice};
use blaze_host::error::Error;
use blaze_host::io::IoError;
use blaze_host::scene::Scene;
use blaze_host::sim::Simulation;
use blaze_host::world::{HostState, World, WorldOptions};

/// The time steps, as fractions 1/k of the contact time.
pub const DT_FRACTIONS: [f64; 7] = [5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0];
/// The reference problems: two impacts, then the bed's three bulk measures (one run
/// gives all three).
pub const CASES: [&str; 5] = [
    "chung_ooi_test1_glass_rebound",
    "linear_sphere_wall_restitution",
    "settling_bed_com_height",
    "settling_bed_kinetic_energy",
    "settling_bed_final_com_height",
];
/// Short plot labels of [`CASES`].
#[cfg(feature = "pictures")]
const LABELS: [&str; 5] = ["hertz", "linear", "bed h(t1)", "bed KE(t1)", "bed h(end)"];
/// The integrators compared.
pub const INTEGRATORS: [&str; 3] = ["forward_euler", "symplectic_euler", "velocity_verlet"];

/// One run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Reference problem.
    pub case: String,
    /// Integrator.
    pub integrator: String,
    /// Floating-point precision of the state.
    pub precision: String,
    /// t_c / dt.
    pub steps_per_contact: f64,
    /// Time step (s).
    pub dt: f64,
    /// The measured quantity: the rebound ratio of an impact, the bed's bulk measure.
    #[serde(deserialize_with = "nan_if_null")]
    pub value: f64,
    /// |measured - exact| of the case's quantity; for the bed, |measured - reference| /
    /// |reference| (NaN: the run was unstable).
    #[serde(deserialize_with = "nan_if_null")]
    pub error: f64,
    /// Wall time of the run (s).
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_time_s: f64,
}

/// JSON writes NaN (an unstable run) as null: read it back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Observed order of convergence: slope of log(error) against log(dt).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Order {
    /// Reference problem.
    pub case: String,
    /// Integrator.
    pub integrator: String,
    /// Floating-point precision of the runs.
    pub precision: String,
    /// Least-squares slope over the runs from t_c/5 to t_c/50: finer steps reach the
    /// f32 floor (about 1e-5 here), where the slope means nothing.
    #[serde(deserialize_with = "nan_if_null")]
    pub order: f64,
}

/// The settling bed: 288 spheres of 8 mm (a 6 x 6 x 8 lattice with 2 mm gaps and seeded
/// jitter) dropped from rest onto the floor of a 6 cm wide box under gravity; linear
/// spring-dashpot, e = 0.4, mu = 0.4 with tangential history. The bed turns disordered
/// within a few collisions, so particle trajectories diverge between time steps (and
/// between roundoff orders): it is compared in bulk quantities only, at `compare_at`
/// (the lattice collapsing) and at the end (settled). Times are whole contact times, so
/// every dt of the sweep (t_c/k, k whole) lands on them exactly.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Bed {
    /// Contact times until the first comparison (t1, the bed still moving).
    pub compare_at: u32,
    /// Contact times until the end of the run.
    pub duration: u32,
    /// t_c / dt of the reference run (velocity Verlet).
    pub reference: f64,
    /// Runs of the reference with the spheres shifted by 1, 2, ... um, for the floor.
    pub floor_runs: u32,
}

impl Bed {
    /// What `blaze bench accuracy` runs.
    /// At 100 t_c the bed's kinetic energy is near its peak (the lattice collapsing);
    /// by 400 t_c it is below 2e-4 of the potential energy released.
    pub const FULL: Bed = Bed { compare_at: 100, duration: 400, reference: 2000.0, floor_runs: 3 };
    /// A shorter variant for `cargo test` (2 cores, a few minutes for the whole suite):
    /// at 250 t_c the kinetic energy is below 1% of the energy released.
    pub const QUICK: Bed = Bed { compare_at: 100, duration: 250, reference: 1000.0, floor_runs: 1 };
}

/// Bulk state of one bed run.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct BedMeasure {
    /// Centre-of-mass height above the floor at `compare_at` (m): the potential energy
    /// over M g.
    pub com_height: f64,
    /// Kinetic energy, translation and rotation, at `compare_at` (J), from the stored
    /// velocity (half a step behind for symplectic Euler, as a user reads it).
    pub kinetic_energy: f64,
    /// Centre-of-mass height at the end (m): for a level bed h = H/2, inversely
    /// proportional to the packing fraction.
    pub final_com_height: f64,
    /// Kinetic energy at the end (J).
    pub final_kinetic_energy: f64,
    /// Potential energy released from the start to the end (J): the bed has settled when
    /// the final kinetic energy is small against it.
    pub released: f64,
}

/// The bed's reference: velocity Verlet at t_c / `bed.reference`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BedReference {
    /// The bed's settings.
    pub bed: Bed,
    /// Floating-point precision of the state.
    pub precision: String,
    /// Particle-particle contact time (s).
    pub contact_time_s: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Its bulk state.
    pub measure: BedMeasure,
    /// Wall time of the run (s).
    pub wall_time_s: f64,
    /// Largest relative difference of the centre-of-mass height at `compare_at` between
    /// the reference and the same run with the spheres shifted by 1, 2, ... um (1/4000 of
    /// a radius) at the start: the trajectory-divergence floor, below which an error
    /// says nothing about dt.
    pub floor_com_height: f64,
    /// The same for the kinetic energy at `compare_at`.
    pub floor_kinetic_energy: f64,
    /// The same for the final centre-of-mass height.
    pub floor_final_com_height: f64,
}

/// Everything one sweep measures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sweep {
    /// One row per case, integrator and time step.
    pub rows: Vec<Row>,
    /// Observed orders per case and integrator.
    pub orders: Vec<Order>,
    /// The bed's reference run.
    pub bed_reference: BedReference,
}

/// `shift`: moves the spheres' lattice along x (m), to seed a divergent trajectory.
fn bed_scene(dt: f64, duration: f64, integrator: &str, shift: f64) -> Scene {
    let (x0, x1) = (0.001 + shift, 0.059 + shift);
    let json = format!(
        r#"{{"name": "accuracy_bed", "gravity": [0, 0, -9.81], "dt": {dt:e}, "duration": {duration:e}, "integrator": "{integrator}",
        "materials": [{{"name": "bead", "density": 1600}}, {{"name": "wall", "density": 7800}}],
        "particle_types": [{{"name": "b", "shape": "sphere", "radius": 0.004, "material": "bead"}}],
        "interactions": [{{"materials": ["bead", "bead"], "stiffness": 5500, "restitution": 0.4, "friction": 0.4}},
                         {{"materials": ["bead", "wall"], "stiffness": 5500, "restitution": 0.4, "friction": 0.4}}],
        "walls": [{{"kind": "box", "min": [0, 0, 0], "max": [0.06, 0.06, 0.15], "material": "wall"}}],
        "fill": [{{"kind": "lattice", "particle_type": "b", "count": 288, "min": [{x0:e}, 0.001, 0.002], "max": [{x1:e}, 0.059, 0.09],
                  "spacing": 0.01, "jitter": 0.8, "seed": 11}}]}}"#
    );
    Scene::from_json_str(&json).expect("valid accuracy bed scene")
}

/// Sum of m z, total mass and kinetic energy (translation and rotation) of a state.
fn bulk(s: &HostState, w: &World) -> (f64, f64, f64) {
    let (mut mz, mut m_total) = (0.0, 0.0);
    for k in 0..s.len() {
        let m = w.type_mass[s.type_of(k)];
        mz += m * s.pos[k][2] as f64;
        m_total += m;
    }
    let (lin, rot) = w.kinetic_energy(s);
    (mz, m_total, lin + rot)
}

/// Runs the bed at dt = t_c / k for `bed.duration` contact times: its bulk state and the
/// wall time.
fn bed_run(
    bed: &Bed,
    tc: f64,
    k: f64,
    integrator: &str,
    shift: f64,
    device: DeviceChoice,
) -> Result<(BedMeasure, f64), Error> {
    let t = Instant::now();
    let scene = bed_scene(tc / k, bed.duration as f64 * tc, integrator, shift);
    let world = World::from_scene(&scene, &WorldOptions { allow_large_dt: true })?;
    let mut sim = Simulation::new(world, Backend::open(device)?)?;
    sim.stage_timing = false;
    let steps = |c: u32| (c as f64 * k).round() as u64;
    let (mz0, _, _) = bulk(&sim.state()?, &sim.world);
    sim.run_steps(steps(bed.compare_at))?;
    let (mz1, m_total, ke1) = bulk(&sim.state()?, &sim.world);
    sim.run_steps(steps(bed.duration) - steps(bed.compare_at))?;
    let (mz, _, ke_end) = bulk(&sim.state()?, &sim.world);
    let measure = BedMeasure {
        com_height: mz1 / m_total,
        kinetic_energy: ke1,
        final_com_height: mz / m_total,
        final_kinetic_energy: ke_end,
        released: 9.81 * (mz0 - mz),
    };
    Ok((measure, t.elapsed().as_secs_f64()))
}

fn linear_wall_scene(dt: f64, integrator: &str) -> Scene {
    let json = format!(
        r#"{{"name": "accuracy_linear", "gravity": [0, 0, 0], "dt": {dt:e}, "duration": 1.0, "integrator": "{integrator}",
        "materials": [{{"name": "m", "density": 2500}}, {{"name": "w", "density": 1000}}],
        "particle_types": [{{"name": "s", "shape": "sphere", "radius": 0.005, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": 1e4, "restitution": 0.5, "friction": 0}},
                         {{"materials": ["m", "w"], "stiffness": 1e4, "restitution": 0.5, "friction": 0}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}}],
        "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "s", "position": [0, 0, 0.005001], "velocity": [0, 0, -0.5]}}]}}]}}"#
    );
    Scene::from_json_str(&json).expect("valid accuracy scene")
}

/// Runs every case x integrator x time step, the bed as `bed` says.
pub fn run_accuracy(device: DeviceChoice, bed: &Bed) -> Result<Sweep, Error> {
    let mut rows = Vec::new();
    // The bed: t_c of a sphere pair (shorter than sphere-wall), then the reference run.
    let tc_bed =
        World::from_scene(&bed_scene(1e-5, 1.0, "velocity_verlet", 0.0), &WorldOptions { allow_large_dt: true })?
            .min_contact_time;
    let (reference, ref_wall) = bed_run(bed, tc_bed, bed.reference, "velocity_verlet", 0.0, device)?;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let mut floor = [0.0f64; 3];
    for j in 1..=bed.floor_runs {
        let (s, _) = bed_run(bed, tc_bed, bed.reference, "velocity_verlet", j as f64 * 1e-6, device)?;
        floor[0] = floor[0].max(rel(s.com_height, reference.com_height));
        floor[1] = floor[1].max(rel(s.kinetic_energy, reference.kinetic_energy));
        floor[2] = floor[2].max(rel(s.final_com_height, reference.final_com_height));
    }
    // Linear sphere-wall: t_c of the damped oscillator, e = 0.5.
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.005f64.powi(3);
    let ln = 0.5f64.ln();
    let zeta = -ln / (std::f64::consts::PI.powi(2) + ln * ln).sqrt();
    let tc_linear = std::f64::consts::PI / ((1e4 / m) * (1.0 - zeta * zeta)).sqrt();
    // Hertz glass pair at +-10 m/s.
    let r = 0.010;
    let e_eff = 1.0 / (2.0 * (1.0 - GLASS.nu * GLASS.nu) / GLASS.e);
    let (_, _, tc_hertz) = hertz_closed_form(e_eff, r / 2.0, mass(GLASS, r) / 2.0, 20.0);
    let pair = format!(
        r#"{{"particle_type": "s", "position": [0, 0, 0], "velocity": [10, 0, 0]}},
           {{"particle_type": "s", "position": [{}, 0, 0], "velocity": [-10, 0, 0]}}"#,
        2.0 * r + 2e-5
    );
    for integrator in INTEGRATORS {
        for k in DT_FRACTIONS {
            for case in &CASES[..2] {
                let case = *case;
                let linear = case == CASES[1];
                let scene = if linear {
                    linear_wall_scene(tc_linear / k, integrator)
                } else {
                    hertz_scene_with(GLASS, r, 1.0, 0.0, tc_hertz / k, None, &pair, integrator)
                };
                let exact = if linear { 0.5 } else { 1.0 };
                let t = Instant::now();
                let result = if linear {
                    impact(&scene, device, sphere_floor_overlap(0.005))
                } else {
                    impact(&scene, device, sphere_pair_overlap(r))
                };
                let measured = match result {
                    Ok(im) if linear => im.v[2] / 0.5,
                    Ok(im) => (im.v1[0] - im.v[0]) / 20.0,
                    Err(Error::Unstable(_)) => f64::NAN,
                    Err(e) => return Err(e),
                };
                rows.push(Row {
                    case: case.into(),
                    integrator: integrator.into(),
                    precision: blaze_host::PRECISION.into(),
                    steps_per_contact: k,
                    dt: scene.dt,
                    value: measured,
                    error: (measured - exact).abs(),
                    wall_time_s: t.elapsed().as_secs_f64(),
                });
            }
            // Unstable: NaN for both measures, as for the impacts.
            let (m, wall) = match bed_run(bed, tc_bed, k, integrator, 0.0, device) {
                Ok(r) => r,
                Err(Error::Unstable(_)) => {
                    let nan = f64::NAN;
                    let m = BedMeasure {
                        com_height: nan,
                        kinetic_energy: nan,
                        final_com_height: nan,
                        final_kinetic_energy: nan,
                        released: nan,
                    };
                    (m, nan)
                }
                Err(e) => return Err(e),
            };
            for (case, value) in
                [(CASES[2], m.com_height), (CASES[3], m.kinetic_energy), (CASES[4], m.final_com_height)]
            {
                rows.push(Row {
                    case: case.into(),
                    integrator: integrator.into(),
                    precision: blaze_host::PRECISION.into(),
                    steps_per_contact: k,
                    dt: tc_bed / k,
                    value,
                    error: rel(value, bed_value(&reference, case)),
                    wall_time_s: wall,
                });
            }
        }
    }
    let orders = observed_orders(&rows);
    let bed_reference = BedReference {
        bed: *bed,
        precision: blaze_host::PRECISION.into(),
        contact_time_s: tc_bed,
        dt_s: tc_bed / bed.reference,
        measure: reference,
        wall_time_s: ref_wall,
        floor_com_height: floor[0],
        floor_kinetic_energy: floor[1],
        floor_final_com_height: floor[2],
    };
    Ok(Sweep { rows, orders, bed_reference })
}

/// The bed measure a bed case compares.
fn bed_value(m: &BedMeasure, case: &str) -> f64 {
    match case {
        c if c == CASES[2] => m.com_height,
        c if c == CASES[3] => m.kinetic_energy,
        _ => m.final_com_height,
    }
}

/// Slopes of log(error) against log(dt) per case, integrator and precision.
fn observed_orders(rows: &[Row]) -> Vec<Order> {
    let mut orders = Vec::new();
    for precision in ["f32", "f64"] {
        for case in CASES {
            for integrator in INTEGRATORS {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| {
                        r.case == case
                            && r.integrator == integrator
                            && r.precision == precision
                            && r.steps_per_contact <= 50.0
                    })
                    .filter(|r| r.error.is_finite() && r.error > 0.0)
                    .map(|r| (r.dt.ln(), r.error.ln()))
                    .collect();
                if !pts.is_empty() {
                    orders.push(Order {
                        case: case.into(),
                        integrator: integrator.into(),
                        precision: precision.into(),
                        order: slope(&pts),
                    });
                }
            }
        }
    }
    orders
}

fn slope(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    if p.len() < 2 {
        return f64::NAN;
    }
    let (mx, my) = (p.iter().map(|a| a.0).sum::<f64>() / n, p.iter().map(|a| a.1).sum::<f64>() / n);
    let sxy: f64 = p.iter().map(|a| (a.0 - mx) * (a.1 - my)).sum();
    let sxx: f64 = p.iter().map(|a| (a.0 - mx) * (a.0 - mx)).sum();
    sxy / sxx
}

/// Merges `sweep` with the other precision's sweep in `dir` (if an earlier run of the other
/// build left one there) and writes, for both: `DIR/accuracy.csv`, `DIR/orders.json`,
/// `DIR/bed_reference.json` (the f64 one when there is one: the bed rows of both
/// precisions are measured against it) and per case the plots
/// `DIR/work_precision_<case>.png` (error against wall time) and
/// `DIR/convergence_<case>.png` (error against t_c/dt). The sweep itself is kept as
/// `DIR/sweep_<precision>.json`. Returns the merged sweep.
pub fn write_accuracy(dir: &Path, sweep: &Sweep) -> Result<Sweep, Error> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::CreateDir { path: dir.into(), source })?;
    let own = sweep.bed_reference.precision.clone();
    blaze_host::io::write_json_atomic(&dir.join(format!("sweep_{own}.json")), sweep)?;
    let other_precision = if own == "f32" { "f64" } else { "f32" };
    let other_path = dir.join(format!("sweep_{other_precision}.json"));
    let other: Option<Sweep> = match std::fs::read(&other_path) {
        Ok(bytes) => Some(serde_json::from_slice(&bytes).map_err(|e| IoError::InvalidInput {
            path: other_path.clone(),
            reason: format!("not a sweep of `blaze bench accuracy` ({e}); delete it or use another --out"),
        })?),
        Err(_) => None,
    };
    let mut merged = sweep.clone();
    if let Some(o) = other {
        merged.rows.extend(o.rows);
        if o.bed_reference.precision == "f64" {
            merged.bed_reference = o.bed_reference;
        }
    }
    let reference = merged.bed_reference.measure;
    for r in merged.rows.iter_mut().filter(|r| CASES[2..].contains(&r.case.as_str())) {
        let b = bed_value(&reference, &r.case);
        r.error = (r.value - b).abs() / b.abs();
    }
    merged.rows.sort_by(|a, b| (&a.precision, &a.integrator).cmp(&(&b.precision, &b.integrator)));
    merged.orders = observed_orders(&merged.rows);
    let rows = &merged.rows;
    let mut csv = String::from("case,integrator,precision,steps_per_contact,dt_s,value,error,wall_time_s\n");
    for r in rows {
        csv += &format!(
            "{},{},{},{},{:e},{:e},{:e},{:e}\n",
            r.case, r.integrator, r.precision, r.steps_per_contact, r.dt, r.value, r.error, r.wall_time_s
        );
    }
    let path = dir.join("accuracy.csv");
    std::fs::write(&path, csv).map_err(|source| IoError::Io { path, source })?;
    blaze_host::io::write_json_atomic(&dir.join("orders.json"), &merged.orders)?;
    blaze_host::io::write_json_atomic(&dir.join("bed_reference.json"), &merged.bed_reference)?;
    #[cfg(feature = "pictures")]
    plot_accuracy(dir, rows)?;
    Ok(merged)
}

/// Per case, one line per integrator and precision: the error against wall time and against
/// t_c/dt, `DIR/work_precision_<case>.png` and `DIR/convergence_<case>.png`.
#[cfg(feature = "pictures")]
fn plot_accuracy(dir: &Path, rows: &[Row]) -> Result<(), Error> {
    use blaze_host::io::plot;
    let column = |sel: &[&Row], f: fn(&Row) -> f64| sel.iter().map(|r| f(r)).collect::<Vec<f64>>();
    for (case, short) in CASES.iter().zip(LABELS) {
        let mut lines = Vec::new();
        for precision in ["f32", "f64"] {
            for integrator in INTEGRATORS {
                let sel: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.case == *case && r.integrator == integrator && r.precision == precision)
                    .collect();
                if !sel.is_empty() {
                    let label = format!("{integrator} {precision}");
                    lines.push((
                        label,
                        column(&sel, |r| r.wall_time_s),
                        column(&sel, |r| r.steps_per_contact),
                        column(&sel, |r| r.error),
                    ));
                }
            }
        }
        let ylabel = format!("error ({short})");
        let wp: Vec<plot::Series> = lines.iter().map(|d| (d.0.as_str(), d.1.as_slice(), d.3.as_slice())).collect();
        plot::plot_loglog(&dir.join(format!("work_precision_{case}.png")), &wp, "wall time (s)", &ylabel)?;
        let cv: Vec<plot::Series> = lines.iter().map(|d| (d.0.as_str(), d.2.as_slice(), d.3.as_slice())).collect();
        plot::plot_loglog(&dir.join(format!("convergence_{case}.png")), &cv, "t_c / dt", &ylabel)?;
    }
    Ok(())
}
