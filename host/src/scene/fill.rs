//! Particle generation: the seeded PRNG, lattice geometry and the walk over every fill.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::shape::{cross, dot};

use super::{fv, fv3, sig, Fill, ParticleInit, Plane, Scene, SceneError, Wall, MAX_INITIAL_OVERLAP};

/// FxHash-style hasher for the overlap check's cell map (the keys are not attacker-chosen
/// in any way that matters: the worst case is a slower check, never a wrong one).
#[derive(Default)]
pub(super) struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(*b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

/// Most random tries for one particle of a random fill before the fill gives up.
pub(crate) const MAX_FILL_TRIES: u64 = 10_000;
/// Most random tries a random fill may spend per particle on average.
pub(crate) const MAX_FILL_TRIES_PER_PARTICLE: u64 = 1_000;
/// Largest solid fraction (bounding spheres over the region's volume) a random fill is
/// attempted at: random sequential addition of spheres jams near 0.38 (0.39 in a tube
/// one particle wide), so beyond this it cannot succeed.
pub(crate) const MAX_RANDOM_FRACTION: f64 = 0.40;

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64 (Steele, Lea, Flood 2014): integer-only, so the same seed gives the same
/// bits on every platform. `at(seed, n)` is the `n`-th output (0-based) of the stream
/// started from state `seed`, so fills can be generated in any order or in parallel.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The stream started from state `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The state: the next output is that of `SplitMix64::new(state)`.
    pub(crate) fn state(&self) -> u64 {
        self.state
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN);
        mix(self.state)
    }

    pub(crate) fn at(seed: u64, n: u64) -> u64 {
        mix(seed.wrapping_add(n.wrapping_add(1).wrapping_mul(GOLDEN)))
    }
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Maps 64 random bits to a uniform value in [-1, 1), exactly (53-bit grid).
pub(crate) fn symmetric_unit(bits: u64) -> f64 {
    ((bits >> 11) as f64) * (1.0 / 9_007_199_254_740_992.0) * 2.0 - 1.0
}

/// The `k`-th of a seeded stream of rotations, uniform over all rotations (Shoemake 1992),
/// as a unit quaternion `[w, x, y, z]`. Its own stream: the jitter's is not disturbed.
pub fn random_rotation(seed: u64, k: u64) -> [f64; 4] {
    let stream = seed ^ 0x0071_7A7E_D0C0_FFEE;
    let u = |j: u64| 0.5 * (symmetric_unit(SplitMix64::at(stream, 3 * k + j)) + 1.0);
    rotation_from(u(0), u(1), u(2))
}

/// The rotation of three uniform numbers in [0, 1) (Shoemake 1992), `[w, x, y, z]`.
pub(crate) fn rotation_from(u1: f64, u2: f64, u3: f64) -> [f64; 4] {
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let tau = 2.0 * std::f64::consts::PI;
    [b * (tau * u3).cos(), a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin()]
}

/// A uniform value in [0, 1) from the next output of `rng` (53-bit grid, exact).
pub fn unit_interval(rng: &mut SplitMix64) -> f64 {
    ((rng.next_u64() >> 11) as f64) * (1.0 / 9_007_199_254_740_992.0)
}

/// A uniform point of the box `lo..hi` (three draws of `rng`, x first).
pub(crate) fn uniform_in(rng: &mut SplitMix64, lo: [f64; 3], hi: [f64; 3]) -> [f64; 3] {
    let mut p = [0.0; 3];
    for a in 0..3 {
        p[a] = lo[a] + unit_interval(rng) * (hi[a] - lo[a]);
    }
    p
}

/// Random sequential addition: spheres placed one at a time, each kept only if it overlaps
/// none before it (`|x_a - x_b| >= r_a + r_b`). A hash grid of cells at least a largest
/// diameter wide makes a test look at 27 cells, so placing N spheres is O(N). Used by the
/// random fill (against the earlier fills) and by sources (against the particles present).
pub(crate) struct Packer {
    h: f64,
    cells: HashMap<[i64; 3], Vec<u32>, BuildHasherDefault<CellHasher>>,
    pts: Vec<[f64; 4]>,
}

impl Packer {
    /// A packer for spheres of radius at most `max_radius` (> 0).
    pub(crate) fn new(max_radius: f64) -> Packer {
        Packer { h: 2.0 * max_radius, cells: HashMap::default(), pts: Vec::new() }
    }

    fn key(&self, x: [f64; 3]) -> [i64; 3] {
        // `as` saturates: far-away points share a cell, which is slower, never wrong.
        x.map(|c| (c / self.h).floor() as i64)
    }

    /// Records a sphere (placed or already there).
    pub(crate) fn add(&mut self, x: [f64; 3], r: f64) {
        let k = self.key(x);
        self.cells.entry(k).or_default().push(self.pts.len() as u32);
        self.pts.push([x[0], x[1], x[2], r]);
    }

    /// `true` when a sphere of radius `r` at `x` overlaps none recorded.
    pub(crate) fn fits(&self, x: [f64; 3], r: f64) -> bool {
        let k = self.key(x);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let c = [k[0].wrapping_add(dx), k[1].wrapping_add(dy), k[2].wrapping_add(dz)];
                    let Some(v) = self.cells.get(&c) else { continue };
                    for &j in v {
                        let p = &self.pts[j as usize];
                        let d2 = (x[0] - p[0]) * (x[0] - p[0])
                            + (x[1] - p[1]) * (x[1] - p[1])
                            + (x[2] - p[2]) * (x[2] - p[2]);
                        let s = r + p[3];
                        if d2 < s * s {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

/// `true` when a sphere of radius `r` at `x` can reach into the box `lo..hi` (so it must
/// be known to a packer placing spheres of radius at most `reach - r` there).
pub(crate) fn near_box(x: [f64; 3], lo: [f64; 3], hi: [f64; 3], reach: f64) -> bool {
    (0..3).all(|a| x[a] >= lo[a] - reach && x[a] <= hi[a] + reach)
}

/// `q` scaled to unit length (validation has checked it is finite and nonzero).
pub(crate) fn normalized(q: [f64; 4]) -> [f64; 4] {
    let l = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / l)
}

/// `v` rotated by the unit quaternion `q = [w, x, y, z]`.
pub(crate) fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let u = [q[1], q[2], q[3]];
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    std::array::from_fn(|d| v[d] + q[0] * t[d] + ut[d])
}

/// Points of a simple cubic lattice along one axis of length `len` for spheres of radius
/// `r` at `spacing`: `floor((len - 2r) / spacing) + 1` (with a 1e-9 relative tolerance so
/// an exactly fitting region is not lost to rounding), 0 if `len < 2r`; capped at 1e12.
pub(crate) fn axis_capacity(len: f64, r: f64, spacing: f64) -> u64 {
    let q = (len - 2.0 * r) / spacing;
    if q.is_nan() || q <= -1e-9 {
        return 0;
    }
    let q = (q + 1e-9).floor();
    if q >= 1e12 {
        1_000_000_000_001
    } else {
        q as u64 + 1
    }
}

/// A lattice fill resolved to numbers.
pub(crate) struct Lattice {
    pub origin: [f64; 3],
    pub spacing: f64,
    pub n: [u64; 3],
    pub amplitude: f64,
    pub seed: u64,
}

impl Lattice {
    pub(crate) fn new(min: [f64; 3], max: [f64; 3], r: f64, spacing: Option<f64>, jitter: f64, seed: u64) -> Self {
        let s = spacing.unwrap_or(2.2 * r);
        let n = [0, 1, 2].map(|a| axis_capacity(max[a] - min[a], r, s));
        Lattice {
            origin: [min[0] + r, min[1] + r, min[2] + r],
            spacing: s,
            n,
            // Polyhedra closer than their bounding spheres get no jitter.
            amplitude: (jitter * (s - 2.0 * r) / 2.0).max(0.0),
            seed,
        }
    }

    pub(crate) fn capacity(&self) -> u64 {
        self.n[0].saturating_mul(self.n[1]).saturating_mul(self.n[2])
    }

    /// Centre of lattice point `k` (x fastest, then y, then z), jittered.
    pub(crate) fn point(&self, k: u64) -> [f64; 3] {
        let nx = self.n[0].max(1);
        let nxy = nx.saturating_mul(self.n[1]).max(1);
        let idx = [k % nx, (k / nx) % self.n[1].max(1), k / nxy];
        let mut p = [0.0; 3];
        for a in 0..3 {
            let bits = SplitMix64::at(self.seed, k.wrapping_mul(3).wrapping_add(a as u64));
            let offset = self.amplitude * symmetric_unit(bits);
            p[a] = self.origin[a] + idx[a] as f64 * self.spacing + offset;
        }
        p
    }
}

fn dot_rel(p: [f64; 3], plane: &Plane) -> f64 {
    (p[0] - plane.point[0]) * plane.normal[0]
        + (p[1] - plane.point[1]) * plane.normal[1]
        + (p[2] - plane.point[2]) * plane.normal[2]
}

impl Scene {
    /// Names the wall a plane came from, for error messages: `walls[1] (box [..] .. [..])`.
    pub(super) fn wall_desc(&self, plane: &Plane) -> String {
        match self.walls.get(plane.wall_index) {
            Some(Wall::Plane { point, .. }) => format!(
                "walls[{}] (plane through {} with inward normal {})",
                plane.wall_index,
                fv3(*point),
                fv3(plane.normal)
            ),
            Some(Wall::Box { min, max, .. }) => {
                format!("walls[{}] (box {} .. {})", plane.wall_index, fv3(*min), fv3(*max))
            }
            None => format!("walls[{}]", plane.wall_index),
        }
    }

    /// Why a particle of radius `r` at `p` cannot start where it is, if it cannot: its centre
    /// is outside a wall (or not representable), or it reaches into a wall by more than
    /// [`MAX_INITIAL_OVERLAP`] of its radius. `reach(n)` is how far the particle extends
    /// against the direction `n` (`r` for a sphere, a polyhedron's lowest vertex).
    /// The text follows the centre's description.
    fn placement_error(
        &self,
        planes: &[Plane],
        p: [f64; 3],
        r: f64,
        reach: impl Fn([f64; 3]) -> f64,
    ) -> Option<String> {
        if !p.iter().all(|x| x.is_finite() && x.abs() <= f32::MAX as f64) {
            return Some(format!(
                "is not representable: every coordinate must be finite and within the \
                 single-precision range |x| <= {:e} the kernels compute in",
                f32::MAX
            ));
        }
        if let Some(pl) = planes.iter().find(|pl| {
            let d = dot_rel(p, pl);
            d.is_nan() || d < 0.0
        }) {
            let how = match self.walls.get(pl.wall_index) {
                Some(Wall::Plane { .. }) => "is behind",
                _ => "is outside",
            };
            return Some(format!("{how} {}", self.wall_desc(pl)));
        }
        if let Some(pl) = planes.iter().find(|pl| dot_rel(p, pl) < reach(pl.normal) - r * MAX_INITIAL_OVERLAP) {
            let depth = reach(pl.normal) - dot_rel(p, pl);
            return Some(format!(
                "reaches into {} by {} m = {}% of its radius {} m (at most {}% is allowed at the start)",
                self.wall_desc(pl),
                fv(sig(depth)),
                fv(sig(100.0 * depth / r)),
                fv(r),
                fv(100.0 * MAX_INITIAL_OVERLAP)
            ));
        }
        None
    }

    /// Runs every fill in order, checks each sphere against every wall (centre inside, at
    /// most [`MAX_INITIAL_OVERLAP`] of its radius into a wall, coordinates within f32) and
    /// hands the particles to `emit`. Assumes `validate_structure` passed (returns errors
    /// otherwise). Particle-particle overlaps are checked afterwards ([`Scene::check_overlaps`]).
    pub(crate) fn walk_particles(&self, mut emit: impl FnMut(ParticleInit)) -> Result<(), SceneError> {
        let planes = self.planes();
        // Body-frame vertices of each polyhedral type, for the wall check.
        let verts: Vec<Option<Vec<[f64; 3]>>> = (0..self.particle_types.len())
            .map(|t| self.type_body(t).map(|b| b.shape.map(|s| s.vertices().to_vec())))
            .collect::<Result<_, _>>()?;
        let reach = |t: usize, q: [f64; 4], n: [f64; 3]| match &verts[t] {
            None => self.particle_types[t].radius,
            Some(vs) => vs.iter().map(|v| -dot(rotate(q, *v), n)).fold(f64::NEG_INFINITY, f64::max),
        };
        // A random fill avoids the particles of the fills before it: keep them (centre,
        // bounding radius) only when one follows.
        let last_random = self.fill.iter().rposition(|f| matches!(f, Fill::Random { .. }));
        let mut earlier: Vec<[f64; 4]> = Vec::new();
        let rmax = self.particle_types.iter().map(|t| t.radius).fold(0.0, f64::max);
        let mut emit = |earlier: &mut Vec<[f64; 4]>, p: ParticleInit, fill_index: usize| {
            if last_random.is_some_and(|l| fill_index < l) {
                let x = p.position;
                earlier.push([x[0], x[1], x[2], self.particle_types[p.type_index as usize].radius]);
            }
            emit(p);
        };
        // The k-th particle of a lattice or random fill (`what`) at `p`: oriented (at random
        // from `orient_seed` when given) and checked against the walls.
        let region_particle =
            |i: usize, what: &str, k: u64, ti: usize, p: [f64; 3], velocity: [f64; 3], orient_seed: Option<u64>| {
                let q = orient_seed.map_or([1.0, 0.0, 0.0, 0.0], |seed| random_rotation(seed, k));
                let r = self.particle_types[ti].radius;
                if let Some(why) = self.placement_error(&planes, p, r, |n| reach(ti, q, n)) {
                    return Err(SceneError::invalid(
                        format!("fill[{i}]"),
                        format!("{what} particle {k} (centre {}) {why}", fv3(p)),
                    ));
                }
                Ok(ParticleInit {
                    type_index: ti as u32,
                    position: p,
                    velocity,
                    angular_velocity: [0.0; 3],
                    orientation: q,
                })
            };
        for (i, f) in self.fill.iter().enumerate() {
            match f {
                Fill::Lattice {
                    particle_type,
                    count,
                    min,
                    max,
                    spacing,
                    jitter,
                    seed,
                    velocity,
                    random_orientation,
                } => {
                    let ti = self.type_index(particle_type).ok_or_else(|| {
                        SceneError::invalid(format!("fill[{i}].particle_type"), "unknown particle type")
                    })?;
                    let r = self.particle_types[ti].radius;
                    let lat = Lattice::new(*min, *max, r, *spacing, *jitter, *seed);
                    for k in 0..*count {
                        let init = region_particle(
                            i,
                            "lattice",
                            k,
                            ti,
                            lat.point(k),
                            *velocity,
                            random_orientation.then_some(*seed),
                        )?;
                        emit(&mut earlier, init, i);
                    }
                }
                Fill::Random { particle_type, count, min, max, seed, velocity, random_orientation } => {
                    let ti = self.type_index(particle_type).ok_or_else(|| {
                        SceneError::invalid(format!("fill[{i}].particle_type"), "unknown particle type")
                    })?;
                    let r = self.particle_types[ti].radius;
                    let lo = [0, 1, 2].map(|a| min[a] + r);
                    let hi = [0, 1, 2].map(|a| (max[a] - r).max(lo[a]));
                    let mut packer = Packer::new(rmax);
                    for e in &earlier {
                        if near_box([e[0], e[1], e[2]], lo, hi, r + e[3]) {
                            packer.add([e[0], e[1], e[2]], e[3]);
                        }
                    }
                    let mut rng = SplitMix64::new(*seed);
                    let budget = MAX_FILL_TRIES_PER_PARTICLE.saturating_mul(*count).max(MAX_FILL_TRIES);
                    let mut spent = 0u64;
                    for k in 0..*count {
                        let mut found = None;
                        let mut tries = 0u64;
                        while tries < MAX_FILL_TRIES && spent < budget {
                            tries += 1;
                            spent += 1;
                            let x = uniform_in(&mut rng, lo, hi);
                            if packer.fits(x, r) {
                                found = Some(x);
                                break;
                            }
                        }
                        let Some(p) = found else {
                            let volume: f64 = (0..3).map(|a| max[a] - min[a]).product();
                            let fraction = k as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / volume;
                            return Err(SceneError::invalid(
                                format!("fill[{i}].count"),
                                format!(
                                    "placed {k} of {count} particles in the region, then found no free place in {} \
                                     random tries; random packing jams near 38% solid fraction (the {k} placed \
                                     bounding spheres fill {}% of the region): enlarge the region or lower count",
                                    if spent >= budget { spent } else { tries },
                                    fv(sig(100.0 * fraction))
                                ),
                            ));
                        };
                        packer.add(p, r);
                        let init =
                            region_particle(i, "random", k, ti, p, *velocity, random_orientation.then_some(*seed))?;
                        emit(&mut earlier, init, i);
                    }
                }
                Fill::Explicit { particles } => {
                    for (j, q) in particles.iter().enumerate() {
                        let ti = self.type_index(&q.particle_type).ok_or_else(|| {
                            SceneError::invalid(
                                format!("fill[{i}].particles[{j}].particle_type"),
                                "unknown particle type",
                            )
                        })?;
                        let r = self.particle_types[ti].radius;
                        let o = normalized(q.orientation);
                        if let Some(why) = self.placement_error(&planes, q.position, r, |n| reach(ti, o, n)) {
                            return Err(SceneError::invalid(
                                format!("fill[{i}].particles[{j}].position"),
                                format!("centre {} {why}", fv3(q.position)),
                            ));
                        }
                        emit(
                            &mut earlier,
                            ParticleInit {
                                type_index: ti as u32,
                                position: q.position,
                                velocity: q.velocity,
                                angular_velocity: q.angular_velocity,
                                orientation: o,
                            },
                            i,
                        );
                    }
                }
            }
        }
        Ok(())
    }
}
