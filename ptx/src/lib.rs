//! The kernels of `blaze-kernels` compiled to PTX by this crate's build script, so that the
//! engine loads them without anyone passing the module around.
#![no_std]
#![warn(missing_docs)]

/// The kernels as PTX (sm_70, JIT-compiled by the driver for newer cards); empty when built
/// without the `cuda` feature.
pub const PTX: &str = include_str!(concat!(env!("OUT_DIR"), "/kernels.ptx"));
