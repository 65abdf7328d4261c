//! `qft design`: the QFT design engine from the command line. Writes the design JSON only when
//! the design has passed the engine's own robust analysis; an infeasible spec ends with exit
//! status 1 and a message naming the frequency and the bound.

use super::Exit;
use std::io::Write as _;
use std::path::PathBuf;

use std::sync::LazyLock;

use clap::builder::PossibleValue;
use models::lti::tf::Tf;
use models::plant::UncertaintyBox;
use models::qft::QftDesignError;
use models::qft::engine::{self, BUDGET, Choice, Options, Outcome, TIME_LIMIT};
use models::qft::specs::{Specs, Weighted, WeightedSpec};
use models::qft::structures::LIBRARY;

use super::CommandError;
use super::inputs::{InputError, PlantArgs, design, thread_pool};
use crate::write::output::write_atomic;

/// `--structure`: `auto` or a structure of the library, by name.
#[derive(Debug, Clone, Copy)]
pub struct StructureArg(pub Choice);

/// `auto`, then the library in its order.
static STRUCTURE_ARGS: LazyLock<Vec<StructureArg>> = LazyLock::new(|| {
    std::iter::once(StructureArg(Choice::Auto)).chain(LIBRARY.iter().map(|s| StructureArg(Choice::One(s)))).collect()
});

impl StructureArg {
    /// `auto` and the library's names, in order.
    pub fn names() -> Vec<&'static str> {
        std::iter::once("auto").chain(LIBRARY.iter().map(|s| s.name)).collect()
    }

    /// The choice named `name` (`auto` or a structure of the library).
    pub fn named(name: &str) -> Option<StructureArg> {
        <StructureArg as clap::ValueEnum>::from_str(name, false).ok()
    }
}

impl clap::ValueEnum for StructureArg {
    fn value_variants<'a>() -> &'a [Self] {
        STRUCTURE_ARGS.as_slice()
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(match self.0 {
            Choice::Auto => PossibleValue::new("auto").help("every structure below in turn, simplest first"),
            Choice::One(s) => PossibleValue::new(s.name).help(s.summary),
        })
    }
}

/// The options of the design engine, shared by `qft design` and `qft all`.
#[derive(clap::Args, Debug)]
pub struct DesignArgs {
    /// Plant file (TOML, one table per parameter); default: the paper's actuator (Table 1).
    #[arg(long, value_name = "FILE.toml")]
    pub plant: Option<PathBuf>,
    /// Grid points per parameter, all ten varied (3 = the paper's 3^10 plants), 2 to 4.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub grid: usize,
    /// Specs to design for: `paper` or a design JSON file whose `specs` are used.
    #[arg(long, value_name = "paper|FILE.json", default_value = "paper")]
    pub specs: String,
    /// Robust stability bound on |L/(1+L)|, replacing the specs' M.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub m: Option<f64>,
    /// Sensitivity peak: |1/(1+L)| <= MS for every plant at every dense frequency (0.01..1000
    /// rad/s), replacing the specs' sensitivity spec.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub ms: Option<f64>,
    /// Controller structure, from the library.
    #[arg(long, value_enum, default_value = "auto")]
    pub structure: StructureArg,
    /// Work budget of the search: shapes scored over every structure and restart. Counted in
    /// work, not seconds, so that one command gives one design on every machine.
    #[arg(long, value_name = "EVALUATIONS", default_value_t = BUDGET as i64, allow_negative_numbers = true)]
    pub budget: i64,
    /// Seconds the design may take at most: an outer cap, past which the design depends on the
    /// machine's speed.
    #[arg(long, value_name = "SECONDS", default_value_t = TIME_LIMIT, allow_negative_numbers = true)]
    pub time_limit: f64,
    /// Seed of the search: the same seed gives the same design, bit for bit.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Worker threads; default: one per core. The design does not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Prefilter order (raised automatically if no fit of that order exists).
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub order: usize,
}

/// What the engine runs on, from [`DesignArgs`].
pub struct Prepared {
    pub uncertainty: UncertaintyBox,
    pub specs: Specs,
    pub options: Options,
    pool: rayon::ThreadPool,
}

impl Prepared {
    /// Runs the design engine on the threads asked for.
    pub fn design(&self) -> Result<Outcome, QftDesignError> {
        self.pool.install(|| engine::design(&self.uncertainty, &self.specs, &self.options))
    }
}

impl DesignArgs {
    /// Checks the flags and reads the plant and the specs.
    pub fn prepare(&self) -> Result<Prepared, CommandError> {
        if !(2..=4).contains(&self.grid) {
            return Err(flag("grid", self.grid, "give 2 to 4 points per parameter (3 is the paper's 3^10 grid)"));
        }
        if !(1..=8).contains(&self.order) {
            return Err(flag("order", self.order, "give a prefilter order from 1 to 8"));
        }
        if self.budget < 2000 {
            return Err(flag("budget", self.budget, "give at least 2000 score evaluations (default 900000)"));
        }
        if !(self.time_limit > 0.0 && self.time_limit.is_finite()) {
            return Err(flag("time-limit", self.time_limit, "give a finite number of seconds greater than 0"));
        }
        let pool = thread_pool(self.threads)?;
        let plant = PlantArgs { plant: self.plant.clone(), vary: String::new(), points: self.grid };
        let uncertainty = plant.uncertainty()?;
        let mut specs = design(&self.specs)?.specs;
        if let Some(m) = self.m {
            if !(m.is_finite() && m > 0.0) {
                return Err(flag("m", m, "give a finite bound on |L/(1+L)| greater than 0 (the paper uses 1.4)"));
            }
            specs.m = m;
        }
        if let Some(ms) = self.ms {
            if !(ms.is_finite() && ms > 0.0) {
                return Err(flag("ms", ms, "give a finite bound on |1/(1+L)| greater than 0 (2.0 is a 6 dB margin)"));
            }
            specs = specs.with(WeightedSpec::peak(Weighted::Sensitivity, ms));
        }
        let options = Options {
            points: self.grid,
            structure: self.structure.0,
            seed: self.seed,
            budget: self.budget as usize,
            time_limit: self.time_limit,
            prefilter_order: self.order,
            ..Options::default()
        };
        Ok(Prepared { uncertainty, specs, options, pool })
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub design: DesignArgs,
    /// Where to write the design JSON.
    #[arg(long, value_name = "FILE.json", default_value = "design.json")]
    out: PathBuf,
    /// Print the summary as one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

fn flag(flag: &'static str, value: impl ToString, allowed: &'static str) -> CommandError {
    InputError::Flag { flag, value: value.to_string(), allowed }.into()
}

pub fn run(args: &Args) -> Result<Exit, CommandError> {
    let prepared = args.design.prepare()?;
    let outcome = match prepared.design() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("qft: design failed: {e}");
            if args.json {
                println!("{}", serde_json::to_string_pretty(&failure_json(&e)).expect("failure serialises"));
            }
            return Ok(Exit::Failed);
        }
    };
    // Written atomically: an interrupted run never leaves half a design.
    write_atomic(&args.out, |w| writeln!(w, "{}", outcome.design.to_json()))?;
    if args.json {
        let mut summary = summary_json(&outcome);
        summary["out"] = args.out.display().to_string().into();
        println!("{}", serde_json::to_string_pretty(&summary).expect("summary serialises"));
    } else {
        print!("{}", summary(&outcome, &args.out));
    }
    Ok(Exit::Success)
}

/// `c0 s^n + ... + cn`, readable.
fn poly_text(c: &[f64]) -> String {
    let n = c.len() - 1;
    let terms: Vec<String> = c
        .iter()
        .enumerate()
        .map(|(i, x)| match n - i {
            0 => format!("{x:.6e}"),
            1 => format!("{x:.6e} s"),
            p => format!("{x:.6e} s^{p}"),
        })
        .collect();
    terms.join(" + ")
}

fn tf_text(name: &str, t: &Tf) -> String {
    format!("{name}(s) = ({}) / ({})\n", poly_text(t.num.coeffs()), poly_text(t.den.coeffs()))
}

fn roots_text(t: &Tf) -> String {
    let fmt = |r: Vec<num_complex::Complex64>| {
        r.iter()
            .map(|z| if z.im.abs() < 1e-9 { format!("{:.4}", z.re) } else { format!("{:.4}{:+.4}j", z.re, z.im) })
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!("  zeros [{}], poles [{}]\n", fmt(t.zeros().unwrap_or_default()), fmt(t.poles().unwrap_or_default()))
}

fn verdict(ok: bool) -> &'static str {
    if ok { "met" } else { "NOT MET" }
}

/// The readable summary.
fn summary(o: &Outcome, out: &std::path::Path) -> String {
    let a = &o.analysis;
    let mut s =
        format!("QFT design over {} plants, {} dense frequencies; written to {}\n\n", o.plants, a.dense, out.display());
    s += &format!(
        "controller structure {} (order {}): {}\n",
        o.structure.name,
        o.structure.order(),
        o.structure.summary
    );
    s += &format!("  structures tried: {}\n", tried_text(o));
    s += &format!("  loop gain k = {:.6e}\n", o.gain);
    for (factor, values) in o.structure.split(&o.values) {
        let names = factor.variables().iter().map(|v| v.name());
        let values: Vec<String> = names.zip(values).map(|(n, v)| format!("{n} = {v:.6}")).collect();
        if !values.is_empty() {
            s += &format!("  {}: {}\n", factor.name(), values.join(", "));
        }
    }
    s += &format!(
        "  cost of feedback (peak |K| above the nominal crossover) {:.4e} V/N; the paper's K: {:.4e} V/N\n",
        o.cost,
        engine::paper_cost(&o.design.specs)
    );
    s += &tf_text("  K", &o.design.controller);
    s += &roots_text(&o.design.controller);
    s += &format!(
        "prefilter (order {}, in a band of {:.0}% of the allowed tracking spread):\n",
        o.prefilter_order,
        100.0 * o.reserve
    );
    s += &tf_text("  F", &o.design.prefilter);
    s += &roots_text(&o.design.prefilter);
    let corrections: Vec<String> = o.corrections.iter().map(|(w, k)| format!("{w:.3} rad/s ({k:?})")).collect();
    s += &format!(
        "dense-grid corrections: {}; stability witnesses: {}\n",
        if corrections.is_empty() { "none".into() } else { corrections.join(", ") },
        o.witnesses.len()
    );
    s += &format!(
        "search: {} generations, {} of {} shapes scored; cost {:.2}x the paper-scaled reference {:.4e} V/N\n",
        o.generations,
        o.evaluations,
        o.budget,
        o.cost / o.reference_cost,
        o.reference_cost
    );
    if let Some(w) = o.feedback_up_to {
        s += &format!("{}\n", models::qft::specs::feedback_asked(w));
    }
    s += "\n";
    s += "  w rad/s |  spread  allowed     margin | |FT|max    |Bu|     margin | |FT|min    |Bl|     margin\n";
    s += "----------+-----------------------------+----------------------------+---------------------------\n";
    for i in 0..a.frequencies.len() {
        s += &format!(
            "{:>9} | {:>7.4}  {:>7.4}  {:>9.2e} | {:>7.3}  {:>7.3}  {:>9.2e} | {:>7.3}  {:>7.3}  {:>9.2e}\n",
            a.frequencies[i],
            a.spread_db[i],
            a.allowed_db[i],
            a.allowed_db[i] - a.spread_db[i],
            a.pf_max_db[i],
            a.upper_db[i],
            a.upper_db[i] - a.pf_max_db[i],
            a.pf_min_db[i],
            a.lower_db[i],
            a.pf_min_db[i] - a.lower_db[i],
        );
    }
    s += "  (dB; margin > 0 is met)\n\n";
    s += &format!("tracking spread <= allowed        {}\n", verdict(a.tracking_met));
    s += &format!("|FT| within [Bl, Bu]              {}\n", verdict(a.within_bounds));
    s += &format!(
        "|FT| within [Bl, Bu], dense grid  {} (worst margin {:.3e} dB at {:.3} rad/s)\n",
        verdict(o.dense_band_excess_db <= 0.0),
        -o.dense_band_excess_db,
        o.dense_band_frequency
    );
    s += &format!(
        "worst |T| = {:.4} at {:.3} rad/s   {} (bound {}, margin {:.4})\n",
        a.worst_m,
        a.worst_m_frequency,
        verdict(a.m_bound_met),
        a.m_bound,
        a.m_bound - a.worst_m
    );
    s += &super::analyze::weighted_lines(a);
    s += &format!("unstable closed loops             {}\n", a.unstable_plants);
    let rad_s = |w: Option<f64>| w.map_or("none".into(), |w| format!("{w:.3} rad/s"));
    s += &format!("nominal crossover |G0 K| = 1      {}\n", rad_s(a.crossover_rad_s));
    s += &format!("nominal bandwidth |T0| = -3 dB    {}\n\n", rad_s(a.bandwidth_rad_s));
    let t = &o.timings;
    s += &format!(
        "time: templates {:.3} s, bounds {:.3} s, shaping {:.3} s, prefilter {:.3} s, verify {:.3} s, total {:.3} s\n",
        t.templates,
        t.bounds,
        t.shaping,
        t.prefilter,
        t.verify,
        t.total()
    );
    s
}

/// `--json`'s summary of a design: how the engine made it (structure, factors, gain, cost,
/// search) and its analysis. The Python package's `design()["outcome"]`.
pub fn summary_json(o: &Outcome) -> serde_json::Value {
    serde_json::json!({
        "structure": o.structure.name,
        "order": o.structure.order(),
        "tried": o.tried,
        "factors": o.structure.split(&o.values).into_iter().map(|(f, x)| serde_json::json!({
            "factor": f.name(),
            "values": f.variables().iter().map(|v| v.name()).zip(x).map(|(n, v)| (n.to_string(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        })).collect::<Vec<_>>(),
        "gain": o.gain,
        "cost": o.cost,
        "paper_cost": engine::paper_cost(&o.design.specs),
        "generations": o.generations,
        "evaluations": o.evaluations,
        "budget": o.budget,
        "reference_cost": o.reference_cost,
        "feedback_up_to": o.feedback_up_to,
        "witnesses": o.witnesses.len(),
        "controller": o.design.controller.to_data(),
        "prefilter": o.design.prefilter.to_data(),
        "prefilter_order": o.prefilter_order,
        "corrections": o.corrections.iter().map(|(w, k)| serde_json::json!({"w": w, "bound": k})).collect::<Vec<_>>(),
        "dense_band_excess_db": o.dense_band_excess_db,
        "dense_band_frequency": o.dense_band_frequency,
        "reserve": o.reserve,
        "analysis": o.analysis,
        "timings": o.timings,
    })
}

/// `--json`'s account of a failed design: `{"error": {"kind": ..., the values, "message": ...}}`,
/// the variant of [`QftDesignError`] with its message. The Python package's `DesignError.outcome`
/// is the inner object.
pub fn failure_json(e: &QftDesignError) -> serde_json::Value {
    let mut error = serde_json::to_value(e).expect("a design error serialises");
    error["message"] = e.to_string().into();
    serde_json::json!({ "error": error })
}

/// Each structure the engine tried, with its cheapest design's cost or its closest miss.
fn tried_text(o: &Outcome) -> String {
    let one = |t: &engine::Tried| match (t.cost, t.violation_db()) {
        (Some(c), _) => format!("{} {c:.4e} V/N", t.structure.name),
        (None, Some(v)) if v.is_finite() => format!("{} no design (misses by {v:.3} dB)", t.structure.name),
        _ => format!("{} no design", t.structure.name),
    };
    o.tried.iter().map(one).collect::<Vec<_>>().join(", ")
}

/// What the report says of how the design was made: the structure the engine chose and every
/// structure it tried.
pub fn origin(o: &Outcome) -> String {
    format!(
        "structure {} (order {}): {}; chosen by the search of qft design, the cheapest of: {}",
        o.structure.name,
        o.structure.order(),
        o.structure.summary,
        tried_text(o)
    )
}
