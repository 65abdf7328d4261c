//! The files of `qft campaign`: `plan.csv` and `campaign.csv` (the samples, and their figures),
//! and `campaign.html` with the statistics it shares with the terminal summary: the figures of
//! each sample's step response, their statistics, histograms and the samples with the largest
//! overshoot.

use std::fmt::Write as _;

use models::plant::{Param, Plant};
use models::step_info::StepInfo;

use super::html::{FIGURES_STYLE, escape, page};
use super::svg::{Plot, Series, Style};

/// How a sample was drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    Lhs,
    Vertex,
}

impl Kind {
    /// As `plan.csv` and the page spell it.
    pub fn name(self) -> &'static str {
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

/// The settings of a run, as `campaign.json` records them and the page tells them.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Settings {
    pub plant_fmu: &'static str,
    /// The reference step, N.
    pub amplitude: f64,
    /// End time, s.
    pub t_end: f64,
    /// Communication step, s.
    pub dt: f64,
    pub samples: usize,
    pub seed: u64,
    pub vertices: bool,
    pub design: String,
    pub plant: String,
}

/// The figures of one sample; `None` when its run failed.
pub type Outcome = Option<StepInfo>;

/// `[overshoot %, rise s, settling s, steady-state error N]`, NaN for a failed run.
fn figures(outcome: &Outcome) -> [f64; 4] {
    match outcome {
        Some(i) => [i.overshoot_pct, i.rise_time, i.settling_time, i.steady_state_error],
        None => [f64::NAN; 4],
    }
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

/// The statistics as a table for the terminal, with the run's duration.
pub fn summary(plan: &[Sample], outcomes: &[Outcome], seconds: f64) -> String {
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

/// `campaign.html`: what ran, the statistics, the histograms and the worst samples.
pub fn campaign_html(plan: &[Sample], outcomes: &[Outcome], s: &Settings, seconds: f64) -> String {
    let mut body = format!(
        "<h1>Robustness campaign: {} closed-loop step responses</h1>\n<p>QftController.fmu and {}.fmu, a {} N \
         step, {} s at a {} s communication step; plant box: {}; design: {}; {} Latin hypercube samples (seed \
         {}){}. {seconds:.2} s in all.</p>\n",
        plan.len(),
        s.plant_fmu,
        s.amplitude,
        s.t_end,
        s.dt,
        if s.plant == "paper" { "the paper's actuator".into() } else { escape(&s.plant) },
        if s.design == "paper" { "the paper's K and F".into() } else { escape(&s.design) },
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
    page("Robustness campaign", FIGURES_STYLE, &body)
}

/// The CSV names of [`figures`], in its order.
const FIGURES: &str = "overshoot_pct,rise_time_s,settling_time_s,steady_state_error_N";

/// `plan.csv` (no `outcomes`) or `campaign.csv` into `w`, a row at a time: `sample,kind,<ten
/// values>[,<four figures>]`, numbers in shortest round-trip form.
pub fn write_csv(w: &mut dyn std::io::Write, plan: &[Sample], outcomes: Option<&[Outcome]>) -> std::io::Result<()> {
    write!(w, "sample,kind,{}", Param::ALL.map(Param::name).join(","))?;
    match outcomes {
        Some(_) => writeln!(w, ",{FIGURES}")?,
        None => writeln!(w)?,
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
