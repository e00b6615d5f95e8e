//! The communication layer of a decomposed run: what one subdomain (a rank) needs from the
//! others, as a small trait with one implementation per transport.
//!
//! [`InProcess`] connects the ranks of one process (a thread each) through channels: the
//! CPU path, and several GPUs driven by one process. `super::nccl::NcclExchange` (feature
//! `nccl`) moves the same messages through NCCL point-to-point calls between GPUs of one
//! host or of several nodes. Every rank calls the same collectives in the same order
//! (the step pipeline is the same on every rank), so messages match by order.

use std::sync::mpsc::{channel, Receiver, Sender};

use blaze_kernels::math::Real;

use crate::codec::{Reader, Writer};
use crate::error::Error;

/// The messages between subdomains.
pub trait Exchange: Send {
    /// This rank, `0..size`.
    fn rank(&self) -> usize;
    /// Number of ranks (subdomains).
    fn size(&self) -> usize;
    /// Sends `send[q]` to rank `q` (every rank, itself included: delivered locally) and
    /// returns what each rank sent to this one, by rank. Used at neighbour-list rebuilds
    /// (migration, new ghosts) and for the final gather.
    fn all_to_all(&mut self, send: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, Error>;
    /// Element-wise maximum over all ranks, in place. Integers only, so the result is
    /// exact whatever the order of the reduction (status words, bounding-box bits).
    fn max_u64(&mut self, v: &mut [u64]) -> Result<(), Error> {
        self.reduce(v, u64::max)
    }
    /// Element-wise sum over all ranks, in place (integers: exact in any order).
    fn sum_u64(&mut self, v: &mut [u64]) -> Result<(), Error> {
        self.reduce(v, u64::wrapping_add)
    }
    /// The halo refresh of one step: `send` is (peer, records) for each peer that holds
    /// ghosts of this rank's particles, `recv` is (peer, records expected) for each peer
    /// whose particles this rank holds as ghosts; returns the records of each `recv` entry.
    fn halo(&mut self, send: &[(usize, Vec<[Real; 4]>)], recv: &[(usize, usize)])
        -> Result<Vec<Vec<[Real; 4]>>, Error>;

    /// A reduction built on [`Exchange::all_to_all`]: every rank receives every vector
    /// and folds them in rank order (the default; a transport may do better).
    fn reduce(&mut self, v: &mut [u64], f: fn(u64, u64) -> u64) -> Result<(), Error> {
        let mut w = Writer::default();
        w.put_all(v);
        let all = self.all_to_all(vec![w.into_bytes(); self.size()])?;
        for (q, msg) in all.iter().enumerate() {
            let got =
                Some(msg).filter(|m| m.len() == size_of_val(v)).and_then(|m| Reader::new(m).get_all::<u64>(v.len()));
            let Some(got) = got else {
                return Err(Error::Physics(format!(
                    "decomposition: rank {q} sent a reduction of {} bytes, expected {}",
                    msg.len(),
                    size_of_val(v)
                )));
            };
            for (k, x) in got.into_iter().enumerate() {
                v[k] = if q == 0 { x } else { f(v[k], x) };
            }
        }
        Ok(())
    }
}

/// A message between two ranks of one process.
enum Msg {
    Bytes(Vec<u8>),
    Rows(Vec<[Real; 4]>),
}

/// The ranks of one process, a thread each, connected by a channel per ordered pair of
/// ranks (unbounded: a send never blocks, so no order of sends can deadlock).
pub struct InProcess {
    rank: usize,
    tx: Vec<Option<Sender<Msg>>>,
    rx: Vec<Option<Receiver<Msg>>>,
}

impl InProcess {
    /// `k` connected ranks; give each to its own thread.
    pub fn group(k: usize) -> Vec<InProcess> {
        let mut tx: Vec<Vec<Option<Sender<Msg>>>> = (0..k).map(|_| (0..k).map(|_| None).collect()).collect();
        let mut rx: Vec<Vec<Option<Receiver<Msg>>>> = (0..k).map(|_| (0..k).map(|_| None).collect()).collect();
        for from in 0..k {
            for to in 0..k {
                if from != to {
                    let (s, r) = channel();
                    tx[from][to] = Some(s);
                    rx[to][from] = Some(r);
                }
            }
        }
        tx.into_iter().zip(rx).enumerate().map(|(rank, (tx, rx))| InProcess { rank, tx, rx }).collect()
    }

    fn send(&self, to: usize, m: Msg) -> Result<(), Error> {
        self.tx[to].as_ref().expect("a channel to every other rank").send(m).map_err(|_| gone(to))
    }

    fn recv(&self, from: usize) -> Result<Msg, Error> {
        self.rx[from].as_ref().expect("a channel from every other rank").recv().map_err(|_| gone(from))
    }
}

/// A peer thread ended (it failed, and reports its own error).
fn gone(peer: usize) -> Error {
    Error::Physics(format!("decomposition: subdomain {peer} stopped (see its error)"))
}

impl Exchange for InProcess {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.tx.len()
    }

    fn all_to_all(&mut self, mut send: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, Error> {
        let k = self.size();
        assert_eq!(send.len(), k, "one message per rank");
        let own = std::mem::take(&mut send[self.rank]);
        for (q, m) in send.into_iter().enumerate() {
            if q != self.rank {
                self.send(q, Msg::Bytes(m))?;
            }
        }
        (0..k)
            .map(|q| {
                if q == self.rank {
                    return Ok(own.clone());
                }
                match self.recv(q)? {
                    Msg::Bytes(b) => Ok(b),
                    Msg::Rows(_) => Err(Error::Physics(format!(
                        "decomposition: rank {q} sent halo records where a rebuild message was due"
                    ))),
                }
            })
            .collect()
    }

    fn halo(
        &mut self,
        send: &[(usize, Vec<[Real; 4]>)],
        recv: &[(usize, usize)],
    ) -> Result<Vec<Vec<[Real; 4]>>, Error> {
        for (q, rows) in send {
            self.send(*q, Msg::Rows(rows.clone()))?;
        }
        recv.iter()
            .map(|&(q, len)| match self.recv(q)? {
                Msg::Rows(r) if r.len() == len => Ok(r),
                Msg::Rows(r) => Err(Error::Physics(format!(
                    "decomposition: rank {q} sent {} halo records, expected {len}",
                    r.len()
                ))),
                Msg::Bytes(_) => Err(Error::Physics(format!(
                    "decomposition: rank {q} sent a rebuild message where halo records were due"
                ))),
            })
            .collect()
    }
}

/// Rank and size of this process as a launcher set them (`mpirun`/`mpiexec` of Open MPI,
/// MPICH or Intel MPI, or `srun`), or `None` when no launcher started it.
pub fn launcher_rank() -> Result<Option<(usize, usize)>, Error> {
    rank_from(|name| std::env::var(name).ok())
}

/// [`launcher_rank`] over any variable lookup.
fn rank_from(get: impl Fn(&str) -> Option<String>) -> Result<Option<(usize, usize)>, Error> {
    const PAIRS: [(&str, &str); 4] = [
        ("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"),
        ("PMI_RANK", "PMI_SIZE"),
        ("PMIX_RANK", "PMIX_SIZE"),
        ("SLURM_PROCID", "SLURM_NTASKS"),
    ];
    for (r, s) in PAIRS {
        if let (Some(rank), Some(size)) = (get(r), get(s)) {
            let parse = |name: &str, v: &str| {
                v.trim()
                    .parse::<usize>()
                    .map_err(|_| Error::Physics(format!("{name}: must be a non-negative integer, got {v:?}")))
            };
            let (rank, size) = (parse(r, &rank)?, parse(s, &size)?);
            if size == 0 || rank >= size {
                return Err(Error::Physics(format!("{r} = {rank} and {s} = {size}: the rank must be below the size")));
            }
            return Ok(Some((rank, size)));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_process_ranks_exchange_and_reduce() {
        let group = InProcess::group(3);
        // Per rank: the messages it received, the maxima and the sums it reduced.
        type Received = (Vec<Vec<u8>>, Vec<u64>, Vec<u64>);
        let out: Vec<Received> = std::thread::scope(|s| {
            let hs: Vec<_> = group
                .into_iter()
                .map(|mut ex| {
                    s.spawn(move || {
                        let r = ex.rank() as u8;
                        let got = ex.all_to_all((0..3).map(|q| vec![r, q as u8]).collect()).unwrap();
                        let mut m = vec![r as u64, 10 - r as u64];
                        ex.max_u64(&mut m).unwrap();
                        let mut t = vec![r as u64 + 1];
                        ex.sum_u64(&mut t).unwrap();
                        (got, m, t)
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (r, (got, m, t)) in out.iter().enumerate() {
            for (q, msg) in got.iter().enumerate() {
                assert_eq!(msg, &vec![q as u8, r as u8]);
            }
            assert_eq!(m, &vec![2, 10]);
            assert_eq!(t, &vec![6]);
        }
    }

    #[test]
    fn launcher_variables_are_read_and_checked() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |n: &str| vars.iter().find(|v| v.0 == n).map(|v| v.1.to_string())
        };
        assert_eq!(rank_from(env(&[])).unwrap(), None);
        assert_eq!(
            rank_from(env(&[("OMPI_COMM_WORLD_RANK", "1"), ("OMPI_COMM_WORLD_SIZE", "4")])).unwrap(),
            Some((1, 4))
        );
        assert_eq!(rank_from(env(&[("SLURM_PROCID", "0"), ("SLURM_NTASKS", "2")])).unwrap(), Some((0, 2)));
        let e = rank_from(env(&[("PMI_RANK", "3"), ("PMI_SIZE", "2")])).unwrap_err().to_string();
        assert!(e.contains("PMI_RANK") && e.contains("below the size"), "{e}");
        let e = rank_from(env(&[("PMI_RANK", "x"), ("PMI_SIZE", "2")])).unwrap_err().to_string();
        assert!(e.contains("PMI_RANK: must be a non-negative integer"), "{e}");
    }
}
