//! The subcommands of `qft`, one file each: its argument struct (clap) and its `run`, which reads
//! the inputs ([`inputs`]), computes with `models` and hands the results to the writers
//! ([`crate::write`]). A command may use `models`, the writers and the other commands' public
//! parts; the writers use nothing of this folder.

pub mod all;
pub mod analyze;
pub mod campaign;
pub mod design;
pub mod export;
pub mod inputs;
pub mod paper;
pub mod step;

use inputs::InputError;

use crate::write::output::WriteError;

/// A failure of a command that reads a design or a plant and writes files: an input it cannot
/// use, or a file it cannot write.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Write(#[from] WriteError),
}
