//! `qft campaign` as a user runs it: the closed loop co-simulated through the exported FMUs for
//! each sample of the plan must give the figures of the continuous-time loop of the same plant
//! (`qft step --plant`, with the sample as the plant's nominal; the nonlinear one exactly); the plan
//! holds the Latin hypercube samples and the 1024 vertices; the figures do not depend on the
//! number of threads; bad flags are refused naming the flag.

use std::path::{Path, PathBuf};

use e2e::{floats, qft, qft_json};
use models::plant::{Param, UncertaintyBox};
use models::step_info::StepInfo;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("qft-e2e-campaign-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `qft campaign args --out dir`, failing the test on a non-zero exit status.
fn campaign(dir: &Path, args: &[&str]) {
    let mut all = vec!["campaign", "--out", dir.to_str().unwrap()];
    all.extend(args);
    let out = qft(&all);
    assert!(out.status.success(), "qft {all:?} failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// The rows of a CSV file with a header: `(header, rows of fields)`.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    (lines.next().expect("a header"), lines.collect())
}

/// The ten parameter values of a row (columns 2..12).
fn values(row: &[String]) -> [f64; 10] {
    std::array::from_fn(|j| row[2 + j].parse().unwrap())
}

/// The figures of a row (columns 12..16).
fn figures(row: &[String]) -> [f64; 4] {
    std::array::from_fn(|j| row[12 + j].parse().unwrap())
}

/// The paper's plant file with `values` as the nominal plant (ranges unchanged).
fn plant_at(values: &[f64; 10], path: &Path) {
    let a = UncertaintyBox::paper();
    let text: String = Param::ALL
        .iter()
        .zip(values)
        .map(|(p, v)| {
            let r = a.range(*p);
            format!(
                "[{}]\nnominal = {v:e}\nmin = {:e}\nmax = {:e}\nunit = \"{}\"\n\n",
                p.name(),
                r.min,
                r.max,
                p.unit()
            )
        })
        .collect();
    std::fs::write(path, text).unwrap();
}

/// The continuous loop of the plant `values` from `qft step`: its samples and figures.
struct Continuous {
    t: Vec<f64>,
    force: Vec<f64>,
    info: StepInfo,
}

impl Continuous {
    fn of(values: &[f64; 10], dir: &Path, nonlinear: bool) -> Continuous {
        let plant = dir.join("sample.toml");
        plant_at(values, &plant);
        let mut args = vec!["step", "--json", "--plant", plant.to_str().unwrap()];
        if nonlinear {
            args.push("--nonlinear");
        }
        let r = qft_json(&args);
        let (t, force) = (floats(&r["t"]), floats(&r["F"]));
        let info = StepInfo::of(&t, &force, 1000.0);
        Continuous { t, force, info }
    }

    /// The first sample time with the force at or above `level` newtons.
    fn first_at(&self, level: f64) -> f64 {
        self.t[self.force.iter().position(|&f| f >= level).expect("the response reaches the level")]
    }

    /// How far a crossing time near `at` moves when the response moves by `dy` newtons: `dy` over
    /// the response's slope there (its least over the neighbouring samples), plus one sample for
    /// the quantisation of the crossing to the sample times.
    fn time_tolerance(&self, at: f64, dy: f64) -> f64 {
        let dt = self.t[1] - self.t[0];
        let k = ((at / dt).round() as usize).clamp(2, self.t.len() - 3);
        let slope =
            (k - 2..k + 2).map(|i| ((self.force[i + 1] - self.force[i]) / dt).abs()).fold(f64::INFINITY, f64::min);
        dt + dy / slope
    }
}

/// Co-simulated and continuous figures agree when the two responses differ by at most `pct` % of
/// the 1000 N step (the 1 ms loop through the FMUs differs from the continuous one by about
/// 0.12%, DESIGN.md): overshoot within `pct` percentage points, steady-state error within `pct` %
/// of the step, rise and settling times within what a `pct` % shift of the response moves them.
fn assert_agree(row: &[String], c: &Continuous, pct: f64) {
    let [overshoot, rise, settling, error] = figures(row);
    let dy = pct * 10.0;
    let what = format!("sample {}: campaign {:?} vs qft step {:?}", row[0], figures(row), c.info);
    // The rise time is the difference of the 10% and the 90% crossings.
    let rise_tol = c.time_tolerance(c.first_at(100.0), dy) + c.time_tolerance(c.first_at(900.0), dy);
    assert!((overshoot - c.info.overshoot_pct).abs() < pct, "overshoot: {what}");
    assert!((error - c.info.steady_state_error).abs() < dy, "steady-state error: {what}");
    assert!((rise - c.info.rise_time).abs() <= rise_tol, "rise time (within {rise_tol} s): {what}");
    let settling_tol = c.time_tolerance(c.info.settling_time, dy);
    assert!((settling - c.info.settling_time).abs() <= settling_tol, "settling time (within {settling_tol} s): {what}");
}

#[test]
fn vertices_through_the_fmus_match_the_continuous_loop_of_the_same_plant() {
    let dir = scratch("vertices");
    campaign(&dir, &["--samples", "1"]);
    let (header, rows) = csv(&dir.join("campaign.csv"));
    assert_eq!(
        header.join(","),
        "sample,kind,ke,Ks,Kp,C,d,ma,Ai,Ao,ksp,tau,overshoot_pct,rise_time_s,settling_time_s,steady_state_error_N"
    );
    assert_eq!(rows.len(), 1025);
    assert_eq!(rows.iter().filter(|r| r[1] == "vertex").count(), 1024);
    // Every vertex settles with integral action: the steady-state error is a fraction of a newton.
    for row in &rows {
        let f = figures(row);
        assert!(f.iter().all(|x| x.is_finite()) && f[3].abs() < 1.0, "sample {}: {f:?}", row[0]);
    }
    // The all-min and the all-max corner (vertex 0 and 1023 follow the one LHS sample), and the
    // worst-overshoot row, against the continuous loop of the same plant.
    let worst = rows.iter().max_by(|a, b| figures(a)[0].total_cmp(&figures(b)[0])).unwrap();
    for row in [&rows[1], &rows[1024], worst] {
        assert_agree(row, &Continuous::of(&values(row), &dir, false), 0.15);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nonlinear_samples_equal_the_rust_nonlinear_loop() {
    let dir = scratch("nonlinear");
    campaign(&dir, &["--samples", "2", "--no-vertices", "--nonlinear"]);
    let settings: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(settings["plant_fmu"], "ActuatorNonlinear");
    let (_, rows) = csv(&dir.join("campaign.csv"));
    assert_eq!(rows.len(), 2);
    // `qft step --nonlinear` runs the same compensator and actuator code at the same
    // communication step, the force of each instant fed back at once, as the campaign's loop
    // through the FMUs does: the figures are the same to rounding.
    for row in &rows {
        let c = Continuous::of(&values(row), &dir, true).info;
        let want = [c.overshoot_pct, c.rise_time, c.settling_time, c.steady_state_error];
        for (got, want) in figures(row).iter().zip(want) {
            assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "sample {}: {got} vs {want}", row[0]);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_figures_do_not_depend_on_the_number_of_threads() {
    let (one, many) = (scratch("one-thread"), scratch("threads"));
    campaign(&one, &["--samples", "40", "--no-vertices", "--seed", "3", "--threads", "1"]);
    campaign(&many, &["--samples", "40", "--no-vertices", "--seed", "3", "--threads", "4"]);
    let read = |d: &Path| std::fs::read_to_string(d.join("campaign.csv")).unwrap();
    assert_eq!(read(&one), read(&many));
    for d in [one, many] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn an_end_time_between_steps_runs_to_the_nearest_whole_step() {
    // 1 s at 0.4 s rounds to 3 steps: the FMUs are set up to stop at 1.2 s, not at 1 s.
    let dir = scratch("rounded");
    campaign(&dir, &["--samples", "1", "--no-vertices", "--t-end", "1", "--dt", "0.4"]);
    let (_, rows) = csv(&dir.join("campaign.csv"));
    assert!(figures(&rows[0])[3].is_finite(), "{:?}", rows[0]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plan_only_writes_the_fmus_settings_and_plan_and_simulates_nothing() {
    let dir = scratch("plan");
    campaign(&dir, &["--samples", "5", "--plan-only"]);
    let (header, rows) = csv(&dir.join("plan.csv"));
    assert_eq!(header.len(), 12);
    assert_eq!(rows.len(), 5 + 1024);
    for name in ["QftController", "ActuatorLinear", "ActuatorNonlinear"] {
        assert!(dir.join("fmus").join(format!("{name}.fmu")).is_file(), "{name}.fmu");
    }
    assert!(!dir.join("campaign.csv").exists() && !dir.join("campaign.html").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    let dir = scratch("bad");
    let d = dir.to_str().unwrap();
    for (args, needle) in [
        (vec!["--dt", "0"], "--dt 0"),
        (vec!["--t-end=-1"], "--t-end -1"),
        (vec!["--amplitude", "NaN"], "--amplitude NaN"),
        (vec!["--samples", "0", "--no-vertices"], "--samples 0"),
        (vec!["--threads", "0"], "--threads 0"),
        (vec!["--threads", "5000"], "--threads 5000"),
        (vec!["--t-end", "0.0001"], "--t-end 0.0001"),
        (vec!["--plant", "/nonexistent/plant.toml"], "/nonexistent/plant.toml"),
    ] {
        let mut all = vec!["campaign", "--out", d];
        all.extend(&args);
        let out = qft(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "qft {all:?}: {stderr}");
        assert!(stderr.contains(needle) && !stderr.contains("panicked"), "qft {all:?}: {stderr}");
        assert!(!dir.join("plan.csv").exists(), "qft {all:?} wrote a plan");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
