//! Support for the end-to-end tests in `tests/tests/`: finding (or building) the `qft` program
//! and running it as a user would.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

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
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--release", "-q", "-p", "exporter", "--bin", "qft"])
            .current_dir(root())
            .status()
            .expect("cargo runs");
        assert!(status.success(), "building qft failed");
        root().join("target/release/qft")
    })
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
