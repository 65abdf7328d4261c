//! `qft all` as a user runs it: every file from a plant, the exit status of a plant no design
//! can serve, an unwritable output folder, and no half-written files left behind.

use std::path::PathBuf;

use e2e::{qft, qft_json};
use models::plant::UncertaintyBox;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("qft-e2e-all-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// No staging folder or temporary file is left in `dir`.
fn nothing_half_written(dir: &std::path::Path) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        assert!(!name.starts_with('.'), "left behind: {name}");
    }
}

#[test]
fn every_file_from_the_default_plant_and_the_design_verifies() {
    let out = scratch("default");
    let o = qft(&["all", "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    for stage in ["[1/6] design", "[2/6] FMUs", "[3/6] SSP", "[4/6] Modelica", "[5/6] report.html", "[6/6] index.md"] {
        assert!(stderr.contains(stage), "progress lacks {stage}: {stderr}");
    }
    let fmus = e2e::ALL_FMUS.map(|name| format!("{name}.fmu"));
    let others = ["ClosedLoop.ssp", "ClosedLoopNonlinear.ssp", "HydraulicQft/package.mo", "report.html", "index.md"];
    let files: Vec<&str> =
        std::iter::once("design.json").chain(fmus.iter().map(String::as_str)).chain(others).collect();
    for &f in &files {
        let meta = std::fs::metadata(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 0, "{f} is empty");
    }
    nothing_half_written(&out);
    // The written design meets every spec on the full grid, by the analysis command.
    let r = qft_json(&["analyze", "--json", "--design", out.join("design.json").to_str().unwrap()]);
    for key in ["tracking_met", "within_bounds", "m_bound_met"] {
        assert_eq!(r[key], true, "{key}");
    }
    assert_eq!(r["unstable_plants"], 0);
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    for f in files.iter().filter(|f| **f != "index.md") {
        assert!(index.contains(f.split('/').next().unwrap()), "index.md does not mention {f}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_plant_no_design_serves_still_gets_a_report_and_exit_1() {
    let dir = scratch("infeasible");
    // A valve gain known only within two decades either side (ksp 1.2e-5..0.12 m/V, the paper's
    // 0.0011..0.0013) is beyond every structure of the design library.
    let paper = UncertaintyBox::paper().to_toml();
    let text = paper.replacen("min = 1.1e-3", "min = 1.2e-5", 1).replacen("max = 1.3e-3", "max = 1.2e-1", 1);
    assert_ne!(text, paper);
    assert_eq!(UncertaintyBox::from_toml_str(&text).unwrap().range(models::plant::Param::Ksp).min, 1.2e-5);
    let plant = dir.join("valve.toml");
    std::fs::write(&plant, text).unwrap();
    let out = dir.join("out");
    // What an earlier, successful run left must not stay beside the failing run's report.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("design.json"), "{}").unwrap();
    std::fs::write(out.join("notes.txt"), "the user's own file").unwrap();
    let o = qft(&["all", "--plant", plant.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("rad/s"), "the message names no frequency: {stderr}");
    assert!(stderr.contains("no design found"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        report.contains("No design meets the specs") && report.contains("rad/s"),
        "the report does not say what failed"
    );
    assert!(!out.join("design.json").exists(), "a failing run left a design beside its report");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "the user's own file");
    nothing_half_written(&out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_output_folder_that_cannot_be_written_is_named() {
    let dir = scratch("unwritable");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let out = file.join("out");
    let o = qft(&["all", "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(out.to_str().unwrap()), "the folder is not named: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_design_options_reach_the_design_and_the_plant_used_is_written() {
    let out = scratch("options");
    let o = qft(&["all", "--ms", "1.9", "--seed", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let design: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("design.json")).unwrap()).unwrap();
    assert_eq!(design["specs"]["sensitivity"]["weight"]["num"], serde_json::json!([1.9]));
    // The plant written is the one used: here the paper's, read back to the same box.
    let plant = std::fs::read_to_string(out.join("plant.toml")).unwrap();
    assert_eq!(UncertaintyBox::from_toml_str(&plant).unwrap(), UncertaintyBox::paper());
    // The specs are stated where a user of the exports reads them.
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(index.contains("output sensitivity |1/(1+L)| <= Ws for every plant on 0.01..1000 rad/s"), "{index}");
    let r = qft_json(&["analyze", "--json", "--design", out.join("design.json").to_str().unwrap()]);
    assert_eq!(r["sensitivity"]["met"], true, "{}", r["sensitivity"]["worst"]);
    assert!(r["sensitivity"]["worst"].as_f64().unwrap() <= 1.9);
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        report
            .contains("<td>worst |S| over 59049 plants, 0.01..1000 rad/s (output sensitivity |1/(1+L)| &lt;= Ws)</td>"),
        "the report's spec table lacks |S|"
    );
    assert!(report.contains("worst |S| over 59049 plants against its weight"), "the report has no |S| plot");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_given_design_is_exported_as_it_is_and_conflicts_with_the_design_options() {
    let dir = scratch("given");
    let given = dir.join("paper.json");
    std::fs::write(&given, models::qft::design::Design::paper().to_json()).unwrap();
    let out = dir.join("out");
    let o = qft(&["all", "--design", given.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(!stderr.contains("[1/6] design"), "designed although a design was given: {stderr}");
    assert_eq!(std::fs::read_to_string(out.join("design.json")).unwrap(), std::fs::read_to_string(&given).unwrap());
    let o = qft(&["all", "--design", given.to_str().unwrap(), "--ms", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cannot be used with"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_plant_template_is_the_paper_plant_with_comments() {
    let dir = scratch("template");
    let file = dir.join("plant.toml");
    let o = qft(&["plant", "--template", "--out", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(UncertaintyBox::from_toml_str(&text).unwrap(), UncertaintyBox::paper());
    for p in models::plant::Param::ALL {
        assert!(text.contains(&format!("# {}\n[{}]", p.description(), p.name())), "{}", p.name());
    }
    assert!(text.starts_with("# hydraulic-qft plant file"), "{text}");
    // Without --out it goes to standard output, the same text.
    assert_eq!(String::from_utf8(qft(&["plant", "--template"]).stdout).unwrap(), text);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_scaled_plant_file_reads_back_as_the_scaled_box_and_a_bad_scale_names_the_fix() {
    let dir = scratch("scale");
    let (full, half) = (dir.join("full.toml"), dir.join("half.toml"));
    assert!(qft(&["plant", "--template", "--out", full.to_str().unwrap()]).status.success());
    let o = qft(&["plant", "--scale", "0.5", "--plant", full.to_str().unwrap(), "--out", half.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The paper's tau of 30..40 ms about 35 ms becomes 32.5..37.5 ms; the file reads back as
    // the box the library scales.
    let read = UncertaintyBox::from_file(&half).unwrap();
    assert_eq!(read, UncertaintyBox::paper().scaled(0.5).unwrap());
    let tau = read.range(models::plant::Param::Tau);
    assert!((tau.min - 0.0325).abs() < 1e-15 && (tau.max - 0.0375).abs() < 1e-15, "{tau:?}");
    for (scale, says) in [("-1", "give a finite number of at least 0"), ("2", "parameter `Kp`: field `min`")] {
        let o = qft(&["plant", "--scale", scale]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&format!("scaled by {scale}: ")) && stderr.contains(says), "{stderr}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
