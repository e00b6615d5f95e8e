//! `blaze run`'s summary: its times add up and its throughput is particles x steps over
//! the stepping time alone. A short run with snapshots is where output weighs most, so a
//! mis-booked output time shows there (it once counted the initial snapshot, written
//! before the clock started, and a 10-step run reported 5e12 particle-steps/s).

use blaze_dem::run::{run_scene, RunOptions};

#[test]
fn stepping_and_output_add_up_to_the_wall_time() {
    let dir = std::env::temp_dir().join(format!("blaze-run-summary-{}", std::process::id()));
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/box_deposition_quick.json");
    for steps in [10, 200] {
        let opts = RunOptions {
            out: dir.join(format!("out{steps}")),
            steps: Some(steps),
            device: blaze_dem::DeviceChoice::Cpu,
            allow_large_dt: true,
            progress: false,
            force: true,
            snapshots: true,
            render_every: None,
            checkpoint_every: None,
            stop: None,
        };
        let s = run_scene(&scene, &opts).unwrap();
        assert_eq!(s.steps, steps);
        assert!(
            s.output_time_s > 0.0 && s.output_time_s < s.wall_time_s,
            "output {} s of a {} s run",
            s.output_time_s,
            s.wall_time_s
        );
        // particles x steps / rate is the stepping time: the wall time less the output.
        let stepping = s.particles as f64 * steps as f64 / s.particle_steps_per_s;
        let expected = s.wall_time_s - s.output_time_s;
        assert!(
            (stepping - expected).abs() <= 1e-9 * s.wall_time_s.max(1.0),
            "stepping {stepping} s, wall - output {expected} s"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A stop raised while the scene loads (Ctrl-C before the first step) ends the run when
/// the load is done, writing nothing: no checkpoint of a state that never stepped.
#[test]
fn a_stop_during_loading_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("blaze-run-stopped-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/two_sphere_impact.json");
    let opts = RunOptions {
        out: dir.clone(),
        steps: Some(10),
        device: blaze_dem::DeviceChoice::Cpu,
        allow_large_dt: false,
        progress: false,
        force: false,
        snapshots: true,
        render_every: None,
        checkpoint_every: None,
        stop: Some(std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true))),
    };
    let e = run_scene(&scene, &opts).expect_err("a stopped load is an error").to_string();
    assert_eq!(e, "interrupted while loading, before the first step: nothing was written");
    assert!(!dir.exists());
}
