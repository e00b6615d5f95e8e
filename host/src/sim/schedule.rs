//! The order of a time step's stages, written once for every way a run steps: one step at a
//! time, chained steps (the CPU), a batch of steps without status reads (the GPU), and a
//! subdomain of a decomposed run.
//!
//! A step is the first integration half; then the status check, the rebuild when the skin
//! is used up; the objects posed for the end of the step; the forces; the second half.
//! Where runs differ they do so through [`StepHooks`]: a decomposed run reduces the status
//! over its ranks, re-partitions instead of rebuilding and refreshes its halo after the
//! step.

use blaze_kernels::params::{flags, StepParams};
use blaze_kernels::status;

use super::Simulation;
use crate::backend::Status;
use crate::error::Error;

/// What a stepper does around the fixed stage order.
pub(crate) trait StepHooks {
    /// The simulation stepped.
    fn sim(&mut self) -> &mut Simulation;
    /// The status the step acts on, from this backend's own.
    fn reduce(&mut self, local: Status) -> Result<Status, Error>;
    /// Stops the run on a non-finite state or an overlap past the guard (`step`: the step
    /// the status belongs to).
    fn check(&mut self, st: &Status, step: u64) -> Result<(), Error>;
    /// Fresh neighbour lists.
    fn rebuild(&mut self) -> Result<(), Error>;
    /// After the step's last stage.
    fn after_step(&mut self) -> Result<(), Error>;
}

/// One time step.
pub(crate) fn step(h: &mut impl StepHooks) -> Result<(), Error> {
    let st = first_half(h.sim())?;
    finish_step(h, &st, false)
}

/// The first integration half and the status it leaves (the reductions' identity when the
/// domain holds no particle: it still takes part in every reduction).
pub(crate) fn first_half(sim: &mut Simulation) -> Result<Status, Error> {
    if sim.params.n == 0 {
        return Ok(Status::INIT);
    }
    let p = sim.params;
    sim.timed(|s| s.backend.stages().integrate_pre(&p), |t| &mut t.integrate)?;
    sim.read_status()
}

/// The rest of a step after its first half, whose status is `local`: the checks, the
/// rebuild if due, then [`second_half`]; with `next_pre` the next step's first half too.
pub(crate) fn finish_step(h: &mut impl StepHooks, local: &Status, next_pre: bool) -> Result<(), Error> {
    let sim = h.sim();
    if sim.params.n > 0 {
        sim.backend.stages().reset_status(&status::STEP_WORDS)?;
    }
    let st = h.reduce(*local)?;
    let step = h.sim().step + 1;
    h.check(&st, step)?;
    if st.rebuild_due(h.sim().params.skin) {
        h.rebuild()?;
    }
    let sim = h.sim();
    let p = sim.force_params();
    second_half(sim, &p, next_pre)?;
    sim.step += 1;
    h.after_step()
}

/// One step of a batch (`p` carries `flags::BATCH`): the first half, then the second with
/// no status read between; the kernels test for the events the host would act on and stop
/// the batch's later kernels themselves (`blaze_kernels::status`). With `loads`, the force
/// stage records the objects' loads.
pub(crate) fn batched_step(sim: &mut Simulation, p: &StepParams, loads: bool) -> Result<(), Error> {
    sim.backend.stages().integrate_pre(p)?;
    let mut p = *p;
    if loads && p.n_objects > 0 {
        p.flags |= flags::OBJECT_LOADS;
    }
    second_half(sim, &p, false)
}

/// The objects posed for the end of the step, the forces and the second integration half
/// (with `next_pre`, the next step's first half in the same pass: `Stages::force_post_pre`).
/// A domain without particles only keeps the poses, for particles that arrive later.
pub(crate) fn second_half(sim: &mut Simulation, p: &StepParams, next_pre: bool) -> Result<(), Error> {
    let t = (sim.step + 1) as f64 * f64::from(sim.params.dt);
    if sim.params.n == 0 {
        sim.objects.iter_mut().for_each(|o| {
            o.update(t);
        });
        return Ok(());
    }
    sim.update_objects(t)?;
    if next_pre {
        // The CPU integrates in the force stage's last pass: timed as the force stage.
        sim.timed(|s| s.backend.stages().force_post_pre(p), |t| &mut t.force)
    } else {
        sim.timed(|s| s.backend.stages().force(p), |t| &mut t.force)?;
        sim.timed(|s| s.backend.stages().integrate_post(p), |t| &mut t.integrate)
    }
}
