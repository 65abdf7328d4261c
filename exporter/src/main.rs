//! `qft`: robust QFT control design for the hydraulic force actuator, from the command line.
//!
//! Every file or flag error ends with exit status 2 and one message naming the field.

mod analyze;
mod design_cmd;
mod fmu;
mod fmudoc;
mod inputs;
mod modeldesc;
mod paper;
mod step;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "qft", version, about = "Robust QFT control design of a hydraulic force actuator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Robust analysis of a controller K and prefilter F over a plant set.
    Analyze(analyze::Args),
    /// Design K and F automatically (templates, bounds, loop shaping, prefilter, verification).
    Design(design_cmd::Args),
    /// The reproduction report: every figure of the paper beside ours, with a verdict.
    Paper(paper::Args),
    /// Write parts of a design for other tools.
    #[command(subcommand)]
    Export(Export),
    /// Closed-loop step response F(s)T(s) of the nominal plant (the reference for co-simulation).
    Step(step::Args),
}

#[derive(Subcommand)]
enum Export {
    /// ActuatorLinear.fmu, ActuatorNonlinear.fmu, QftController.fmu, ForceReference.fmu (FMI 2.0 co-simulation).
    Fmu(fmu::Args),
}

fn main() -> ExitCode {
    // Die quietly when the reader of our output goes away (`qft step --json | head`), as Unix
    // tools do, instead of panicking on the broken pipe.
    // SAFETY: resetting a signal to its default action before any thread starts.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args).map_err(|e| e.to_string()),
        Command::Design(args) => design_cmd::run(&args).map_err(|e| e.to_string()),
        Command::Paper(args) => paper::run(&args).map_err(|e| e.to_string()),
        Command::Export(Export::Fmu(args)) => fmu::run(&args).map_err(|e| e.to_string()),
        Command::Step(args) => step::run(&args).map_err(|e| e.to_string()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("qft: error: {e}");
            ExitCode::from(2)
        }
    }
}
