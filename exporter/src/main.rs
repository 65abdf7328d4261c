//! `qft`: robust QFT control design for the hydraulic force actuator, from the command line.
//!
//! Every file or flag error ends with exit status 2 and one message naming the field.

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use cmd::{all, analyze, campaign, design, export, inputs, paper, plant, step};

#[derive(Parser)]
#[command(name = "qft", version, about = "Robust QFT control design of a hydraulic force actuator")]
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

fn main() -> ExitCode {
    // Die quietly when the reader of our output goes away (`qft step --json | head`), as Unix
    // tools do, instead of panicking on the broken pipe.
    // SAFETY: resetting a signal to its default action before any thread starts.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args).map_err(|e| e.to_string()),
        Command::Design(args) => design::run(&args).map_err(|e| e.to_string()),
        Command::Paper(args) => paper::run(&args).map_err(|e| e.to_string()),
        Command::Plant(args) => plant::run(&args).map_err(|e| e.to_string()),
        Command::All(args) => all::run(&args).map_err(|e| e.to_string()),
        Command::Export(Export::Fmu(args)) => export::run_fmu(&args).map_err(|e| e.to_string()),
        Command::Export(Export::Report(args)) => export::run_report(&args).map_err(|e| e.to_string()),
        Command::Export(Export::Ssp(args)) => export::run_ssp(&args).map_err(|e| e.to_string()),
        Command::Export(Export::Modelica(args)) => export::run_modelica(&args).map_err(|e| e.to_string()),
        Command::Step(args) => step::run(&args).map_err(|e| e.to_string()),
        Command::Campaign(args) => campaign::run(&args).map_err(|e| e.to_string()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("qft: error: {e}");
            ExitCode::from(2)
        }
    }
}
