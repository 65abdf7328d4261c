//! The reproduction of the paper (what `qft paper` prints and the report's last section shows):
//! every figure of the paper beside ours with a verdict, the templates' outlines, what the engine
//! says of PID, and where the paper is inconsistent. Computed here once; `qft paper` and the
//! report render it.

use models::plant::{Param, UncertaintyBox, grid};
use models::qft::analysis::{analyze, dense_grid};
use models::qft::design::Design;
use models::qft::engine::{self, Options};
use models::qft::shaping::PaperStructure;
use models::qft::specs::Specs;
use models::qft::templates::{Template, high_frequency_spread, polygon_area};
use serde::Serialize;

use models::paper::{PAPER_K, TABLE2, TABLE3, TABLE4};

/// One figure: the paper's value, ours, their difference and whether they agree. `relation` is
/// `=` (equal within `tolerance`) or `<=` / `>=` (the paper claims ours is at most / at least
/// its value).
#[derive(Debug, Serialize)]
pub struct Figure {
    pub item: String,
    pub unit: &'static str,
    pub relation: &'static str,
    pub paper: f64,
    pub ours: f64,
    pub difference: f64,
    pub tolerance: f64,
    pub agrees: bool,
}

fn figure(item: String, unit: &'static str, paper: f64, ours: f64, tolerance: f64) -> Figure {
    let difference = ours - paper;
    Figure { item, unit, relation: "=", paper, ours, difference, tolerance, agrees: difference.abs() <= tolerance }
}

/// The paper's claim that ours is at most (`relation` `<=`) or at least (`>=`) `paper`.
fn claim(item: String, unit: &'static str, relation: &'static str, paper: f64, ours: f64) -> Figure {
    let agrees = if relation == "<=" { ours <= paper } else { ours >= paper };
    Figure { item, unit, relation, paper, ours, difference: ours - paper, tolerance: 0.0, agrees }
}

/// The outlines of one template: how much the convex hull (the paper's) adds to the non-convex
/// boundary (the one our bounds use), in deg dB of Nichols-chart area.
#[derive(Debug, Serialize)]
pub struct Outline {
    pub w: f64,
    pub plants: usize,
    pub hull_vertices: usize,
    pub boundary_vertices: usize,
    pub outline_points: usize,
    pub hull_area: f64,
    pub boundary_area: f64,
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub figures: Vec<Figure>,
    pub templates: Vec<Outline>,
    /// What the engine says of the PID structure (the paper: infeasible).
    pub pid: String,
    pub pid_infeasible: bool,
    pub notes: Vec<String>,
}

/// The reproduction, computed on the paper's actuator.
pub fn report() -> Report {
    let uncertainty = UncertaintyBox::paper();
    let specs = Specs::paper();
    let paper = Design::paper();
    let nominal = uncertainty.nominal();
    let freqs = &specs.frequencies;
    let mut figures = Vec::new();

    // Table 2: half a unit in the printed fourth decimal.
    for (i, &(bu, bl)) in TABLE2.iter().enumerate() {
        let w = freqs[i];
        figures.push(figure(format!("Table 2 |Bu| at {w} rad/s"), "dB", bu, specs.upper.mag_db(w), 0.5e-4));
        figures.push(figure(format!("Table 2 |Bl| at {w} rad/s"), "dB", bl, specs.lower.mag_db(w), 0.5e-4));
    }

    // Table 3: the paper's K over 3^5 plants (ke, Ks, Kp, C, d varied).
    let five = grid(&uncertainty, &Param::parse_list("ke,Ks,Kp,C,d").expect("known names"), 3).expect("a grid");
    let t3 = analyze(&five, &nominal, &paper, &dense_grid(2000));
    for (i, &(max, min)) in TABLE3.iter().enumerate() {
        let w = freqs[i];
        figures.push(figure(format!("Table 3 max |T| at {w} rad/s"), "dB", max, t3.cl_max_db[i], 0.01));
        figures.push(figure(format!("Table 3 min |T| at {w} rad/s"), "dB", min, t3.cl_min_db[i], 0.01));
    }

    // Table 4: the "Target" column is what the paper's F gives; the "Achieved" column is the
    // averaged target of Tables 2 and 3 (the headings are swapped).
    for (i, &(target_col, achieved_col)) in TABLE4.iter().enumerate() {
        let w = freqs[i];
        let f = paper.prefilter.mag_db(w);
        figures.push(figure(
            format!("Table 4 'Target' = |F| of the paper's F at {w} rad/s"),
            "dB",
            target_col,
            f,
            0.01,
        ));
        let (bu, bl) = TABLE2[i];
        let (max, min) = TABLE3[i];
        let averaged = 0.5 * ((bu - max) + (bl - min));
        figures.push(figure(
            format!("Table 4 'Achieved' = averaged target from Tables 2, 3 at {w} rad/s"),
            "dB",
            achieved_col,
            averaged,
            1e-4 + 1e-9,
        ));
    }

    // Template extents at 5 rad/s, full grid.
    let plants = grid(&uncertainty, &Param::ALL, 3).expect("the paper's grid");
    let t5 = Template::new(&plants, &nominal, 5.0);
    let ((pmin, pmax), (gmin, gmax)) = t5.extents();
    for (name, unit, paper_value, ours) in [
        ("template at 5 rad/s, least gain", "dB", 61.37, gmin),
        ("template at 5 rad/s, greatest gain", "dB", 76.09, gmax),
        ("template at 5 rad/s, least phase", "deg", -102.25, pmin),
        ("template at 5 rad/s, greatest phase", "deg", -97.94, pmax),
    ] {
        figures.push(figure(name.into(), unit, paper_value, ours, 0.005));
    }

    let templates = Template::at(&plants, &nominal, freqs)
        .iter()
        .map(|t| Outline {
            w: t.w,
            plants: t.points.len(),
            hull_vertices: t.hull.len(),
            boundary_vertices: t.boundary.len(),
            outline_points: t.outline.len(),
            hull_area: polygon_area(&t.hull),
            boundary_area: polygon_area(&t.boundary),
        })
        .collect();

    // V_inf.
    let (below, above) = high_frequency_spread(&uncertainty);
    figures.push(figure("V_inf: high-frequency spread max - min".into(), "dB", 11.03, above - below, 0.005));
    figures.push(figure("V_inf read as the rise above nominal (max/nominal)".into(), "dB", 11.03, above, 0.005));

    // The paper's design on the full grid.
    let full = analyze(&plants, &nominal, &paper, &dense_grid(2000));
    let rad_s = |w: Option<f64>| w.unwrap_or(f64::NAN);
    figures.push(figure("nominal crossover |G0 K| = 1".into(), "rad/s", 16.91, rad_s(full.crossover_rad_s), 0.005));
    figures.push(figure("nominal bandwidth |T0| = -3 dB".into(), "rad/s", 28.21, rad_s(full.bandwidth_rad_s), 0.005));
    figures.push(claim("worst |L/(1+L)|, paper's K, 3^5 plants".into(), "", "<=", specs.m, t3.worst_m));
    figures.push(claim(
        format!("worst |L/(1+L)|, paper's K, 3^10 plants, at {:.2} rad/s", full.worst_m_frequency),
        "",
        "<=",
        specs.m,
        full.worst_m,
    ));
    let i5 = freqs.iter().position(|&w| w == 5.0).expect("5 rad/s is a design frequency");
    figures.push(claim(
        "min |F T| - |Bl| at 5 rad/s, paper's K and F, 3^10 plants".into(),
        "dB",
        ">=",
        0.0,
        full.pf_min_db[i5] - full.lower_db[i5],
    ));

    // The optimised PDD2 gains with the paper's structure and design frequencies.
    let options = Options::default();
    let shaped = engine::shape_at_design_frequencies(&uncertainty, &specs, PaperStructure::PAPER, &options);
    let k = shaped.as_ref().map_or([f64::NAN; 3], |s| s.k);
    for (i, name) in ["k1", "k2", "k3"].iter().enumerate() {
        // "Close": within 10 % of the paper's value.
        figures.push(figure(
            format!("PDD2 {name}, paper's structure and design frequencies"),
            "",
            PAPER_K[i],
            k[i],
            0.1 * PAPER_K[i],
        ));
    }

    // PID against the same bound set as the PDD2 gains above.
    let pid = engine::shape_at_design_frequencies(&uncertainty, &specs, PaperStructure::Pid, &options);
    let (pid_text, pid_infeasible) = match &pid {
        Ok(s) => (
            format!(
                "meets the bounds with k = ({:.4e}, {:.4e}, {:.4e}) but is improper, so it cannot be realised",
                s.k[0], s.k[1], s.k[2]
            ),
            false,
        ),
        Err(e) => (format!("infeasible: {e}"), true),
    };

    let notes = vec![
        "Table 4's column headings are swapped: the 'Target' column is the gain of the paper's F(s), the \
         'Achieved' column is the averaged target computed from Tables 2 and 3."
            .into(),
        "The text lists the design frequencies as '0.01, 0.05, 0.1, 0.5, 15, 10, 50, 70, 100': '15' is '1, 5' \
         (ten frequencies, as Tables 2-4 show)."
            .into(),
        "Table 1 swaps the units of Ks and Kp: Ks is a flow gain per spool displacement (m^2/s), Kp a \
         flow-pressure coefficient (m^3/(Pa s))."
            .into(),
        format!(
            "The paper's K(s) as printed crosses over at {:.2} rad/s (paper: 16.91) with a -3 dB bandwidth of \
             {:.2} rad/s (paper: 28.21).",
            rad_s(full.crossover_rad_s),
            rad_s(full.bandwidth_rad_s)
        ),
        format!(
            "The paper checked robust stability on the 3^5 subset (worst |T| {:.3}); over all ten parameters \
             (3^10 plants) its design reaches |T| = {:.4} at {:.2} rad/s, above M = 1.4.",
            t3.worst_m, full.worst_m, full.worst_m_frequency
        ),
        format!(
            "The paper's F gives {:.2} dB at 5 rad/s where the averaged target is {:.2} dB: over 3^10 plants \
             |F T| falls {:.2} dB below |Bl| there, so its closed loops are not all within the bounds.",
            paper.prefilter.mag_db(5.0),
            0.5 * ((TABLE2[5].0 - TABLE3[5].0) + (TABLE2[5].1 - TABLE3[5].1)),
            full.lower_db[i5] - full.pf_min_db[i5]
        ),
        format!(
            "V_inf: the model's high-frequency gain ksp Ks ke (Ai+Ao)/(tau C ma) spans {:.2} dB over the box; the \
             paper's 11.03 dB is its rise above the nominal plant ({:.3} dB), not the whole spread.",
            above - below,
            above
        ),
        format!(
            "PDD2 gains: with the paper's bound set (tracking bounds and U-contour at the ten design frequencies) \
             our optimiser finds k = ({:.4e}, {:.4e}, {:.4e}): k1 within {:.1} % of the paper's, k2 {:.0} % and \
             k3 {:.0} % off. The paper does not print its bounds; its k3 buys more phase lead than these bounds \
             require. Our delivered design (`qft design`) adds the dense check and an automatic lead instead \
             of the paper's hand-made lag.",
            k[0],
            k[1],
            k[2],
            100.0 * (k[0] / PAPER_K[0] - 1.0).abs(),
            100.0 * (k[1] / PAPER_K[1] - 1.0),
            100.0 * (k[2] / PAPER_K[2] - 1.0)
        ),
        "PID: the paper found no PID meeting its bounds. Against the same bounds as the PDD2 gains, ours finds \
         one: the PID numerator k1 + k2 s + k3 s^2 over s is the PDD2's without the pole at 130 rad/s, so it has \
         more phase lead at every frequency. What rules PID out here is that it is improper: `qft design` \
         has no PID in its library of structures; with its derivative filter pole it is the library's `pdd2`."
            .into(),
    ];
    Report { figures, templates, pid: pid_text, pid_infeasible, notes }
}

/// The reproduction report as JSON (what `qft paper --json` prints), for the HTML report.
pub fn reproduction_json() -> serde_json::Value {
    serde_json::to_value(report()).expect("report serialises")
}
