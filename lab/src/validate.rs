//! `blaze validate`: the code against analytic results and the Chung & Ooi (2011)
//! particle-impact benchmarks ("Benchmark tests for verifying discrete element modelling
//! codes at particle impact level", Granular Matter 13:643-656).
//!
//! Every case runs a small scene through the same pipeline as any run, on the chosen
//! backend, and compares one measured quantity with its reference. Tolerances are stated
//! per case and come from the physics and the discretisation (time step as a fraction of
//! the contact time, f32 state), never from our own output.

use blaze_kernels::math::Real;
use std::f64::consts::PI;

use serde::Serialize;

use blaze_host::backend::{Backend, DeviceChoice};
use blaze_host::error::Error;
use blaze_host::scene::Scene;
use blaze_host::sim::Simulation;
use blaze_host::world::{World, WorldOptions};

/// One validation result.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// Where it comes from, e.g. `chung_ooi_test1_glass_max_force`.
    pub name: String,
    /// What is compared, with its unit.
    pub quantity: String,
    /// Measured.
    pub value: f64,
    /// Reference (published or closed form).
    pub reference: f64,
    /// Allowed |value - reference| (absolute, in the quantity's unit).
    pub tolerance: f64,
    /// |value - reference| <= tolerance.
    pub pass: bool,
}

impl Case {
    fn new(name: impl Into<String>, quantity: &str, value: f64, reference: f64, tolerance: f64) -> Case {
        let pass = (value - reference).abs() <= tolerance && value.is_finite();
        Case { name: name.into(), quantity: quantity.into(), value, reference, tolerance, pass }
    }
    fn rel(name: impl Into<String>, quantity: &str, value: f64, reference: f64, rel_tol: f64) -> Case {
        Case::new(name, quantity, value, reference, rel_tol * reference.abs())
    }
}

/// An elastic material of the benchmarks.
#[derive(Clone, Copy)]
pub(crate) struct Mat {
    pub(crate) name: &'static str,
    pub(crate) e: f64,
    pub(crate) nu: f64,
    pub(crate) rho: f64,
}

pub(crate) const GLASS: Mat = Mat { name: "glass", e: 4.8e10, nu: 0.20, rho: 2800.0 };
const LIMESTONE: Mat = Mat { name: "limestone", e: 2.0e10, nu: 0.25, rho: 2500.0 };
const AL_ALLOY: Mat = Mat { name: "al_alloy", e: 7.0e10, nu: 0.30, rho: 2699.0 };
const MG_ALLOY: Mat = Mat { name: "mg_alloy", e: 4.0e10, nu: 0.35, rho: 1800.0 };
const ALUMINA: Mat = Mat { name: "alumina", e: 3.8e11, nu: 0.23, rho: 4000.0 };
const CAST_IRON: Mat = Mat { name: "cast_iron", e: 1.0e11, nu: 0.25, rho: 7000.0 };
// Test 5's materials (elastic constants as used here; the result in gross sliding does not
// depend on them).
const STEEL: Mat = Mat { name: "steel", e: 2.0e11, nu: 0.30, rho: 7800.0 };
const POLYETHYLENE: Mat = Mat { name: "polyethylene", e: 1.0e9, nu: 0.40, rho: 1400.0 };

pub(crate) fn mass(m: Mat, r: f64) -> f64 {
    m.rho * 4.0 / 3.0 * PI * r.powi(3)
}

/// One sphere type of material `m`, radius `r`, Hertz-Mindlin against itself and a wall of
/// `wall` (`None`: a rigid wall), integrated with velocity Verlet.
fn hertz_scene(m: Mat, r: f64, e: f64, mu: f64, dt: f64, wall: Option<Option<Mat>>, particles: &str) -> Scene {
    hertz_scene_with(m, r, e, mu, dt, wall, particles, "velocity_verlet")
}

/// [`hertz_scene`] with another integrator.
#[allow(clippy::too_many_arguments)]
pub(crate) fn hertz_scene_with(
    m: Mat,
    r: f64,
    e: f64,
    mu: f64,
    dt: f64,
    wall: Option<Option<Mat>>,
    particles: &str,
    integrator: &str,
) -> Scene {
    let wall_mat = match wall {
        Some(Some(w)) => format!(
            r#", {{"name": "wall", "density": {}, "youngs_modulus": {:e}, "poisson_ratio": {}}}"#,
            w.rho, w.e, w.nu
        ),
        Some(None) => r#", {"name": "wall", "density": 1000.0, "rigid": true}"#.to_string(),
        None => String::new(),
    };
    let walls = if wall.is_some() {
        r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "wall"}"#
    } else {
        ""
    };
    // A clamped dashpot cannot stop a body dead (e >= 0.01): the paper's plastic impact
    // (test 3, e = 0) runs with the raw viscoelastic force.
    let law = if e == 0.0 { r#", "tensile_dashpot": true"# } else { "" };
    let wall_int = if wall.is_some() {
        format!(
            r#", {{"materials": ["m", "wall"], "model": "hertz_mindlin", "restitution": {e}, "friction": {mu}{law}}}"#
        )
    } else {
        String::new()
    };
    let json = format!(
        r#"{{"name": "validation_{}", "gravity": [0, 0, 0], "dt": {dt:e}, "duration": 1.0, "integrator": "{integrator}",
        "materials": [{{"name": "m", "density": {}, "youngs_modulus": {:e}, "poisson_ratio": {}}}{wall_mat}],
        "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r:e}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "model": "hertz_mindlin", "restitution": {e}, "friction": {mu}{law}}}{wall_int}],
        "walls": [{walls}],
        "fill": [{{"kind": "explicit", "particles": [{particles}]}}]}}"#,
        m.name, m.rho, m.e, m.nu
    );
    Scene::from_json_str(&json).expect("validation scenes are valid")
}

/// What an impact did.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Impact {
    max_overlap: f64,
    max_force: f64,
    contact_time: f64,
    /// Final state of particle 0: velocity and angular velocity.
    pub(crate) v: [f64; 3],
    w: [f64; 3],
    /// Final state of particle 1 (two-sphere cases).
    pub(crate) v1: [f64; 3],
    w1: [f64; 3],
}

/// Steps until the bodies have touched and separated again, or stayed in contact for
/// 100,000 steps (100 contact times at the validation time steps): a fully plastic
/// impact, e = 0, never separates but creeps out ever more slowly (v ~ d^(5/4) for the
/// overdamped Hertz dashpot), and its velocity then is what is reported. `overlap` gives
/// the current overlap from the state (particles ordered by id).
pub(crate) fn impact(
    scene: &Scene,
    device: DeviceChoice,
    overlap: impl Fn(&blaze_host::world::HostState) -> f64,
) -> Result<Impact, Error> {
    let world = World::from_scene(scene, &WorldOptions { allow_large_dt: true })?;
    let dt = scene.dt;
    let mut sim = Simulation::new(world, Backend::open(device)?)?;
    sim.stage_timing = false;
    let mut out = Impact::default();
    let mut touched = false;
    for _ in 0..2_000_000 {
        sim.step()?;
        let st = sim.state()?;
        let d = overlap(&st);
        let stuck = out.contact_time > 100_000.0 * dt;
        if d > 0.0 && !stuck {
            touched = true;
            out.contact_time += dt;
            out.max_overlap = out.max_overlap.max(d);
            let f = st.force[0];
            let fm = ((f[0] as f64).powi(2) + (f[1] as f64).powi(2) + (f[2] as f64).powi(2)).sqrt();
            out.max_force = out.max_force.max(fm);
        } else if touched {
            let v3 = |a: [Real; 4]| [a[0] as f64, a[1] as f64, a[2] as f64];
            out.v = v3(st.vel[0]);
            out.w = v3(st.omega[0]);
            if st.len() > 1 {
                out.v1 = v3(st.vel[1]);
                out.w1 = v3(st.omega[1]);
            }
            return Ok(out);
        }
    }
    Err(Error::Physics(format!(
        "validation scene {:?}: the impact did not finish (touched: {touched}, max overlap {:.3e} m)",
        scene.name, out.max_overlap
    )))
}

pub(crate) fn sphere_pair_overlap(r: f64) -> impl Fn(&blaze_host::world::HostState) -> f64 {
    move |s| {
        let d: f64 = (0..3).map(|k| (s.pos[1][k] as f64 - s.pos[0][k] as f64).powi(2)).sum::<f64>().sqrt();
        2.0 * r - d
    }
}

pub(crate) fn sphere_floor_overlap(r: f64) -> impl Fn(&blaze_host::world::HostState) -> f64 {
    move |s| r - s.pos[0][2] as f64
}

/// Hertz closed forms: (d_max, F_max, t_c) for effective modulus, radius, mass and speed.
pub(crate) fn hertz_closed_form(e_eff: f64, r_eff: f64, m_eff: f64, v: f64) -> (f64, f64, f64) {
    let d = (15.0 * m_eff * v * v / (16.0 * e_eff * r_eff.sqrt())).powf(0.4);
    let f = 4.0 / 3.0 * e_eff * r_eff.sqrt() * d.powf(1.5);
    (d, f, 2.9433 * d / v)
}

/// Chung & Ooi test 1: two identical spheres, head on at +-10 m/s, elastic.
fn test1(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let r = 0.010;
    for (m, d_ref, f_ref, t_ref) in [(GLASS, 274.1e-6, 10.70e3, 40.34e-6), (LIMESTONE, 368.3e-6, 7.108e3, 54.2e-6)] {
        let dt = t_ref / 1000.0;
        let parts = format!(
            r#"{{"particle_type": "s", "position": [0, 0, 0], "velocity": [10, 0, 0]}},
               {{"particle_type": "s", "position": [{}, 0, 0], "velocity": [-10, 0, 0]}}"#,
            2.0 * r + 2e-5
        );
        let im = impact(&hertz_scene(m, r, 1.0, 0.0, dt, None, &parts), device, sphere_pair_overlap(r))?;
        let n = format!("chung_ooi_test1_{}", m.name);
        // 0.5%: dt = t_c/1000 resolves the peak to ~1e-6; f32 positions near 2 cm carry
        // ~1e-9 m of rounding, 0.4% of a 270 um overlap in the worst case.
        out.push(Case::rel(format!("{n}_max_overlap"), "m", im.max_overlap, d_ref, 0.005));
        out.push(Case::rel(format!("{n}_max_force"), "N", im.max_force, f_ref, 0.005));
        // 1%: the contact time is counted in steps (0.1%) and rounded in the publication.
        out.push(Case::rel(format!("{n}_contact_time"), "s", im.contact_time, t_ref, 0.01));
    }
    Ok(())
}

/// Chung & Ooi test 2: sphere onto a rigid plane at 0.2 m/s, elastic.
fn test2(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let r = 0.10;
    for (m, d_ref, f_ref, t_ref) in [(AL_ALLOY, 49.72e-6, 11.37e3, 731.7e-6), (MG_ALLOY, 52.12e-6, 7.233e3, 767.1e-6)] {
        let dt = t_ref / 1000.0;
        let parts = format!(r#"{{"particle_type": "s", "position": [0, 0, {}], "velocity": [0, 0, -0.2]}}"#, r + 1e-6);
        let im = impact(&hertz_scene(m, r, 1.0, 0.0, dt, Some(None), &parts), device, sphere_floor_overlap(r))?;
        let n = format!("chung_ooi_test2_{}", m.name);
        // 1%: f32 positions at 0.1 m resolve ~7e-9 m, 0.015% of the overlap; the rest is
        // time resolution and the publication's rounding.
        out.push(Case::rel(format!("{n}_max_overlap"), "m", im.max_overlap, d_ref, 0.01));
        out.push(Case::rel(format!("{n}_max_force"), "N", im.max_force, f_ref, 0.01));
        out.push(Case::rel(format!("{n}_contact_time"), "s", im.contact_time, t_ref, 0.01));
    }
    Ok(())
}

/// Chung & Ooi test 3: sphere onto a plane at 3.9 m/s; rebound / incident speed = e.
fn test3(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, v) = (0.0025, 3.9);
    for m in [ALUMINA, CAST_IRON] {
        let e_eff = 1.0 / (2.0 * (1.0 - m.nu * m.nu) / m.e);
        let (_, _, tc) = hertz_closed_form(e_eff, r, mass(m, r), v);
        for e in [0.0, 0.2, 0.4, 0.6, 0.8, 1.0] {
            let parts =
                format!(r#"{{"particle_type": "s", "position": [0, 0, {}], "velocity": [0, 0, -{v}]}}"#, r + 1e-6);
            let s = hertz_scene(m, r, e, 0.0, tc / 1000.0, Some(Some(m)), &parts);
            let im = impact(&s, device, sphere_floor_overlap(r))?;
            // 1e-3 absolute: the issue's requirement.
            out.push(Case::new(
                format!("chung_ooi_test3_{}_e{:.1}_restitution", m.name, e),
                "rebound / incident speed",
                im.v[2] / v,
                e,
                1e-3,
            ));
        }
    }
    Ok(())
}

/// Chung & Ooi test 5: oblique impact with sliding; in gross sliding the contact point's
/// normalised tangential rebound is psi2 = psi1 - 7 and the spin R w / (mu v_n) = -5
/// (impulse mu * 2 m v_n, sphere inertia 2/5 m R^2).
fn test5(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, vn, mu) = (1e-5, 5.0, 0.3);
    for m in [STEEL, POLYETHYLENE] {
        let e_eff = 1.0 / (2.0 * (1.0 - m.nu * m.nu) / m.e);
        let (_, _, tc) = hertz_closed_form(e_eff, r, mass(m, r), vn);
        // psi1 = 9.3 ... 14: well inside gross sliding (it starts near psi1 = 4.6 here).
        for vt in [14.0, 17.5, 21.0] {
            let parts = format!(
                r#"{{"particle_type": "s", "position": [0, 0, {}], "velocity": [{vt}, 0, -{vn}]}}"#,
                r * 1.0001
            );
            let s = hertz_scene(m, r, 1.0, mu, tc / 1000.0, Some(Some(m)), &parts);
            let im = impact(&s, device, sphere_floor_overlap(r))?;
            let psi1 = vt / (mu * vn);
            // Contact point velocity at rebound: v + w x (-R z) -> v_x - w_y R.
            let psi2 = (im.v[0] - im.w[1] * r) / (mu * vn);
            let n = format!("chung_ooi_test5_{}_vt{}", m.name, vt);
            // 1%: the relations are exact for Coulomb sliding throughout the impact.
            out.push(Case::new(format!("{n}_psi2"), "v_t2 / (mu v_n1)", psi2, psi1 - 7.0, 0.01 * 7.0));
            // Sign: sliding along +x on a floor spins the sphere about +y, i.e. -5 in the
            // benchmark's convention (spin against the rebound tangential direction).
            out.push(Case::new(format!("{n}_spin"), "R w / (mu v_n1)", -im.w[1] * r / (mu * vn), -5.0, 0.05));
        }
    }
    Ok(())
}

/// Chung & Ooi test 4: alumina (R = 2.5 mm, e = 0.98, mu = 0.092) strikes a rigid plane
/// at 3.9 m/s from 5 to 85 degrees off the normal, without spin. Above the angle at which
/// the contact point would stop sliding, tan(theta) > 3.5 mu (1 + e) (32.5 degrees), it
/// slides throughout, and rigid-body impulse theory is exact: the tangential restitution
/// is `1 - mu (1 + e) / tan(theta)` and the rebound spin `R w = 2.5 mu (1 + e) v_n`. Below
/// it the result depends on the tangential compliance; there the contact point's rebound
/// speed is bounded by its incident one (no energy from the tangential spring).
fn test4(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, speed, e, mu) = (0.0025, 3.9, 0.98, 0.092);
    let m = ALUMINA;
    let e_eff = 1.0 / ((1.0 - m.nu * m.nu) / m.e);
    for deg in [5.0f64, 15.0, 25.0, 40.0, 55.0, 70.0, 85.0] {
        let th = deg.to_radians();
        let (vt, vn) = (speed * th.sin(), speed * th.cos());
        let (_, _, tc) = hertz_closed_form(e_eff, r, mass(m, r), vn);
        let parts =
            format!(r#"{{"particle_type": "s", "position": [0, 0, {}], "velocity": [{vt}, 0, -{vn}]}}"#, r + 1e-7);
        let im = impact(&hertz_scene(m, r, e, mu, tc / 1000.0, Some(None), &parts), device, sphere_floor_overlap(r))?;
        let n = format!("chung_ooi_test4_{deg:.0}deg");
        // Contact point velocity at rebound: v_x - w_y R.
        let u = im.v[0] - im.w[1] * r;
        if th.tan() > 3.5 * mu * (1.0 + e) {
            // 0.5% of the incident tangential speed: exact in gross sliding; what remains
            // is the restitution's resolution (1e-3) times mu / tan(theta) and the step.
            let et = 1.0 - mu * (1.0 + e) / th.tan();
            out.push(Case::new(format!("{n}_tangential_restitution"), "v_t2 / v_t1", im.v[0] / vt, et, 0.005));
            let w_ref = 2.5 * mu * (1.0 + e) * vn / r;
            out.push(Case::rel(format!("{n}_spin"), "w (rad/s)", im.w[1], w_ref, 0.01));
        } else {
            // |u2| <= |u1| (0.5% for the step): a stuck contact point may reverse, never
            // speed up, since the spring gives back at most what it stored.
            let excess = ((u / vt).abs() - 1.0).max(0.0);
            out.push(Case::new(format!("{n}_contact_point_speedup"), "|u2| / |u1| - 1, if > 0", excess, 0.0, 0.005));
        }
    }
    Ok(())
}

/// Normalised contact-point rebound `beta = -u2 / u1` of an impact at normal speed `vn`
/// with restitution `e` and friction `mu`, `x = 3.5 mu (1 + e) vn / |u1|`: a sphere with
/// I = 2/5 m R^2 slides throughout when x < 1 (on a plane or on another such sphere,
/// where the reduced mass cancels), and then beta = x - 1 exactly.
fn gross_sliding_beta(x: f64) -> f64 {
    x - 1.0
}

/// Chung & Ooi test 6: an aluminium-alloy sphere (R = 0.1 m, e = 0.5, mu = 0.4) falls
/// onto a rigid plane at 0.2 m/s with a spin w0 and no tangential velocity. Case set
/// x = 0.2 .. 0.95, in gross sliding (see [`gross_sliding_beta`]).
fn test6(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, vn, e, mu) = (0.1, 0.2, 0.5, 0.4);
    let m = AL_ALLOY;
    let e_eff = 1.0 / ((1.0 - m.nu * m.nu) / m.e);
    let (_, _, tc) = hertz_closed_form(e_eff, r, mass(m, r), vn);
    for x in [0.2, 0.4, 0.6, 0.8, 0.95] {
        let w0 = 3.5 * mu * (1.0 + e) * vn / (r * x);
        let parts = format!(
            r#"{{"particle_type": "s", "position": [0, 0, {}], "velocity": [0, 0, -{vn}], "angular_velocity": [0, {w0}, 0]}}"#,
            r + 1e-6
        );
        let im = impact(&hertz_scene(m, r, e, mu, tc / 1000.0, Some(None), &parts), device, sphere_floor_overlap(r))?;
        // u = v_x - w_y R before (-R w0) and after.
        let beta = -(im.v[0] - im.w[1] * r) / (-r * w0);
        // 0.01: exact in gross sliding; the restitution's 1e-3 and the step's onset
        // error enter through the impulse, x (1 + e) relative of 0.2%.
        out.push(Case::new(format!("chung_ooi_test6_x{x}_beta"), "-u2 / u1", beta, gross_sliding_beta(x), 0.01));
    }
    Ok(())
}

/// Chung & Ooi test 8: test 6's sphere, spinning, strikes a much heavier sphere (at rest)
/// head on at 0.2 m/s; in gross sliding the contact point's rebound is the plane's
/// ([`gross_sliding_beta`]), whatever the partner's size. The paper's partner has five
/// times the radius; ours four (the broad phase's size-ratio limit) and a thousand times
/// the density.
fn test8(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, vn, e, mu) = (0.1, 0.2, 0.5, 0.4);
    let m = AL_ALLOY;
    let big = Mat { name: "al_alloy_heavy", rho: 1000.0 * m.rho, ..m };
    let e_eff = 1.0 / (2.0 * (1.0 - m.nu * m.nu) / m.e);
    let (_, _, tc) = hertz_closed_form(e_eff, r * 4.0 * r / (5.0 * r), mass(m, r), vn);
    for x in [0.2, 0.5, 0.8, 0.95] {
        let w0 = 3.5 * mu * (1.0 + e) * vn / (r * x);
        let json = format!(
            r#"{{"name": "validation_test8", "gravity": [0, 0, 0], "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
            "materials": [{{"name": "m", "density": {}, "youngs_modulus": {:e}, "poisson_ratio": {}}},
                          {{"name": "big", "density": {}, "youngs_modulus": {:e}, "poisson_ratio": {}}}],
            "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r}, "material": "m"}},
                               {{"name": "b", "shape": "sphere", "radius": {}, "material": "big"}}],
            "interactions": [{{"materials": ["m", "m"], "model": "hertz_mindlin", "restitution": {e}, "friction": {mu}}},
                             {{"materials": ["m", "big"], "model": "hertz_mindlin", "restitution": {e}, "friction": {mu}}},
                             {{"materials": ["big", "big"], "model": "hertz_mindlin", "restitution": {e}, "friction": {mu}}}],
            "fill": [{{"kind": "explicit", "particles": [
                {{"particle_type": "s", "position": [0, 0, 0], "velocity": [{vn}, 0, 0], "angular_velocity": [0, 0, {w0}]}},
                {{"particle_type": "b", "position": [{}, 0, 0]}}]}}]}}"#,
            m.rho,
            m.e,
            m.nu,
            big.rho,
            big.e,
            big.nu,
            4.0 * r,
            5.0 * r + 1e-6,
            dt = tc / 1000.0
        );
        let s = Scene::from_json_str(&json).expect("valid");
        let overlap = move |st: &blaze_host::world::HostState| {
            let d: f64 = (0..3).map(|k| (st.pos[1][k] as f64 - st.pos[0][k] as f64).powi(2)).sum::<f64>().sqrt();
            5.0 * r - d
        };
        let im = impact(&s, device, overlap)?;
        // Relative contact-point velocity along y: (v0 + w0 x r0) - (v1 + w1 x r1) with
        // r0 = +R x, r1 = -4R x: v0_y + w0_z R - v1_y + w1_z 4R.
        let u = |v0: [f64; 3], w0z: f64, v1: [f64; 3], w1z: f64| v0[1] + w0z * r - v1[1] + w1z * 4.0 * r;
        let u1 = u([0.0; 3], w0, [0.0; 3], 0.0);
        let beta = -u(im.v, im.w[2], im.v1, im.w1[2]) / u1;
        // 0.01, as in test 6.
        out.push(Case::new(format!("chung_ooi_test8_x{x}_beta"), "-u2 / u1", beta, gross_sliding_beta(x), 0.01));
    }
    Ok(())
}

/// Chung & Ooi test 7: equal and opposite spins, head on at +-0.2 m/s: the contact points
/// move together, so there is no tangential force, the spins stay and nothing moves sideways.
fn test7(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let r = 0.01;
    let w = 50.0;
    let parts = format!(
        r#"{{"particle_type": "s", "position": [0, 0, 0], "velocity": [0.2, 0, 0], "angular_velocity": [0, 0, {w}]}},
           {{"particle_type": "s", "position": [{}, 0, 0], "velocity": [-0.2, 0, 0], "angular_velocity": [0, 0, -{w}]}}"#,
        2.0 * r + 1e-6
    );
    let e_eff = 1.0 / (2.0 * (1.0 - AL_ALLOY.nu.powi(2)) / AL_ALLOY.e);
    let (_, _, tc) = hertz_closed_form(e_eff, r / 2.0, mass(AL_ALLOY, r) / 2.0, 0.4);
    let im = impact(&hertz_scene(AL_ALLOY, r, 0.5, 0.4, tc / 500.0, None, &parts), device, sphere_pair_overlap(r))?;
    // Exactly zero in exact arithmetic; 1e-6 allows f32 rounding of the contact geometry.
    out.push(Case::new("chung_ooi_test7_tangential_rebound", "v_y (m/s)", im.v[1], 0.0, 1e-6));
    out.push(Case::new("chung_ooi_test7_spin_1", "w_z (rad/s)", im.w[2], w, 1e-4 * w));
    out.push(Case::new("chung_ooi_test7_spin_2", "w_z (rad/s)", im.w1[2], -w, 1e-4 * w));
    out.push(Case::rel("chung_ooi_test7_normal_restitution", "rebound / incident speed", -im.v[0] / 0.2, 0.5, 0.01));
    Ok(())
}

/// Linear spring-dashpot: restitution, contact time and peak overlap of a sphere-wall
/// collision against the damped-oscillator closed forms. The normal force is clamped: it
/// reaches zero at `tau / omega_0` ([`blaze_host::damping::linear_restitution`]), when the
/// overlap is still `2 zeta e v / omega_0`, which the sphere leaves at `e v`, so the
/// overlap lasts `(tau + 2 zeta) / omega_0`.
fn linear_closed_form(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, rho, k, e, v): (f64, f64, f64, f64, f64) = (0.005, 2500.0, 1.0e4, 0.5, 0.5);
    let m = rho * 4.0 / 3.0 * PI * r.powi(3);
    let (zeta, tau) = blaze_host::damping::linear_damping(e, false);
    let w0 = (k / m).sqrt();
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let tc = (tau + 2.0 * zeta) / w0;
    let t_peak = ((1.0 - zeta * zeta).sqrt() / zeta).atan() / wd;
    let d_peak = v / wd * (-zeta * w0 * t_peak).exp() * (wd * t_peak).sin();
    let json = format!(
        r#"{{"name": "linear", "gravity": [0, 0, 0], "dt": {:e}, "duration": 1.0,
        "materials": [{{"name": "m", "density": {rho}}}, {{"name": "w", "density": 1000}}],
        "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": {k}, "restitution": {e}, "friction": 0}},
                         {{"materials": ["m", "w"], "stiffness": {k}, "restitution": {e}, "friction": 0}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}}],
        "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "s", "position": [0, 0, {}], "velocity": [0, 0, -{v}]}}]}}]}}"#,
        tc / 1000.0,
        r + 1e-6
    );
    let s = Scene::from_json_str(&json).expect("valid");
    let im = impact(&s, device, sphere_floor_overlap(r))?;
    // 0.5% at dt = t_c/1000 (first-order onset effects are ~0.1%).
    out.push(Case::rel("linear_sphere_wall_restitution", "rebound / incident speed", im.v[2] / v, e, 0.005));
    out.push(Case::rel("linear_sphere_wall_contact_time", "s", im.contact_time, tc, 0.005));
    out.push(Case::rel("linear_sphere_wall_peak_overlap", "m", im.max_overlap, d_peak, 0.005));
    Ok(())
}

/// A sphere sliding on a plane reaches pure rolling at t = 2 v0 / (7 mu g), v = 5/7 v0.
fn sliding_to_rolling(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (r, rho, k, mu, g, v0): (f64, f64, f64, f64, f64, f64) = (0.005, 2500.0, 1.0e5, 0.3, 9.81, 1.0);
    let m = rho * 4.0 / 3.0 * PI * r.powi(3);
    let dt = 1e-5;
    let json = format!(
        r#"{{"name": "rolling", "gravity": [0, 0, -{g}], "dt": {dt:e}, "duration": 1.0,
        "materials": [{{"name": "m", "density": {rho}}}, {{"name": "w", "density": 1000}}],
        "particle_types": [{{"name": "s", "shape": "sphere", "radius": {r}, "material": "m"}}],
        "interactions": [{{"materials": ["m", "m"], "stiffness": {k}, "restitution": 0.5, "friction": {mu}}},
                         {{"materials": ["m", "w"], "stiffness": {k}, "restitution": 0.5, "friction": {mu}}}],
        "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}}],
        "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "s", "position": [0, 0, {}], "velocity": [{v0}, 0, 0]}}]}}]}}"#,
        r - m * g / k
    );
    let s = Scene::from_json_str(&json).expect("valid");
    let world = World::from_scene(&s, &WorldOptions::default())?;
    let mut sim = Simulation::new(world, Backend::open(device)?)?;
    sim.stage_timing = false;
    let t_roll = 2.0 * v0 / (7.0 * mu * g);
    let mut t_found = f64::NAN;
    for step in 1..=((1.5 * t_roll / dt) as u64) {
        sim.step()?;
        let st = sim.state()?;
        let slip = st.vel[0][0] as f64 - st.omega[0][1] as f64 * r;
        if t_found.is_nan() && slip.abs() < 1e-3 * v0 {
            t_found = step as f64 * dt;
        }
    }
    let v = sim.state()?.vel[0][0] as f64;
    // 1% (the issue's tolerance).
    out.push(Case::rel("analytic_sliding_sphere_rolling_time", "s", t_found, t_roll, 0.01));
    out.push(Case::rel("analytic_sliding_sphere_rolling_speed", "m/s", v, 5.0 / 7.0 * v0, 0.01));
    Ok(())
}

/// A cube (10 mm, mu = 0.5) resting flat on an incline, gravity tilted by theta: below the
/// friction angle it stays, above it slides with a = g (sin theta - mu cos theta).
fn block_on_incline(device: DeviceChoice, out: &mut Vec<Case>) -> Result<(), Error> {
    let (mu, g, dt) = (0.5f64, 9.81f64, 5e-6);
    let run = |theta_deg: f64| -> Result<(f64, f64), Error> {
        let th = theta_deg.to_radians();
        let json = format!(
            r#"{{"name": "incline", "gravity": [{}, 0, {}], "dt": {dt:e}, "duration": 1.0, "integrator": "velocity_verlet",
            "materials": [{{"name": "m", "density": 2500}}],
            "particle_types": [{{"name": "cube", "shape": "polyhedron", "polyhedron": "cube", "radius": {}, "material": "m"}}],
            "interactions": [{{"materials": ["m", "m"], "stiffness": 1e5, "restitution": 0.3, "friction": {mu}}}],
            "walls": [{{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "m"}}],
            "fill": [{{"kind": "explicit", "particles": [{{"particle_type": "cube", "position": [0, 0, 0.00505]}}]}}]}}"#,
            g * th.sin(),
            -g * th.cos(),
            0.005 * 3f64.sqrt()
        );
        let s = Scene::from_json_str(&json).expect("valid");
        let world = World::from_scene(&s, &WorldOptions::default())?;
        let mut sim = Simulation::new(world, Backend::open(device)?)?;
        sim.stage_timing = false;
        // Land and load the contact for 0.02 s, then measure over 0.1 s.
        sim.run_steps((0.02 / dt) as u64)?;
        let s0 = sim.state()?;
        sim.run_steps((0.1 / dt) as u64)?;
        let s1 = sim.state()?;
        Ok(((s1.vel[0][0] - s0.vel[0][0]) as f64 / 0.1, (s1.pos[0][0] - s0.pos[0][0]) as f64))
    };
    // Below the friction angle (20 < 26.6 degrees): the static spring stretches by
    // m g sin / k_t = 0.3 um and holds; 1 um bounds the creep over 0.1 s.
    let (_, dx) = run(20.0)?;
    out.push(Case::new("analytic_cube_on_incline_20deg_creep", "m", dx.abs(), 0.0, 1e-6));
    // Above it (35 degrees): 2% (the issue's tolerance).
    let (a, _) = run(35.0)?;
    let th = 35f64.to_radians();
    out.push(Case::rel(
        "analytic_cube_on_incline_35deg_acceleration",
        "m/s^2",
        a,
        g * (th.sin() - mu * th.cos()),
        0.02,
    ));
    Ok(())
}

/// Runs every case on `device`.
pub fn run_validation(device: DeviceChoice) -> Result<Vec<Case>, Error> {
    let mut out = Vec::new();
    test1(device, &mut out)?;
    test2(device, &mut out)?;
    test3(device, &mut out)?;
    test4(device, &mut out)?;
    test5(device, &mut out)?;
    test6(device, &mut out)?;
    test7(device, &mut out)?;
    test8(device, &mut out)?;
    linear_closed_form(device, &mut out)?;
    sliding_to_rolling(device, &mut out)?;
    block_on_incline(device, &mut out)?;
    Ok(out)
}

/// A readable table of the cases.
pub fn table(cases: &[Case]) -> String {
    let mut s = format!("{:<52} {:>13} {:>13} {:>11}  {}\n", "case", "value", "reference", "tolerance", "result");
    for c in cases {
        s += &format!(
            "{:<52} {:>13.5e} {:>13.5e} {:>11.2e}  {}\n",
            c.name,
            c.value,
            c.reference,
            c.tolerance,
            if c.pass { "pass" } else { "FAIL" }
        );
    }
    let failed = cases.iter().filter(|c| !c.pass).count();
    s += &format!("{} passed, {} failed\n", cases.len() - failed, failed);
    s
}
