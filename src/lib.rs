//! Blaze-DEM: discrete element simulation of spheres on the GPU (CUDA, PTX compiled from
//! Rust) and the CPU (rayon), from one physics source.
//!
//! The engine lives in [`blaze_host`] and [`blaze_kernels`]; this crate re-exports them and
//! owns the build step that turns `kernels/` into PTX ([`PTX`]).
#![warn(missing_docs)]

pub use blaze_host as host;
pub use blaze_host::*;
pub use blaze_kernels as kernels;

/// The kernels compiled to PTX (sm_70, JIT-compiled by the driver for newer cards).
/// Empty when built without the `cuda` feature.
pub const PTX: &str = include_str!(concat!(env!("OUT_DIR"), "/kernels.ptx"));

/// Opens the backend for `choice` with this build's kernels.
pub fn open_backend(choice: DeviceChoice) -> Result<Backend, Error> {
    Backend::open(choice, PTX)
}
