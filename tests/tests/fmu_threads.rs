//! Many instances at once from many threads (FMI 2.0 allows it unless
//! `canBeInstantiatedOnlyOncePerProcess`; the FMUs keep no global state): for each of the
//! exported FMUs, [`THREADS`] instances stepped from as many threads at once, [`STEPS`] steps of
//! 1 ms, each instance with its own inputs (a different amplitude per thread), give bit for bit
//! the outputs of the same runs one after the other in one thread.
//!
//! The threads meet at a barrier before the first step and every [`MEET`] steps, so that their
//! calls really overlap rather than run one thread after another. The FMUs are loaded as a tool
//! loads them (`dlopen` of the exported binaries, `e2e::host`).

use std::sync::{Barrier, Mutex};

use e2e::host::{Fmu, Vr, unpacked};

const THREADS: usize = 8;
const STEPS: usize = 3000;
const MEET: usize = 100;
const H: f64 = 1e-3;

/// One FMU at a time: the point is 8 threads on one binary, not 32 on the machine.
static SERIAL: Mutex<()> = Mutex::new(());

/// Instance `i`'s run: its parameters (set before initialization), its inputs at step `k`, and
/// the outputs read after every step.
struct Plan {
    parameters: Vec<(Vr, f64)>,
    inputs: Vec<Vr>,
    input: fn(f64, f64) -> Vec<f64>,
    outputs: Vec<Vr>,
}

fn plan(fmu: &Fmu, i: usize) -> Plan {
    let amplitude = 1.0 + i as f64;
    let vr = |name: &str| fmu.vr(name).unwrap();
    let outputs = ["F", "x", "xsp", "Pi", "Po", "F_contact", "u", "r"]
        .iter()
        .filter(|n| fmu.has(n) && !(fmu.has("y") && **n == "r"))
        .map(|n| vr(n))
        .collect();
    if fmu.has("V") {
        // A bias and a 2 Hz sine, both scaled: up to 0.56 V, inside the valve's range.
        let input = |a: f64, t: f64| vec![0.02 * a + 0.05 * a * (4.0 * std::f64::consts::PI * t).sin()];
        Plan { parameters: vec![], inputs: vec![vr("V")], input, outputs }
    } else if fmu.has("y") {
        // A reference step and a measured force that moves: the controller saturates for some.
        let input = |a: f64, t: f64| vec![100.0 * a, 50.0 * a * (10.0 * t).sin()];
        Plan { parameters: vec![], inputs: vec![vr("r"), vr("y")], input, outputs }
    } else {
        // The reference source has no inputs: its parameters differ per instance.
        let parameters = vec![
            (vr("step_height"), 100.0 * amplitude),
            (vr("sine_amplitude"), 10.0 * amplitude),
            (vr("sine_frequency"), 1.0 + 0.5 * i as f64),
            (vr("ramp_slope"), amplitude),
            (vr("ramp_end"), 2.0),
        ];
        Plan { parameters, inputs: vec![], input: |_, _| vec![], outputs }
    }
}

/// Runs instance `i` and returns every output after every step; waits at `barrier` (if any)
/// before the first step and every [`MEET`] steps.
fn run(fmu: &Fmu, i: usize, barrier: Option<&Barrier>) -> Vec<f64> {
    let plan = plan(fmu, i);
    let amplitude = 1.0 + i as f64;
    let mut instance = fmu.instantiate(&format!("thread-{i}"), false).unwrap();
    let (vrs, values): (Vec<Vr>, Vec<f64>) = plan.parameters.iter().copied().unzip();
    instance.set(&vrs, &values).unwrap();
    instance.initialize(0.0, None).unwrap();
    let mut out = Vec::with_capacity(STEPS * plan.outputs.len());
    for k in 0..STEPS {
        if k % MEET == 0
            && let Some(b) = barrier
        {
            b.wait();
        }
        let t = k as f64 * H;
        if !plan.inputs.is_empty() {
            instance.set(&plan.inputs, &(plan.input)(amplitude, t)).unwrap();
        }
        instance.step(t, H).unwrap();
        out.extend(plan.outputs.iter().map(|&vr| instance.get(vr).unwrap()));
    }
    instance.terminate().unwrap();
    out
}

fn threads_equal_sequential(name: &str) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let fmu = Fmu::load(&unpacked(name)).unwrap();
    let started = std::time::Instant::now();
    let barrier = Barrier::new(THREADS);
    let together: Vec<Vec<f64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..THREADS)
            .map(|i| {
                s.spawn({
                    let (fmu, barrier) = (&fmu, &barrier);
                    move || run(fmu, i, Some(barrier))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a thread panicked")).collect()
    });
    let threaded = started.elapsed();
    let alone: Vec<Vec<f64>> = (0..THREADS).map(|i| run(&fmu, i, None)).collect();
    println!(
        "{name}: {THREADS} instances x {STEPS} steps: {:.2} s in {THREADS} threads, {:.2} s one after the other",
        threaded.as_secs_f64(),
        started.elapsed().as_secs_f64() - threaded.as_secs_f64()
    );
    for i in 0..THREADS {
        assert_eq!(together[i].len(), alone[i].len());
        if let Some(k) = (0..alone[i].len()).find(|&k| together[i][k].to_bits() != alone[i][k].to_bits()) {
            panic!(
                "{name}: instance {i}, value {k} (step {}): {} in {THREADS} threads, {} alone",
                k / (alone[i].len() / STEPS),
                together[i][k],
                alone[i][k]
            );
        }
        // Different inputs must give different runs, or the comparison proves nothing.
        if i > 0 {
            assert_ne!(alone[i], alone[0], "{name}: instances 0 and {i} ran alike");
        }
    }
}

#[test]
fn actuator_linear_in_8_threads_equals_sequential() {
    threads_equal_sequential("ActuatorLinear");
}

#[test]
fn actuator_nonlinear_in_8_threads_equals_sequential() {
    threads_equal_sequential("ActuatorNonlinear");
}

#[test]
fn qft_controller_in_8_threads_equals_sequential() {
    threads_equal_sequential("QftController");
}

#[test]
fn force_reference_in_8_threads_equals_sequential() {
    threads_equal_sequential("ForceReference");
}
