//! `report.html`: one self-contained page (inline SVG, no network) a control engineer reads to
//! judge a design: the Nichols chart with templates, bounds, U-contour and the nominal loop; the
//! closed-loop magnitudes of the plant set against the tracking bounds, with and without the
//! prefilter; the step responses; the prefilter fit; the spec table with margins; the diagram of
//! the co-simulation system `ClosedLoop.ssp`; and the reproduction of the paper's figures.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use models::lti::tf::{Tf, db, logspace};
use models::plant::{Param, Plant, UncertaintyBox, grid};
use models::qft::analysis::{Analysis, analyze, dense_grid};
use models::qft::design::Design;
use models::qft::engine::{cost, paper_cost};

use super::html::{FIGURES_STYLE, escape, page};
use super::output::{WriteError, write_atomic};
use super::ssp::{LoopPlant, system_diagram};
use super::svg::{Label, Plot, Series, Style};
use crate::nichols::Chart;

const COLORS: [&str; 10] =
    ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

/// Everything the page shows, computed once.
pub struct ReportData<'a> {
    pub design: &'a Design,
    pub uncertainty: &'a UncertaintyBox,
    /// The robust analysis on the full grid.
    pub analysis: Analysis,
    /// The plant set drawn in the Bode and step plots (3^5 over ke, Ks, Kp, C, d, as the paper's
    /// figures 9 to 11).
    pub shown: Vec<Plant>,
    /// Why the design is not delivered, when it is not.
    pub failure: Option<String>,
    /// How the design was made (the engine's structure), when the engine made it here.
    pub origin: Option<String>,
}

/// The analysis the report shows: the full 3^10 grid, 2000 dense frequencies.
const REPORT_PLANTS: usize = 59049;
const REPORT_DENSE: usize = 2000;

/// How the report was made: the design, and the design stage's own account where it made it.
pub struct Origin {
    /// The structure the engine chose and what it tried ([`crate::cmd::design::origin`]).
    pub text: String,
    /// The engine's final analysis of the design; the report shows it where it is of the report's
    /// grid (3^10 plants, 2000 dense frequencies) rather than analysing the design again.
    pub analysis: Analysis,
}

impl<'a> ReportData<'a> {
    /// The report of `design` on the full 3^10 grid of `uncertainty`: the analysis of `origin`
    /// where it is of that grid, otherwise analysed here.
    pub fn new(
        design: &'a Design,
        uncertainty: &'a UncertaintyBox,
        failure: Option<String>,
        origin: Option<Origin>,
    ) -> ReportData<'a> {
        let (origin, given) = origin.map_or((None, None), |o| (Some(o.text), Some(o.analysis)));
        let analysis = given.filter(|a| a.plants == REPORT_PLANTS && a.dense == REPORT_DENSE).unwrap_or_else(|| {
            let plants = grid(uncertainty, &Param::ALL, 3).expect("3 points is a valid grid");
            analyze(&plants, &uncertainty.nominal(), design, &dense_grid(REPORT_DENSE))
        });
        let five = Param::parse_list("ke,Ks,Kp,C,d").expect("known names");
        let shown = grid(uncertainty, &five, 3).expect("3 points is a valid grid");
        ReportData { design, uncertainty, analysis, shown, failure, origin }
    }
}

/// The Nichols chart ([`Chart`]): the nominal loop, the templates of the loop at the design
/// frequencies (convex hull and non-convex boundary), the combined tracking and stability bounds,
/// the U-contour.
fn nichols(d: &ReportData) -> String {
    let plants = grid(d.uncertainty, &Param::ALL, 3).expect("valid grid");
    let chart = Chart::new(d.uncertainty, &plants, &d.design.specs);
    let l = chart.loop_of(&d.uncertainty.nominal(), &d.design.controller);
    let mut series = Vec::new();
    let mut labels = Vec::new();
    for (i, t) in chart.templates.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        series.push(Series::many("", color, Style::Polygon, vec![l.templates[i].clone()]));
        series.push(Series::many("", color, Style::Line { width: 1.0, dashed: true }, vec![closed(&l.boundaries[i])]));
        let name = format!("bound, w = {} rad/s", t.w);
        series.push(Series::many(&name, color, Style::Markers { radius: 1.2 }, vec![t.bound.clone()]));
        labels.push(Label { at: l.marks[i], text: format!("{}", t.w) });
    }
    series.push(Series::many("U-contour", "#000000", Style::Markers { radius: 1.2 }, vec![chart.u_contour]));
    series.push(Series::line("nominal loop L0 = G0 K", "#000000", l.curve));
    series.push(Series::many("design frequencies", "#000000", Style::Markers { radius: 4.0 }, vec![l.marks]));
    Plot {
        title: "Nichols chart: loop templates, bounds, U-contour and nominal loop".into(),
        x_label: "open-loop phase (deg)".into(),
        y_label: "open-loop gain (dB)".into(),
        x_log: false,
        x_range: (-360.0, 0.0),
        y_range: (-40.0, 120.0),
        series,
        labels,
    }
    .to_svg()
}

/// A polygon's vertices with the first repeated at the end.
fn closed(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    pts.iter().chain(pts.first()).copied().collect()
}

/// Closed-loop magnitude of the shown plants, with or without the prefilter, against Bu and Bl.
fn bode(d: &ReportData, prefilter: bool) -> String {
    let w = logspace(0.1, 1000.0, 200);
    let f = &d.design.prefilter;
    let parts: Vec<Vec<(f64, f64)>> = d
        .shown
        .iter()
        .map(|p| {
            let t = p.tf().series(&d.design.controller).feedback(&Tf::gain(1.0));
            let t = if prefilter { f.series(&t) } else { t };
            w.iter().map(|&x| (x, t.mag_db(x))).collect()
        })
        .collect();
    let bound = |tf: &Tf| w.iter().map(|&x| (x, tf.mag_db(x))).collect::<Vec<_>>();
    let specs = &d.design.specs;
    let marks = |tf: &Tf| specs.frequencies.iter().map(|&x| (x, tf.mag_db(x))).collect::<Vec<_>>();
    let name = if prefilter { "|F T| of each plant" } else { "|T| of each plant" };
    Plot {
        title: format!(
            "Closed-loop magnitude of {} plants {} prefilter",
            d.shown.len(),
            if prefilter { "with" } else { "without" }
        ),
        x_label: "frequency (rad/s)".into(),
        y_label: "magnitude (dB)".into(),
        x_log: true,
        x_range: (0.1, 1000.0),
        y_range: (-160.0, 20.0),
        series: vec![
            Series::many(name, "#1f77b4", Style::Line { width: 0.8, dashed: false }, parts).with_opacity(0.35),
            Series::line("upper bound |Bu|", "#d62728", bound(&specs.upper)),
            Series::line("lower bound |Bl|", "#2ca02c", bound(&specs.lower)),
            Series::many(
                "design frequencies",
                "#000000",
                Style::Markers { radius: 3.0 },
                vec![marks(&specs.upper), marks(&specs.lower)],
            ),
        ],
        labels: vec![],
    }
    .to_svg()
}

/// Unit step responses of `F T` for the shown plants.
fn steps(d: &ReportData) -> String {
    let (t_end, dt) = (2.0, 1e-2);
    let parts: Vec<Vec<(f64, f64)>> = d
        .shown
        .iter()
        .filter_map(|p| {
            let t = p.tf().series(&d.design.controller).feedback(&Tf::gain(1.0));
            let (time, y) = d.design.prefilter.series(&t).to_ss().ok()?.step(t_end, dt).ok()?;
            Some(time.into_iter().zip(y).collect())
        })
        .collect();
    Plot {
        title: format!("Unit step responses F T of {} plants", d.shown.len()),
        x_label: "time (s)".into(),
        y_label: "force / reference (N/N)".into(),
        x_log: false,
        x_range: (0.0, t_end),
        y_range: (0.0, 1.4),
        series: vec![
            Series::many("F T step of each plant", "#1f77b4", Style::Line { width: 0.8, dashed: false }, parts)
                .with_opacity(0.35),
        ],
        labels: vec![],
    }
    .to_svg()
}

/// The prefilter's target at the design frequencies (the centre of the allowed band, as the
/// paper builds it) against what the fitted `F` achieves.
fn prefilter_fit(d: &ReportData) -> String {
    let a = &d.analysis;
    let target: Vec<(f64, f64)> = (0..a.frequencies.len())
        .map(|i| (a.frequencies[i], 0.5 * ((a.upper_db[i] - a.cl_max_db[i]) + (a.lower_db[i] - a.cl_min_db[i]))))
        .collect();
    let w = logspace(0.01, 1000.0, 300);
    let achieved: Vec<(f64, f64)> = w.iter().map(|&x| (x, d.design.prefilter.mag_db(x))).collect();
    Plot {
        title: "Prefilter: target attenuation and the fitted F".into(),
        x_label: "frequency (rad/s)".into(),
        y_label: "|F| (dB)".into(),
        x_log: true,
        x_range: (0.01, 1000.0),
        y_range: (-80.0, 10.0),
        series: vec![
            Series::line("achieved |F(jw)|", "#1f77b4", achieved),
            Series::many("target (centre of the band)", "#d62728", Style::Markers { radius: 4.0 }, vec![target]),
        ],
        labels: vec![],
    }
    .to_svg()
}

/// Each weighted spec: the plants' largest `|X|` over its frequencies against its weight, dB.
fn weighted_plots(a: &Analysis) -> String {
    a.weighted
        .iter()
        .map(|w| {
            let curve = |v: &[f64]| w.frequencies.iter().zip(v).map(|(&f, &x)| (f, db(x))).collect::<Vec<_>>();
            let (max, limit) = (curve(&w.max), curve(&w.limit));
            let (lo, hi) = max
                .iter()
                .chain(&limit)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
            let unit = if w.kind.unit().is_empty() { String::new() } else { format!(", {}", w.kind.unit()) };
            Plot {
                title: format!(
                    "{}: worst {} over {} plants against its weight",
                    w.kind.bound_kind(),
                    w.kind.symbol(),
                    a.plants
                ),
                x_label: "frequency (rad/s)".into(),
                y_label: format!("{} (dB{unit})", w.kind.symbol()),
                x_log: true,
                x_range: (w.from.max(0.01), w.to.min(1000.0)),
                y_range: ((lo - 5.0).max(hi - 120.0), hi + 5.0),
                series: vec![
                    Series::line(&format!("max over plants of {}", w.kind.symbol()), "#1f77b4", max),
                    Series::many("weight |W|", "#d62728", Style::Line { width: 1.5, dashed: true }, vec![limit]),
                    Series::many(
                        "worst",
                        "#000000",
                        Style::Markers { radius: 4.0 },
                        vec![vec![(w.frequency, db(w.worst))]],
                    ),
                ],
                labels: vec![],
            }
            .to_svg()
        })
        .collect()
}

/// A dB figure: four decimals, or two significant digits when smaller than that shows.
fn db_text(x: f64) -> String {
    if x != 0.0 && x.abs() < 5e-4 { format!("{x:.1e}") } else { format!("{x:.4}") }
}

fn verdict(ok: bool) -> &'static str {
    if ok { "<td class=\"ok\">met</td>" } else { "<td class=\"bad\">NOT MET</td>" }
}

/// The spec table with margins, one row per design frequency, then the global checks.
fn spec_table(a: &Analysis) -> String {
    let mut s = String::from(
        "<table><tr><th>w (rad/s)</th><th>spread (dB)</th><th>allowed (dB)</th><th>margin (dB)</th>\
         <th>tracking</th><th>|FT| max - |Bu| (dB)</th><th>|Bl| - |FT| min (dB)</th><th>within bounds</th></tr>\n",
    );
    for i in 0..a.frequencies.len() {
        let over_upper = a.pf_max_db[i] - a.upper_db[i];
        let under_lower = a.lower_db[i] - a.pf_min_db[i];
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td>{}<td>{}</td><td>{}</td>{}</tr>",
            a.frequencies[i],
            db_text(a.spread_db[i]),
            db_text(a.allowed_db[i]),
            db_text(a.allowed_db[i] - a.spread_db[i]),
            verdict(a.spread_db[i] <= a.allowed_db[i]),
            db_text(over_upper),
            db_text(under_lower),
            verdict(over_upper <= 0.0 && under_lower <= 0.0)
        );
    }
    s += "</table>\n<table><tr><th>check</th><th>value</th><th>bound</th><th>verdict</th></tr>\n";
    let _ = writeln!(
        s,
        "<tr><td>worst |L/(1+L)| over {} plants, {} frequencies</td><td>{:.4} at {:.2} rad/s</td><td>{}</td>{}</tr>",
        a.plants,
        a.dense,
        a.worst_m,
        a.worst_m_frequency,
        a.m_bound,
        verdict(a.m_bound_met)
    );
    for w in &a.weighted {
        let _ = writeln!(
            s,
            "<tr><td>worst {} over {} plants, {}..{} rad/s ({})</td><td>{:.4e} {} at {:.2} rad/s</td><td>{:.4e} \
             there</td>{}</tr>",
            w.kind.symbol(),
            a.plants,
            w.from,
            w.to,
            escape(&w.kind.bound_kind().to_string()),
            w.worst,
            w.kind.unit(),
            w.frequency,
            w.limit_at_worst,
            verdict(w.met)
        );
    }
    let _ = writeln!(
        s,
        "<tr><td>plants with an unstable closed loop</td><td>{}</td><td>0</td>{}</tr>",
        a.unstable_plants,
        verdict(a.unstable_plants == 0)
    );
    let rad = |w: Option<f64>| w.map_or("none".into(), |w| format!("{w:.3} rad/s"));
    let _ = writeln!(s, "<tr><td>nominal crossover</td><td>{}</td><td></td><td></td></tr>", rad(a.crossover_rad_s));
    let _ =
        writeln!(s, "<tr><td>nominal -3 dB bandwidth</td><td>{}</td><td></td><td></td></tr>", rad(a.bandwidth_rad_s));
    s + "</table>\n"
}

/// A JSON number for the table: five significant digits for small ones (the PDD2 gains), six
/// decimals otherwise, trailing zeros dropped.
fn number(v: &serde_json::Value) -> String {
    match v.as_f64() {
        Some(x) if x != 0.0 && x.abs() < 1e-3 => format!("{x:.4e}"),
        Some(x) => format!("{x:.6}").trim_end_matches('0').trim_end_matches('.').to_string(),
        None => v.to_string(),
    }
}

/// The reproduction table, from the figures `qft paper` computes.
fn reproduction(figures: &serde_json::Value) -> String {
    let mut s = String::from(
        "<table><tr><th>figure</th><th>unit</th><th>paper</th><th>ours</th><th>difference</th><th>verdict</th></tr>\n",
    );
    for f in figures["figures"].as_array().into_iter().flatten() {
        let agrees = f["agrees"].as_bool().unwrap_or(false);
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>{}</tr>",
            escape(f["item"].as_str().unwrap_or("")),
            escape(f["unit"].as_str().unwrap_or("")),
            number(&f["paper"]),
            number(&f["ours"]),
            number(&f["difference"]),
            if agrees { "<td class=\"ok\">agrees</td>" } else { "<td class=\"bad\">differs</td>" }
        );
    }
    s += "</table>\n<ul>\n";
    for n in figures["notes"].as_array().into_iter().flatten() {
        let _ = writeln!(s, "<li>{}</li>", escape(n.as_str().unwrap_or("")));
    }
    s + "</ul>\n"
}

fn tf_html(name: &str, t: &Tf) -> String {
    let c = |p: &models::lti::poly::Poly| p.coeffs().iter().map(|x| format!("{x:.6e}")).collect::<Vec<_>>().join(", ");
    format!("<p><b>{name}</b>: num = [{}], den = [{}] (descending powers of s)</p>\n", c(&t.num), c(&t.den))
}

/// The page. `reproduction` is the JSON of `qft paper --json`.
fn report_html(d: &ReportData, reproduction_json: &serde_json::Value) -> String {
    let a = &d.analysis;
    let all_met = a.tracking_met
        && a.within_bounds
        && a.m_bound_met
        && a.unstable_plants == 0
        && a.weighted.iter().all(|w| w.met)
        && d.failure.is_none();
    let status = match &d.failure {
        Some(why) => format!("<p class=\"bad\"><b>No design meets the specs.</b> {}</p>", escape(why)),
        None if all_met => "<p class=\"ok\"><b>Every spec is met</b> on the full 3^10 plant grid.</p>".into(),
        None => "<p class=\"bad\"><b>Some specs are not met</b>: see the spec table.</p>".into(),
    };
    let body = format!(
        "<h1>QFT design report: hydraulic force actuator</h1>\n{status}\n\
         <section id=\"design\"><h2>Design</h2>\n{origin}{k}{cost}{f}</section>\n\
         <section id=\"specs\"><h2>Specs and margins</h2>\n{table}{weighted}</section>\n\
         <section id=\"nichols\"><h2>Nichols chart</h2>\n<p>Templates of the loop L = G K at the design frequencies \
         (filled: convex hull; dashed: non-convex boundary), the combined tracking and stability bounds (dots), the \
         U-contour, and the nominal loop with the design frequencies marked.</p>\n{nichols}</section>\n\
         <section id=\"closed-loop\"><h2>Closed-loop magnitude</h2>\n{bode_t}{bode_ft}</section>\n\
         <section id=\"steps\"><h2>Step responses</h2>\n{steps}</section>\n\
         <section id=\"prefilter\"><h2>Prefilter fit</h2>\n{pf}</section>\n\
         <section id=\"ssp\"><h2>Co-simulation system (ClosedLoop.ssp)</h2>\n<p>The SSP system <code>qft export ssp</code> \
         writes, as an SSP editor shows it from the system's geometry: the reference, the controller (prefilter F and \
         K) and the linearised actuator, the force fed back to the controller's y. Hollow dots are inputs, filled dots \
         outputs; ClosedLoopNonlinear.ssp is the same with ActuatorNonlinear.fmu.</p>\n{ssp}</section>\n\
         <section id=\"reproduction\"><h2>Reproduction of the paper</h2>\n{repro}</section>\n",
        origin = d.origin.as_ref().map_or(String::new(), |o| format!("<p>Controller {}.</p>\n", escape(o))),
        k = tf_html("K(s)", &d.design.controller),
        cost = cost_html(d),
        f = tf_html("F(s)", &d.design.prefilter),
        table = spec_table(a),
        weighted = weighted_plots(a),
        nichols = nichols(d),
        bode_t = bode(d, false),
        bode_ft = bode(d, true),
        steps = steps(d),
        pf = prefilter_fit(d),
        ssp = system_diagram(d.design, d.uncertainty, LoopPlant::Linear).to_svg(),
        repro = reproduction(reproduction_json),
    );
    page("QFT design report", FIGURES_STYLE, &body)
}

/// The design's cost of feedback beside the paper's K's.
fn cost_html(d: &ReportData) -> String {
    format!(
        "<p>Cost of feedback (the peak gain of K above the nominal loop's crossover, sensor noise to valve \
         voltage): {:.4e} V/N; the paper's K: {:.4e} V/N.</p>\n",
        cost(&d.design.controller, &d.uncertainty.nominal(), &d.design.specs),
        paper_cost(&d.design.specs)
    )
}

/// Writes `out/report.html` for `design` on `uncertainty` atomically, with the paper's reproduction
/// (`reproduction_json`, what `qft paper --json` prints); returns its path.
pub fn write_report(
    design: &Design,
    uncertainty: &UncertaintyBox,
    failure: Option<String>,
    origin: Option<Origin>,
    reproduction_json: &serde_json::Value,
    out: &Path,
) -> Result<PathBuf, WriteError> {
    let html = report_html(&ReportData::new(design, uncertainty, failure, origin), reproduction_json);
    let path = out.join("report.html");
    write_atomic(&path, |w| w.write_all(html.as_bytes()))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_shows_the_design_stages_analysis_of_its_grid_and_analyses_only_otherwise() {
        let (design, uncertainty) = (Design::paper(), UncertaintyBox::paper());
        let own = ReportData::new(&design, &uncertainty, None, None).analysis;
        assert_eq!((own.plants, own.dense), (REPORT_PLANTS, REPORT_DENSE));
        // The design stage's analysis is taken as it is: marked, the mark shows.
        let marked = Analysis { worst_m: 9.99, ..own.clone() };
        let origin = Origin { text: "engine".into(), analysis: marked.clone() };
        let shown = ReportData::new(&design, &uncertainty, None, Some(origin));
        assert_eq!(shown.analysis, marked);
        assert_eq!(shown.origin.as_deref(), Some("engine"));
        // One of another grid (a design made with --grid 2) is not the report's: analysed again.
        let plants = grid(&uncertainty, &Param::ALL, 2).unwrap();
        let coarse = analyze(&plants, &uncertainty.nominal(), &design, &dense_grid(REPORT_DENSE));
        let origin = Origin { text: "engine".into(), analysis: coarse };
        assert_eq!(ReportData::new(&design, &uncertainty, None, Some(origin)).analysis, own);
    }
}
