//! Every PTX entry point of `gpu.rs` with its parameter types, declared once.
//!
//! The host makes its typed launchers from this table (each launch takes exactly these
//! types, checked by the compiler), and a test reads the parameter lists of the PTX itself
//! against it (count, size and alignment of every parameter), so an entry, the table and
//! the launches cannot disagree without a build or a test failing, on any machine.
//!
//! [`with_entries!`](crate::with_entries) calls the macro it is given with the table:
//! `name(type, ...), ...`.

/// Calls `$m!` with the entry table (see the module documentation).
#[macro_export]
macro_rules! with_entries {
    ($m:ident) => {
        $m! {
            // Integration (`gpu.rs`: integrate_pre, integrate_post).
            integrate_pre($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            integrate_post($crate::arrays::Particles, $crate::params::StepParams, *const u32),
            // Contact forces, one thread per particle (`force_entry!`).
            force_friction_rotation($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_rotation($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_plain($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_objects_friction_rotation($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_objects_rotation($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_objects_plain($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_poly_friction($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            force_poly($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            // A thread per particle and object (`object_entry!`).
            objects_friction_rotation($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            objects_rotation($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            objects_plain($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            objects_poly_friction($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            objects_poly($crate::arrays::Particles, $crate::params::StepParams, *mut u32),
            // Polyhedra a thread per pair (`half_entries!`): screen, pairs, gather.
            screen_poly_friction(
                $crate::arrays::Particles,
                $crate::params::StepParams,
                $crate::force::PairResults,
                *const [u32; 2],
                u32,
                *mut [u32; 2],
                *mut u32,
                *mut u32
            ),
            pairs_poly_friction(
                $crate::arrays::Particles,
                $crate::params::StepParams,
                $crate::force::PairResults,
                *const [u32; 2],
                *const u32,
                *mut u32
            ),
            gather_poly_friction(
                $crate::arrays::Particles,
                $crate::params::StepParams,
                $crate::force::PairResults,
                *mut u32
            ),
            screen_poly(
                $crate::arrays::Particles,
                $crate::params::StepParams,
                $crate::force::PairResults,
                *const [u32; 2],
                u32,
                *mut [u32; 2],
                *mut u32,
                *mut u32
            ),
            pairs_poly(
                $crate::arrays::Particles,
                $crate::params::StepParams,
                $crate::force::PairResults,
                *const [u32; 2],
                *const u32,
                *mut u32
            ),
            gather_poly($crate::arrays::Particles, $crate::params::StepParams, $crate::force::PairResults, *mut u32),
            // The pair table of the half evaluation.
            pair_counts($crate::arrays::Particles, $crate::params::StepParams, *mut u32, *mut u32, *mut u32),
            pair_list($crate::arrays::Particles, $crate::params::StepParams, *const u32, *mut [u32; 2], *mut u32),
            // Broad phase.
            bbox($crate::arrays::Particles, u32, *mut u32),
            cell_key($crate::arrays::Particles, $crate::params::StepParams, *mut u32, *mut u32),
            radix_histogram(*const u32, u32, u32, *mut u32),
            radix_scatter(*const u32, *const u32, *mut u32, *mut u32, u32, u32, *const u32),
            scan_chunk_sum(*const u32, u32, *mut u32),
            scan_chunk_apply(*mut u32, u32, *const u32),
            gather4(*const u32, *const [$crate::math::Real; 4], *mut [$crate::math::Real; 4], u32),
            scatter4(*const u32, *const [$crate::math::Real; 4], *mut [$crate::math::Real; 4], u32),
            gather1(*const u32, *const u32, *mut u32, u32),
            reorder_history(*const u32, $crate::arrays::Contacts, $crate::arrays::History, $crate::params::StepParams),
            cell_range(*const u32, u32, *mut u32, *mut u32),
            build_neighbors(
                $crate::arrays::Particles,
                $crate::arrays::History,
                $crate::params::StepParams,
                *const u32,
                *const u32,
                *mut u32
            ),
        }
    };
}
