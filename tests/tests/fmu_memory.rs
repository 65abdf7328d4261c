//! Memory and isolation of the exported FMUs, through the C ABI as a tool uses it (`dlopen` of the
//! binary inside the unpacked FMU: `exporter::host`, through `e2e::host`):
//!
//! - 10,000 instance life cycles of each FMU of the registry leave the resident memory flat: less
//!   than [`RSS_BOUND`] growth between cycle 100 and cycle 10,100;
//! - two instances stepped alternately give bit for bit what each gives alone;
//! - `fmu_cycles` (instantiate / set up / initialise / steps / FMU state get, serialize,
//!   deserialize, free / free) on all four under valgrind memcheck: no byte definitely lost, an
//!   ERROR SUMMARY of 0 errors, no invalid read or write.

use std::path::PathBuf;
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use e2e::host::{self, Fmu, Stimulus, stimulus, unpacked, unpacked_all};
use e2e::{ALL_FMUS, cargo_build, target_dir};

/// Allowed growth of the resident set over 10,000 cycles, after 100 warm-up cycles.
const RSS_BOUND: u64 = 2 << 20;
const CYCLES: usize = 10_000;
const WARM_UP: usize = 100;

/// The tests of this file run one at a time: the resident set is the whole process's.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// One life cycle: instantiate, set parameters, set up, initialise, ten 1 ms steps with inputs,
/// save, serialize, deserialize and free FMU states, terminate, free.
fn cycle(fmu: &Fmu, io: &Stimulus, k: usize) -> f64 {
    let (inputs, values, output) = (&io.inputs, &io.values, io.output);
    let mut instance = fmu.instantiate(&format!("cycle-{k}"), false).unwrap_or_else(|e| panic!("cycle {k}: {e}"));
    instance.set(&io.parameters.0, &io.parameters.1).unwrap();
    instance.initialize(0.0, Some(1.0)).unwrap();
    let mut t = 0.0;
    let mut sum = 0.0;
    for _ in 0..10 {
        instance.set(inputs, values).unwrap();
        instance.step(t, 1e-3).unwrap();
        t += 1e-3;
        sum += instance.get(output).unwrap();
    }
    host::save_and_restore(&mut instance);
    instance.terminate().unwrap();
    sum
}

#[test]
fn ten_thousand_life_cycles_keep_the_resident_memory_flat() {
    let _serial = serial();
    let mut failures = Vec::new();
    for (name, dir) in unpacked_all() {
        let fmu = Fmu::load(dir).unwrap();
        let io = stimulus(&fmu);
        let first = cycle(&fmu, &io, 0);
        for k in 1..WARM_UP {
            assert_eq!(cycle(&fmu, &io, k), first, "{name}: cycle {k} differs from cycle 0");
        }
        let before = host::resident_bytes();
        let mut peak = before;
        let started = std::time::Instant::now();
        for k in WARM_UP..WARM_UP + CYCLES {
            let sum = cycle(&fmu, &io, k);
            assert_eq!(sum, first, "{name}: cycle {k} differs from cycle 0");
            if k % 500 == 0 {
                peak = peak.max(host::resident_bytes());
            }
        }
        let after = host::resident_bytes();
        peak = peak.max(after);
        let growth = after.saturating_sub(before);
        println!(
            "{name}: {CYCLES} cycles in {:.2} s; resident {:.2} MiB after {WARM_UP} cycles, {:.2} MiB after {} \
             (growth {} KiB, peak {:.2} MiB)",
            started.elapsed().as_secs_f64(),
            before as f64 / 1048576.0,
            after as f64 / 1048576.0,
            WARM_UP + CYCLES,
            growth / 1024,
            peak as f64 / 1048576.0
        );
        if peak.saturating_sub(before) >= RSS_BOUND {
            failures.push(format!(
                "{name}: resident memory grew by {} KiB (bound {} KiB)",
                (peak - before) / 1024,
                RSS_BOUND / 1024
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Instance i's parameters, set before initialization: `(value references, values)`.
type Parameters<'a> = &'a dyn Fn(usize) -> (Vec<u32>, Vec<f64>);

/// Runs `steps` 1 ms steps of `n` instances of one FMU, interleaved (instance 0, 1, ..., 0, 1, ...)
/// when `interleaved`, else one instance after the other; `input(i, k)` is instance i's input
/// vector at step k, `parameters(i)` its parameters. Returns each instance's outputs after every
/// step.
fn run_instances(
    fmu: &Fmu,
    n: usize,
    steps: usize,
    interleaved: bool,
    input: &dyn Fn(usize, usize) -> Vec<f64>,
    parameters: Parameters,
) -> Vec<Vec<f64>> {
    let Stimulus { inputs, output, .. } = stimulus(fmu);
    let mut outputs = vec![Vec::with_capacity(steps); n];
    let step = |instance: &mut host::Instance, i: usize, k: usize, out: &mut Vec<f64>| {
        instance.set(&inputs, &input(i, k)).unwrap();
        instance.step(k as f64 * 1e-3, 1e-3).unwrap();
        out.push(instance.get(output).unwrap());
    };
    if interleaved {
        let mut instances: Vec<_> = (0..n).map(|i| fmu.instantiate(&format!("together-{i}"), false).unwrap()).collect();
        for (i, instance) in instances.iter_mut().enumerate() {
            let (vrs, values) = parameters(i);
            instance.set(&vrs, &values).unwrap();
            instance.initialize(0.0, None).unwrap();
        }
        for k in 0..steps {
            for (i, instance) in instances.iter_mut().enumerate() {
                step(instance, i, k, &mut outputs[i]);
            }
        }
    } else {
        for (i, out) in outputs.iter_mut().enumerate() {
            let mut instance = fmu.instantiate(&format!("alone-{i}"), false).unwrap();
            let (vrs, values) = parameters(i);
            instance.set(&vrs, &values).unwrap();
            instance.initialize(0.0, None).unwrap();
            for k in 0..steps {
                step(&mut instance, i, k, out);
            }
        }
    }
    outputs
}

fn alternate_equals_alone(name: &str, input: &dyn Fn(usize, usize) -> Vec<f64>, parameters: Parameters) {
    let _serial = serial();
    let fmu = Fmu::load(&unpacked(name)).unwrap();
    let steps = 1000;
    let together = run_instances(&fmu, 2, steps, true, input, parameters);
    let alone = run_instances(&fmu, 2, steps, false, input, parameters);
    assert_ne!(together[0], together[1], "{name}: the two instances had different inputs; their outputs must differ");
    for i in 0..2 {
        for k in 0..steps {
            assert!(
                together[i][k].to_bits() == alone[i][k].to_bits(),
                "{name}: instance {i} after step {k}: {} stepped alternately with another, {} alone",
                together[i][k],
                alone[i][k]
            );
        }
    }
}

/// The voltage of actuator instance `i` at step `k` (1 ms steps): instance 0 a sine, instance 1
/// a step then a ramp.
fn sine_or_ramp_voltage(i: usize, k: usize) -> Vec<f64> {
    let t = k as f64 * 1e-3;
    vec![if i == 0 { 0.4 * (20.0 * t).sin() } else { 0.2 + 0.5 * t }]
}

#[test]
fn two_actuator_linear_instances_stepped_alternately_equal_each_alone() {
    alternate_equals_alone("ActuatorLinear", &sine_or_ramp_voltage, &no_parameters);
}

#[test]
fn two_actuator_nonlinear_instances_stepped_alternately_equal_each_alone() {
    alternate_equals_alone("ActuatorNonlinear", &sine_or_ramp_voltage, &no_parameters);
}

#[test]
fn two_controller_instances_stepped_alternately_equal_each_alone() {
    alternate_equals_alone(
        "QftController",
        &|i, k| {
            let t = k as f64 * 1e-3;
            if i == 0 { vec![1000.0, 800.0 * (1.0 - (-5.0 * t).exp())] } else { vec![300.0, 50.0 * (10.0 * t).sin()] }
        },
        &no_parameters,
    );
}

fn no_parameters(_: usize) -> (Vec<u32>, Vec<f64>) {
    (vec![], vec![])
}

#[test]
fn two_force_reference_instances_stepped_alternately_equal_each_alone() {
    // No inputs: the two instances differ by their parameters (a sine, a ramp and a multi-step).
    let fmu = Fmu::load(&unpacked("ForceReference")).unwrap();
    let vr = |n: &str| fmu.vr(n).unwrap();
    let sine = (vec![vr("sine_amplitude"), vr("sine_frequency")], vec![80.0, 3.0]);
    let ramp = (
        vec![
            vr("step_height"),
            vr("ramp_slope"),
            vr("ramp_start"),
            vr("ramp_end"),
            vr("steps_time[1]"),
            vr("steps_height[1]"),
        ],
        vec![0.0, 500.0, 0.1, 0.6, 0.8, -200.0],
    );
    drop(fmu);
    alternate_equals_alone("ForceReference", &|_, _| vec![], &|i| if i == 0 { sine.clone() } else { ramp.clone() });
}

/// The valgrind summary numbers the test checks.
#[derive(Debug, Default)]
struct Summary {
    definitely_lost_bytes: Option<u64>,
    errors: Option<u64>,
    invalid_reads: usize,
    invalid_writes: usize,
    all_freed: bool,
}

fn number_after(text: &str, key: &str) -> Option<u64> {
    let rest = &text[text.find(key)? + key.len()..];
    let digits: String = rest.trim_start().chars().take_while(|c| c.is_ascii_digit() || *c == ',').collect();
    digits.replace(',', "").parse().ok()
}

fn parse_summary(log: &str) -> Summary {
    Summary {
        definitely_lost_bytes: number_after(log, "definitely lost:"),
        errors: number_after(log, "ERROR SUMMARY:"),
        invalid_reads: log.matches("Invalid read").count(),
        invalid_writes: log.matches("Invalid write").count(),
        all_freed: log.contains("All heap blocks were freed -- no leaks are possible"),
    }
}

/// valgrind, or a failed test that says how to install it.
fn valgrind() -> PathBuf {
    let valgrind = PathBuf::from("/usr/bin/valgrind");
    let valgrind = if valgrind.exists() { valgrind } else { PathBuf::from("valgrind") };
    match Command::new(&valgrind).arg("--version").output() {
        Ok(out) if out.status.success() => valgrind,
        _ => panic!("valgrind is not installed; install it with `apt-get install valgrind`"),
    }
}

/// The example `fmu_cycles`, built by cargo once per test process.
fn fmu_cycles() -> &'static std::path::Path {
    static EXAMPLE: OnceLock<PathBuf> = OnceLock::new();
    EXAMPLE.get_or_init(|| {
        cargo_build(&["-p", "e2e", "--example", "fmu_cycles"]);
        target_dir().join("release/examples/fmu_cycles")
    })
}

/// Runs `fmu_cycles args` under valgrind memcheck (definite leaks are errors, exit status 1 on
/// any error); returns the exit status, the program's standard output and valgrind's log.
fn memcheck(log_name: &str, args: &[&str], dirs: &[PathBuf]) -> (std::process::ExitStatus, String, String) {
    let (valgrind, example) = (valgrind(), fmu_cycles());
    let log = e2e::fmu_dir().join(log_name);
    let out = Command::new(&valgrind)
        .args(["--leak-check=full", "--errors-for-leak-kinds=definite", "--error-exitcode=1"])
        .arg(format!("--log-file={}", log.display()))
        .arg(example)
        .args(args)
        .args(dirs)
        .output()
        .expect("valgrind runs");
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    (out.status, String::from_utf8_lossy(&out.stdout).into_owned(), text)
}

#[test]
fn valgrind_sees_a_leaked_instance() {
    // The negative control: one instance never freed must show up as definitely lost.
    let dirs = vec![unpacked("ActuatorLinear")];
    let (status, _, text) = memcheck("valgrind-leak.log", &["--cycles", "1", "--steps", "10", "--leak-one"], &dirs);
    let summary = parse_summary(&text);
    assert!(!status.success(), "valgrind passed a leaked instance; log:\n{text}");
    assert!(summary.definitely_lost_bytes.is_some_and(|b| b > 0), "no definite leak seen: {summary:?}; log:\n{text}");
}

#[test]
fn fmu_life_cycles_under_valgrind_lose_nothing_and_touch_no_invalid_memory() {
    let dirs: Vec<PathBuf> = unpacked_all().iter().map(|(_, d)| d.clone()).collect();
    fmu_cycles();
    let _serial = serial();
    let started = std::time::Instant::now();
    let (status, stdout, text) = memcheck("valgrind.log", &["--cycles", "200", "--steps", "100"], &dirs);
    let elapsed = started.elapsed();
    let summary = parse_summary(&text);
    let tail: Vec<&str> = text.lines().rev().take(16).collect::<Vec<_>>().into_iter().rev().collect();
    println!("valgrind fmu_cycles ({:.1} s): {summary:?}\n{}", elapsed.as_secs_f64(), tail.join("\n"));
    println!("{stdout}");
    assert!(status.success(), "valgrind fmu_cycles exited with {status}; valgrind log:\n{text}");
    assert_eq!(stdout.lines().count(), ALL_FMUS.len(), "one line per FMU from fmu_cycles");
    // The three checks, each on its own: a log without the summary lines fails them too.
    assert_eq!(summary.errors, Some(0), "valgrind's ERROR SUMMARY is not 0 errors; log:\n{text}");
    let lost = if summary.all_freed { Some(0) } else { summary.definitely_lost_bytes };
    assert_eq!(lost, Some(0), "definitely lost bytes (none is 'All heap blocks were freed'); log:\n{text}");
    assert_eq!((summary.invalid_reads, summary.invalid_writes), (0, 0), "invalid reads/writes; log:\n{text}");
}

#[test]
fn the_valgrind_summary_parser_sees_leaks_and_invalid_accesses() {
    let bad = "==1== Invalid read of size 8\n==1== Invalid write of size 4\n==1==    definitely lost: 1,024 bytes in 2 blocks\n\
               ==1== ERROR SUMMARY: 3 errors from 3 contexts (suppressed: 0 from 0)\n";
    let s = parse_summary(bad);
    assert_eq!((s.definitely_lost_bytes, s.errors, s.invalid_reads, s.invalid_writes), (Some(1024), Some(3), 1, 1));
    let clean =
        "==1== All heap blocks were freed -- no leaks are possible\n==1== ERROR SUMMARY: 0 errors from 0 contexts\n";
    let s = parse_summary(clean);
    assert!(s.all_freed && s.errors == Some(0) && s.definitely_lost_bytes.is_none());
}
