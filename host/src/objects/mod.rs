//! Boundary objects (silos, drums, hoppers, meshes): host-side loading and setup. The
//! geometry and contact functions are in `blaze_kernels::objects` and
//! `blaze_kernels::narrow_phase`; see docs/OBJECTS.md.

pub mod edges;
pub mod grid;
pub mod solid;
pub mod stl;
pub mod table;
pub use table::ObjectTable;
