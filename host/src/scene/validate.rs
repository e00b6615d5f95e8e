//! Range and reference checks. Every error names the field path, the rule and the bad value.

use blaze_kernels::math::{Quat, Real, Vec3};
use blaze_kernels::narrow_phase::{contact_poly_poly, contact_sphere_poly};
use blaze_kernels::params::{shape as kshape, Geometry};

use super::body::mass_check;
use super::fill::{CellHasher, Lattice, MAX_RANDOM_FRACTION};
use super::{
    fv, fv3, sig, ContactModel, Fill, Scene, SceneError, Shape, Wall, MAX_INITIAL_OVERLAP, MAX_PARTICLES,
    MAX_PARTICLE_TYPES, MAX_PLANES, MAX_SIZE_RATIO, MAX_SPAN_DIAMETERS, MAX_STEPS,
};
use rayon::prelude::*;
use std::collections::HashMap;
use std::hash::BuildHasherDefault;

/// The smallest restitution a clamped normal force takes: e -> 0 needs a damping that
/// grows without bound (e ~ 1/(4 zeta^2) for the linear model), which an explicit
/// integrator at the usual time steps cannot follow.
pub const MIN_CLAMPED_RESTITUTION: f64 = 0.01;

type R = Result<(), SceneError>;

fn finite(path: &str, x: f64) -> R {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SceneError::invalid(path, format!("must be finite, got {}", fv(x))))
    }
}

fn positive(path: &str, x: f64) -> R {
    finite(path, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(path, format!("must be > 0, got {}", fv(x))))
    }
}

fn non_negative(path: &str, x: f64) -> R {
    finite(path, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(path, format!("must be >= 0, got {}", fv(x))))
    }
}

fn finite3(path: &str, v: [f64; 3]) -> R {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{path}[{i}]"), *x)?;
    }
    Ok(())
}

fn quoted_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|n| format!("{n:?}")).collect();
    if v.is_empty() {
        "(none defined)".to_string()
    } else {
        v.join(", ")
    }
}

fn unique_names<'a>(list: &str, names: impl Iterator<Item = &'a str>) -> R {
    let names: Vec<&str> = names.collect();
    for (i, n) in names.iter().enumerate() {
        let path = format!("{list}[{i}].name");
        if n.is_empty() {
            return Err(SceneError::invalid(path, "must not be empty"));
        }
        if let Some(j) = names[..i].iter().position(|m| m == n) {
            return Err(SceneError::invalid(path, format!("duplicate name {n:?}, already used by {list}[{j}]")));
        }
    }
    Ok(())
}

fn box_order(path_max: &str, min: [f64; 3], max: [f64; 3]) -> R {
    if (0..3).all(|a| max[a] > min[a]) {
        Ok(())
    } else {
        Err(SceneError::invalid(
            path_max,
            format!("must be > min on every axis, got max {} with min {}", fv3(max), fv3(min)),
        ))
    }
}

type CellMap = HashMap<[u64; 3], (usize, usize), BuildHasherDefault<CellHasher>>;

/// The particles bucketed into grid cells: `order` lists the particle indices cell by cell
/// (cells in lexicographic order of their `[x, y, z]` index, particles in index order
/// within a cell), `runs` each occupied cell with its range in `order`, and [`CellGrid::cell`]
/// finds a cell's range: through a dense table when the grid has at most 8 cells per
/// particle (compact scenes; a counting sort, no hashing), else through a hash map.
struct CellGrid {
    order: Vec<usize>,
    runs: Vec<([u64; 3], usize, usize)>,
    lookup: Lookup,
}

enum Lookup {
    /// Start of each cell's range in `order` (one more entry than cells), for a grid of
    /// `dims` cells.
    Dense {
        dims: [u64; 3],
        start: Vec<u32>,
    },
    Hashed(CellMap),
}

impl CellGrid {
    /// `key(k)` is the cell of particle `k`, each component at most `max_key`'s.
    fn new(n: usize, max_key: [u64; 3], key: impl Fn(usize) -> [u64; 3]) -> CellGrid {
        let dims = max_key.map(|k| k.saturating_add(1));
        let cells = dims[0]
            .checked_mul(dims[1])
            .and_then(|c| c.checked_mul(dims[2]))
            .filter(|&c| c <= 8 * n as u64 + 64 && n < u32::MAX as usize);
        if let Some(cells) = cells {
            let id = |k: [u64; 3]| ((k[0] * dims[1] + k[1]) * dims[2] + k[2]) as usize;
            let mut start = vec![0u32; cells as usize + 1];
            let ids: Vec<u32> = (0..n).map(|k| id(key(k)) as u32).collect();
            for &c in &ids {
                start[c as usize + 1] += 1;
            }
            for c in 0..cells as usize {
                start[c + 1] += start[c];
            }
            let mut fill = start.clone();
            let mut order = vec![0usize; n];
            for (k, &c) in ids.iter().enumerate() {
                order[fill[c as usize] as usize] = k;
                fill[c as usize] += 1;
            }
            let mut runs = Vec::new();
            for (k, &c) in ids.iter().enumerate() {
                let (s, e) = (start[c as usize] as usize, start[c as usize + 1] as usize);
                if order[s] == k {
                    runs.push((key(k), s, e));
                }
            }
            runs.sort_unstable_by_key(|r| r.1);
            return CellGrid { order, runs, lookup: Lookup::Dense { dims, start } };
        }
        let mut sorted: Vec<([u64; 3], usize)> = (0..n).map(|k| (key(k), k)).collect();
        sorted.sort_unstable();
        let mut map = CellMap::default();
        let mut runs = Vec::new();
        let mut s = 0;
        while s < n {
            let mut e = s + 1;
            while e < n && sorted[e].0 == sorted[s].0 {
                e += 1;
            }
            map.insert(sorted[s].0, (s, e));
            runs.push((sorted[s].0, s, e));
            s = e;
        }
        CellGrid { order: sorted.into_iter().map(|(_, k)| k).collect(), runs, lookup: Lookup::Hashed(map) }
    }

    /// The range in `order` of the particles in cell `k`, if any.
    fn cell(&self, k: [u64; 3]) -> Option<(usize, usize)> {
        match &self.lookup {
            Lookup::Dense { dims, start } => {
                if (0..3).any(|a| k[a] >= dims[a]) {
                    return None;
                }
                let c = ((k[0] * dims[1] + k[1]) * dims[2] + k[2]) as usize;
                let (s, e) = (start[c] as usize, start[c + 1] as usize);
                (e > s).then_some((s, e))
            }
            Lookup::Hashed(map) => map.get(&k).copied(),
        }
    }
}

impl Scene {
    /// Checks every range and reference, then runs the fills to check every particle: its
    /// centre inside every wall, at most [`MAX_INITIAL_OVERLAP`] of its radius into a wall,
    /// and no two particles overlapping by more than [`MAX_INITIAL_OVERLAP`] of the smaller
    /// radius (see [`Scene::check_overlaps`]).
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_structure()?;
        let mut pts: Vec<([f64; 3], u32, [f64; 4])> = Vec::new();
        let total = self.particle_count();
        super::check_memory(total).map_err(|e| SceneError::invalid("fill", e))?;
        pts.try_reserve_exact(total as usize)
            .map_err(|_| SceneError::invalid("fill", format!("cannot allocate memory for {total} particles")))?;
        self.walk_particles(|p| pts.push((p.position, p.type_index, p.orientation)))?;
        self.check_overlaps(pts.len(), |k| (pts[k].0, pts[k].1), |k| pts[k].2)
    }

    /// Names particle `g` (index over all fills, in fill order) for an error message:
    /// (field path, how it reads as the subject, how it reads when referred to).
    fn particle_names(&self, g: usize) -> (String, String, String) {
        let mut start = 0usize;
        for (i, f) in self.fill.iter().enumerate() {
            let len = match f {
                Fill::Lattice { count, .. } | Fill::Random { count, .. } => *count as usize,
                Fill::Explicit { particles } => particles.len(),
            };
            if g < start + len {
                let k = g - start;
                return match f {
                    Fill::Lattice { .. } => (
                        format!("fill[{i}]"),
                        format!("lattice particle {k}"),
                        format!("fill[{i}] lattice particle {k}"),
                    ),
                    Fill::Random { .. } => {
                        (format!("fill[{i}]"), format!("random particle {k}"), format!("fill[{i}] random particle {k}"))
                    }
                    Fill::Explicit { .. } => (
                        format!("fill[{i}].particles[{k}].position"),
                        format!("fill[{i}].particles[{k}]"),
                        format!("fill[{i}].particles[{k}]"),
                    ),
                };
            }
            start += len;
        }
        ("fill".into(), format!("particle {g}"), format!("particle {g}"))
    }

    /// Refuses overlapping initial particles: for any two particles `a`, `b`,
    /// `r_a + r_b - |x_a - x_b|` must be at most [`MAX_INITIAL_OVERLAP`] times the smaller
    /// radius. The error names the pair with the lowest index of the first particle (then
    /// of the second) among the offending pairs, with both fills, their indices within the
    /// fills, the centres and the overlap. `at(k)` gives the centre and type of particle `k`
    /// of `n` (in fill order; every centre finite, as `walk_particles` guarantees).
    ///
    /// O(n): a hash grid of cells of edge 2.02 r_max, each particle tested against the 27
    /// cells around it. The particles must span at most [`MAX_SPAN_DIAMETERS`] largest
    /// diameters along every axis (else an error), which keeps the cell indices exact.
    pub(crate) fn check_overlaps(
        &self,
        n: usize,
        at: impl Fn(usize) -> ([f64; 3], u32) + Sync,
        orient: impl Fn(usize) -> [f64; 4] + Sync,
    ) -> R {
        if n < 2 {
            return Ok(());
        }
        // Polyhedra: bounding spheres that overlap are only a candidate; the shapes decide.
        let shapes = self.poly_geometry()?;
        let depth = |ia: usize, ib: usize, sphere_depth: f64| -> f64 {
            let ((xa, ta), (xb, tb)) = (at(ia), at(ib));
            match &shapes {
                Some(g)
                    if self.particle_types[ta as usize].shape == Shape::Polyhedron
                        || self.particle_types[tb as usize].shape == Shape::Polyhedron =>
                {
                    shape_overlap(g, (xa, ta, orient(ia)), (xb, tb, orient(ib)))
                }
                _ => sphere_depth,
            }
        };
        let radius = |t: u32| self.particle_types.get(t as usize).map_or(0.0, |p| p.radius);
        let mut rmax = 0.0f64;
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let (mut ilo, mut ihi) = ([0usize; 3], [0usize; 3]);
        for k in 0..n {
            let (x, t) = at(k);
            rmax = rmax.max(radius(t));
            for a in 0..3 {
                if x[a] < lo[a] {
                    lo[a] = x[a];
                    ilo[a] = k;
                }
                if x[a] > hi[a] {
                    hi[a] = x[a];
                    ihi[a] = k;
                }
            }
        }
        if !(rmax > 0.0 && rmax.is_finite()) {
            return Ok(()); // impossible after validate_structure
        }
        let h = 2.0 * rmax * (1.0 + MAX_INITIAL_OVERLAP);
        for a in 0..3 {
            let span = hi[a] - lo[a];
            if !(span / (2.0 * rmax) <= MAX_SPAN_DIAMETERS) {
                let (_, _, first) = self.particle_names(ilo[a]);
                let (_, _, last) = self.particle_names(ihi[a]);
                return Err(SceneError::invalid(
                    "fill",
                    format!(
                        "the particles span {} m along {} ({first} at {}, {last} at {}), more than \
                         2^40 (1.1e12) times the largest diameter {} m; particles this far apart \
                         cannot be resolved in single precision",
                        fv(sig(span)),
                        ["x", "y", "z"][a],
                        fv(lo[a]),
                        fv(hi[a]),
                        fv(2.0 * rmax)
                    ),
                ));
            }
        }
        // span / h < 2^40, so every cell index is an exact integer below 2^40 and two
        // centres closer than 2 r_max on an axis are at most one cell apart on it (the
        // rounding error of the index, < 2^40 * 2^-51, is far below the 1% margin of h).
        let key = |x: [f64; 3]| -> [u64; 3] { [0, 1, 2].map(|a| ((x[a] - lo[a]) / h).floor() as u64) };
        let grid = CellGrid::new(n, key(hi), |k| key(at(k).0));
        let sorted = &grid.order;
        // Pass 1, fast: cell by cell over centres and radii copied into cell order, each
        // unordered pair once (the cell itself, then the 13 neighbours that follow it).
        let sp: Vec<[f64; 4]> = sorted
            .iter()
            .map(|&k| {
                let (x, t) = at(k);
                [x[0], x[1], x[2], radius(t)]
            })
            .collect();
        // Entries i, j of `sp` (cell order).
        let too_close = |i: usize, j: usize| {
            let (a, b) = (&sp[i], &sp[j]);
            let d2 = (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]);
            let tol = MAX_INITIAL_OVERLAP * a[3].min(b[3]);
            let limit = a[3] + b[3] - tol;
            d2 < limit * limit && depth(sorted[i], sorted[j], a[3] + b[3] - d2.sqrt()) > tol
        };
        // Over the cells in parallel: only whether some pair is too close comes out, and
        // the report below names the first one in order.
        let any = grid.runs.par_iter().any(|&(k, s, e)| {
            for i in s..e {
                for j in i + 1..e {
                    if too_close(i, j) {
                        return true;
                    }
                }
            }
            for dx in 0..3u64 {
                for dy in 0..3u64 {
                    for dz in 0..3u64 {
                        if (dx, dy, dz) <= (1, 1, 1) {
                            continue; // this cell and the 13 before it
                        }
                        let (Some(cx), Some(cy), Some(cz)) =
                            ((k[0] + dx).checked_sub(1), (k[1] + dy).checked_sub(1), (k[2] + dz).checked_sub(1))
                        else {
                            continue;
                        };
                        if let Some((s2, e2)) = grid.cell([cx, cy, cz]) {
                            for i in s..e {
                                if (s2..e2).any(|j| too_close(i, j)) {
                                    return true;
                                }
                            }
                        }
                    }
                }
            }
            false
        });
        if !any {
            return Ok(());
        }
        drop(sp);
        // Pass 2, only when something overlaps: particle by particle in index order, to
        // report the pair with the lowest indices.
        for ia in 0..n {
            let (xa, ta) = at(ia);
            let ra = radius(ta);
            let ka = key(xa);
            // (overlap, index b) of the lowest b > ia overlapping ia beyond the tolerance
            let mut found: Option<(f64, usize)> = None;
            for dz in 0..3u64 {
                for dy in 0..3u64 {
                    for dx in 0..3u64 {
                        let (Some(cx), Some(cy), Some(cz)) =
                            ((ka[0] + dx).checked_sub(1), (ka[1] + dy).checked_sub(1), (ka[2] + dz).checked_sub(1))
                        else {
                            continue;
                        };
                        let Some((s, e)) = grid.cell([cx, cy, cz]) else {
                            continue;
                        };
                        for &ib in &sorted[s..e] {
                            if ib <= ia || found.is_some_and(|(_, f)| ib >= f) {
                                continue;
                            }
                            let (xb, tb) = at(ib);
                            let rb = radius(tb);
                            let d2 = (0..3).map(|m| (xa[m] - xb[m]) * (xa[m] - xb[m])).sum::<f64>();
                            let tol = MAX_INITIAL_OVERLAP * ra.min(rb);
                            let limit = ra + rb - tol;
                            if d2 < limit * limit {
                                let d = depth(ia, ib, ra + rb - d2.sqrt());
                                if d > tol {
                                    found = Some((d, ib));
                                }
                            }
                        }
                    }
                }
            }
            if let Some((overlap, ib)) = found {
                let (xb, tb) = at(ib);
                let rmin = ra.min(radius(tb));
                let (path, subject, _) = self.particle_names(ib);
                let (_, _, other) = self.particle_names(ia);
                let centre = if path.ends_with(".position") {
                    format!("centre {}", fv3(xb))
                } else {
                    format!("{subject} (centre {})", fv3(xb))
                };
                return Err(SceneError::invalid(
                    path,
                    format!(
                        "{centre} overlaps {other} (centre {}) by {} m = {}% of the smaller radius {} m \
                         (at most {}% is allowed at the start)",
                        fv3(xa),
                        fv(sig(overlap)),
                        fv(sig(100.0 * overlap / rmin)),
                        fv(rmin),
                        fv(100.0 * MAX_INITIAL_OVERLAP)
                    ),
                ));
            }
        }
        Ok(())
    }

    fn material_ref(&self, path: &str, name: &str) -> Result<usize, SceneError> {
        self.material_index(name).ok_or_else(|| {
            SceneError::invalid(
                path,
                format!(
                    "unknown material {name:?}, allowed values: {}",
                    quoted_list(self.materials.iter().map(|m| m.name.as_str()))
                ),
            )
        })
    }

    fn type_ref(&self, path: &str, name: &str) -> Result<usize, SceneError> {
        self.type_index(name).ok_or_else(|| {
            SceneError::invalid(
                path,
                format!(
                    "unknown particle type {name:?}, allowed values: {}",
                    quoted_list(self.particle_types.iter().map(|t| t.name.as_str()))
                ),
            )
        })
    }

    /// The checks a lattice and a random fill share (`p` names the fill): the type, the
    /// count, the region's corners and the velocity. Returns the type index and radius.
    #[allow(clippy::too_many_arguments)]
    fn region_fill(
        &self,
        p: &str,
        particle_type: &str,
        count: u64,
        min: [f64; 3],
        max: [f64; 3],
        velocity: [f64; 3],
        random_orientation: bool,
    ) -> Result<(usize, f64), SceneError> {
        let ti = self.type_ref(&format!("{p}.particle_type"), particle_type)?;
        if random_orientation && self.particle_types[ti].shape != Shape::Polyhedron {
            return Err(SceneError::invalid(
                format!("{p}.random_orientation"),
                format!("applies to polyhedra only; {particle_type:?} is a sphere"),
            ));
        }
        if count == 0 {
            return Err(SceneError::invalid(format!("{p}.count"), "must be >= 1, got 0"));
        }
        if count > MAX_PARTICLES {
            return Err(SceneError::invalid(
                format!("{p}.count"),
                format!("must be <= {MAX_PARTICLES} (the particle limit), got {count}"),
            ));
        }
        finite3(&format!("{p}.min"), min)?;
        finite3(&format!("{p}.max"), max)?;
        finite3(&format!("{p}.velocity"), velocity)?;
        Ok((ti, self.particle_types[ti].radius))
    }

    /// Everything but the per-particle wall check.
    pub(crate) fn validate_structure(&self) -> R {
        // --- global settings
        if self.name.trim().is_empty() {
            return Err(SceneError::invalid("name", "must not be empty"));
        }
        finite3("gravity", self.gravity)?;
        positive("dt", self.dt)?;
        positive("duration", self.duration)?;
        let steps = (self.duration / self.dt).round();
        if !(steps >= 1.0 && steps <= MAX_STEPS as f64) {
            return Err(SceneError::invalid(
                "duration",
                format!(
                    "round(duration / dt) must be between 1 and {MAX_STEPS} steps, got {} (duration {} s, dt {} s)",
                    fv(steps),
                    fv(self.duration),
                    fv(self.dt)
                ),
            ));
        }
        if let Some(x) = self.output_interval {
            positive("output_interval", x)?;
        }
        if let Some(x) = self.neighbor_skin {
            non_negative("neighbor_skin", x)?;
        }
        if let Some(x) = self.monitor_interval {
            positive("monitor_interval", x)?;
        }
        super::sink::validate_sinks(&self.sinks)?;

        // --- materials
        if self.materials.is_empty() {
            return Err(SceneError::invalid("materials", "must not be empty"));
        }
        unique_names("materials", self.materials.iter().map(|m| m.name.as_str()))?;
        for (i, m) in self.materials.iter().enumerate() {
            positive(&format!("materials[{i}].density"), m.density)?;
            if let Some(e) = m.youngs_modulus {
                positive(&format!("materials[{i}].youngs_modulus"), e)?;
            }
            if let Some(nu) = m.poisson_ratio {
                finite(&format!("materials[{i}].poisson_ratio"), nu)?;
                if !(nu > -1.0 && nu < 0.5) {
                    return Err(SceneError::invalid(
                        format!("materials[{i}].poisson_ratio"),
                        format!("must be in (-1, 0.5), got {}", fv(nu)),
                    ));
                }
            }
        }

        // --- particle types
        if self.particle_types.is_empty() {
            return Err(SceneError::invalid("particle_types", "must not be empty"));
        }
        if self.particle_types.len() > MAX_PARTICLE_TYPES {
            return Err(SceneError::invalid(
                "particle_types",
                format!("at most {MAX_PARTICLE_TYPES} particle types are supported, got {}", self.particle_types.len()),
            ));
        }
        unique_names("particle_types", self.particle_types.iter().map(|t| t.name.as_str()))?;
        for (i, t) in self.particle_types.iter().enumerate() {
            positive(&format!("particle_types[{i}].radius"), t.radius)?;
            let m = self.material_ref(&format!("particle_types[{i}].material"), &t.material)?;
            mass_check(i, t, &self.type_body(i)?, self.materials[m].density)?;
        }
        let (mut imin, mut imax) = (0, 0);
        for (i, t) in self.particle_types.iter().enumerate() {
            if t.radius < self.particle_types[imin].radius {
                imin = i;
            }
            if t.radius > self.particle_types[imax].radius {
                imax = i;
            }
        }
        let (rmin, rmax) = (self.particle_types[imin].radius, self.particle_types[imax].radius);
        if rmax / rmin > MAX_SIZE_RATIO {
            return Err(SceneError::invalid(
                format!("particle_types[{imax}].radius"),
                format!(
                    "size ratio largest / smallest radius = {} / {} (particle_types[{imin}]) = {}, must be <= {MAX_SIZE_RATIO}",
                    fv(rmax),
                    fv(rmin),
                    fv(rmax / rmin)
                ),
            ));
        }

        // --- interactions
        let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(self.interactions.len());
        for (i, it) in self.interactions.iter().enumerate() {
            let p = format!("interactions[{i}]");
            let a = self.material_ref(&format!("{p}.materials[0]"), &it.materials[0])?;
            let b = self.material_ref(&format!("{p}.materials[1]"), &it.materials[1])?;
            let key = (a.min(b), a.max(b));
            if let Some(j) = pairs.iter().position(|k| *k == key) {
                return Err(SceneError::invalid(
                    format!("{p}.materials"),
                    format!(
                        "duplicate pair [{:?}, {:?}], already given by interactions[{j}]",
                        it.materials[0], it.materials[1]
                    ),
                ));
            }
            pairs.push(key);
            match it.model {
                ContactModel::Linear => match (it.stiffness, it.contact_time) {
                    (Some(k), None) => positive(&format!("{p}.stiffness"), k)?,
                    (None, Some(t)) => positive(&format!("{p}.contact_time"), t)?,
                    (s, _) => {
                        return Err(SceneError::invalid(
                            p,
                            format!(
                                "give exactly one of \"stiffness\" (N/m) and \"contact_time\" (s), got {}",
                                if s.is_some() { "both" } else { "neither" }
                            ),
                        ))
                    }
                },
                ContactModel::HertzMindlin => {
                    if it.stiffness.is_some() || it.contact_time.is_some() {
                        return Err(SceneError::invalid(
                            p,
                            "model \"hertz_mindlin\" takes its stiffness from the materials' youngs_modulus and \
                             poisson_ratio: remove \"stiffness\" / \"contact_time\"",
                        ));
                    }
                    for (k, &mi) in [a, b].iter().enumerate() {
                        let m = &self.materials[mi];
                        if !m.rigid && (m.youngs_modulus.is_none() || m.poisson_ratio.is_none()) {
                            return Err(SceneError::invalid(
                                format!("{p}.materials[{k}]"),
                                format!(
                                    "model \"hertz_mindlin\" needs youngs_modulus and poisson_ratio (or \"rigid\": true) \
                                     on material {:?}",
                                    m.name
                                ),
                            ));
                        }
                    }
                    if self.materials[a].rigid && self.materials[b].rigid {
                        return Err(SceneError::invalid(format!("{p}.materials"), "both materials are rigid"));
                    }
                }
            }
            non_negative(&format!("{p}.rolling_friction"), it.rolling_friction)?;
            let e = it.restitution;
            finite(&format!("{p}.restitution"), e)?;
            let (ok, range) = match (it.tensile_dashpot, it.model) {
                (false, _) => ((MIN_CLAMPED_RESTITUTION..=1.0).contains(&e), "[0.01, 1]"),
                (true, ContactModel::Linear) => (e > 0.0 && e <= 1.0, "(0, 1]"),
                (true, ContactModel::HertzMindlin) => ((0.0..=1.0).contains(&e), "[0, 1]"),
            };
            if !ok {
                let hint = if !it.tensile_dashpot && (0.0..MIN_CLAMPED_RESTITUTION).contains(&e) {
                    " (below 0.01 a dashpot that never pulls would have to be too stiff to integrate; \
                     \"tensile_dashpot\": true takes smaller values)"
                } else {
                    ""
                };
                return Err(SceneError::invalid(
                    format!("{p}.restitution"),
                    format!("must be in {range}, got {}{hint}", fv(e)),
                ));
            }
            non_negative(&format!("{p}.friction"), it.friction)?;
            match it.model {
                ContactModel::Linear => {
                    if let Some(r) = it.tangential_stiffness_ratio {
                        finite(&format!("{p}.tangential_stiffness_ratio"), r)?;
                        if !(0.0..=1.0).contains(&r) {
                            return Err(SceneError::invalid(
                                format!("{p}.tangential_stiffness_ratio"),
                                format!("must be in [0, 1], got {}", fv(r)),
                            ));
                        }
                    }
                    if let Some(r) = it.tangential_damping_ratio {
                        non_negative(&format!("{p}.tangential_damping_ratio"), r)?;
                    }
                }
                ContactModel::HertzMindlin => {
                    for (field, set) in [
                        ("tangential_stiffness_ratio", it.tangential_stiffness_ratio.is_some()),
                        ("tangential_damping_ratio", it.tangential_damping_ratio.is_some()),
                    ] {
                        if set {
                            return Err(SceneError::invalid(
                                format!("{p}.{field}"),
                                "model \"hertz_mindlin\" takes its tangential stiffness and damping from the materials \
                                 (shear moduli) and the restitution, so this ratio would be ignored: remove it",
                            ));
                        }
                    }
                }
            }
        }

        // --- walls
        let mut n_planes = 0usize;
        for (i, w) in self.walls.iter().enumerate() {
            let p = format!("walls[{i}]");
            match w {
                Wall::Plane { point, normal, material } => {
                    finite3(&format!("{p}.point"), *point)?;
                    finite3(&format!("{p}.normal"), *normal)?;
                    if normal.iter().all(|x| *x == 0.0) {
                        return Err(SceneError::invalid(
                            format!("{p}.normal"),
                            format!("must be nonzero, got {}", fv3(*normal)),
                        ));
                    }
                    self.material_ref(&format!("{p}.material"), material)?;
                    n_planes += 1;
                }
                Wall::Box { min, max, material } => {
                    finite3(&format!("{p}.min"), *min)?;
                    finite3(&format!("{p}.max"), *max)?;
                    box_order(&format!("{p}.max"), *min, *max)?;
                    self.material_ref(&format!("{p}.material"), material)?;
                    n_planes += 6;
                }
            }
        }
        if n_planes > MAX_PLANES {
            return Err(SceneError::invalid(
                "walls",
                format!(
                    "at most {MAX_PLANES} planes are supported after expansion (a box counts as 6), got {n_planes}"
                ),
            ));
        }

        // --- boundary objects
        super::object::validate_objects(&self.objects)?;
        for (i, o) in self.objects.iter().enumerate() {
            self.material_ref(&format!("objects[{i}].material"), o.material())?;
        }

        // --- every interaction the scene needs
        let type_mats: Vec<usize> = (0..self.particle_types.len()).map(|t| self.type_material(t)).collect();
        let need = |a: usize, b: usize, why: String| -> R {
            if self.interaction(a, b).is_some() {
                Ok(())
            } else {
                Err(SceneError::invalid(
                    "interactions",
                    format!(
                        "missing entry for materials [{:?}, {:?}], needed by {why}",
                        self.materials[a].name, self.materials[b].name
                    ),
                ))
            }
        };
        for (ti, &a) in type_mats.iter().enumerate() {
            for (tj, &b) in type_mats.iter().enumerate().skip(ti) {
                need(a, b, format!("particle_types[{ti}] and particle_types[{tj}]"))?;
            }
            for (wi, w) in self.walls.iter().enumerate() {
                let (Wall::Plane { material, .. } | Wall::Box { material, .. }) = w;
                let b = self.material_ref(&format!("walls[{wi}].material"), material)?;
                need(a, b, format!("particle_types[{ti}] and walls[{wi}]"))?;
            }
            for (oi, o) in self.objects.iter().enumerate() {
                let b = self.material_ref(&format!("objects[{oi}].material"), o.material())?;
                need(a, b, format!("particle_types[{ti}] and objects[{oi}]"))?;
            }
        }

        // --- fills
        for (i, f) in self.fill.iter().enumerate() {
            let p = format!("fill[{i}]");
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
                    let (ti, r) =
                        self.region_fill(&p, particle_type, *count, *min, *max, *velocity, *random_orientation)?;
                    box_order(&format!("{p}.max"), *min, *max)?;
                    if let Some(s) = spacing {
                        positive(&format!("{p}.spacing"), *s)?;
                        // Polyhedra may stand closer than their bounding spheres: the
                        // exact overlap check decides.
                        let poly = self.particle_types[ti].shape == Shape::Polyhedron;
                        if *s < 2.0 * r && !poly {
                            return Err(SceneError::invalid(
                                format!("{p}.spacing"),
                                format!(
                                    "must be >= 2 * radius of particle type {particle_type:?} = {}, got {}",
                                    fv(2.0 * r),
                                    fv(*s)
                                ),
                            ));
                        }
                    }
                    finite(&format!("{p}.jitter"), *jitter)?;
                    if !(0.0..=1.0).contains(jitter) {
                        return Err(SceneError::invalid(
                            format!("{p}.jitter"),
                            format!("must be in [0, 1], got {}", fv(*jitter)),
                        ));
                    }
                    let lat = Lattice::new(*min, *max, r, *spacing, *jitter, *seed);
                    let cap = lat.capacity();
                    if *count > cap {
                        return Err(SceneError::invalid(
                            format!("{p}.count"),
                            format!(
                                "the region holds at most {cap} particles ({} x {} x {} at spacing {} m), got {count}",
                                lat.n[0],
                                lat.n[1],
                                lat.n[2],
                                fv(lat.spacing)
                            ),
                        ));
                    }
                }
                Fill::Random { particle_type, count, min, max, seed: _, velocity, random_orientation } => {
                    let (_, r) =
                        self.region_fill(&p, particle_type, *count, *min, *max, *velocity, *random_orientation)?;
                    box_fits(&p, *min, *max, r, particle_type)?;
                    let volume: f64 = (0..3).map(|a| max[a] - min[a]).product();
                    let fraction = *count as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / volume;
                    if !(fraction <= MAX_RANDOM_FRACTION) {
                        return Err(SceneError::invalid(
                            format!("{p}.count"),
                            format!(
                                "{count} bounding spheres of radius {} m would fill {}% of the region's volume; \
                                 random packing jams near 38%, so at most {}% is attempted: enlarge the region \
                                 or lower count (a lattice fill packs denser)",
                                fv(r),
                                fv(sig(100.0 * fraction)),
                                fv(100.0 * MAX_RANDOM_FRACTION)
                            ),
                        ));
                    }
                }
                Fill::Explicit { particles } => {
                    if particles.is_empty() {
                        return Err(SceneError::invalid(format!("{p}.particles"), "must not be empty"));
                    }
                    if particles.len() as u64 > MAX_PARTICLES {
                        return Err(SceneError::invalid(
                            format!("{p}.particles"),
                            format!("at most {MAX_PARTICLES} particles (the particle limit), got {}", particles.len()),
                        ));
                    }
                    for (j, q) in particles.iter().enumerate() {
                        let ok = self.type_index(&q.particle_type).is_some()
                            && [q.position, q.velocity, q.angular_velocity]
                                .iter()
                                .all(|v| v.iter().all(|x| x.is_finite()))
                            && quaternion_ok(q.orientation);
                        if ok {
                            continue; // no per-particle string formatting on the good path
                        }
                        let pj = format!("{p}.particles[{j}]");
                        self.type_ref(&format!("{pj}.particle_type"), &q.particle_type)?;
                        finite3(&format!("{pj}.position"), q.position)?;
                        finite3(&format!("{pj}.velocity"), q.velocity)?;
                        finite3(&format!("{pj}.angular_velocity"), q.angular_velocity)?;
                        if !quaternion_ok(q.orientation) {
                            return Err(SceneError::invalid(
                                format!("{pj}.orientation"),
                                format!(
                                    "must be a quaternion [w, x, y, z] of finite numbers, not all zero, got {:?}",
                                    q.orientation
                                ),
                            ));
                        }
                    }
                }
            }
        }
        let total = self.particle_count();
        if total == 0 && self.sources.is_empty() {
            return Err(SceneError::invalid("fill", "total particle count must be > 0, got 0"));
        }
        if total > MAX_PARTICLES {
            return Err(SceneError::invalid(
                "fill",
                format!("total particle count must be <= {MAX_PARTICLES}, got {total}"),
            ));
        }
        self.validate_sources(total)
    }

    /// Range and reference checks of the sources; `initial`: the particles of the fills.
    fn validate_sources(&self, initial: u64) -> R {
        let planes = self.planes();
        let mut names: Vec<String> = Vec::new();
        let mut total = initial;
        for (i, s) in self.sources.iter().enumerate() {
            let p = format!("sources[{i}]");
            if let Some(name) = &s.name {
                super::sink::check_name(&format!("{p}.name"), name)?;
            }
            let name = s.output_name(i);
            if names.contains(&name) {
                return Err(SceneError::invalid(format!("{p}.name"), format!("duplicate source name {name:?}")));
            }
            names.push(name);
            let ti = self.type_ref(&format!("{p}.particle_type"), &s.particle_type)?;
            let r = self.particle_types[ti].radius;
            positive(&format!("{p}.rate"), s.rate)?;
            finite3(&format!("{p}.min"), s.min)?;
            finite3(&format!("{p}.max"), s.max)?;
            box_fits(&p, s.min, s.max, r, &s.particle_type)?;
            non_negative(&format!("{p}.t_start"), s.t_start)?;
            if s.t_start >= self.duration {
                return Err(SceneError::invalid(
                    format!("{p}.t_start"),
                    format!(
                        "must be < duration = {} s (the source would never insert), got {}",
                        fv(self.duration),
                        fv(s.t_start)
                    ),
                ));
            }
            if let Some(te) = s.t_end {
                finite(&format!("{p}.t_end"), te)?;
                if te <= s.t_start {
                    return Err(SceneError::invalid(
                        format!("{p}.t_end"),
                        format!("must be > t_start = {} s, got {}", fv(s.t_start), fv(te)),
                    ));
                }
            }
            if let Some(c) = s.count {
                if c == 0 {
                    return Err(SceneError::invalid(format!("{p}.count"), "must be >= 1, got 0"));
                }
            }
            finite3(&format!("{p}.velocity"), s.velocity)?;
            // The region, and so every particle inserted, inside every wall: a box is inside
            // a half-space when its 8 corners are.
            for pl in &planes {
                for c in 0..8 {
                    let x = [0, 1, 2].map(|a| if c >> a & 1 == 0 { s.min[a] } else { s.max[a] });
                    let d: f64 = (0..3).map(|a| (x[a] - pl.point[a]) * pl.normal[a]).sum();
                    if !(d >= 0.0) {
                        return Err(SceneError::invalid(
                            p,
                            format!(
                                "the region {} .. {} must lie inside the walls' domain; its corner {} is outside {}",
                                fv3(s.min),
                                fv3(s.max),
                                fv3(x),
                                self.wall_desc(pl)
                            ),
                        ));
                    }
                }
            }
            let due = s.scheduled(self.duration);
            total = total.saturating_add(due);
            if total > MAX_PARTICLES {
                return Err(SceneError::invalid(
                    format!("{p}.rate"),
                    format!(
                        "the fills and sources would make {total} particles over the run (this source {due}), \
                         more than the particle limit {MAX_PARTICLES}: lower the rate or set t_end or count"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A box region that must hold a particle of radius `r` wholly: `max >= min + 2 r` per axis
/// (to a 1e-9 relative tolerance, so an exactly fitting region is not lost to rounding;
/// and `max > min`).
fn box_fits(p: &str, min: [f64; 3], max: [f64; 3], r: f64, type_name: &str) -> R {
    box_order(&format!("{p}.max"), min, max)?;
    for a in 0..3 {
        if max[a] - min[a] < 2.0 * r * (1.0 - 1e-9) {
            return Err(SceneError::invalid(
                format!("{p}.max[{a}]"),
                format!(
                    "the region must be at least 2 * radius of particle type {type_name:?} = {} m wide to hold one, \
                     got max[{a}] - min[{a}] = {} m",
                    fv(2.0 * r),
                    fv(sig(max[a] - min[a]))
                ),
            ));
        }
    }
    Ok(())
}

/// A quaternion that can be normalised.
fn quaternion_ok(q: [f64; 4]) -> bool {
    q.iter().all(|c| c.is_finite()) && q.iter().map(|c| c * c).sum::<f64>() > 1e-12
}

/// Penetration depth (m, 0 when apart) of two particles of which at least one is a
/// polyhedron, by the kernels' own narrow phase, in `Real` about the first centre.
fn shape_overlap(
    g: &Geometry,
    (xa, ta, qa): ([f64; 3], u32, [f64; 4]),
    (xb, tb, qb): ([f64; 3], u32, [f64; 4]),
) -> f64 {
    let d = Vec3::new((xb[0] - xa[0]) as Real, (xb[1] - xa[1]) as Real, (xb[2] - xa[2]) as Real);
    let q = |q: [f64; 4]| Quat::from4(q.map(|c| c as Real));
    let (sa, sb) = (g.ptype(ta), g.ptype(tb));
    let c = match (sa.shape == kshape::SPHERE, sb.shape == kshape::SPHERE) {
        (true, _) => contact_sphere_poly(Vec3::ZERO, sa.radius, d, q(qb), &g.poly(tb)),
        (false, true) => contact_sphere_poly(d, sb.radius, Vec3::ZERO, q(qa), &g.poly(ta)),
        (false, false) => contact_poly_poly(Vec3::ZERO, q(qa), &g.poly(ta), d, q(qb), &g.poly(tb)),
    };
    c.map_or(0.0, |c| c.depth as f64)
}
