//! The error type of the command-line tool and its exit codes.

use std::path::{Path, PathBuf};

/// Exit code of bad input: a missing, unreadable or malformed file, mismatched sizes, a depth file
/// without a unit, an invalid option value.
pub const EXIT_BAD_INPUT: i32 = 2;

/// Exit code of a failure of the algorithms on valid input (for example no free space to push to).
pub const EXIT_FAILURE: i32 = 1;

/// What can go wrong in a `dispick` subcommand. Every message is one line and names the file it is
/// about (when there is one).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// A file is missing, unreadable, malformed or inconsistent with the others.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A command-line value that is not a file is invalid.
    #[error("{option}: {message}")]
    Option {
        /// The option (for example `--workspace`).
        option: String,
        /// What is wrong with its value.
        message: String,
    },
    /// The algorithms failed on valid input.
    #[error("{context}: {source}")]
    Decision {
        /// What was being processed (the frame's folder or colour file).
        context: String,
        /// The error of the algorithm.
        #[source]
        source: dispick::core::Error,
    },
}

impl CliError {
    /// A problem with `path`.
    pub fn file(path: impl AsRef<Path>, message: impl std::fmt::Display) -> Self {
        CliError::File {
            path: path.as_ref().to_path_buf(),
            message: message.to_string(),
        }
    }

    /// A problem with the value of `option`.
    pub fn option(option: &str, message: impl std::fmt::Display) -> Self {
        CliError::Option {
            option: option.to_string(),
            message: message.to_string(),
        }
    }

    /// A core error raised while reading `path`. The core's I/O and format errors already start
    /// with the path; any other error gets it prefixed.
    pub fn from_core(path: impl AsRef<Path>, e: dispick::core::Error) -> Self {
        let path = path.as_ref();
        match e {
            dispick::core::Error::Io { path: p, source } => CliError::file(p, io_message(&source)),
            dispick::core::Error::Format { path: p, message } => {
                CliError::File { path: p, message }
            }
            other => CliError::file(path, other),
        }
    }

    /// The process exit code of this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Decision { .. } => EXIT_FAILURE,
            _ => EXIT_BAD_INPUT,
        }
    }

    /// The message on one line (newlines of nested errors folded into spaces).
    pub fn one_line(&self) -> String {
        let s = self.to_string();
        s.split_whitespace().collect::<Vec<_>>().join(" ")
    }
}

/// A short description of an I/O error ("no such file", "permission denied", ...); an error
/// built with its own message (such as the core's "no such folder") keeps it.
pub fn io_message(e: &std::io::Error) -> String {
    if e.get_ref().is_some() {
        return e.to_string();
    }
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// Result alias of the tool.
pub type CliResult<T> = std::result::Result<T, CliError>;
