//! `qft design` and `qft paper` as a user runs them: designs for the paper's actuator and for two
//! other plants (a stiffer environment, a stiffer fluid) that `qft analyze` then finds meeting
//! every spec on the full 3^10 grid; the summary's structure, gain and cost against the written
//! controller; the same design for the same seed and any thread count; infeasible specs and
//! plants refused with exit status 1 naming the frequency and the bound; bad flags refused with
//! exit status 2; the reproduction report.

use std::path::{Path, PathBuf};

use e2e::{floats, qft, qft_json};
use models::plant::UncertaintyBox;
use models::qft::design::Design;
use models::qft::structures::{LIBRARY, Structure};

/// The prefilter reserves the engine tries, smallest first.
const RESERVES: [f64; 3] = [0.05, 0.1, 0.2];

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("qft-e2e-design-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The paper's plant file with one parameter's nominal, min and max replaced.
fn plant_with(param: &str, nominal: f64, min: f64, max: f64) -> String {
    let text = UncertaintyBox::paper().to_toml();
    let start = text.find(&format!("[{param}]")).unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let section = format!(
        "[{param}]\nnominal = {nominal:e}\nmin = {min:e}\nmax = {max:e}\nunit = \"{}\"",
        unit_of(&text[start..end])
    );
    let plant = format!("{}{}{}", &text[..start], section, &text[end..]);
    // The file must be read back with exactly the new range.
    let a = UncertaintyBox::from_toml_str(&plant).unwrap();
    let r = a.range(models::plant::Param::from_name(param).unwrap());
    assert_eq!((r.nominal, r.min, r.max), (nominal, min, max));
    plant
}

fn unit_of(section: &str) -> String {
    let line = section.lines().find(|l| l.starts_with("unit = ")).unwrap();
    line.trim_start_matches("unit = ").trim_matches('"').to_string()
}

/// Designs with `qft design` (extra flags `flags`), then checks the written design with
/// `qft analyze` over the same plant on the full grid and 2000 dense frequencies.
fn design_and_verify(dir: &Path, plant: Option<&Path>, flags: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let out = dir.join("design.json");
    let mut args = vec!["design", "--json", "--out", out.to_str().unwrap()];
    let plant_args = plant.map(|p| ["--plant", p.to_str().unwrap()]);
    if let Some(p) = &plant_args {
        args.extend(p);
    }
    args.extend(flags);
    let summary = qft_json(&args);
    let design = Design::from_file(&out).unwrap();
    // Integral action and a proper controller; the specs are the paper's.
    assert_eq!(*design.controller.den.coeffs().last().unwrap(), 0.0);
    assert!(design.controller.num.degree() <= design.controller.den.degree());
    assert_eq!(design.specs, models::qft::specs::Specs::paper());
    let mut check = vec!["analyze", "--json", "--design", out.to_str().unwrap()];
    if let Some(p) = &plant_args {
        check.extend(p);
    }
    let analysis = qft_json(&check);
    assert_eq!(analysis["plants"], 59049);
    assert_eq!(analysis["dense"], 2000);
    for key in ["tracking_met", "within_bounds", "m_bound_met"] {
        assert_eq!(analysis[key], true, "{key}: {analysis}");
    }
    assert_eq!(analysis["unstable_plants"], 0);
    // The program's summary is the same analysis.
    assert_eq!(summary["analysis"]["worst_m"], analysis["worst_m"]);
    // The prefilter keeps unit DC gain and is stable and minimum phase.
    assert!((design.prefilter.dcgain() - 1.0).abs() < 1e-9);
    for r in design.prefilter.poles().unwrap().iter().chain(&design.prefilter.zeros().unwrap()) {
        assert!(r.re < 0.0, "prefilter root {r}");
    }
    assert!(summary["dense_band_excess_db"].as_f64().unwrap() <= 0.0, "{summary}");
    assert!(RESERVES.contains(&summary["reserve"].as_f64().unwrap()), "reserve: {summary}");
    assert_eq!(summary["prefilter_order"], design.prefilter.den.degree(), "{summary}");
    assert!(summary["prefilter_order"].as_u64().unwrap() >= 3, "{summary}");
    // The summary's controller and prefilter are the written ones.
    assert_eq!(floats(&summary["controller"]["num"]), design.controller.num.coeffs());
    assert_eq!(floats(&summary["controller"]["den"]), design.controller.den.coeffs());
    assert_eq!(floats(&summary["prefilter"]["num"]), design.prefilter.num.coeffs());
    assert_eq!(floats(&summary["prefilter"]["den"]), design.prefilter.den.coeffs());
    check_structure(&summary, &design, flags);
    let uncertainty = plant.map_or_else(UncertaintyBox::paper, |p| UncertaintyBox::from_file(p).unwrap());
    check_cost(&summary, &uncertainty);
    (summary, analysis)
}

/// The summary's structure, order, structures tried, factors and gain against the library and
/// the written controller `design.controller`.
fn check_structure(summary: &serde_json::Value, design: &Design, flags: &[&str]) {
    let name = summary["structure"].as_str().expect("structure is a name");
    let structure = Structure::by_name(name).unwrap_or_else(|| panic!("structure {name:?} is not in the library"));
    // The order is the controller's number of poles.
    assert_eq!(summary["order"], design.controller.den.degree(), "{summary}");
    assert_eq!(summary["order"], structure.order(), "{summary}");
    // `auto` tries the library simplest first: every structure before the design's is tried
    // (without a design, or a dearer one), the design's own among them, and the design is the
    // cheapest verified one of the list; a structure given by name is the only one tried.
    let tried = summary["tried"].as_array().unwrap();
    let names: Vec<&str> = tried.iter().map(|t| t["structure"].as_str().unwrap()).collect();
    let position = LIBRARY.iter().position(|s| s.name == name).unwrap();
    match flags.iter().position(|&f| f == "--structure").map(|i| flags[i + 1]) {
        None | Some("auto") => {
            assert_eq!(names[..=position], LIBRARY[..=position].iter().map(|s| s.name).collect::<Vec<_>>(), "{summary}")
        }
        Some(given) => {
            assert_eq!(name, given, "{summary}");
            assert_eq!(names, [given], "{summary}");
        }
    }
    let cost = summary["cost"].as_f64().unwrap();
    for t in tried {
        assert!(t["searches"].as_u64().unwrap() >= 1, "{t}");
        match t["cost"].as_f64() {
            Some(c) => assert!(c >= cost, "{} costs {c}, less than the design's {cost}: {summary}", t["structure"]),
            None => assert!(t["structure"] != name, "{summary}"),
        }
    }
    // One entry per factor of the structure, with its variables by name, each a positive
    // frequency (rad/s) or damping.
    let factors = summary["factors"].as_array().unwrap();
    assert_eq!(factors.len(), structure.factors.len(), "{summary}");
    for (entry, factor) in factors.iter().zip(structure.factors) {
        assert_eq!(entry["factor"], factor.name(), "{summary}");
        let values = entry["values"].as_object().unwrap();
        let names: Vec<&str> = factor.variables().iter().map(|v| v.name()).collect();
        let mut keys: Vec<&str> = values.keys().map(String::as_str).collect();
        let mut expected = names.clone();
        keys.sort_unstable();
        expected.sort_unstable();
        assert_eq!(keys, expected, "{}: {summary}", factor.name());
        for (n, v) in values {
            let v = v.as_f64().unwrap();
            assert!(v.is_finite() && v > 0.0, "{} {n} = {v}", factor.name());
        }
    }
    // K = k * (factors of unit DC gain) / s: k is the limit of s K(s) at s = 0, the ratio of the
    // numerator's constant to the denominator's s coefficient.
    let gain = summary["gain"].as_f64().unwrap();
    let (num, den) = (design.controller.num.coeffs(), design.controller.den.coeffs());
    let dc = num[num.len() - 1] / den[den.len() - 2];
    assert!(gain > 0.0 && (gain / dc - 1.0).abs() < 1e-9, "gain {gain}, s K(s) at 0: {dc}");
    // The search ran: at least its first population was scored.
    let (generations, evaluations) =
        (summary["generations"].as_u64().unwrap(), summary["evaluations"].as_u64().unwrap());
    assert!(evaluations >= 1 && evaluations >= generations, "{summary}");
    assert!(summary["witnesses"].as_u64().is_some(), "{summary}");
}

/// `cost` is the cost of feedback of the summary's controller, computed here from its
/// coefficients and the nominal plant of `uncertainty`: the peak of |K(jw)| from the nominal
/// loop's crossover on, the limit at infinite frequency included; `paper_cost` is the paper's K's
/// on the paper's plant, the ratio of its leading coefficients (its gain rises past the crossover).
fn check_cost(summary: &serde_json::Value, uncertainty: &UncertaintyBox) {
    let (num, den) = (floats(&summary["controller"]["num"]), floats(&summary["controller"]["den"]));
    let want = cost_of_feedback(&num, &den, uncertainty);
    let cost = summary["cost"].as_f64().unwrap();
    assert!((cost / want - 1.0).abs() < 1e-3, "cost {cost}, the controller's peak above crossover {want}");
    let paper = 4.9778e-5 * 130.0 * 0.0623 / 0.1295;
    let paper_cost = summary["paper_cost"].as_f64().unwrap();
    assert!((paper_cost / paper - 1.0).abs() < 1e-3, "paper_cost {paper_cost}, want {paper}");
}

/// `|p(jw)|` of coefficients `c` in descending powers of s (Horner in complex arithmetic).
fn magnitude_at(c: &[f64], w: f64) -> f64 {
    let (re, im) = c.iter().fold((0.0, 0.0), |(re, im), &a| (a - im * w, re * w));
    re.hypot(im)
}

/// The cost of feedback of the proper controller `num/den` (descending powers of s) on the
/// nominal plant of `uncertainty`: the peak of `|K(jw)|` over 1e-5..1e5 rad/s (2000 points a
/// decade) from the first frequency where `|G0 K| <= 1`, and the ratio of the leading
/// coefficients where the degrees are equal.
fn cost_of_feedback(num: &[f64], den: &[f64], uncertainty: &UncertaintyBox) -> f64 {
    let g0 = uncertainty.nominal();
    let n = 20_001;
    let (mag, loop_gain): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| 10f64.powf(-5.0 + 10.0 * i as f64 / (n - 1) as f64))
        .map(|w| {
            let k = magnitude_at(num, w) / magnitude_at(den, w);
            (k, k * g0.freqresp(w).norm())
        })
        .unzip();
    let crossover = loop_gain.iter().position(|&l| l <= 1.0).unwrap_or(n - 1);
    let limit = if num.len() == den.len() { (num[0] / den[0]).abs() } else { 0.0 };
    mag[crossover..].iter().copied().fold(limit, f64::max)
}

#[test]
fn the_papers_actuator_gets_a_design_that_meets_every_spec() {
    let dir = scratch("paper");
    let (summary, analysis) = design_and_verify(&dir, None, &[]);
    // Better than the paper's own design, which reaches |T| = 1.4523 on this grid.
    let worst_m = analysis["worst_m"].as_f64().unwrap();
    assert!(worst_m <= 1.4, "{worst_m}");
    // The stages are timed.
    for stage in ["templates", "bounds", "shaping", "prefilter", "verify"] {
        assert!(summary["timings"][stage].as_f64().unwrap() >= 0.0, "{stage}");
    }
    // The prefilter reserves are tried smallest first, and the smallest serves this plant.
    assert_eq!(summary["reserve"], 0.05, "{summary}");
    // No dearer than the design of the engine before the structure library (2.82e-3 V/N), and
    // cheaper than the paper's K.
    let cost = summary["cost"].as_f64().unwrap();
    assert!(cost <= 2.82e-3 && cost < summary["paper_cost"].as_f64().unwrap(), "{summary}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_structure_given_by_name_is_the_one_designed() {
    let dir = scratch("pdd2");
    let (summary, _) = design_and_verify(&dir, None, &["--structure", "pdd2"]);
    assert_eq!(summary["structure"], "pdd2", "{summary}");
    assert_eq!(summary["order"], 2, "{summary}");
    let factors: Vec<&str> =
        summary["factors"].as_array().unwrap().iter().map(|f| f["factor"].as_str().unwrap()).collect();
    assert_eq!(factors, ["integrator", "zero pair", "real pole"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `qft design --json --out DIR/NAME.json` with `flags`, expecting success; the design file's bytes.
fn design_bytes(dir: &Path, name: &str, flags: &[&str]) -> Vec<u8> {
    let out = dir.join(format!("{name}.json"));
    let mut args = vec!["design", "--json", "--out", out.to_str().unwrap()];
    args.extend(flags);
    qft_json(&args);
    std::fs::read(&out).unwrap()
}

#[test]
fn the_same_seed_gives_the_same_design_byte_for_byte() {
    let dir = scratch("seed");
    // A design of another seed meets every spec too.
    design_and_verify(&dir, None, &["--seed", "7"]);
    let first = std::fs::read(dir.join("design.json")).unwrap();
    let second = design_bytes(&dir, "again", &["--seed", "7"]);
    assert!(first == second, "two runs with --seed 7 wrote different designs");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_design_does_not_depend_on_the_thread_count() {
    let dir = scratch("threads");
    let one = design_bytes(&dir, "one", &["--threads", "1"]);
    let default = design_bytes(&dir, "default", &[]);
    assert!(one == default, "--threads 1 and the default thread count wrote different designs");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_stiffer_environment_gets_a_design_that_meets_every_spec() {
    design_for_the_paper_with("stiff", "ke", 200e3, 150e3, 250e3);
}

#[test]
fn a_stiffer_fluid_gets_a_design_that_meets_every_spec() {
    // Less trapped volume or a stiffer oil: C = V0/beta over 1e-11..2e-11 m^3/Pa instead of 3e-11.
    design_for_the_paper_with("fluid", "C", 1.5e-11, 1e-11, 2e-11);
}

#[test]
fn a_wider_valve_gain_uncertainty_gets_a_design_that_meets_every_spec() {
    // ksp 0.00105..0.00135 m/V (+-12.5%, the paper's +-8.3%). The reserve is whichever of the
    // engine's the loop and the prefilter fit in, checked by design_and_verify.
    design_for_the_paper_with("valve", "ksp", 0.0012, 0.00105, 0.00135);
}

/// Designs for the paper's actuator with `param`'s table replaced (in a scratch folder `name`,
/// removed afterwards) and verifies the design ([`design_and_verify`]); returns the summary.
fn design_for_the_paper_with(name: &str, param: &str, nominal: f64, min: f64, max: f64) -> serde_json::Value {
    let dir = scratch(name);
    let plant = dir.join(format!("{name}.toml"));
    std::fs::write(&plant, plant_with(param, nominal, min, max)).unwrap();
    let (summary, _) = design_and_verify(&dir, Some(&plant), &[]);
    std::fs::remove_dir_all(&dir).unwrap();
    summary
}

/// Runs `qft` expecting exit status `code`, one message line containing every one of `needles`,
/// no panic, and no design file written; the message.
fn refused(args: &[&str], code: i32, needles: &[&str], out: &Path) -> String {
    let stderr = refused_with(args, code, needles, out);
    assert_eq!(stderr.trim_end().lines().count(), 1, "one message expected: {stderr}");
    stderr
}

/// Runs `qft` expecting exit status `code`, a message containing every one of `needles`, no
/// panic, and no design file written; the message.
fn refused_with(args: &[&str], code: i32, needles: &[&str], out: &Path) -> String {
    let result = qft(args);
    let stderr = String::from_utf8_lossy(&result.stderr).to_string();
    assert_eq!(result.status.code(), Some(code), "qft {args:?}: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "qft {args:?}: message lacks {needle:?}: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "qft {args:?} wrote {}", out.display());
    stderr
}

/// A `--structure` value the library lacks: refused by the argument parser with exit status 2,
/// naming the value and every possible one.
fn unknown_structure(name: &str, out: &Path) {
    let bad = format!("invalid value '{name}' for '--structure");
    let mut needles = vec![bad.as_str(), "possible values", "auto"];
    needles.extend(LIBRARY.iter().map(|s| s.name));
    refused_with(&["design", "--structure", name, "--out", out.to_str().unwrap()], 2, &needles, out);
}

/// Where the whole budget was spent: a larger one, or a richer structure.
const SPENT: &str = "the whole budget was spent: give a larger --budget or a richer structure";

/// The message of a search that found no design with the structures `tried` (in order): the
/// closest candidate (one of them), what it misses where, the structures tried, and the
/// `advice` (a larger budget only where the budget ran out), never a looser spec.
fn no_design_found(args: &[&str], tried: &[&str], advice: &str, out: &Path) {
    let list = format!("; tried {} in ", tried.join(", "));
    let needles = [" misses the ", " bound at ", " rad/s by ", list.as_str(), advice];
    let stderr = refused(args, 1, &needles, out);
    let prefix = "qft: design failed: no design found: the closest candidate (";
    assert!(stderr.starts_with(prefix), "{stderr}");
    let closest = &stderr[prefix.len()..stderr.find(") misses the ").unwrap()];
    assert!(tried.contains(&closest), "closest candidate {closest:?} was not tried: {stderr}");
    assert!(!stderr.contains("loosen"), "qft {args:?}: {stderr}");
}

#[test]
fn infeasible_specs_and_failed_searches_exit_1_naming_the_frequency_and_the_bound() {
    let dir = scratch("infeasible");
    let out = dir.join("never.json");
    let o = out.to_str().unwrap();
    let every: Vec<&str> = LIBRARY.iter().map(|s| s.name).collect();
    // M = 1.01: every loop value far enough from -1 (the M-circle reaches |L| = 101) meets the
    // bounds at each design frequency, as for M = 1.0, so the specs are not shown infeasible;
    // no structure of the library is found to meet them, and the message says so.
    no_design_found(&["design", "--m", "1.01", "--budget", "20000", "--out", o], &every, SPENT, &out);
    // M = 0.9: |T| <= 0.9 needs a loop gain below about 19 dB, the tracking spread at 0.01 rad/s
    // far more; no controller of any structure meets both, and the message says so.
    refused(
        &["design", "--m", "0.9", "--out", o],
        1,
        &["at 0.01 rad/s", "robust tracking", "robust stability", "no controller of any structure"],
        &out,
    );
    // Bu = Bl: no spread at all is allowed, narrower than the plant spread at every frequency;
    // the first design frequency is named, and the specs, not the structure, are the obstacle.
    let mut specs: serde_json::Value = serde_json::from_str(&Design::paper().to_json()).unwrap();
    specs["specs"]["upper"] = specs["specs"]["lower"].clone();
    let path = dir.join("narrow.json");
    std::fs::write(&path, specs.to_string()).unwrap();
    let stderr = refused(
        &["design", "--specs", path.to_str().unwrap(), "--out", o],
        1,
        &["at 0.01 rad/s", "robust tracking"],
        &out,
    );
    assert!(!stderr.contains("the specs are not the obstacle"), "specs no controller can meet: {stderr}");
    // The integrator alone cannot keep |T| <= 1.4 for the paper's actuator.
    // Its search has no variable to restart from: the budget does not stop it.
    let converged = "every search converged before the budget ran out: give a richer structure";
    no_design_found(&["design", "--structure", "integrator", "--out", o], &["integrator"], converged, &out);
    // A valve gain known only within two decades either side (ksp 1.2e-5..0.12 m/V): no
    // structure of the library serves it; every one is tried, simplest first.
    let plant = dir.join("valve.toml");
    std::fs::write(&plant, plant_with("ksp", 0.0012, 1.2e-5, 0.12)).unwrap();
    no_design_found(
        &["design", "--plant", plant.to_str().unwrap(), "--budget", "20000", "--out", o],
        &every,
        SPENT,
        &out,
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flags_and_files_exit_2() {
    let dir = scratch("bad");
    let out = dir.join("never.json");
    let o = out.to_str().unwrap();
    refused(&["design", "--grid", "0", "--out", o], 2, &["--grid 0"], &out);
    refused(&["design", "--m=-1", "--out", o], 2, &["--m -1"], &out);
    // Structures are the library's: PID (improper) is not one.
    unknown_structure("lqr", &out);
    unknown_structure("pid", &out);
    unknown_structure("nope", &out);
    for budget in [&["--budget", "0"][..], &["--budget=-1"], &["--budget", "1999"]] {
        let args: Vec<&str> = ["design"].iter().chain(budget).chain(&["--out", o]).copied().collect();
        refused(&args, 2, &["--budget", "at least 2000 score evaluations"], &out);
    }
    // The budget counts evaluations: a number of seconds is not one.
    for budget in ["inf", "NaN", "1.5"] {
        refused_with(&["design", "--budget", budget, "--out", o], 2, &["--budget <EVALUATIONS>"], &out);
    }
    for limit in [&["--time-limit", "0"][..], &["--time-limit=-1"], &["--time-limit", "inf"], &["--time-limit", "NaN"]]
    {
        let args: Vec<&str> = ["design"].iter().chain(limit).chain(&["--out", o]).copied().collect();
        refused(&args, 2, &["--time-limit", "greater than 0"], &out);
    }
    refused(&["design", "--threads", "0", "--out", o], 2, &["--threads 0", "1 to 1024"], &out);
    refused(&["design", "--threads", "1025", "--out", o], 2, &["--threads 1025", "1 to 1024"], &out);
    refused(&["design", "--plant", "/nonexistent/plant.toml", "--out", o], 2, &["/nonexistent/plant.toml"], &out);
    let plant = UncertaintyBox::paper().to_toml().replacen("min = 5e4", "min = 2e5", 1);
    let path = dir.join("minmax.toml");
    std::fs::write(&path, plant).unwrap();
    refused(&["design", "--plant", path.to_str().unwrap(), "--out", o], 2, &["`ke`", "min", "max"], &out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_negative_budget_as_its_own_argument_is_refused_naming_budget() {
    // `--budget -1`, as a user types it (not `--budget=-1`): refused with exit status 2 and a
    // message naming the flag, not taken for an unknown option `-1`.
    let dir = scratch("budget");
    let out = dir.join("never.json");
    refused_with(&["design", "--budget", "-1", "--out", out.to_str().unwrap()], 2, &["--budget"], &out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_reproduction_report_gives_every_figure_with_a_verdict() {
    let r = qft_json(&["paper", "--json"]);
    let figures = r["figures"].as_array().unwrap();
    let verdict = |prefix: &str| -> Vec<bool> {
        figures
            .iter()
            .filter(|f| f["item"].as_str().unwrap().starts_with(prefix))
            .map(|f| f["agrees"].as_bool().unwrap())
            .collect()
    };
    // Tables 2, 3 and 4 (with its columns read the right way round) and the template reproduce.
    assert_eq!(verdict("Table 2"), vec![true; 20]);
    assert_eq!(verdict("Table 3"), vec![true; 20]);
    assert_eq!(verdict("Table 4"), vec![true; 20]);
    assert_eq!(verdict("template at 5 rad/s"), vec![true; 4]);
    // The non-convex boundary never exceeds the convex hull, at every design frequency.
    let outlines = r["templates"].as_array().unwrap();
    assert_eq!(outlines.len(), 10);
    for t in outlines {
        let (hull, boundary) = (t["hull_area"].as_f64().unwrap(), t["boundary_area"].as_f64().unwrap());
        assert!(boundary > 0.0 && boundary <= hull, "{t}");
        assert_eq!(t["plants"], 59049);
    }
    // V_inf: the spread differs, the rise above nominal is the paper's 11.03 dB.
    assert_eq!(verdict("V_inf: high-frequency spread"), vec![false]);
    assert_eq!(verdict("V_inf read as the rise"), vec![true]);
    // Crossover and bandwidth of the printed K differ from the paper's; its design misses M on the
    // full grid and |Bl| at 5 rad/s, and meets M on the 3^5 subset.
    assert_eq!(verdict("nominal crossover"), vec![false]);
    assert_eq!(verdict("nominal bandwidth"), vec![false]);
    assert_eq!(verdict("worst |L/(1+L)|, paper's K, 3^5"), vec![true]);
    assert_eq!(verdict("worst |L/(1+L)|, paper's K, 3^10"), vec![false]);
    assert_eq!(verdict("min |F T| - |Bl| at 5 rad/s"), vec![false]);
    // k1 of the PDD2 optimum lands within 10 % of the paper's; every k is reported.
    assert_eq!(verdict("PDD2 k1"), vec![true]);
    assert_eq!(verdict("PDD2 k2").len(), 1);
    assert_eq!(verdict("PDD2 k3").len(), 1);
    // PID meets the same bounds (it has more phase lead than the PDD2) but is improper: the
    // report says so rather than echoing the paper's "infeasible".
    assert_eq!(r["pid_infeasible"], false);
    assert!(r["pid"].as_str().unwrap().contains("improper"), "{}", r["pid"]);
    let notes = r["notes"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect::<Vec<_>>().join("\n");
    for needle in ["swapped", "'1, 5'", "units of Ks and Kp", "16.91", "1.4523", "11.03", "PID"] {
        assert!(notes.contains(needle), "notes lack {needle:?}: {notes}");
    }
}
