//! Host side of Blaze-DEM: the scene model, world setup, the CPU and CUDA backends, the
//! step pipeline and output.
//!
//! Pipeline of one step, written once in `sim/schedule.rs` and the same on both backends:
//! `integrate` (first half) -> `broad_phase` (when a particle has moved more than half the
//! Verlet skin) -> `force` (narrow phase + contact models, gathered per particle) ->
//! `integrate` (second half). The physics itself is in `blaze_kernels`.
#![warn(missing_docs)]

pub mod backend;
pub mod bench_scenes;
pub mod checkpoint;
pub mod codec;
pub mod damping;
pub mod decomp;
pub mod error;
pub mod io;
pub mod limits;
pub mod objects;
pub mod process;
pub mod run;
pub mod scene;
pub mod shape;
pub mod sim;
pub mod traffic;
pub mod world;

pub use backend::{Backend, DeviceChoice};

/// The floating-point precision of this build's state and physics, `"f32"` or `"f64"`
/// (the `f64` feature): written into summaries, benchmarks and checkpoints.
pub const PRECISION: &str = if size_of::<blaze_kernels::math::Real>() == 8 { "f64" } else { "f32" };
pub use error::Error;
pub use sim::Simulation;
pub use world::{World, WorldOptions};
