//! `cargo bench -p e2e --bench fmi_step`: the cost of `fmi2DoStep` at a 1 ms communication step,
//! called through the C ABI as a tool calls it (the exported FMUs unpacked, the binary opened
//! with `dlopen`, the functions looked up by name, instances made with the GUID from
//! `modelDescription.xml` and the resource location `file://<unpacked>/resources`).
//!
//! Prints a table: nanoseconds per `fmi2DoStep` for `ActuatorLinear` and `QftController`
//! (median of `RUNS` runs of `STEPS` steps; target under 200 ns each), a whole closed-loop
//! communication step for reference, and the nonlinear plant's cost per simulated second (open
//! loop at V = 0.5 V after its 20 s transient and during it, and in the closed loop with the
//! controller).
//!
//! Environment: `FMI_BENCH_STEPS` (default 500000) and `FMI_BENCH_RUNS` (default 7).

use std::time::Instant;

use e2e::host::{Fmu, Instance, OK, unpacked};

const H: f64 = 1e-3;
const TARGET_NS: f64 = 200.0;

fn env_number(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 { xs[n / 2] } else { 0.5 * (xs[n / 2 - 1] + xs[n / 2]) }
}

/// `steps` raw `fmi2DoStep` calls from `*t`, inputs held; returns the wall time in ns per call.
fn time_steps(instance: &mut Instance, t: &mut f64, steps: usize) -> f64 {
    let do_step = instance.fmu().api.do_step;
    let c = instance.component();
    let mut worst = OK;
    let started = Instant::now();
    for _ in 0..steps {
        // SAFETY: a live, initialised instance of this binary.
        let status = unsafe { do_step(c, *t, H, 1) };
        worst = worst.max(status);
        *t += H;
    }
    let ns = started.elapsed().as_nanos() as f64 / steps as f64;
    instance.check(worst, || format!("fmi2DoStep (one of {steps}, last at t = {t})")).unwrap();
    ns
}

/// Median, minimum and maximum ns per `fmi2DoStep` of `runs` runs of `steps` steps, after a
/// warm-up of `steps / 10` steps.
fn bench_do_step(instance: &mut Instance, runs: usize, steps: usize) -> (f64, f64, f64) {
    let mut t = 0.0;
    time_steps(instance, &mut t, (steps / 10).max(1000));
    let times: Vec<f64> = (0..runs).map(|_| time_steps(instance, &mut t, steps)).collect();
    let (min, max) = (times.iter().copied().fold(f64::INFINITY, f64::min), times.iter().copied().fold(0.0, f64::max));
    (median(times), min, max)
}

/// One communication step of the closed loop of the co-simulation tests: controller r, y = F;
/// read u; plant V = u; step both. Returns the plant force after the step, and the ns spent in
/// the plant's `fmi2DoStep` (`plant_ns`).
struct Loop<'a> {
    controller: Instance<'a>,
    plant: Instance<'a>,
    vr: [u32; 5],
    t: f64,
}

impl<'a> Loop<'a> {
    fn new(controller: &'a Fmu, plant: &'a Fmu) -> Loop<'a> {
        let mut c = controller.instantiate("controller", false).unwrap();
        let mut p = plant.instantiate("plant", false).unwrap();
        c.initialize(0.0, None).unwrap();
        p.initialize(0.0, None).unwrap();
        let vr = [controller.vr("r"), controller.vr("y"), controller.vr("u"), plant.vr("V"), plant.vr("F")]
            .map(Result::unwrap);
        Loop { controller: c, plant: p, vr, t: 0.0 }
    }

    /// Returns the ns spent in the plant's `fmi2DoStep`.
    fn step(&mut self, reference: f64) -> f64 {
        let [r, y, u, v, f] = self.vr;
        let force = self.plant.get(f).unwrap();
        self.controller.set(&[r, y], &[reference, force]).unwrap();
        let voltage = self.controller.get(u).unwrap();
        self.plant.set(&[v], &[voltage]).unwrap();
        self.controller.step(self.t, H).unwrap();
        let started = Instant::now();
        self.plant.step(self.t, H).unwrap();
        let plant_ns = started.elapsed().as_nanos() as f64;
        self.t += H;
        plant_ns
    }
}

fn verdict(ns: f64) -> &'static str {
    if ns < TARGET_NS { "met" } else { "NOT MET" }
}

fn main() {
    let steps = env_number("FMI_BENCH_STEPS", 500_000);
    let runs = env_number("FMI_BENCH_RUNS", 7).max(1);
    let load = |name: &str| Fmu::load(&unpacked(name)).unwrap();
    let (linear, nonlinear, controller) = (load("ActuatorLinear"), load("ActuatorNonlinear"), load("QftController"));

    println!();
    println!("fmi2DoStep through the C ABI, communication step {H} s: median of {runs} runs of {steps} steps");
    println!();
    println!("| FMU / what                                   | median ns | min ns  | max ns  | target   | verdict |");
    println!("|----------------------------------------------|-----------|---------|---------|----------|---------|");
    let row = |what: &str, (med, min, max): (f64, f64, f64), target: bool| {
        let (t, v) = if target { (format!("< {TARGET_NS} ns"), verdict(med)) } else { ("-".to_string(), "-") };
        println!("| {what:<44} | {med:>9.1} | {min:>7.1} | {max:>7.1} | {t:<8} | {v:<7} |");
    };

    let mut plant = linear.instantiate("bench-linear", false).unwrap();
    plant.initialize(0.0, None).unwrap();
    plant.set(&[linear.vr("V").unwrap()], &[0.5]).unwrap();
    let linear_ns = bench_do_step(&mut plant, runs, steps);
    row("ActuatorLinear fmi2DoStep (V = 0.5 V)", linear_ns, true);
    drop(plant);

    let mut qft = controller.instantiate("bench-controller", false).unwrap();
    qft.initialize(0.0, None).unwrap();
    qft.set(&[controller.vr("r").unwrap(), controller.vr("y").unwrap()], &[1000.0, 1000.0]).unwrap();
    let controller_ns = bench_do_step(&mut qft, runs, steps);
    row("QftController fmi2DoStep (r = y = 1000 N)", controller_ns, true);
    drop(qft);

    // A whole communication step of the linear loop (5 get/set calls and two doSteps).
    let loop_steps = (steps / 5).max(1000);
    let loop_ns: Vec<f64> = (0..runs)
        .map(|_| {
            let mut l = Loop::new(&controller, &linear);
            let started = Instant::now();
            for _ in 0..loop_steps {
                l.step(1000.0);
            }
            started.elapsed().as_nanos() as f64 / loop_steps as f64
        })
        .collect();
    let (lmin, lmax) =
        (loop_ns.iter().copied().fold(f64::INFINITY, f64::min), loop_ns.iter().copied().fold(0.0, f64::max));
    row("closed loop, linear: one communication step", (median(loop_ns), lmin, lmax), false);

    // The nonlinear plant: cost per simulated second.
    // Open loop the actuator integrates: at 0.5 V the force rises for about 15 s, until the
    // chamber pressures reach their limits (36.6 kN); TRANSIENT s covers that.
    const TRANSIENT: usize = 20;
    let seconds = 5usize;
    let (f, x) = (nonlinear.vr("F").unwrap(), nonlinear.vr("x").unwrap());
    let at_half_a_volt = || {
        let mut p = nonlinear.instantiate("bench-nonlinear", false).unwrap();
        p.initialize(0.0, None).unwrap();
        p.set(&[nonlinear.vr("V").unwrap()], &[0.5]).unwrap();
        p
    };
    let mut open_end = (0.0, 0.0, 0.0);
    let open: Vec<f64> = (0..runs)
        .map(|_| {
            let mut p = at_half_a_volt();
            let mut t = 0.0;
            time_steps(&mut p, &mut t, TRANSIENT * 1000); // the transient, not timed
            let after_transient = p.get(f).unwrap();
            let ns = time_steps(&mut p, &mut t, seconds * 1000) * 1000.0;
            open_end = (after_transient, p.get(f).unwrap(), p.get(x).unwrap());
            ns
        })
        .collect();
    let transient: Vec<f64> = (0..runs)
        .map(|_| {
            let mut p = at_half_a_volt();
            let mut t = 0.0;
            time_steps(&mut p, &mut t, TRANSIENT * 1000) * 1000.0
        })
        .collect();
    let mut closed_end = 0.0;
    let closed: Vec<(f64, f64)> = (0..runs)
        .map(|_| {
            let mut l = Loop::new(&controller, &nonlinear);
            let mut plant_ns = 0.0;
            let started = Instant::now();
            for _ in 0..3000 {
                plant_ns += l.step(1000.0);
            }
            let elapsed = started.elapsed().as_nanos() as f64;
            closed_end = l.plant.get(f).unwrap();
            (elapsed / 3.0, plant_ns / 3.0)
        })
        .collect();
    let ms = |ns: f64| ns / 1e6;
    println!();
    println!("ActuatorNonlinear, 1 ms communication steps: cost per simulated second (median of {runs} runs)");
    println!();
    println!("| case                                                      | ms per simulated s | us per doStep |");
    println!("|-----------------------------------------------------------|--------------------|---------------|");
    let nl_row = |case: String, ns: f64| println!("| {case:<57} | {:>18.3} | {:>13.3} |", ms(ns), ns / 1e6);
    nl_row(format!("open loop, V = 0.5 V held, after the {TRANSIENT} s transient ({seconds} s)"), median(open));
    nl_row(format!("open loop, V = 0.5 V from rest: the first {TRANSIENT} s"), median(transient));
    let closed_total = median(closed.iter().map(|c| c.0).collect());
    let closed_plant = median(closed.iter().map(|c| c.1).collect());
    nl_row("closed loop with QftController, 1000 N step, 3 s: total".into(), closed_total);
    nl_row("  of which the plant's fmi2DoStep".into(), closed_plant);
    println!(
        "(open loop: F = {:.1} N after the transient, {:.1} N and x = {:.3e} m after {} s; closed loop: F = {:.1} N at 3 s)",
        open_end.0,
        open_end.1,
        open_end.2,
        seconds + TRANSIENT,
        closed_end
    );
    println!();
    let met = linear_ns.0 < TARGET_NS && controller_ns.0 < TARGET_NS;
    println!(
        "target < {TARGET_NS} ns per fmi2DoStep: ActuatorLinear {:.1} ns {}, QftController {:.1} ns {} => {}",
        linear_ns.0,
        verdict(linear_ns.0),
        controller_ns.0,
        verdict(controller_ns.0),
        if met { "met" } else { "NOT MET" }
    );
}
