//! `qft design` and `qft paper` as a user runs them: designs for the paper's actuator and for two
//! other plants (a stiffer environment, a stiffer fluid) that `qft analyze` then finds meeting
//! every spec on the full 3^10 grid; infeasible specs and plants refused with exit status 1
//! naming the frequency and the bound; the reproduction report.

use std::path::{Path, PathBuf};

use e2e::{floats, qft, qft_json};
use models::plant::UncertaintyBox;
use models::qft::design::Design;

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
    for key in ["tracking_met", "within_bounds", "stability_met"] {
        assert_eq!(analysis[key], true, "{key}: {analysis}");
    }
    assert_eq!(analysis["unstable"], 0);
    // The program's summary is the same analysis.
    assert_eq!(summary["analysis"]["worst_m"], analysis["worst_m"]);
    // The prefilter keeps unit DC gain and is stable and minimum phase.
    assert!((design.prefilter.dcgain() - 1.0).abs() < 1e-9);
    for r in design.prefilter.poles().unwrap().iter().chain(&design.prefilter.zeros().unwrap()) {
        assert!(r.re < 0.0, "prefilter root {r}");
    }
    assert!(summary["dense_band_excess_db"].as_f64().unwrap() <= 0.0, "{summary}");
    (summary, analysis)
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
    let k = floats(&summary["k"]);
    assert!(k.iter().all(|&x| x > 0.0), "{k:?}");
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
fn a_wider_valve_gain_uncertainty_gets_a_design_with_a_smaller_prefilter_reserve() {
    // ksp 0.00105..0.00135 m/V (+-12.5%, the paper's +-8.3%): the loop cannot be shaped while
    // leaving the prefilter 20% of the allowed spread, but can with 10%.
    let summary = design_for_the_paper_with("valve", "ksp", 0.0012, 0.00105, 0.00135);
    assert_eq!(summary["reserve"], 0.1, "{summary}");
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
/// no panic, and no design file written.
fn refused(args: &[&str], code: i32, needles: &[&str], out: &Path) {
    let result = qft(args);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(code), "qft {args:?}: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "qft {args:?}: message lacks {needle:?}: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one message expected: {stderr}");
    assert!(!out.exists(), "qft {args:?} wrote {}", out.display());
}

#[test]
fn infeasible_specs_exit_1_naming_the_frequency_and_the_bound() {
    let dir = scratch("infeasible");
    let out = dir.join("never.json");
    let o = out.to_str().unwrap();
    // M = 1.01: the loop would have to keep 46 dB away from -1 at every frequency.
    refused(&["design", "--m", "1.01", "--out", o], 1, &["rad/s", "robust stability |L/(1+L)| <= M"], &out);
    // M = 0.9: |T| <= 0.9 needs a loop gain below about 19 dB, the tracking spread at 0.01 rad/s
    // far more; no controller of any structure meets both, and the message says so.
    refused(
        &["design", "--m", "0.9", "--out", o],
        1,
        &["at 0.01 rad/s", "robust tracking", "robust stability", "no controller of any structure"],
        &out,
    );
    // Bu = Bl: no spread at all is allowed, narrower than the plant spread at every frequency;
    // the first design frequency is named.
    let mut specs: serde_json::Value = serde_json::from_str(&Design::paper().to_json()).unwrap();
    specs["specs"]["upper"] = specs["specs"]["lower"].clone();
    let path = dir.join("narrow.json");
    std::fs::write(&path, specs.to_string()).unwrap();
    refused(&["design", "--specs", path.to_str().unwrap(), "--out", o], 1, &["at 0.01 rad/s", "robust tracking"], &out);
    // A valve gain uncertainty of +-25% (ksp 0.0009..0.0015 m/V) is beyond the PDD2 structure with
    // one lead/lag at every prefilter reserve: refused, and no design file written.
    let plant = dir.join("valve.toml");
    std::fs::write(&plant, plant_with("ksp", 0.0012, 0.0009, 0.0015)).unwrap();
    refused(
        &["design", "--plant", plant.to_str().unwrap(), "--out", o],
        1,
        &["rad/s", "robust stability |L/(1+L)| <= M", "a controller of a richer structure is needed"],
        &out,
    );
    // PID is refused: its controllers are improper.
    refused(&["design", "--structure", "pid", "--out", o], 1, &["PID controller is improper"], &out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flags_and_files_exit_2() {
    let dir = scratch("bad");
    let out = dir.join("never.json");
    let o = out.to_str().unwrap();
    refused(&["design", "--grid", "0", "--out", o], 2, &["--grid 0"], &out);
    refused(&["design", "--m=-1", "--out", o], 2, &["--m -1"], &out);
    refused(&["design", "--structure", "lqr", "--out", o], 2, &["--structure lqr", "pdd2 or pid"], &out);
    refused(&["design", "--plant", "/nonexistent/plant.toml", "--out", o], 2, &["/nonexistent/plant.toml"], &out);
    let plant = UncertaintyBox::paper().to_toml().replacen("min = 5e4", "min = 2e5", 1);
    let path = dir.join("minmax.toml");
    std::fs::write(&path, plant).unwrap();
    refused(&["design", "--plant", path.to_str().unwrap(), "--out", o], 2, &["`ke`", "min", "max"], &out);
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
