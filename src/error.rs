//! Errors, kept apart by who is at fault: bad input (exit 2), a failed
//! validation (exit 1). Every message names the file and the problem.

use std::path::Path;

/// Everything that can go wrong in facebake.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file (or a command-line value) that cannot be used as given.
    #[error("{origin}: {message}")]
    Input {
        /// The file, or `command line`.
        origin: String,
        /// What is wrong, what was expected, and a hint where one helps.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The path that failed.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A baked asset does not match the model it came from.
    #[error("validation failed: {0}")]
    ValidationFailed(String),
}

impl Error {
    /// Bad input from `origin` (a file name or `command line`).
    pub fn input(origin: impl std::fmt::Display, message: impl Into<String>) -> Error {
        Error::Input { origin: origin.to_string(), message: message.into() }
    }

    /// An I/O failure on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Error {
        Error::Io { path: path.display().to_string(), source }
    }

    /// The problem without its origin (for re-wrapping under another origin).
    pub fn message(&self) -> String {
        match self {
            Error::Input { message, .. } => message.clone(),
            other => other.to_string(),
        }
    }

    /// The process exit code: 1 for a failed validation, 2 for everything else.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::ValidationFailed(_) => 1,
            _ => 2,
        }
    }
}

/// facebake's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
