//! Every kernel the CUDA backend loads must be an entry point of the embedded PTX, with
//! the parameters its typed launcher passes: a renamed or removed entry, or a parameter
//! added, dropped or changed in `gpu.rs` but not in `blaze_kernels::entries`, then fails
//! here, on a machine without a GPU, instead of at the first GPU run.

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

/// The (size, alignment) of each parameter of the PTX entry `name`: an aggregate passed by
/// value is `.param .align A .b8 x[N]`, a scalar or pointer `.param .u64 x` (alignment
/// its size; a pointer's `.ptr .align` is its target's, not its own).
#[cfg(feature = "cuda")]
fn ptx_params(ptx: &str, name: &str) -> Option<Vec<(usize, usize)>> {
    let start = ptx.find(&format!(".visible .entry {name}("))?;
    let list = &ptx[start..start + ptx[start..].find(')')?];
    let mut out = Vec::new();
    for line in list.lines().filter(|l| l.trim_start().starts_with(".param")) {
        let words: Vec<&str> = line.split_whitespace().collect();
        let param = if let Some(b8) = words.iter().position(|w| *w == ".b8") {
            let align = words.iter().position(|w| *w == ".align").map(|k| words[k + 1].parse().unwrap()).unwrap();
            let name = words[b8 + 1];
            let n = name[name.find('[').unwrap() + 1..name.find(']').unwrap()].parse().unwrap();
            (n, align)
        } else {
            let bits: usize = words[1][2..].parse().unwrap_or_else(|_| panic!("{name}: parameter {line:?}"));
            (bits / 8, bits / 8)
        };
        out.push(param);
    }
    Some(out)
}

#[cfg(feature = "cuda")]
#[test]
fn every_launch_passes_the_parameters_its_ptx_entry_takes() {
    let ptx = blaze_dem::PTX;
    let mut wrong = Vec::new();
    for (name, launch) in blaze_dem::backend::cuda::KERNEL_PARAMS {
        let entry = ptx_params(ptx, name).unwrap_or_else(|| panic!("{name}: not in the PTX"));
        if entry != *launch {
            wrong.push(format!("{name}: the PTX takes {entry:?}, the launcher passes {launch:?} (size, alignment)"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert_eq!(
        blaze_dem::backend::cuda::KERNEL_PARAMS.len(),
        ptx.matches(".visible .entry ").count(),
        "an entry the table lacks"
    );
}

/// Kernels that may keep per-thread arrays in local memory: the contact stages (a
/// particle's history slots, a polyhedron's vertices) and the radix sort's digit counts.
#[cfg(feature = "cuda")]
const LOCAL_MEMORY_ALLOWED: &[&str] = &["force_", "gather_poly", "objects_", "pairs_poly", "radix_"];

/// Every other kernel runs from registers. Local memory there is a regression a GPU run
/// finds only as lost speed: a warp reduction in `integrate_pre` once put its loop's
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
