//! The NCCL transport of a decomposed run (feature `nccl`): [`NcclExchange`] moves the
//! messages of [`Exchange`] between GPUs with NCCL point-to-point calls (`ncclSend`,
//! `ncclRecv` inside a group) and its reductions with `ncclAllReduce`, on device buffers
//! on the stream of the rank's backend.
//!
//! One communicator per GPU: [`NcclExchange::group`] makes them for the GPUs one process
//! drives (`ncclCommInitAll`), [`NcclExchange::from_launcher`] for one process per GPU
//! started by `mpirun`/`srun`, with the 128-byte NCCL unique id sent from rank 0 to the
//! others over a TCP rendezvous at `BLAZE_RENDEZVOUS=host:port` (the id only; the data
//! moves through NCCL). libnccl is loaded at run time like libcuda: a binary built with
//! this feature still starts where there is no NCCL, and says so when one is needed.
//!
//! Not run here: no machine with several GPUs (nor NCCL) was lent while this was written;
//! see docs/DECOMPOSITION.md for what was and was not run.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::time::{Duration, Instant};

use blaze_kernels::math::Real;
use cudarc::driver::{CudaSlice, CudaStream};
use cudarc::nccl::{group_end, group_start, Comm, Id, ReduceOp};

use super::exchange::Exchange;
use crate::backend::Backend;
use crate::codec::{Reader, Writer};
use crate::error::Error;

fn nccl_err(what: &'static str) -> impl Fn(cudarc::nccl::result::NcclError) -> Error {
    move |e| Error::Cuda { stage: what, message: format!("{e:?}") }
}

fn cuda_err(what: &'static str) -> impl Fn(cudarc::driver::DriverError) -> Error {
    move |e| Error::Cuda { stage: what, message: e.to_string() }
}

/// Fails clearly where libnccl cannot be loaded (cudarc would panic at the first call).
fn nccl_present() -> Result<(), Error> {
    if unsafe { cudarc::nccl::sys::is_culib_present() } {
        Ok(())
    } else {
        Err(Error::NoGpu("--domains over several GPUs needs NCCL (libnccl.so), and none was found".into()))
    }
}

/// One rank's communicator with its stream.
pub struct NcclExchange {
    comm: Comm,
    stream: Arc<CudaStream>,
}

// An NCCL communicator may be used from a thread other than the one that made it, as long
// as one thread at a time uses it: each rank's exchange moves to its own thread and stays
// there.
unsafe impl Send for NcclExchange {}

/// The CUDA stream of a GPU backend.
fn stream_of(b: &Backend) -> Result<Arc<CudaStream>, Error> {
    match b {
        Backend::Cuda(c) => Ok(c.stream()),
        Backend::Cpu(_) => {
            Err(Error::Physics("--domains: the NCCL transport needs a GPU backend per subdomain".into()))
        }
    }
}

impl NcclExchange {
    /// One communicator per backend (one GPU each) of this process: rank `k` is
    /// `backends[k]`.
    pub fn group(backends: &[Backend]) -> Result<Vec<NcclExchange>, Error> {
        nccl_present()?;
        let streams = backends.iter().map(stream_of).collect::<Result<Vec<_>, _>>()?;
        let comms = Comm::from_devices(streams.clone()).map_err(nccl_err("NCCL: making the communicators"))?;
        Ok(comms.into_iter().zip(streams).map(|(comm, stream)| NcclExchange { comm, stream }).collect())
    }

    /// The communicator of rank `rank` of `size` processes (each with one GPU backend),
    /// the unique id from rank 0 through the rendezvous at `BLAZE_RENDEZVOUS`.
    pub fn from_launcher(backend: &Backend, rank: usize, size: usize) -> Result<NcclExchange, Error> {
        nccl_present()?;
        let addr = std::env::var("BLAZE_RENDEZVOUS").map_err(|_| {
            Error::Physics(
                "BLAZE_RENDEZVOUS: must be host:port of rank 0's node (a free port) for a run started by mpirun/srun; \
                 e.g. BLAZE_RENDEZVOUS=node0:29517"
                    .into(),
            )
        })?;
        let id = if rank == 0 {
            let id = Id::new().map_err(nccl_err("NCCL: making the unique id"))?;
            serve_id(&addr, id.internal(), size - 1)?;
            id
        } else {
            Id::uninit(fetch_id(&addr)?)
        };
        let stream = stream_of(backend)?;
        let comm =
            Comm::from_rank(stream.clone(), rank, size, id).map_err(nccl_err("NCCL: joining the communicator"))?;
        Ok(NcclExchange { comm, stream })
    }

    fn upload<T: cudarc::driver::DeviceRepr + cudarc::driver::ValidAsZeroBits>(
        &self,
        v: &[T],
    ) -> Result<CudaSlice<T>, Error> {
        let mut d = self.stream.alloc_zeros::<T>(v.len().max(1)).map_err(cuda_err("NCCL: staging buffer"))?;
        if !v.is_empty() {
            self.stream.memcpy_htod(v, &mut d.slice_mut(0..v.len())).map_err(cuda_err("NCCL: staging buffer"))?;
        }
        Ok(d)
    }

    /// Point-to-point: `send` (peer, bytes) and `recv` (peer, length) as one NCCL group.
    fn p2p(&self, send: &[(usize, &[u8])], recv: &[(usize, usize)]) -> Result<Vec<Vec<u8>>, Error> {
        let flat: Vec<u8> = send.iter().flat_map(|(_, b)| b.iter().copied()).collect();
        let src = self.upload(&flat)?;
        let total: usize = recv.iter().map(|r| r.1).sum();
        let mut dst = self.stream.alloc_zeros::<u8>(total.max(1)).map_err(cuda_err("NCCL: receive buffer"))?;
        group_start().map_err(nccl_err("NCCL: group start"))?;
        let mut at = 0;
        for (q, b) in send {
            if !b.is_empty() {
                self.comm.send(&src.slice(at..at + b.len()), *q as i32).map_err(nccl_err("NCCL: send"))?;
            }
            at += b.len();
        }
        let mut at = 0;
        for &(q, len) in recv {
            if len > 0 {
                self.comm.recv(&mut dst.slice_mut(at..at + len), q as i32).map_err(nccl_err("NCCL: receive"))?;
            }
            at += len;
        }
        group_end().map_err(nccl_err("NCCL: group end"))?;
        let host = if total == 0 {
            Vec::new()
        } else {
            self.stream.clone_dtoh(&dst.slice(0..total)).map_err(cuda_err("NCCL: receive buffer"))?
        };
        let mut out = Vec::with_capacity(recv.len());
        let mut at = 0;
        for &(_, len) in recv {
            out.push(host[at..at + len].to_vec());
            at += len;
        }
        Ok(out)
    }

    fn all_reduce(&self, v: &mut [u64], op: ReduceOp) -> Result<(), Error> {
        let src = self.upload(v)?;
        let mut dst = self.stream.alloc_zeros::<u64>(v.len().max(1)).map_err(cuda_err("NCCL: reduction"))?;
        self.comm
            .all_reduce(&src.slice(0..v.len()), &mut dst.slice_mut(0..v.len()), &op)
            .map_err(nccl_err("NCCL: all-reduce"))?;
        let r = self.stream.clone_dtoh(&dst.slice(0..v.len())).map_err(cuda_err("NCCL: reduction"))?;
        v.copy_from_slice(&r);
        Ok(())
    }
}

impl Exchange for NcclExchange {
    fn rank(&self) -> usize {
        self.comm.rank()
    }

    fn size(&self) -> usize {
        self.comm.world_size()
    }

    fn all_to_all(&mut self, mut send: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, Error> {
        let (r, k) = (self.rank(), self.size());
        // Lengths first (every rank's row of the k x k matrix), then the bytes.
        let mut lens = vec![0u64; k * k];
        for (q, m) in send.iter().enumerate() {
            lens[r * k + q] = m.len() as u64;
        }
        self.all_reduce(&mut lens, ReduceOp::Sum)?;
        let own = std::mem::take(&mut send[r]);
        let sends: Vec<(usize, &[u8])> =
            send.iter().enumerate().filter(|(q, _)| *q != r).map(|(q, m)| (q, &m[..])).collect();
        let recvs: Vec<(usize, usize)> = (0..k).filter(|&q| q != r).map(|q| (q, lens[q * k + r] as usize)).collect();
        let mut got = self.p2p(&sends, &recvs)?.into_iter();
        Ok((0..k).map(|q| if q == r { own.clone() } else { got.next().expect("one per peer") }).collect())
    }

    fn max_u64(&mut self, v: &mut [u64]) -> Result<(), Error> {
        self.all_reduce(v, ReduceOp::Max)
    }

    fn sum_u64(&mut self, v: &mut [u64]) -> Result<(), Error> {
        self.all_reduce(v, ReduceOp::Sum)
    }

    fn halo(
        &mut self,
        send: &[(usize, Vec<[Real; 4]>)],
        recv: &[(usize, usize)],
    ) -> Result<Vec<Vec<[Real; 4]>>, Error> {
        const B: usize = size_of::<[Real; 4]>();
        let bytes: Vec<(usize, Vec<u8>)> = send
            .iter()
            .map(|(q, rows)| {
                let mut w = Writer::default();
                w.put_all(rows);
                (*q, w.into_bytes())
            })
            .collect();
        let sends: Vec<(usize, &[u8])> = bytes.iter().map(|(q, b)| (*q, &b[..])).collect();
        let recvs: Vec<(usize, usize)> = recv.iter().map(|&(q, n)| (q, n * B)).collect();
        let got = self.p2p(&sends, &recvs)?;
        got.iter()
            .map(|b| {
                Reader::new(b).get_all::<[Real; 4]>(b.len() / B).filter(|_| b.len() % B == 0).ok_or_else(|| {
                    Error::Physics(format!("decomposition: a halo message of {} bytes is not whole records", b.len()))
                })
            })
            .collect()
    }
}

/// Rank 0: serves the unique id to `peers` connections at `addr`.
fn serve_id(addr: &str, id: &[std::ffi::c_char; 128], peers: usize) -> Result<(), Error> {
    let bytes: Vec<u8> = id.iter().map(|&c| c as u8).collect();
    let l = TcpListener::bind(addr)
        .map_err(|e| Error::Physics(format!("BLAZE_RENDEZVOUS: rank 0 cannot listen at {addr}: {e}")))?;
    for _ in 0..peers {
        let (mut s, _) =
            l.accept().map_err(|e| Error::Physics(format!("BLAZE_RENDEZVOUS: accepting a rank at {addr}: {e}")))?;
        s.write_all(&bytes).map_err(|e| Error::Physics(format!("BLAZE_RENDEZVOUS: sending the NCCL id: {e}")))?;
    }
    Ok(())
}

/// Other ranks: the unique id from rank 0 at `addr`, retrying for a minute while rank 0
/// starts.
fn fetch_id(addr: &str) -> Result<[std::ffi::c_char; 128], Error> {
    let t = Instant::now();
    loop {
        match TcpStream::connect(addr) {
            Ok(mut s) => {
                let mut b = [0u8; 128];
                s.read_exact(&mut b)
                    .map_err(|e| Error::Physics(format!("BLAZE_RENDEZVOUS: reading the NCCL id from {addr}: {e}")))?;
                return Ok(b.map(|x| x as std::ffi::c_char));
            }
            Err(e) if t.elapsed() > Duration::from_secs(60) => {
                return Err(Error::Physics(format!(
                    "BLAZE_RENDEZVOUS: rank 0 did not answer at {addr} within 60 s: {e}"
                )));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    }
}

/// The rank of this process among those of its node, as the launcher set it.
pub fn local_rank() -> Option<usize> {
    ["OMPI_COMM_WORLD_LOCAL_RANK", "MPI_LOCALRANKID", "SLURM_LOCALID", "PMI_LOCAL_RANK"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.trim().parse().ok())
}
