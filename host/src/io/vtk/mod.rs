//! VTK XML through `vtkio`: what a run writes ([`write`]) and reads back ([`read`]).

pub mod read;
mod write;

pub use write::*;
