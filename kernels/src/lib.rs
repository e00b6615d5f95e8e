//! Blaze-DEM physics, one source for both backends.
//!
//! Every per-particle and per-contact computation lives here as a plain function. The CUDA
//! backend launches the thin entry points in [`gpu`] (compiled to PTX by the root package's
//! `build.rs`); the CPU backend calls the very same functions over a rayon range. Nothing
//! here allocates, panics or uses floating-point atomics, so a scene gives the same bits on
//! every run, and (by construction: IEEE `+ - * / sqrt` in the same order) on both backends.
//!
//! Pipeline stages, in the order a step runs them:
//! [`integrate`] (first half) -> [`broad_phase`] (only when the Verlet skin is used up) ->
//! [`narrow_phase`] + [`force`] (per-particle gather) -> [`integrate`] (second half).
#![no_std]
#![cfg_attr(target_arch = "nvptx64", feature(abi_ptx, stdarch_nvptx, asm_experimental_arch, core_intrinsics))]
#![cfg_attr(target_arch = "nvptx64", allow(internal_features))]
#![warn(missing_docs)]

#[cfg(not(target_arch = "nvptx64"))]
extern crate std;

pub mod arrays;
pub mod broad_phase;
pub mod contact_model;
pub mod entries;
pub mod force;
pub mod integrate;
pub mod lanes;
pub mod math;
pub mod narrow_phase;
pub mod objects;
pub mod params;
pub mod status;

#[cfg(target_arch = "nvptx64")]
pub mod gpu;

#[cfg(target_arch = "nvptx64")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // Kernels are written without panicking paths; if one slips in, stop the grid loudly.
    unsafe { core::arch::nvptx::trap() }
}
