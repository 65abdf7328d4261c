//! `qft campaign`: a robustness campaign through the FMUs, as a user's co-simulation test runs it.
//!
//! The plan is `--samples` plants drawn from the uncertainty box by Latin hypercube sampling
//! (each parameter's range cut into `N` equal strata, one sample in each, strata paired at
//! random across parameters), plus the box's 2^10 vertices unless `--no-vertices`. Each sample
//! is one closed-loop step response co-simulated through the exported `QftController.fmu` and
//! `ActuatorLinear.fmu` (or `ActuatorNonlinear.fmu` with `--nonlinear`), loaded with
//! [`exporter::host`] exactly as any FMI importer loads them, on every core.
//!
//! The loop of one sample: instantiate both FMUs, set the plant's ten parameters, initialise
//! (start 0, stop `--t-end`); then at each communication point `t_k = k dt`, read the plant's
//! `F`, set the controller's `r` (the step, from t = 0) and `y = F`, read `u` (direct
//! feedthrough: it follows the inputs at once), set the plant's `V = u`, and step the
//! controller, then the plant, from `t_k` to `t_k + dt`. The figures of each response are
//! [`models::step_info::StepInfo`]'s.
//!
//! Written into `--out` (default `campaign/`):
//! - `fmus/`: the FMUs the campaign ran;
//! - `campaign.json`: the settings;
//! - `plan.csv`: `sample,kind,ke,...,tau` (kind `lhs` or `vertex`), SI units;
//! - `campaign.csv`: the plan with `overshoot_pct,rise_time_s,settling_time_s,steady_state_error_N`;
//! - `campaign.html`: the figures' statistics, histograms and worst samples.
//!
//! With `--plan-only` it stops after `plan.csv`, for running the plan elsewhere:
//! `exporter/python/qft_campaign_dask.py DIR` runs the same plan on a Dask cluster with fmpy and
//! writes a CSV with the same columns and values (Python spells some numbers differently:
//! `3e-05` for `3e-5`, `nan` for `NaN`).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use models::plant::{Param, Plant, UncertaintyBox, latin_hypercube, vertices};
use models::step_info::StepInfo;
use rayon::prelude::*;

use crate::fmu::{ExportError, export_fmus, write_atomic, write_error};
use crate::inputs::{InputError, StepArgs, actuator, design};
use crate::svg::{Plot, Series, Style};
use exporter::host::{Fmu, HostError, Vr, unpack};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Plant file (TOML) whose uncertainty box is sampled; default: the paper's actuator.
    #[arg(long, value_name = "FILE.toml")]
    plant: Option<PathBuf>,
    /// `paper` (the paper's K and F) or a design JSON file: the controller FMU's design.
    #[arg(long, value_name = "paper|FILE.json", default_value = "paper")]
    design: String,
    /// Latin hypercube samples (the 2^10 vertices come on top).
    #[arg(long, value_name = "N", default_value_t = 1000)]
    samples: usize,
    /// Seed of the Latin hypercube: the same seed gives the same plan.
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Leave out the 2^10 vertices of the box.
    #[arg(long)]
    no_vertices: bool,
    /// Co-simulate ActuatorNonlinear.fmu instead of ActuatorLinear.fmu.
    #[arg(long)]
    nonlinear: bool,
    #[command(flatten)]
    step: StepArgs,
    /// Worker threads; default: one per core.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Write the FMUs, campaign.json and plan.csv only; simulate nothing.
    #[arg(long)]
    plan_only: bool,
    /// Output folder, created if missing.
    #[arg(long, value_name = "DIR", default_value = "campaign")]
    out: PathBuf,
}

/// A failure of `qft campaign`.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Export(#[from] ExportError),
    /// The exported FMUs could not be loaded.
    #[error(transparent)]
    Host(#[from] HostError),
}

/// How a sample was drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    Lhs,
    Vertex,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Lhs => "lhs",
            Kind::Vertex => "vertex",
        }
    }
}

/// One plant of the plan and how it was drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub kind: Kind,
    pub plant: Plant,
}

/// The plan: `n` Latin hypercube samples of the box from `seed`, then the box's vertices if
/// `with_vertices`.
fn draw_plan(actuator: &UncertaintyBox, n: usize, seed: u64, with_vertices: bool) -> Vec<Sample> {
    let lhs = latin_hypercube(actuator, n, seed).into_iter().map(|plant| Sample { kind: Kind::Lhs, plant });
    let corners = if with_vertices { vertices(actuator) } else { Vec::new() };
    lhs.chain(corners.into_iter().map(|plant| Sample { kind: Kind::Vertex, plant })).collect()
}

/// The settings of a run, as `campaign.json` records them.
#[derive(Debug, Clone, serde::Serialize)]
struct Settings {
    plant_fmu: &'static str,
    #[serde(flatten)]
    step: StepArgs,
    samples: usize,
    seed: u64,
    vertices: bool,
    design: String,
    plant: String,
}

/// The most worker threads `--threads` may ask for.
const MAX_THREADS: usize = 1024;

/// Refuses flag values that cannot give a meaningful run, naming the flag.
fn check(args: &Args) -> Result<(), InputError> {
    let flag = |flag, value: String, allowed| Err(InputError::Flag { flag, value, allowed });
    args.step.check()?;
    if args.step.amplitude == 0.0 {
        return flag("amplitude", "0".into(), "give a non-zero step in N: the figures are relative to it");
    }
    if args.samples > 10_000_000 {
        return flag("samples", args.samples.to_string(), "give at most 10 million samples");
    }
    if args.samples == 0 && args.no_vertices {
        return flag("samples", "0".into(), "with --no-vertices the plan needs at least one sample");
    }
    if let Some(n) = args.threads.filter(|n| !(1..=MAX_THREADS).contains(n)) {
        return flag("threads", n.to_string(), "give 1 to 1024 threads, or leave it out for one per core");
    }
    if args.step.steps() == 0 {
        return flag("t-end", args.step.t_end.to_string(), "give an end time of at least one --dt step");
    }
    Ok(())
}

/// The value references a run uses.
struct Wiring {
    r: Vr,
    y: Vr,
    u: Vr,
    v: Vr,
    f: Vr,
    parameters: [Vr; 10],
}

impl Wiring {
    fn of(controller: &Fmu, plant: &Fmu) -> Result<Wiring, HostError> {
        let mut parameters = [0; 10];
        for (vr, p) in parameters.iter_mut().zip(Param::ALL) {
            *vr = plant.vr(p.name())?;
        }
        Ok(Wiring {
            r: controller.vr("r")?,
            y: controller.vr("y")?,
            u: controller.vr("u")?,
            v: plant.vr("V")?,
            f: plant.vr("F")?,
            parameters,
        })
    }
}

/// The plant force at `t_k = k dt`, `k = 0..=n`, of one sample's closed loop (module docs).
fn simulate(
    controller: &Fmu,
    plant: &Fmu,
    wiring: &Wiring,
    sample: &Sample,
    s: &Settings,
) -> Result<Vec<f64>, HostError> {
    let mut k_fmu = controller.instantiate("controller", false)?;
    let mut g_fmu = plant.instantiate("plant", false)?;
    g_fmu.set(&wiring.parameters, &sample.plant.0)?;
    // The run ends at n dt, the last communication point (t_end rounded to whole steps).
    let n = s.step.steps();
    let stop = n as f64 * s.step.dt;
    k_fmu.initialize(0.0, Some(stop))?;
    g_fmu.initialize(0.0, Some(stop))?;
    let mut force = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let y = g_fmu.get(wiring.f)?;
        force.push(y);
        if k == n {
            break;
        }
        let t = k as f64 * s.step.dt;
        k_fmu.set(&[wiring.r, wiring.y], &[s.step.amplitude, y])?;
        let u = k_fmu.get(wiring.u)?;
        g_fmu.set(&[wiring.v], &[u])?;
        k_fmu.step(t, s.step.dt)?;
        g_fmu.step(t, s.step.dt)?;
    }
    k_fmu.terminate()?;
    g_fmu.terminate()?;
    Ok(force)
}

/// The figures of one sample; `None` when its run failed.
type Outcome = Option<StepInfo>;

/// The runs that failed: how many, and the first (lowest sample number) with its error. Only the
/// first error is kept: a systematic failure would otherwise hold one log per run.
#[derive(Default)]
struct Failures {
    count: usize,
    first: Option<(usize, HostError)>,
}

impl Failures {
    fn add(&mut self, i: usize, e: HostError) {
        self.count += 1;
        if self.first.as_ref().is_none_or(|(j, _)| i < *j) {
            self.first = Some((i, e));
        }
    }
}

/// A folder of this process's own, made afresh (mode 0700, never one that exists), removed when
/// dropped: the FMUs unpacked for the run.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> Result<Scratch, CampaignError> {
        use std::os::unix::fs::DirBuilderExt;
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!("qft-campaign-{}-{nanos:x}", std::process::id()));
        std::fs::DirBuilder::new().mode(0o700).create(&dir).map_err(write_error(&dir))?;
        Ok(Scratch(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs every sample of `plan` through the FMUs in `fmus`, on the current rayon pool.
fn run_plan(plan: &[Sample], fmus: &Path, s: &Settings) -> Result<(Vec<Outcome>, Failures), CampaignError> {
    let scratch = Scratch::new()?;
    let load = |name: &str| -> Result<Fmu, HostError> {
        Fmu::load(&unpack(&fmus.join(format!("{name}.fmu")), &scratch.0.join(name))?)
    };
    let (controller, plant) = (load("QftController")?, load(s.plant_fmu)?);
    let wiring = Wiring::of(&controller, &plant)?;
    let times: Vec<f64> = (0..=s.step.steps()).map(|k| k as f64 * s.step.dt).collect();
    let bar = ProgressBar::new(plan.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} samples, {per_sec}, {eta} left").expect("a valid template"),
    );
    let failures = std::sync::Mutex::new(Failures::default());
    let outcomes = plan
        .par_iter()
        .enumerate()
        .progress_with(bar)
        .map(|(i, sample)| match simulate(&controller, &plant, &wiring, sample, s) {
            Ok(force) => Some(StepInfo::of(&times, &force, s.step.amplitude)),
            Err(e) => {
                failures.lock().unwrap_or_else(|p| p.into_inner()).add(i, e);
                None
            }
        })
        .collect();
    Ok((outcomes, failures.into_inner().unwrap_or_else(|p| p.into_inner())))
}

const HEADER: &str = "sample,kind,ke,Ks,Kp,C,d,ma,Ai,Ao,ksp,tau";
const FIGURES: &str = "overshoot_pct,rise_time_s,settling_time_s,steady_state_error_N";

/// `plan.csv` (no `outcomes`) or `campaign.csv` into `w`, a row at a time: `sample,kind,<ten
/// values>[,<four figures>]`, numbers in shortest round-trip form.
fn write_csv(w: &mut dyn std::io::Write, plan: &[Sample], outcomes: Option<&[Outcome]>) -> std::io::Result<()> {
    match outcomes {
        Some(_) => writeln!(w, "{HEADER},{FIGURES}")?,
        None => writeln!(w, "{HEADER}")?,
    }
    for (i, sample) in plan.iter().enumerate() {
        write!(w, "{i},{}", sample.kind.name())?;
        for v in &sample.plant.0 {
            write!(w, ",{v:?}")?;
        }
        if let Some(outcomes) = outcomes {
            for x in figures(&outcomes[i]) {
                write!(w, ",{x:?}")?;
            }
        }
        writeln!(w)?;
    }
    Ok(())
}

/// `[overshoot %, rise s, settling s, steady-state error N]`, NaN for a failed run.
fn figures(outcome: &Outcome) -> [f64; 4] {
    match outcome {
        Some(i) => [i.overshoot_pct, i.rise_time, i.settling_time, i.steady_state_error],
        None => [f64::NAN; 4],
    }
}

/// Writes `dir/name` atomically ([`write_atomic`]) and says so.
fn write_file(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), ExportError> {
    let path = dir.join(name);
    write_atomic(&path, write)?;
    println!("wrote {}", path.display());
    Ok(())
}

pub fn run(args: &Args) -> Result<ExitCode, CampaignError> {
    check(args)?;
    let (design, actuator) = (design(&args.design)?, actuator(args.plant.as_deref())?);
    let s = Settings {
        plant_fmu: if args.nonlinear { "ActuatorNonlinear" } else { "ActuatorLinear" },
        step: args.step,
        samples: args.samples,
        seed: args.seed,
        vertices: !args.no_vertices,
        design: args.design.clone(),
        plant: args.plant.as_ref().map_or("paper".into(), |p| p.display().to_string()),
    };
    let plan = draw_plan(&actuator, args.samples, args.seed, s.vertices);
    // Built before anything is written, so a pool the system refuses leaves no files behind.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.unwrap_or(0)).build().map_err(|_| {
        InputError::Flag {
            flag: "threads",
            value: args.threads.map_or("(one per core)".into(), |n| n.to_string()),
            allowed: "the system refused to start that many threads; give fewer",
        }
    })?;
    let fmus = args.out.join("fmus");
    export_fmus(&design, &actuator, &fmus)?;
    // The results of an earlier campaign in this folder would not match the new plan.
    for stale in ["campaign.csv", "campaign.html"] {
        let path = args.out.join(stale);
        if path.exists() {
            std::fs::remove_file(&path).map_err(write_error(&path))?;
        }
    }
    let json = serde_json::to_string_pretty(&s).expect("plain settings serialise");
    write_file(&args.out, "campaign.json", |w| w.write_all(json.as_bytes()))?;
    write_file(&args.out, "plan.csv", |w| write_csv(w, &plan, None))?;
    if args.plan_only {
        return Ok(ExitCode::SUCCESS);
    }
    let start = Instant::now();
    let (outcomes, failures) = pool.install(|| run_plan(&plan, &fmus, &s))?;
    let seconds = start.elapsed().as_secs_f64();
    write_file(&args.out, "campaign.csv", |w| write_csv(w, &plan, Some(&outcomes)))?;
    let html = campaign_html(&plan, &outcomes, &s, seconds);
    write_file(&args.out, "campaign.html", |w| w.write_all(html.as_bytes()))?;
    print!("{}", summary(&plan, &outcomes, seconds));
    if let Some((i, e)) = &failures.first {
        eprintln!(
            "qft: {} of {} runs failed (figures NaN in the CSV); the first, sample {i}: {e}",
            failures.count,
            plan.len()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// min, median and max of the finite values, and how many are not finite.
fn statistics(values: &[f64]) -> Option<(f64, f64, f64, usize)> {
    let mut finite: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    finite.sort_by(f64::total_cmp);
    let (first, last) = (*finite.first()?, *finite.last()?);
    let n = finite.len();
    let median = if n % 2 == 1 { finite[n / 2] } else { 0.5 * (finite[n / 2 - 1] + finite[n / 2]) };
    Some((first, median, last, values.len() - n))
}

/// The figures' names with units, in [`figures`] order.
const FIGURE_NAMES: [&str; 4] = ["overshoot (%)", "rise time (s)", "settling time (2%, s)", "steady-state error (N)"];

fn columns(outcomes: &[Outcome]) -> [Vec<f64>; 4] {
    std::array::from_fn(|j| outcomes.iter().map(|o| figures(o)[j]).collect())
}

fn summary(plan: &[Sample], outcomes: &[Outcome], seconds: f64) -> String {
    let mut s = format!(
        "{} closed-loop runs in {seconds:.2} s ({:.0} runs/s)\n{:<24} {:>12} {:>12} {:>12} {:>8}\n",
        plan.len(),
        plan.len() as f64 / seconds,
        "figure",
        "min",
        "median",
        "max",
        "not set"
    );
    for (name, column) in FIGURE_NAMES.iter().zip(columns(outcomes)) {
        match statistics(&column) {
            Some((lo, mid, hi, bad)) => {
                let _ = writeln!(s, "{name:<24} {lo:>12.5} {mid:>12.5} {hi:>12.5} {bad:>8}");
            }
            None => {
                let _ = writeln!(s, "{name:<24} {:>12} {:>12} {:>12} {:>8}", "-", "-", "-", column.len());
            }
        }
    }
    s
}

/// A histogram of the finite values of each kind of sample, 30 bins over their range.
fn histogram(name: &str, plan: &[Sample], column: &[f64]) -> String {
    const BINS: usize = 30;
    let Some((lo, _, hi, _)) = statistics(column) else {
        return format!("<p>{name}: no run gave a value.</p>\n");
    };
    let width = if hi > lo { (hi - lo) / BINS as f64 } else { lo.abs().max(1e-9) / BINS as f64 };
    let count = |kind: Kind| {
        let mut counts = [0usize; BINS];
        for (sample, x) in plan.iter().zip(column) {
            if sample.kind == kind && x.is_finite() {
                counts[(((x - lo) / width) as usize).min(BINS - 1)] += 1;
            }
        }
        counts
    };
    let bars = |counts: &[usize; BINS]| -> Vec<Vec<(f64, f64)>> {
        (0..BINS)
            .filter(|&b| counts[b] > 0)
            .map(|b| {
                let (x0, x1, y) = (lo + b as f64 * width, lo + (b + 1) as f64 * width, counts[b] as f64);
                vec![(x0, 0.0), (x0, y), (x1, y), (x1, 0.0)]
            })
            .collect()
    };
    let (lhs, vertex) = (count(Kind::Lhs), count(Kind::Vertex));
    let top = lhs.iter().chain(&vertex).copied().max().unwrap_or(1).max(1) as f64;
    let mut series = vec![Series::many("Latin hypercube", "#1f5fbf", Style::Polygon, bars(&lhs))];
    if vertex.iter().any(|&c| c > 0) {
        series.push(Series::many("vertices", "#c0392b", Style::Polygon, bars(&vertex)));
    }
    Plot {
        title: format!("Distribution of the {name}"),
        x_label: name.into(),
        y_label: "samples".into(),
        x_log: false,
        x_range: (lo - width, lo + (BINS + 1) as f64 * width),
        y_range: (0.0, 1.1 * top),
        series,
        labels: vec![],
    }
    .to_svg()
}

/// The samples with the largest overshoot, worst first.
fn worst(plan: &[Sample], outcomes: &[Outcome], n: usize) -> Vec<usize> {
    let overshoot = |i: usize| figures(&outcomes[i])[0];
    let mut order: Vec<usize> = (0..plan.len()).filter(|&i| overshoot(i).is_finite()).collect();
    order.sort_by(|&a, &b| overshoot(b).total_cmp(&overshoot(a)));
    order.truncate(n);
    order
}

fn campaign_html(plan: &[Sample], outcomes: &[Outcome], s: &Settings, seconds: f64) -> String {
    let mut body = format!(
        "<h1>Robustness campaign: {} closed-loop step responses</h1>\n<p>QftController.fmu and {}.fmu, a {} N \
         step, {} s at a {} s communication step; plant box: {}; design: {}; {} Latin hypercube samples (seed \
         {}){}. {seconds:.2} s in all.</p>\n",
        plan.len(),
        s.plant_fmu,
        s.step.amplitude,
        s.step.t_end,
        s.step.dt,
        if s.plant == "paper" { "the paper's actuator".into() } else { crate::fmudoc::escape(&s.plant) },
        if s.design == "paper" { "the paper's K and F".into() } else { crate::fmudoc::escape(&s.design) },
        s.samples,
        s.seed,
        if s.vertices { " and the 1024 vertices of the box" } else { "" },
    );
    body += "<section id=\"statistics\"><h2>Statistics</h2>\n<table><tr><th>figure</th><th>min</th><th>median</th>\
             <th>max</th><th>not set</th></tr>\n";
    let columns = columns(outcomes);
    for (name, column) in FIGURE_NAMES.iter().zip(&columns) {
        let _ = match statistics(column) {
            Some((lo, mid, hi, bad)) => writeln!(
                body,
                "<tr><td>{name}</td><td>{lo:.5}</td><td>{mid:.5}</td><td>{hi:.5}</td><td>{bad}</td></tr>"
            ),
            None => writeln!(body, "<tr><td>{name}</td><td>-</td><td>-</td><td>-</td><td>{}</td></tr>", column.len()),
        };
    }
    body += "</table>\n<p>Not set: rise time when the force never reached 90% of the step, settling time when it \
             was still outside the 2% band at the end, every figure when the run failed.</p></section>\n";
    body += "<section id=\"histograms\"><h2>Histograms</h2>\n";
    for (name, column) in FIGURE_NAMES.iter().zip(&columns) {
        body += &histogram(name, plan, column);
    }
    body += "</section>\n<section id=\"worst\"><h2>Largest overshoot</h2>\n<table><tr><th>sample</th><th>kind</th>";
    for p in Param::ALL {
        let _ = write!(body, "<th>{}</th>", p.name());
    }
    body += "<th>overshoot (%)</th><th>settling (s)</th></tr>\n";
    for i in worst(plan, outcomes, 10) {
        let f = figures(&outcomes[i]);
        let values: String = plan[i].plant.0.iter().map(|v| format!("<td>{v:.4e}</td>")).collect();
        let _ = writeln!(
            body,
            "<tr><td>{i}</td><td>{}</td>{values}<td>{:.3}</td><td>{:.4}</td></tr>",
            plan[i].kind.name(),
            f[0],
            f[2]
        );
    }
    body += "</table></section>\n";
    crate::report::page("Robustness campaign", &body)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_ignore_values_that_are_not_set() {
        assert_eq!(statistics(&[3.0, f64::NAN, 1.0, 2.0]), Some((1.0, 2.0, 3.0, 1)));
        assert_eq!(statistics(&[4.0, 1.0]), Some((1.0, 2.5, 4.0, 0)));
        assert_eq!(statistics(&[f64::NAN]), None);
    }
}
