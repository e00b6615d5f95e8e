//! Sources of a scene (`"sources"`): box regions that insert particles at a rate while the
//! run goes (pouring). See docs/SCENES.md#sources. The scene model and the schedule live
//! here; the insertion itself is `Simulation::apply_sources` (host/src/sim.rs), done at
//! the sink checks.

use serde::{Deserialize, Serialize};

use super::fill::SplitMix64;

/// One source: particles of one type inserted at `rate` at random places in a box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// Name used in the summary (optional; default `source<i>`); letters, digits, `_`, `-`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Name of a particle type in `particle_types`.
    pub particle_type: String,
    /// Particles per second, > 0.
    pub rate: f64,
    /// Lower corner of the region (m), finite; the particles are inserted wholly inside it.
    pub min: [f64; 3],
    /// Upper corner (m), finite, >= `min + 2 r` on every axis.
    pub max: [f64; 3],
    /// Start of the insertion (s), >= 0 and < `duration` (optional; default 0).
    #[serde(default)]
    pub t_start: f64,
    /// End of the insertion (s), > `t_start` (optional; default: the end of the run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_end: Option<f64>,
    /// Most particles to insert, >= 1 (optional; default: no limit but the time window).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// Initial velocity of the inserted particles (m/s), finite (optional; default zero).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// PRNG seed of the positions and orientations (optional; default 0); mixed with the
    /// source's index, so two sources with one seed still draw different streams.
    #[serde(default)]
    pub seed: u64,
}

impl Source {
    /// Particles due by time `t` (s): `floor(rate * (min(t, t_end) - t_start))`, none
    /// before `t_start`, at most `count`. Computed in f64 from the step count, so every
    /// backend and a resumed run see the same numbers at the same steps; a product a
    /// rounding error below a whole number (1e-9 relative) counts as that number, so 2000/s
    /// checked every 5 ms gives 10 at every check.
    pub fn scheduled(&self, t: f64) -> u64 {
        let end = self.t_end.map_or(t, |e| e.min(t));
        let x = self.rate * (end - self.t_start);
        let x = (x + 1e-9 * x.abs().max(1.0)).floor();
        // `as` saturates (and maps NaN to 0).
        let k = if x > 0.0 { x as u64 } else { 0 };
        self.count.map_or(k, |c| k.min(c))
    }

    /// Name in output: `name`, else `source<index>`.
    pub fn output_name(&self, index: usize) -> String {
        self.name.clone().unwrap_or_else(|| format!("source{index}"))
    }

    /// Initial state of the source's random stream (SplitMix64).
    pub fn rng_start(&self, index: usize) -> u64 {
        SplitMix64::at(self.seed, index as u64)
    }
}
