//! `qft all`: from a plant to a runnable closed loop in one command. Designs `K` and `F`, then
//! writes the design, the FMUs, the SSP systems, the Modelica package, the HTML report and an
//! `index.md` saying what each file is and how to run it, showing each stage and its time.
//!
//! Everything is written into a staged folder inside the output folder and published at the end
//! ([`Staged`]), so a run that fails leaves no half-written file behind.

use super::Exit;
use std::path::{Path, PathBuf};
use std::time::Instant;

use models::qft::design::Design;

use super::CommandError;
use super::design::{DesignArgs, Prepared};
use crate::reproduction::reproduction_json;
use crate::write::fmu::{FMI3_FOLDER, export_fmus, export_fmus3};
use crate::write::index::index_md;
use crate::write::modelica::export_modelica;
use crate::write::output::{Staged, WriteError, write_error};
use crate::write::report::write_report;
use crate::write::ssp::write_ssps;
use models::fmu::FMUS;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    design: DesignArgs,
    /// Export this design JSON instead of designing one (the design options other than
    /// `--plant` then do not apply).
    #[arg(
        long = "design",
        value_name = "FILE.json",
        conflicts_with_all = ["specs", "m", "ms", "structure", "budget", "time_limit", "seed", "order"]
    )]
    given: Option<PathBuf>,
    /// Output folder, created if missing.
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
}

/// Prints one stage's name, runs it, prints its time.
fn stage<T>(n: usize, of: usize, name: &str, f: impl FnOnce() -> T) -> T {
    eprint!("[{n}/{of}] {name:<34}");
    let start = Instant::now();
    let result = f();
    eprintln!(" {:>7.2} s", start.elapsed().as_secs_f64());
    result
}

fn write(path: &Path, text: &str) -> Result<(), WriteError> {
    std::fs::write(path, text).map_err(write_error(path))
}

pub fn run(args: &Args) -> Result<Exit, CommandError> {
    let prepared = args.design.prepare()?;
    let given = args.given.as_ref().map(|p| super::inputs::design(&p.display().to_string())).transpose()?;
    let staged = Staged::new(&args.out, "all")?;
    let designed = build(&prepared, given, staged.path())?;
    let outputs = outputs();
    staged.publish(&outputs.iter().map(String::as_str).collect::<Vec<_>>())?;
    if designed {
        println!("wrote {} (see {})", args.out.display(), args.out.join("index.md").display());
        println!("the FMUs carry binaries for {}", crate::write::fmu::PLATFORMS);
        Ok(Exit::Success)
    } else {
        println!("no design: wrote only {} and the plant", args.out.join("report.html").display());
        Ok(Exit::Failed)
    }
}

/// Writes every file into `dir`: `given` or, without it, the design the engine makes; `Ok(false)`
/// when no design meets the specs (only the report and the plant are written then, the report
/// saying which spec failed where).
fn build(prepared: &Prepared, given: Option<Design>, dir: &Path) -> Result<bool, WriteError> {
    const STAGES: usize = 6;
    let uncertainty = &prepared.uncertainty;
    write(&dir.join(PLANT), &super::plant::plant_file(uncertainty))?;
    let (d, origin) = match given {
        Some(d) => (d, None),
        None => match stage(1, STAGES, "design (templates .. verify)", || prepared.design()) {
            Ok(outcome) => {
                eprintln!(
                    "      {}, cost {:.3e} V/N (the paper's K: {:.3e} V/N)",
                    super::design::origin(&outcome),
                    outcome.cost,
                    models::qft::engine::paper_cost(&outcome.design.specs)
                );
                let text = super::design::origin(&outcome);
                (outcome.design, Some(crate::write::report::Origin { text, analysis: outcome.analysis }))
            }
            Err(why) => {
                eprintln!("qft: no design meets the specs: {why}");
                let reference = Design::paper();
                let failure = format!("{why}. The plots show the paper's design on this plant for reference.");
                stage(2, 2, "report.html", || {
                    write_report(&reference, uncertainty, Some(failure), None, &reproduction_json(), dir)
                })?;
                return Ok(false);
            }
        },
    };
    let d = &d;
    write(&dir.join("design.json"), &d.to_json())?;
    let fmus = stage(2, STAGES, "FMUs", || {
        export_fmus3(d, uncertainty, dir)?;
        export_fmus(d, uncertainty, dir)
    })?;
    stage(3, STAGES, "SSP systems", || write_ssps(d, uncertainty, &fmus, dir))?;
    stage(4, STAGES, "Modelica package", || export_modelica(d, uncertainty, dir))?;
    stage(5, STAGES, "report.html", || write_report(d, uncertainty, None, origin, &reproduction_json(), dir))?;
    stage(6, STAGES, "index.md", || write(&dir.join("index.md"), &index_md(&d.specs)))?;
    Ok(true)
}

/// The plant file `qft all` writes beside the exports: the plant it used.
const PLANT: &str = "plant.toml";

/// Everything `qft all` writes, so a run replaces exactly what an earlier run left: the plant,
/// the design, every FMU of the registry (and their FMI 3.0 folder), the SSP systems, the Modelica package, the report and
/// `index.md` (a run without a design writes only the plant and the report: the rest goes).
fn outputs() -> Vec<String> {
    let fmus = FMUS.iter().map(|e| format!("{}.fmu", e.identifier));
    let ssps = crate::write::ssp::LoopPlant::ALL.map(|p| p.file_name().to_string());
    let rest = [crate::write::modelica::PACKAGE, "report.html", "index.md"].map(String::from);
    let fmi3 = std::iter::once(FMI3_FOLDER.to_string());
    [PLANT, "design.json"].map(String::from).into_iter().chain(fmus).chain(fmi3).chain(ssps).chain(rest).collect()
}
