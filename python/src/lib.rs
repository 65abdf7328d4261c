//! `hydraulic_qft._core`: the functions the Python package `hydraulic_qft` wraps, over the same
//! `models` core as the `qft` program. Each takes and returns what the command line does (file
//! paths, JSON text), so that the Python results are the program's, key for key; the wrappers in
//! `hydraulic_qft/__init__.py` turn the JSON into dicts and numpy arrays. Every error is a
//! `ValueError` naming the field, never a crash.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use models::plant::{Param, UncertaintyBox, grid};
use models::qft::analysis::{analyze as analyze_design, dense_grid};
use models::qft::design::Design;
use models::qft::engine::{self, Choice, Options};
use models::qft::specs::{Weighted, WeightedSpec};
use models::qft::structures::Structure;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The plant box of `plant`: a TOML file, or the paper's actuator for `None`.
fn uncertainty(plant: Option<&str>) -> PyResult<UncertaintyBox> {
    match plant {
        None => Ok(UncertaintyBox::paper()),
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| value_error(format!("plant file {path}: {e}")))?;
            UncertaintyBox::from_toml_str(&text).map_err(value_error)
        }
    }
}

/// The design `design`: `"paper"` or a design JSON file.
fn design_of(design: &str) -> PyResult<Design> {
    if design == "paper" { Ok(Design::paper()) } else { Design::from_file(design.as_ref()).map_err(value_error) }
}

/// `qft analyze --json`: the robust analysis of `design` over the plant grid, as JSON text.
#[pyfunction]
#[pyo3(signature = (plant, design, vary, points, dense))]
fn analyze(plant: Option<&str>, design: &str, vary: Option<&str>, points: usize, dense: usize) -> PyResult<String> {
    if !(2..=1_000_000).contains(&dense) {
        return Err(value_error(format!("dense = {dense}: give 2 to 1000000 frequencies")));
    }
    let d = design_of(design)?;
    let u = uncertainty(plant)?;
    let params = match vary {
        None => Param::ALL.to_vec(),
        Some(list) => Param::parse_list(list).map_err(value_error)?,
    };
    let plants = grid(&u, &params, points).map_err(value_error)?;
    let a = analyze_design(&plants, &u.nominal(), &d, &dense_grid(dense));
    Ok(serde_json::to_string(&a).expect("an analysis serialises"))
}

/// `qft design`: the design JSON text and a JSON summary of how it was made, or a `ValueError`
/// saying why no design meets the specs.
#[pyfunction]
#[pyo3(signature = (plant, specs, m, ms, structure, seed))]
fn design(
    plant: Option<&str>,
    specs: &str,
    m: Option<f64>,
    ms: Option<f64>,
    structure: &str,
    seed: u64,
) -> PyResult<(String, String)> {
    let u = uncertainty(plant)?;
    let mut s = design_of(specs)?.specs;
    if let Some(m) = m {
        if !(m.is_finite() && m > 0.0) {
            return Err(value_error(format!("m = {m}: give a finite bound on |L/(1+L)| greater than 0")));
        }
        s.m = m;
    }
    if let Some(ms) = ms {
        if !(ms.is_finite() && ms > 0.0) {
            return Err(value_error(format!("ms = {ms}: give a finite bound on |1/(1+L)| greater than 0")));
        }
        s = s.with(WeightedSpec::peak(Weighted::Sensitivity, ms));
    }
    let choice = match structure {
        "auto" => Choice::Auto,
        name => Choice::One(Structure::by_name(name).ok_or_else(|| {
            let names: Vec<&str> = models::qft::structures::LIBRARY.iter().map(|s| s.name).collect();
            value_error(format!("structure = {name:?}: give \"auto\" or one of {}", names.join(", ")))
        })?),
    };
    let o = engine::design(&u, &s, &Options { structure: choice, seed, ..Options::default() }).map_err(value_error)?;
    let outcome = serde_json::json!({
        "structure": o.structure.name,
        "order": o.structure.order(),
        "tried": o.tried,
        "gain": o.gain,
        "cost": o.cost,
        "reserve": o.reserve,
        "generations": o.generations,
        "evaluations": o.evaluations,
        "analysis": o.analysis,
    });
    Ok((o.design.to_json(), outcome.to_string()))
}

/// `qft step --json [--nonlinear]`: time and force of the nominal closed loop `F T` (or the
/// force deviation of the loop around the nonlinear actuator) for a reference step of
/// `amplitude` N.
#[pyfunction]
#[pyo3(signature = (design, plant, amplitude, t_end, dt, nonlinear))]
fn step(
    design: &str,
    plant: Option<&str>,
    amplitude: f64,
    t_end: f64,
    dt: f64,
    nonlinear: bool,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    if !amplitude.is_finite() {
        return Err(value_error(format!("amplitude = {amplitude}: give a finite force in N")));
    }
    for (name, v) in [("t_end", t_end), ("dt", dt)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(value_error(format!("{name} = {v}: give a finite time in s greater than 0")));
        }
    }
    if t_end / dt > 1e7 {
        return Err(value_error(format!("t_end / dt = {}: give at most 1e7 samples", t_end / dt)));
    }
    let d = design_of(design)?;
    let p = uncertainty(plant)?.nominal();
    let run = if nonlinear {
        exporter::step::nonlinear(&d, &p, amplitude, (t_end / dt).round() as usize, dt)
    } else {
        exporter::step::linear(&d, &p, amplitude, t_end, dt)
    };
    run.map_err(value_error)
}

/// The plant file `plant` (None: the paper's) checked and written back in the format `qft`
/// writes, with its ranges as JSON (`{name: {nominal, min, max, unit}}`).
#[pyfunction]
#[pyo3(signature = (plant))]
fn plant(plant: Option<&str>) -> PyResult<(String, String)> {
    let u = uncertainty(plant)?;
    let ranges: serde_json::Map<String, serde_json::Value> = Param::ALL
        .iter()
        .map(|&p| {
            let r = u.range(p);
            let entry = serde_json::json!({"nominal": r.nominal, "min": r.min, "max": r.max, "unit": p.unit()});
            (p.name().to_string(), entry)
        })
        .collect();
    Ok((u.to_toml(), serde_json::Value::Object(ranges).to_string()))
}

/// The design `design` ("paper" or a design JSON file) as the design JSON text.
#[pyfunction]
fn design_json(design: &str) -> PyResult<String> {
    Ok(design_of(design)?.to_json())
}

/// The plant template at `w` rad/s over the grid of `points` per parameter (all ten varied):
/// (phase deg, gain dB) of every plant, the phases unwrapped about the nominal plant's.
#[pyfunction]
#[pyo3(signature = (plant, w, points))]
fn template(plant: Option<&str>, w: f64, points: usize) -> PyResult<(Vec<f64>, Vec<f64>)> {
    if !(w.is_finite() && w > 0.0) {
        return Err(value_error(format!("frequency = {w}: give a finite frequency in rad/s greater than 0")));
    }
    let u = uncertainty(plant)?;
    let plants = grid(&u, &Param::ALL, points).map_err(value_error)?;
    let t = models::qft::templates::Template::new(&plants, &u.nominal(), w);
    Ok(t.points.iter().copied().unzip())
}

/// What `export` can write, in the order it writes them.
const EXPORTS: [&str; 4] = ["fmu", "ssp", "modelica", "report"];

/// `qft export` of each of `what` for `design` on `plant` into the folder `out`: the paths
/// written. Every name is checked before anything is written.
#[pyfunction]
#[pyo3(signature = (out, design, plant, what))]
fn export(out: &str, design: &str, plant: Option<&str>, what: Vec<String>) -> PyResult<Vec<String>> {
    if let Some(bad) = what.iter().find(|w| !EXPORTS.contains(&w.as_str())) {
        return Err(value_error(format!("what = {bad:?}: give any of {}", EXPORTS.join(", "))));
    }
    let (d, u, out) = (design_of(design)?, uncertainty(plant)?, std::path::Path::new(out));
    let mut written = Vec::new();
    for w in EXPORTS.iter().filter(|e| what.iter().any(|w| w == *e)) {
        let paths = match *w {
            "fmu" => exporter::write::fmu::export_fmus(&d, &u, out),
            "ssp" => exporter::write::ssp::export_ssp(&d, &u, out),
            "modelica" => exporter::write::modelica::export_modelica(&d, &u, out).map(|p| vec![p]),
            _ => {
                let reproduction = exporter::reproduction::reproduction_json();
                exporter::write::report::write_report(&d, &u, None, None, &reproduction, out).map(|p| vec![p])
            }
        }
        .map_err(value_error)?;
        written.extend(paths.iter().map(|p| p.display().to_string()));
    }
    Ok(written)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(plant, m)?)?;
    m.add_function(wrap_pyfunction!(design_json, m)?)?;
    m.add_function(wrap_pyfunction!(template, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(step, m)?)?;
    Ok(())
}
