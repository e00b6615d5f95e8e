//! `blaze bench accuracy`: error against run time over the time step and the integrator,
//! on reference problems with exact answers (a work-precision diagram).
//!
//! Cases: the elastic glass impact of Chung & Ooi test 1 (Hertz, e = 1: the rebound speed
//! must equal the impact speed) and a linear spring-dashpot sphere-wall impact (e = 0.5:
//! the rebound ratio must equal e exactly in the continuous model). The time step runs
//! from t_c/5 to t_c/500. Only f32 exists so far: the precision column says so.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::backend::DeviceChoice;
use crate::error::Error;
use crate::io::{plot, IoError};
use crate::scene::Scene;
use crate::validate::{hertz_closed_form, hertz_scene_with, impact, mass, sphere_floor_overlap, sphere_pair_overlap, GLASS};

/// The time steps, as fractions 1/k of the contact time.
pub const DT_FRACTIONS: [f64; 7] = [5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0];
/// The reference problems.
pub const CASES: [&str; 2] = ["chung_ooi_test1_glass_rebound", "linear_sphere_wall_restitution"];
/// The integrators compared.
pub const INTEGRATORS: [&str; 3] = ["forward_euler", "symplectic_euler", "velocity_verlet"];

/// One run.
#[derive(Clone, Debug, Serialize)]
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
    /// |measured - exact| of the case's quantity (NaN: the run was unstable).
    pub error: f64,
    /// Wall time of the run (s).
    pub wall_time_s: f64,
}

/// Observed order of convergence: slope of log(error) against log(dt).
#[derive(Clone, Debug, Serialize)]
pub struct Order {
    /// Reference problem.
    pub case: String,
    /// Integrator.
    pub integrator: String,
    /// Least-squares slope over the runs from t_c/5 to t_c/50: finer steps reach the
    /// f32 floor (about 1e-5 here), where the slope means nothing.
    pub order: f64,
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

/// Runs every case x integrator x time step.
pub fn run_accuracy(device: DeviceChoice, ptx: &str) -> Result<(Vec<Row>, Vec<Order>), Error> {
    let mut rows = Vec::new();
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
            for case in CASES {
                let linear = case == CASES[1];
                let scene = if linear {
                    linear_wall_scene(tc_linear / k, integrator)
                } else {
                    hertz_scene_with(GLASS, r, 1.0, 0.0, tc_hertz / k, None, &pair, integrator)
                };
                let exact = if linear { 0.5 } else { 1.0 };
                let t = Instant::now();
                let result = if linear {
                    impact(&scene, device, ptx, sphere_floor_overlap(0.005))
                } else {
                    impact(&scene, device, ptx, sphere_pair_overlap(r))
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
                    precision: "f32".into(),
                    steps_per_contact: k,
                    dt: scene.dt,
                    error: (measured - exact).abs(),
                    wall_time_s: t.elapsed().as_secs_f64(),
                });
            }
        }
    }
    let mut orders = Vec::new();
    for case in CASES {
        for integrator in INTEGRATORS {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.case == case && r.integrator == integrator && r.steps_per_contact <= 50.0)
                .filter(|r| r.error.is_finite() && r.error > 0.0)
                .map(|r| (r.dt.ln(), r.error.ln()))
                .collect();
            orders.push(Order { case: case.into(), integrator: integrator.into(), order: slope(&pts) });
        }
    }
    Ok((rows, orders))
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

/// Writes `DIR/accuracy.csv`, `DIR/orders.json`, and the plots `DIR/work_precision.png`
/// (error against wall time) and `DIR/convergence.png` (error against t_c/dt).
pub fn write_accuracy(dir: &Path, rows: &[Row], orders: &[Order]) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::CreateDir { path: dir.into(), source })?;
    let mut csv = String::from("case,integrator,precision,steps_per_contact,dt_s,error,wall_time_s\n");
    for r in rows {
        csv += &format!(
            "{},{},{},{},{:e},{:e},{:e}\n",
            r.case, r.integrator, r.precision, r.steps_per_contact, r.dt, r.error, r.wall_time_s
        );
    }
    let path = dir.join("accuracy.csv");
    std::fs::write(&path, csv).map_err(|source| IoError::Io { path, source })?;
    crate::io::write_json_atomic(&dir.join("orders.json"), &orders)?;
    // One line per case and integrator: (label, wall times, t_c/dt, errors).
    let column = |sel: &[&Row], f: fn(&Row) -> f64| sel.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let mut lines = Vec::new();
    for case in CASES {
        for integrator in INTEGRATORS {
            let sel: Vec<&Row> = rows.iter().filter(|r| r.case == case && r.integrator == integrator).collect();
            let short = if case == CASES[0] { "hertz" } else { "linear" };
            let label = format!("{short} {integrator}");
            lines.push((label, column(&sel, |r| r.wall_time_s), column(&sel, |r| r.steps_per_contact), column(&sel, |r| r.error)));
        }
    }
    let wp: Vec<plot::Series> = lines.iter().map(|d| (d.0.as_str(), d.1.as_slice(), d.3.as_slice())).collect();
    plot::plot_loglog(&dir.join("work_precision.png"), &wp, "wall time (s)", "error")?;
    let cv: Vec<plot::Series> = lines.iter().map(|d| (d.0.as_str(), d.2.as_slice(), d.3.as_slice())).collect();
    plot::plot_loglog(&dir.join("convergence.png"), &cv, "t_c / dt", "error")?;
    Ok(())
}
