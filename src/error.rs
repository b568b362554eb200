//! Errors a user can cause, reported the way LAMMPS reports them.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum LmpError {
    /// An error in a script command: message, where, and the command text.
    #[error("ERROR: {message} ({file}:{line})\nLast command: {command}")]
    Command {
        message: String,
        file: String,
        line: usize,
        command: String,
    },
    /// An error outside any script line (command-line flags, files).
    #[error("ERROR: {0}")]
    Plain(String),
}
