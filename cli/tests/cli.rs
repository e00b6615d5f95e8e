//! The command line: promised error messages, output files, no silent overwrite.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn blaze(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_blaze")).args(args).output().expect("run blaze")
}

/// `blaze CMD INPUT --device cpu -q --out OUT EXTRA...`.
fn on_cpu(cmd: &str, input: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> Output {
    let mut args = vec![cmd, input.to_str().unwrap(), "--device", "cpu", "-q", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    blaze(&args)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("blaze-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn scene_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

fn write_scene(name: &str, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let text = std::fs::read_to_string(scene_dir().join("box_deposition_quick.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("scene.json");
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn negative_radius_names_the_field() {
    let p = write_scene("radius", |v| v["particle_types"][0]["radius"] = serde_json::json!(-0.004));
    let o = blaze(&["run", p.to_str().unwrap(), "--device", "cpu", "--out", tmp("radius-out").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("particle_types[0].radius: must be > 0, got -0.004"), "{}", stderr(&o));
}

#[test]
fn unknown_field_is_rejected() {
    let p = write_scene("unknown", |v| v["particle_types"][0]["colour"] = serde_json::json!("red"));
    let o = blaze(&["run", p.to_str().unwrap(), "--device", "cpu", "--out", tmp("unknown-out").to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("particle_types[0]") && e.contains("colour"), "{e}");
}

#[test]
fn large_dt_is_refused_unless_allowed() {
    let p = write_scene("dt", |v| v["dt"] = serde_json::json!(1e-4));
    let out = tmp("dt-out");
    let o = blaze(&["run", p.to_str().unwrap(), "--device", "cpu", "--out", out.to_str().unwrap(), "--steps", "5"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("above the critical step"), "{}", stderr(&o));
    let o = blaze(&[
        "run",
        p.to_str().unwrap(),
        "--device",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "5",
        "--allow-large-dt",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn bad_device_lists_the_choices() {
    let o = blaze(&["run", "x.json", "--device", "tpu"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("auto, cpu, cuda"), "{}", stderr(&o));
}

#[test]
fn force_clears_only_a_run_directory() {
    let scene = scene_dir().join("box_deposition_quick.json");
    let run = |out: &Path| {
        blaze(&[
            "run",
            scene.to_str().unwrap(),
            "--device",
            "cpu",
            "--steps",
            "5",
            "-q",
            "--force",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // A directory of the user's own files is left alone, --force or not.
    let mine = tmp("force-mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    let o = run(&mine);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("has no .blaze-run.json"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(mine.join("notes.txt")).unwrap(), "keep me");
    // A file is not a directory.
    let o = run(&mine.join("notes.txt"));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is a file, not a directory"), "{}", stderr(&o));
}

#[test]
fn missing_scene_file_is_said_once() {
    let o = blaze(&["run", "/nonexistent/scene.json", "--device", "cpu"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("cannot read scene file /nonexistent/scene.json"), "{e}");
    // The OS's reason once: the scene error names its source, which the chain has too.
    assert_eq!(e.matches("(os error 2)").count(), 1, "{e}");
}

#[test]
fn bench_refuses_zero_steps_or_repeats() {
    for flag in ["--steps", "--repeats"] {
        let o = blaze(&["bench", "--device", "cpu", "--sizes", "1e3", flag, "0"]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains(&format!("invalid value '0' for '{flag}")), "{}", stderr(&o));
    }
}

#[test]
fn cuda_without_gpu_is_a_clear_error() {
    if blaze(&["devices"]).stdout.starts_with(b"cuda: unavailable") {
        let p = scene_dir().join("box_deposition_quick.json");
        let o = blaze(&["run", p.to_str().unwrap(), "--device", "cuda", "--out", tmp("cuda-out").to_str().unwrap()]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("CUDA device unavailable"), "{}", stderr(&o));
    } else {
        eprintln!("skipped: a GPU is present");
    }
}

#[test]
fn run_writes_summary_and_snapshots_and_never_clobbers() {
    let p = scene_dir().join("box_deposition_quick.json");
    let out = tmp("run-out");
    let args = ["run", p.to_str().unwrap(), "--device", "cpu", "--out", out.to_str().unwrap(), "--steps", "400", "-q"];
    let o = blaze(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "particles",
        "steps",
        "simulated_time_s",
        "wall_time_s",
        "particle_steps_per_s",
        "device",
        "backend",
        "kinetic_energy_j",
        "max_overlap_ratio",
        "stage_time_s",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["particles"], 512);
    assert_eq!(summary["steps"], 400);
    assert_eq!(summary["backend"], "cpu");
    assert!(
        out.join("particles.pvd").exists() && out.join("walls.vtp").exists() && out.join("timeseries.csv").exists()
    );
    // A second run into the same directory is refused, then allowed with --force.
    let o = blaze(&args);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(blaze(&forced).status.success());
}

#[test]
fn bench_writes_rates_rebuild_cost_and_memory_per_particle() {
    let out = tmp("bench").with_extension("json");
    let o = blaze(&[
        "bench",
        "--device",
        "cpu",
        "--sizes",
        "2000",
        "--steps",
        "20",
        "--repeats",
        "3",
        "--warmup",
        "20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let r = &v[0];
    assert_eq!(r["particles"], 2000);
    let repeats: Vec<f64> = r["repeats"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
    assert_eq!(repeats.len(), 3);
    // The mean rate is that of all timed steps together.
    let mean = 2000.0 * 20.0 * 3.0 / repeats.iter().sum::<f64>();
    assert!((r["mean_particle_steps_per_s"].as_f64().unwrap() / mean - 1.0).abs() < 1e-9);
    let per_repeat: u64 = r["rebuilds_per_repeat"].as_array().unwrap().iter().map(|k| k.as_u64().unwrap()).sum();
    assert_eq!(per_repeat, r["rebuilds_during_timing"].as_u64().unwrap());
    let rebuild = r["rebuild_s"].as_f64().unwrap();
    assert!(rebuild > 0.0 && rebuild < 10.0, "rebuild_s = {rebuild}");
    // Arrays of the CPU backend: state, lists and history of a few slots, a few hundred bytes.
    let b = r["bytes_per_particle"].as_u64().unwrap();
    assert!((200..2000).contains(&b), "bytes_per_particle = {b}");
}

#[test]
fn resume_without_steps_runs_to_the_scene_duration() {
    let scene = scene_dir().join("two_sphere_impact.json");
    let first = tmp("resume-first");
    // 3000 steps in the scene; stopped at 100 with a checkpoint there.
    let o = on_cpu("run", &scene, &first, &["--steps", "100", "--checkpoint-every", "0.0005"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ck = first.join("checkpoint.blz");
    let second = tmp("resume-second");
    let o = on_cpu("resume", &ck, &second, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(second.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 3000);
    // A checkpoint at or past the step asked for is refused, saying so.
    let o = blaze(&[
        "resume",
        ck.to_str().unwrap(),
        "--device",
        "cpu",
        "-q",
        "--steps",
        "50",
        "--out",
        tmp("resume-third").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("the checkpoint is at step 100, past --steps 50"), "{}", stderr(&o));
}

/// Every file below `dir` with its contents, sorted.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(tree(&p));
        } else {
            out.push((p.clone(), std::fs::read(&p).unwrap()));
        }
    }
    out.sort();
    out
}

#[test]
fn force_refuses_a_directory_that_only_looks_like_a_run() {
    // The probe: a snapshots/ folder next to the user's sources.
    let p = tmp("probe");
    std::fs::create_dir_all(p.join("snapshots")).unwrap();
    std::fs::create_dir_all(p.join("src")).unwrap();
    std::fs::write(p.join("src/main.rs"), "x\n").unwrap();
    std::fs::write(p.join("README.md"), "r\n").unwrap();
    std::fs::write(p.join("summary.json"), "{}").unwrap();
    let before = tree(&p);
    let scene = scene_dir().join("two_sphere_impact.json");
    let o = on_cpu("run", &scene, &p, &["--force", "--steps", "10"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("has no .blaze-run.json") && stderr(&o).contains("--force leaves it alone"),
        "{}",
        stderr(&o)
    );
    assert_eq!(tree(&p), before);
    assert!(p.join("snapshots").is_dir());
}

#[test]
fn force_removes_only_what_the_run_listed() {
    let scene = scene_dir().join("two_sphere_impact.json");
    let out = tmp("force-listed");
    let run = || on_cpu("run", &scene, &out, &["--force", "--steps", "300"]);
    let o = run();
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(".blaze-run.json")).unwrap()).unwrap();
    let listed: Vec<&str> = manifest["files"].as_array().unwrap().iter().map(|f| f["path"].as_str().unwrap()).collect();
    for f in ["summary.json", "timeseries.csv", "particles.pvd", "snapshots/particles_000300.vtu", "walls.vtp"] {
        assert!(listed.contains(&f), "{f} not in {listed:?}");
    }
    // A file the user added, then one the user changed: refused, named, kept.
    std::fs::write(out.join("snapshots/notes.txt"), "mine").unwrap();
    let o = run();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("notes.txt is not written by the run"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("snapshots/notes.txt")).unwrap(), "mine");
    std::fs::remove_file(out.join("snapshots/notes.txt")).unwrap();
    std::fs::write(out.join("summary.json"), "my own summary").unwrap();
    let o = run();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("summary.json is changed since the run wrote it"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("summary.json")).unwrap(), "my own summary");
    // The run's own files only: cleared and written again.
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let o = run();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("summary.json").exists());
}

#[test]
fn resume_in_place_continues_the_series() {
    let scene = scene_dir().join("two_sphere_impact.json");
    let out = tmp("resume-in-place");
    // Snapshots every 100 steps; a checkpoint every 250; stopped at 500.
    let o = on_cpu("run", &scene, &out, &["--steps", "500", "--checkpoint-every", "0.0025"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let early = std::fs::read(out.join("snapshots/particles_000200.vtu")).unwrap();
    let csv_before = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let ck = out.join("checkpoint.blz");
    let o = on_cpu("resume", &ck, &out, &["--steps", "900", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("snapshots/particles_000200.vtu")).unwrap(), early);
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    let files: Vec<&str> =
        pvd.lines().filter_map(|l| l.split("file=\"").nth(1)).map(|f| f.trim_end_matches("\"/>")).collect();
    let want: Vec<String> = (0..=9).map(|k| format!("snapshots/particles_{:06}.vtu", k * 100)).collect();
    assert_eq!(files, want);
    // The CSV: the rows before the checkpoint as they were, then one row per step on.
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let steps: Vec<u64> =
        csv.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap() as u64).collect();
    assert_eq!(steps, (0..=9).map(|k| k * 100).collect::<Vec<_>>());
    let kept: Vec<&str> = csv_before.lines().take(6).collect();
    assert_eq!(csv.lines().take(6).collect::<Vec<_>>(), kept);
    // Into another directory: the .pvd there starts with the earlier snapshots, relative.
    let other = tmp("resume-elsewhere");
    let o = on_cpu("resume", &ck, &other, &["--steps", "700"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pvd = std::fs::read_to_string(other.join("particles.pvd")).unwrap();
    let files: Vec<&str> =
        pvd.lines().filter_map(|l| l.split("file=\"").nth(1)).map(|f| f.trim_end_matches("\"/>")).collect();
    let name = out.file_name().unwrap().to_str().unwrap();
    assert_eq!(files[0], format!("../{name}/snapshots/particles_000000.vtu"));
    assert_eq!(files.len(), 8);
    assert_eq!(files[5], "snapshots/particles_000500.vtu");
    assert!(other.join(files[0]).exists());
    let steps: Vec<u64> = std::fs::read_to_string(other.join("timeseries.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap() as u64)
        .collect();
    assert_eq!(steps, (0..=7).map(|k| k * 100).collect::<Vec<_>>());
}

#[test]
fn render_writes_only_a_png_and_never_overwrites_unless_forced() {
    let scene = scene_dir().join("two_sphere_impact.json");
    let out = tmp("render-run");
    let o = on_cpu("run", &scene, &out, &["--steps", "10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mine = out.join("notes.txt");
    std::fs::write(&mine, "keep me").unwrap();
    let render = |png: &Path, force: bool| {
        let mut a =
            vec!["render", out.to_str().unwrap(), "--out", png.to_str().unwrap(), "--width", "64", "--height", "48"];
        if force {
            a.push("--force");
        }
        blaze(&a)
    };
    let o = render(&mine, true);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("does not end in .png"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "keep me");
    let png = out.join("picture.png");
    assert!(render(&png, false).status.success());
    std::fs::write(&png, "mine now").unwrap();
    let o = render(&png, false);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("exists; pass --force to replace it"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&png).unwrap(), "mine now");
    assert!(render(&png, true).status.success());
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn a_scene_that_does_not_fit_in_memory_is_refused_before_loading() {
    // The probe: 20 million particles under a 3 GB limit.
    let p = write_scene("huge", |v| {
        v["walls"][0]["max"] = serde_json::json!([4.0, 4.0, 4.0]);
        v["fill"][0] = serde_json::json!({"kind": "lattice", "particle_type": "bead8", "count": 20_000_000,
            "min": [0.01, 0.01, 0.01], "max": [3.99, 3.99, 3.99], "spacing": 0.0135, "jitter": 0.0, "seed": 1});
    });
    let t = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_blaze"))
        .args(["run", p.to_str().unwrap(), "--device", "cpu", "-q", "--out", tmp("huge-out").to_str().unwrap()])
        .env("BLAZE_MEMORY_AVAILABLE", "3G")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("fill: loading 20000000 particles needs about") && e.contains("the host has 3.00 GiB available"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(t.elapsed().as_secs() < 5, "took {:?}", t.elapsed());
}

#[test]
fn zero_steps_and_zero_render_interval_are_refused() {
    let scene = scene_dir().join("two_sphere_impact.json");
    for flag in ["--steps", "--render-every"] {
        let o = blaze(&[
            "run",
            scene.to_str().unwrap(),
            "--device",
            "cpu",
            "-q",
            flag,
            "0",
            "--out",
            tmp("zero").to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains(&format!("invalid value '0' for '{flag}")), "{}", stderr(&o));
    }
}

#[test]
fn the_dt_suggested_passes() {
    let p = write_scene("dt-suggest", |v| v["dt"] = serde_json::json!(1e-4));
    let o = blaze(&[
        "run",
        p.to_str().unwrap(),
        "--device",
        "cpu",
        "-q",
        "--steps",
        "5",
        "--out",
        tmp("dt-suggest-out").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    let dt = e.split("use dt <= ").nth(1).and_then(|r| r.split(' ').next()).unwrap_or_else(|| panic!("{e}"));
    let p = write_scene("dt-suggested", |v| v["dt"] = serde_json::json!(dt.parse::<f64>().unwrap()));
    let o = blaze(&[
        "run",
        p.to_str().unwrap(),
        "--device",
        "cpu",
        "-q",
        "--steps",
        "5",
        "--out",
        tmp("dt-suggested-out").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "dt = {dt}: {}", stderr(&o));
}

#[test]
fn a_particle_placed_inside_an_object_is_not_blamed_on_the_time_step() {
    let text = std::fs::read_to_string(scene_dir().join("two_sphere_impact.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["materials"].as_array_mut().unwrap().push(serde_json::json!({"name": "steel", "density": 7800.0}));
    v["interactions"].as_array_mut().unwrap().push(
        serde_json::json!({"materials": ["bead", "steel"], "stiffness": 5500.0, "restitution": 0.5, "friction": 0.0}),
    );
    // The block's centre off the particle's (which would tie all six faces as the deepest).
    v["objects"] = serde_json::json!([{"kind": "box", "name": "block", "centre": [-0.0095, 0.0003, 0.0002], "size": [0.004, 0.004, 0.004], "material": "steel"}]);
    let dir = tmp("inside");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("scene.json");
    std::fs::write(&p, v.to_string()).unwrap();
    let o = blaze(&[
        "run",
        p.to_str().unwrap(),
        "--device",
        "cpu",
        "-q",
        "--steps",
        "10",
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("step 0: particle 0 starts overlapping a neighbour, wall or object")
            && e.contains("placed inside an object"),
        "{e}"
    );
    assert!(!e.contains("time step is too large"), "{e}");
}

#[test]
fn an_absurd_speed_is_named_as_a_speed() {
    let text = std::fs::read_to_string(scene_dir().join("two_sphere_impact.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["fill"][0]["particles"][0]["velocity"] = serde_json::json!([1e30, 0.0, 0.0]);
    v["walls"] = serde_json::json!([{"kind": "box", "min": [-0.05, -0.05, -0.05], "max": [0.05, 0.05, 0.05], "material": "bead"}]);
    let dir = tmp("fast");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("scene.json");
    std::fs::write(&p, v.to_string()).unwrap();
    let o = blaze(&[
        "run",
        p.to_str().unwrap(),
        "--device",
        "cpu",
        "-q",
        "--steps",
        "10",
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("particle 0 moves 2.500e27 of its radius per step (speed 1.000e30 m/s"), "{e}");
    assert!(e.contains("lower its speed or dt"), "{e}");
}
