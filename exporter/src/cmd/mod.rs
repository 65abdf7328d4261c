//! The `qft` program: its command line ([`run`]) and its subcommands, one file each: the
//! argument struct (clap) and its `run`, which reads the inputs ([`inputs`]), computes with
//! `models` and hands the results to the writers ([`crate::write`]). A command may use `models`,
//! the writers and the other commands' public parts; the writers use nothing of this folder.
//!
//! The program's `main` and the Python package's `python -m hydraulic_qft` both call [`run`], so
//! they are one program.

pub mod all;
pub mod analyze;
pub mod campaign;
pub mod design;
pub mod export;
pub mod inputs;
pub mod paper;
pub mod plant;
pub mod serve;
pub mod step;

use std::ffi::OsString;

use clap::{Parser, Subcommand};

use inputs::InputError;

use crate::host::HostError;
use crate::write::output::WriteError;
use export::Part;

/// A failure of a command: an input it cannot use, a file it cannot write, or (`qft campaign`)
/// exported FMUs it cannot load.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The exported FMUs could not be loaded.
    #[error(transparent)]
    Host(#[from] HostError),
    /// `qft serve` could not listen on its address (or its server failed).
    #[error("cannot serve on {addr}: {message}; give another --port or --host")]
    Serve { addr: String, message: String },
}

/// How `qft` ended: its exit status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Done (0).
    Success = 0,
    /// Ran, but the result misses its specs: no design found, or campaign samples failed (1).
    Failed = 1,
    /// A file or flag the user gave cannot be used; one message names it (2).
    BadInput = 2,
}

/// `qft --version`: the version and the platforms the FMUs it writes carry binaries for.
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "; FMU binaries: ", env!("QFT_FMU_PLATFORMS"));

#[derive(Parser)]
#[command(name = "qft", version = VERSION, about = "Robust QFT control design of a hydraulic force actuator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Everything from a plant: design, FMUs, SSP, Modelica, report.html, index.md (default out/).
    All(all::Args),
    /// Robust analysis of a controller K and prefilter F over a plant set.
    Analyze(analyze::Args),
    /// Design K and F automatically (templates, bounds, loop shaping, prefilter, verification).
    Design(design::Args),
    /// The reproduction report: every figure of the paper beside ours, with a verdict.
    Paper(paper::Args),
    /// The default plant file, commented (--template), to start a plant of one's own from.
    Plant(plant::Args),
    /// Write parts of a design for other tools.
    #[command(subcommand)]
    Export(Export),
    /// Closed-loop step response F(s)T(s) of the nominal plant (the reference for co-simulation).
    Step(step::Args),
    /// Robustness campaign: closed-loop step responses through the FMUs over plants sampled from the box.
    Campaign(campaign::Args),
    /// Interactive loop shaping in the browser: a local web server with the Nichols chart, the live analysis and export.
    Serve(serve::Args),
}

#[derive(Subcommand)]
enum Export {
    /// Every FMU of the registry (the actuators, the controller, the reference source), FMI 2.0 co-simulation.
    Fmu(inputs::ExportArgs),
    /// report.html for a design: Nichols chart, bounds, closed-loop plots, margins, the paper reproduced.
    Report(inputs::ExportArgs),
    /// ClosedLoop.ssp and ClosedLoopNonlinear.ssp (SSP 1.0: reference, controller and plant wired, with ParameterBindings).
    Ssp(inputs::ExportArgs),
    /// HydraulicQft/package.mo: a self-contained Modelica package with the plants, controller and closed loops.
    Modelica(inputs::ExportArgs),
}

/// Runs `qft` on the command line `argv` (its first item the program's name): parses it, runs
/// the subcommand, and prints an error as `qft: error: ...` on standard error.
pub fn run(argv: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> Exit {
    let cli = match Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version end here too, with status 0.
            let _ = e.print();
            return if e.use_stderr() { Exit::BadInput } else { Exit::Success };
        }
    };
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args).map_err(|e| e.to_string()),
        Command::Design(args) => design::run(&args).map_err(|e| e.to_string()),
        Command::Paper(args) => paper::run(&args).map_err(|e| e.to_string()),
        Command::Plant(args) => plant::run(&args).map_err(|e| e.to_string()),
        Command::All(args) => all::run(&args).map_err(|e| e.to_string()),
        Command::Export(Export::Fmu(args)) => export::run(Part::Fmu, &args).map_err(|e| e.to_string()),
        Command::Export(Export::Report(args)) => export::run(Part::Report, &args).map_err(|e| e.to_string()),
        Command::Export(Export::Ssp(args)) => export::run(Part::Ssp, &args).map_err(|e| e.to_string()),
        Command::Export(Export::Modelica(args)) => export::run(Part::Modelica, &args).map_err(|e| e.to_string()),
        Command::Step(args) => step::run(&args).map_err(|e| e.to_string()),
        Command::Campaign(args) => campaign::run(&args).map_err(|e| e.to_string()),
        Command::Serve(args) => serve::run(&args).map_err(|e| e.to_string()),
    };
    result.unwrap_or_else(|e| {
        eprintln!("qft: error: {e}");
        Exit::BadInput
    })
}
