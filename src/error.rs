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
    /// A signal stopped a run (the message says where, and the checkpoint).
    #[error("WARNING: {message}")]
    Stopped { signal: i32, message: String },
}

/// An I/O error as LAMMPS's `utils::getsyserror()` words it: the C
/// library's `strerror` text, without Rust's " (os error N)".
pub fn sys_error(e: &std::io::Error) -> String {
    let s = e.to_string();
    match (e.raw_os_error(), s.rfind(" (os error ")) {
        (Some(_), Some(k)) => s[..k].to_string(),
        _ => s,
    }
}
