//! The FMI 2.0 host of the end-to-end tests: the product's own, [`exporter::host`], which loads
//! the exported FMUs as any tool does (unpack, `modelDescription.xml`, `dlopen` of
//! `binaries/linux64/<modelIdentifier>.so`, every co-simulation function by name), and what only
//! the tests need. Used by `tests/tests/fmu_memory.rs`, `fmu_threads.rs`, `fmi_fuzz.rs`,
//! `tests/benches/fmi_step.rs` and the example `fmu_cycles`.

use std::ffi::c_int;
use std::path::PathBuf;
use std::sync::OnceLock;

pub use exporter::host::*;

/// The four exported FMUs ([`crate::ALL_FMUS`]) unpacked once per process, into
/// `crate::fmu_dir()/unpacked/`: `(model identifier, folder)`.
pub fn unpacked_all() -> &'static [(String, PathBuf)] {
    static DIRS: OnceLock<Vec<(String, PathBuf)>> = OnceLock::new();
    DIRS.get_or_init(|| {
        let base = crate::fmu_dir().join("unpacked");
        crate::ALL_FMUS.iter().map(|n| (n.to_string(), unpack(&crate::fmu_path(n), &base.join(n)).unwrap())).collect()
    })
}

/// The folder of the unpacked FMU `name` (one of [`crate::ALL_FMUS`]).
pub fn unpacked(name: &str) -> PathBuf {
    unpacked_all().iter().find(|(n, _)| n == name).map(|(_, d)| d.clone()).expect("one of ALL_FMUS")
}

/// The FMU-state round trip of the memory tests: get a state, serialize it, deserialize the
/// bytes, restore that copy, free both; returns the serialized bytes.
pub fn save_and_restore(instance: &mut Instance) -> Vec<u8> {
    let state = instance.get_state().unwrap();
    let bytes = instance.serialize(&state).unwrap();
    let loaded = instance.deserialize(&bytes).unwrap();
    instance.set_state(&loaded).unwrap();
    instance.free_state(state).unwrap();
    instance.free_state(loaded).unwrap();
    bytes
}

/// Resident set size of this process in bytes, from `/proc/self/statm`.
pub fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).and_then(|p| p.parse().ok()).expect("statm: resident pages");
    pages * page_size()
}

fn page_size() -> u64 {
    unsafe extern "C" {
        fn sysconf(name: c_int) -> std::ffi::c_long;
    }
    const SC_PAGESIZE: c_int = 30; // Linux
    // SAFETY: sysconf has no preconditions.
    let size = unsafe { sysconf(SC_PAGESIZE) };
    if size > 0 { size as u64 } else { 4096 }
}

/// What moves an FMU in the memory and life-cycle runs: its inputs with values that move it, the
/// parameters set before initialization and the output to read. The plants: input `V`, output
/// `F`; the controller: inputs `r` and `y`, output `u`; the reference source has no inputs: a
/// sine on its step (set by its parameters), so its output `r` moves each step.
pub struct Stimulus {
    pub inputs: Vec<Vr>,
    pub values: Vec<f64>,
    pub parameters: (Vec<Vr>, Vec<f64>),
    pub output: Vr,
}

/// The [`Stimulus`] of `fmu`, by the variables it has.
pub fn stimulus(fmu: &Fmu) -> Stimulus {
    let none = (vec![], vec![]);
    let vr = |name: &str| fmu.vr(name).unwrap();
    if fmu.has("V") {
        Stimulus { inputs: vec![vr("V")], values: vec![0.5], parameters: none, output: vr("F") }
    } else if fmu.has("y") {
        Stimulus { inputs: vec![vr("r"), vr("y")], values: vec![1000.0, 200.0], parameters: none, output: vr("u") }
    } else {
        let parameters = (vec![vr("sine_amplitude"), vr("sine_frequency")], vec![50.0, 20.0]);
        Stimulus { inputs: vec![], values: vec![], parameters, output: vr("r") }
    }
}
