//! `qft export fmu|ssp|modelica|report`: one part of a design for other tools, written into
//! `--out`, each file written named on standard output.

use std::path::PathBuf;
use std::process::ExitCode;

use super::CommandError;
use super::inputs::ExportArgs;
use exporter::reproduction::reproduction_json;
use exporter::write::fmu::export_fmus;
use exporter::write::modelica::export_modelica;
use exporter::write::output::write_error;
use exporter::write::report::write_report;
use exporter::write::ssp::export_ssp;

/// `qft export fmu`: every FMU of the registry.
pub fn run_fmu(args: &ExportArgs) -> Result<ExitCode, CommandError> {
    let (design, uncertainty) = args.load()?;
    Ok(wrote(export_fmus(&design, &uncertainty, &args.out)?))
}

/// `qft export ssp`: the two closed-loop systems.
pub fn run_ssp(args: &ExportArgs) -> Result<ExitCode, CommandError> {
    let (design, uncertainty) = args.load()?;
    Ok(wrote(export_ssp(&design, &uncertainty, &args.out)?))
}

/// `qft export modelica`: the Modelica package.
pub fn run_modelica(args: &ExportArgs) -> Result<ExitCode, CommandError> {
    let (design, uncertainty) = args.load()?;
    Ok(wrote([export_modelica(&design, &uncertainty, &args.out)?]))
}

/// `qft export report`: the report alone, for an existing design.
pub fn run_report(args: &ExportArgs) -> Result<ExitCode, CommandError> {
    let (design, uncertainty) = args.load()?;
    // Before the analysis, so an output folder that cannot be made is named at once.
    std::fs::create_dir_all(&args.out).map_err(write_error(&args.out))?;
    Ok(wrote([write_report(&design, &uncertainty, None, None, &reproduction_json(), &args.out)?]))
}

fn wrote(paths: impl IntoIterator<Item = PathBuf>) -> ExitCode {
    for path in paths {
        println!("wrote {}", path.display());
    }
    ExitCode::SUCCESS
}
