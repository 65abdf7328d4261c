//! `hydraulic_qft._core`: the functions the Python package `hydraulic_qft` wraps. Each fills in
//! the arguments of a `qft` subcommand ([`exporter::cmd`]) and runs that subcommand's own code,
//! checks included, so that the Python results are the program's, key for key; the wrappers in
//! `hydraulic_qft/__init__.py` turn the JSON into dicts and numpy arrays. [`main`] is the
//! program itself (`python -m hydraulic_qft`).
//!
//! Every error is a `ValueError` naming the field (a flag `--t-end` is the argument `t_end`),
//! never a crash; a design that meets no spec is a `DesignFailed` carrying the engine's account.
//! The GIL is released while the core computes, so Python threads run analyses side by side.

use std::path::PathBuf;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use exporter::cmd::analyze::{self as analyze_cmd, analysis};
use exporter::cmd::design::{DesignArgs, StructureArg, failure_json, summary_json};
use exporter::cmd::export::Part;
use exporter::cmd::inputs::{self, ExportArgs, InputError, PlantArgs, StepArgs};
use exporter::cmd::plant::ranges_json;
use exporter::cmd::step::{self as step_cmd, StepError, response};
use exporter::cmd::{CommandError, run};
use models::plant::Param;

create_exception!(
    _core,
    DesignFailed,
    PyValueError,
    "No design meets the specs: args are (message, the engine's account as JSON text)."
);

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// An input error, a flag's named as the Python argument: `t_end = -1: give ...`.
fn input_error(e: InputError) -> PyErr {
    match e {
        InputError::Flag { flag, value, allowed } => {
            value_error(format!("{} = {value}: {allowed}", flag.replace('-', "_")))
        }
        e => value_error(e),
    }
}

fn command_error(e: CommandError) -> PyErr {
    match e {
        CommandError::Input(e) => input_error(e),
        e => value_error(e),
    }
}

/// `--vary` for all ten parameters.
fn every_parameter() -> String {
    Param::ALL.map(|p| p.name()).join(",")
}

fn path(p: Option<&str>) -> Option<PathBuf> {
    p.map(PathBuf::from)
}

/// `qft ARGV...`: the program, its output on this process's standard output and error; the
/// exit status.
#[pyfunction]
fn main(py: Python<'_>, argv: Vec<String>) -> i32 {
    let argv = std::iter::once("qft".to_string()).chain(argv);
    py.allow_threads(|| run(argv) as i32)
}

/// `qft analyze --json`: the robust analysis of `design` over the plant grid, as JSON text.
#[pyfunction]
#[pyo3(signature = (plant, design, vary, points, dense))]
fn analyze(
    py: Python<'_>,
    plant: Option<&str>,
    design: &str,
    vary: Option<String>,
    points: usize,
    dense: usize,
) -> PyResult<String> {
    let vary = vary.unwrap_or_else(every_parameter);
    let args = analyze_cmd::Args {
        plant: PlantArgs { plant: path(plant), vary, points },
        design: design.into(),
        dense,
        json: true,
    };
    let a = py.allow_threads(|| analysis(&args)).map_err(input_error)?;
    Ok(serde_json::to_string(&a).expect("an analysis serialises"))
}

/// `qft design --json`: the design JSON text and the summary of how it was made, or a
/// `DesignFailed` saying why no design meets the specs.
#[pyfunction]
#[pyo3(signature = (plant, specs, m, ms, structure, seed, budget, time_limit))]
#[allow(clippy::too_many_arguments)] // one per keyword of `design()`
fn design(
    py: Python<'_>,
    plant: Option<&str>,
    specs: &str,
    m: Option<f64>,
    ms: Option<f64>,
    structure: &str,
    seed: u64,
    budget: i64,
    time_limit: f64,
) -> PyResult<(String, String)> {
    let structure = StructureArg::named(structure).ok_or_else(|| {
        value_error(format!("structure = {structure:?}: give one of {}", StructureArg::names().join(", ")))
    })?;
    let args = DesignArgs {
        plant: path(plant),
        grid: 3,
        specs: specs.into(),
        m,
        ms,
        structure,
        budget,
        time_limit,
        seed,
        threads: None,
        order: 3,
    };
    let prepared = args.prepare().map_err(command_error)?;
    match py.allow_threads(|| prepared.design()) {
        Ok(o) => Ok((o.design.to_json(), summary_json(&o).to_string())),
        Err(e) => Err(DesignFailed::new_err((e.to_string(), failure_json(&e)["error"].to_string()))),
    }
}

/// `qft step --json [--nonlinear]`: time and force of the nominal closed loop `F T` (or the
/// force deviation of the loop around the nonlinear actuator) for a reference step of
/// `amplitude` N.
#[pyfunction]
#[pyo3(signature = (design, plant, amplitude, t_end, dt, nonlinear))]
fn step(
    py: Python<'_>,
    design: &str,
    plant: Option<&str>,
    amplitude: f64,
    t_end: f64,
    dt: f64,
    nonlinear: bool,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let args = step_cmd::Args {
        design: design.into(),
        plant: path(plant),
        step: StepArgs { amplitude, t_end, dt },
        json: true,
        nonlinear,
    };
    py.allow_threads(|| response(&args)).map_err(|e| match e {
        StepError::Input(e) => input_error(e),
        e => value_error(e),
    })
}

/// The plant file `plant` (None: the paper's) checked and written back in the format `qft`
/// writes, with its ranges as JSON (`{name: {nominal, min, max, unit}}`).
#[pyfunction]
#[pyo3(signature = (plant))]
fn plant(plant: Option<&str>) -> PyResult<(String, String)> {
    let u = inputs::uncertainty(path(plant).as_deref()).map_err(input_error)?;
    Ok((u.to_toml(), ranges_json(&u).to_string()))
}

/// The nominal plant's `G(s)` of `plant` (None: the paper's): (num, den), descending powers of s.
#[pyfunction]
#[pyo3(signature = (plant))]
fn plant_tf(plant: Option<&str>) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let g = inputs::uncertainty(path(plant).as_deref()).map_err(input_error)?.nominal().tf();
    Ok((g.num.coeffs().to_vec(), g.den.coeffs().to_vec()))
}

/// The design `design` ("paper" or a design JSON file) as the design JSON text.
#[pyfunction]
fn design_json(design: &str) -> PyResult<String> {
    Ok(inputs::design(design).map_err(input_error)?.to_json())
}

/// The plant template at `w` rad/s over the grid of `points` per parameter (all ten varied):
/// (phase deg, gain dB) of every plant, the phases unwrapped about the nominal plant's.
#[pyfunction]
#[pyo3(signature = (plant, w, points))]
fn template(py: Python<'_>, plant: Option<&str>, w: f64, points: usize) -> PyResult<(Vec<f64>, Vec<f64>)> {
    if !(w.is_finite() && w > 0.0) {
        return Err(value_error(format!("frequency = {w}: give a finite frequency in rad/s greater than 0")));
    }
    let vary = every_parameter();
    let args = PlantArgs { plant: path(plant), vary, points };
    let u = args.uncertainty().map_err(input_error)?;
    let plants = args.plants(&u).map_err(input_error)?;
    let t = py.allow_threads(|| models::qft::templates::Template::new(&plants, &u.nominal(), w));
    Ok(t.points.iter().copied().unzip())
}

/// `qft export` of each of `what` (names of [`Part`]) for `design` on `plant` into the folder
/// `out`: the paths written. Every name is checked before anything is written.
#[pyfunction]
#[pyo3(signature = (out, design, plant, what))]
fn export(py: Python<'_>, out: &str, design: &str, plant: Option<&str>, what: Vec<String>) -> PyResult<Vec<String>> {
    if let Some(bad) = what.iter().find(|w| !Part::ALL.iter().any(|p| p.name() == *w)) {
        let names: Vec<&str> = Part::ALL.iter().map(|p| p.name()).collect();
        return Err(value_error(format!("what = {bad:?}: give any of {}", names.join(", "))));
    }
    let args = ExportArgs { design: design.into(), plant: path(plant), out: out.into() };
    let (d, u) = args.load().map_err(input_error)?;
    let parts: Vec<Part> = Part::ALL.into_iter().filter(|p| what.iter().any(|w| w == p.name())).collect();
    let written =
        py.allow_threads(|| parts.iter().map(|p| p.write_design(&d, &u, &args.out)).collect::<Result<Vec<_>, _>>());
    Ok(written.map_err(value_error)?.concat().iter().map(|p| p.display().to_string()).collect())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DesignFailed", m.py().get_type::<DesignFailed>())?;
    m.add_function(wrap_pyfunction!(main, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(plant, m)?)?;
    m.add_function(wrap_pyfunction!(plant_tf, m)?)?;
    m.add_function(wrap_pyfunction!(design_json, m)?)?;
    m.add_function(wrap_pyfunction!(template, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(step, m)?)?;
    Ok(())
}
