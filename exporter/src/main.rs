//! `qft`: robust QFT control design for the hydraulic force actuator, from the command line.
//!
//! Every file or flag error ends with exit status 2 and one message naming the field.

mod analyze;
mod inputs;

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("qft: error: {e}");
            ExitCode::from(2)
        }
    }
}
