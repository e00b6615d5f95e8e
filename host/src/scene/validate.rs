//! Range and reference checks. Every error names the field path, the rule and the bad value.

use super::fill::Lattice;
use super::{
    fv, fv3, Fill, Scene, SceneError, Wall, MAX_PARTICLES, MAX_PARTICLE_TYPES, MAX_PLANES,
    MAX_SIZE_RATIO, MAX_STEPS,
};

type R = Result<(), SceneError>;

fn finite(path: &str, x: f64) -> R {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SceneError::invalid(
            path,
            format!("must be finite, got {}", fv(x)),
        ))
    }
}

fn positive(path: &str, x: f64) -> R {
    finite(path, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(
            path,
            format!("must be > 0, got {}", fv(x)),
        ))
    }
}

fn non_negative(path: &str, x: f64) -> R {
    finite(path, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(
            path,
            format!("must be >= 0, got {}", fv(x)),
        ))
    }
}

fn finite3(path: &str, v: [f64; 3]) -> R {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{path}[{i}]"), *x)?;
    }
    Ok(())
}

fn quoted_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|n| format!("\"{n}\"")).collect();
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
            return Err(SceneError::invalid(
                path,
                format!("duplicate name \"{n}\", already used by {list}[{j}]"),
            ));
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
            format!(
                "must be > min on every axis, got max {} with min {}",
                fv3(max),
                fv3(min)
            ),
        ))
    }
}

impl Scene {
    /// Checks every range and reference, then runs the fills (without storing the
    /// particles) to check that every particle centre starts inside every wall.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_structure()?;
        self.walk_particles(|_| {})
    }

    fn material_ref(&self, path: &str, name: &str) -> Result<usize, SceneError> {
        self.material_index(name).ok_or_else(|| {
            SceneError::invalid(
                path,
                format!(
                    "unknown material \"{name}\", allowed values: {}",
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
                    "unknown particle type \"{name}\", allowed values: {}",
                    quoted_list(self.particle_types.iter().map(|t| t.name.as_str()))
                ),
            )
        })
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

        // --- materials
        if self.materials.is_empty() {
            return Err(SceneError::invalid("materials", "must not be empty"));
        }
        unique_names("materials", self.materials.iter().map(|m| m.name.as_str()))?;
        for (i, m) in self.materials.iter().enumerate() {
            positive(&format!("materials[{i}].density"), m.density)?;
        }

        // --- particle types
        if self.particle_types.is_empty() {
            return Err(SceneError::invalid("particle_types", "must not be empty"));
        }
        if self.particle_types.len() > MAX_PARTICLE_TYPES {
            return Err(SceneError::invalid(
                "particle_types",
                format!(
                    "at most {MAX_PARTICLE_TYPES} particle types are supported, got {}",
                    self.particle_types.len()
                ),
            ));
        }
        unique_names(
            "particle_types",
            self.particle_types.iter().map(|t| t.name.as_str()),
        )?;
        for (i, t) in self.particle_types.iter().enumerate() {
            positive(&format!("particle_types[{i}].radius"), t.radius)?;
            self.material_ref(&format!("particle_types[{i}].material"), &t.material)?;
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
        let (rmin, rmax) = (
            self.particle_types[imin].radius,
            self.particle_types[imax].radius,
        );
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
                        "duplicate pair [\"{}\", \"{}\"], already given by interactions[{j}]",
                        it.materials[0], it.materials[1]
                    ),
                ));
            }
            pairs.push(key);
            match (it.stiffness, it.contact_time) {
                (Some(k), None) => positive(&format!("{p}.stiffness"), k)?,
                (None, Some(t)) => positive(&format!("{p}.contact_time"), t)?,
                (s, _) => return Err(SceneError::invalid(
                    p,
                    format!(
                        "give exactly one of \"stiffness\" (N/m) and \"contact_time\" (s), got {}",
                        if s.is_some() { "both" } else { "neither" }
                    ),
                )),
            }
            let e = it.restitution;
            finite(&format!("{p}.restitution"), e)?;
            if !(e > 0.0 && e <= 1.0) {
                return Err(SceneError::invalid(
                    format!("{p}.restitution"),
                    format!("must be in (0, 1], got {}", fv(e)),
                ));
            }
            non_negative(&format!("{p}.friction"), it.friction)?;
            let r = it.tangential_stiffness_ratio;
            finite(&format!("{p}.tangential_stiffness_ratio"), r)?;
            if !(0.0..=1.0).contains(&r) {
                return Err(SceneError::invalid(
                    format!("{p}.tangential_stiffness_ratio"),
                    format!("must be in [0, 1], got {}", fv(r)),
                ));
            }
            non_negative(
                &format!("{p}.tangential_damping_ratio"),
                it.tangential_damping_ratio,
            )?;
        }

        // --- walls
        let mut n_planes = 0usize;
        for (i, w) in self.walls.iter().enumerate() {
            let p = format!("walls[{i}]");
            match w {
                Wall::Plane {
                    point,
                    normal,
                    material,
                } => {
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

        // --- every interaction the scene needs
        let type_mats: Vec<usize> = (0..self.particle_types.len())
            .map(|t| self.type_material(t))
            .collect();
        let need = |a: usize, b: usize, why: String| -> R {
            if self.interaction(a, b).is_some() {
                Ok(())
            } else {
                Err(SceneError::invalid(
                    "interactions",
                    format!(
                        "missing entry for materials [\"{}\", \"{}\"], needed by {why}",
                        self.materials[a].name, self.materials[b].name
                    ),
                ))
            }
        };
        for (ti, &a) in type_mats.iter().enumerate() {
            for (tj, &b) in type_mats.iter().enumerate().skip(ti) {
                need(
                    a,
                    b,
                    format!("particle_types[{ti}] and particle_types[{tj}]"),
                )?;
            }
            for (wi, w) in self.walls.iter().enumerate() {
                let (Wall::Plane { material, .. } | Wall::Box { material, .. }) = w;
                let b = self.material_ref(&format!("walls[{wi}].material"), material)?;
                need(a, b, format!("particle_types[{ti}] and walls[{wi}]"))?;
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
                } => {
                    let ti = self.type_ref(&format!("{p}.particle_type"), particle_type)?;
                    let r = self.particle_types[ti].radius;
                    if *count == 0 {
                        return Err(SceneError::invalid(
                            format!("{p}.count"),
                            "must be >= 1, got 0",
                        ));
                    }
                    if *count > MAX_PARTICLES {
                        return Err(SceneError::invalid(
                            format!("{p}.count"),
                            format!("must be <= {MAX_PARTICLES} (the particle limit), got {count}"),
                        ));
                    }
                    finite3(&format!("{p}.min"), *min)?;
                    finite3(&format!("{p}.max"), *max)?;
                    box_order(&format!("{p}.max"), *min, *max)?;
                    if let Some(s) = spacing {
                        positive(&format!("{p}.spacing"), *s)?;
                        if *s < 2.0 * r {
                            return Err(SceneError::invalid(
                                format!("{p}.spacing"),
                                format!(
                                    "must be >= 2 * radius of particle type \"{particle_type}\" = {}, got {}",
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
                    finite3(&format!("{p}.velocity"), *velocity)?;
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
                Fill::Explicit { particles } => {
                    if particles.is_empty() {
                        return Err(SceneError::invalid(
                            format!("{p}.particles"),
                            "must not be empty",
                        ));
                    }
                    if particles.len() as u64 > MAX_PARTICLES {
                        return Err(SceneError::invalid(
                            format!("{p}.particles"),
                            format!(
                                "at most {MAX_PARTICLES} particles (the particle limit), got {}",
                                particles.len()
                            ),
                        ));
                    }
                    for (j, q) in particles.iter().enumerate() {
                        let ok = self.type_index(&q.particle_type).is_some()
                            && [q.position, q.velocity, q.angular_velocity]
                                .iter()
                                .all(|v| v.iter().all(|x| x.is_finite()));
                        if ok {
                            continue; // no per-particle string formatting on the good path
                        }
                        let pj = format!("{p}.particles[{j}]");
                        self.type_ref(&format!("{pj}.particle_type"), &q.particle_type)?;
                        finite3(&format!("{pj}.position"), q.position)?;
                        finite3(&format!("{pj}.velocity"), q.velocity)?;
                        finite3(&format!("{pj}.angular_velocity"), q.angular_velocity)?;
                    }
                }
            }
        }
        let total = self.particle_count();
        if total == 0 {
            return Err(SceneError::invalid(
                "fill",
                "total particle count must be > 0, got 0",
            ));
        }
        if total > MAX_PARTICLES {
            return Err(SceneError::invalid(
                "fill",
                format!("total particle count must be <= {MAX_PARTICLES}, got {total}"),
            ));
        }
        Ok(())
    }
}
