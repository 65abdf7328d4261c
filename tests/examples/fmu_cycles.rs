//! Instance life cycles of the exported FMUs, for running under valgrind
//! (`tests/tests/fmu_memory.rs` does): for each unpacked FMU given on the command line, `CYCLES`
//! times: instantiate (logging on every other cycle), set parameters (the reference source's
//! sine: it has no inputs), set up, initialise, `STEPS` steps of 1 ms with a new input each step, get an FMU state, serialize it, deserialize it, restore it, free
//! both states, refuse a corrupted buffer, terminate, free; and once per cycle a refused
//! instantiation (wrong GUID), so the error paths run too.
//!
//! Usage: `fmu_cycles [--cycles N] [--steps M] [--leak-one] UNPACKED_FMU_DIR...`
//!
//! `--leak-one` forgets one instance without `fmi2FreeInstance` at the end: the negative control
//! that shows the valgrind check does see a leak.

use e2e::host::{self, ERROR, Fmu, Stimulus, stimulus};

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut cycles, mut steps, mut leak_one, mut dirs) = (200usize, 100usize, false, Vec::new());
    while let Some(a) = args.next() {
        let mut number = |flag: &str| -> usize {
            args.next().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{flag} takes a number"))
        };
        match a.as_str() {
            "--cycles" => cycles = number("--cycles"),
            "--steps" => steps = number("--steps"),
            "--leak-one" => leak_one = true,
            _ => dirs.push(std::path::PathBuf::from(a)),
        }
    }
    assert!(!dirs.is_empty(), "usage: fmu_cycles [--cycles N] [--steps M] UNPACKED_FMU_DIR...");
    for dir in &dirs {
        let fmu = Fmu::load(dir).unwrap();
        let checksum = run(&fmu, cycles, steps);
        println!("fmu_cycles: {}: {cycles} cycles of {steps} steps, checksum {checksum:e}", fmu.model_identifier);
        if leak_one {
            std::mem::forget(fmu.instantiate("leaked", false).unwrap());
        }
    }
}

/// The cycles of the module documentation on one FMU; returns the sum of the outputs read.
fn run(fmu: &Fmu, cycles: usize, steps: usize) -> f64 {
    let h = 1e-3;
    let Stimulus { inputs, output, parameters, .. } = stimulus(fmu);
    let mut checksum = 0.0;
    for cycle in 0..cycles {
        assert!(fmu.instantiate_with("wrong-guid", "{00000000-0000-0000-0000-000000000000}", true).is_err());
        let mut instance = fmu.instantiate(&format!("cycle-{cycle}"), cycle % 2 == 0).unwrap();
        instance.set(&parameters.0, &parameters.1).unwrap();
        instance.initialize(0.0, None).unwrap();
        let mut t = 0.0;
        for k in 0..steps {
            let x = (k as f64 * 0.05).sin();
            let values: Vec<f64> = match inputs.len() {
                0 => vec![],
                1 => vec![0.5 + 0.2 * x],
                _ => vec![1000.0, 900.0 + 50.0 * x],
            };
            instance.set(&inputs, &values).unwrap();
            instance.step(t, h).unwrap();
            t += h;
            checksum += instance.get(output).unwrap();
        }
        let bytes = host::save_and_restore(&mut instance);
        let mut corrupted = bytes.clone();
        let middle = corrupted.len() / 2;
        corrupted[middle] ^= 0x55;
        let mut refused: host::FmuState = std::ptr::null_mut();
        // SAFETY: a live instance and a readable buffer.
        let status = unsafe {
            (fmu.api.deserialize_fmu_state)(instance.component(), corrupted.as_ptr(), corrupted.len(), &mut refused)
        };
        assert_eq!(status, ERROR, "a corrupted FMU state buffer must be refused with fmi2Error");
        instance.step(t, h).unwrap();
        checksum += instance.get(output).unwrap();
        instance.terminate().unwrap();
    }
    checksum
}
