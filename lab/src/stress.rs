//! `blaze stress`: stability stress tests. Each case drives a small scene through the same
//! pipeline as any run, on the chosen backend, into a regime where a DEM code typically
//! breaks, and checks that it either stays physical or is stopped by the guards before the
//! output becomes unphysical:
//!
//! 1. time-step sweep past the critical step, per integrator, on a dense bed in a box, and
//!    the loader's refusal of `dt > t_c/10`;
//! 2. impacts up to 100 m/s (sphere on a wall, two spheres head on): no tunnelling, the
//!    rebound speed, and the guard (not tunnelling) when the contact is too soft;
//! 3. a bed with a 1000:1 stiffness and 4:1 size contrast settling at `t_c/20`;
//! 4. a frictionless elastic gas: total-energy drift of each integrator;
//! 5. translation invariance: the same scenes 1 km from the origin.
//!
//! Limits are stated per case with their reasoning; they come from the physics and the
//! numerics, not from our own output. `quick` shortens the runs (the test suite runs it on
//! the CPU); the full variant is `blaze stress --full`.

use blaze_kernels::math::Real;
use std::f64::consts::PI;

use serde::Serialize;

use blaze_host::backend::{Backend, DeviceChoice};
use blaze_host::error::Error;
use blaze_host::scene::{unit_interval, Scene, SplitMix64};
use blaze_host::sim::{Simulation, MAX_OVERLAP_RATIO};
use blaze_host::world::{HostState, World, WorldOptions};

/// One named number a case measured.
#[derive(Clone, Debug, Serialize)]
pub struct Measured {
    /// What it is, with its unit.
    pub name: String,
    /// The value (NaN / infinite values are written as `null` in JSON).
    pub value: f64,
}

/// One stress-test result.
#[derive(Clone, Debug, Serialize)]
pub struct StressCase {
    /// Short identifier, e.g. `dt_sweep_velocity_verlet`.
    pub name: String,
    /// What was checked, in words (including how `value` is compared with `limit`).
    pub checked: String,
    /// The headline measured value.
    pub value: f64,
    /// The limit `value` is held to (an upper bound unless `checked` says otherwise).
    pub limit: f64,
    /// Further measured numbers.
    pub measured: Vec<Measured>,
    /// The check held.
    pub pass: bool,
    /// A known limitation of the engine this case documents: it is expected to fail
    /// until the limitation is removed (the test suite prints it instead of asserting).
    pub expected_failure: bool,
    /// How each run ended, and anything else worth reading.
    pub notes: String,
}

impl StressCase {
    fn new(name: impl Into<String>, checked: impl Into<String>, value: f64, limit: f64, pass: bool) -> StressCase {
        StressCase {
            name: name.into(),
            checked: checked.into(),
            value,
            limit,
            measured: Vec::new(),
            pass: pass && !value.is_nan(),
            expected_failure: false,
            notes: String::new(),
        }
    }
    fn with(mut self, name: &str, value: f64) -> StressCase {
        self.measured.push(Measured { name: name.into(), value });
        self
    }
    fn note(mut self, notes: impl Into<String>) -> StressCase {
        self.notes = notes.into();
        self
    }
}

// ---------------------------------------------------------------------------------------
// Scene text and running.

const INTEGRATORS: [&str; 3] = ["forward_euler", "symplectic_euler", "velocity_verlet"];

/// One linear interaction: materials, stiffness (N/m), restitution, friction.
type Contact<'a> = (&'a str, &'a str, f64, f64, f64);

/// A scene as JSON text (every number written so that it parses back to the same f64).
#[allow(clippy::too_many_arguments)]
fn scene_json(
    name: &str,
    gravity: [f64; 3],
    dt: f64,
    integrator: &str,
    materials: &[(&str, f64)],
    types: &[(&str, f64, &str)],
    contacts: &[Contact],
    walls: &str,
    fill: &str,
) -> String {
    let mats: Vec<String> =
        materials.iter().map(|(n, rho)| format!(r#"{{"name": "{n}", "density": {rho:e}}}"#)).collect();
    let types: Vec<String> = types
        .iter()
        .map(|(n, r, m)| format!(r#"{{"name": "{n}", "shape": "sphere", "radius": {r:e}, "material": "{m}"}}"#))
        .collect();
    let ints: Vec<String> = contacts
        .iter()
        .map(|(a, b, k, e, mu)| {
            format!(r#"{{"materials": ["{a}", "{b}"], "stiffness": {k:e}, "restitution": {e:e}, "friction": {mu:e}}}"#)
        })
        .collect();
    format!(
        r#"{{"name": "{name}", "gravity": [{:e}, {:e}, {:e}], "dt": {dt:e}, "duration": 1.0, "integrator": "{integrator}",
        "materials": [{}], "particle_types": [{}], "interactions": [{}], "walls": [{walls}], "fill": [{fill}]}}"#,
        gravity[0],
        gravity[1],
        gravity[2],
        mats.join(", "),
        types.join(", "),
        ints.join(", ")
    )
}

fn box_wall(lo: [f64; 3], hi: [f64; 3], material: &str) -> String {
    format!(
        r#"{{"kind": "box", "min": [{:e}, {:e}, {:e}], "max": [{:e}, {:e}, {:e}], "material": "{material}"}}"#,
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    )
}

fn explicit(particles: &[(&str, [f64; 3], [f64; 3])]) -> String {
    let ps: Vec<String> = particles
        .iter()
        .map(|(t, x, v)| {
            format!(
                r#"{{"particle_type": "{t}", "position": [{:e}, {:e}, {:e}], "velocity": [{:e}, {:e}, {:e}]}}"#,
                x[0], x[1], x[2], v[0], v[1], v[2]
            )
        })
        .collect();
    format!(r#"{{"kind": "explicit", "particles": [{}]}}"#, ps.join(", "))
}

fn parse(json: &str) -> Result<Scene, Error> {
    Ok(Scene::from_json_str(json)?)
}

fn world(json: &str) -> Result<World, Error> {
    World::from_scene(&parse(json)?, &WorldOptions { allow_large_dt: true })
}

fn sim(world: World, device: DeviceChoice) -> Result<Simulation, Error> {
    let mut s = Simulation::new(world, Backend::open(device)?)?;
    s.stage_timing = false;
    Ok(s)
}

fn finite(s: &HostState) -> bool {
    s.pos.iter().chain(&s.vel).chain(&s.omega).all(|a| a[..3].iter().all(|c| c.is_finite()))
}

/// Index of a particle whose centre is not strictly inside the box `lo..hi`.
fn outside(s: &HostState, lo: [f64; 3], hi: [f64; 3]) -> Option<usize> {
    (0..s.len()).find(|&k| !(0..3).all(|d| (s.pos[k][d] as f64) > lo[d] && (s.pos[k][d] as f64) < hi[d]))
}

/// Known limitations of the engine that the dt sweep exposes. Set one to `false` once it is
/// fixed, and the sweep asserts those runs again.
///
/// Was: the overlap of step n was checked only at the start of step n + 1, so step n's
/// state, already past the limit, was returned as good. Fixed: states are checked
/// (`Simulation::check_state`) before they are looked at or written.
const KNOWN_LATE_OVERLAP_CHECK: bool = false;
/// Was: a sphere driven through a wall by more than its radius in one step no longer
/// touched that one-sided plane, and no guard saw it leave the box. Fixed: a centre behind
/// a plane counts as an overlap of more than a radius (`force::force_particle`).
const KNOWN_WALL_TUNNELLING: bool = false;

/// How a run broke the rules of the dt sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Violation {
    None,
    /// See [`KNOWN_LATE_OVERLAP_CHECK`].
    LateCheck,
    /// See [`KNOWN_WALL_TUNNELLING`].
    Tunnelling,
    /// Anything else: NaN in the output, another error, a guard message without step and particle.
    Other,
}

impl Violation {
    fn known(self) -> bool {
        match self {
            Violation::None => true,
            Violation::LateCheck => KNOWN_LATE_OVERLAP_CHECK,
            Violation::Tunnelling => KNOWN_WALL_TUNNELLING,
            Violation::Other => false,
        }
    }
}

/// How a watched run ended.
#[derive(Clone, Debug, Default)]
struct Outcome {
    /// Steps completed.
    steps: u64,
    /// All requested steps ran (or the observer stopped it early) without an error.
    completed: bool,
    /// The guard's message when it stopped the run.
    guard: Option<String>,
    /// Any other error.
    other: Option<String>,
    /// First step whose output state held a NaN or infinity.
    first_nan: Option<u64>,
    /// First step whose output state had a particle outside the box, and its id.
    first_outside: Option<(u64, u32)>,
    /// That particle's centre and radius then.
    outside_at: [Real; 4],
    /// Largest overlap ratio the run saw (the guard's measure).
    max_overlap: f32,
    /// After a guard stop: the state the guard caught (what `failed_state.vtu` shows) had a
    /// non-finite value / a particle outside the box. Not output of the run; reported only.
    caught_nan: bool,
    caught_outside: bool,
}

impl Outcome {
    /// A guard message names the step and the particle.
    fn guard_message_ok(&self) -> bool {
        self.guard.as_ref().is_none_or(|m| m.starts_with("step ") && m.contains("particle "))
    }
    /// The output never became unphysical and nothing but the guard stopped the run.
    fn clean(&self) -> bool {
        self.first_nan.is_none() && self.first_outside.is_none() && self.other.is_none() && self.guard_message_ok()
    }
    /// What kind of violation the run shows, if any.
    fn violation(&self) -> Violation {
        if self.clean() {
            Violation::None
        } else if self.other.is_some() || !self.guard_message_ok() {
            Violation::Other
        } else if self.guard.is_some()
            && self.first_nan.is_none_or(|n| n == self.steps)
            && self.first_outside.is_none_or(|(n, _)| n == self.steps)
            && self.max_overlap > MAX_OVERLAP_RATIO
        {
            // Only the last state before the guard fired is bad, and its own overlap was
            // already past the limit: a check at the end of the step would have stopped it.
            Violation::LateCheck
        } else if self.first_outside.is_some() && self.first_nan.is_none() {
            Violation::Tunnelling
        } else {
            Violation::Other
        }
    }
    fn describe(&self) -> String {
        let mut s = if self.completed {
            format!("completed {} steps", self.steps)
        } else if let Some(g) = &self.guard {
            format!("guard after {} steps: {g}", self.steps)
        } else {
            format!("error after {} steps: {}", self.steps, self.other.as_deref().unwrap_or("?"))
        };
        s += &format!(", max overlap {:.3} r", self.max_overlap);
        if let Some(n) = self.first_nan {
            s += &format!(", NaN IN OUTPUT at step {n}");
        }
        if let Some((n, id)) = self.first_outside {
            let p = self.outside_at;
            s += &format!(
                ", PARTICLE {id} LEFT THE BOX at step {n} (centre [{:.4}, {:.4}, {:.4}] m, r = {} m)",
                p[0], p[1], p[2], p[3]
            );
        }
        if self.caught_nan || self.caught_outside {
            s += &format!(
                " (the caught state had{}{})",
                if self.caught_nan { " non-finite values" } else { "" },
                if self.caught_outside { " a particle outside the box" } else { "" }
            );
        }
        s
    }
}

/// Runs up to `steps` steps; every `every` steps (and at the end) the state is read back,
/// checked (finite, inside `bounds`) and handed to `observe`, which may stop the run by
/// returning `false`. Errors of the run are recorded, not returned.
fn watch(
    sim: &mut Simulation,
    steps: u64,
    every: u64,
    bounds: Option<([f64; 3], [f64; 3])>,
    mut observe: impl FnMut(u64, &HostState) -> bool,
) -> Outcome {
    let mut o = Outcome::default();
    let every = every.max(1);
    for n in 1..=steps {
        let look = n % every == 0 || n == steps;
        // As `blaze run` does before it writes anything: the last step's own status is
        // checked before its state is looked at (`Simulation::step` reads it lazily).
        match sim.step().and_then(|()| if look { sim.check_state() } else { Ok(()) }) {
            Ok(()) => o.steps = n,
            Err(Error::Unstable(m)) => {
                o.guard = Some(m);
                if let Ok(st) = sim.state() {
                    o.caught_nan = !finite(&st);
                    o.caught_outside = bounds.is_some_and(|(lo, hi)| outside(&st, lo, hi).is_some());
                }
                break;
            }
            Err(e) => {
                o.other = Some(e.to_string());
                break;
            }
        }
        if look {
            let st = match sim.state() {
                Ok(s) => s,
                Err(e) => {
                    o.other = Some(e.to_string());
                    break;
                }
            };
            if o.first_nan.is_none() && !finite(&st) {
                o.first_nan = Some(n);
            }
            if let (None, Some((lo, hi))) = (o.first_outside, bounds) {
                if let Some(k) = outside(&st, lo, hi) {
                    o.first_outside = Some((n, st.id[k]));
                    o.outside_at = st.pos[k];
                }
            }
            if !observe(n, &st) {
                break;
            }
        }
    }
    o.completed = o.guard.is_none() && o.other.is_none();
    o.max_overlap = sim.max_overlap_ratio;
    o
}

fn sphere_mass(rho: f64, r: f64) -> f64 {
    rho * 4.0 / 3.0 * PI * r.powi(3)
}

fn v3(a: [Real; 4]) -> [f64; 3] {
    [a[0] as f64, a[1] as f64, a[2] as f64]
}

// ---------------------------------------------------------------------------------------
// 1. Time-step sweep.

/// dt = t_c / divisor (a division, so that t_c/10 is exactly the loader's limit).
const SWEEP: [(f64, &str); 7] = [
    (50.0, "t_c/50"),
    (20.0, "t_c/20"),
    (10.0, "t_c/10"),
    (5.0, "t_c/5"),
    (2.0, "t_c/2"),
    (1.0, "t_c"),
    (0.5, "2 t_c"),
];

/// A dense bed: `n x n x layers` spheres of the paper's bead (r = 4 mm, 1600 kg/m^3,
/// k = 5500 N/m, e = 0.4, mu = 0.4) on a lattice with gaps of 0.05 r, a hair above the
/// floor of a box that fits it with 0.05 r to spare; they drop into contact at once.
fn bed_json(integrator: &str, dt: f64, n: usize, layers: usize) -> (String, [f64; 3], [f64; 3]) {
    let r = 0.004;
    let s = 2.05 * r;
    let m = 0.05 * r;
    let span = |k: usize| 2.0 * r + (k - 1) as f64 * s + 0.01 * r;
    let (wx, hz) = (span(n), span(layers));
    let lo = [0.0; 3];
    let hi = [wx + 2.0 * m, wx + 2.0 * m, 2.0 * (hz + 2.0 * m)];
    let fill = format!(
        r#"{{"kind": "lattice", "particle_type": "bead", "count": {}, "min": [{m:e}, {m:e}, {m:e}], "max": [{:e}, {:e}, {:e}],
            "spacing": {s:e}, "jitter": 0.5, "seed": 7}}"#,
        n * n * layers,
        m + wx,
        m + wx,
        m + hz
    );
    let json = scene_json(
        "stress_dt_sweep",
        [0.0, 0.0, -9.81],
        dt,
        integrator,
        &[("bead", 1600.0), ("wall", 7800.0)],
        &[("bead", r, "bead")],
        &[("bead", "bead", 5500.0, 0.4, 0.4), ("bead", "wall", 5500.0, 0.4, 0.4)],
        &box_wall(lo, hi, "wall"),
        &fill,
    );
    (json, lo, hi)
}

fn dt_sweep(device: DeviceChoice, quick: bool, out: &mut Vec<StressCase>) -> Result<(), Error> {
    let (n, layers, contact_times) = if quick { (4, 4, 60.0) } else { (8, 8, 300.0) };
    let tc = world(&bed_json("symplectic_euler", 1e-6, n, layers).0)?.min_contact_time;

    // The loader: dt <= t_c/10 accepted, anything above refused naming the critical step.
    let mut wrong = 0;
    let mut notes = Vec::new();
    for (div, label) in SWEEP {
        let scene = parse(&bed_json("symplectic_euler", tc / div, n, layers).0)?;
        let res = World::from_scene(&scene, &WorldOptions::default());
        let ok = match (&res, div >= 10.0) {
            (Ok(_), true) => true,
            (Err(Error::Physics(m)), false) => m.contains("critical step"),
            _ => false,
        };
        if !ok {
            wrong += 1;
            notes.push(format!(
                "{label}: {}",
                match res {
                    Ok(_) => "accepted".to_string(),
                    Err(e) => format!("refused: {e}"),
                }
            ));
        }
    }
    out.push(
        StressCase::new(
            "dt_guard_loader",
            "without allow_large_dt the loader accepts dt <= t_c/10 and refuses dt > t_c/10 with an \
             Error::Physics naming the critical step (value: dts of the sweep handled wrongly)",
            wrong as f64,
            0.0,
            wrong == 0,
        )
        .with("t_c (s)", tc)
        .note(if notes.is_empty() {
            "all 7 dts of the sweep handled as required".to_string()
        } else {
            notes.join("; ")
        }),
    );

    for integ in INTEGRATORS {
        let (mut bad, mut unexplained) = (0, 0);
        let (mut seen_late, mut seen_tunnel) = (false, false);
        let mut lines = Vec::new();
        let (mut largest_ok, mut first_guard, mut guard_step) = (f64::NAN, f64::NAN, f64::NAN);
        for (div, label) in SWEEP {
            let (f, dt) = (1.0 / div, tc / div);
            let (json, lo, hi) = bed_json(integ, dt, n, layers);
            let mut s = sim(world(&json)?, device)?;
            let steps = (contact_times / f).ceil() as u64;
            let o = watch(&mut s, steps, 1, Some((lo, hi)), |_, _| true);
            // A stable integrator at t_c/50 must complete.
            let must_complete = div >= 50.0;
            let v = if must_complete && !o.completed { Violation::Other } else { o.violation() };
            if v != Violation::None {
                bad += 1;
                unexplained += usize::from(!v.known());
                seen_late |= v == Violation::LateCheck;
                seen_tunnel |= v == Violation::Tunnelling;
            }
            if o.completed {
                largest_ok = if largest_ok.is_nan() { f } else { largest_ok.max(f) };
            } else if o.guard.is_some() && first_guard.is_nan() {
                first_guard = f;
                guard_step = o.steps as f64 + 1.0;
            }
            lines.push(format!("{label}: {}", o.describe()));
        }
        let mut c = StressCase::new(
            format!("dt_sweep_{integ}"),
            format!(
                "{} spheres settling in a box with {integ}, allow_large_dt, dt = t_c/50 ... 2 t_c, {contact_times} \
                     contact times each: every run completes with a finite state and all centres inside the box, or \
                     is stopped by the guard (naming step and particle) before a NaN or an escaped particle reaches \
                     the output; t_c/50 must complete (value: runs violating this)",
                n * n * layers
            ),
            bad as f64,
            0.0,
            bad == 0,
        )
        .with("largest completed dt / t_c", largest_ok)
        .with("smallest dt / t_c stopped by the guard", first_guard)
        .with("step at which the guard stopped it", guard_step)
        .with("violating runs not explained by a known limitation", unexplained as f64);
        let mut notes = lines.join("; ");
        if seen_late {
            notes = format!(
                "LIMITATION (late check): the overlap of step n's force stage is checked at the start of step n + 1, \
                 so step n's state, already past the limit, is returned as good. {notes}"
            );
        }
        if seen_tunnel {
            notes = format!(
                "LIMITATION (tunnelling): a sphere driven more than its radius through a wall in one step no longer \
                 touches that one-sided plane, and no guard sees it leave the box. {notes}"
            );
        }
        c.expected_failure = bad > 0 && unexplained == 0;
        out.push(c.note(notes));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// 2. High-speed impacts.

const IMPACT_R: f64 = 0.005;
const IMPACT_RHO: f64 = 2500.0;
const IMPACT_E: f64 = 0.5;

fn zeta(e: f64) -> f64 {
    let l = e.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// Contact time of a linear pair of effective mass `m` and stiffness `k` with restitution `e`.
fn linear_tc(m: f64, k: f64, e: f64) -> f64 {
    PI / ((k / m) * (1.0 - zeta(e).powi(2))).sqrt()
}

/// An impact scene: `wall` = sphere onto the plane z = 0 at `v`; else two spheres head on
/// at +-v along x, `gap` apart. `k` is the stiffness of the impact's pair.
/// In the wall scene the (unused) sphere-sphere pair gets k/2, so that its contact time,
/// which the loader's check also counts, equals the wall's.
fn impact_json(wall: bool, v: f64, k: f64, dt: f64, gap: f64) -> String {
    let r = IMPACT_R;
    if wall {
        scene_json(
            "stress_impact_wall",
            [0.0; 3],
            dt,
            "velocity_verlet",
            &[("m", IMPACT_RHO), ("w", 7800.0)],
            &[("s", r, "m")],
            &[("m", "m", 0.5 * k, IMPACT_E, 0.0), ("m", "w", k, IMPACT_E, 0.0)],
            r#"{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}"#,
            &explicit(&[("s", [0.0, 0.0, r + gap], [0.0, 0.0, -v])]),
        )
    } else {
        scene_json(
            "stress_impact_pair",
            [0.0; 3],
            dt,
            "velocity_verlet",
            &[("m", IMPACT_RHO)],
            &[("s", r, "m")],
            &[("m", "m", k, IMPACT_E, 0.0)],
            "",
            &explicit(&[("s", [0.0; 3], [v, 0.0, 0.0]), ("s", [2.0 * r + gap, 0.0, 0.0], [-v, 0.0, 0.0])]),
        )
    }
}

/// What one impact did.
struct ImpactRun {
    outcome: Outcome,
    /// Rebound speed / approach speed (NaN if it never separated).
    restitution: f64,
    /// Smallest centre height above the wall (wall) or centre distance x1 - x0 (pair), m.
    min_gap: f64,
    /// Final centre height / centre distance, m.
    final_gap: f64,
    max_overlap: f64,
}

#[allow(clippy::too_many_arguments)]
fn impact_run(
    wall: bool,
    v: f64,
    k: f64,
    dt: f64,
    gap: f64,
    device: DeviceChoice,
    loader_default: bool,
) -> Result<ImpactRun, Error> {
    let json = impact_json(wall, v, k, dt, gap);
    let opts = WorldOptions { allow_large_dt: !loader_default };
    let w = World::from_scene(&parse(&json)?, &opts)?;
    let mut s = sim(w, device)?;
    let r = IMPACT_R;
    let sep = |st: &HostState| if wall { st.pos[0][2] as f64 } else { st.pos[1][0] as f64 - st.pos[0][0] as f64 };
    let touching = |g: f64| if wall { g < r } else { g < 2.0 * r };
    let (mut min_gap, mut final_gap, mut touched, mut rest, mut max_ov) =
        (f64::INFINITY, f64::NAN, false, f64::NAN, 0.0f64);
    // Approach (0.1 r at v) + contact (<= ~1.2 t_c) + margin, with room to spare.
    let steps = 2000;
    let outcome = watch(&mut s, steps, 1, None, |_, st| {
        let g = sep(st);
        min_gap = min_gap.min(g);
        final_gap = g;
        if touching(g) {
            touched = true;
            max_ov = max_ov.max(if wall { r - g } else { 2.0 * r - g } / r);
            true
        } else if touched {
            rest = if wall { st.vel[0][2] as f64 / v } else { (st.vel[1][0] as f64 - st.vel[0][0] as f64) / (2.0 * v) };
            false
        } else {
            true
        }
    });
    Ok(ImpactRun { outcome, restitution: rest, min_gap, final_gap, max_overlap: max_ov })
}

fn impacts(device: DeviceChoice, out: &mut Vec<StressCase>) -> Result<(), Error> {
    let r = IMPACT_R;
    let m = sphere_mass(IMPACT_RHO, r);
    for wall in [true, false] {
        let what = if wall { "wall" } else { "pair" };
        for (v, phase) in [(10.0, 0.0), (30.0, 1.0 / 3.0), (100.0, 2.0 / 3.0)] {
            // Stiffness from a target peak overlap of 0.05 r: undamped d_max = v_rel sqrt(m*/k).
            let (m_eff, v_rel) = if wall { (m, v) } else { (0.5 * m, 2.0 * v) };
            let k = m_eff * v_rel * v_rel / (0.05 * r).powi(2);
            let tc = world(&impact_json(wall, v, k, 1e-9, r))?.min_contact_time;
            // The largest dt the loader accepts (t_c/10), loaded without allow_large_dt,
            // and the suggested t_c/50 for the rebound accuracy. The scenes are similar
            // (k ~ v^2, dt ~ 1/v), so each speed starts at another phase of the step grid:
            // the gap is 0.1 r plus `phase` of a t_c/10 step's travel.
            let gap = 0.1 * r + phase * v * tc / 10.0 * if wall { 1.0 } else { 2.0 };
            let a = impact_run(wall, v, k, tc / 10.0, gap, device, true)?;
            let b = impact_run(wall, v, k, tc / 50.0, gap, device, true)?;
            // Tunnelling: the centre must stay on its side (above the wall / x1 > x0) and end
            // separated. Rebound: |e_meas / e - 1| <= 10% at t_c/10 and 2% at t_c/50. A contact
            // resolved by n = t_c/dt kicks has its start and end located to within one step:
            // an O(1/n) error in the dashpot's working time, which the half-step onset
            // correction (kernels/src/force.rs) reduces to a fraction, and an O(1/n^2) error
            // of the spring's impulse. Measured over three phases of the step grid: 0.3-3.3% at
            // t_c/10, 0.1-1.0% at t_c/50 (the validation suite has < 0.8% at t_c/100). The
            // limits are 3x and 2x that; the speed itself does not enter (k ~ v^2, dt ~ 1/v).
            let sides = |x: &ImpactRun| {
                let contact = if wall { r } else { 2.0 * r };
                x.min_gap > 0.0 && x.final_gap >= contact
            };
            let ea = (a.restitution / IMPACT_E - 1.0).abs();
            let eb = (b.restitution / IMPACT_E - 1.0).abs();
            let pass = a.outcome.completed && b.outcome.completed && sides(&a) && sides(&b) && ea <= 0.10 && eb <= 0.02;
            out.push(
                StressCase::new(
                    format!("impact_{what}_{v}ms"),
                    format!(
                        "{} at {v} m/s, k = {k:.3e} N/m (peak overlap 0.05 r), e = {IMPACT_E}, velocity Verlet at t_c/10 \
                         (loaded without allow_large_dt) and t_c/50: no guard, no tunnelling ({}), separated at the end; \
                         value: |e_meas/e - 1| at t_c/10 (limit 0.10; at t_c/50 the limit is 0.02)",
                        if wall { "sphere onto a plane" } else { "two spheres head on" },
                        if wall { "centre stays above the plane" } else { "x1 - x0 stays > 0" }
                    ),
                    ea,
                    0.10,
                    pass,
                )
                .with("e_meas / e at t_c/10", a.restitution / IMPACT_E)
                .with("e_meas / e at t_c/50", b.restitution / IMPACT_E)
                .with("max overlap / r at t_c/10", a.max_overlap)
                .with("max overlap / r at t_c/50", b.max_overlap)
                .with("min centre gap / r at t_c/10", a.min_gap / r)
                .note(format!("t_c/10: {}; t_c/50: {}", a.outcome.describe(), b.outcome.describe())),
            );
        }
    }
    // Too soft for the speed (undamped peak overlap = r, damped ~0.7 r): the guard must stop
    // the run before the centre crosses the plane (a one-sided plane lets through a sphere
    // whose centre is more than a radius behind it).
    let v = 100.0;
    let k = m * v * v / r.powi(2);
    let tc = world(&impact_json(true, v, k, 1e-9, r))?.min_contact_time;
    let a = impact_run(true, v, k, tc / 10.0, 0.1 * r, device, true)?;
    let pass =
        a.outcome.guard.is_some() && a.outcome.guard_message_ok() && a.min_gap > 0.0 && a.outcome.first_nan.is_none();
    out.push(
        StressCase::new(
            "impact_wall_too_soft_guard",
            "100 m/s onto a plane with a contact that would overlap ~0.7 r: the guard stops the run (message naming \
             step and particle) while the centre is still above the plane; value: smallest centre height / r over \
             the output (must stay > 0)",
            a.min_gap / r,
            0.0,
            pass,
        )
        .with("max overlap / r", a.max_overlap)
        .note(a.outcome.describe()),
    );
    Ok(())
}

// ---------------------------------------------------------------------------------------
// 3. Stiffness and size contrast.

const E_C: f64 = 0.1;

fn contrast(device: DeviceChoice, quick: bool, out: &mut Vec<StressCase>) -> Result<(), Error> {
    // Small stiff spheres (2 mm, k_ss = 1000 K) and big soft ones (8 mm, k_bb = K), K = 1000
    // N/m, 2500 kg/m^3, e = 0.1, mu = 0.3. Per-body stiffnesses 2K and 2000K in series give
    // the mixed pair 2K * 2000K / 2002K and the walls (rigid) 2K and 2000K. The stiffest,
    // lightest pair is small-small: t_c = 2.5e-5 s against 6 ms for big-big (ratio 250).
    let (rs, rb, kk): (f64, f64, f64) = (0.002, 0.008, 1000.0);
    let k_mix = 2.0 * kk * 2000.0 * kk / (2002.0 * kk);
    let contacts = [
        ("soft", "soft", kk, E_C, 0.3),
        ("stiff", "stiff", 1000.0 * kk, E_C, 0.3),
        ("soft", "stiff", k_mix, E_C, 0.3),
        ("soft", "wall", 2.0 * kk, E_C, 0.3),
        ("stiff", "wall", 2000.0 * kk, E_C, 0.3),
    ];
    // Box: 3 x 3 big spheres per layer; layers big / small / small ... / big, 0.05 r gaps.
    let sb = 2.05 * rb;
    let w = 2.0 * rb + 2.0 * sb + 0.01 * rb + 0.1 * rb;
    let big_layers = if quick { 2 } else { 4 };
    let ss = 2.05 * rs;
    let small_per_axis = (((w - 0.2 * rb - 2.0 * rs) / ss) + 1e-9).floor() as usize + 1;
    let small_layers = if quick { 2 } else { 4 };
    let mut fills = Vec::new();
    let mut z = 0.05 * rb;
    let (mut n_big, mut n_small) = (0, 0);
    for layer in 0..big_layers {
        let h = 2.0 * rb + 0.01 * rb;
        fills.push(format!(
            r#"{{"kind": "lattice", "particle_type": "big", "count": 9, "min": [{m:e}, {m:e}, {z:e}], "max": [{x:e}, {x:e}, {zt:e}],
                "spacing": {sb:e}, "jitter": 0.5, "seed": {seed}}}"#,
            m = 0.05 * rb,
            x = w - 0.05 * rb,
            zt = z + h,
            seed = 11 + layer
        ));
        n_big += 9;
        z += h + 0.05 * rb;
        if layer + 1 < big_layers {
            let h = 2.0 * rs + (small_layers - 1) as f64 * ss + 0.01 * rs;
            let count = small_per_axis * small_per_axis * small_layers;
            fills.push(format!(
                r#"{{"kind": "lattice", "particle_type": "small", "count": {count}, "min": [{m:e}, {m:e}, {z:e}], "max": [{x:e}, {x:e}, {zt:e}],
                    "spacing": {ss:e}, "jitter": 0.5, "seed": {seed}}}"#,
                m = 0.1 * rb,
                x = w - 0.1 * rb,
                zt = z + h,
                seed = 31 + layer
            ));
            n_small += count;
            z += h + 0.05 * rb;
        }
    }
    let (lo, hi) = ([0.0; 3], [w, w, 2.0 * z]);
    let json_at = |dt: f64| {
        scene_json(
            "stress_contrast",
            [0.0, 0.0, -9.81],
            dt,
            "symplectic_euler",
            &[("soft", 2500.0), ("stiff", 2500.0), ("wall", 7800.0)],
            &[("small", rs, "stiff"), ("big", rb, "soft")],
            &contacts,
            &box_wall(lo, hi, "wall"),
            &fills.join(", "),
        )
    };
    let tc = world(&json_at(1e-7))?.min_contact_time;
    let dt = tc / 20.0;
    let w0 = World::from_scene(&parse(&json_at(dt))?, &WorldOptions::default())?;
    let masses = w0.type_mass.clone();
    let tc_big = linear_tc(0.5 * masses[1], kk, E_C);
    let mut s = sim(w0, device)?;
    // Settling time: the layers drop 0.05 r_b into contact (~13 ms), the small spheres rain
    // through the holes of the big layers, and the soft big-big contacts (t_c = 6 ms) ring
    // down: 40 (quick) or 80 of their contact times.
    let t_end = if quick { 40.0 } else { 80.0 } * tc_big;
    let steps = (t_end / dt).ceil() as u64;
    let every = (steps / 200).max(1);
    let energy = |st: &HostState, ke: f64, rot: f64| -> f64 {
        let pe: f64 = (0..st.len()).map(|k| masses[st.type_of(k)] * 9.81 * st.pos[k][2] as f64).sum();
        ke + rot + pe
    };
    let w_ref = s.world.clone();
    let st0 = s.state()?;
    let e0 = energy(&st0, 0.0, 0.0);
    let (mut peak, mut late_ke, mut late_n, mut last_e) = (0.0f64, 0.0f64, 0u32, e0);
    let o = watch(&mut s, steps, every, Some((lo, hi)), |n, st| {
        let (ke, rot) = w_ref.kinetic_energy(st);
        peak = peak.max(ke + rot);
        if n * 10 > steps * 9 {
            late_ke += ke + rot;
            late_n += 1;
        }
        last_e = energy(st, ke, rot);
        true
    });
    let ke_ratio = late_ke / late_n.max(1) as f64 / peak;
    // Bounds: the guard must not fire. Overlap / smaller radius <= 0.25 (half the guard's
    // limit): the static loads are ~0.02 r_s (a small sphere under a big one) and ~0.02 r_b
    // (a big one on the floor); the largest overlaps come from big spheres landing on small
    // ones that are held in place: d = v sqrt(m_b / k_mix) = 0.8 r_s per m/s, and landing
    // speeds stay below 0.3 m/s (drops of at most a few mm, as the small spheres rain
    // through the holes of the big layers); an integration instability would instead run
    // away to the guard. Kinetic (+ rotational) energy averaged over the last tenth of the
    // run < 5% of its peak: e = 0.1 takes 99% of the energy of every bounce, so what is left
    // after 40 soft contact times is the creep of spheres rolling into place (frictional,
    // no rolling resistance), not rebounds (3.1% in the quick run with the normal force
    // clamped at zero, 2.0% with the raw force, whose pull held the spheres back); a bed
    // the contrast made unstable gains energy instead. Total energy (kinetic + gravity)
    // must end below its start.
    let ov_limit = 0.25;
    let pass = o.completed && o.clean() && (o.max_overlap as f64) <= ov_limit && ke_ratio < 0.05 && last_e < e0;
    out.push(
        StressCase::new(
            "contrast_1000_to_1_size_4_to_1",
            format!(
                "{n_big} big soft (r = 8 mm, K = {kk} N/m) and {n_small} small stiff (2 mm, 1000 K) spheres settling \
                 under gravity, symplectic Euler at dt = t_c/20 of the small-small pair ({dt:.3e} s, loaded without \
                 allow_large_dt), {steps} steps ({t_end:.3} s), e = {E_C}, mu = 0.3: the guard does not fire, all \
                 centres stay in the box, kinetic energy over the last tenth of the run < 5% of its peak, total \
                 energy decreases; value: max overlap / smaller radius (limit {ov_limit})"
            ),
            o.max_overlap as f64,
            ov_limit,
            pass,
        )
        .with("kinetic energy over the last tenth / peak", ke_ratio)
        .with("total energy end - start (J)", last_e - e0)
        .with("t_c small-small (s)", tc)
        .with("t_c big-big (s)", tc_big)
        .note(o.describe()),
    );
    Ok(())
}

// ---------------------------------------------------------------------------------------
// 4. Elastic gas.

const GAS_K: f64 = 1.0e4;
const GAS_R: f64 = 0.005;
const GAS_L: f64 = 0.1;

/// 125 spheres (r = 5 mm, 2500 kg/m^3, 6.5% solids) on a 5^3 lattice in a 0.1 m box, random
/// velocity components in [-1, 1] m/s, e = 1, mu = 0, no gravity, k = 1e4 N/m everywhere.
fn gas_json(integrator: &str, dt: f64) -> String {
    let mut rng = SplitMix64::new(2024);
    let mut ps = Vec::new();
    let h = GAS_L / 5.0;
    for i in 0..125 {
        let x = [(i % 5) as f64, ((i / 5) % 5) as f64, (i / 25) as f64].map(|c| (c + 0.5) * h);
        let v = [0; 3].map(|_| 2.0 * unit_interval(&mut rng) - 1.0);
        ps.push(("s", x, v));
    }
    scene_json(
        "stress_elastic_gas",
        [0.0; 3],
        dt,
        integrator,
        &[("m", 2500.0), ("w", 7800.0)],
        &[("s", GAS_R, "m")],
        &[("m", "m", GAS_K, 1.0, 0.0), ("m", "w", GAS_K, 1.0, 0.0)],
        &box_wall([0.0; 3], [GAS_L; 3], "w"),
        &explicit(&ps),
    )
}

/// Total energy (kinetic + spring potential) of the gas, in f64. `half_kick`: the stored
/// velocity is the leapfrog one (symplectic Euler), half a step behind the positions; it is
/// brought to the positions' time with the stored force, `v + F/m dt/2`.
fn gas_energy(w: &World, st: &HostState, half_kick: Option<f64>) -> f64 {
    let n = st.len();
    let mut e = 0.0;
    for i in 0..n {
        let t = st.type_of(i);
        let m = w.type_mass[t];
        let mut v = v3(st.vel[i]);
        if let Some(dt) = half_kick {
            let f = v3(st.force[i]);
            for d in 0..3 {
                v[d] += f[d] / m * 0.5 * dt;
            }
        }
        e += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        let xi = v3(st.pos[i]);
        let ri = st.pos[i][3] as f64;
        for j in i + 1..n {
            let xj = v3(st.pos[j]);
            let d = ((xi[0] - xj[0]).powi(2) + (xi[1] - xj[1]).powi(2) + (xi[2] - xj[2]).powi(2)).sqrt();
            let depth = ri + st.pos[j][3] as f64 - d;
            if depth > 0.0 {
                e += 0.5 * GAS_K * depth * depth;
            }
        }
        for (p, nrm) in &w.planes {
            let dist = (0..3).map(|d| nrm[d] * (xi[d] - p[d])).sum::<f64>();
            if dist < ri && dist > -ri {
                e += 0.5 * GAS_K * (ri - dist).powi(2);
            }
        }
    }
    e
}

fn elastic_gas(device: DeviceChoice, quick: bool, out: &mut Vec<StressCase>) -> Result<(), Error> {
    let tc = world(&gas_json("velocity_verlet", 1e-6))?.min_contact_time;
    let dt = tc / 50.0;
    for integ in INTEGRATORS {
        let steps: u64 = match (integ, quick) {
            ("forward_euler", true) => 10_000,
            ("forward_euler", false) => 100_000,
            (_, true) => 100_000,
            (_, false) => 1_000_000,
        };
        let w = World::from_scene(&parse(&gas_json(integ, dt))?, &WorldOptions::default())?;
        let wr = w.clone();
        let mut s = sim(w, device)?;
        let half = (integ == "symplectic_euler").then_some(dt);
        let e0 = gas_energy(&wr, &s.state()?, half);
        let (mut drift, mut last) = (0.0f64, e0);
        let every = if quick { 5 } else { 10 };
        let o = watch(&mut s, steps, every, Some(([0.0; 3], [GAS_L; 3])), |_, st| {
            let e = gas_energy(&wr, st, half);
            drift = drift.max((e - e0).abs() / e0);
            last = e;
            true
        });
        let final_rel = (last - e0) / e0;
        let case = match integ {
            // Velocity Verlet is symplectic: for a smooth potential its energy error stays
            // bounded at O((omega dt)^2) of the energy held in the springs (omega dt = pi/50
            // here: ~1e-3 of the few percent of the energy stored in contacts at any time).
            // The contact potential is not smooth (its stiffness jumps when a contact opens
            // or closes), so each collision leaves an O((dt/t_c)^2)-relative error in the
            // energy of its pair with a phase-dependent sign: the total then random-walks
            // over the ~10^4 collisions of the quick run (10^5 in the full one), relative
            // size ~ (dt/t_c)^2 sqrt(N_coll) / N ~ 4e-4 * 100 / 125 ~ 3e-4. f32 rounding adds
            // < 1e-5. Pilot runs (CPU): 2.3e-4 after 1e5 steps, 1.5e-3 after 1e6 (E rising:
            // the growth is closer to linear than to sqrt(steps), a small systematic gain of
            // ~1.4e-9 E per step on top of the random walk). Limits: 2e-3 (quick) and 5e-3
            // (full), ~3x above the pilots; a non-symplectic error (forward Euler: +262% in
            // 1e4 steps) is orders of magnitude larger.
            "velocity_verlet" => {
                let lim = if quick { 2e-3 } else { 5e-3 };
                StressCase::new(
                    "elastic_gas_velocity_verlet",
                    format!(
                        "125 frictionless elastic spheres (e = 1) in a box, no gravity, velocity Verlet at dt = t_c/50 for \
                         {steps} steps: max |E(t) - E0| / E0 (kinetic + spring energy, f64 on the host) <= {lim:e}"
                    ),
                    drift,
                    lim,
                    o.completed && o.clean() && drift <= lim,
                )
            }
            // Symplectic Euler is symplectic too (energy measured with the velocity brought
            // to the positions' time): the same reasoning and limits (pilots: 6.2e-4 after
            // 1e5 steps, 1.0e-3 after 1e6).
            "symplectic_euler" => {
                let lim = if quick { 2e-3 } else { 5e-3 };
                StressCase::new(
                    "elastic_gas_symplectic_euler",
                    format!(
                        "as elastic_gas_velocity_verlet with symplectic Euler (energy from v + F/m dt/2): max |E(t) - E0| / \
                         E0 <= {lim:e}"
                    ),
                    drift,
                    lim,
                    o.completed && o.clean() && drift <= lim,
                )
            }
            // Forward Euler gains energy in undamped contacts (each collision multiplies the
            // pair's energy by ~exp(pi^2 / n) at n = t_c/dt): the expected finding. Checked:
            // the energy grows and the output stays finite and in the box (or the guard stops
            // the run); the drift itself is reported, not bounded.
            _ => StressCase::new(
                "elastic_gas_forward_euler",
                format!(
                    "as elastic_gas_velocity_verlet with forward Euler, {steps} steps: the energy grows (the known \
                     behaviour; value: E_end / E0 - 1, must be > 0) and the output stays physical or the guard stops it"
                ),
                final_rel,
                0.0,
                o.clean() && final_rel > 0.0,
            ),
        };
        out.push(
            case.with("max |E - E0| / E0", drift)
                .with("E_end / E0 - 1", final_rel)
                .with("E0 (J)", e0)
                .with("steps", o.steps as f64)
                .with("dt (s)", dt)
                .note(o.describe()),
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// 5. Translation invariance.

/// Adds `s` to every position in a scene's JSON: walls (`point`, `min`, `max`), lattice
/// fills (`min`, `max`), explicit particles (`position`).
fn shift_json(v: &mut serde_json::Value, s: [f64; 3]) {
    let add = |a: &mut serde_json::Value| {
        if let Some(arr) = a.as_array_mut() {
            for (d, c) in arr.iter_mut().enumerate().take(3) {
                *c = serde_json::json!(c.as_f64().unwrap_or(0.0) + s[d]);
            }
        }
    };
    for key in ["walls", "fill"] {
        if let Some(list) = v.get_mut(key).and_then(|l| l.as_array_mut()) {
            for item in list {
                for f in ["point", "min", "max"] {
                    if let Some(a) = item.get_mut(f) {
                        add(a);
                    }
                }
                if let Some(ps) = item.get_mut("particles").and_then(|p| p.as_array_mut()) {
                    for p in ps {
                        if let Some(a) = p.get_mut("position") {
                            add(a);
                        }
                    }
                }
            }
        }
    }
}

const SHIFT: [f64; 3] = [1000.0, 0.0, 1000.0];

fn translation(device: DeviceChoice, out: &mut Vec<StressCase>) -> Result<(), Error> {
    let r = 0.005;
    let k = 1.0e4;
    let m = sphere_mass(2500.0, r);
    let dt_pair = linear_tc(0.5 * m, k, 0.5) / 50.0;
    let pair = scene_json(
        "stress_translation_pair",
        [0.0; 3],
        dt_pair,
        "symplectic_euler",
        &[("m", 2500.0)],
        &[("s", r, "m")],
        &[("m", "m", k, 0.5, 0.3)],
        "",
        &explicit(&[
            ("s", [0.0, 0.0, 0.0], [0.5, 0.0, 0.02]),
            ("s", [2.0 * r + 0.1 * r, 0.001, 0.0], [-0.5, 0.0, 0.0]),
        ]),
    );
    let quick_box = include_str!("../../scenes/box_deposition_quick.json");
    // 1000 steps each: past the pair's collision; the box is falling (the spheres start
    // 0.1 m up). Longer runs of the box would compare the chaos of a settling bed, not the
    // coordinates.
    let cases: [(&str, String, u64); 2] = [("pair", pair, 1000), ("quick_box", quick_box.to_string(), 1000)];
    for (label, json, steps) in cases {
        let mut v: serde_json::Value =
            serde_json::from_str(&json).map_err(|e| Error::Physics(format!("stress scene {label}: {e}")))?;
        let w0 = World::from_scene(&parse(&v.to_string())?, &WorldOptions::default())?;
        shift_json(&mut v, SHIFT);
        let w1 = World::from_scene(&parse(&v.to_string())?, &WorldOptions::default())?;
        let (o0, o1) = (w0.origin, w1.origin);
        let mut s0 = sim(w0, device)?;
        let mut s1 = sim(w1, device)?;
        let r0 = watch(&mut s0, steps, steps, None, |_, _| true);
        let r1 = watch(&mut s1, steps, steps, None, |_, _| true);
        // Positions in scene coordinates, exactly: the world's origin (f64) plus the device's
        // f32 coordinates; and what `Simulation::state` (f32 scene coordinates) gives.
        let (a, b) = (s0.state_relative()?, s1.state_relative()?);
        let (a32, b32) = (s0.state()?, s1.state()?);
        let (mut dmax, mut d32, mut travel) = (0.0f64, 0.0f64, 0.0f64);
        let start = &s0.world.state;
        for i in 0..a.len().min(b.len()) {
            for d in 0..3 {
                let xa = o0[d] + a.pos[i][d] as f64;
                let xb = o1[d] + b.pos[i][d] as f64 - SHIFT[d];
                dmax = dmax.max((xa - xb).abs());
                d32 = d32.max((b32.pos[i][d] as f64 - SHIFT[d] - a32.pos[i][d] as f64).abs());
                travel = travel.max((a.pos[i][d] - start.pos[i][d]).abs() as f64);
            }
        }
        // 2e-6 m: with positions kept relative to an origin near the scene, the two runs
        // integrate the same motion in f32 coordinates that differ by a constant (the
        // difference of the origins, f32 at the scene's own scale). Each x += v dt then
        // rounds differently, by up to half an ulp of those coordinates (2^-30 m = 9.3e-10 m
        // below 1.56 cm, the pair), and with v dt constant between collisions the roundings
        // add up rather than average out: up to 1000 x 9.3e-10 ~ 1e-6 m after 1000 steps.
        // The falling box rounds less systematically (v changes every step). 2e-6 m is 30x
        // below the 6.1e-5 m resolution of f32 positions at 1 km.
        let lim = 2e-6;
        let pass = r0.completed && r1.completed && dmax <= lim;
        out.push(
            StressCase::new(
                format!("translation_{label}"),
                format!(
                    "the {label} scene ({} particles, {steps} steps) at the origin and shifted by ({}, {}, {}) m: max \
                     |x_shifted - shift - x_origin| over particles and axes, positions = world.origin + device \
                     coordinates, <= {lim:e} m",
                    a.len(),
                    SHIFT[0],
                    SHIFT[1],
                    SHIFT[2]
                ),
                dmax,
                lim,
                pass,
            )
            .with("largest displacement at the origin (m)", travel)
            .with("the same through Simulation::state (f32 scene coordinates) (m)", d32)
            .with("device origin of the shifted scene, x (m)", o1[0])
            .with("device origin of the shifted scene, z (m)", o1[2])
            .note(format!("origin: {}; shifted: {}", r0.describe(), r1.describe())),
        );
    }
    Ok(())
}

/// Runs every stress case on `device` (`quick`: the short variant of the test suite).
/// Errors are returned only for failures outside the cases (a scene that does not load, no
/// device); a run stopped by the guard is a result.
pub fn run_stress(device: DeviceChoice, quick: bool) -> Result<Vec<StressCase>, Error> {
    let mut out = Vec::new();
    let mut timed = |f: &mut dyn FnMut(&mut Vec<StressCase>) -> Result<(), Error>| -> Result<(), Error> {
        let (t, first) = (std::time::Instant::now(), out.len());
        f(&mut out)?;
        let s = t.elapsed().as_secs_f64();
        for c in &mut out[first..] {
            c.measured.push(Measured { name: "wall time of this group of cases (s)".into(), value: s });
        }
        Ok(())
    };
    timed(&mut |o| dt_sweep(device, quick, o))?;
    timed(&mut |o| impacts(device, o))?;
    timed(&mut |o| contrast(device, quick, o))?;
    timed(&mut |o| elastic_gas(device, quick, o))?;
    timed(&mut |o| translation(device, o))?;
    Ok(out)
}

/// A readable table of the cases, each followed by its notes.
pub fn table(cases: &[StressCase]) -> String {
    let mut s = format!("{:<36} {:>12} {:>12}  {}\n", "case", "value", "limit", "result");
    for c in cases {
        let result = match (c.pass, c.expected_failure) {
            (true, _) => "pass",
            (false, true) => "FAIL (expected: known limitation)",
            (false, false) => "FAIL",
        };
        s += &format!("{:<36} {:>12.4e} {:>12.4e}  {}\n", c.name, c.value, c.limit, result);
        for m in &c.measured {
            s += &format!("    {:<66} {:>12.4e}\n", m.name, m.value);
        }
        if !c.notes.is_empty() {
            s += &format!("    {}\n", c.notes);
        }
    }
    let failed = cases.iter().filter(|c| !c.pass).count();
    let expected = cases.iter().filter(|c| !c.pass && c.expected_failure).count();
    s += &format!("{} passed, {} failed ({} of them expected)\n", cases.len() - failed, failed, expected);
    s
}
