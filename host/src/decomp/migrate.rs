//! Particles moving between subdomains at a neighbour-list rebuild: one record per
//! particle and destination with its full state (the checkpoint's arrays,
//! [`FullState`]), its contact history (partner ids and springs: meaningful on any rank)
//! and its place in the single domain's order.
//!
//! The order: the single domain's particles are, after each rebuild, stably sorted by
//! cell from their order at the rebuild before. A record's `tag` is that earlier order:
//! `cell << 32 | rank inside the cell` at the last rebuild (every cell's particles are on
//! one rank, so the rank inside it is known there), or the particle id before the first
//! rebuild (the world's order). Laying out the received records by (new cell, tag) gives
//! the single domain's order restricted to this subdomain.

use blaze_kernels::math::Real;

use crate::checkpoint::FullState;
use crate::codec::{Reader, Writer};
use crate::error::Error;

/// One particle on its way to a rank.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Global id.
    pub id: u32,
    /// Cell index on the new grid.
    pub key: u32,
    /// Cell layer along the decomposition axis on the new grid.
    pub layer: u32,
    /// Order at the last rebuild (see the module doc).
    pub tag: u64,
    /// Whether the receiver owns it (else it holds a ghost).
    pub owned: bool,
    /// Its rows of the per-particle arrays of [`FullState::VEC4_NAMES`] but wall_xi.
    pub vec4: Vec<[Real; 4]>,
    /// Its wall-spring rows.
    pub wall: Vec<[Real; 4]>,
    /// Its contact history: (partner id, spring), in slot order.
    pub hist: Vec<(u32, [Real; 4])>,
}

impl Record {
    /// The record of particle `i` of `s` (`n` particles, `slots` history slots each).
    pub fn from_state(s: &FullState, i: usize, n: usize, slots: usize) -> Record {
        let w = FullState::WALL_XI;
        let rows = s.vec4[w].len().checked_div(n).unwrap_or(0);
        let c = (s.count.get(i).copied().unwrap_or(0) as usize).min(slots);
        Record {
            id: s.id[i],
            key: 0,
            layer: 0,
            tag: 0,
            owned: false,
            vec4: (0..FullState::VEC4_NAMES.len()).filter(|&a| a != w).map(|a| s.vec4[a][i]).collect(),
            wall: (0..rows).map(|r| s.vec4[w][r * n + i]).collect(),
            hist: (0..c).map(|k| (s.hist_id[i * slots + k], s.hist_xi[i * slots + k])).collect(),
        }
    }

    /// Appends the record to a message.
    pub fn encode(&self, out: &mut Writer) {
        let counts = [self.vec4.len(), self.wall.len(), self.hist.len()].map(|n| n as u32);
        out.put_all(&[self.id, self.key, self.layer, self.owned as u32]).put_all(&counts).put(self.tag);
        out.put_all(&self.vec4).put_all(&self.wall);
        for (id, x) in &self.hist {
            out.put(*id).put(*x);
        }
    }

    /// The records of a message made by [`Record::encode`].
    pub fn decode_all(msg: &[u8]) -> Result<Vec<Record>, Error> {
        let truncated = || Error::Physics("decomposition: a migration message is truncated".into());
        let mut r = Reader::new(msg);
        let mut out = Vec::new();
        while r.remaining() > 0 {
            let h = r.get::<[u32; 7]>().ok_or_else(truncated)?;
            let tag = r.get::<u64>().ok_or_else(truncated)?;
            let vec4 = r.get_all(h[4] as usize).ok_or_else(truncated)?;
            let wall = r.get_all(h[5] as usize).ok_or_else(truncated)?;
            let hist = (0..h[6]).map(|_| Some((r.get::<u32>()?, r.get::<[Real; 4]>()?))).collect::<Option<_>>();
            let hist = hist.ok_or_else(truncated)?;
            out.push(Record { id: h[0], key: h[1], layer: h[2], owned: h[3] != 0, tag, vec4, wall, hist });
        }
        Ok(out)
    }
}

/// The records of one rank laid out in the single domain's order, as a full state with
/// `slots` history slots per particle (at least the longest history), and each
/// particle's tag for the next rebuild (cell and rank inside the cell).
pub fn assemble(mut recs: Vec<Record>, slots: usize) -> (Vec<Record>, FullState, Vec<u64>) {
    recs.sort_by_key(|r| (r.key, r.tag));
    let m = recs.len();
    let w = FullState::WALL_XI;
    let rows = recs.first().map_or(0, |r| r.wall.len());
    let vec4 = (0..FullState::VEC4_NAMES.len())
        .map(|a| {
            if a == w {
                (0..rows).flat_map(|row| recs.iter().map(move |r| r.wall[row])).collect()
            } else {
                let k = if a < w { a } else { a - 1 };
                recs.iter().map(|r| r.vec4[k]).collect()
            }
        })
        .collect();
    let mut hist_id = vec![u32::MAX; m * slots];
    let mut hist_xi = vec![[0.0 as Real; 4]; m * slots];
    for (i, r) in recs.iter().enumerate() {
        for (k, &(id, x)) in r.hist.iter().enumerate() {
            hist_id[i * slots + k] = id;
            hist_xi[i * slots + k] = x;
        }
    }
    let mut tags = Vec::with_capacity(m);
    let mut first = 0;
    for i in 0..m {
        if recs[i].key != recs[first].key {
            first = i;
        }
        tags.push(u64::from(recs[i].key) << 32 | (i - first) as u64);
    }
    let full = FullState {
        vec4,
        id: recs.iter().map(|r| r.id).collect(),
        count: recs.iter().map(|r| r.hist.len() as u32).collect(),
        nbr: vec![0; m * slots],
        hist_id,
        hist_xi,
    };
    (recs, full, tags)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(id: u32, key: u32, tag: u64) -> Record {
        let r = |x: f32| [x as Real, 0.0, 0.0, 0.0];
        Record {
            id,
            key,
            layer: key / 10,
            tag,
            owned: id.is_multiple_of(2),
            vec4: (0..9).map(|a| r(id as f32 * 10.0 + a as f32)).collect(),
            wall: vec![r(-(id as f32)), r(id as f32 + 0.5)],
            hist: (0..id % 3).map(|k| (k + 100, r(k as f32))).collect(),
        }
    }

    #[test]
    fn records_round_trip_and_sort_by_cell_then_tag() {
        let recs = vec![rec(4, 12, 7), rec(1, 3, 9), rec(2, 12, 2), rec(3, 3, 1)];
        let mut w = Writer::default();
        recs.iter().for_each(|r| r.encode(&mut w));
        let msg = w.into_bytes();
        assert_eq!(Record::decode_all(&msg).unwrap(), recs);
        assert!(Record::decode_all(&msg[..msg.len() - 1]).is_err());
        let (sorted, full, tags) = assemble(recs, 2);
        assert_eq!(sorted.iter().map(|r| r.id).collect::<Vec<_>>(), [3, 1, 2, 4]);
        assert_eq!(tags, [3 << 32, 3 << 32 | 1, 12 << 32, 12 << 32 | 1]);
        assert_eq!(full.id, [3, 1, 2, 4]);
        // wall rows are `row * n + i`
        assert_eq!(full.vec4[FullState::WALL_XI][4 + 2][0], 2.5);
        assert_eq!(full.count, [0, 1, 2, 1]);
        assert_eq!(&full.hist_id[4..6], &[100, 101]);
        assert_eq!(full.hist_id[2 + 1], u32::MAX); // particle 1's second slot of 2
                                                   // The record of a particle of that state is the one that went in.
        let back = Record::from_state(&full, 2, 4, 2);
        assert_eq!(
            (back.vec4, back.wall, back.hist),
            (sorted[2].vec4.clone(), sorted[2].wall.clone(), sorted[2].hist.clone())
        );
    }
}
