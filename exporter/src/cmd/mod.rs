//! The subcommands of `qft`, one file each: its argument struct (clap) and its `run`, which reads
//! the inputs ([`inputs`]), computes with `models` and hands the results to the writers
//! ([`exporter::write`]). A command may use `models`, the writers and the other commands' public
//! parts; the writers use nothing of this folder.

pub mod all;
pub mod analyze;
pub mod campaign;
pub mod design;
pub mod export;
pub mod inputs;
pub mod paper;
pub mod plant;
pub mod step;

use inputs::InputError;

use exporter::host::HostError;
use exporter::write::output::WriteError;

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
}
