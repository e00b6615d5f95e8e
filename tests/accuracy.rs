//! The work-precision sweep: forward Euler converges at first order and gains energy;
//! the symplectic schemes are second order on an elastic Hertz impact.

use blaze_dem::accuracy::run_accuracy;
use blaze_dem::DeviceChoice;

#[test]
fn observed_orders_match_the_integrators() {
    let (rows, orders) = run_accuracy(DeviceChoice::Cpu, "").unwrap();
    assert_eq!(rows.len(), 7 * 3 * 2);
    let order = |case: &str, integ: &str| orders.iter().find(|o| o.case == case && o.integrator == integ).unwrap().order;
    // First order: error ~ dt. The fit starts at t_c/5, not yet asymptotic (error ~ 2 there),
    // which steepens the slope: accept 0.8 to 1.5.
    let fe = order("chung_ooi_test1_glass_rebound", "forward_euler");
    assert!((0.8..1.5).contains(&fe), "forward Euler order {fe}");
    // Second order for the elastic (undamped) impact: slope >= 1.6 before the f32 floor.
    for integ in ["symplectic_euler", "velocity_verlet"] {
        let o = order("chung_ooi_test1_glass_rebound", integ);
        assert!(o > 1.6, "{integ} order {o}");
    }
}
