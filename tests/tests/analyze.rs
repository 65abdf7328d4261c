//! `qft analyze` as a user runs it: the paper's tables reproduced, and bad input refused with
//! exit status 2 and a message that names the field.

use e2e::{floats, qft, qft_json};
use models::paper::{TABLE2, TABLE3};
use models::plant::UncertaintyBox;

fn assert_close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "{what}[{i}]: got {g}, paper {w}, tolerance {tol}");
    }
}

#[test]
fn table_2_and_table_3_through_the_program() {
    let r = qft_json(&["analyze", "--json", "--vary", "ke,Ks,Kp,C,d", "--dense", "200"]);
    assert_eq!(r["plants"], 243);
    assert_close(&floats(&r["frequencies"]), &[0.01, 0.05, 0.1, 0.5, 1.0, 5.0, 10.0, 50.0, 70.0, 100.0], 0.0, "w");
    // Table 2 is printed to four decimals: half a unit in the last place.
    assert_close(&floats(&r["upper_db"]), &TABLE2.map(|t| t.0), 0.5e-4, "Bu");
    assert_close(&floats(&r["lower_db"]), &TABLE2.map(|t| t.1), 0.5e-4, "Bl");
    assert_close(&floats(&r["cl_max_db"]), &TABLE3.map(|t| t.0), 0.01, "Table 3 max");
    assert_close(&floats(&r["cl_min_db"]), &TABLE3.map(|t| t.1), 0.01, "Table 3 min");
    assert_eq!(r["tracking_met"], true);
}

#[test]
fn full_grid_reports_the_papers_design_as_it_is() {
    let r = qft_json(&["analyze", "--json"]);
    assert_eq!(r["plants"], 59049);
    assert_eq!(r["dense"], 2000);
    // DESIGN.md: the nominal loop crosses 0 dB near 17.1 rad/s (paper 16.91) and the nominal
    // closed loop's -3 dB bandwidth is near 27.0 rad/s (paper 28.21).
    let crossover = r["crossover_rad_s"].as_f64().unwrap();
    let bandwidth = r["bandwidth_rad_s"].as_f64().unwrap();
    assert!((crossover - 17.1).abs() < 0.1, "crossover {crossover}");
    assert!((bandwidth - 27.0).abs() < 0.1, "bandwidth {bandwidth}");
    assert_eq!(r["unstable_plants"], 0);
    // Over all ten parameters the paper's K leaves the M = 1.4 circle slightly: the paper checked
    // its design on the 3^5 set only. The analysis must say so, not hide it.
    let worst_m = r["worst_m"].as_f64().unwrap();
    assert!(worst_m > 1.4 && worst_m < 1.5, "worst_m {worst_m}");
    assert_eq!(r["m_bound_met"], false);
}

#[test]
fn an_explicit_plant_file_gives_the_same_result_as_the_default() {
    let dir = std::env::temp_dir().join(format!("qft-e2e-plant-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("paper.toml");
    std::fs::write(&path, UncertaintyBox::paper().to_toml()).unwrap();
    let args = ["analyze", "--json", "--vary", "ke,C,tau", "--dense", "300"];
    let default = qft_json(&args);
    let mut with_file = args.to_vec();
    with_file.extend(["--plant", path.to_str().unwrap()]);
    assert_eq!(qft_json(&with_file), default);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `qft` expecting exit status 2 and a message containing every one of `needles`.
fn refused(args: &[&str], needles: &[&str]) {
    let out = qft(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "qft {args:?}: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "qft {args:?}: message lacks {needle:?}: {stderr}");
    }
    assert!(!stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one message expected: {stderr}");
}

#[test]
fn bad_flags_and_files_exit_2_naming_the_field() {
    let dir = std::env::temp_dir().join(format!("qft-e2e-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    refused(&["analyze", "--vary", "ke,foo"], &["`foo`", "ke, Ks, Kp, C, d, ma, Ai, Ao, ksp, tau"]);
    refused(&["analyze", "--points", "0"], &["--points 0"]);
    refused(&["analyze", "--dense", "1"], &["--dense 1"]);
    refused(&["analyze", "--plant", "/nonexistent/plant.toml"], &["/nonexistent/plant.toml"]);

    let plant = UncertaintyBox::paper().to_toml().replacen("min = 5e4", "min = 2e5", 1);
    refused(&["analyze", "--plant", &write("minmax.toml", &plant)], &["`ke`", "min", "max"]);
    let plant = UncertaintyBox::paper().to_toml().replacen("nominal = 2e1", "nominal = nan", 1);
    refused(&["analyze", "--plant", &write("nan.toml", &plant)], &["`ma`", "`nominal`", "NaN"]);

    let design: serde_json::Value = serde_json::from_str(&models::qft::design::Design::paper().to_json()).unwrap();
    let mut improper = design.clone();
    improper["controller"]["num"] = serde_json::json!([1.0, 0.0, 0.0, 0.0, 0.0]);
    refused(&["analyze", "--design", &write("improper.json", &improper.to_string())], &["controller", "improper"]);
    let huge = design.to_string().replacen("0.004", "1e999", 1);
    refused(&["analyze", "--design", &write("huge.json", &huge)], &["design file"]);
    let mut unknown = design.clone();
    unknown["gain"] = serde_json::json!(1.0);
    refused(&["analyze", "--design", &write("unknown.json", &unknown.to_string())], &["unknown field `gain`"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
