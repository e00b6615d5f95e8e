//! Every kernel the CUDA backend loads must be an entry point of the embedded PTX: a
//! renamed or removed entry then fails here, on a machine without a GPU, instead of at
//! the first GPU run.

#[cfg(feature = "cuda")]
#[test]
fn every_kernel_the_cuda_backend_loads_is_in_the_ptx() {
    let ptx = blaze_dem::PTX;
    assert!(!ptx.is_empty(), "the build embedded no PTX");
    let missing: Vec<_> = blaze_dem::backend::cuda::KERNEL_ENTRIES
        .iter()
        .filter(|name| !ptx.contains(&format!(".visible .entry {name}(")))
        .collect();
    assert!(missing.is_empty(), "entry points the CUDA backend loads but the PTX lacks: {missing:?}");
}

/// Kernels that may keep per-thread arrays in local memory: the contact stages (a
/// particle's history slots, a polyhedron's vertices) and the radix sort's digit counts.
#[cfg(feature = "cuda")]
const LOCAL_MEMORY_ALLOWED: &[&str] = &["force_", "gather_poly", "objects_", "pairs_poly", "radix_"];

/// Every other kernel runs from registers. Local memory there is a regression a GPU run
/// finds only as lost speed: session 10's warp reduction in `integrate_pre` put its loop's
/// shuffle offsets in local memory, and with its atomics the step of 1e6 spheres took 1.7x
/// as long on an H100 (docs/PERFORMANCE.md).
#[cfg(feature = "cuda")]
#[test]
fn kernels_outside_the_contact_stages_use_no_local_memory() {
    let ptx = blaze_dem::PTX;
    let mut with_local = Vec::new();
    for body in ptx.split(".visible .entry ").skip(1) {
        let name = &body[..body.find('(').expect("an entry's parameter list")];
        if body.contains("__local_depot") && !LOCAL_MEMORY_ALLOWED.iter().any(|p| name.starts_with(p)) {
            with_local.push(name);
        }
    }
    assert!(with_local.is_empty(), "kernels with local memory (a local array or a spilled loop): {with_local:?}");
}
