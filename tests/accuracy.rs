//! The work-precision sweep: forward Euler converges at first order and gains energy;
//! the symplectic schemes are second order on an elastic Hertz impact; the settling bed
//! converges to its fine-dt reference in bulk until the trajectory-divergence floor.

use blaze_dem::accuracy::{run_accuracy, Bed, Row};
use blaze_dem::DeviceChoice;

#[test]
fn observed_orders_match_the_integrators() {
    let sweep = run_accuracy(DeviceChoice::Cpu, &Bed::QUICK).unwrap();
    let (rows, orders) = (&sweep.rows, &sweep.orders);
    assert_eq!(rows.len(), 7 * 3 * 5);
    let order =
        |case: &str, integ: &str| orders.iter().find(|o| o.case == case && o.integrator == integ).unwrap().order;
    // First order: error ~ dt. The fit starts at t_c/5, not yet asymptotic (error ~ 2 there),
    // which steepens the slope: accept 0.8 to 1.5.
    let fe = order("chung_ooi_test1_glass_rebound", "forward_euler");
    assert!((0.8..1.5).contains(&fe), "forward Euler order {fe}");
    // Second order for the elastic (undamped) impact: slope >= 1.6 before the f32 floor.
    for integ in ["symplectic_euler", "velocity_verlet"] {
        let o = order("chung_ooi_test1_glass_rebound", integ);
        assert!(o > 1.6, "{integ} order {o}");
    }

    // The bed reference has settled: its kinetic energy at the end is below 1% of the
    // potential energy released (at t1, the lattice collapsing, it is about 40%).
    let b = &sweep.bed_reference;
    let m = &b.measure;
    assert!(m.released > 0.0 && m.final_kinetic_energy < 0.01 * m.released, "bed not settled: {m:?}");
    assert!(m.kinetic_energy > 0.1 * m.released, "bed not moving at t1: {m:?}");
    // The symplectic schemes stay stable on the bed down to t_c/5: every error finite.
    let bed = |case: &str, integ: &str| -> Vec<&Row> {
        rows.iter().filter(|r| r.case == case && r.integrator == integ).collect()
    };
    for integ in ["symplectic_euler", "velocity_verlet"] {
        for case in ["settling_bed_com_height", "settling_bed_kinetic_energy", "settling_bed_final_com_height"] {
            assert!(bed(case, integ).iter().all(|r| r.error.is_finite()), "{case} {integ}: {:?}", bed(case, integ));
        }
    }
    // The centre-of-mass height at t1 is a bulk quantity set by the collapse, reproducible to
    // about 7e-5 under a 1 um perturbation (the divergence floor); the f32 reference itself
    // is off by 1e-4 to 5e-4 (rounding of the tiny increments at fine dt; docs/ACCURACY.md).
    // Above that, the velocity Verlet error must fall from t_c/5 to t_c/10 to t_c/20, by at
    // least 2x in all (measured: 4x), and start well above the floor (3x).
    // In f64 (the `f64` build) there is no rounding drift: every dt from t_c/5 lands within
    // 2e-3 of the reference (measured: 5e-6 to 3e-4 from t_c/10 on, without a trend: the
    // divergence floor; 1.0e-3 at t_c/5, the first-order error of the clamped force's
    // stronger dashpot, zeta 0.35 against the raw force's 0.28 at e = 0.4).
    let e: Vec<f64> = bed("settling_bed_com_height", "velocity_verlet").iter().map(|r| r.error).collect();
    if blaze_dem::PRECISION == "f32" {
        assert!(e[0] > e[1] && e[1] > e[2] && e[2] < e[0] / 2.0, "bed height errors at t_c/5, /10, /20: {e:?}");
        assert!(e[0] > 3.0 * b.floor_com_height, "t_c/5 error {} against floor {}", e[0], b.floor_com_height);
    } else {
        assert!(e.iter().all(|&x| x < 2e-3), "f64 bed height errors: {e:?}");
    }
    // The settled packing is set by chaos, not by dt: its height differs between
    // realisations by about 1%; any stable run must land within 3% of the reference.
    for integ in ["symplectic_euler", "velocity_verlet"] {
        for r in bed("settling_bed_final_com_height", integ) {
            assert!(r.error < 0.03, "final bed height {integ} t_c/{}: {}", r.steps_per_contact, r.error);
        }
    }
}
