//! Domain decomposition: one scene stepped as K subdomains, slabs of the broad-phase grid
//! along the longest axis of the particles' extent, one per rank (a CPU thread, a GPU, or
//! a process started by `mpirun`).
//!
//! The physics is the single-domain run's, bit for bit, because every subdomain sees what
//! the single domain sees around each particle it owns:
//! - one global grid: at each neighbour-list rebuild the bounding box is reduced over all
//!   ranks (min/max of integer-ordered bits: exact), and every rank builds the grid the
//!   single domain would build (`sim::Grid::cover` with the global particle count);
//! - slab boundaries lie on cell layers, so a cell and all its particles belong to one
//!   rank; ghosts are whole layers next to a slab ([`halo`]: one layer of cells is the
//!   interaction range, 2 r_max + skin, rounded up), so every candidate the 27-cell scan
//!   of an owned particle visits is present locally;
//! - the same order inside a cell: the single domain's order is a stable sort by cell of
//!   the order at the last rebuild. Each particle carries a tag of that order (its cell
//!   and its rank inside the cell, [`migrate`]); a subdomain lays out what it receives by
//!   (new cell, tag), so its lists hold the same partners in the same order, and each
//!   particle sums its contact forces in the single domain's order;
//! - one rebuild decision: the largest displacement is reduced over all ranks, so every
//!   rank rebuilds at the step the single domain does;
//! - exact ghosts: at the end of each step every ghost gets its owner's position,
//!   velocities, force and torque ([`halo`]), which is all the next step's first
//!   integration half reads, so the ghost integrates to its owner's bits.
//!
//! Contact history migrates with a particle: its history rows carry the partner's id, so
//! they mean the same on any rank. Slab boundaries move to particle-count quantiles when
//! the owned counts diverge (at rebuilds). Walls and boundary objects exist on every rank.
//! See docs/DECOMPOSITION.md.

pub mod exchange;
pub mod halo;
pub mod migrate;
#[cfg(feature = "nccl")]
pub mod nccl;
pub mod run;
mod subdomain;

pub use exchange::{launcher_rank, Exchange, InProcess};
pub use subdomain::{contacts_by_id, run_in_process, run_with, DecompStats, DecomposedRun, Subdomain};

use crate::error::Error;
use crate::sim::Grid;

/// Most subdomains of one run.
pub const MAX_DOMAINS: usize = 4096;

/// How a run is decomposed.
#[derive(Clone, Debug, PartialEq)]
pub struct DecompOptions {
    /// Number of subdomains (ranks), 1 to [`MAX_DOMAINS`].
    pub domains: usize,
    /// Slab boundaries move to count quantiles at a rebuild when the largest subdomain
    /// owns more than `1 + balance_tolerance` times the mean.
    pub balance_tolerance: f64,
    /// The first slab boundaries as fractions (increasing, in (0, 1)) of the first grid's
    /// layers along the axis; `None`: at count quantiles from the start.
    pub initial_cuts: Option<Vec<f64>>,
    /// Cell layers of ghosts on each side of a slab. 1 is the halo the physics needs (a
    /// cell is at least the interaction range); more only costs; 0 is wrong (for tests
    /// that must see the decomposed run differ).
    pub halo_layers: u32,
}

impl DecompOptions {
    /// `domains` subdomains balanced by count, rebalanced beyond 20% over the mean.
    pub fn new(domains: usize) -> Self {
        DecompOptions { domains, balance_tolerance: 0.2, initial_cuts: None, halo_layers: 1 }
    }

    /// Checks the options; errors name the option and its allowed values.
    pub fn validate(&self) -> Result<(), Error> {
        if self.domains == 0 || self.domains > MAX_DOMAINS {
            return Err(Error::Physics(format!("--domains: must be 1 to {MAX_DOMAINS}, got {}", self.domains)));
        }
        if !(self.balance_tolerance.is_finite() && self.balance_tolerance >= 0.0) {
            return Err(Error::Physics(format!(
                "balance_tolerance: must be a finite number >= 0, got {}",
                self.balance_tolerance
            )));
        }
        if let Some(c) = &self.initial_cuts {
            if c.len() + 1 != self.domains {
                return Err(Error::Physics(format!(
                    "initial_cuts: must hold domains - 1 = {} fractions, got {}",
                    self.domains - 1,
                    c.len()
                )));
            }
            if c.iter().any(|&f| !(f > 0.0 && f < 1.0)) || c.windows(2).any(|w| w[0] >= w[1]) {
                return Err(Error::Physics(format!("initial_cuts: must be increasing fractions in (0, 1), got {c:?}")));
            }
        }
        Ok(())
    }
}

/// The slabs: the decomposition axis and the boundaries between slabs along it (device
/// coordinates), which persist from one rebuild's grid to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct Slabs {
    /// 0, 1 or 2: x, y or z.
    pub axis: usize,
    /// `domains - 1` increasing positions (m).
    pub cuts: Vec<f64>,
}

impl Slabs {
    /// The layer boundaries on `grid`: `domains + 1` values, the first 0 and the last the
    /// grid's layers along the axis; slab `s` owns layers `b[s] .. b[s + 1]` (empty when
    /// the grid has fewer layers than slabs there).
    pub fn layers(&self, grid: &Grid) -> Vec<u32> {
        let dims = grid.dims[self.axis];
        let (o, h) = (f64::from(grid.origin[self.axis]), f64::from(grid.cell));
        let mut b = Vec::with_capacity(self.cuts.len() + 2);
        b.push(0);
        for &c in &self.cuts {
            let l = ((c - o) / h).round().clamp(0.0, f64::from(dims)) as u32;
            b.push(l.max(*b.last().expect("starts with 0")));
        }
        b.push(dims);
        b
    }

    /// Slabs whose boundaries are the layer boundaries `b` on `grid`.
    pub fn from_layers(axis: usize, b: &[u32], grid: &Grid) -> Slabs {
        let (o, h) = (f64::from(grid.origin[axis]), f64::from(grid.cell));
        Slabs { axis, cuts: b[1..b.len() - 1].iter().map(|&l| o + f64::from(l) * h).collect() }
    }
}

/// The slab that owns `layer` under the layer boundaries `b`.
pub fn owner(b: &[u32], layer: u32) -> usize {
    // The last s with b[s] <= layer; b[K] is above every layer, so s < K, and an empty
    // slab (b[s] == b[s + 1]) is never the last such s.
    b.partition_point(|&x| x <= layer) - 1
}

/// Layer boundaries that split the per-layer counts `hist` into `k` runs as equal as whole
/// layers allow: boundary `s` is the first layer at which the count before it reaches
/// `s / k` of the total.
pub fn balanced_layers(hist: &[u64], k: usize) -> Vec<u32> {
    let total: u64 = hist.iter().sum();
    let mut b = vec![0u32];
    let mut before = 0u64;
    let mut layer = 0usize;
    for s in 1..k {
        // s * total / k, rounded to nearest, in integers.
        let target = (2 * s as u128 * total as u128 + k as u128) / (2 * k as u128);
        while layer < hist.len() && (before as u128) < target {
            before += hist[layer];
            layer += 1;
        }
        b.push(layer as u32);
    }
    b.push(hist.len() as u32);
    b
}

/// Owned counts per slab under the layer boundaries `b`.
pub fn slab_counts(hist: &[u64], b: &[u32]) -> Vec<u64> {
    b.windows(2).map(|w| hist[w[0] as usize..w[1] as usize].iter().sum()).collect()
}

/// Whether the largest count exceeds `1 + tol` times the mean.
pub fn imbalanced(counts: &[u64], tol: f64) -> bool {
    let total: u64 = counts.iter().sum();
    let max = counts.iter().copied().max().unwrap_or(0);
    total > 0 && max as f64 > (1.0 + tol) * total as f64 / counts.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn owner_skips_empty_slabs() {
        let b = [0, 3, 3, 5, 8];
        let owners: Vec<usize> = (0..8).map(|l| owner(&b, l)).collect();
        assert_eq!(owners, [0, 0, 0, 2, 2, 3, 3, 3]);
    }

    #[test]
    fn balanced_layers_split_counts_at_quantiles() {
        let hist = [10, 0, 30, 20, 20, 10, 10];
        let b = balanced_layers(&hist, 2);
        assert_eq!(b, [0, 4, 7]); // 50 is first reached with layer 3 (10 + 0 + 30 + 20)
        assert_eq!(slab_counts(&hist, &b), [60, 40]);
        let b = balanced_layers(&hist, 4);
        assert_eq!(b.len(), 5);
        assert!(b.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(slab_counts(&hist, &b).iter().sum::<u64>(), 100);
        assert!(!imbalanced(&[25, 25, 25, 25], 0.2));
        assert!(imbalanced(&[10, 10, 10, 70], 0.2));
    }

    #[test]
    fn slabs_round_trip_through_layers() {
        let g = Grid { origin: [0.0, 0.0, 1.0], cell: 0.5, dims: [4, 4, 10] };
        let s = Slabs::from_layers(2, &[0, 3, 7, 10], &g);
        assert_eq!(s.cuts, [2.5, 4.5]);
        assert_eq!(s.layers(&g), [0, 3, 7, 10]);
        // On a grid with fewer layers the boundaries clamp; slabs may then be empty.
        let small = Grid { origin: [0.0, 0.0, 1.0], cell: 0.5, dims: [4, 4, 4] };
        assert_eq!(s.layers(&small), [0, 3, 4, 4]);
    }

    #[test]
    fn options_errors_name_the_option() {
        let e = DecompOptions::new(0).validate().unwrap_err().to_string();
        assert!(e.contains("--domains") && e.contains("1 to"), "{e}");
        let mut o = DecompOptions::new(3);
        o.initial_cuts = Some(vec![0.5]);
        assert!(o.validate().unwrap_err().to_string().contains("initial_cuts"));
        o.initial_cuts = Some(vec![0.6, 0.5]);
        assert!(o.validate().unwrap_err().to_string().contains("increasing"));
        o.initial_cuts = Some(vec![0.2, 0.5]);
        o.validate().unwrap();
    }
}
