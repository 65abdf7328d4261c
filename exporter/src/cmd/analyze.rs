//! `qft analyze`: robust analysis of a design over a plant set, as a table or as JSON.

use super::Exit;

use models::qft::analysis::{Analysis, analyze, dense_grid};

use super::inputs::{InputError, PlantArgs, design};
use super::paper::number;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub plant: PlantArgs,
    /// `paper` (the paper's K and F) or a design JSON file.
    #[arg(long, value_name = "paper|FILE.json", default_value = "paper")]
    pub design: String,
    /// Log-spaced frequencies from 0.01 to 1000 rad/s for the robust stability check.
    #[arg(long, value_name = "N", default_value_t = 2000)]
    pub dense: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The analysis the flags ask for.
pub fn analysis(args: &Args) -> Result<Analysis, InputError> {
    if !(2..=1_000_000).contains(&args.dense) {
        return Err(InputError::Flag {
            flag: "dense",
            value: args.dense.to_string(),
            allowed: "give 2 to 1000000 frequencies",
        });
    }
    let design = design(&args.design)?;
    let uncertainty = args.plant.uncertainty()?;
    let plants = args.plant.plants(&uncertainty)?;
    Ok(analyze(&plants, &uncertainty.nominal(), &design, &dense_grid(args.dense)))
}

pub fn run(args: &Args) -> Result<Exit, InputError> {
    let result = analysis(args)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result).expect("analysis serialises"));
    } else {
        print!("{}", table(&result));
    }
    Ok(Exit::Success)
}

fn verdict(ok: bool) -> &'static str {
    if ok { "met" } else { "NOT MET" }
}

fn rad_s(w: Option<f64>) -> String {
    w.map_or("none".into(), |w| format!("{w:.3} rad/s"))
}

/// The readable form of the analysis.
fn table(r: &Analysis) -> String {
    let mut out =
        format!("Robust analysis over {} plants, {} dense frequencies (0.01..1000 rad/s)\n\n", r.plants, r.dense);
    out += "  w rad/s |  |T| max   |T| min   spread  allowed | |FT| max  |FT| min    |Bu|      |Bl|\n";
    out += "----------+-------------------------------------+---------------------------------------\n";
    for i in 0..r.frequencies.len() {
        out += &format!(
            "{:>9} | {:>8.4}  {:>8.4}  {:>7.4}  {:>7.4} | {:>8.4}  {:>8.4}  {:>8.4}  {:>8.4}\n",
            r.frequencies[i],
            r.cl_max_db[i],
            r.cl_min_db[i],
            r.spread_db[i],
            r.allowed_db[i],
            r.pf_max_db[i],
            r.pf_min_db[i],
            r.upper_db[i],
            r.lower_db[i]
        );
    }
    out += "  (gains in dB; T = GK/(1+GK) without prefilter, FT with it)\n\n";
    out += &format!("tracking spread <= allowed       {}\n", verdict(r.tracking_met));
    out += &format!("|FT| within [Bl, Bu]             {}\n", verdict(r.within_bounds));
    out += &format!(
        "worst |T| = {:.4} at {:.3} rad/s  {} (bound {})\n",
        r.worst_m,
        r.worst_m_frequency,
        verdict(r.m_bound_met),
        r.m_bound
    );
    out += &weighted_lines(r);
    out += &format!("unstable closed loops            {}\n", r.unstable_plants);
    out += &format!("nominal crossover |G0 K| = 1     {}\n", rad_s(r.crossover_rad_s));
    out += &format!("nominal bandwidth |T0| = -3 dB   {}\n", rad_s(r.bandwidth_rad_s));
    out
}

/// One line per weighted spec of the analysis: its worst value, where, the limit there and the
/// verdict.
pub fn weighted_lines(r: &Analysis) -> String {
    r.weighted
        .iter()
        .map(|w| {
            let unit = if w.kind.unit().is_empty() { String::new() } else { format!(" {}", w.kind.unit()) };
            format!(
                "worst {} = {}{unit} at {:.3} rad/s  {} (limit there {}, on {}..{} rad/s)\n",
                w.kind.symbol(),
                number(w.worst),
                w.frequency,
                verdict(w.met),
                number(w.limit_at_worst),
                w.from,
                w.to
            )
        })
        .collect()
}
