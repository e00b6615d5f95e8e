//! `blaze stress`: the stability stress tests of `blaze_dem::stress` (time-step sweep past
//! the critical step, impacts up to 100 m/s, 1000:1 stiffness and 4:1 size contrast,
//! elastic-gas energy drift, translation 1 km from the origin). Writes DIR/stress.json and
//! a table; exits with 1 if any case fails.

use std::path::PathBuf;

use anyhow::Context;
use blaze_dem::DeviceChoice;
use clap::Args;
use serde::Serialize;

#[derive(Args)]
pub struct StressArgs {
    /// auto, cpu or cuda.
    #[arg(long, default_value = "auto")]
    device: DeviceChoice,
    /// Output directory (stress.json).
    #[arg(long, default_value = "stress")]
    out: PathBuf,
    /// The full variant: bigger beds, longer runs, 1e6 steps of the elastic gas (minutes on
    /// a CPU); without it, the quick variant the test suite runs.
    #[arg(long)]
    full: bool,
}

#[derive(Serialize)]
struct Report<'a> {
    variant: &'static str,
    device: String,
    passed: usize,
    failed: usize,
    /// Failures marked as known limitations of the engine (counted in `failed`).
    failed_expected: usize,
    cases: &'a [blaze_dem::stress::StressCase],
}

pub fn run_stress_cmd(args: StressArgs) -> anyhow::Result<()> {
    let device = {
        let mut b = blaze_dem::open_backend(args.device)?;
        format!("{} [{}]", b.stages().device_name(), b.stages().kind())
    };
    let variant = if args.full { "full" } else { "quick" };
    println!("stress tests ({variant}) on {device}");
    let cases = blaze_dem::stress::run_stress(args.device, !args.full)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let failed = cases.iter().filter(|c| !c.pass).count();
    let report = Report {
        variant,
        device,
        passed: cases.len() - failed,
        failed,
        failed_expected: cases.iter().filter(|c| !c.pass && c.expected_failure).count(),
        cases: &cases,
    };
    let path = args.out.join("stress.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    print!("{}", blaze_dem::stress::table(&cases));
    println!("wrote {}", path.display());
    if failed > 0 {
        std::process::exit(1);
    }
    Ok(())
}
