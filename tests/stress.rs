//! Stability stress tests (`blaze stress`), quick variant on the CPU: time-step sweep past
//! the critical step, impacts up to 100 m/s, 1000:1 stiffness and 4:1 size contrast, the
//! energy drift of an elastic gas, translation far from the origin. The cases and their
//! limits are in `blaze_dem::stress`; a case marked `expected_failure` documents a known
//! limitation and is printed, not asserted.

use std::time::Instant;

use blaze_dem::stress::{run_stress, table};
use blaze_dem::DeviceChoice;

#[test]
fn stress_quick_cpu() {
    let t = Instant::now();
    let cases = run_stress(DeviceChoice::Cpu, true).expect("stress scenes load and run");
    println!("{}", table(&cases));
    println!("stress (quick, cpu): {:.1} s", t.elapsed().as_secs_f64());
    let failed: Vec<_> = cases.iter().filter(|c| !c.pass && !c.expected_failure).map(|c| c.name.as_str()).collect();
    for c in cases.iter().filter(|c| !c.pass && c.expected_failure) {
        println!("expected failure (known limitation, not asserted): {}: {}", c.name, c.notes);
    }
    assert!(failed.is_empty(), "failed: {failed:?}\n{}", table(&cases));
    // The guard's behaviour past the critical step must have been exercised: some run of the
    // sweep was stopped by it.
    assert!(
        cases.iter().filter(|c| c.name.starts_with("dt_sweep_")).any(|c| c.notes.contains("guard after")),
        "no dt-sweep run reached the guard"
    );
}
