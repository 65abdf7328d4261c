//! Support for the end-to-end tests in `tests/tests/`: finding (or building) the `qft` program
//! and running it as a user would, the FMUs it exports (named by the registry,
//! [`models::fmu::FMUS`]), and the FMI host that loads them ([`host`]).

pub mod host;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use models::fmu::FMUS as REGISTRY;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Path of the release `qft` binary: `QFT_BIN` if set, else `target/release/qft`, built once
/// per test process with cargo so that the tests never run a stale program.
pub fn qft_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Ok(bin) = std::env::var("QFT_BIN") {
            return PathBuf::from(bin);
        }
        cargo_build(&["-p", "exporter", "--bin", "qft"]);
        target_dir().join("release/qft")
    })
}

/// `cargo build --release -q` with `args` in the workspace; fails the test if the build does.
pub fn cargo_build(args: &[&str]) {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "-q"])
        .args(args)
        .current_dir(root())
        .status()
        .expect("cargo runs");
    assert!(status.success(), "cargo build {args:?} failed");
}

/// Runs `qft` with `args`.
pub fn qft(args: &[&str]) -> Output {
    Command::new(qft_bin()).args(args).output().expect("qft starts")
}

/// Runs `qft` with `args` and parses its standard output as JSON; fails the test on a non-zero
/// exit status.
pub fn qft_json(args: &[&str]) -> serde_json::Value {
    let out = qft(args);
    assert!(out.status.success(), "qft {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("qft prints JSON")
}

/// The numbers of a JSON array.
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().expect("an array").iter().map(|x| x.as_f64().expect("a number")).collect()
}

/// Every FMU `qft export fmu` writes, by model identifier: the registry's, in its order.
pub const ALL_FMUS: [&str; REGISTRY.len()] = {
    let mut names = [""; REGISTRY.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = REGISTRY[i].identifier;
        i += 1;
    }
    names
};

/// The cargo target folder: `CARGO_TARGET_DIR` if set, else `target/` in the workspace.
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target"))
}

/// A folder that holds every FMU (`<name>.fmu`, see [`ALL_FMUS`]) with the paper's design,
/// written by `qft export fmu --out` once per test process into a fresh temporary folder (which
/// builds the release cdylibs first, so the FMUs never carry a stale binary).
pub fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        remove_stale_fmu_dirs();
        let dir = std::env::temp_dir().join(format!("qft-e2e-fmus-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temporary folder");
        let out = qft(&["export", "fmu", "--design", "paper", "--out", dir.to_str().expect("UTF-8 temp path")]);
        assert!(out.status.success(), "qft export fmu failed: {}", String::from_utf8_lossy(&out.stderr));
        for name in ALL_FMUS {
            assert!(dir.join(format!("{name}.fmu")).is_file(), "qft export fmu wrote no {name}.fmu");
        }
        dir
    })
}

/// Removes the [`fmu_dir`] folders of test processes that have ended (`/proc/<pid>` is gone), so
/// that repeated test runs do not fill the temporary folder.
fn remove_stale_fmu_dirs() {
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(|n| n.strip_prefix("qft-e2e-fmus-")) else { continue };
        if pid.parse::<u32>().is_ok() && !Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// The path of the exported FMU `name` (one of [`ALL_FMUS`]).
pub fn fmu_path(name: &str) -> PathBuf {
    fmu_dir().join(format!("{name}.fmu"))
}

/// The Rust continuous-time closed loop `F(s) T(s)` for a `amplitude` N reference step sampled
/// every `dt` s up to `t_end` s, from `qft step --json`: `(t, F)`.
pub fn closed_loop_step(amplitude: f64, t_end: f64, dt: f64) -> (Vec<f64>, Vec<f64>) {
    let (a, t, d) = (amplitude.to_string(), t_end.to_string(), dt.to_string());
    let r = qft_json(&["step", "--json", "--amplitude", &a, "--t-end", &t, "--dt", &d]);
    (floats(&r["t"]), floats(&r["F"]))
}
