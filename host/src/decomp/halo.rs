//! Ghosts: which subdomains hold a copy of a particle, and the per-step refresh of the
//! copies.
//!
//! Halo width: the broad-phase cell is at least the interaction range (twice the largest
//! radius plus the neighbour skin, `World::cell_size`), and a particle's neighbour list
//! is built from the 27 cells around its own. So an owned particle in a slab's first or
//! last layer reaches exactly one layer beyond the slab: a ghost is every particle of a
//! layer next to a slab, owned by the neighbouring slab. Whole layers, so the ghost cells
//! hold all their particles, in the single domain's order.
//!
//! Refresh: a ghost's own force is wrong (its list lacks the partners beyond the halo),
//! so after each step it gets its owner's [`crate::backend::halo_arrays`]: with them the
//! next first integration half moves the ghost to the owner's bits, and the force stage
//! reads exact neighbours. Between rebuilds the sets do not change.

use blaze_kernels::params::StepParams;

use super::exchange::Exchange;
use super::owner;
use crate::backend::{halo_arrays, Stages};
use crate::error::Error;

/// The ranks other than its owner that hold a particle of `layer` as a ghost: the owners
/// of the layers within `width` of it (the layers whose particles' cell scans reach it),
/// in ascending rank order.
pub fn ghost_ranks(b: &[u32], layer: u32, width: u32) -> Vec<usize> {
    let dims = *b.last().expect("layer boundaries");
    let own = owner(b, layer);
    let mut r: Vec<usize> = (layer.saturating_sub(width)..(layer + width + 1).min(dims))
        .map(|l| owner(b, l))
        .filter(|&q| q != own)
        .collect();
    r.dedup(); // owners of consecutive layers are ascending
    r
}

/// What one rank sends and receives in a halo refresh: per peer, local particle indices
/// in ascending id order on both sides, so the records pair up without sending ids.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HaloPlan {
    /// (peer, this rank's owned particles that the peer holds as ghosts).
    pub send: Vec<(usize, Vec<u32>)>,
    /// (peer, this rank's ghosts that the peer owns).
    pub recv: Vec<(usize, Vec<u32>)>,
}

impl HaloPlan {
    /// The plan of rank `rank` for its local particles (`ids`, `layers`, `owned`, local
    /// order) under the layer boundaries `b`.
    pub fn new(rank: usize, ids: &[u32], layers: &[u32], owned: &[bool], b: &[u32], width: u32) -> HaloPlan {
        let k = b.len() - 1;
        let (mut send, mut recv) = (vec![Vec::new(); k], vec![Vec::new(); k]);
        for i in 0..ids.len() {
            if owned[i] {
                for q in ghost_ranks(b, layers[i], width) {
                    send[q].push(i as u32);
                }
            } else {
                recv[owner(b, layers[i])].push(i as u32);
            }
        }
        let by_id = |v: Vec<Vec<u32>>| -> Vec<(usize, Vec<u32>)> {
            v.into_iter()
                .enumerate()
                .filter(|(q, l)| *q != rank && !l.is_empty())
                .map(|(q, mut l)| {
                    l.sort_by_key(|&i| ids[i as usize]);
                    (q, l)
                })
                .collect()
        };
        HaloPlan { send: by_id(send), recv: by_id(recv) }
    }

    /// Ghosts this rank holds.
    pub fn ghosts(&self) -> usize {
        self.recv.iter().map(|(_, l)| l.len()).sum()
    }

    /// Records this rank sends per refresh.
    pub fn sent(&self, p: &StepParams) -> usize {
        self.send.iter().map(|(_, l)| l.len()).sum::<usize>() * halo_arrays(p)
    }

    /// Copies each ghost's owner state into it: pack, exchange, unpack.
    pub fn refresh(&self, stages: &mut dyn Stages, p: &StepParams, ex: &mut dyn Exchange) -> Result<(), Error> {
        let send =
            self.send.iter().map(|(q, idx)| Ok((*q, stages.halo_pack(p, idx)?))).collect::<Result<Vec<_>, Error>>()?;
        let recv: Vec<(usize, usize)> = self.recv.iter().map(|(q, idx)| (*q, idx.len() * halo_arrays(p))).collect();
        let got = ex.halo(&send, &recv)?;
        for ((_, idx), rows) in self.recv.iter().zip(&got) {
            stages.halo_unpack(p, idx, rows)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghosts_are_the_layers_next_to_a_slab() {
        let b = [0, 3, 4, 8];
        assert_eq!(ghost_ranks(&b, 0, 1), Vec::<usize>::new());
        assert_eq!(ghost_ranks(&b, 2, 1), [1]); // slab 0's last layer, next to slab 1
        assert_eq!(ghost_ranks(&b, 3, 1), [0, 2]); // slab 1 is one layer wide
        assert_eq!(ghost_ranks(&b, 4, 1), [1]);
        assert_eq!(ghost_ranks(&b, 5, 1), Vec::<usize>::new());
        assert_eq!(ghost_ranks(&b, 5, 2), [1]);
        assert_eq!(ghost_ranks(&b, 2, 0), Vec::<usize>::new());
    }

    #[test]
    fn plans_pair_up_by_id() {
        // Two ranks, boundary at layer 2: rank 0 owns layers 0-1, rank 1 layers 2-3.
        let b = [0, 2, 4];
        let r0 = HaloPlan::new(0, &[7, 3, 9, 5], &[1, 1, 0, 2], &[true, true, true, false], &b, 1);
        let r1 = HaloPlan::new(1, &[5, 3, 7, 8], &[2, 1, 1, 3], &[true, false, false, true], &b, 1);
        assert_eq!(r0.send, [(1, vec![1, 0])]); // ids 3, 7
        assert_eq!(r1.recv, [(0, vec![1, 2])]); // ids 3, 7
        assert_eq!(r1.send, [(0, vec![0])]); // id 5
        assert_eq!(r0.recv, [(1, vec![3])]);
    }
}
