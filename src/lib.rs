//! Blaze-DEM: discrete element simulation of spheres and convex polyhedra on the GPU
//! (CUDA, PTX compiled from Rust) and the CPU (rayon), from one physics source.
//!
//! The engine lives in [`blaze_host`], the physics in [`blaze_kernels`], their PTX in
//! [`blaze_ptx`] and the validation, stress and accuracy harnesses in [`blaze_lab`]; this
//! crate re-exports them.
#![warn(missing_docs)]

pub use blaze_host as host;
pub use blaze_host::*;
pub use blaze_kernels as kernels;
pub use blaze_lab::{accuracy, stress, validate};
/// The kernels compiled to PTX (sm_70, JIT-compiled by the driver for newer cards).
/// Empty when built without the `cuda` feature.
pub use blaze_ptx::PTX;

/// Opens the backend for `choice`.
pub fn open_backend(choice: DeviceChoice) -> Result<Backend, Error> {
    Backend::open(choice)
}
