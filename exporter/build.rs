//! Embeds the two FMU binaries (`libfmu_plant.so`, `libfmu_controller.so`) in `qft`, so that it
//! writes working FMUs from any folder and never runs cargo. They come from the folder
//! `QFT_FMU_BINARIES` names (what `scripts/fmu-binaries` prints: the `dist` profile, glibc 2.17),
//! or, without it, are built here by cargo with the `dist` profile into `OUT_DIR`, for this
//! machine's glibc.

use std::path::{Path, PathBuf};
use std::process::Command;

const PACKAGES: [&str; 2] = ["fmu-plant", "fmu-controller"];

fn main() {
    println!("cargo:rerun-if-env-changed=QFT_FMU_BINARIES");
    let dir = match std::env::var_os("QFT_FMU_BINARIES") {
        Some(dir) => PathBuf::from(dir),
        None => build_here(),
    };
    for package in PACKAGES {
        let file = dir.join(format!("lib{}.so", package.replace('-', "_")));
        assert!(file.is_file(), "{} is missing: run scripts/fmu-binaries, or unset QFT_FMU_BINARIES", file.display());
        println!("cargo:rerun-if-changed={}", file.display());
    }
    println!("cargo:rustc-env=QFT_FMU_DIR={}", dir.display());
}

/// Builds both packages with the `dist` profile into `OUT_DIR`; returns the folder of the
/// libraries.
fn build_here() -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for source in ["models/src", "fmu-plant", "fmu-controller", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={}", workspace.join(source).display());
    }
    let target_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("fmu");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut command = Command::new(cargo);
    command.args(["build", "--profile", "dist", "--manifest-path"]).arg(workspace.join("Cargo.toml"));
    command.arg("--target-dir").arg(&target_dir);
    for package in PACKAGES {
        command.args(["-p", package]);
    }
    // The outer build's settings for this crate are not the nested build's.
    for (key, _) in std::env::vars_os() {
        let key = key.to_string_lossy();
        if key.starts_with("CARGO_") && key != "CARGO_HOME" && key != "CARGO_MAKEFLAGS" || key == "RUSTC_WRAPPER" {
            command.env_remove(key.as_ref());
        }
    }
    let status = command.status().expect("cargo runs");
    assert!(status.success(), "building the FMU binaries failed; scripts/fmu-binaries builds them on their own");
    target_dir.join("dist")
}
