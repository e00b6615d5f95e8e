//! Bytes each stage of a sphere step must move per particle: the figure to hold a stage's
//! measured time against (achieved bandwidth = bytes x particles / time), so that
//! `blaze bench` says how close a stage runs to the card's memory bandwidth.
//!
//! The count is the compulsory traffic: every load and store the kernels issue for a
//! particle's own records and its own neighbour slots, each once, as the 16-byte loads of
//! `blaze_kernels::arrays` (coalesced: the slots are slot-major). Not counted: the
//! partners' records that the force stage gathers by neighbour index (positions of every
//! listed partner, velocities of touching ones), which a sorted bed mostly finds in L1/L2;
//! the status words; the springs of planes within reach that a particle does not touch
//! (and, without friction, of those it touches: no spring tells them). A stage that moves
//! more from DRAM than this re-reads gathered records or writes back local memory
//! (register spills: docs/PERFORMANCE.md); one at this count is at its floor.

use blaze_kernels::math::Real;
use blaze_kernels::params::{flags, Integrator, StepParams};
use serde::Serialize;

use crate::checkpoint::FullState;

/// A four-lane record (`[Real; 4]`).
const REC: f64 = (4 * std::mem::size_of::<Real>()) as f64;
/// A `u32` (ids, counts, neighbour indices, far-plane bits).
const WORD: f64 = 4.0;

/// Mean contact counts per particle, read from a full state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ListStats {
    /// Listed neighbours (slots the force stage reads).
    pub listed: f64,
    /// Listed neighbours with a tangential spring (touching pairs of a frictional scene,
    /// whose history the force stage writes back; 0 without friction).
    pub touching: f64,
    /// Planes with a tangential spring (touching walls of a frictional scene).
    pub touching_planes: f64,
}

impl ListStats {
    /// The means over the particles of `s`, a state saved with the launch parameters `p`.
    pub fn of(s: &FullState, p: &StepParams) -> ListStats {
        let (n, slots) = (p.n as usize, p.slots as usize);
        if n == 0 {
            return ListStats::default();
        }
        let sprung = |r: &[Real; 4]| r[0] != 0.0 || r[1] != 0.0 || r[2] != 0.0;
        let (mut listed, mut touching) = (0usize, 0usize);
        for i in 0..n {
            let k = (s.count[i] as usize).min(slots);
            listed += k;
            touching += s.hist_xi[i * slots..i * slots + k].iter().filter(|r| sprung(r)).count();
        }
        let planes = s.vec4[FullState::WALL_XI].iter().take(p.n_planes as usize * n).filter(|r| sprung(r)).count();
        let per = |k: usize| k as f64 / n as f64;
        ListStats { listed: per(listed), touching: per(touching), touching_planes: per(planes) }
    }
}

/// Bytes per particle-step of the two stages every step runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StageBytes {
    /// `integrate_pre`, plus `integrate_post` for velocity Verlet.
    pub integrate: f64,
    /// The force kernel of a sphere scene (thread per particle, both sides of each pair).
    pub force: f64,
}

/// The compulsory bytes of a sphere step with launch parameters `p` and contact counts
/// `c`; `None` for scenes the count does not cover: polyhedra (their stages are bound by
/// arithmetic, docs/PERFORMANCE.md) and boundary objects (the object pass).
pub fn sphere_step(p: &StepParams, c: &ListStats) -> Option<StageBytes> {
    if p.poly() || p.n_objects > 0 {
        return None;
    }
    let friction = p.flags & flags::FRICTION != 0;
    let rotation = p.rotation();
    let on = |b: bool| if b { 1.0 } else { 0.0 };
    // integrate_pre: loads force, vel, omega (its finiteness is checked), pos and x_ref,
    // and with rotation the torque (the PTX loads it only then); stores pos, vel and
    // vel_sync, and with rotation omega and omega_sync.
    let mut integrate = (5.0 + on(rotation)) * REC + (3.0 + 2.0 * on(rotation)) * REC;
    if p.integrator == Integrator::VelocityVerlet as u32 {
        // integrate_post: loads force, vel, omega (and the torque); stores vel (and omega).
        integrate += (3.0 + on(rotation)) * REC + (1.0 + on(rotation)) * REC;
    }
    // The force kernel: id, count and far-plane bits; own pos and vel_sync (and
    // omega_sync); per listed slot its neighbour index and history record (the record
    // carries the partner id, so it is read with or without friction); per touching
    // slot, with friction, the history written back; per touching plane its spring read
    // and written; force and torque stored.
    let own = 3.0 * WORD + (2.0 + on(rotation)) * REC;
    let slots = c.listed * (WORD + REC) + on(friction) * c.touching * REC;
    let planes = c.touching_planes * (1.0 + on(friction)) * REC;
    let force = own + slots + planes + 2.0 * REC;
    Some(StageBytes { integrate, force })
}
