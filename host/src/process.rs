//! Process outputs of a run (docs/OUTPUT.md#process-outputs): a silo's discharged mass and
//! its steady mass flow rate, the force, torque and drive power of each boundary object,
//! and a mill's power draw per revolution.
//!
//! [`Monitor`] is fed by `blaze run` every `monitor_interval`: it appends to
//! `discharge.csv` (scenes with sinks) and `objects.csv` (scenes with objects) and keeps
//! the samples it needs for the headline figures of `summary.json`.

use std::f64::consts::PI;
use std::path::Path;

use serde::Serialize;

use crate::backend::ObjectLoad;
use crate::error::Error;
use crate::io::TimeSeries;
use crate::scene::Scene;
use crate::sim::{Simulation, SinkTally, SourceTally};

/// Least-squares straight line of discharged mass against time over the steady part.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FlowFit {
    /// Slope (kg/s): the steady mass flow rate.
    pub rate_kg_s: f64,
    /// First and last sample time of the fit (s).
    pub t_start_s: f64,
    /// Last sample time of the fit (s).
    pub t_end_s: f64,
    /// Samples in the fit.
    pub samples: usize,
    /// Coefficient of determination of the line (1 = straight).
    pub r_squared: f64,
}

/// The mass flow rate over the steady part of a discharge: the samples whose discharged
/// mass lies between `lo` and `hi` of the final discharged mass (`0.2`, `0.8` in `blaze
/// run`: the start-up and the emptying tail left out). `None` with fewer than 5 samples
/// there or no time span.
pub fn steady_flow_rate(t: &[f64], m: &[f64], lo: f64, hi: f64) -> Option<FlowFit> {
    let total = *m.last()?;
    if total <= 0.0 {
        return None;
    }
    let pts: Vec<(f64, f64)> =
        t.iter().zip(m).filter(|(_, &y)| y >= lo * total && y <= hi * total).map(|(&x, &y)| (x, y)).collect();
    fit_line(&pts)
}

/// Least-squares line through `pts` (at least 5, distinct times).
pub fn fit_line(pts: &[(f64, f64)]) -> Option<FlowFit> {
    if pts.len() < 5 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let r2 = if syy > 0.0 { sxy * sxy / (sxx * syy) } else { 1.0 };
    Some(FlowFit {
        rate_kg_s: slope,
        t_start_s: pts[0].0,
        t_end_s: pts[pts.len() - 1].0,
        samples: pts.len(),
        r_squared: r2,
    })
}

/// Discharge headline figures.
#[derive(Clone, Debug, Serialize)]
pub struct DischargeSummary {
    /// Mass removed by all sinks (kg).
    pub discharged_mass_kg: f64,
    /// Particles removed by all sinks.
    pub discharged_particles: u64,
    /// Particles left in the simulation.
    pub particles_left: usize,
    /// Mass left (kg); plus `discharged_mass_kg` it is the initial mass plus the mass the
    /// sources inserted.
    pub mass_left_kg: f64,
    /// Per sink: name and tally.
    pub sinks: Vec<(String, SinkTally)>,
    /// Steady mass flow rate (kg/s), fitted between 20% and 80% of the discharged mass;
    /// absent when too few samples fall there.
    pub mass_flow_rate_kg_s: Option<f64>,
    /// The fit behind `mass_flow_rate_kg_s`.
    pub flow_fit: Option<FlowFit>,
}

/// What the sources inserted.
#[derive(Clone, Debug, Serialize)]
pub struct InflowSummary {
    /// Particles inserted by all sources.
    pub inserted_particles: u64,
    /// Their mass (kg).
    pub inserted_mass_kg: f64,
    /// Particles scheduled by the end but not inserted (their regions were full).
    pub shortfall_particles: u64,
    /// Per source: name, tally (`pending` is its shortfall) and the particles scheduled.
    pub sources: Vec<SourceSummary>,
}

/// One source over the run.
#[derive(Clone, Debug, Serialize)]
pub struct SourceSummary {
    /// Output name.
    pub name: String,
    /// Particles scheduled by the end of the run.
    pub scheduled: u64,
    /// What went in; `pending` is the shortfall.
    #[serde(flatten)]
    pub tally: SourceTally,
}

/// One object's loads over the run.
#[derive(Clone, Debug, Serialize)]
pub struct ObjectSummary {
    /// Output name.
    pub name: String,
    /// Mean force of the particles on it over the samples (N).
    pub mean_force_n: [f64; 3],
    /// Mean torque about its rotation centre (N m).
    pub mean_torque_nm: [f64; 3],
    /// Mean drive power (W): what a motor must deliver to keep it on its prescribed
    /// motion, `-(F . v + T . omega)`; zero for still objects.
    pub mean_power_w: f64,
}

/// Mean drive power of each moving object over one revolution.
#[derive(Clone, Debug, Serialize)]
pub struct RevolutionPower {
    /// Revolution index (0: the first after t = 0).
    pub revolution: usize,
    /// Start (s).
    pub t_start_s: f64,
    /// End (s).
    pub t_end_s: f64,
    /// Per object (in `objects` order): mean power (W).
    pub power_w: Vec<f64>,
    /// Sum over objects (W).
    pub total_power_w: f64,
}

/// Power draw of a scene with rotating objects, per revolution of the first rotating one.
#[derive(Clone, Debug, Serialize)]
pub struct MillPower {
    /// Revolution period (s).
    pub period_s: f64,
    /// Object names, the order of `power_w`.
    pub objects: Vec<String>,
    /// Complete revolutions.
    pub revolutions: Vec<RevolutionPower>,
    /// Mean total power over the last complete revolution (W).
    pub last_revolution_power_w: Option<f64>,
}

/// Process figures of `summary.json`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ProcessSummary {
    /// Scenes with sinks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discharge: Option<DischargeSummary>,
    /// Scenes with sources.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inflow: Option<InflowSummary>,
    /// Scenes with objects.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<ObjectSummary>,
    /// Scenes with a rotating object.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub power: Option<MillPower>,
}

/// An object's prescribed motion in f64 from the scene: (velocity, angular velocity).
fn motions(scene: &Scene) -> Vec<([f64; 3], [f64; 3])> {
    (0..scene.objects.len())
        .map(|i| {
            // Attached objects move as their target.
            let o = crate::scene::object_motion(&scene.objects, i);
            let w = o.rotation.map_or([0.0; 3], |r| {
                let a = crate::scene::unit(r.axis);
                let s = r.rpm * 2.0 * PI / 60.0;
                [a[0] * s, a[1] * s, a[2] * s]
            });
            (o.velocity, w)
        })
        .collect()
}

/// Drive power of one object: `-(F . v + T . omega)` with F, T the particles' load on it.
pub fn drive_power(load: &ObjectLoad, v: [f64; 3], w: [f64; 3]) -> f64 {
    -(0..3).map(|d| load.force[d] * v[d] + load.torque[d] * w[d]).sum::<f64>()
}

/// Samples of a run and the CSV files they go to.
pub struct Monitor {
    discharge: Option<TimeSeries>,
    objects: Option<TimeSeries>,
    motion: Vec<([f64; 3], [f64; 3])>,
    names: Vec<String>,
    /// (time, discharged mass) samples.
    mass: (Vec<f64>, Vec<f64>),
    /// Time and per-object (load, power) samples.
    loads: Vec<(f64, Vec<(ObjectLoad, f64)>)>,
}

impl Monitor {
    /// Creates `discharge.csv` (when the scene has sinks) and `objects.csv` (objects) in `out`.
    /// `previous`: the directory and step of the checkpoint a resumed run continues
    /// (its rows before that step are carried over, see [`TimeSeries::continuing`]).
    pub fn new(out: &Path, scene: &Scene, sim: &Simulation, previous: Option<(&Path, u64)>) -> Result<Monitor, Error> {
        let series = |name: &str, h: &[&str]| match previous {
            Some((dir, step)) => TimeSeries::continuing(&out.join(name), h, &dir.join(name), step),
            None => TimeSeries::new(&out.join(name), h),
        };
        let discharge = if scene.sinks.is_empty() {
            None
        } else {
            let mut h: Vec<String> = ["time_s", "step", "particles_left", "discharged_particles", "discharged_kg"]
                .map(String::from)
                .to_vec();
            h.extend(sim.world.sink_names.iter().map(|n| format!("{n}_kg")));
            let h: Vec<&str> = h.iter().map(String::as_str).collect();
            Some(series("discharge.csv", &h)?)
        };
        let objects = if scene.objects.is_empty() {
            None
        } else {
            let mut h: Vec<String> = vec!["time_s".into(), "step".into()];
            for n in &sim.world.object_names {
                for c in ["fx_n", "fy_n", "fz_n", "tx_nm", "ty_nm", "tz_nm", "power_w"] {
                    h.push(format!("{n}_{c}"));
                }
            }
            let h: Vec<&str> = h.iter().map(String::as_str).collect();
            Some(series("objects.csv", &h)?)
        };
        Ok(Monitor {
            discharge,
            objects,
            motion: motions(scene),
            names: sim.world.object_names.clone(),
            mass: (Vec::new(), Vec::new()),
            loads: Vec::new(),
        })
    }

    /// `true` when the scene has objects (loads must be recorded on sampled steps).
    pub fn wants_loads(&self) -> bool {
        self.objects.is_some()
    }

    /// Records a discharge sample (after the sinks were applied).
    pub fn push_discharge(&mut self, sim: &Simulation) -> Result<(), Error> {
        if let Some(ts) = &mut self.discharge {
            let m = sim.removed_mass();
            let mut row =
                vec![sim.time(), sim.step as f64, sim.particle_count() as f64, sim.removed_ids.len() as f64, m];
            row.extend(sim.removed.iter().map(|t| t.mass_kg));
            ts.push(&row)?;
            self.mass.0.push(sim.time());
            self.mass.1.push(m);
        }
        Ok(())
    }

    /// Records the objects' loads of the last force stage (time `t`).
    pub fn push_loads(&mut self, t: f64, step: u64, loads: &[ObjectLoad]) -> Result<(), Error> {
        if let Some(ts) = &mut self.objects {
            let mut row = vec![t, step as f64];
            let mut sample = Vec::with_capacity(loads.len());
            for (l, &(v, w)) in loads.iter().zip(&self.motion) {
                let p = drive_power(l, v, w);
                row.extend_from_slice(&l.force);
                row.extend_from_slice(&l.torque);
                row.push(p);
                sample.push((*l, p));
            }
            ts.push(&row)?;
            self.loads.push((t, sample));
        }
        Ok(())
    }

    /// Flushes the CSV files, plots them into `out/plots` and returns the headline figures.
    #[cfg_attr(not(feature = "pictures"), allow(unused_variables))] // `out`: where the plots go
    pub fn finish(mut self, out: &Path, sim: &mut Simulation) -> Result<ProcessSummary, Error> {
        let mut summary = ProcessSummary::default();
        if let Some(mut ts) = self.discharge.take() {
            ts.flush()?;
            #[cfg(feature = "pictures")]
            crate::io::plot::plot_timeseries(&out.join("discharge.csv"), &out.join("plots"), None)?;
            let fit = steady_flow_rate(&self.mass.0, &self.mass.1, 0.2, 0.8);
            summary.discharge = Some(DischargeSummary {
                discharged_mass_kg: sim.removed_mass(),
                discharged_particles: sim.removed_ids.len() as u64,
                particles_left: sim.particle_count(),
                mass_left_kg: {
                    let st = sim.state()?;
                    sim.world.mass_of(&st)
                },
                sinks: sim.world.sink_names.iter().cloned().zip(sim.removed.iter().copied()).collect(),
                mass_flow_rate_kg_s: fit.map(|f| f.rate_kg_s),
                flow_fit: fit,
            });
        }
        if !sim.world.sources.is_empty() {
            let t = sim.step as f64 * sim.world.dt;
            let sources: Vec<SourceSummary> = sim
                .world
                .sources
                .iter()
                .zip(&sim.inserted)
                .zip(&sim.world.source_names)
                .map(|((s, k), name)| {
                    let scheduled = s.scheduled(t);
                    SourceSummary {
                        name: name.clone(),
                        scheduled,
                        tally: SourceTally { pending: scheduled.saturating_sub(k.inserted), ..*k },
                    }
                })
                .collect();
            summary.inflow = Some(InflowSummary {
                inserted_particles: sim.inserted_count(),
                inserted_mass_kg: sim.inserted_mass(),
                shortfall_particles: sources.iter().map(|s| s.tally.pending).sum(),
                sources,
            });
        }
        if let Some(mut ts) = self.objects.take() {
            ts.flush()?;
            // Loads were sampled at t = 0 before any force stage recorded them: skip that row.
            let samples: Vec<&(f64, Vec<(ObjectLoad, f64)>)> = self.loads.iter().filter(|s| s.0 > 0.0).collect();
            #[cfg(feature = "pictures")]
            if !samples.is_empty() {
                crate::io::plot::plot_timeseries(&out.join("objects.csv"), &out.join("plots"), None)?;
            }
            let k = samples.len().max(1) as f64;
            for (o, name) in self.names.iter().enumerate() {
                let mut s = ObjectSummary {
                    name: name.clone(),
                    mean_force_n: [0.0; 3],
                    mean_torque_nm: [0.0; 3],
                    mean_power_w: 0.0,
                };
                for (_, row) in &samples {
                    for d in 0..3 {
                        s.mean_force_n[d] += row[o].0.force[d] / k;
                        s.mean_torque_nm[d] += row[o].0.torque[d] / k;
                    }
                    s.mean_power_w += row[o].1 / k;
                }
                summary.objects.push(s);
            }
            // Per revolution of the first rotating object.
            if let Some(w) = self.motion.iter().map(|m| m.1).find(|w| w.iter().any(|c| *c != 0.0)) {
                let speed = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
                let period = 2.0 * PI / speed;
                summary.power = Some(per_revolution(&samples, period, sim.time(), &self.names));
            }
        }
        Ok(summary)
    }
}

/// Mean power of each object over each complete revolution `[r T, (r + 1) T)` that ends
/// by `t_end`, as the mean of the samples in it (samples are evenly spaced in time).
fn per_revolution(samples: &[&(f64, Vec<(ObjectLoad, f64)>)], period: f64, t_end: f64, names: &[String]) -> MillPower {
    let mut revs = Vec::new();
    let complete = (t_end / period * (1.0 + 1e-9)).floor() as usize;
    for r in 0..complete {
        let (a, b) = (r as f64 * period, (r + 1) as f64 * period);
        let inside: Vec<_> = samples.iter().filter(|s| s.0 > a && s.0 <= b).collect();
        if inside.is_empty() {
            continue;
        }
        let power: Vec<f64> =
            (0..names.len()).map(|o| inside.iter().map(|s| s.1[o].1).sum::<f64>() / inside.len() as f64).collect();
        let total = power.iter().sum();
        revs.push(RevolutionPower { revolution: r, t_start_s: a, t_end_s: b, power_w: power, total_power_w: total });
    }
    MillPower {
        period_s: period,
        objects: names.to_vec(),
        last_revolution_power_w: revs.last().map(|r| r.total_power_w),
        revolutions: revs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flow_fit_recovers_a_constant_rate_between_the_ramps() {
        // 2 kg/s from t = 1 to 3 s, start-up and tail slower: the fit sees only 20-80%.
        let t: Vec<f64> = (0..=400).map(|k| k as f64 * 0.01).collect();
        let m: Vec<f64> = t
            .iter()
            .map(|&x| {
                if x < 1.0 {
                    0.5 * x * x
                } else if x < 3.0 {
                    0.5 + 2.0 * (x - 1.0)
                } else {
                    4.5 + 0.1 * (x - 3.0)
                }
            })
            .collect();
        let f = steady_flow_rate(&t, &m, 0.2, 0.8).unwrap();
        assert!((f.rate_kg_s - 2.0).abs() < 1e-9, "{f:?}");
        assert!(f.r_squared > 1.0 - 1e-12);
        assert!(steady_flow_rate(&t[..3], &m[..3], 0.2, 0.8).is_none());
        assert!(steady_flow_rate(&t, &vec![0.0; t.len()], 0.2, 0.8).is_none());
    }

    #[test]
    fn drive_power_opposes_the_particles_torque() {
        // Particles dragging on a drum turning at +1 rad/s about z push back: T_z < 0, P > 0.
        let l = ObjectLoad { force: [0.0; 3], torque: [0.0, 0.0, -3.0] };
        assert_eq!(drive_power(&l, [0.0; 3], [0.0, 0.0, 1.0]), 3.0);
    }
}
