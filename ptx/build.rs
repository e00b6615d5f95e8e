//! Compiles `kernels/` to PTX with rustc's own nvptx64 backend and embeds it.
//!
//! A nested nightly cargo with `-Zbuild-std=core` emits assembly from the rlib (rustc's
//! nvptx64 target has no bitcode linker to link a cdylib).
//! The nested call gets a clean environment (no CARGO*/RUSTC*/RUSTFLAGS of the outer
//! stable build) and its own target dir, or the outer toolchain and lock leak in.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const TOOLCHAIN: &str = "nightly";
const ARCH: &str = "sm_70";

fn main() {
    println!("cargo:rerun-if-changed=../kernels/src");
    println!("cargo:rerun-if-changed=../kernels/Cargo.toml");
    println!("cargo:rerun-if-changed=build.rs");
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let ptx_path = out.join("kernels.ptx");
    if env::var_os("CARGO_FEATURE_CUDA").is_none() {
        // CPU-only build: nothing to compile, an empty module keeps the include valid.
        fs::write(&ptx_path, "").expect("write empty PTX");
        return;
    }
    let crate_dir = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let kernels = crate_dir.join("../kernels/Cargo.toml");
    ensure_rust_src();
    let target_dir = out.join("kernels");
    let mut cmd = clean_command("rustup");
    cmd.args(["run", TOOLCHAIN, "cargo", "rustc", "--release", "--manifest-path"])
        .arg(&kernels)
        .args(["--target", "nvptx64-nvidia-cuda", "-Zbuild-std=core", "--target-dir"])
        .arg(&target_dir)
        .args(if env::var_os("CARGO_FEATURE_F64").is_some() { &["--features", "f64"][..] } else { &[] })
        .args(["--", "--emit=asm", "-C"])
        .arg(format!("target-cpu={ARCH}"))
        // Line tables in PTX would make the driver JIT a debug (unoptimised) kernel.
        .env("CARGO_PROFILE_RELEASE_DEBUG", "false")
        .env("CARGO_PROFILE_RELEASE_OPT_LEVEL", "3");
    let output = cmd.output().unwrap_or_else(|e| {
        fail(&format!("could not run `rustup run {TOOLCHAIN} cargo`: {e}"));
    });
    if !output.status.success() {
        fail(&format!("compiling kernels/ to PTX failed:\n{}", String::from_utf8_lossy(&output.stderr)));
    }
    let ptx = find_ptx(&target_dir.join("nvptx64-nvidia-cuda/release/deps"));
    let text = fs::read_to_string(&ptx).expect("read PTX");
    if let Some(line) = text.lines().find(|l| l.contains(".extern .func")) {
        fail(&format!(
            "the PTX calls a function that is not defined in kernels/ ({line}); inline it or define it in the crate"
        ));
    }
    fs::write(&ptx_path, text).expect("write PTX");
}

/// A command without the outer build's toolchain variables.
fn clean_command(program: &str) -> Command {
    let mut cmd = Command::new(program);
    for (k, _) in env::vars_os() {
        let k = k.to_string_lossy();
        if k.starts_with("CARGO")
            || k == "RUSTC"
            || k.starts_with("RUSTC_")
            || k == "RUSTFLAGS"
            || k == "RUSTUP_TOOLCHAIN"
            || k == "RUSTDOC"
        {
            cmd.env_remove(k.as_ref());
        }
    }
    cmd
}

/// `-Zbuild-std` needs the nightly's `rust-src`; install it once if missing.
fn ensure_rust_src() {
    let list = clean_command("rustup").args(["component", "list", "--installed", "--toolchain", TOOLCHAIN]).output();
    let installed = match list {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).contains("rust-src"),
        Ok(_) => {
            // No nightly yet: try to install it (minimal profile) with rust-src.
            println!("cargo:warning=installing the {TOOLCHAIN} toolchain (needed once for the GPU kernels)");
            let ok = clean_command("rustup")
                .args(["toolchain", "install", TOOLCHAIN, "--profile", "minimal", "--component", "rust-src"])
                .status()
                .is_ok_and(|s| s.success());
            if !ok {
                fail(&format!(
                    "the `{TOOLCHAIN}` toolchain is needed to compile the GPU kernels and could not be installed; \
                     run `rustup toolchain install {TOOLCHAIN} --component rust-src`, \
                     or build without the GPU backend: `cargo build --no-default-features`"
                ));
            }
            true
        }
        Err(e) => fail(&format!(
            "rustup is needed to compile the GPU kernels ({e}); install rustup and the \
             `{TOOLCHAIN}` toolchain, or build without the GPU backend: `cargo build --no-default-features`"
        )),
    };
    if installed {
        return;
    }
    println!("cargo:warning=installing the {TOOLCHAIN} rust-src component (needed once for the GPU kernels)");
    let status = clean_command("rustup").args(["component", "add", "rust-src", "--toolchain", TOOLCHAIN]).status();
    if !matches!(status, Ok(s) if s.success()) {
        fail(&format!(
            "could not install rust-src; run `rustup component add rust-src --toolchain {TOOLCHAIN}` \
             or build without the GPU backend: `cargo build --no-default-features`"
        ));
    }
}

fn find_ptx(dir: &Path) -> PathBuf {
    let mut found: Vec<(std::time::SystemTime, PathBuf)> = fs::read_dir(dir)
        .unwrap_or_else(|e| fail(&format!("no PTX output in {}: {e}", dir.display())))
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "s")
                && p.file_name().is_some_and(|f| f.to_string_lossy().starts_with("blaze_kernels"))
        })
        .filter_map(|p| Some((fs::metadata(&p).ok()?.modified().ok()?, p)))
        .collect();
    found.sort();
    found.pop().map(|(_, p)| p).unwrap_or_else(|| fail("the kernel build produced no .s file"))
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    println!("cargo:warning={}", msg.lines().next().unwrap_or(msg));
    std::process::exit(1);
}
