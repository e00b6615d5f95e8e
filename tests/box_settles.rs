//! The quick box-deposition scene settles: kinetic energy falls by orders of magnitude,
//! every particle stays in the box, nothing becomes NaN.

mod common;

use std::path::Path;

use blaze_dem::kernels::math::Real;
use blaze_dem::scene::Scene;

#[test]
fn quick_box_settles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::load(&root.join("scenes/box_deposition_quick.json")).unwrap();
    let mut sim = common::cpu_sim(&scene);
    let steps = sim.world.steps;
    let mut peak = 0.0f64;
    for _ in 0..steps / 100 {
        sim.run_steps(100).unwrap();
        let st = sim.state().unwrap();
        let (ke, _) = sim.world.kinetic_energy(&st);
        peak = peak.max(ke);
    }
    let st = sim.state().unwrap();
    let (ke, rot) = sim.world.kinetic_energy(&st);
    assert!(peak > 0.0);
    // Three orders of magnitude below the peak of the fall.
    assert!(ke < 1e-3 * peak, "kinetic energy {ke} J, peak {peak} J");
    assert!(rot < 1e-3 * peak, "rotational energy {rot} J, peak {peak} J");
    let (lo, hi) = ([0.0 as Real, 0.0, 0.0], [0.12 as Real, 0.12, 0.3]);
    for (k, p) in st.pos.iter().enumerate() {
        assert!(p.iter().all(|c| c.is_finite()), "particle {k} not finite");
        for d in 0..3 {
            // Inside the box up to the allowed overlap (half a radius).
            assert!(p[d] > lo[d] + 0.5 * p[3] && p[d] < hi[d] - 0.5 * p[3], "particle {k} outside the box: {p:?}");
        }
    }
    // Settled on the floor: the bed's top is below where the lattice started.
    let top = st.pos.iter().map(|p| p[2]).fold(0.0, Real::max);
    assert!(top < 0.1, "bed top at {top} m");
    assert!(sim.max_overlap_ratio < 0.2, "max overlap ratio {}", sim.max_overlap_ratio);
    // A settled frictional bed: each sphere touches between the isostatic 4 (mu -> inf)
    // and 6 (mu = 0) others on average; walls count too, so allow 3.5 to 6.5.
    let z = 2.0 * blaze_dem::World::contacts(&st) as f64 / st.len() as f64;
    assert!((3.5..6.5).contains(&z), "mean coordination {z}");
}
